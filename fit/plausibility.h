#pragma once
// Physical signs and ranges of the effects' parameters, per component. A
// candidate effect that improves the fit only with values outside them (a
// negative stiffness on a damper, a damper with a large inertia, negative
// friction) is not added: the loop reports it as structure left unexplained,
// with what it would have needed (fit/identify.h).
//
// Rules (SI; "force range" is the record's output range, "peak rate" the
// largest |dx/dt|):
//   spring, damper, tire: coulomb_friction.force >= 0, hysteresis.force >= 0
//     (friction dissipates: it opposes the motion);
//   spring, tire: rate_dependence.coefficient >= 0 (no negative damping);
//   damper: position_dependence.stiffness >= 0 (a gas charge pushes the rod
//     out; a negative stiffness would make the damper a source);
//   damper: rate_dependence.coefficient (an inertia, kg, on a velocity
//     input) at most 10 % of the force range at the peak rate: a damper's
//     fluid and rod inertia is a small term, never the main one.
//   generic: no rule.
// The effect headers' bounds already hold most signs for the fit; these rules
// state them per component and add the ranges that bounds cannot.

#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/refusal.h"
#include "model/effects/effect.h"

namespace qcar::fit {

// Empty when `parameters` (the effect's, SI) are plausible for the record's
// component; else what is wrong, e.g. "position_dependence.stiffness =
// -2746 N/m: a negative stiffness on a damper".
std::string Implausibility(const EffectInstance& effect, const double* parameters,
                           const model::effects::RecordTraits& traits);

// The same check as values: each parameter outside its rule, with the rule's
// range (empty when plausible).
std::vector<NeededValue> ImplausibleValues(const EffectInstance& effect, const double* parameters,
                                           const model::effects::RecordTraits& traits);

// The rules for a component, one line each (for reports).
std::vector<std::string> PlausibilityRules(model::ComponentKind component);

}  // namespace qcar::fit
