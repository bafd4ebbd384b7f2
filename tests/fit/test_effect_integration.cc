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
#include <ceres/jet.h>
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

// BoucWen with its distance-form rate and its slopes (each a power) counted.
struct CountedBoucWen : BoucWen {
  static inline long evaluations = 0, slopes = 0;
  template <typename T>
  static T DistanceRate(const double* settings, const T* p, double sigma, const T& z) {
    ++evaluations;
    return BoucWen::DistanceRate(settings, p, sigma, z);
  }
  template <typename T>
  static T DistanceRateSlope(const double* settings, const T* p, double sigma, const T& z) {
    ++slopes;
    return BoucWen::DistanceRateSlope(settings, p, sigma, z);
  }
};

// The same with no slope-ratio bounds: every step check takes its slopes.
struct UnboundedBoucWen : CountedBoucWen {
  static bool SlopeChangeBounds(const double*, double, double, double*, double*) { return false; }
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

// The bounds hold |g'(w)/g'(z) - 1| with the two slopes as the integration
// takes them (the local one from the rate, the other a power) and as
// |w/z|^(nu-1) - 1 itself, for nu over its box and beyond, z and w on one
// side of 0 up to 10^4 apart; none are given past |nu - 1| = 4.
TEST(BoucWenIntegration, SlopeChangeBoundsHoldTheChange) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> nu_of(0.5, 6.0), log_z(-6.0, 1.0), log_r(-4.0, 4.0), near(-1e-3, 1e-3),
      coin(0.0, 1.0);
  const double settings[1] = {1886.57};
  int bounded = 0, tight = 0;
  for (int trial = 0; trial < 40000; ++trial) {
    const double side = coin(rng) < 0.5 ? -1.0 : 1.0, sigma = coin(rng) < 0.5 ? -1.0 : 1.0;
    const double z = side * settings[0] * std::pow(10.0, log_z(rng));
    // Half the pairs near each other, as a settled state and its branch are.
    const double w = z * (trial % 2 == 0 ? std::pow(10.0, log_r(rng)) : 1.0 + near(rng));
    const double p[4] = {1.4918e7, 1.348e5, -7.96e4, trial < 100 ? 1.0 : nu_of(rng)};
    double lower = 0, upper = 0;
    if (!BoucWen::SlopeChangeBounds(p, z, w, &lower, &upper)) {
      EXPECT_GT(std::abs(p[3] - 1.0), 4.0) << "nu " << p[3];
      continue;
    }
    ++bounded;
    const double rate = BoucWen::DistanceRate(settings, p, sigma, z);
    const double change = std::abs(BoucWen::DistanceRateSlope(settings, p, sigma, w) /
                                       BoucWen::DistanceRateSlopeFromRate(settings, p, sigma, z, rate) -
                                   1.0);
    const double exact = std::abs(std::pow(std::abs(w / z), p[3] - 1.0) - 1.0);
    EXPECT_LE(lower, change) << "nu " << p[3] << " z " << z << " w " << w;
    EXPECT_GE(upper, change) << "nu " << p[3] << " z " << z << " w " << w;
    EXPECT_LE(lower, exact);
    EXPECT_GE(upper, exact);
    // Near each other the bounds are within a few times the change (they
    // could not decide a step check otherwise).
    if (trial % 2 == 1 && exact > 1e-6 && upper <= 4 * exact && lower >= exact / 4) ++tight;
  }
  EXPECT_GT(bounded, 28000);
  EXPECT_GT(tight, 10000);
}

// The bounds only spare slopes: the integration takes the same steps with
// and without them, the state bitwise the same at every sample (on doubles
// and on Jets, value and derivatives), with fewer slopes taken.
TEST(BoucWenIntegration, SlopeChangeBoundsChangeNoStep) {
  using Jet = ceres::Jet<double, 4>;
  for (const double rate_hz : {3004.8, 200.0}) {
    const std::vector<double> v = Velocity(rate_hz, rate_hz > 1000 ? 1.0 : 4.0, 0.3, 11);
    for (const Law& law : Laws()) {
      SCOPED_TRACE(law.name + " at " + std::to_string(rate_hz) + " Hz");
      const double settings[1] = {law.z_ref};
      const double p[4] = {law.alpha, law.beta_gamma, law.beta_delta, law.nu};
      std::array<Jet, 4> jets;
      for (int i = 0; i < 4; ++i) jets[i] = Jet(p[i], i);
      double bounded = 0, unbounded = 0;
      Jet bounded_jet(0.0), unbounded_jet(0.0);
      long bounded_slopes = 0, unbounded_slopes = 0;
      int differing = 0;
      for (std::size_t k = 0; k < v.size(); ++k) {
        Sample s;
        s.segment_start = k == 0;
        s.dt = k == 0 ? 0 : 1 / rate_hz;
        s.motion = v[k];
        s.motion_previous = k == 0 ? v[k] : v[k - 1];
        CountedBoucWen::slopes = 0;
        IntegrateOverSample<CountedBoucWen>(settings, p, s, &bounded, 0.0);
        IntegrateOverSample<CountedBoucWen>(settings, jets.data(), s, &bounded_jet, Jet(0.0));
        bounded_slopes += CountedBoucWen::slopes;
        CountedBoucWen::slopes = 0;
        IntegrateOverSample<UnboundedBoucWen>(settings, p, s, &unbounded, 0.0);
        IntegrateOverSample<UnboundedBoucWen>(settings, jets.data(), s, &unbounded_jet, Jet(0.0));
        unbounded_slopes += CountedBoucWen::slopes;
        bool same = bounded == unbounded && bounded_jet.a == unbounded_jet.a;
        for (int i = 0; i < 4; ++i) same = same && bounded_jet.v[i] == unbounded_jet.v[i];
        differing += same ? 0 : 1;
      }
      EXPECT_EQ(differing, 0);
      EXPECT_LT(bounded_slopes, unbounded_slopes);
      std::printf("%-18s %7.1f Hz: %.2f slopes a sample (%.2f without the bounds)\n", law.name.c_str(), rate_hz,
                  static_cast<double>(bounded_slopes) / static_cast<double>(v.size()),
                  static_cast<double>(unbounded_slopes) / static_cast<double>(v.size()));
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
