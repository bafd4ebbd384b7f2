#pragma once
// Standard errors, intervals, correlations and identifiability flags for
// every parameter of a fitted law (polynomial and effects), at the optimum.
//
// Method. Let J be the Jacobian of the residuals on the rows the law was
// fitted on, e the residuals, n rows, k free parameters. The parameters are
// first rescaled so that each column of J has unit norm (D = diag(1/|J_j|)),
// which keeps the conditioning independent of units. The bread
// B = (J^T J)^+ is computed as ceres::Covariance's DENSE_SVD would on J
// (directions with eigenvalue below 1e-14 of the largest are dropped, and a
// parameter in such a direction gets no standard error: flag
// "unidentifiable"), but from the SVD of J's k x k R factor, which has J's
// singular values and right vectors: J is never stored. The rows of J come
// from one forward sweep (fit/joint_fit.h, ForEachResidualRow) and are
// reduced to R by a blocked Householder QR as they arrive, and the meat
// below is accumulated in the same sweep, so time is O(n k^2) and memory
// O(k^2 + L k) besides the residuals, whatever the bandwidth L.
//
// Residual-autocorrelation correction. Residuals of a time record are
// rarely white, and sigma^2 (J^T J)^-1 then understates the variance
// (by about (1 + rho)/(1 - rho) for an AR(1) residual with lag-1
// correlation rho and slowly varying regressors). The covariance used is
// therefore the Newey-West (1987) sandwich
//   C = n/(n - k) B S B,  S = sum_i e_i^2 j_i j_i^T
//       + sum_{l=1..L} (1 - l/(L+1)) sum_i e_i e_{i-l} (j_i j_{i-l}^T + j_{i-l} j_i^T),
// with the pairs (i, i - l) taken only between consecutive samples of one
// segment, and the bandwidth L by Andrews' (1991) AR(1) plug-in rule for the
// Bartlett kernel, L = ceil(1.1447 (alpha n)^(1/3)),
// alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2), rho the residuals' lag-1
// autocorrelation (clamped to [0, 0.99]; L <= n/4). For white residuals it
// reduces to the usual heteroscedasticity-consistent (HC1) covariance, which
// equals sigma^2 (J^T J)^-1 in expectation. With `autocorrelation = false`
// the classical sigma^2 (J^T J)^+ with sigma^2 = SSE/(n - k) is used.
//
// Intervals: value +- t_{0.975}(n - k) stderr. A parameter at one of its
// bounds (within 1e-9 of the box width) is held there while the others'
// covariance is computed (its Jacobian column left out); it has no symmetric
// interval: its interval is one-sided, [bound, bound + t_{0.95} s] into the
// box, s its standard error were it free (flag "at_bound").
//
// The polynomial is reported by its raw SI coefficients c0..cd (the fit's
// scaled coefficients carried across by model::ScaledToRawMatrix, with their
// covariance T C T^T); a scheduled polynomial by its raw coefficients at
// both ends of the scheduling input, "c0@voltage=0 V", ... Flags: "at_bound", "unidentifiable" (no standard
// error), "rel_stderr_gt_1" (stderr > |value|: not distinguished from zero),
// "corr>0.99:NAME" (|correlation| above `correlation_limit` with NAME), and
// "degree_at_maximum" on the highest coefficient when the caller says the
// degree was chosen at the largest one tried.

#include <array>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/record.h"

namespace qcar::fit {

struct UncertaintyOptions {
  double level = 0.95;
  bool autocorrelation = true;     // Newey-West correction (above); false: classical
  double correlation_limit = 0.99;
  bool degree_at_maximum = false;  // flag the top coefficient

  bool IsValid(std::string* error) const;
};

struct ParameterEstimate {
  std::string name, unit;  // SI
  double value = 0;
  double stderr_si = 0;    // NaN: none (unidentifiable, or at a bound)
  std::array<double, 2> interval{};  // at `level`; one-sided at a bound
  std::vector<std::string> flags;
};

struct ParameterUncertainty {
  std::vector<ParameterEstimate> parameters;  // c0..cd, then each effect's, in the law's order
  std::vector<std::vector<double>> correlation;  // same order; NaN rows/columns for no stderr
  int bandwidth = 0;           // Newey-West lags L (0: classical)
  double residual_rho = 0;     // lag-1 autocorrelation of the residuals
  double variance_ratio = 1;   // median over parameters of corrected / classical variance
  std::string method;          // one line for reports
};

// `parameters` must be the law's optimum on `rows` (ascending). Throws
// std::invalid_argument for invalid options or sizes.
ParameterUncertainty EstimateUncertainty(const ModelStructure& structure, const std::vector<double>& parameters,
                                         const Record& record, const std::vector<int>& rows,
                                         const UncertaintyOptions& options);

}  // namespace qcar::fit
