#include "fit/residual_kernel.h"

#include "fit/kernel_lanes.h"
#include "model/double_double.h"

namespace qcar::fit::internal {
namespace {

// Rows side by side in lanes (fit/kernel_lanes.h), the double-double
// operations (model/double_double.h) on all lanes at once. The number of
// terms, the first power and whether there are weights are template
// parameters, so the loops over terms unroll.
struct LaneSums {
  Lanes sse_hi{}, sse_lo{}, w_hi{}, w_lo{}, s_hi{}, s_lo{}, q_hi{}, q_lo{};
  Lanes g_hi[kMaxResidualTerms]{}, g_lo[kMaxResidualTerms]{};
};

template <int P, int First, bool Weighted>
void Group(const ResidualKernelInput& in, Lanes x, Lanes y, Lanes wt, LaneSums& s) {
  Lanes zh, zl, yh, yl;
  dd::TwoSum(x, Lanes{} - in.center, zh, zl);
  zh *= in.inverse_scale;
  zl *= in.inverse_scale;
  dd::TwoSum(y, Lanes{} - in.intercept, yh, yl);
  Lanes fh = Lanes{} + in.a_hi[P - 1], fl = Lanes{} + in.a_lo[P - 1];
  for (int j = P - 2; j >= 0; --j) {
    dd::Mul(fh, fl, zh, zl, fh, fl);
    dd::Add(fh, fl, Lanes{} + in.a_hi[j], Lanes{} + in.a_lo[j], fh, fl);
  }
  if (First == 1) dd::Mul(fh, fl, zh, zl, fh, fl);
  Lanes rh, rl, th, tl, qh, ql;
  dd::Add(yh, yl, -fh, -fl, rh, rl);
  if (Weighted) {
    dd::MulDouble(rh, rl, wt, th, tl);
  } else {
    th = rh;  // times 1: exact
    tl = rl;
  }
  dd::Mul(th, tl, rh, rl, qh, ql);
  dd::Add(s.sse_hi, s.sse_lo, qh, ql, s.sse_hi, s.sse_lo);
  if (First == 1) dd::Mul(th, tl, zh, zl, th, tl);
  for (int j = 0; j < P; ++j) {
    dd::Add(s.g_hi[j], s.g_lo[j], th, tl, s.g_hi[j], s.g_lo[j]);
    if (j + 1 < P) dd::Mul(th, tl, zh, zl, th, tl);
  }
  // The response about the shift: y - m is exact in double-double.
  Lanes dh, dl;
  dd::TwoSum(y, Lanes{} - in.shift, dh, dl);
  if (Weighted) {
    dd::Add(s.w_hi, s.w_lo, wt, Lanes{}, s.w_hi, s.w_lo);
    dd::MulDouble(dh, dl, wt, th, tl);
  } else {
    th = dh;
    tl = dl;
  }
  dd::Add(s.s_hi, s.s_lo, th, tl, s.s_hi, s.s_lo);
  dd::Mul(th, tl, dh, dl, qh, ql);
  dd::Add(s.q_hi, s.q_lo, qh, ql, s.q_hi, s.q_lo);
}

void AddPair(double* sum, double hi, double lo) { dd::Add(sum[0], sum[1], hi, lo, sum[0], sum[1]); }

template <int P, int First, bool Weighted>
ResidualKernelSums Rows(const ResidualKernelInput& in, int begin, int end) {
  LaneSums s;
  ForLaneGroups<Weighted>(in.x, in.y, in.w, in.center, in.intercept, begin, end,
                          [&](Lanes x, Lanes y, Lanes w, auto weighted) {
                            Group<P, First, decltype(weighted)::value>(in, x, y, w, s);
                          });
  ResidualKernelSums out{};
  for (int l = 0; l < kLanes; ++l) {
    AddPair(out.sse, s.sse_hi[l], s.sse_lo[l]);
    for (int j = 0; j < P; ++j) AddPair(out.gradient + 2 * j, s.g_hi[j][l], s.g_lo[j][l]);
    AddPair(out.weight, s.w_hi[l], s.w_lo[l]);
    AddPair(out.shifted, s.s_hi[l], s.s_lo[l]);
    AddPair(out.squares, s.q_hi[l], s.q_lo[l]);
  }
  if (!Weighted) out.weight[0] = end - begin, out.weight[1] = 0;  // exact: the rows counted
  return out;
}

template <int P>
ResidualKernelSums Dispatch(const ResidualKernelInput& in, int begin, int end) {
  if (in.p != P) {
    if constexpr (P < kMaxResidualTerms) {
      return Dispatch<P + 1>(in, begin, end);
    } else {
      return {};
    }
  }
  if (in.w) return in.first == 1 ? Rows<P, 1, true>(in, begin, end) : Rows<P, 0, true>(in, begin, end);
  return in.first == 1 ? Rows<P, 1, false>(in, begin, end) : Rows<P, 0, false>(in, begin, end);
}

}  // namespace

ResidualKernelSums ResidualKernel(const ResidualKernelInput& in, int begin, int end) {
  return Dispatch<1>(in, begin, end);
}

}  // namespace qcar::fit::internal
