#pragma once
// The double-double residual pass of the polynomial fit's refinement
// (fit/polyfit.cc): for coefficients a of z^first .. z^(first + p - 1), with
// z = (x - center) * inverse_scale formed exactly and t = y - intercept,
//   sse = sum w (t - f(z))^2,  gradient_j = sum w (t - f(z)) z^(first + j),
// in double-double. A translation unit of its own, with no Eigen, so that it
// can be built with AVX-512 where the CPU has it (fit/CMakeLists.txt), as
// sim/batch.cc is. Not a public interface.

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
};

// Rows [begin, end). sse: (hi, lo); gradient: p pairs (hi, lo).
void ResidualKernel(const ResidualKernelInput& input, int begin, int end, double* sse, double* gradient);

}  // namespace qcar::fit::internal
