// The scheduling input's lag (issue 12, the Dyke/NEES MR damper): the
// scheduled terms see u, tau du/dt = s - u, the first-order response of the
// measured voltage s (Spencer, Dyke, Sain and Carlson 1997). Records
// generated here with a known truth; the generator shares no code with the
// loop: it integrates u and the Dahl state with its own RK4 at 40 substeps a
// sample, from the continuous voltage and velocity, and writes the force from
// the truth's formula.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fit/identify.h"
#include "fit/record.h"
#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRate = 500;  // Hz
constexpr double kForce0 = 60, kForceSlope = 120;  // N, N/V: the Dahl force at u
constexpr double kRho = 300;                       // 1/m
constexpr double kViscous = 1500;                  // N s/m

double Velocity(double t) { return 0.1 * std::sin(2 * kPi * t) + 0.05 * std::sin(2 * kPi * 2.7 * t + 0.3); }
// A smooth square wave between 0 and 2 V, period 0.5 s: the command voltage.
double Command(double t) { return 1 + std::tanh(4 * std::sin(2 * kPi * 2 * t)); }

// A damper, 1500 v + F(u) z + N(0, 5 N), F(u) = 60 + 120 u N, Dahl state
// dz/dt = rho (v - |v| z), the field u lagging the command by tau (tau = 0:
// u = s). 20 s at 500 Hz.
fit::RecordInput LaggedDamper(double tau, unsigned seed) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  in.schedule_input = "voltage";
  in.schedule_unit = std::string("V");
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 5);
  const int substeps = 40;
  const double h = 1 / (kRate * substeps);
  double u = Command(0), z = 0, t = 0;
  const auto rhs = [&](double time, double uu, double zz, double* du, double* dz) {
    const double v = Velocity(time);
    *du = tau > 0 ? (Command(time) - uu) / tau : 0;
    *dz = kRho * (v - std::abs(v) * zz);
  };
  for (int i = 0; i < 20 * static_cast<int>(kRate); ++i) {
    if (i > 0) {
      for (int j = 0; j < substeps; ++j) {
        double du[4], dz[4];
        rhs(t, u, z, &du[0], &dz[0]);
        rhs(t + h / 2, u + h / 2 * du[0], z + h / 2 * dz[0], &du[1], &dz[1]);
        rhs(t + h / 2, u + h / 2 * du[1], z + h / 2 * dz[1], &du[2], &dz[2]);
        rhs(t + h, u + h * du[2], z + h * dz[2], &du[3], &dz[3]);
        u += h / 6 * (du[0] + 2 * du[1] + 2 * du[2] + du[3]);
        z += h / 6 * (dz[0] + 2 * dz[1] + 2 * dz[2] + dz[3]);
        t += h;
      }
    }
    t = i / kRate;
    const double field = tau > 0 ? u : Command(t);
    const double v = Velocity(t);
    in.t.push_back(t);
    in.x.push_back(v);
    in.schedule.push_back(Command(t));
    in.y.push_back(kViscous * v + (kForce0 + kForceSlope * field) * z + noise(rng));
  }
  return in;
}

fit::IdentifySummary IdentifyLagged(const fit::RecordInput& in) {
  const fit::Record record = fit::BuildRecord(in, {});
  fit::IdentifyOptions options;
  options.allowed = {"hysteresis"};
  options.baseline.max_degree = 3;
  options.schedule_polynomial = false;
  return fit::Identify(record, options);
}

TEST(IdentifyScheduleLag, TheVoltageLagOfAScheduledDahlForceIsRecovered) {
  const double tau = 0.03;  // s: 15 samples
  const fit::IdentifySummary s = IdentifyLagged(LaggedDamper(tau, 21));
  ASSERT_EQ(s.effects_added.size(), 1u);
  const fit::AddedEffect& e = s.effects_added[0];
  ASSERT_EQ(e.type, "hysteresis");
  ASSERT_EQ(e.schedule.input, "voltage") << "the Dahl force was not scheduled";
  ASSERT_TRUE(s.final_structure.schedule_lag) << "the voltage lag was not taken";
  EXPECT_GE(s.schedule_lag_at_step, 2);  // it acts on a scheduled term, so it comes after one
  const fit::ParameterEstimate& lag =
      s.uncertainty.parameters[static_cast<std::size_t>(s.final_structure.ScheduleLagOffset())];
  EXPECT_EQ(lag.name, "voltage_lag.time_constant");
  EXPECT_EQ(lag.unit, "s");
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(lag.interval, tau))
      << lag.value << " [" << lag.interval[0] << ", " << lag.interval[1] << "]";
  EXPECT_NEAR(lag.value, tau, 0.05 * tau);
  std::printf("  voltage lag: tau = %.5g s [%.5g, %.5g] (truth %.5g)\n", lag.value, lag.interval[0], lag.interval[1],
              tau);
  // The Dahl force's intercept and slope in the voltage, within 5 %.
  EXPECT_NEAR(e.schedule.intercepts[0], kForce0, 0.05 * kForce0);
  EXPECT_NEAR(e.schedule.slopes[0], kForceSlope, 0.05 * kForceSlope);
  EXPECT_LT(s.final.test.rmse, 6.0);  // noise 5 N
}

