#include "fit/covariance.h"

#include <cmath>
#include <limits>

namespace qcar::fit {

std::vector<double> GaussNewtonStandardErrors(const Eigen::MatrixXd& jacobian, double variance) {
  const auto k = jacobian.cols();
  std::vector<double> errors(static_cast<std::size_t>(k), std::numeric_limits<double>::quiet_NaN());
  if (k == 0) return errors;
  Eigen::VectorXd scale(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    const double norm = jacobian.col(j).norm();
    scale(j) = norm > 0 ? 1 / norm : 0;
  }
  const Eigen::MatrixXd scaled = jacobian * scale.asDiagonal();
  const Eigen::MatrixXd normal = scaled.transpose() * scaled;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(normal);
  const Eigen::VectorXd values = eigen.eigenvalues();
  const double largest = values.maxCoeff();
  Eigen::VectorXd inverse_values(k);
  for (Eigen::Index j = 0; j < k; ++j) inverse_values(j) = values(j) > 1e-12 * largest ? 1 / values(j) : 0;
  const Eigen::MatrixXd covariance = eigen.eigenvectors() * inverse_values.asDiagonal() * eigen.eigenvectors().transpose();
  for (Eigen::Index j = 0; j < k; ++j) {
    if (scale(j) > 0 && covariance(j, j) > 0) {
      errors[static_cast<std::size_t>(j)] = std::sqrt(variance * covariance(j, j)) * scale(j);
    }
  }
  return errors;
}

}  // namespace qcar::fit
