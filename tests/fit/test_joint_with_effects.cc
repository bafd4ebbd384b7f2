// The joint law with the loop's effects (fit/joint_with_effects.h, issue 12
// item 4) on damper records generated here with a known truth:
// F = 1500 v + 20000 d + e d v + f tanh(v / 0.02) + N(0, 5 N), v = dd/dt of a
// two-tone stroke d(t). With e != 0 and f != 0 neither the loop (a one-input
// law with effects: no cross term) nor the joint law alone (a polynomial:
// no sharp friction) holds the truth; together they do.

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/identify.h"
#include "fit/identify_joint.h"
#include "fit/joint_law_fit.h"
#include "fit/joint_with_effects.h"
#include "fit/record.h"
#include "tests/fit/joint_test_util.h"

namespace qcar::fit {
namespace {

constexpr double kSigma = 5.0;  // N

Record DamperRecord(double cross, double friction, unsigned seed) {
  return testing_joint::TwoToneDamperRecord(cross, friction, kSigma, seed);
}

IdentifyOptions LoopOptions() {
  IdentifyOptions o;
  o.allowed = {"coulomb_friction", "position_dependence"};
  o.threads = 1;
  return o;
}

JointLawOptions Displacement() {
  JointLawOptions o;
  o.roles = {"displacement"};
  return o;
}

double EffectParameter(const JointWithEffects& w, const std::string& type, int j) {
  for (std::size_t i = 0; i < w.structure.effects.size(); ++i) {
    if (w.structure.effects[i].type() == type) return w.parameters[w.structure.EffectOffset(static_cast<int>(i)) + j];
  }
  ADD_FAILURE() << type << " not in the combined law";
  return std::nan("");
}

// Tolerances fixed before the first run: the test RMSE within 15 % of the
// noise (as tests/fit/test_joint_law_fit.cc), better than each of the two
// laws alone by 10 % on the test rows, the friction within 10 % of 40 N and
// the scaled cross coefficient within 5 % of the truth's.
TEST(JointLawWithEffects, ChosenWhenTheTruthHasACrossTermAndAFriction) {
  const double cross = 60000, friction = 40;
  const Record record = DamperRecord(cross, friction, 7);
  const IdentifyOptions options = LoopOptions();
  const IdentifySummary loop = Identify(record, options);
  ASSERT_FALSE(loop.final_structure.effects.empty());
  const JointLawIdentification joint = IdentifyJointLaw(record, nullptr, loop, Displacement(), options);
  const JointWithEffects& w = joint.with_effects;
  ASSERT_TRUE(w.tried) << w.reason;
  EXPECT_TRUE(w.chosen) << w.reason;
  EXPECT_NEAR(w.test_score.rmse, kSigma, 0.15 * kSigma) << w.reason;
  EXPECT_LT(w.test_score.rmse, 0.9 * loop.final.test.rmse);
  EXPECT_LT(w.test_score.rmse, 0.9 * joint.test_score.rmse);
  EXPECT_NEAR(EffectParameter(w, "coulomb_friction", 0), friction, 0.1 * friction);
  // The loop's position_dependence (k d) is the joint law's d monomial: left out, not held twice.
  ASSERT_GE(loop.final_structure.Find(*model::effects::FindEffectType("position_dependence")), 0);
  EXPECT_EQ(w.held_by_joint, std::vector<std::string>{"position_dependence"});
  EXPECT_LT(w.structure.Find(*model::effects::FindEffectType("position_dependence")), 0);
  const auto& rv = w.law.regressors[0];
  const auto& rd = w.law.regressors[1];
  std::size_t m = 0;
  while (m < w.law.monomials.size() && w.law.monomials[m] != std::vector<int>{1, 1}) ++m;
  ASSERT_LT(m, w.law.monomials.size());
  const double expected = cross * rd.scale * rv.scale;  // d v holds zv zd with this weight
  EXPECT_NEAR(w.law.scaled_coefficients[m], expected, 0.05 * expected);
  // The parameters counted: the polynomial (the joint law's pure part), the effects, the joint monomials.
  EXPECT_EQ(w.parameter_count, w.structure.ParameterCount() + static_cast<int>(w.law.monomials.size()));
  EXPECT_EQ(w.structure.degree, w.law.total_degree);
  std::printf("  joint law with effects: %d rounds, test RMSE %.3f N (loop %.3f, joint alone %.3f), friction %.3f N, "
              "cross %.1f (truth %.1f)\n  %s\n",
              w.rounds, w.test_score.rmse, loop.final.test.rmse, joint.test_score.rmse,
              EffectParameter(w, "coulomb_friction", 0), w.law.scaled_coefficients[m], expected, w.reason.c_str());
}

// No cross term: the loop's law (friction and position_dependence) is the
// truth, and the joint terms do not earn their place on top of it.
TEST(JointLawWithEffects, NotChosenWhenTheTruthHasNoCrossTerm) {
  const Record record = DamperRecord(0, 40, 8);
  const IdentifyOptions options = LoopOptions();
  const IdentifySummary loop = Identify(record, options);
  const JointLawIdentification joint = IdentifyJointLaw(record, nullptr, loop, Displacement(), options);
  ASSERT_TRUE(joint.with_effects.tried) << joint.with_effects.reason;
  EXPECT_FALSE(joint.with_effects.chosen) << joint.with_effects.reason;
  EXPECT_FALSE(joint.chosen) << joint.reason;
  std::printf("  %s\n", joint.with_effects.reason.c_str());
}

// A loop's law with no effect, or with one that is not additive: not tried, and why.
TEST(JointLawWithEffects, NotTriedWithoutAnAdditiveEffect) {
  const Record record = DamperRecord(60000, 0, 9);
  IdentifyOptions options = LoopOptions();
  options.max_effects = 0;
  const IdentifySummary plain = Identify(record, options);
  const JointLawFit fit = FitJointLaw(record, Displacement());
  JointWithEffects w = FitJointLawWithEffects(record, nullptr, plain, fit, options);
  EXPECT_FALSE(w.tried);
  EXPECT_FALSE(w.chosen);
  EXPECT_NE(w.why_not.find("no effect"), std::string::npos) << w.why_not;
  EXPECT_TRUE(w.held_by_joint.empty());

  IdentifySummary lagged = plain;
  model::effects::RecordTraits traits = record.traits;
  lagged.final_structure.effects.push_back(MakeEffectInstance(*model::effects::FindEffectType("lag"), traits));
  lagged.final_parameters.push_back(0.01);
  w = FitJointLawWithEffects(record, nullptr, lagged, fit, options);
  EXPECT_FALSE(w.tried);
  EXPECT_NE(w.why_not.find("lag is not an additive term"), std::string::npos) << w.why_not;
}

}  // namespace
}  // namespace qcar::fit
