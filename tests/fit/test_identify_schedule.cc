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

}  // namespace
}  // namespace qcar
