#pragma once
// The two passes over the points of the all-degrees fit (fit/orthogonal.h):
// the Chebyshev moments and the residuals of every degree through the
// Stieltjes recurrence. A translation unit of its own, with no Eigen, so that
// it can be built with AVX-512 where the CPU has it (fit/CMakeLists.txt), as
// fit/residual_kernel.cc is. Not a public interface.

namespace qcar::fit::internal {

inline constexpr int kOrthogonalTerms = 11;    // Chebyshev coefficients of degree <= 10
inline constexpr int kOrthogonalMoments = 21;  // T_0..T_20: inner products of degree-10 polynomials

struct OrthogonalPoints {
  const double* x;
  const double* y;
  const double* w;  // null: every weight is 1
  double intercept;  // t = y - intercept
};

// sum w T_k(u), k = 0..20, and sum w t T_k(u), k = 0..10, with
// u = (x - mid) * inverse_half, over points [begin, end).
struct MomentSums {
  double m[kOrthogonalMoments];
  double my[kOrthogonalTerms];
};
MomentSums SumMoments(const OrthogonalPoints& points, double mid, double inverse_half, int begin, int end);

// An orthonormal basis as its recurrence, for evaluating the fits at points:
// q_0 = q0 (times z when first = 1),
// b[k + 1] q_{k+1} = (z - a[k]) q_k - b[k] q_{k-1}, and the fit with p terms
// is sum_{k<p} c[k] q_k. a has count - 1 entries, b and c count (b[0] = 0).
struct Recurrence {
  int count;
  double q0;
  const double* a;
  const double* b;
  const double* c;
};

// Per number of terms p (index p - 1) sum w (t - f_p)^2 of `full` and of
// `held` (null: none), and sum w (t - mean)^2, with z = (x - center) *
// inverse_scale, over points [begin, end).
struct ResidualSums {
  double sse[kOrthogonalTerms], held_out[kOrthogonalTerms];
  double sst;
};
ResidualSums SumResiduals(const OrthogonalPoints& points, double center, double inverse_scale, int first, double mean,
                          const Recurrence& full, const Recurrence* held, int begin, int end);

}  // namespace qcar::fit::internal
