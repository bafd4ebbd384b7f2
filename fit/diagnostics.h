#pragma once
// What a residual still holds: its correlation with each effect's signature,
// a whiteness test, and, when it is not white, where the structure is.
//
// Signatures (model/effects/*.h, kSignatureName) are correlated with the
// residual after the polynomial basis is projected out of them (the residual
// of a polynomial fit is already orthogonal to it), so a signature that a
// polynomial can mimic does not show up as a false lead.
//
// Whiteness: the Ljung-Box portmanteau test, Q = n (n + 2) sum_{k=1..h}
// r_k^2 / (n - k), with r_k the residual autocorrelation at lag k computed
// within segments (pairs across a segment boundary are skipped), against the
// chi-square distribution with h degrees of freedom (Boost.Math). The
// residual is called white when p > level (default level 0.01, i.e. whiteness
// is rejected at 99 % confidence). Default h = 20.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/record.h"

namespace qcar::fit {

struct WhitenessOptions {
  int lags = 20;
  double level = 0.01;
  bool IsValid(std::string* error) const;
};

struct WhitenessTest {
  double q = 0;       // Ljung-Box statistic
  int lags = 0;
  double p_value = 1;
  double level = 0.01;
  bool white = true;
};

WhitenessTest LjungBox(const std::vector<double>& residual, const std::vector<int>& segment_starts,
                       const WhitenessOptions& options);

struct SignatureCorrelation {
  std::string type;       // effect type
  std::string signature;  // what it was correlated with
  bool applicable = true;
  double correlation = 0;  // Pearson, with the polynomial projected out; NaN if not applicable
};

// Where structure is left: the residual's dominant frequency (periodogram of
// the longest segment, Hz; NaN without time) with its share of the residual
// power (within one bin of the peak), and the tenth of the input range
// (quantile bins) with the largest residual RMS, with its ratio to the
// overall RMS.
struct UnexplainedStructure {
  double dominant_frequency_hz = 0;
  double frequency_power_fraction = 0;
  double input_low = 0, input_high = 0;  // SI
  double range_rms_ratio = 0;
};

// The periodogram's peak of a uniformly sampled signal (mean removed): its
// frequency (Hz; NaN for fewer than 8 samples) and the share of the power
// within one bin of it.
struct DominantFrequency {
  double frequency_hz = std::numeric_limits<double>::quiet_NaN();
  double power_fraction = 0;
};
DominantFrequency FindDominantFrequency(const std::vector<double>& signal, double dt);

struct ResidualDiagnostics {
  WhitenessTest whiteness;
  std::vector<SignatureCorrelation> correlations;
  UnexplainedStructure where;
  double rms = 0;  // SI
};

// `baseline` is the polynomial (structure without effects) that the
// signatures needing a baseline force (lag, drift) are computed from.
ResidualDiagnostics DiagnoseResidual(const Record& record, const std::vector<double>& residual,
                                     const ModelStructure& baseline,
                                     const std::vector<double>& baseline_parameters,
                                     const WhitenessOptions& options);

}  // namespace qcar::fit
