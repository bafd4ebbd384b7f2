#pragma once
// Least-squares polynomial fitting, accurate to the last digit the data allow.
//
// Method. The fit is computed in a scaled variable z = (x - center) / scale,
// with center the midpoint of the data and scale the power of two at or above
// the half range, so |z| <= 1 and z is exact in double-double arithmetic. The
// weighted design [z^k] is factored once by Householder QR with column
// pivoting (rank revealing) in double precision. The normal equations are
// never formed. The double solution is then refined by corrected
// semi-normal equations (Björck): r = y - A a and g = A^T W r are computed in
// double-double arithmetic (QD library, ~32 digits) from the exact z, and
// R^T R d = g is solved with the double R factor. The fixed point is A^T W r = 0
// to double-double accuracy, so the factorization only has to be a good
// preconditioner: the iteration converges when cond(A)^2 * 1e-16 < 1, which
// holds for the scaled designs of degree <= 10. The refined coefficients are
// kept in double-double until they are expanded into raw powers of x.
//
// Accuracy. On the NIST StRD polynomial problems (Norris, Pontius, Filip,
// Wampler1-5, NoInt1-2) every certified coefficient is reproduced to a log
// relative error of about 14-15 (see README, "Accuracy"), beyond what a
// double-precision QR in the raw basis (7-10 digits on Filip and Wampler) can
// reach. Standard errors and statistics are computed in double precision from
// the same factorization; they carry 10 or more correct digits.
//
// Weights. w_i multiplies the squared residual: minimise sum w_i r_i^2, i.e.
// w_i = 1 / sigma_i^2 for independent errors of standard deviation sigma_i (as
// R's lm() and MATLAB's fit). Points with w_i = 0 do not count in n.
//
// Uncertainty. The covariance of the coefficients, the standard errors and
// the confidence and prediction bands come from the triangular factor of the
// weighted scaled design through fit/bands.h (one place for all fit paths).

#include <array>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/component_model.h"
#include "model/polynomial.h"

namespace qcar::fit {

struct PolynomialFitOptions {
  int degree = 1;  // 0..10

  // No constant term: the polynomial passes through (0, 0). R^2 is then the
  // uncentred 1 - SSE / sum w y^2, as NIST certifies for NoInt1/2.
  bool through_origin = false;

  // The constant term is fixed at this value (output units) and not
  // estimated. R^2 stays centred. Excludes through_origin.
  std::optional<double> fixed_intercept;

  // Contiguous folds for cross-validation (records are sequences, so random
  // folds would leak neighbours). 0 switches cross-validation off (cv_rmse is
  // NaN); otherwise 2..n.
  int cv_folds = 5;

  // Columns whose pivot falls below rank_tolerance times the largest pivot
  // are treated as dependent (rank deficiency).
  double rank_tolerance = 1e-13;

  // Corrected semi-normal refinement sweeps (0: plain double-precision QR).
  int max_refinement_iterations = 8;

  // Condition number of the scaled design above which a warning is issued.
  double ill_conditioning_threshold = 1e10;

  // The scaled variable to fit in, instead of the one chosen from the data
  // (the midpoint and the power of two at or above the half range). Its
  // scale must be a power of two, so that z stays exact; |z| <= 1 over the
  // data keeps the accuracy stated above. fit/robust.h fixes it so that every
  // reweighted fit shares one basis even when a weight drops an end point.
  std::optional<model::Scaling> scaling;

  bool IsValid(std::string* error) const;
};

struct PolynomialFit {
  int degree = 0;
  std::vector<double> coefficients;         // raw ascending powers of x
  model::Scaling scaling;
  std::vector<double> scaled_coefficients;  // ascending powers of z
  std::array<double, 2> domain{0, 0};       // [min, max] of x over points with w > 0
  model::FitStatistics stats;
  std::vector<std::string> warnings;
  int refinement_iterations = 0;  // sweeps performed
  bool refinement_converged = false;
  int distinct_x = 0;             // distinct x among points with w > 0, up to kDistinctCountCap
  // "qr-refined": FitPolynomial's QR and double-double refinement (or
  // FitPolynomialFrom's refinement); "orthogonal": fit/orthogonal.h's one
  // pass for every degree, double precision.
  std::string method = "qr-refined";
  // "orthogonal" only: a first-order bound on the rounding error that the
  // conversion from the orthogonal basis adds to each scaled coefficient
  // (absolute, z^0..z^degree; 0 for a constant that is not estimated).
  std::vector<double> conversion_error;

