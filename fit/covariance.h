#pragma once
// Gauss-Newton standard errors from a Jacobian: the covariance
// sigma^2 (J^T J)^+ of least squares at its solution, with the columns
// scaled to unit norm first (so that parameters in very different units do
// not make the eigen-decomposition meaningless) and eigenvalues below 1e-12 of
// the largest treated as zero (a direction the data do not determine gets no
// standard error: NaN). One implementation for the joint fit of a force law
// (fit/joint_fit.h) and the simulation-error fit of a system (fit/system_fit.h).

#include <vector>

#include <Eigen/Dense>

namespace qcar::fit {

// Standard errors of the Jacobian's columns for residual variance `variance`.
std::vector<double> GaussNewtonStandardErrors(const Eigen::MatrixXd& jacobian, double variance);

}  // namespace qcar::fit
