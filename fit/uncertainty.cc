#include "fit/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include <Eigen/Dense>
#include <boost/math/distributions/students_t.hpp>
#include <ceres/ceres.h>

#include "fit/joint_fit.h"
#include "model/polynomial.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// r(q) = J (q - q0): the law linearized at the optimum. ceres::Covariance
// only needs the Jacobian there, which this returns exactly.
class LinearizedResidual : public ceres::CostFunction {
 public:
  LinearizedResidual(const RowMatrix& jacobian, const std::vector<double>& at)
      : jacobian_(jacobian), at_(at) {
    mutable_parameter_block_sizes()->push_back(static_cast<int>(jacobian.cols()));
    set_num_residuals(static_cast<int>(jacobian.rows()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const auto k = jacobian_.cols();
    Eigen::Map<const Eigen::VectorXd> q(parameters[0], k);
    Eigen::Map<const Eigen::VectorXd> q0(at_.data(), k);
    Eigen::Map<Eigen::VectorXd>(residuals, jacobian_.rows()) = jacobian_ * (q - q0);
    if (jacobians && jacobians[0]) Eigen::Map<RowMatrix>(jacobians[0], jacobian_.rows(), k) = jacobian_;
    return true;
  }

 private:
  const RowMatrix& jacobian_;
  const std::vector<double>& at_;
};

// (J^T J)^+ by ceres::Covariance, with the parameters in `held` constant:
// their columns are left out and their rows and columns of the result are 0
// (the same as a SubsetManifold, which Ceres 2.1's covariance mishandles).
// False when Ceres cannot compute it.
bool Bread(const RowMatrix& full_jacobian, const std::vector<int>& held, Eigen::MatrixXd* bread) {
  const int k = static_cast<int>(full_jacobian.cols());
  std::vector<int> free_columns;
  for (int j = 0; j < k; ++j) {
    if (std::find(held.begin(), held.end(), j) == held.end()) free_columns.push_back(j);
  }
  *bread = Eigen::MatrixXd::Zero(k, k);
  const int m = static_cast<int>(free_columns.size());
  if (m == 0) return true;
  RowMatrix jacobian(full_jacobian.rows(), m);
  for (int j = 0; j < m; ++j) jacobian.col(j) = full_jacobian.col(free_columns[j]);
  std::vector<double> q(static_cast<std::size_t>(m), 0.0);
  const std::vector<double> at = q;
  ceres::Problem problem;
  problem.AddResidualBlock(new LinearizedResidual(jacobian, at), nullptr, q.data());
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.null_space_rank = -1;
  options.num_threads = 1;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{q.data(), q.data()}};
  if (!covariance.Compute(blocks, &problem)) return false;
  RowMatrix out(m, m);
  if (!covariance.GetCovarianceBlock(q.data(), q.data(), out.data())) return false;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) (*bread)(free_columns[i], free_columns[j]) = out(i, j);
  }
  return true;
}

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
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  const int k = structure.ParameterCount();
  const int n = static_cast<int>(rows.size());
  if (static_cast<int>(parameters.size()) != k) throw std::invalid_argument("EstimateUncertainty: wrong size");
  ParameterUncertainty out;

  // Names, units, bounds, in the law's order (polynomial raw SI coefficients first).
  const std::string in_unit = record.traits.InputSi(), out_unit = record.traits.OutputSi();
  std::vector<double> lower(static_cast<std::size_t>(k), -std::numeric_limits<double>::infinity());
  std::vector<double> upper(static_cast<std::size_t>(k), std::numeric_limits<double>::infinity());
  const int d = structure.degree;
  const std::vector<double> raw =
      model::ScaledToRaw(std::vector<double>(parameters.begin(), parameters.begin() + d + 1), structure.scaling);
  for (int j = 0; j <= d; ++j) {
    out.parameters.push_back({"c" + std::to_string(j), PowerUnit(out_unit, in_unit, j), raw[j], kNaN, {kNaN, kNaN}, {}});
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
  out.correlation.assign(static_cast<std::size_t>(k), std::vector<double>(static_cast<std::size_t>(k), kNaN));
  if (n <= k) {
    out.method = "none: no more rows than parameters";
    return out;
  }

  std::vector<double> residual_values, jacobian_values;
  if (!ResidualJacobian(structure, parameters, record, rows, &residual_values, &jacobian_values)) {
    out.method = "none: the law cannot be evaluated at the optimum";
    return out;
  }
  const RowMatrix jacobian_raw = Eigen::Map<const RowMatrix>(jacobian_values.data(), n, k);
  const Eigen::Map<const Eigen::VectorXd> e(residual_values.data(), n);
  Eigen::VectorXd scale(k);
  for (int j = 0; j < k; ++j) {
    const double norm = jacobian_raw.col(j).norm();
    scale(j) = norm > 0 ? 1 / norm : 0;
  }
  const RowMatrix jacobian = jacobian_raw * scale.asDiagonal();

  // At a bound: within 1e-9 of the box width (or of the value's size for a half-open box).
  std::vector<int> held;
  std::vector<int> bound_side(static_cast<std::size_t>(k), 0);
  for (int j = 0; j < k; ++j) {
    const double width = std::isfinite(upper[j] - lower[j]) ? upper[j] - lower[j] : std::abs(parameters[j]);
    const double tolerance = 1e-9 * std::max(width, 1e-300);
    if (std::isfinite(lower[j]) && parameters[j] - lower[j] <= tolerance) bound_side[j] = -1;
    if (std::isfinite(upper[j]) && upper[j] - parameters[j] <= tolerance) bound_side[j] = +1;
    if (bound_side[j] != 0) held.push_back(j);
  }

  // Residual lag-1 autocorrelation and the pairs of consecutive samples.
  std::vector<int> segment(static_cast<std::size_t>(record.size()), 0);
  for (int i = 0, s = -1; i < record.size(); ++i) {
    if (record.samples[i].segment_start) ++s;
    segment[i] = std::max(s, 0);
  }
  // position[r] = index into rows of sample r, or -1.
  std::vector<int> position(static_cast<std::size_t>(record.size()), -1);
  for (int i = 0; i < n; ++i) position[rows[i]] = i;
  const auto partner = [&](int i, int lag) {
    const int r = rows[i] - lag;
    if (r < 0 || segment[r] != segment[rows[i]]) return -1;
    return position[r];
  };
  double e2 = e.squaredNorm(), e1 = 0;
  for (int i = 0; i < n; ++i) {
    if (const int p = partner(i, 1); p >= 0) e1 += e(i) * e(p);
  }
  out.residual_rho = e2 > 0 ? e1 / e2 : 0;
  const double sse = e2;
  const double sigma2 = sse / (n - k);

  const auto sandwich = [&](const std::vector<int>& held_here, Eigen::MatrixXd* covariance) {
    Eigen::MatrixXd bread;
    if (!Bread(jacobian, held_here, &bread)) return false;
    if (!options.autocorrelation) {
      *covariance = sigma2 * bread;
      return true;
    }
    Eigen::MatrixXd meat = jacobian.transpose() * e.cwiseAbs2().asDiagonal() * jacobian;
    for (int lag = 1; lag <= out.bandwidth; ++lag) {
      const double w = 1 - lag / (out.bandwidth + 1.0);
      Eigen::MatrixXd cross = Eigen::MatrixXd::Zero(k, k);
      for (int i = 0; i < n; ++i) {
        const int p = partner(i, lag);
        if (p < 0) continue;
        cross.noalias() += (e(i) * e(p)) * jacobian.row(i).transpose() * jacobian.row(p);
      }
      meat += w * (cross + cross.transpose());
    }
    *covariance = (static_cast<double>(n) / (n - k)) * bread * meat * bread;
    return true;
  };
  out.bandwidth = options.autocorrelation ? AndrewsBandwidth(out.residual_rho, n) : 0;
  Eigen::MatrixXd covariance, free_covariance;
  if (!sandwich(held, &covariance)) {
    out.method = "none: Ceres could not compute the covariance";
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
    if (options.autocorrelation && Bread(jacobian, held, &bread)) {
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
  for (int i = 0; i <= d; ++i) {
    for (int j = 0; j <= d; ++j) transform(i, j) = t_rows[i][j];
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
                  "Ceres covariance (J^T J)^+ at the optimum in a Newey-West sandwich (Bartlett, L = %d lags by "
                  "Andrews' AR(1) rule, residual lag-1 autocorrelation %.3f); median variance %.3g x the classical "
                  "sigma^2 (J^T J)^-1; t quantiles with %d dof",
                  out.bandwidth, out.residual_rho, out.variance_ratio, n - k);
  } else {
    std::snprintf(method, sizeof method,
                  "Ceres covariance sigma^2 (J^T J)^+ at the optimum, sigma^2 = SSE/(n - k), no autocorrelation "
                  "correction; t quantiles with %d dof",
                  n - k);
  }
  out.method = method;
  return out;
}

}  // namespace qcar::fit
