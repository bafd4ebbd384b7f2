#include "fit/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include <Eigen/Dense>
#include <boost/math/distributions/students_t.hpp>

#include "fit/joint_fit.h"
#include "fit/linear_terms.h"
#include "fit/streamed_qr.h"
#include "model/polynomial.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// (J^T J)^+ from R (J = Q R, k x k upper triangular: R^T R = J^T J), with
// the parameters in `held` constant: their columns are left out and their
// rows and columns of the result are 0. The same computation as
// ceres::Covariance's DENSE_SVD with null_space_rank = -1 on J (the
// singular values and right vectors of R are J's): V diag(1/sigma^2) V^T,
// with the singular values below sqrt(1e-14) of the largest (eigenvalues of
// J^T J below 1e-14 of the largest) dropped. False when R is not finite.
bool Bread(const Eigen::MatrixXd& r, const std::vector<int>& held, Eigen::MatrixXd* bread) {
  const int k = static_cast<int>(r.cols());
  std::vector<int> free_columns;
  for (int j = 0; j < k; ++j) {
    if (std::find(held.begin(), held.end(), j) == held.end()) free_columns.push_back(j);
  }
  *bread = Eigen::MatrixXd::Zero(k, k);
  const int m = static_cast<int>(free_columns.size());
  if (m == 0) return true;
  Eigen::MatrixXd reduced(r.rows(), m);
  for (int j = 0; j < m; ++j) reduced.col(j) = r.col(free_columns[j]);
  if (!reduced.allFinite()) return false;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(reduced, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sigma = svd.singularValues();
  Eigen::VectorXd inverse_squared = Eigen::VectorXd::Zero(sigma.size());
  const double min_ratio = std::sqrt(1e-14);
  for (Eigen::Index i = 0; i < sigma.size(); ++i) {
    if (!(sigma(0) > 0) || sigma(i) / sigma(0) < min_ratio) break;
    inverse_squared(i) = 1 / (sigma(i) * sigma(i));
  }
  const Eigen::MatrixXd out = svd.matrixV() * inverse_squared.asDiagonal() * svd.matrixV().transpose();
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) (*bread)(free_columns[i], free_columns[j]) = out(i, j);
  }
  return true;
}

// J's R factor and the Newey-West meat, accumulated over the rows as a
// forward sweep delivers them, in memory independent of n.
//
// R: a streamed tall-skinny QR of J (fit/streamed_qr.h).
//
// Meat: with g_r = e_r j_r at sample r (0 at samples not in the rows), the
// Bartlett-weighted sum sum_{|l| <= L} (1 - |l|/(L+1)) sum_r g_r g_{r-l}^T
// over pairs within one segment equals (1/(L+1)) sum_w G_w G_w^T, G_w the
// sum of g over the window of samples [w - L, w] of the segment, for every
// window end w from the segment's first sample to L past its last: a pair
// at distance l <= L shares L + 1 - l windows. So the meat costs O(k^2) per
// sample whatever L is. The running window sum is recomputed from the ring
// of the last L + 1 g's every L + 1 samples, so its rounding does not grow.
class SandwichAccumulator {
 public:
  SandwichAccumulator(int k, int lags) : k_(k), lags_(lags), ring_(static_cast<std::size_t>(lags + 1) * k, 0.0),
                                         window_(Eigen::VectorXd::Zero(k)), meat_(Eigen::MatrixXd::Zero(k, k)),
                                         qr_(k) {}

