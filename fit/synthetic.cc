#include "fit/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <stdexcept>

namespace qcar::fit {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

const std::map<std::string, std::size_t>& ParameterCounts() {
  static const std::map<std::string, std::size_t> counts = {
      {"asymmetry", 1}, {"coulomb_friction", 2}, {"lag", 1},
      {"hysteresis", 2}, {"bouc_wen", 5},        {"bump_stop", 3},       {"lift_off", 1},
      {"rate_dependence", 1}, {"position_dependence", 1}, {"drift", 1}};
  return counts;
}

double Polynomial(const std::vector<double>& c, double x) {
  double value = 0;
  for (auto it = c.rbegin(); it != c.rend(); ++it) value = value * x + *it;
  return value;
}

// Kinematics of the test at time tau within a segment.
struct Kinematics {
  double x, rate, motion, displacement;
};

}  // namespace

bool SyntheticSpec::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (polynomial.empty()) return fail("polynomial is empty");
  if (frequencies.empty()) return fail("no segments");
  const bool damper = component == model::ComponentKind::kDamper;
  if (damper && amplitudes.size() != frequencies.size()) return fail("one amplitude per segment");
  if (!damper && !(x_high > x_low)) return fail("x_high must exceed x_low");
  if (!(sample_rate > 0) || !(cycles > 0) || !(noise_sigma >= 0)) return fail("bad sampling or noise");
  for (const auto& e : effects) {
    const auto it = ParameterCounts().find(e.type);
    if (it == ParameterCounts().end()) return fail("unknown effect '" + e.type + "'");
    if (it->second != e.parameters.size()) return fail("wrong parameter count for " + e.type);
  }
  return true;
}

SyntheticRecord GenerateRecord(const SyntheticSpec& spec) {
  if (std::string error; !spec.IsValid(&error)) throw std::invalid_argument(error);
  const bool damper = spec.component == model::ComponentKind::kDamper;
  std::map<std::string, std::vector<double>> effect;
  for (const auto& e : spec.effects) effect[e.type] = e.parameters;
  const auto has = [&](const char* type) { return effect.count(type) > 0; };

  SyntheticRecord record;
  const double dt = 1 / spec.sample_rate;
  double t0 = 0;
  struct Segment {
    double start, frequency, amplitude;
    int samples;
  };
  std::vector<Segment> segments;
  for (std::size_t s = 0; s < spec.frequencies.size(); ++s) {
    const double f = spec.frequencies[s];
    const int samples = static_cast<int>(std::lround(spec.cycles / f * spec.sample_rate));
    segments.push_back({t0, f, damper ? spec.amplitudes[s] : 0.0, samples});
    t0 += samples * dt + spec.pause;
  }
  const double t_mid = 0.5 * t0;

  const auto kinematics = [&](const Segment& seg, double tau) {
    const double w = kTwoPi * seg.frequency;
    if (damper) {
      const double d = seg.amplitude * std::sin(w * tau);
      const double v = seg.amplitude * w * std::cos(w * tau);
      const double a = -seg.amplitude * w * w * std::sin(w * tau);
      return Kinematics{v, a, v, d};
    }
    const double mid = 0.5 * (spec.x_low + spec.x_high), half = 0.5 * (spec.x_high - spec.x_low);
    const double x = mid - half * std::cos(w * tau);
    const double rate = half * w * std::sin(w * tau);
    return Kinematics{x, rate, rate, x};
  };
  // The static law: polynomial and memoryless additive effects.
  const auto static_force = [&](const Kinematics& k) {
    double f = Polynomial(spec.polynomial, k.x);
    if (has("asymmetry")) f += effect["asymmetry"][0] * std::max(k.x, 0.0);
    if (has("coulomb_friction")) {
      const auto& p = effect["coulomb_friction"];
      f += p[0] * std::tanh(k.motion / p[1]);
    }
    if (has("bump_stop")) {
      const auto& p = effect["bump_stop"];
      f += p[0] * std::pow(std::max(k.x - p[1], 0.0), p[2]);
    }
    if (has("rate_dependence")) f += effect["rate_dependence"][0] * k.rate;
    if (has("position_dependence")) f += effect["position_dependence"][0] * k.displacement;
    return f;
  };

  std::mt19937 rng(spec.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  constexpr int kSubsteps = 16;
  for (const Segment& seg : segments) {
    // The states: lagged force, Dahl z, Bouc-Wen z (a force).
    using States = std::array<double, 3>;
    States state = {static_force(kinematics(seg, 0.0)), 0.0, 0.0};
    const auto derivative = [&](double tau, const States& x) {
      const Kinematics k = kinematics(seg, tau);
      States d = {0.0, 0.0, 0.0};
      if (has("lag")) d[0] = (static_force(k) - x[0]) / effect["lag"][0];
      if (has("hysteresis")) d[1] = effect["hysteresis"][1] * (k.motion - std::abs(k.motion) * x[1]);
      if (has("bouc_wen")) {
        // The benchmark's form: alpha v - beta (gamma |v| |z|^(nu-1) z + delta v |z|^nu).
        const auto& p = effect["bouc_wen"];
        const double z = x[2], power = z == 0 ? 0.0 : std::pow(std::abs(z), p[4]);
        const double signed_power = z < 0 ? -power : power;  // |z|^(nu-1) z
        d[2] = p[0] * k.motion - p[1] * (p[2] * std::abs(k.motion) * signed_power + p[3] * k.motion * power);
      }
      return d;
    };
    const auto axpy = [](const States& a, double h, const States& b) {
      return States{a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]};
    };
    for (int i = 0; i < seg.samples; ++i) {
      const double tau = i * dt;
      if (i > 0) {
        const double h = dt / kSubsteps;
        for (int sub = 0; sub < kSubsteps; ++sub) {
          const double s0 = (i - 1) * dt + sub * h;
          const States k1 = derivative(s0, state);
          const States k2 = derivative(s0 + h / 2, axpy(state, h / 2, k1));
          const States k3 = derivative(s0 + h / 2, axpy(state, h / 2, k2));
          const States k4 = derivative(s0 + h, axpy(state, h, k3));
          for (int j = 0; j < 3; ++j) state[static_cast<std::size_t>(j)] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        }
      }
      const double lagged = state[0], z = state[1];
      const Kinematics k = kinematics(seg, tau);
      const double t = seg.start + tau;
      double f = has("lag") ? lagged : static_force(k);
      if (has("hysteresis")) f += effect["hysteresis"][0] * z;
      if (has("bouc_wen")) f += state[2];
      if (has("drift")) f *= 1 + effect["drift"][0] * (t - t_mid);
      if (has("lift_off")) f = std::max(f, effect["lift_off"][0]);
      record.t.push_back(t);
      record.x.push_back(k.x);
      record.displacement.push_back(k.displacement);
      record.noise_free.push_back(f);
      const double vibration =
          spec.vibration_amplitude * std::sin(kTwoPi * spec.vibration_frequency * t + 0.3);
      record.y.push_back(f + vibration + spec.noise_sigma * noise(rng));
    }
  }
  return record;
}

}  // namespace qcar::fit
