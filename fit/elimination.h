#pragma once
// Backward elimination after a step of the identification loop
// (fit/identify.h): what the step just added stays in, everything else is
// tried out. The step's added term is known by what it is, not by where it
// sits: a new effect is last, but a generalization takes the place of the
// effect it generalizes (bouc_wen where hysteresis was), a schedule
// or lag move adds no effect at all, so every effect is tried after it.

#include <vector>

#include "fit/identify.h"

namespace qcar::fit {

// The term a step added, which its elimination does not take out.
struct AddedTerm {
  // The effect the step added, generalized or scheduled (its position in
  // the law's effects); -1 when the move added no effect (a polynomial
  // schedule, the lag). Neither it nor, with `effect_schedule`, its
  // schedule is tried out.
  int effect = -1;
  bool effect_schedule = false;      // the move scheduled `effect`
  bool polynomial_schedule = false;  // the move was the scheduled baseline
  bool lag = false;                  // the move was the scheduling input's lag
};

// BackwardEliminate (fit/identify.h) with `added` kept in place of "the last
// effect": every other effect, schedule and the lag is tried, by the same
// rule. BackwardEliminate(s, p, r, o) is this with {effect = last}.
Elimination BackwardEliminateAfter(const ModelStructure& structure, const std::vector<double>& parameters,
                                   const Record& record, const IdentifyOptions& options, const AddedTerm& added);

}  // namespace qcar::fit
