// The joint law in several regressors (fit/joint_law_fit.h,
// fit/identify_joint.h) on damper records generated here, with a known
// truth: F = 1500 v + 20000 d + e d v + noise, v = dd/dt of a two-tone
// stroke d(t). With e != 0 the law has a cross term no one-input law with
// effects can hold; with e = 0 it is a polynomial in v plus
// position_dependence, which the loop holds already.

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/identify.h"
#include "fit/identify_joint.h"
#include "fit/joint_law_fit.h"
#include "fit/record.h"
#include "tests/fit/joint_test_util.h"

namespace qcar::fit {
namespace {

constexpr double kSigma = 5.0;  // N

double Truth(double v, double d, double cross) { return 1500 * v + 20000 * d + cross * d * v; }

// The record the truth above gives (tests/fit/joint_test_util.h: the same
// samples and noise as this file's generator before it was shared).
Record DamperRecord(double cross, unsigned seed) {
  return testing_joint::TwoToneDamperRecord(cross, 0, kSigma, seed);
}

JointLawOptions Displacement() {
  JointLawOptions o;
  o.roles = {"displacement"};
  return o;
}

TEST(JointLawFit, RecoversALawWithACrossTerm) {
  const double cross = 60000;
  const Record record = DamperRecord(cross, 1);
  const JointLawFit fit = FitJointLaw(record, Displacement());
  EXPECT_EQ(fit.law.total_degree, 2);  // the truth's; BIC over 1..4
  ASSERT_EQ(fit.law.regressors.size(), 2u);
  // The scaled cross coefficient: d v = (cd + sd zd)(cv + sv zv) holds
  // zv zd with weight cross * sd * sv. Within 4 standard errors.
  const auto& rv = fit.law.regressors[0];
  const auto& rd = fit.law.regressors[1];
  std::size_t m = 0;
  while (m < fit.law.monomials.size() && fit.law.monomials[m] != std::vector<int>{1, 1}) ++m;
  ASSERT_LT(m, fit.law.monomials.size());
  const double expected = cross * rd.scale * rv.scale;
  const double estimate = fit.law.scaled_coefficients[m];
  const double se = fit.law.stderr_scaled[m];
  ASSERT_TRUE(std::isfinite(se));
  EXPECT_NEAR(estimate, expected, 4 * se) << "se " << se;
  EXPECT_LT(fit.law.ci95[m][0], expected);
  EXPECT_GT(fit.law.ci95[m][1], expected);
  // The whole law against the truth over the stroke (not just the term).
  const std::vector<double> predicted = PredictJointLaw(fit, record);
  double worst = 0;
  for (int i = 0; i < record.size(); ++i) {
    const auto& s = record.samples[i];
    worst = std::max(worst, std::abs(predicted[i] - Truth(s.x, s.displacement, cross)));
  }
  EXPECT_LT(worst, kSigma);  // the estimation error, well under the noise
  // The residual is the noise: RMSE within 5 % of sigma.
  EXPECT_NEAR(std::sqrt(fit.sse / fit.dof), kSigma, 0.05 * kSigma);
  // Every coefficient has an interval and the correlation is a correlation.
  ASSERT_EQ(fit.uncertainty.parameters.size(), fit.values.size());
  for (std::size_t j = 0; j < fit.values.size(); ++j) {
    EXPECT_TRUE(std::isfinite(fit.uncertainty.parameters[j].stderr_si)) << fit.uncertainty.parameters[j].name;
    EXPECT_NEAR(fit.uncertainty.correlation[j][j], 1.0, 1e-12);
  }
}

TEST(JointLawFit, RefusesARegressorTheRecordLacks) {
  RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  for (int i = 0; i < 200; ++i) {
    in.x.push_back(std::sin(0.1 * i));
    in.y.push_back(2 * std::sin(0.1 * i));
  }
  const Record record = BuildRecord(in, RecordOptions{});  // no time, no displacement
  EXPECT_THROW(FitJointLaw(record, Displacement()), std::invalid_argument);
  JointLawOptions acceleration;
  acceleration.roles = {"acceleration"};
  EXPECT_THROW(FitJointLaw(record, acceleration), std::invalid_argument);
  JointLawOptions itself;
  itself.roles = {"velocity"};  // the input
  EXPECT_THROW(FitJointLaw(record, itself), std::invalid_argument);
}

// The loop (one-input law, position_dependence allowed: the closest effect
// it has) against the joint law, by the loop's own rule on the model rows.
// The loop is limited to position_dependence to keep the test short; with
// every effect it could only do better, which would only make the second
// case easier, and the first case's truth has no other effect to find.
IdentifyOptions LoopOptions() {
  IdentifyOptions o;
  o.allowed = {"position_dependence"};
  o.threads = 1;
  return o;
}

TEST(IdentifyJointLaw, ChosenWhenTheTruthHasACrossTerm) {
  const Record record = DamperRecord(60000, 2);
  const IdentifyOptions options = LoopOptions();
  const IdentifySummary loop = Identify(record, options);
  const JointLawIdentification joint = IdentifyJointLaw(record, nullptr, loop, Displacement(), options);
  EXPECT_TRUE(joint.chosen) << joint.reason;
  // And it is better where no choice looked: the test rows.
  EXPECT_LT(joint.test_score.rmse, 0.9 * loop.final.test.rmse);
  EXPECT_NEAR(joint.test_score.rmse, kSigma, 0.15 * kSigma);
}

TEST(IdentifyJointLaw, NotChosenWhenTheTruthHasNone) {
  const Record record = DamperRecord(0, 3);
  const IdentifyOptions options = LoopOptions();
  const IdentifySummary loop = Identify(record, options);
  ASSERT_EQ(loop.effects_added.size(), 1u);  // the loop holds the truth: position_dependence
  const JointLawIdentification joint = IdentifyJointLaw(record, nullptr, loop, Displacement(), options);
  EXPECT_FALSE(joint.chosen) << joint.reason;
}

}  // namespace
}  // namespace qcar::fit
