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
#include <optional>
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
  int distinct_x = 0;             // distinct x values among points with w > 0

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
PolynomialFit FitPolynomial(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& w, const PolynomialFitOptions& options);

// AIC and BIC from the Gaussian log-likelihood at the ML variance sse / n,
// as R's logLik() for lm: 0.5 sum log w - 0.5 n (log 2 pi + 1 - log n +
// log sse), with k = coefficients + 1 (the variance counts). Sets stats->aic, bic.
void SetInformationCriteria(int n, int coefficients, double sse, double log_weight_sum,
                            model::FitStatistics* stats);

// Number of coefficients the fit estimates (degree + 1, less the constant when
// it is fixed or zero).
int EstimatedCoefficientCount(const PolynomialFitOptions& options);

// Returns the number of distinct values among x (where w > 0 when w is given).
int CountDistinct(const std::vector<double>& x, const std::vector<double>& w);

}  // namespace qcar::fit