  // A sample of the segment; `gradient` null for a sample not in the rows.
  void Sample(double residual, const double* gradient) {
    if (gradient) std::copy(gradient, gradient + k_, qr_.NextRow());
    double* slot = ring_.data() + static_cast<std::size_t>(at_) * k_;
    Eigen::Map<Eigen::VectorXd> g(slot, k_);
    window_ -= g;  // the g leaving the window (0 until L + 1 samples are in)
    if (gradient) {
      g = residual * Eigen::Map<const Eigen::VectorXd>(gradient, k_);
    } else {
      g.setZero();
    }
    window_ += g;
    at_ = (at_ + 1) % (lags_ + 1);
    if (at_ == 0) window_ = Eigen::Map<const Eigen::MatrixXd>(ring_.data(), k_, lags_ + 1).rowwise().sum();
    meat_.selfadjointView<Eigen::Lower>().rankUpdate(window_);
  }
  // After a segment's last sample: the windows that reach past it.
  void EndSegment() {
    for (int t = 0; t < lags_; ++t) Sample(0, nullptr);
    std::fill(ring_.begin(), ring_.end(), 0.0);
    window_.setZero();
    at_ = 0;
  }
  Eigen::MatrixXd R() { return qr_.R(); }
  Eigen::MatrixXd Meat() const {
    Eigen::MatrixXd full = meat_.selfadjointView<Eigen::Lower>();
    return full / (lags_ + 1.0);
  }

 private:
  int k_, lags_;
  std::vector<double> ring_;  // the last L + 1 g's, column after column
  int at_ = 0;
  Eigen::VectorXd window_;
  Eigen::MatrixXd meat_;      // lower triangle
  internal::StreamedQr qr_;
};

// Andrews' AR(1) plug-in bandwidth for the Bartlett kernel.
int AndrewsBandwidth(double rho, int n) {
  const double r = std::clamp(rho, 0.0, 0.99);
  const double alpha = 4 * r * r / ((1 - r) * (1 - r) * (1 + r) * (1 + r));
  const double lags = std::ceil(1.1447 * std::cbrt(alpha * n));
  return static_cast<int>(std::min<double>(lags, std::max(0, n / 4)));
}

std::string PowerUnit(const std::string& output, const std::string& input, int power) {
  if (power == 0) return output;
  std::string unit = output;
  unit += '/';
  const bool compound = input.find('/') != std::string::npos;
  if (compound) unit += '(';
  unit += input;
  if (compound) unit += ')';
  if (power > 1) unit.append("^").append(std::to_string(power));
  return unit;
}

}  // namespace

bool UncertaintyOptions::IsValid(std::string* error) const {
  if (!(level > 0 && level < 1)) {
    if (error) *error = "interval level must be in (0, 1)";
    return false;
  }
  if (!(correlation_limit > 0 && correlation_limit <= 1)) {
    if (error) *error = "correlation limit must be in (0, 1]";
    return false;
  }
  return true;
}

ParameterUncertainty EstimateUncertainty(const ModelStructure& structure, const std::vector<double>& parameters,
                                         const Record& record, const std::vector<int>& rows,
                                         const UncertaintyOptions& options) {
  return EstimateUncertaintyWithLinearTerms(structure, parameters, record, rows, options, LinearTerms{});
}

