#pragma once
// Pieces of fit/polyfit.cc that fit/orthogonal.cc shares, so that both fit
// paths choose the same scaling and folds, check inputs alike and derive
// the statistics from SSE, SST and the factor in one place. Not a public
// interface.

#include <string>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "fit/polyfit.h"
#include "model/polynomial.h"

namespace qcar::fit::internal {

// The midpoint of [lo, hi] (0 when not centred) and the power of two at or
// above the half range: z = (x - center) / scale is then exact in
// double-double and |z| <= 1.
model::Scaling ChooseScaling(double lo, double hi, bool centred);

// Column j of the design holds z^(first_power + j): 1 through the origin or
// with a fixed intercept, else 0.
int FirstPower(const PolynomialFitOptions& options);

// Contiguous fold f of n points: [FoldBegin(f), FoldBegin(f + 1)).
int FoldBegin(int n, int folds, int f);

// Throws std::invalid_argument for invalid options, sizes or values.
void CheckInputs(std::span<const double> x, std::span<const double> y,
                 std::span<const double> w, const PolynomialFitOptions& options);

// The warning when cross-validation has more folds than points.
std::string FoldsExceedPointsWarning(int folds, int n);

// What the statistics of one fit follow from.
struct FitSums {
  int n = 0;                  // points with w > 0
  bool centred = true;        // R^2 about the mean (else about 0)
  double sse = 0, sst = 0;
  double r2 = 0;              // 1 - sse / sst, computed by the caller to its own precision
  double log_weight_sum = 0;  // sum log w
  double y_max = 0;           // max |y|, for the SSE floor of AIC/BIC
};

// Sets fit->stats (n, dof, sse, sst, r2, error_pct, rmse, adj_r2, aic, bic,
// cond, stderr_raw, ci95; not rank or cv_rmse, which it reads or leaves),
// fit->first_power, fit->r_factor = r0 and fit->uncertainty (when
// full_rank), with the warnings these raise. fit->coefficients and
// fit->scaling must be set.
void SetStatistics(const FitSums& sums, const PolynomialFitOptions& options, const Eigen::MatrixXd& r0,
                   bool full_rank, PolynomialFit* fit);

}  // namespace qcar::fit::internal
