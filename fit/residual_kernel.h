#pragma once
// The double-double residual pass of the polynomial fit's refinement
// (fit/polyfit.cc): for coefficients a of z^first .. z^(first + p - 1), with
// z = (x - center) * inverse_scale formed exactly and t = y - intercept,
//   sse = sum w (t - f(z))^2,  gradient_j = sum w (t - f(z)) z^(first + j),
// in double-double, and in the same sweep the response sums about a shift
// m (a double near the weighted mean of y, or 0):
//   weight = sum w,  shifted = sum w (y - m),  squares = sum w (y - m)^2,
// from which the caller forms sum w (y - mean)^2 = squares - shifted^2 / weight
// without a pass of its own. A translation unit of its own, with no Eigen, so
// that it can be built with AVX-512 where the CPU has it (fit/CMakeLists.txt),
// as sim/batch.cc is. Not a public interface.

namespace qcar::fit::internal {

inline constexpr int kMaxResidualTerms = 11;

struct ResidualKernelInput {
  const double* x;
  const double* y;
  const double* w;  // null: every weight is 1
  double center, inverse_scale, intercept;
  const double* a_hi;  // p coefficients, double-double (hi, lo)
  const double* a_lo;
  int p;      // 1..kMaxResidualTerms
  int first;  // 0 or 1
  double shift = 0;  // m of the response sums
};

// Double-double sums as (hi, lo) pairs.
struct ResidualKernelSums {
  double sse[2];
  double gradient[2 * kMaxResidualTerms];  // p pairs
  double weight[2], shifted[2], squares[2];
};

// Rows [begin, end).
ResidualKernelSums ResidualKernel(const ResidualKernelInput& input, int begin, int end);

}  // namespace qcar::fit::internal
