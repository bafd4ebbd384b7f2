#pragma once
// Is a candidate's gain really in the variable it claims (time), or would a
// memoryless function of the input explain it as well?
//
// Why: a record's segments often differ in input range (a dyno run at rising
// amplitudes, one segment per amplitude). A shape the polynomial cannot take
// (orifice damping c v|v| against odd powers) then leaves a different
// residual in each segment, and a force scale that changes over the test
// (drift) mimics it. The held-out blocks lie inside the same segments, so the
// imitation also validates. Here the residual and the candidate's regressor
// are both taken relative to their means within narrow bins of the input:
// that projects out every function of the input alone, to the bins'
// resolution. What the regressor still explains after that is evidence for
// time; if it no longer earns its BIC, the gain was a shape error.
//
// Method: equal-count bins of the rows sorted by input (at least 20 rows per
// bin, at most `max_bins`), within-bin centring of both series (the
// Frisch-Waugh form of a regression on the bin indicators), then the
// one-regressor least-squares gain, scored by fit::Bic with the bin means
// counted as parameters.

#include <vector>

namespace qcar::fit {

struct InputShapeNull {
  int bins = 0;
  double delta_bic = 0;  // BIC(bins only) - BIC(bins + regressor): > 0 favours the regressor
};

// rows: the rows to use (indices into the three series, same length).
InputShapeNull GainBeyondInputShape(const std::vector<double>& input, const std::vector<double>& residual,
                                    const std::vector<double>& regressor, const std::vector<int>& rows,
                                    int max_bins = 64);

}  // namespace qcar::fit
