// LawImplausibility (fit/plausibility.h): the whole law is judged at one fit,
// so a move that is better only by pushing an effect already in the law past
// its rules is refused. The limits are worked out here from the rules as
// README states them (friction force >= 0; a damper's inertia force at the
// peak rate <= 10 % of the force range), not read from the rule table.

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/effect_model.h"
#include "fit/plausibility.h"
#include "model/effects/registry.h"

namespace qcar {
namespace {

model::effects::RecordTraits DamperTraits() {
  model::effects::RecordTraits traits;
  traits.component = model::ComponentKind::kDamper;
  traits.input = model::Dimension::kVelocity;
  traits.has_time = true;
  traits.has_motion = true;
  traits.y_min = -1000, traits.y_max = 1000;  // N: a 2000 N range
  traits.rate_scale = 20;                     // m/s^2 peak acceleration
  return traits;
}

// Degree 1, then coulomb_friction (force, smoothing) and rate_dependence
// (coefficient): parameters c0, c1, F, v_s, b.
fit::ModelStructure FrictionAndInertia(const model::effects::RecordTraits& traits) {
  fit::ModelStructure law;
  law.degree = 1;
  law.scaling = {0, 1};
  law.effects.push_back(fit::MakeEffectInstance(*model::effects::FindEffectType("coulomb_friction"), traits));
  law.effects.push_back(fit::MakeEffectInstance(*model::effects::FindEffectType("rate_dependence"), traits));
  return law;
}

TEST(LawImplausibility, NamesTheFirstEffectPastItsRuleAndSkipsTheOneAsked) {
  const auto traits = DamperTraits();
  const fit::ModelStructure law = FrictionAndInertia(traits);
  ASSERT_EQ(law.ParameterCount(), 5);
  // The inertia limit: 10 % of 2000 N at 20 m/s^2 = 10 kg.
  const std::vector<double> plausible = {0, 1500, 40, 0.02, 9.9};
  EXPECT_EQ(fit::LawImplausibility(law, plausible, -1, traits), "");

  const std::vector<double> heavy = {0, 1500, 40, 0.02, 10.1};
  std::vector<fit::NeededValue> needed;
  const std::string why = fit::LawImplausibility(law, heavy, -1, traits, &needed);
  EXPECT_NE(why.find("rate_dependence.coefficient"), std::string::npos) << why;
  ASSERT_EQ(needed.size(), 1u);
  EXPECT_EQ(needed[0].value, 10.1);
  EXPECT_NEAR(needed[0].plausible[1], 10.0, 1e-12);
  // Skipping the inertia (the candidate's own effect, judged apart) leaves a plausible law.
  EXPECT_EQ(fit::LawImplausibility(law, heavy, 1, traits), "");

  // A negative friction comes first in the law's order.
  const std::vector<double> both = {0, 1500, -5, 0.02, 10.1};
  EXPECT_NE(fit::LawImplausibility(law, both, -1, traits).find("negative friction"), std::string::npos);
  EXPECT_NE(fit::LawImplausibility(law, both, 0, traits).find("rate_dependence"), std::string::npos);

  // The same values on a generic component break no rule.
  auto generic = traits;
  generic.component = model::ComponentKind::kGeneric;
  EXPECT_EQ(fit::LawImplausibility(law, both, -1, generic), "");
}

}  // namespace
}  // namespace qcar
