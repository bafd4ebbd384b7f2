#include "fit/robust.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "fit/bands.h"

namespace qcar::fit {
namespace {

constexpr double kMaxLeverage = 0.9999;  // as robustfit: keeps 1 / sqrt(1 - h) finite
constexpr double kMadToSigma = 0.6745;   // MAD of a standard normal
constexpr double kTinyScale = 1e-6;      // scale floor, relative to the SD of sqrt(w) y

// psi'(u) for psi(u) = u weight(u).
double PsiDerivative(RobustWeightFunction function, double u) {
  if (std::fabs(u) >= 1) return 0;
  if (function == RobustWeightFunction::kHuber) return 1;
  const double u2 = u * u;
  return (1 - u2) * (1 - 5 * u2);
}

// The median of |e| without its p - 1 smallest entries, / 0.6745.
double MadSigma(std::vector<double> magnitudes, int p) {
  std::sort(magnitudes.begin(), magnitudes.end());
  const std::size_t skip = static_cast<std::size_t>(std::max(1, p) - 1);
  const std::size_t count = magnitudes.size() - std::min(skip, magnitudes.size());
  if (count == 0) return 0;
  const std::size_t mid = skip + count / 2;
  const double median = count % 2 == 1 ? magnitudes[mid] : 0.5 * (magnitudes[mid - 1] + magnitudes[mid]);
  return median / kMadToSigma;
}

// What every step needs of the points with prior weight > 0.
struct Points {
  std::vector<std::size_t> index;   // into the input arrays
  std::vector<double> sqrt_w;
  std::vector<double> adjustment;   // 1 / sqrt(1 - h)
  std::vector<double> one_minus_h;
};

Points WeightedPoints(std::span<const double> x, std::span<const double> w, const PolynomialFit& start) {
  Points points;
  const int p = static_cast<int>(start.r_factor.rows());
  const auto upper = start.r_factor.triangularView<Eigen::Upper>();
  Eigen::VectorXd a(p);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    if (wi == 0) continue;
    const double z = start.scaling.ToScaled(x[i]);
    double power = start.first_power == 0 ? 1.0 : z;
    for (int j = 0; j < p; ++j) {
      a(j) = power;
      power *= z;
    }
    upper.transpose().solveInPlace(a);  // R^T v = a: h = w |v|^2
    const double h = std::min(kMaxLeverage, wi * a.squaredNorm());
    points.index.push_back(i);
    points.sqrt_w.push_back(std::sqrt(wi));
    points.adjustment.push_back(1 / std::sqrt(1 - h));
    points.one_minus_h.push_back(1 - h);
  }
  return points;
}

// Adjusted residuals e_i = sqrt(w_i) r_i / sqrt(1 - h_i) of `fit`.
std::vector<double> AdjustedResiduals(const Points& points, std::span<const double> x,
                                      std::span<const double> y, const PolynomialFit& fit) {
  std::vector<double> e(points.index.size());
  for (std::size_t k = 0; k < e.size(); ++k) {
    const std::size_t i = points.index[k];
    e[k] = points.sqrt_w[k] * (y[i] - fit(x[i])) * points.adjustment[k];
  }
  return e;
}

std::vector<double> Magnitudes(const std::vector<double>& e) {
  std::vector<double> magnitudes(e.size());
  std::transform(e.begin(), e.end(), magnitudes.begin(), [](double v) { return std::fabs(v); });
  return magnitudes;
}

double LargestMagnitude(const std::vector<double>& v) {
  double largest = 0;
  for (double value : v) largest = std::max(largest, std::fabs(value));
  return largest;
}

}  // namespace

const char* ToString(RobustWeightFunction function) {
  return function == RobustWeightFunction::kBisquare ? "bisquare" : "huber"; }

RobustWeightFunction ParseRobustWeightFunction(const std::string& text) {
  if (text == "bisquare") return RobustWeightFunction::kBisquare;
  if (text == "huber") return RobustWeightFunction::kHuber;
  throw std::invalid_argument("unknown robust weight function '" + text + "' (use bisquare or huber)");
}

