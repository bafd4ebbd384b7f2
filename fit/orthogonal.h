#pragma once
// Every degree at once: least squares by orthogonal polynomials from one
// pass over the data, for choosing the degree (fit/select.h) at the speed
// of reading the record.
//
// Method. Two passes over the points, O(n p) each, serve every degree and
// every CV fold. The first forms, per contiguous fold, the weighted
// Chebyshev moments sum w T_k(u) (k = 0..20) and sum w t T_k(u) (k = 0..10),
// where u = (x - mid) / half maps the data's own interval onto [-1, 1] and
// t = y less a fixed intercept. The Gram matrix of the Chebyshev basis is
// <T_j, T_l> = (m_{j+l} + m_{|j-l|}) / 2, so every inner product of
// polynomials of degree <= 10 follows from the moments. Polynomials are
// vectors of Chebyshev coefficients, and the discrete orthonormal
// polynomials q_0, q_1, ... of the data's weights are built by the Stieltjes
// (Forsythe) three-term recurrence
//     b_{k+1} q_{k+1} = (z - a_k) q_k - b_k q_{k-1},  a_k = <z q_k, q_k>,
// followed by one reorthogonalization sweep against all earlier q_j, whose
// corrections are at rounding level and guard against the slow loss of
// orthogonality of the plain recurrence. Here z is the fit's scaled variable
// (fit/polyfit.h) and q_0 = 1, or q_0 = z when there is no free constant (the
// recurrence then spans z, z^2, ...). The fit of degree d is the projection
// f_d = sum_{k<p} c_k q_k with c_k = <t, q_k>, so one recurrence gives every
// degree. Each CV fold's training fit is the same recurrence on the moments
// of the other folds. The second pass evaluates, point by point through the
// recurrence, the residuals t - f_d of every degree and, on each fold, those
// of its training fit: SSE and held-out SSE of all degrees, in double
// precision without the cancellation of sum w t^2 - sum c_k^2. Work: O(n p)
// per pass, O(p^3) between them.
//
// Monomial coefficients. With z^(first + j) = sum_k C_kj q_k (C upper
// triangular, C_kj = <q_k, z^(first + j)>), the scaled coefficients a solve
// C a = c by back substitution, and C is also the triangular factor R of the
// weighted scaled design (A = Q C with Q^T W Q = I), which fit/bands.h turns
// into the covariance. The conversion's rounding error is bounded
// componentwise, to first order, by gamma_p |C^-1| |C| |a| (Higham, Accuracy
// and Stability, Thm 8.5; gamma_p = p u / (1 - p u), u = 2^-53) and stored per
// coefficient in PolynomialFit::conversion_error.
//
// Accuracy. Both passes sum in double precision in fixed blocks (the same
// sums whatever the thread count). The fits of this pass carry about
// 16 - log10(cond) digits in their scaled coefficients, like a
// double-precision QR; their SSE is stationary in the coefficients, so it
// keeps about 16 - log10(sqrt(sum w t^2 / SSE)) digits (10 or more on any
// record whose noise is above 1e-6 of its signal). The held-out residuals
// carry the training fits' errors to first order: the CV RMSE keeps about 7
// digits on a record with noise 1e-4 of its signal and 5 at 1e-7, at degree
// 10 where the end folds extrapolate (tests/fit/test_orthogonal.cc, against
// refits of each training set). Enough to compare degrees, not the NIST
// StRD accuracy of the coefficients. That comes
// from FitPolynomialFrom (fit/polyfit.h), which SelectDegree runs on the
// chosen degree starting from this pass's C and a: the double-double
// refinement only needs a preconditioner, and C serves as one without a QR of
// the data. A degree whose basis the moments cannot separate (a new direction
// below 1e-6 of its parent, i.e. nearly coincident x) is fitted by
// FitPolynomial instead, and so are its folds.

#include <span>
#include <vector>

#include "fit/polyfit.h"

namespace qcar::fit {

// Fits degrees min_degree..max_degree (options.degree is ignored) from one
// pass, with options' constant-term rule, scaling and cv_folds. Degrees that
// options do not admit (degree 0 without a free constant) and those needing
// more distinct x than the data hold are left out. Throws
// std::invalid_argument as FitPolynomial does.
std::vector<PolynomialFit> FitAllDegrees(std::span<const double> x, std::span<const double> y,
                                         std::span<const double> w, const PolynomialFitOptions& options,
                                         int min_degree, int max_degree);
inline std::vector<PolynomialFit> FitAllDegrees(const std::vector<double>& x, const std::vector<double>& y,
                                                const std::vector<double>& w, const PolynomialFitOptions& options,
                                                int min_degree, int max_degree) {
  return FitAllDegrees(std::span<const double>(x), std::span<const double>(y), std::span<const double>(w), options,
                       min_degree, max_degree);
}

}  // namespace qcar::fit
