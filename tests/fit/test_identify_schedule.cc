// Laws with a scheduling input (issue 12, several inputs): effect parameters
// affine in a measured voltage, p(u) = intercept + slope u, on records
// generated here with a known truth. The generator shares no code with the
// loop: it writes the force from the truth's formula directly.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "fit/identify.h"
#include "fit/record.h"
#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

// A damper on a dyno, 200 Hz for 20 s: v = 0.1 sin(2 pi t) + 0.05 sin(2 pi 2.7 t)
// m/s; the control voltage steps through 0, 0.5, 1, 1.5, 2 V every 0.8 s, so
// every block of the record sees every level. The force is
// 1500 v + F(u) tanh(v / 0.02) + N(0, 5 N), F(u) = f0 + f1 u.
fit::RecordInput MrDamper(double f0, double f1, unsigned seed) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  in.schedule_input = "voltage";
  in.schedule_unit = std::string("V");  // (not a literal: GCC 12 warns -Wrestrict on it, a false positive)
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 5);
  const double pi = std::acos(-1.0);
  for (int i = 0; i < 4000; ++i) {
    const double t = i / 200.0;
    const double v = 0.1 * std::sin(2 * pi * t) + 0.05 * std::sin(2 * pi * 2.7 * t + 0.3);
    const double u = 0.5 * static_cast<int>(std::fmod(t / 0.8, 5.0));
    in.t.push_back(t);
    in.x.push_back(v);
    in.schedule.push_back(u);
    in.y.push_back(1500 * v + (f0 + f1 * u) * std::tanh(v / 0.02) + noise(rng));
  }
  return in;
}

fit::IdentifySummary IdentifyFriction(const fit::RecordInput& in) {
  const fit::Record record = fit::BuildRecord(in, {});
  fit::IdentifyOptions options;
  options.allowed = {"coulomb_friction"};
  options.baseline.max_degree = 5;
  return fit::Identify(record, options);
}

// Single-seed checks widen the 95 % interval to 99.9 % (the project's rule,
// tests/fit/identify_test_util.h); the 95 % rate is checked over seeds below.
bool Inside(const std::array<double, 2>& interval, double truth) {
  return testing_identify::InsideSingleSeedInterval(interval, truth);
}

TEST(IdentifySchedule, AFrictionAffineInVoltageIsRecoveredWithinItsIntervals) {
  const double f0 = 40, f1 = 80;  // N, N/V
  const fit::IdentifySummary s = IdentifyFriction(MrDamper(f0, f1, 5));
  ASSERT_EQ(s.effects_added.size(), 1u);
  const fit::AddedEffect& e = s.effects_added[0];
  ASSERT_EQ(e.type, "coulomb_friction");
  ASSERT_EQ(e.schedule.input, "voltage") << "the friction was not scheduled";
  ASSERT_EQ(e.schedule.intercepts.size(), 2u);
  EXPECT_EQ(e.schedule.range[0], 0.0);
  EXPECT_EQ(e.schedule.range[1], 2.0);
  // force: intercept and slope inside their 95 % intervals, and the
  // intervals tight enough to mean something (under 10 % of the truth).
  EXPECT_TRUE(Inside(e.schedule.intercept_intervals[0], f0))
      << e.schedule.intercepts[0] << " [" << e.schedule.intercept_intervals[0][0] << ", "
      << e.schedule.intercept_intervals[0][1] << "]";
  EXPECT_TRUE(Inside(e.schedule.slope_intervals[0], f1))
      << e.schedule.slopes[0] << " [" << e.schedule.slope_intervals[0][0] << ", "
      << e.schedule.slope_intervals[0][1] << "]";
  EXPECT_LT(e.schedule.slope_intervals[0][1] - e.schedule.slope_intervals[0][0], 0.1 * f1);
  // The smoothing velocity does not depend on the voltage.
  EXPECT_TRUE(Inside(e.schedule.slope_intervals[1], 0.0))
      << e.schedule.slopes[1] << " [" << e.schedule.slope_intervals[1][0] << ", "
      << e.schedule.slope_intervals[1][1] << "]";
  // The endpoint values are the law's parameters: the force at 0 V and at 2 V.
  ASSERT_EQ(e.values.size(), 4u);
  EXPECT_NEAR(e.values[0], e.schedule.intercepts[0], 1e-9 * f0);
  EXPECT_NEAR(e.values[2], e.schedule.intercepts[0] + 2 * e.schedule.slopes[0], 1e-9 * f0);
  // The test rows see the scheduled law do better than the baseline.
  EXPECT_LT(s.final.test.rmse, 0.5 * s.baseline.test.rmse);
  EXPECT_LT(s.final.test.rmse, 6.0);  // noise 5 N
}