ParameterUncertainty EstimateUncertaintyWithLinearTerms(const ModelStructure& structure,
                                                        const std::vector<double>& parameters, const Record& record,
                                                        const std::vector<int>& rows, const UncertaintyOptions& options,
                                                        const LinearTerms& linear) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  const int k_law = structure.ParameterCount();
  const int q = static_cast<int>(linear.values.size());
  const int k = k_law + q;
  const int n = static_cast<int>(rows.size());
  if (static_cast<int>(parameters.size()) != k_law) throw std::invalid_argument("EstimateUncertainty: wrong size");
  if (linear.names.size() != linear.values.size() || linear.units.size() != linear.values.size() ||
      linear.columns.size() != static_cast<std::size_t>(q) * record.samples.size()) {
    throw std::invalid_argument("EstimateUncertainty: wrong size of the linear terms");
  }
  // The linear terms' part of the force at sample s.
  const auto linear_force = [&](int s) {
    double sum = 0;
    for (int m = 0; m < q; ++m) sum += linear.columns[static_cast<std::size_t>(s) * q + m] * linear.values[m];
    return sum;
  };
  ParameterUncertainty out;

  // Names, units, bounds, in the law's order (polynomial raw SI coefficients first).
  const std::string in_unit = record.traits.InputSi(), out_unit = record.traits.OutputSi();
  std::vector<double> lower(static_cast<std::size_t>(k), -std::numeric_limits<double>::infinity());
  std::vector<double> upper(static_cast<std::size_t>(k), std::numeric_limits<double>::infinity());
  const int d = structure.degree;
  // A scheduled polynomial: its coefficients at both ends of the scheduling
  // input, "c0@voltage=0 V", ..., each block in raw coefficients.
  const int blocks = structure.scheduled ? 2 : 1;
  for (int b = 0; b < blocks; ++b) {
    const auto first = parameters.begin() + b * (d + 1);
    const std::vector<double> raw = model::ScaledToRaw(std::vector<double>(first, first + d + 1), structure.scaling);
    std::string at;
    if (structure.scheduled) {
      char text[64];
      std::snprintf(text, sizeof text, "@%s=%.6g %s", record.schedule_input.c_str(),
                    b == 0 ? structure.schedule_low : structure.schedule_high, record.schedule_unit.c_str());
      at = text;
    }
    for (int j = 0; j <= d; ++j) {
      out.parameters.push_back(
          {"c" + std::to_string(j) + at, PowerUnit(out_unit, in_unit, j), raw[j], kNaN, {kNaN, kNaN}, {}});
    }
  }
  if (structure.schedule_lag) {  // tau_s, after the polynomial
    const int at = structure.ScheduleLagOffset();
    out.parameters.push_back({record.schedule_input + "_lag.time_constant", "s", parameters[at], kNaN, {kNaN, kNaN}, {}});
    lower[at] = structure.schedule_lag_lower;
    upper[at] = structure.schedule_lag_upper;
  }
  for (std::size_t e = 0; e < structure.effects.size(); ++e) {
    const int offset = structure.EffectOffset(static_cast<int>(e));
    const auto& specs = structure.effects[e].parameters;
    for (std::size_t j = 0; j < specs.size(); ++j) {
      out.parameters.push_back({structure.effects[e].type() + "." + specs[j].name, specs[j].unit,
                                parameters[offset + j], kNaN, {kNaN, kNaN}, {}});
      lower[offset + j] = specs[j].lower;
      upper[offset + j] = specs[j].upper;
    }
  }
  for (int m = 0; m < q; ++m) {
    out.parameters.push_back({linear.names[m], linear.units[m], linear.values[m], kNaN, {kNaN, kNaN}, {}});
  }
  out.correlation.assign(static_cast<std::size_t>(k), std::vector<double>(static_cast<std::size_t>(k), kNaN));
  if (n <= k) {
    out.method = "none: no more rows than parameters";
    return out;
  }

  // The residuals first (the bandwidth depends on them), then one forward
  // sweep for J's R factor and the meat.
  const std::vector<double> predicted = PredictAll(structure, parameters, record.samples, record.Schedule());
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) e(i) = record.y[rows[i]] - predicted[rows[i]] - linear_force(rows[i]);
  if (!e.allFinite()) {
    out.method = "none: the law cannot be evaluated at the optimum";
    return out;
  }

  // At a bound: within 1e-9 of the box width (or of the value's size for a half-open box).
  std::vector<int> held;
  std::vector<int> bound_side(static_cast<std::size_t>(k), 0);
  for (int j = 0; j < k; ++j) {
    const double value = j < k_law ? parameters[j] : linear.values[j - k_law];
    const double width = std::isfinite(upper[j] - lower[j]) ? upper[j] - lower[j] : std::abs(value);
    const double tolerance = 1e-9 * std::max(width, 1e-300);
    if (std::isfinite(lower[j]) && value - lower[j] <= tolerance) bound_side[j] = -1;
    if (std::isfinite(upper[j]) && upper[j] - value <= tolerance) bound_side[j] = +1;
    if (bound_side[j] != 0) held.push_back(j);
  }

  // Residual lag-1 autocorrelation over consecutive samples of one segment.
  std::vector<int> segment(static_cast<std::size_t>(record.size()), 0);
  for (int i = 0, s = -1; i < record.size(); ++i) {
    if (record.samples[i].segment_start) ++s;
    segment[i] = std::max(s, 0);
  }
  double e2 = e.squaredNorm(), e1 = 0;
  for (int i = 1; i < n; ++i) {
    if (rows[i] - 1 == rows[i - 1] && segment[rows[i]] == segment[rows[i - 1]]) e1 += e(i) * e(i - 1);
  }
  out.residual_rho = e2 > 0 ? e1 / e2 : 0;
  const double sse = e2;
  const double sigma2 = sse / (n - k);
  out.bandwidth = options.autocorrelation ? AndrewsBandwidth(out.residual_rho, n) : 0;

  // The sweep: the rows in sample order, with the samples between two rows of
  // a segment as zeros of the meat (the lags count samples).
  // A linear term's column of the residuals' Jacobian is minus its monomial.
  SandwichAccumulator accumulator(k, out.bandwidth);
  std::vector<double> row_gradient(static_cast<std::size_t>(k));
  int previous = -1;
  bool finite = true;
  ForEachResidualRow(structure, parameters, record, rows, [&](int i, double law_residual, const double* law_gradient) {
    const int r = rows[i];
    const double* gradient = law_gradient;
    double residual = law_residual;
    if (q > 0) {
      std::copy(law_gradient, law_gradient + k_law, row_gradient.begin());
      for (int m = 0; m < q; ++m) row_gradient[k_law + m] = -linear.columns[static_cast<std::size_t>(r) * q + m];
      gradient = row_gradient.data();
      residual -= linear_force(r);
    }
    if (previous >= 0) {
      const int gap = r - previous - 1;
      if (segment[r] != segment[previous] || gap > out.bandwidth) {
        accumulator.EndSegment();
      } else {
        for (int t = 0; t < gap; ++t) accumulator.Sample(0, nullptr);
      }
    }
    for (int j = 0; j < k; ++j) finite = finite && std::isfinite(gradient[j]);
    accumulator.Sample(residual, gradient);
    previous = r;
  });
  accumulator.EndSegment();
  if (!finite) {
    out.method = "none: the law cannot be evaluated at the optimum";
    return out;
  }
  const Eigen::MatrixXd r_raw = accumulator.R();
  // Unit-norm columns (D = diag(1/|J_j|); R's columns have J's norms).
  Eigen::VectorXd scale(k);
  for (int j = 0; j < k; ++j) {
    const double norm = r_raw.col(j).norm();
    scale(j) = norm > 0 ? 1 / norm : 0;
  }
  const Eigen::MatrixXd r_factor = r_raw * scale.asDiagonal();
  const Eigen::MatrixXd meat = scale.asDiagonal() * accumulator.Meat() * scale.asDiagonal();

  const auto sandwich = [&](const std::vector<int>& held_here, Eigen::MatrixXd* covariance) {
    Eigen::MatrixXd bread;
    if (!Bread(r_factor, held_here, &bread)) return false;
    if (!options.autocorrelation) {
      *covariance = sigma2 * bread;
      return true;
    }
    *covariance = (static_cast<double>(n) / (n - k)) * bread * meat * bread;
    return true;
  };
  Eigen::MatrixXd covariance, free_covariance;
  if (!sandwich(held, &covariance)) {
    out.method = "none: the covariance could not be computed";
    return out;
  }
  if (!held.empty() && !sandwich({}, &free_covariance)) free_covariance = Eigen::MatrixXd::Constant(k, k, kNaN);
  // Back to the parameters' own units.
  covariance = scale.asDiagonal() * covariance * scale.asDiagonal();
  if (!held.empty()) free_covariance = scale.asDiagonal() * free_covariance * scale.asDiagonal();
  {
    // Variance ratio: corrected over classical, the median over free parameters.
    Eigen::MatrixXd bread;
    std::vector<double> ratios;
    if (options.autocorrelation && Bread(r_factor, held, &bread)) {
      const Eigen::MatrixXd classical = sigma2 * (scale.asDiagonal() * bread * scale.asDiagonal());
      for (int j = 0; j < k; ++j) {
        if (classical(j, j) > 0 && covariance(j, j) > 0) ratios.push_back(covariance(j, j) / classical(j, j));
      }
    }
    if (!ratios.empty()) {
      std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2), ratios.end());
      out.variance_ratio = ratios[ratios.size() / 2];
    }
  }

  // The polynomial block in raw coefficients: T C T^T.
  const std::vector<std::vector<double>> t_rows = model::ScaledToRawMatrix(d, structure.scaling);
  Eigen::MatrixXd transform = Eigen::MatrixXd::Identity(k, k);
  for (int b = 0; b < blocks; ++b) {
    for (int i = 0; i <= d; ++i) {
      for (int j = 0; j <= d; ++j) transform(b * (d + 1) + i, b * (d + 1) + j) = t_rows[i][j];
    }
  }
  const Eigen::MatrixXd reported = transform * covariance * transform.transpose();
  std::vector<bool> unidentified(static_cast<std::size_t>(k), false);
  {
    // A dropped (null-space) direction leaves a zero variance on a free parameter.
    for (int j = 0; j < k; ++j) unidentified[j] = bound_side[j] == 0 && !(reported(j, j) > 0);
  }

  const double dof = n - k;
  const double t_two = boost::math::quantile(boost::math::students_t(dof), 0.5 + options.level / 2);
  const double t_one = boost::math::quantile(boost::math::students_t(dof), options.level);
  for (int j = 0; j < k; ++j) {
    ParameterEstimate& p = out.parameters[j];
    if (bound_side[j] != 0) {
      const double bound = bound_side[j] < 0 ? lower[j] : upper[j];
      const double s = std::sqrt(free_covariance(j, j));
      const double other = std::isfinite(s) ? bound - bound_side[j] * t_one * s : kNaN;
      p.interval = bound_side[j] < 0 ? std::array<double, 2>{bound, std::min(other, upper[j])}
                                     : std::array<double, 2>{std::max(other, lower[j]), bound};
      p.flags.push_back("at_bound");
      continue;
    }
    if (unidentified[j]) {
      p.flags.push_back("unidentifiable");
      continue;
    }
    p.stderr_si = std::sqrt(reported(j, j));
    p.interval = {p.value - t_two * p.stderr_si, p.value + t_two * p.stderr_si};
    if (p.stderr_si > std::abs(p.value)) p.flags.push_back("rel_stderr_gt_1");
  }
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j < k; ++j) {
      if (!(reported(i, i) > 0) || !(reported(j, j) > 0) || bound_side[i] != 0 || bound_side[j] != 0) continue;
      out.correlation[i][j] = i == j ? 1.0 : reported(i, j) / std::sqrt(reported(i, i) * reported(j, j));
      if (i != j && std::abs(out.correlation[i][j]) > options.correlation_limit) {
        char flag[160];
        std::snprintf(flag, sizeof flag, "corr>%g:%s", options.correlation_limit, out.parameters[j].name.c_str());
        out.parameters[i].flags.push_back(flag);
      }
    }
  }
  if (options.degree_at_maximum) out.parameters[d].flags.push_back("degree_at_maximum");

  char method[320];
  if (options.autocorrelation) {
    std::snprintf(method, sizeof method,
                  "covariance (J^T J)^+ at the optimum (SVD of J's R factor) in a Newey-West sandwich (Bartlett, L = %d lags by "
                  "Andrews' AR(1) rule, residual lag-1 autocorrelation %.3f); median variance %.3g x the classical "
                  "sigma^2 (J^T J)^-1; t quantiles with %d dof",
                  out.bandwidth, out.residual_rho, out.variance_ratio, n - k);
  } else {
    std::snprintf(method, sizeof method,
                  "covariance sigma^2 (J^T J)^+ at the optimum (SVD of J's R factor), sigma^2 = SSE/(n - k), no autocorrelation "
                  "correction; t quantiles with %d dof",
                  n - k);
  }
  out.method = method;
  return out;
}

}  // namespace qcar::fit
