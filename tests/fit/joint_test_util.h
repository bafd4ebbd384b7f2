#pragma once
// The damper record the joint-law tests share (tests/fit/test_joint_law_fit.cc,
// tests/fit/test_joint_with_effects.cc), generated from the truth's formula:
// F = 1500 v + 20000 d + cross d v + friction tanh(v / 0.02) + e,
// v = dd/dt of a two-tone stroke d(t), 500 Hz for 8 s; the noise e white
// N(0, sigma), or with rho > 0 AR(1), e_i = rho e_{i-1} + N(0, sigma^2 (1 -
// rho^2)) from a stationary start (marginal SD sigma; rho = 0 draws the
// same samples as white noise).

#include <cmath>
#include <numbers>
#include <random>

#include "fit/record.h"

namespace qcar::testing_joint {

inline fit::Record TwoToneDamperRecord(double cross, double friction, double sigma, unsigned seed, double rho = 0) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  std::mt19937 rng(seed);
  std::normal_distribution<double> innovation(0.0, sigma * std::sqrt(1 - rho * rho));
  double e = 0;
  const double dt = 0.002, w1 = 2 * std::numbers::pi * 0.7, w2 = 2 * std::numbers::pi * 1.9;
  for (int i = 0; i < 4000; ++i) {
    const double t = i * dt;
    const double d = 0.02 * std::sin(w1 * t) + 0.015 * std::sin(w2 * t + 1);
    const double v = 0.02 * w1 * std::cos(w1 * t) + 0.015 * w2 * std::cos(w2 * t + 1);
    in.t.push_back(t);
    in.x.push_back(v);
    in.displacement.push_back(d);
    e = i == 0 ? innovation(rng) / std::sqrt(1 - rho * rho) : rho * e + innovation(rng);
    in.y.push_back(1500 * v + 20000 * d + cross * d * v + friction * std::tanh(v / 0.02) + e);
  }
  return fit::BuildRecord(in, fit::RecordOptions{});
}

}  // namespace qcar::testing_joint
