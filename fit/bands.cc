#include "fit/bands.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>
#include <boost/math/distributions/fisher_f.hpp>
#include <boost/math/distributions/students_t.hpp>

#include "model/double_double.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Student's t quantile with probability (1 + level)/2 below it.
double StudentT(double level, int dof) {
  const boost::math::students_t distribution(static_cast<double>(dof));
  return boost::math::quantile(boost::math::complement(distribution, (1 - level) / 2));
}

// sqrt(k F_level(k, dof)): the Scheffe multiplier for k dimensions.
double Scheffe(double level, int k, int dof) {
  const boost::math::fisher_f distribution(static_cast<double>(k), static_cast<double>(dof));
  return std::sqrt(k * boost::math::quantile(distribution, level));
}

}  // namespace

const char* ToString(IntervalKind kind) {
  return kind == IntervalKind::kConfidence ? "confidence" : "prediction";
}

IntervalKind ParseIntervalKind(const std::string& text) {
  if (text == "confidence") return IntervalKind::kConfidence;
  if (text == "prediction") return IntervalKind::kPrediction;
  throw std::invalid_argument("unknown interval '" + text + "' (use confidence or prediction)");
}

bool IntervalOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(level > 0 && level < 1)) return fail("the level must be in (0, 1), e.g. 0.95");
  if (!(new_weight > 0 && std::isfinite(new_weight))) return fail("the new observation's weight must be > 0");
  return true;
}

std::optional<model::CoefficientUncertainty> UncertaintyFromFactor(const Eigen::MatrixXd& r_factor,
                                                                   int degree, int first_power,
                                                                   double sigma, int dof,
                                                                   const std::string& method) {
  const int p = static_cast<int>(r_factor.rows());
  if (r_factor.cols() != p || p + first_power != degree + 1) {
    throw std::invalid_argument("the factor is not (degree + 1 - first_power) square");
  }
  if (dof < 1 || !(sigma >= 0) || !std::isfinite(sigma)) return std::nullopt;
  for (int j = 0; j < p; ++j) {
    if (!(std::fabs(r_factor(j, j)) > 0) || !std::isfinite(r_factor(j, j))) return std::nullopt;
  }
  // (R^T R)^-1 = R^-1 R^-T: solve R^T v = e_j, then R c = v, column by column.
  const auto upper = r_factor.triangularView<Eigen::Upper>();
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(p, p);
  upper.transpose().solveInPlace(inverse);
  upper.solveInPlace(inverse);
  model::CoefficientUncertainty uncertainty;
  uncertainty.covariance.assign(degree + 1, std::vector<double>(degree + 1, 0.0));
  const double variance = sigma * sigma;
  for (int j = 0; j < p; ++j) {
    for (int k = 0; k <= j; ++k) {
      // The two triangles agree to rounding; their mean is exactly symmetric.
      const double value = variance * 0.5 * (inverse(j, k) + inverse(k, j));
      uncertainty.covariance[first_power + j][first_power + k] = value;
      uncertainty.covariance[first_power + k][first_power + j] = value;
    }
  }
  for (int j = 0; j < p; ++j) {
    if (!std::isfinite(inverse(j, j))) return std::nullopt;
  }
  uncertainty.parameters = p;
  uncertainty.dof = dof;
  uncertainty.sigma = sigma;
  uncertainty.method = method;
  return uncertainty;
}

