// The component identification's integration of a Bouc-Wen state over a
// measured record (fit/effect_model.h, IntegrateOverSample): RK4 in the
// distance travelled with steps set on the local linearization. Checked
// against an oracle that shares no code with it: Boost.Odeint's controlled
// dopri5 at a relative tolerance of 1e-11, in time, on the benchmark's form
// of the rate written out here, with the velocity linear over each sample.
// The cost is checked as a count of rate evaluations per sample, not a
// time (the fixed-step RK4 in time this replaced took 31-215 a sample on
// the Dyke record's first 3000 samples: experiments/identify/dyke/
// old_substeps_check.py).

#include <gtest/gtest.h>

#include <array>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "model/effects/bouc_wen.h"

namespace qcar::fit {
namespace {

using model::effects::BoucWen;
using model::effects::Sample;

// BoucWen with its distance-form rate counted.
struct CountedBoucWen : BoucWen {
  static inline long evaluations = 0;
  template <typename T>
  static T DistanceRate(const double* settings, const T* p, double sigma, const T& z) {
    ++evaluations;
    return BoucWen::DistanceRate(settings, p, sigma, z);
  }
};

struct Law {
  std::string name;
  double alpha, beta_gamma, beta_delta, nu, z_ref;
};

// dz/dt = alpha v - (beta_gamma |v| sgn(z) + beta_delta v) |z / z_ref|^nu z_ref.
double OracleRate(const Law& law, double v, double z) {
  const double power = z == 0 ? 0.0 : std::pow(std::abs(z) / law.z_ref, law.nu) * law.z_ref;
  const double sign = z > 0 ? 1.0 : (z < 0 ? -1.0 : 0.0);
  return law.alpha * v - (law.beta_gamma * std::abs(v) * sign * power + law.beta_delta * v * power);
}

// A multi-sine velocity (m/s) sampled at `rate_hz`: 6 sines of 0.5-8 Hz,
// peak about `peak`, many reversals.
std::vector<double> Velocity(double rate_hz, double seconds, double peak, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> frequency(0.5, 8.0), phase(0.0, 2 * M_PI);
  std::array<double, 6> f{}, phi{};
  for (int i = 0; i < 6; ++i) f[i] = frequency(rng), phi[i] = phase(rng);
  const int n = static_cast<int>(rate_hz * seconds);
  std::vector<double> v(n);
  for (int k = 0; k < n; ++k) {
    double sum = 0;
    for (int i = 0; i < 6; ++i) sum += std::sin(2 * M_PI * f[i] * k / rate_hz + phi[i]);
    v[k] = peak / 3 * sum;
  }
  return v;
}

struct Comparison {
  double max_error = 0, rms_error = 0, z_peak = 0, evaluations_per_sample = 0;
};

Comparison Compare(const Law& law, const std::vector<double>& v, double rate_hz) {
  namespace odeint = boost::numeric::odeint;
  using State = std::array<double, 1>;
  const double dt = 1 / rate_hz;
  auto stepper = odeint::make_controlled(1e-11 * law.z_ref, 1e-11, odeint::runge_kutta_dopri5<State>());
  const double settings[1] = {law.z_ref};
  const double p[4] = {law.alpha, law.beta_gamma, law.beta_delta, law.nu};
  double state = 0;
  State truth{0.0};
  Comparison c;
  CountedBoucWen::evaluations = 0;
  double sum_sq = 0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    Sample s;
    s.segment_start = k == 0;
    s.dt = k == 0 ? 0 : dt;
    s.motion = v[k];
    s.motion_previous = k == 0 ? v[k] : v[k - 1];
    IntegrateOverSample<CountedBoucWen>(settings, p, s, &state, 0.0);
    if (k > 0) {
      const double v0 = v[k - 1], v1 = v[k];
      const auto system = [&](const State& z, State& dz, double tau) {
        dz[0] = OracleRate(law, v0 + (v1 - v0) * tau / dt, z[0]);
      };
      odeint::integrate_adaptive(stepper, system, truth, 0.0, dt, dt / 16);
    }
    const double error = std::abs(state - truth[0]);
    c.max_error = std::max(c.max_error, error);
    c.z_peak = std::max(c.z_peak, std::abs(truth[0]));
    sum_sq += error * error;
  }
  const double n = static_cast<double>(v.size());
  c.rms_error = std::sqrt(sum_sq / n);
  c.evaluations_per_sample = static_cast<double>(CountedBoucWen::evaluations) / n;
  return c;
}

// The Dyke/NEES MR damper's identified law at its low-voltage end (the
// study's lag20 run: a relaxation length of about 5 um against 50 um
// travelled a sample at 3 kHz), at its nu and at four others, and a soft law
// (relaxation over millimetres, the identification tests' truth).
const std::vector<Law>& Laws() {
  static const std::vector<Law> laws = {
      {"mr_damper_nu_0.78", 1.4918e7, 1.348e5, -7.96e4, 0.78, 1886.57},
      {"mr_damper_nu_1", 1.4918e7, 1.348e5, -7.96e4, 1.0, 1886.57},
      {"mr_damper_nu_0.5", 1.4918e7, 1.348e5, -7.96e4, 0.5, 1886.57},
      {"mr_damper_nu_1.5", 1.4918e7, 1.348e5, -7.96e4, 1.5, 1886.57},
      {"mr_damper_nu_3", 1.4918e7, 1.348e5, -7.96e4, 3.0, 1886.57},
      {"soft_nu_1", 4e4, 400, -200, 1.0, 50.0},
      {"soft_nu_2", 4e4, 400, -200, 2.0, 50.0},
  };
  return laws;
}

TEST(BoucWenIntegration, MatchesADopri5OracleOnMultiSineVelocities) {
  for (const double rate_hz : {3004.8, 200.0}) {
    const std::vector<double> v = Velocity(rate_hz, rate_hz > 1000 ? 1.0 : 4.0, 0.3, 7);
    for (const Law& law : Laws()) {
      const Comparison c = Compare(law, v, rate_hz);
      SCOPED_TRACE(law.name + " at " + std::to_string(rate_hz) + " Hz");
      ASSERT_GT(c.z_peak, 1e-3 * law.z_ref) << "the state never moved";
      // The bound: 2e-4 z_ref at any sample (measured up to 3.2e-6 z_ref).
      EXPECT_LE(c.max_error, 2e-4 * law.z_ref)
          << "max " << c.max_error << " rms " << c.rms_error << " peak |z| " << c.z_peak;
      // At most 48 rate evaluations a sample on average, 12 RK4 steps.
      EXPECT_LE(c.evaluations_per_sample, 48.0) << c.evaluations_per_sample;
      std::printf("%-18s %7.1f Hz: max error %.2e z_ref, rms %.2e z_ref, %.1f rate evaluations a sample\n",
                  law.name.c_str(), rate_hz, c.max_error / law.z_ref, c.rms_error / law.z_ref,
                  c.evaluations_per_sample);
    }
  }
}

// A segment start puts the state at rest, and a sample without motion
// leaves it where it is.
TEST(BoucWenIntegration, RestAtASegmentStartAndStillWithoutMotion) {
  const Law& law = Laws().front();
  const double settings[1] = {law.z_ref};
  const double p[4] = {law.alpha, law.beta_gamma, law.beta_delta, law.nu};
  double state = 123.0;
  Sample s;
  s.segment_start = false;
  s.dt = 1e-3;
  s.motion = s.motion_previous = 0.0;
  IntegrateOverSample<BoucWen>(settings, p, s, &state, 0.0);
  EXPECT_EQ(state, 123.0);
  s.motion = 0.1;
  IntegrateOverSample<BoucWen>(settings, p, s, &state, 0.0);
  EXPECT_NE(state, 123.0);
  s.segment_start = true;
  IntegrateOverSample<BoucWen>(settings, p, s, &state, 0.0);
  EXPECT_EQ(state, 0.0);
}

}  // namespace
}  // namespace qcar::fit