// The same damper with the field following the voltage at once: the lag is
// tried and not taken.
TEST(IdentifyScheduleLag, AnUnlaggedScheduleIsNotLagged) {
  const fit::IdentifySummary s = IdentifyLagged(LaggedDamper(0, 22));
  ASSERT_EQ(s.effects_added.size(), 1u);
  ASSERT_EQ(s.effects_added[0].schedule.input, "voltage");
  EXPECT_TRUE(testing_identify::Tried(s, "voltage_lag")) << "the lag was never tried";
  EXPECT_FALSE(s.final_structure.schedule_lag);
  EXPECT_EQ(s.schedule_lag_at_step, 0);
}

// A parameter budget below the free loop's law: the loop stays within it
// (the lag, or a degree, is given up), and a budget at the free law's size
// changes nothing.
TEST(IdentifyScheduleLag, TheLoopStaysWithinAParameterBudget) {
  const fit::Record record = fit::BuildRecord(LaggedDamper(0.03, 23), {});
  fit::IdentifyOptions options;
  options.allowed = {"hysteresis"};
  options.baseline.max_degree = 3;
  options.schedule_polynomial = false;
  const fit::IdentifySummary free = fit::Identify(record, options);
  const int size = free.final_structure.ParameterCount();
  ASSERT_TRUE(free.final_structure.schedule_lag);
  options.max_parameters = size;
  const fit::IdentifySummary same = fit::Identify(record, options);
  EXPECT_EQ(same.final_structure.ParameterCount(), size);
  EXPECT_EQ(same.final.test.rmse, free.final.test.rmse);
  options.max_parameters = size - 1;
  const fit::IdentifySummary bounded = fit::Identify(record, options);
  EXPECT_LE(bounded.final_structure.ParameterCount(), size - 1);
  EXPECT_GE(bounded.final.select_rmse, free.final.select_rmse);
}

TEST(IdentifyScheduleLag, PredictLagsTheScheduleExactlyForAnInputLinearOverEachStep) {
  // Oracle: the lag's closed form for s linear between samples, by hand.
  fit::ModelStructure m;
  m.degree = 0;
  m.scaling = {0, 1};
  m.scheduled = true;
  m.schedule_low = 0;
  m.schedule_high = 1;
  m.schedule_lag = true;
  m.schedule_lag_lower = 1e-4;
  m.schedule_lag_upper = 1;
  const double tau = 0.02, dt = 0.01;
  const std::vector<double> p = {0, 10, tau};  // a_0 at s = 0, a_0 at s = 1, tau: F = 10 u
  ASSERT_EQ(m.ParameterCount(), 3);
  const double s[] = {1, 1, 3, 2};
  std::vector<model::effects::Sample> samples(4);
  for (int i = 0; i < 4; ++i) {
    samples[i].t = i * dt;
    samples[i].dt = i == 0 ? 0 : dt;
    samples[i].segment_start = i == 0;
  }
  const std::vector<double> f = fit::PredictAll(m, p, samples, s);
  double u = s[0];
  EXPECT_NEAR(f[0], 10 * u, 1e-12);
  for (int i = 1; i < 4; ++i) {
    const double r = (s[i] - s[i - 1]) / dt, e = std::exp(-dt / tau);
    u = s[i] - tau * r + (u - s[i - 1] + tau * r) * e;
    EXPECT_NEAR(f[i], 10 * u, 1e-12) << i;
  }
  EXPECT_THROW(fit::PredictAll(m, p, samples), std::invalid_argument);  // no scheduling input
}

}  // namespace
}  // namespace qcar