void RawCoefficientIntervals(const model::CoefficientUncertainty& uncertainty,
                             const model::Scaling& scaling, const std::vector<double>& coefficients,
                             double level, std::vector<double>* stderr_raw,
                             std::vector<std::array<double, 2>>* intervals) {
  const int m = static_cast<int>(uncertainty.covariance.size());
  if (static_cast<int>(coefficients.size()) != m) {
    throw std::invalid_argument("coefficients and covariance differ in size");
  }
  const auto t_rows = model::ScaledToRawMatrix(m - 1, scaling);
  Eigen::MatrixXd t(m, m), c(m, m);
  for (int r = 0; r < m; ++r) {
    for (int k = 0; k < m; ++k) {
      t(r, k) = t_rows[r][k];
      c(r, k) = uncertainty.covariance[r][k];
    }
  }
  const Eigen::MatrixXd raw = t * c * t.transpose();
  const double quantile = StudentT(level, uncertainty.dof);
  stderr_raw->assign(m, kNaN);
  intervals->assign(m, {kNaN, kNaN});
  for (int k = 0; k < m; ++k) {
    (*stderr_raw)[k] = std::sqrt(std::max(raw(k, k), 0.0));
    (*intervals)[k] = {coefficients[k] - quantile * (*stderr_raw)[k],
                       coefficients[k] + quantile * (*stderr_raw)[k]};
  }
}

double CriticalValue(const IntervalOptions& options, int parameters, int dof) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (dof < 1 || parameters < 1) return kNaN;
  if (!options.simultaneous) return StudentT(options.level, dof);
  const int dimensions = parameters + (options.kind == IntervalKind::kPrediction ? 1 : 0);
  return Scheffe(options.level, dimensions, dof);
}

double FittedVariance(const model::CoefficientUncertainty& uncertainty, double z) {
  const int m = static_cast<int>(uncertainty.covariance.size());
  std::vector<double> powers(m);
  double power = 1;
  for (int k = 0; k < m; ++k) {
    powers[k] = power;
    power *= z;
  }
  // Summed in double-double: the terms of a quadratic form in monomials can
  // cancel by the condition number of C; the sum then adds no error of its own.
  dd_real sum = 0.0;
  for (int j = 0; j < m; ++j) {
    dd_real row = 0.0;
    for (int k = 0; k < m; ++k) row += dd_real::mul(uncertainty.covariance[j][k], powers[k]);
    sum += row * powers[j];
  }
  return std::max(to_double(sum), 0.0);
}

std::vector<Interval> EvaluateIntervals(const std::vector<double>& scaled_coefficients,
                                        const model::Scaling& scaling,
                                        const model::CoefficientUncertainty& uncertainty,
                                        const std::vector<double>& x, const IntervalOptions& options) {
  if (uncertainty.covariance.size() != scaled_coefficients.size()) {
    throw std::invalid_argument("the covariance does not match the coefficients");
  }
  const double critical = CriticalValue(options, uncertainty.parameters, uncertainty.dof);
  const double noise = options.kind == IntervalKind::kPrediction
                           ? uncertainty.sigma * uncertainty.sigma / options.new_weight
                           : 0.0;
  std::vector<Interval> intervals;
  intervals.reserve(x.size());
  for (double xi : x) {
    const double z = scaling.ToScaled(xi);
    const double fitted = model::EvaluatePolynomial(scaled_coefficients, z);
    const double half = critical * std::sqrt(FittedVariance(uncertainty, z) + noise);
    intervals.push_back({xi, fitted, fitted - half, fitted + half});
  }
  return intervals;
}

std::string DescribeInterval(const IntervalOptions& options, int parameters, int dof) {
  const double critical = CriticalValue(options, parameters, dof);
  char level[32], value[32];
  std::snprintf(level, sizeof level, "%.4g %%", 100 * options.level);
  std::snprintf(value, sizeof value, "%.4g", critical);
  std::string text = std::string(level) + (options.simultaneous ? " simultaneous " : " pointwise ");
  if (options.kind == IntervalKind::kConfidence) {
    text += "confidence band of the fitted curve";
  } else {
    char weight[32];
    std::snprintf(weight, sizeof weight, "%.6g", options.new_weight);
    text += std::string("prediction interval of a new observation of weight ") + weight;
  }
  const int dimensions = parameters + (options.kind == IntervalKind::kPrediction ? 1 : 0);
  text += options.simultaneous
              ? " (Scheffe, sqrt(" + std::to_string(dimensions) + " F(" + std::to_string(dimensions) +
                    ", " + std::to_string(dof) + ")) = " + value + ")"
              : " (t(" + std::to_string(dof) + ") = " + value + ")";
  return text;
}

}  // namespace qcar::fit
