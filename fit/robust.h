#pragma once
// Robust polynomial fits: iteratively reweighted least squares (IRLS) with
// Tukey's bisquare or Huber's weights, as MATLAB's robustfit computes them.
// Every step is a weighted fit of fit/polyfit.h: the steps by its plain QR
// (the weights need a few digits), the final one, with the converged
// weights, with its double-double refinement, so the coefficients are as
// accurate as those of a least-squares fit with the same weights.
//
// Method (MATLAB robustfit; DuMouchel & O'Brien 1989; Holland & Welsch 1977):
//  1. The least-squares fit with the prior weights w gives the start, the
//     residual SD s_ols and the leverages h_i = w_i a_i^T (A^T W A)^-1 a_i,
//     capped at 0.9999 and kept for all iterations.
//  2. Each step takes the adjusted residuals e_i = sqrt(w_i) r_i / sqrt(1 - h_i),
//     the robust scale s = MAD / 0.6745, the median of |e| after dropping the
//     p - 1 smallest (p = rank; those residuals are near zero by
//     construction), floored at 1e-6 times the SD of sqrt(w) y, and the
//     standardized u_i = e_i / (tuning s). The robust weights are
//       bisquare: (1 - u^2)^2 for |u| < 1, else 0      (tuning 4.685)
//       huber:    min(1, 1 / |u|)                       (tuning 1.345)
//     (both 95 % efficient at the normal), and the next fit uses the weights
//     w_i x robust_i in the same scaled variable as the start.
//  3. Converged when no coefficient moves by more than tolerance (sqrt(eps))
//     times the largest |coefficient| (the scaled ones, |z| <= 1, so all are
//     in output units; MATLAB compares each with itself), at most
//     max_iterations (50) steps.
// With prior weights e_i is the residual of the standardized variable
// sqrt(w) y, identically distributed under the model; MATLAB robustfit uses
// the raw residual there. With unit weights the two agree, and the result
// reproduces robustfit's documented example to its printed digits
// (tests/fit/test_robust.cc).
//
// Statistics of a robust fit:
//  - coefficients: the IRLS solution;
//  - stats.n, dof: the points of prior weight > 0 and n - p;
//  - stats.rmse: sigma below, the robust residual scale the bands use;
//  - stats.aic, bic: the Gaussian log-likelihood of those n points at the
//    variance sigma^2 (n - p) / n (SetInformationCriteria), so that degree
//    selection compares every degree on the same points (the final weighted
//    fits keep different points, and their own criteria would favour the
//    degree that rejects the most);
//  - stats.sse, sst, r2, adj_r2, error_pct, cv_rmse: those of the final
//    weighted least-squares fit, weights w x robust (what `qcar fit --w`
//    would print with those weights): how well the curve fits the points it
//    keeps;
//  - stats.stderr, ci95, the bands and `uncertainty`: C = sigma^2 (A^T W A)^-1
//    with the prior-weighted design of step 1 (as robustfit), and sigma
//    DuMouchel & O'Brien's estimate at the final residuals,
//      K sqrt(sum (1 - h_i) psi(u_i)^2 / (n - p)) tuning s / mean psi'(u_i),
//      K = 1 + (p / n) (1 - mean psi') / mean psi',
//    psi(u) = u weight(u) (Huber's 1981 sandwich with the leverage
//    correction); when every weight is 0 or 1 it is the RMSE of the kept
//    points. dof = n - p with n the points of prior weight > 0. MATLAB then
//    takes max(s_rob, sqrt((s_ols^2 p^2 + s_rob^2 n) / (p^2 + n))); qcar does
//    not, because under gross outliers that mix is dominated by the
//    outlier-inflated s_ols (x2.0 on average on the records of tests/fit/test_robust.cc,
//    whose robust bands then covered the truth 100 % of the time instead of
//    95 %). RobustSummary reports both s_ols and s_rob. psi' is taken
//    analytically (MATLAB differentiates numerically; they agree to ~1e-8).

#include <span>
#include <string>
#include <vector>

#include "fit/polyfit.h"

namespace qcar::fit {

enum class RobustWeightFunction { kBisquare, kHuber };

const char* ToString(RobustWeightFunction function);
// Parses "bisquare" or "huber"; throws std::invalid_argument otherwise.
RobustWeightFunction ParseRobustWeightFunction(const std::string& text);

struct RobustOptions {
  RobustWeightFunction weight_function = RobustWeightFunction::kBisquare;
  double tuning = 0;         // 0: the weight function's default (4.685 bisquare, 1.345 huber)
  int max_iterations = 50;
  double tolerance = 1.4901161193847656e-8;  // sqrt(double epsilon), as robustfit

  double Tuning() const;
  bool IsValid(std::string* error) const;
};

// The robust weight of a standardized residual u (u already divided by the
// tuning constant and the scale).
double RobustWeight(RobustWeightFunction function, double u);

// Fits one degree robustly. Arguments and errors as FitPolynomial (whose
// cross-validation setting applies to the final weighted fit, its weights
// held fixed). The result carries `robust` and `robust_weights`; when the
// data leave no degree of freedom or the design is rank deficient, the
// least-squares fit is returned instead, with a warning and no `robust`.
PolynomialFit FitRobustPolynomial(std::span<const double> x, std::span<const double> y,
                                  std::span<const double> w, const PolynomialFitOptions& options,
                                  const RobustOptions& robust);
inline PolynomialFit FitRobustPolynomial(const std::vector<double>& x, const std::vector<double>& y,
                                         const std::vector<double>& w, const PolynomialFitOptions& options,
                                         const RobustOptions& robust) {
  return FitRobustPolynomial(std::span<const double>(x), std::span<const double>(y), std::span<const double>(w),
                             options, robust);
}

}  // namespace qcar::fit