// The stated rate over 20 seeds (fixed before the run: at least 16 of 20
// for each of the force's intercept and slope; with a true rate of 0.95,
// P(< 16) = 0.3 %).
TEST(IdentifySchedule, InterceptAndSlopeIntervalsCoverAtTheirStatedRate) {
  int intercept = 0, slope = 0;
  for (unsigned seed = 100; seed < 120; ++seed) {
    const fit::IdentifySummary s = IdentifyFriction(MrDamper(40, 80, seed));
    ASSERT_EQ(s.effects_added.size(), 1u);
    const fit::EffectSchedule& e = s.effects_added[0].schedule;
    ASSERT_EQ(e.input, "voltage");
    intercept += e.intercept_intervals[0][0] <= 40 && 40 <= e.intercept_intervals[0][1];
    slope += e.slope_intervals[0][0] <= 80 && 80 <= e.slope_intervals[0][1];
  }
  std::printf("  scheduled friction, 95 %% intervals over 20 seeds: intercept %d, slope %d\n", intercept, slope);
  EXPECT_GE(intercept, 16);
  EXPECT_GE(slope, 16);
}

// The same record with a friction that does not depend on the voltage: the
// scheduled variant is tried and not taken (it would add two parameters
// for no gain).
TEST(IdentifySchedule, AConstantFrictionIsNotScheduled) {
  const fit::IdentifySummary s = IdentifyFriction(MrDamper(60, 0, 6));
  ASSERT_EQ(s.effects_added.size(), 1u);
  EXPECT_EQ(s.effects_added[0].type, "coulomb_friction");
  EXPECT_TRUE(s.effects_added[0].schedule.input.empty());
  bool tried = false;
  for (const auto& step : s.steps) {
    for (const auto& trial : step) tried = tried || trial.type == "coulomb_friction@voltage";
  }
  EXPECT_TRUE(tried) << "the scheduled variant was never tried";
}

// Without a scheduling input no scheduled variant is tried.
TEST(IdentifySchedule, NoScheduleNoScheduledCandidates) {
  fit::RecordInput in = MrDamper(40, 80, 7);
  in.schedule.clear();
  in.schedule_input.clear();
  const fit::IdentifySummary s = IdentifyFriction(in);
  for (const auto& step : s.steps) {
    for (const auto& trial : step) EXPECT_EQ(trial.type.find('@'), std::string::npos) << trial.type;
  }
}

// ---------------------------------------------------------------- scheduled baseline
//
// A damper whose viscous and cubic coefficients depend on the voltage, with no
// effect: F = c1(u) v + c3(u) v^3 + N(0, 5 N), c1(u) = 1500 + 600 u N s/m,
// c3(u) = 40000 - 8000 u N s^3/m^3, the same velocity and voltage steps as
// MrDamper. Written from the formula, sharing no code with the loop.
constexpr double kC1 = 1500, kC1Slope = 600, kC3 = 40000, kC3Slope = -8000;

fit::RecordInput VoltageDamper(double c1_slope, double c3_slope, unsigned seed) {
  fit::RecordInput in = MrDamper(0, 0, seed);
  std::mt19937 rng(seed + 1000);
  std::normal_distribution<double> noise(0, 5);
  for (std::size_t i = 0; i < in.x.size(); ++i) {
    const double v = in.x[i], u = in.schedule[i];
    in.y[i] = (kC1 + c1_slope * u) * v + (kC3 + c3_slope * u) * v * v * v + noise(rng);
  }
  return in;
}

fit::IdentifySummary IdentifyBaseline(const fit::RecordInput& in, bool schedule_polynomial = true) {
  const fit::Record record = fit::BuildRecord(in, {});
  fit::IdentifyOptions options;
  options.allowed = {"coulomb_friction"};
  options.baseline.max_degree = 5;
  options.schedule_polynomial = schedule_polynomial;
  return fit::Identify(record, options);
}

TEST(IdentifySchedule, PredictRunsTheScheduledPolynomialAffineInTheInput) {
  // Oracle: the coefficients interpolated by hand, z = (x - 0.1) / 0.5.
  fit::ModelStructure m;
  m.degree = 2;
  m.scaling = {0.1, 0.5};
  m.scheduled = true;
  m.schedule_low = 1;
  m.schedule_high = 3;
  const std::vector<double> p = {1, 2, 3, 5, -4, 7};  // a at s = 1, then at s = 3
  std::vector<model::effects::Sample> samples(3);
  const double x[] = {-0.3, 0.2, 0.6}, s[] = {1, 2.5, 4};
  for (int i = 0; i < 3; ++i) samples[i].x = x[i];
  const std::vector<double> f = fit::PredictAll(m, p, samples, s);
  for (int i = 0; i < 3; ++i) {
    const double w = (s[i] - 1) / 2, z = (x[i] - 0.1) / 0.5;
    const double a0 = 1 + 4 * w, a1 = 2 - 6 * w, a2 = 3 + 4 * w;
    EXPECT_NEAR(f[i], a0 + a1 * z + a2 * z * z, 1e-12) << i;
  }
  EXPECT_THROW(fit::PredictAll(m, p, samples), std::invalid_argument);  // no scheduling input
}

