#include "fit/aux_use.h"

#include <algorithm>
#include <vector>

#include "model/effects/registry.h"

namespace qcar::fit {
namespace {

// Why the loop does not try effect `kind` on `record`, or "" when it does.
std::string WhyNotTried(int kind, const Record& record, const IdentifyOptions& options) {
  if (options.max_effects == 0) return "not tried (--max-effects 0)";
  const std::string type = model::effects::EffectTypeName(kind);
  if (!options.allowed.empty() && std::find(options.allowed.begin(), options.allowed.end(), type) == options.allowed.end()) {
    return "not in --effects";
  }
  std::string why;
  const bool applicable =
      model::effects::VisitEffect(kind, [&](auto e) { return decltype(e)::Applicable(record.traits, &why); });
  return applicable ? "" : "not applicable: " + why;
}

std::string WhyNotTried(const char* type, const Record& record, const IdentifyOptions& options) {
  return WhyNotTried(*model::effects::FindEffectType(type), record, options);
}

}  // namespace

std::string UnreadAuxReason(const std::string& role, const Record& record, const IdentifySettings& settings,
                            const IdentifyOptions& options) {
  std::vector<std::string> reasons;
  if (role == "displacement") {
    const bool velocity = record.traits.input == model::Dimension::kVelocity;
    std::vector<const char*> readers = {"position_dependence"};
    if (velocity) readers.insert(readers.end(), {"hysteresis", "bouc_wen"});
    for (const char* type : readers) {
      const std::string why = WhyNotTried(type, record, options);
      if (why.empty()) return "";
      reasons.push_back(std::string(type) + " is " + why);
    }
    if (std::find(settings.joint.begin(), settings.joint.end(), "displacement") != settings.joint.end()) return "";
    reasons.push_back(settings.joint.empty() ? "--joint not given" : "--joint does not name displacement");
  } else {
    if (options.max_effects == 0) {
      reasons.push_back("--max-effects 0 tries no move");
    } else {
      if (options.schedule_polynomial) return "";
      reasons.push_back("--no-polynomial-schedule");
      std::vector<std::string> effects;
      for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
        const std::string why = WhyNotTried(kind, record, options);
        if (why.empty()) return "";
        if (why != "not in --effects") effects.push_back(model::effects::EffectTypeName(kind) + " is " + why);
      }
      reasons.push_back("no effect to schedule" + (effects.empty() ? std::string(" in --effects") : ": "));
      for (std::size_t i = 0; i < effects.size(); ++i) reasons.back() += (i ? ", " : "") + effects[i];
    }
  }
  std::string text = "no part of this run reads the " + role + " (";
  for (std::size_t i = 0; i < reasons.size(); ++i) text += (i ? "; " : "") + reasons[i];
  return text + ")";
}

}  // namespace qcar::fit
