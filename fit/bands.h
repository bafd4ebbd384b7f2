#pragma once
// Confidence bands of a fitted polynomial and prediction intervals for new
// observations: MATLAB's predint 'functional' and 'observation' bounds.
//
// Definitions. With a(z) = [1, z, ..., z^degree] at z = (x - center)/scale
// and C the covariance of the scaled coefficients (model/component_model.h),
//   confidence (functional):  yhat(x) +- c sqrt(a^T C a)
//   prediction (observation): yhat(x) +- c sqrt(a^T C a + sigma^2 / w)
// for a new observation of weight w (w = 1/sigma_new^2 in the units the fit's
// weights were given in; 1 for an unweighted fit, as MATLAB assumes). The
// critical value c is
//   pointwise (MATLAB's default, simopt 'off'): Student's t quantile
//     t_{(1+level)/2}(dof): each x on its own is covered with probability level;
//   simultaneous confidence band: Working-Hotelling / Scheffe,
//     sqrt(p F_level(p, dof)): the whole true curve, at every x at once, lies
//     inside with probability >= level (p = estimated coefficients);
//   simultaneous prediction interval: Scheffe over the p coefficients and the
//     new observation's own error, sqrt((p + 1) F_level(p + 1, dof)): a new
//     observation lies inside with probability >= level wherever its x is
//     placed, even when x is chosen after seeing the fit. MATLAB's predint
//     uses p here, which does not carry this guarantee; ours is wider.
// Quantiles come from Boost.Math (exact to double precision).
//
// Method and accuracy. C comes from the triangular factor R of the weighted
// scaled design, C = sigma^2 (R^T R)^-1, by two triangular solves per column,
// never from the normal equations: its entries carry about cond(R) * 1e-16
// relative error (cond as in stats.cond, ~1e2 to 1e6 for degrees 1 to 10 on
// scaled data). The quadratic form a^T C a is summed in double-double, so no
// cancellation is added on top. On the NIST StRD sets the band at x = 0
// reproduces the certified standard deviation of B0 to 13.8 digits or more,
// Filip's degree 10 included
// (tests/fit/test_bands.cc). The bands are those of the fit's own model:
// under a robust fit (fit/robust.h) C and sigma are the robust ones.
//
// Through the origin and with a fixed intercept the constant is not
// estimated: its row and column of C are 0, so the confidence band has zero
// width at x = 0, where the model is exact by assumption.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/component_model.h"
#include "model/polynomial.h"

namespace qcar::fit {

enum class IntervalKind {
  kConfidence,  // of the fitted curve (MATLAB 'functional')
  kPrediction,  // of a new observation (MATLAB 'observation')
};

const char* ToString(IntervalKind kind);
// Parses "confidence" or "prediction"; throws std::invalid_argument otherwise.
IntervalKind ParseIntervalKind(const std::string& text);

struct IntervalOptions {
  IntervalKind kind = IntervalKind::kConfidence;
  double level = 0.95;       // in (0, 1)
  bool simultaneous = false;
  double new_weight = 1.0;   // prediction: weight of the new observation, > 0

  bool IsValid(std::string* error) const;
};

struct Interval {
  double x = 0;       // input units
  double fitted = 0;  // yhat(x), output units
  double low = 0;
  double high = 0;
};

// The covariance of the estimated scaled coefficients, sigma^2 (R^T R)^-1,
// from the upper-triangular factor R (p x p) of sqrt(W) A, where A's columns
// are z^first_power .. z^degree in that order (what FitPolynomial factors; any
// fit path that yields this factor can feed it). Returned (degree + 1)
// square, with zero rows and columns below first_power, exactly symmetric.
// Returns nothing when R is singular (rank deficient) or dof < 1.
std::optional<model::CoefficientUncertainty> UncertaintyFromFactor(const Eigen::MatrixXd& r_factor,
                                                                   int degree, int first_power,
                                                                   double sigma, int dof,
                                                                   const std::string& method);

// Standard errors and central t-intervals at `level` of the raw
// coefficients, from the scaled covariance carried to raw powers,
// T C T^T (model::ScaledToRawMatrix).
void RawCoefficientIntervals(const model::CoefficientUncertainty& uncertainty,
                             const model::Scaling& scaling, const std::vector<double>& coefficients,
                             double level, std::vector<double>* stderr_raw,
                             std::vector<std::array<double, 2>>* intervals);

// c above, for `parameters` estimated coefficients and `dof` degrees of freedom.
double CriticalValue(const IntervalOptions& options, int parameters, int dof);

// a^T C a at z: the variance of the fitted value (output unit^2).
double FittedVariance(const model::CoefficientUncertainty& uncertainty, double z);

// The intervals at each x (input units) of the polynomial with these scaled
// coefficients. Throws std::invalid_argument for invalid options or sizes
// that do not match the covariance.
std::vector<Interval> EvaluateIntervals(const std::vector<double>& scaled_coefficients,
                                        const model::Scaling& scaling,
                                        const model::CoefficientUncertainty& uncertainty,
                                        const std::vector<double>& x, const IntervalOptions& options);

// One line for people: "95 % pointwise confidence band of the fitted curve
// (t(297) = 1.968)".
std::string DescribeInterval(const IntervalOptions& options, int parameters, int dof);

}  // namespace qcar::fit
