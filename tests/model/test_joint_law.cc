// The joint law in the component model file (version 6): a round trip bit
// for bit, the monomial basis, the evaluator against a hand evaluation, its
// linear continuation outside the box, and bad files rejected naming the
// file and the field.

#include <cmath>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "model/component_model.h"
#include "model/error.h"
#include "model/joint_law.h"
#include "tests/model/joint_law_test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;

// The hand evaluation of testing_joint::JointDamper's joint term.
double HandJoint(double v, double d) {
  const double zv = (v - 0.1) / 0.5, zd = (d - 0.01) / 0.05;
  return 300 * zv * zd + 800 * zd - 150 * zv * zv * zd;
}

TEST(JointLawFile, RoundTripsBitForBit) {
  const ComponentModel m = testing_joint::JointDamper();
  const std::string text = ComponentModelText(m, "joint.json");
  const json document = json::parse(text);
  EXPECT_EQ(document["version"], 6);
  const ComponentModel back = ComponentModelFromJson(document, "joint.json");
  ASSERT_TRUE(back.joint.has_value());
  EXPECT_EQ(back.joint->monomials, m.joint->monomials);
  EXPECT_EQ(back.joint->scaled_coefficients, m.joint->scaled_coefficients);
  EXPECT_EQ(back.joint->regressors[1].role, "displacement");
  EXPECT_EQ(back.joint->regressors[1].center, 0.01);
  EXPECT_EQ(back.joint->regressors[1].domain[1], 0.2);
  EXPECT_EQ(back.joint->ci95[2][0], -156.0);
  EXPECT_EQ(ComponentModelText(back, "joint.json"), text);
  // One-input evaluation refuses: the law needs its other regressors.
  EXPECT_THROW(EvaluateModel(back, 0.1), InputError);
}

TEST(JointLawFile, MonomialsAreEveryTermWithAnotherRegressor) {
  // Two regressors, total degree 2: (0,1), (1,1), (0,2) -- not (1,0), (2,0).
  const auto two = JointMonomials(2, 2);
  ASSERT_EQ(two.size(), 3u);
  EXPECT_EQ(two[0], (std::vector<int>{0, 1}));
  EXPECT_EQ(two[1], (std::vector<int>{1, 1}));
  EXPECT_EQ(two[2], (std::vector<int>{0, 2}));
  // Total degree d in two regressors: (d+1)(d+2)/2 monomials less the d + 1 pure ones.
  for (int d = 1; d <= kMaxJointDegree; ++d) {
    EXPECT_EQ(static_cast<int>(JointMonomials(2, d).size()), (d + 1) * (d + 2) / 2 - (d + 1));
  }
  // Three regressors, degree 1: the two others alone.
  EXPECT_EQ(JointMonomials(3, 1).size(), 2u);
}

TEST(JointLawTerm, EqualsAHandEvaluationInsideAndContinuesLinearlyOutside) {
  const JointLaw law = *testing_joint::JointDamper().joint;
  const JointTerm polynomial(law, "joint.json", Extrapolation::kPolynomial);
  const JointTerm linear(law, "joint.json", Extrapolation::kLinear);
  for (double v : {-1.5, -0.3, 0.0, 0.4, 1.9}) {
    for (double d : {-0.15, 0.0, 0.07}) {
      EXPECT_NEAR(polynomial(d, v), HandJoint(v, d), 1e-9 * (1 + std::abs(HandJoint(v, d))));
      EXPECT_NEAR(linear(d, v), HandJoint(v, d), 1e-9 * (1 + std::abs(HandJoint(v, d))));
      EXPECT_NEAR(EvaluateJointLaw(law, {v, d}), HandJoint(v, d), 1e-9 * (1 + std::abs(HandJoint(v, d))));
    }
  }
  // Outside in d (d = 0.5 > 0.2): value and slope at the box's face, by hand.
  const double v = 0.6, d = 0.5, face = 0.2;
  const double zv = (v - 0.1) / 0.5;
  const double slope_d = (300 * zv + 800 - 150 * zv * zv) / 0.05;  // dJ/dd
  EXPECT_NEAR(linear(d, v), HandJoint(v, face) + slope_d * (d - face), 1e-9 * std::abs(HandJoint(v, face)));
  EXPECT_NEAR(polynomial(d, v), HandJoint(v, d), 1e-9 * std::abs(HandJoint(v, d)));
  // Outside in both: from the corner (2, 0.2) with the gradient there.
  const double v2 = 2.5, d2 = 0.3;
  const double zc = (2.0 - 0.1) / 0.5, zdc = (0.2 - 0.01) / 0.05;
  const double dv = (300 * zdc - 300 * zc * zdc) / 0.5;  // dJ/dv at the corner
  const double dd = (300 * zc + 800 - 150 * zc * zc) / 0.05;
  EXPECT_NEAR(linear(d2, v2), HandJoint(2.0, 0.2) + dv * (v2 - 2.0) + dd * (d2 - 0.2), 1e-8 * std::abs(HandJoint(2.0, 0.2)));
  EXPECT_TRUE(linear.Contains(0.0, 0.0));
  EXPECT_FALSE(linear.Contains(0.5, 0.0));
}