TEST(IdentifySchedule, AVoltageDependentPolynomialIsRecoveredWithinItsIntervals) {
  const fit::IdentifySummary s = IdentifyBaseline(VoltageDamper(kC1Slope, kC3Slope, 11));
  EXPECT_TRUE(s.effects_added.empty()) << s.effects_added[0].type;
  ASSERT_TRUE(s.final_structure.scheduled) << "the polynomial was not scheduled";
  EXPECT_GE(s.polynomial_scheduled_at_step, 1);
  const fit::EffectSchedule& p = s.polynomial_schedule;
  ASSERT_EQ(p.input, "voltage");
  EXPECT_EQ(p.range[0], 0.0);
  EXPECT_EQ(p.range[1], 2.0);
  ASSERT_GE(p.slopes.size(), 4u) << "degree " << s.final_structure.degree;
  const auto show = [&](std::size_t j) {
    return "c" + std::to_string(j) + ": " + std::to_string(p.intercepts[j]) + " + " + std::to_string(p.slopes[j]) +
           " u, slope [" + std::to_string(p.slope_intervals[j][0]) + ", " + std::to_string(p.slope_intervals[j][1]) +
           "]";
  };
  std::printf("  scheduled baseline, degree %d: %s; %s\n", s.final_structure.degree, show(1).c_str(), show(3).c_str());
  // The raw SI coefficients' intercepts and slopes inside their intervals ...
  const double intercept[] = {0, kC1, 0, kC3}, slope[] = {0, kC1Slope, 0, kC3Slope};
  for (std::size_t j = 0; j < 4; ++j) {
    EXPECT_TRUE(Inside(p.slope_intervals[j], slope[j])) << show(j);
    EXPECT_TRUE(Inside(p.intercept_intervals[j], intercept[j])) << show(j);
  }
  for (std::size_t j = 4; j < p.slopes.size(); ++j) EXPECT_TRUE(Inside(p.slope_intervals[j], 0.0)) << show(j);
  // ... and the viscous slope's interval tight enough to mean something.
  EXPECT_LT(p.slope_intervals[1][1] - p.slope_intervals[1][0], 0.1 * kC1Slope) << show(1);
  // The report's parameters are the coefficients at the two ends.
  const int d = s.final_structure.degree;
  ASSERT_EQ(s.uncertainty.parameters.size(), static_cast<std::size_t>(2 * (d + 1)));
  EXPECT_EQ(s.uncertainty.parameters[1].name, "c1@voltage=0 V");
  EXPECT_EQ(s.uncertainty.parameters[d + 2].name, "c1@voltage=2 V");
  EXPECT_NEAR(s.uncertainty.parameters[d + 2].value, p.intercepts[1] + 2 * p.slopes[1], 1e-9 * kC1);
  // Unseen test rows: the scheduled law does much better than the baseline.
  EXPECT_LT(s.final.test.rmse, 0.5 * s.baseline.test.rmse);
  EXPECT_LT(s.final.test.rmse, 6.0);  // noise 5 N
}

// The stated rate over 20 seeds, fixed before the run as for the friction
// above: at least 16 of 20 for each of c1's and c3's slopes (P(< 16) = 0.3 %
// at a true rate of 0.95).
TEST(IdentifySchedule, CoefficientSlopeIntervalsCoverAtTheirStatedRate) {
  int c1 = 0, c3 = 0;
  for (unsigned seed = 200; seed < 220; ++seed) {
    const fit::IdentifySummary s = IdentifyBaseline(VoltageDamper(kC1Slope, kC3Slope, seed));
    const fit::EffectSchedule& p = s.polynomial_schedule;
    ASSERT_EQ(p.input, "voltage") << "seed " << seed;
    ASSERT_GE(p.slopes.size(), 4u) << "seed " << seed;
    c1 += p.slope_intervals[1][0] <= kC1Slope && kC1Slope <= p.slope_intervals[1][1];
    c3 += p.slope_intervals[3][0] <= kC3Slope && kC3Slope <= p.slope_intervals[3][1];
  }
  std::printf("  scheduled baseline, 95 %% slope intervals over 20 seeds: c1 %d, c3 %d\n", c1, c3);
  EXPECT_GE(c1, 16);
  EXPECT_GE(c3, 16);
}

// The same damper without a voltage dependence: the scheduled baseline is
// tried and refused (d + 1 more parameters for no gain).
TEST(IdentifySchedule, AFixedPolynomialIsNotScheduled) {
  const fit::IdentifySummary s = IdentifyBaseline(VoltageDamper(0, 0, 12));
  EXPECT_TRUE(testing_identify::Tried(s, "polynomial@voltage"));
  EXPECT_FALSE(s.final_structure.scheduled);
  EXPECT_TRUE(s.polynomial_schedule.input.empty());
}

// schedule_polynomial = false (--no-polynomial-schedule): not proposed.
TEST(IdentifySchedule, TheScheduledBaselineCanBeSwitchedOff) {
  const fit::IdentifySummary s = IdentifyBaseline(VoltageDamper(kC1Slope, kC3Slope, 13), false);
  EXPECT_FALSE(testing_identify::Tried(s, "polynomial@voltage"));
  EXPECT_FALSE(s.final_structure.scheduled);
}

}  // namespace
}  // namespace qcar
