#include "fit/differentiate.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

namespace qcar::fit {

bool SavitzkyGolayOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (order < 1 || order > 6) return fail("Savitzky-Golay order must be 1..6");
  if (window < 3 || window % 2 == 0) return fail("Savitzky-Golay window must be odd and >= 3");
  if (window < order + 1) return fail("Savitzky-Golay window must be at least order + 1");
  return true;
}

std::vector<double> SavitzkyGolay(const std::vector<double>& values, double dt, int derivative,
                                  const SavitzkyGolayOptions& options) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  if (!(dt > 0)) throw std::invalid_argument("SavitzkyGolay: dt must be > 0");
  if (derivative < 0 || derivative > 2) throw std::invalid_argument("SavitzkyGolay: derivative 0..2");
  const int n = static_cast<int>(values.size());
  std::vector<double> out(values.size(), 0.0);
  if (n < 3) {
    if (derivative == 0) out = values;
    return out;
  }
  int window = std::min(options.window, n % 2 == 1 ? n : n - 1);
  int order = std::min(options.order, window - 1);
  if (derivative > order) return out;
  const int half = window / 2;

  // Vandermonde in the sample offset tau = -half..half; the fitted
  // polynomial's derivative at offset u has weights
  // w_u = d^k/du^k [1 u u^2 ...] (V^T V)^{-1} V^T.
  Eigen::MatrixXd vandermonde(window, order + 1);
  for (int i = 0; i < window; ++i) {
    const double tau = i - half;
    double power = 1;
    for (int j = 0; j <= order; ++j, power *= tau) vandermonde(i, j) = power;
  }
  const Eigen::MatrixXd pseudo_inverse =
      vandermonde.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(window, window));
  std::vector<Eigen::VectorXd> weights(window);
  for (int u = -half; u <= half; ++u) {
    Eigen::VectorXd basis = Eigen::VectorXd::Zero(order + 1);
    for (int j = derivative; j <= order; ++j) {
      double factor = 1;
      for (int m = 0; m < derivative; ++m) factor *= j - m;
      basis(j) = factor * std::pow(static_cast<double>(u), j - derivative);
    }
    weights[u + half] = pseudo_inverse.transpose() * basis;
  }
  const double unit = std::pow(dt, derivative);
  for (int k = 0; k < n; ++k) {
    const int start = std::clamp(k - half, 0, n - window);
    const int offset = k - (start + half);
    const Eigen::VectorXd& w = weights[offset + half];
    double sum = 0;
    for (int i = 0; i < window; ++i) sum += w(i) * values[start + i];
    out[k] = sum / unit;
  }
  return out;
}

std::vector<double> CentralDifference(const std::vector<double>& values, double dt) {
  const std::size_t n = values.size();
  std::vector<double> d(n, 0.0);
  if (n < 2) return d;
  for (std::size_t i = 1; i + 1 < n; ++i) d[i] = (values[i + 1] - values[i - 1]) / (2 * dt);
  d[0] = (values[1] - values[0]) / dt;
  d[n - 1] = (values[n - 1] - values[n - 2]) / dt;
  return d;
}

}  // namespace qcar::fit
