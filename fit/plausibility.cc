#include "fit/plausibility.h"

#include <cmath>
#include <cstdio>
#include <functional>

namespace qcar::fit {
namespace {

using model::ComponentKind;
using model::effects::RecordTraits;

struct Rule {
  std::vector<ComponentKind> components;
  std::string type, parameter;
  // The largest plausible |value| for a positive value (infinity: no limit).
  std::function<double(const RecordTraits&)> upper;
  bool non_negative;
  std::string statement, violation;
};

const std::vector<Rule>& Rules() {
  const auto unlimited = [](const RecordTraits&) { return INFINITY; };
  static const std::vector<Rule> rules = {
      {{ComponentKind::kSpring, ComponentKind::kDamper, ComponentKind::kTire}, "coulomb_friction", "force", unlimited,
       true, "coulomb_friction.force >= 0 (friction opposes the motion)", "negative friction"},
      {{ComponentKind::kSpring, ComponentKind::kDamper, ComponentKind::kTire}, "coulomb_sign", "force", unlimited,
       true, "coulomb_sign.force >= 0 (friction opposes the motion)", "negative friction"},
      {{ComponentKind::kSpring, ComponentKind::kDamper, ComponentKind::kTire}, "hysteresis", "force", unlimited, true,
       "hysteresis.force >= 0 (friction opposes the motion)", "negative friction"},
      {{ComponentKind::kSpring, ComponentKind::kTire}, "rate_dependence", "coefficient", unlimited, true,
       "rate_dependence.coefficient >= 0 (no negative damping)", "negative damping"},
      {{ComponentKind::kDamper}, "position_dependence", "stiffness", unlimited, true,
       "position_dependence.stiffness >= 0 (no negative stiffness on a damper)", "a negative stiffness on a damper"},
      {{ComponentKind::kDamper}, "rate_dependence", "coefficient",
       [](const RecordTraits& r) { return 0.1 * r.YRange() / std::max(r.rate_scale, 1e-300); }, true,
       "rate_dependence.coefficient (inertia) >= 0 and its force at the peak rate <= 10 % of the force range",
       "a large inertia on a damper"},
  };
  return rules;
}

bool Covers(const Rule& rule, ComponentKind kind) {
  for (ComponentKind c : rule.components) {
    if (c == kind) return true;
  }
  return false;
}

// Every parameter of `effect` outside a rule of the record's component, with
// the rule it breaks.
struct Breach {
  const Rule* rule;
  std::size_t parameter;
  double limit;
};
std::vector<Breach> Breaches(const EffectInstance& effect, const double* parameters, const RecordTraits& traits) {
  std::vector<Breach> breaches;
  for (const Rule& rule : Rules()) {
    if (rule.type != effect.type() || !Covers(rule, traits.component)) continue;
    for (std::size_t j = 0; j < effect.parameters.size(); ++j) {
      // A scheduled effect's parameters are named "force@voltage=0 V", ...:
      // the rule holds at both ends of the range.
      const std::string& name = effect.parameters[j].name;
      if (name != rule.parameter && name.rfind(rule.parameter + "@", 0) != 0) continue;
      const double v = parameters[j], limit = rule.upper(traits);
      if ((rule.non_negative && v < 0) || v > limit) breaches.push_back({&rule, j, limit});
    }
  }
  return breaches;
}

}  // namespace

std::string Implausibility(const EffectInstance& effect, const double* parameters, const RecordTraits& traits) {
  std::string text;
  for (const Breach& b : Breaches(effect, parameters, traits)) {
    const Rule& rule = *b.rule;
    const std::string& name = effect.parameters[b.parameter].name;
    const std::string& unit = effect.parameters[b.parameter].unit;
    const double v = parameters[b.parameter];
    char line[320];
    if (v > b.limit) {
      std::snprintf(line, sizeof line, "%s.%s = %.4g %s: %s (plausible up to %.4g %s)", rule.type.c_str(),
                    name.c_str(), v, unit.c_str(), rule.violation.c_str(), b.limit, unit.c_str());
    } else {
      std::snprintf(line, sizeof line, "%s.%s = %.4g %s: %s", rule.type.c_str(), name.c_str(), v, unit.c_str(),
                    rule.violation.c_str());
    }
    text += (text.empty() ? "" : "; ") + std::string(line);
  }
  return text;
}

std::vector<NeededValue> ImplausibleValues(const EffectInstance& effect, const double* parameters,
                                           const RecordTraits& traits) {
  std::vector<NeededValue> values;
  for (const Breach& b : Breaches(effect, parameters, traits)) {
    const model::effects::ParameterSpec& p = effect.parameters[b.parameter];
    values.push_back({b.rule->type + "." + p.name, p.unit, parameters[b.parameter],
                      {b.rule->non_negative ? 0.0 : -INFINITY, b.limit}});
  }
  return values;
}

std::vector<std::string> PlausibilityRules(ComponentKind component) {
  std::vector<std::string> lines;
  for (const Rule& rule : Rules()) {
    if (Covers(rule, component)) lines.push_back(rule.statement);
  }
  return lines;
}

}  // namespace qcar::fit
