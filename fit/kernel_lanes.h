#pragma once
// The fit kernels' lanes (fit/residual_kernel.cc, fit/orthogonal_kernel.cc):
// kLanes points side by side, each lane's numbers in one GCC vector (one
// AVX-512 register where the kernels are built with it), so that the sums
// stay in registers across a block; each lane keeps its own sums, added in
// lane order at the end. Not a public interface.

#include <cstring>
#include <type_traits>

namespace qcar::fit::internal {

inline constexpr int kLanes = 8;
typedef double Lanes __attribute__((vector_size(8 * kLanes)));

inline Lanes LoadLanes(const double* p) {
  Lanes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Calls group(x, y, w, weighted) for the points [begin, end) of x, y and w
// (null: every weight is 1), kLanes at a time, weighted =
// std::bool_constant<Weighted> with w = 1 when unweighted. The last points
// are padded to a full group with x = pad_x, y = pad_y and weight 0, and
// that group is passed as weighted (std::true_type), so that the padding's
// terms are exact zeros.
template <bool Weighted, class Group>
void ForLaneGroups(const double* x, const double* y, const double* w, double pad_x, double pad_y, int begin, int end,
                   const Group& group) {
  int i = begin;
  for (; i + kLanes <= end; i += kLanes) {
    group(LoadLanes(x + i), LoadLanes(y + i), Weighted ? LoadLanes(w + i) : Lanes{} + 1.0,
          std::bool_constant<Weighted>{});
  }
  if (i < end) {
    double px[kLanes], py[kLanes], pw[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const bool row = i + l < end;
      px[l] = row ? x[i + l] : pad_x;
      py[l] = row ? y[i + l] : pad_y;
      pw[l] = row ? (Weighted ? w[i + l] : 1.0) : 0.0;
    }
    group(LoadLanes(px), LoadLanes(py), LoadLanes(pw), std::true_type{});
  }
}

}  // namespace qcar::fit::internal