  // The upper-triangular factor R of sqrt(W) A, A's columns z^first_power ..
  // z^degree (R^T R = A^T W A), and the first power (1 through the origin or
  // with a fixed intercept, else 0): what the covariance and bands come from.
  Eigen::MatrixXd r_factor;
  int first_power = 0;
  // Covariance of scaled_coefficients and what the bands need (fit/bands.h);
  // none when rank deficient or dof = 0.
  std::optional<model::CoefficientUncertainty> uncertainty;

  // Set by FitRobustPolynomial (fit/robust.h): how the IRLS converged, and
  // the final robust weights, one per input point (0 where the prior weight
  // is 0). The weights used for `stats` are prior weight x robust weight.
  std::optional<model::RobustSummary> robust;
  std::vector<double> robust_weights;

  // Evaluates the fitted polynomial in the scaled form (the accurate one).
  double operator()(double x) const;
};

// Fits one degree. x, y (and w when given) must have equal sizes, hold only
// finite values, w >= 0. Throws std::invalid_argument for invalid options or
// arrays (the callers check data first and report file positions; this is the
// last line of defence), and when fewer than degree + 1 distinct x (fewer
// estimated coefficients when the intercept is fixed) carry weight.
// Spans, so that a caller's arrays (a script's numpy arrays) are read in
// place; the vector overload keeps braced lists working ({1, 2, 3}).
PolynomialFit FitPolynomial(std::span<const double> x, std::span<const double> y,
                            std::span<const double> w, const PolynomialFitOptions& options);
inline PolynomialFit FitPolynomial(const std::vector<double>& x, const std::vector<double>& y,
                                   const std::vector<double>& w, const PolynomialFitOptions& options) {
  return FitPolynomial(std::span<const double>(x), std::span<const double>(y), std::span<const double>(w), options);
}

// What FitPolynomialFrom starts from instead of factoring the data: the
// upper-triangular factor R of sqrt(W) A (A's columns z^first_power ..
// z^degree in the scaling the fit will choose, or options.scaling), a
// solution accurate enough for the refinement to converge (scaled
// coefficients z^0..z^degree; the constant is ignored when it is not
// estimated), and the cross-validated RMSE already computed for it.
// fit/orthogonal.h builds these for every degree in one pass.
struct FitStart {
  Eigen::MatrixXd r_factor;
  std::vector<double> scaled_coefficients;
  double cv_rmse = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> cv_warnings;
};

// FitPolynomial from a given factor and starting solution: the same
// double-double refinement, statistics and uncertainty, without the QR pass
// over the data. The factor only preconditions the refinement (see
// "Method"), so the result has FitPolynomial's accuracy when the refinement
// converges. Throws std::invalid_argument as FitPolynomial does, and when
// the start's sizes do not match options.degree or its factor is singular.
PolynomialFit FitPolynomialFrom(std::span<const double> x, std::span<const double> y,
                                std::span<const double> w, const PolynomialFitOptions& options,
                                const FitStart& start);

// -2 log L of n Gaussian residuals at the ML variance sse / n, as R's
// logLik() for lm: n (log 2 pi + 1 - log n + log sse) - sum log w. The one
// definition behind every AIC and BIC qcar reports (fits and both
// identification loops); criterion differences do not depend on sse's unit.
double GaussianMinusTwoLogLikelihood(double sse, int n, double log_weight_sum = 0);

// BIC = -2 log L + k log n, with k the estimated parameters (the variance
// included).
double GaussianBic(double sse, int n, int parameters, double log_weight_sum = 0);

// AIC and BIC at the ML variance, with k = coefficients + 1 (the variance
// counts). Sets stats->aic, bic.
void SetInformationCriteria(int n, int coefficients, double sse, double log_weight_sum,
                            model::FitStatistics* stats);

// Number of coefficients the fit estimates (degree + 1, less the constant when
// it is fixed or zero).
int EstimatedCoefficientCount(const PolynomialFitOptions& options);

// More distinct x values than any degree needs (degree 10 has 11
// coefficients): counts stop here, so that checking a record of 10^7 points
// does not sort it.
inline constexpr int kDistinctCountCap = 12;

// Returns the number of distinct values among x (where w > 0 when w is
// given), counted up to `cap`.
int CountDistinct(std::span<const double> x, std::span<const double> w,
                  int cap = std::numeric_limits<int>::max());
inline int CountDistinct(const std::vector<double>& x, const std::vector<double>& w,
                         int cap = std::numeric_limits<int>::max()) {
  return CountDistinct(std::span<const double>(x), std::span<const double>(w), cap);
}

}  // namespace qcar::fit
