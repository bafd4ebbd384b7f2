#ifndef QCAR_FIT_GENERALIZATION_H_
#define QCAR_FIT_GENERALIZATION_H_

// The rule both identification loops (fit/identify.h, fit/system_identify.h)
// follow for an effect that generalizes another (bouc_wen of Dahl's
// hysteresis): it is tried only in place of that effect, started at its fit,
// so a general term never enters a law the special case did not first earn.

#include <string>

#include "model/effects/registry.h"

namespace qcar::fit {

// The position, found by `find(kind) -> int` (-1 when absent), of the effect
// that `kind` generalizes, or -1 when `kind` generalizes none. When `kind`
// generalizes an effect that is not there, clears *applicable and says why,
// naming `where` ("law", "model").
template <typename Find>
int GeneralizationTarget(int kind, const Find& find, const std::string& where, bool* applicable,
                         std::string* why_not) {
  const int special = model::effects::GeneralizedEffect(kind);
  const int replaces = special >= 0 ? find(special) : -1;
  if (*applicable && special >= 0 && replaces < 0) {
    *applicable = false;
    *why_not = "tried as the generalization of " + model::effects::EffectTypeName(special) + ", which is not in the " +
               where;
  }
  return replaces;
}

// The position, found by `find(kind) -> int`, of an effect in the law that
// generalizes `kind` at the same stage (bouc_wen for hysteresis), or -1. The
// component loop (fit/identify.h) does not try `kind` beside it: the general
// term already reaches the special case (Dahl is Bouc-Wen at nu = 1,
// beta_delta = 0), and a second hysteretic state of the special form is a
// different law the loop does not propose (on the `qcar bench` record it cost
// 5 s and was never taken). A refinement at another stage (polynomial_lag of
// lag) does not reach the special case, so it does not count.
template <typename Find>
int GeneralizedBy(int kind, const Find& find) {
  using model::effects::EffectStage;
  for (int general = 0; general < model::effects::kEffectCount; ++general) {
    if (model::effects::GeneralizedEffect(general) == kind && EffectStage(general) == EffectStage(kind) &&
        find(general) >= 0) {
      return find(general);
    }
  }
  return -1;
}

// A prefilter (polynomial_lag) acts on the polynomial before the additive
// terms; with none in the law it is the law of the filter it refines (lag),
// so it is not tried: clears *applicable and says why.
inline void RequireAdditiveForPrefilter(int kind, bool law_has_additive, bool* applicable, std::string* why_not) {
  if (*applicable && model::effects::EffectStage(kind) == model::effects::Stage::kPreFilter && !law_has_additive) {
    *applicable = false;
    *why_not = "no additive effect in the law: it would be the same law as " +
               model::effects::EffectTypeName(model::effects::GeneralizedEffect(kind));
  }
}

}  // namespace qcar::fit

#endif  // QCAR_FIT_GENERALIZATION_H_
