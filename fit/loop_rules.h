#ifndef QCAR_FIT_LOOP_RULES_H_
#define QCAR_FIT_LOOP_RULES_H_

// The acceptance rule and the residual summary both system-level loops use
// (fit/system_identify.h, the oscillator; fit/rig_identify.h, the quarter car
// on a rig), so that "a change is taken" means the same in both.
//
// A change qualifies when its training BIC is lower by more than
// min_delta_bic AND its held-out error is lower by at least min_improvement
// (a fraction). The second condition is there because the residual of a
// simulation is not white: BIC alone counts every sample as independent
// evidence and would take changes worth 0.1 %.

#include <vector>

#include "fit/diagnostics.h"

namespace qcar::fit {

struct ChangeRule {
  double min_delta_bic = 10;
  double min_improvement = 0.02;

  // delta_bic (if not null) receives reference - candidate (positive: better).
  bool Qualifies(double reference_bic, double candidate_bic, double reference_holdout, double candidate_holdout,
                 double* delta_bic) const {
    const double d = reference_bic - candidate_bic;
    if (delta_bic) *delta_bic = d;
    return d > min_delta_bic && candidate_holdout < (1 - min_improvement) * reference_holdout;
  }
};

struct ResidualSummary {
  WhitenessTest whiteness;
  DominantFrequency peak;
  double rms = 0;  // the residual's unit
};

// Ljung-Box whiteness of one contiguous residual, its RMS and the
// periodogram peak of its longest power-of-two prefix (dt: sample period).
ResidualSummary SummarizeResidual(const std::vector<double>& residual, double dt, const WhitenessOptions& whiteness);

}  // namespace qcar::fit

#endif  // QCAR_FIT_LOOP_RULES_H_