double RobustOptions::Tuning() const {
  if (tuning > 0) return tuning;
  return weight_function == RobustWeightFunction::kBisquare ? 4.685 : 1.345;
}

bool RobustOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(tuning >= 0) || !std::isfinite(tuning)) return fail("the tuning constant must be > 0 (0: default)");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(tolerance > 0 && tolerance < 1)) return fail("the tolerance must be in (0, 1)");
  return true;
}

double RobustWeight(RobustWeightFunction function, double u) {
  const double a = std::fabs(u);
  if (function == RobustWeightFunction::kHuber) return a <= 1 ? 1.0 : 1.0 / a;
  if (a >= 1) return 0.0;
  const double t = 1 - a * a;
  return t * t;
}

PolynomialFit FitRobustPolynomial(std::span<const double> x, std::span<const double> y,
                                  std::span<const double> w, const PolynomialFitOptions& options,
                                  const RobustOptions& robust) {
  std::string error;
  if (!robust.IsValid(&error)) throw std::invalid_argument("invalid robust options: " + error);
  // The steps need a few digits of the weights, not sixteen of the
  // coefficients: plain QR, no cross-validation. The final fit below is the
  // full one.
  PolynomialFitOptions step_options = options;
  step_options.cv_folds = 0;
  step_options.max_refinement_iterations = 0;
  PolynomialFit start = FitPolynomial(x, y, w, step_options);
  if (!start.uncertainty) {
    start = FitPolynomial(x, y, w, options);
    start.warnings.push_back("robust fit skipped at degree " + std::to_string(options.degree) +
                             ": it needs full rank and a degree of freedom; this is the least-squares fit");
    return start;
  }
  step_options.scaling = start.scaling;  // one basis for every step (see PolynomialFitOptions)

  const Points points = WeightedPoints(x, w, start);
  const int n = static_cast<int>(points.index.size());
  const int p = start.stats.rank;
  const double tuning = robust.Tuning();

  // The scale floor: 1e-6 times the SD of sqrt(w) y (robustfit's tiny_s).
  double mean = 0, square = 0;
  for (int k = 0; k < n; ++k) mean += points.sqrt_w[k] * y[points.index[k]];
  mean /= n;
  for (int k = 0; k < n; ++k) square += std::pow(points.sqrt_w[k] * y[points.index[k]] - mean, 2);
  double tiny_scale = n > 1 ? kTinyScale * std::sqrt(square / (n - 1)) : 0;
  if (!(tiny_scale > 0)) tiny_scale = 1;

  std::vector<double> robust_weight(n, 1.0), combined(x.size(), 0.0);
  PolynomialFit current = start;
  model::RobustSummary summary;
  for (int iteration = 1; iteration <= robust.max_iterations; ++iteration) {
    const std::vector<double> e = AdjustedResiduals(points, x, y, current);
    const double scale = std::max(MadSigma(Magnitudes(e), p), tiny_scale);
    for (int k = 0; k < n; ++k) {
      robust_weight[k] = RobustWeight(robust.weight_function, e[k] / (tuning * scale));
      combined[points.index[k]] = points.sqrt_w[k] * points.sqrt_w[k] * robust_weight[k];
    }
    PolynomialFit next;
    try {
      next = FitPolynomial(x, y, combined, step_options);
    } catch (const std::invalid_argument& failure) {
      throw std::invalid_argument(std::string("robust fit, iteration ") + std::to_string(iteration) +
                                  ": the weights leave too few points: " + failure.what());
    }
    std::vector<double> change(next.scaled_coefficients.size());
    for (std::size_t j = 0; j < change.size(); ++j) {
      change[j] = next.scaled_coefficients[j] - current.scaled_coefficients[j];
    }
    const double size =
        std::max(LargestMagnitude(next.scaled_coefficients), LargestMagnitude(current.scaled_coefficients));
    current = std::move(next);
    summary.iterations = iteration;
    if (LargestMagnitude(change) <= robust.tolerance * size) {
      summary.converged = true;
      break;
    }
  }
  PolynomialFitOptions final_options = options;
  final_options.scaling = start.scaling;
  PolynomialFit fit = FitPolynomial(x, y, combined, final_options);

  // DuMouchel & O'Brien's sigma at the final residuals.
  const std::vector<double> e = AdjustedResiduals(points, x, y, fit);
  const double mad_scale = MadSigma(Magnitudes(e), p);
  const double scale = std::max(mad_scale, tiny_scale);
  const double tolerance = robust.tolerance;
  const bool zero_or_one = std::all_of(robust_weight.begin(), robust_weight.end(),
                                       [&](double v) { return v < tolerance || v > 1 - tolerance; });
  double robust_sigma = std::numeric_limits<double>::quiet_NaN();
  if (zero_or_one) {
    double sse = 0;
    int kept = 0;
    for (int k = 0; k < n; ++k) {
      if (robust_weight[k] > 1 - tolerance) {
        sse += e[k] * e[k] * points.one_minus_h[k];  // e^2 (1 - h) = w r^2
        ++kept;
      }
    }
    if (kept > p) robust_sigma = std::sqrt(sse / (kept - p));
  } else {
    double mean_derivative = 0, psi_squares = 0;
    for (int k = 0; k < n; ++k) {
      const double u = e[k] / (tuning * scale);
      const double psi = u * RobustWeight(robust.weight_function, u);
      mean_derivative += PsiDerivative(robust.weight_function, u);
      psi_squares += points.one_minus_h[k] * psi * psi;
    }
    mean_derivative /= n;
    if (mean_derivative > 0) {
      const double k_factor = 1 + (static_cast<double>(p) / n) * (1 - mean_derivative) / mean_derivative;
      robust_sigma = k_factor * std::sqrt(psi_squares / (n - p)) * tuning * scale / mean_derivative;
    }
  }
  const double ols_sigma = start.stats.rmse;
  double sigma = robust_sigma;
  if (!std::isfinite(robust_sigma)) {
    sigma = ols_sigma;
    fit.warnings.push_back("the robust scale could not be estimated (too few points carry weight); "
                           "intervals use the least-squares RMSE");
  }

  // Degrees are compared on the same points: every point of prior weight > 0
  // at the robust variance (see fit/robust.h, "Statistics").
  double log_weight_sum = 0;
  for (int k = 0; k < n; ++k) log_weight_sum += 2 * std::log(points.sqrt_w[k]);
  fit.stats.n = n;
  fit.stats.dof = n - p;
  fit.stats.rmse = sigma;
  if (sigma > 0) SetInformationCriteria(n, p, sigma * sigma * (n - p), log_weight_sum, &fit.stats);

  const std::string method = std::string("robust (") + ToString(robust.weight_function) + ")";
  fit.uncertainty = UncertaintyFromFactor(start.r_factor, options.degree, start.first_power, sigma, n - p, method);
  if (fit.uncertainty) {
    RawCoefficientIntervals(*fit.uncertainty, fit.scaling, fit.coefficients, 0.95, &fit.stats.stderr_raw,
                            &fit.stats.ci95);
  }
  fit.r_factor = start.r_factor;
  fit.domain = start.domain;
  fit.distinct_x = start.distinct_x;

  summary.method = ToString(robust.weight_function);
  summary.tuning = tuning;
  summary.scale = mad_scale;
  summary.ols_sigma = ols_sigma;
  summary.robust_sigma = robust_sigma;
  summary.sigma = sigma;
  summary.max_iterations = robust.max_iterations;
  summary.tolerance = robust.tolerance;
  summary.points = n;
  summary.min_weight = n > 0 ? *std::min_element(robust_weight.begin(), robust_weight.end()) : 1.0;
  for (double v : robust_weight) {
    summary.downweighted += v < 0.5;
    summary.rejected += v == 0;
  }
  if (!summary.converged) {
    fit.warnings.push_back("robust fit at degree " + std::to_string(options.degree) + " did not converge in " +
                           std::to_string(robust.max_iterations) + " iterations");
  }
  fit.robust = summary;
  fit.robust_weights.assign(x.size(), 0.0);
  for (int k = 0; k < n; ++k) fit.robust_weights[points.index[k]] = robust_weight[k];
  return fit;
}

}  // namespace qcar::fit