TEST(JointLawTerm, RefusesAnAccelerationRegressorNamingTheField) {
  JointLaw law = *testing_joint::JointDamper().joint;
  law.regressors[1].role = "acceleration";
  law.regressors[1].unit = "m/s^2";
  try {
    JointTerm term(law, "accel.json", Extrapolation::kPolynomial);
    FAIL() << "an acceleration regressor was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "accel.json");
    EXPECT_EQ(e.field(), "joint.regressors[1].role");
  }
}

// Each edit of a good file and the field the error must name.
TEST(JointLawFile, BadFilesAreRejectedNamingTheField) {
  const json good = ToJson(testing_joint::JointDamper());
  struct Case {
    const char* what;
    std::function<void(json&)> edit;
    std::string field;
  };
  const std::vector<Case> cases = {
      {"unknown version", [](json& j) { j["version"] = 8; }, "version"},
      {"joint missing", [](json& j) { j.erase("joint"); }, "joint"},
      {"joint in version 3", [](json& j) { j["version"] = 3; j.erase("effects"); }, "joint"},
      {"unknown role", [](json& j) { j["joint"]["regressors"][1]["role"] = "jerk"; }, "joint.regressors[1].role"},
      {"first regressor not the input",
       [](json& j) { std::swap(j["joint"]["regressors"][0], j["joint"]["regressors"][1]); }, "joint.regressors[0].role"},
      {"wrong unit", [](json& j) { j["joint"]["regressors"][1]["unit"] = "mm"; }, "joint.regressors[1].unit"},
      {"zero scale", [](json& j) { j["joint"]["regressors"][0]["scale"] = 0; }, "joint.regressors[0].scale"},
      {"domain reversed", [](json& j) { j["joint"]["regressors"][1]["domain"] = {1, -1}; }, "joint.regressors[1].domain"},
      {"pure input monomial", [](json& j) { j["joint"]["monomials"][1] = {2, 0}; }, "joint.monomials[1]"},
      {"monomial too long", [](json& j) { j["joint"]["monomials"][0] = {1, 1, 0}; }, "joint.monomials[0]"},
      {"above total degree", [](json& j) { j["joint"]["monomials"][0] = {3, 1}; }, "joint.monomials[0]"},
      {"duplicate monomial", [](json& j) { j["joint"]["monomials"][2] = {1, 1}; }, "joint.monomials[2]"},
      {"coefficients short", [](json& j) { j["joint"]["scaled_coefficients"].erase(0); }, "joint.scaled_coefficients"},
      {"coefficient not finite", [](json& j) { j["joint"]["scaled_coefficients"][0] = nullptr; }, "joint.scaled_coefficients[0]"},
      {"unknown field", [](json& j) { j["joint"]["extra"] = 1; }, "joint.extra"},
      {"negative exponent", [](json& j) { j["joint"]["monomials"][0][0] = -1; }, "joint.monomials[0][0]"},
  };
  for (const Case& c : cases) {
    json bad = good;
    c.edit(bad);
    try {
      ComponentModelFromJson(bad, "bad.json");
      ADD_FAILURE() << c.what << ": accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "bad.json") << c.what;
      EXPECT_EQ(e.field(), c.field) << c.what << ": " << e.what();
    }
  }
}

}  // namespace
}  // namespace qcar::model
