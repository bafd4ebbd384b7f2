#include "fit/residual_kernel.h"

#include "model/double_double.h"

namespace qcar::fit::internal {

// kLanes rows side by side in plain double-double arithmetic
// (model/double_double.h, qcar::dd) so that the lane loops vectorize; each
// lane keeps its own sums, added at the end.
void ResidualKernel(const ResidualKernelInput& in, int begin, int end, double* sse, double* gradient) {
  constexpr int kLanes = 8;
  const int p = in.p, first = in.first;
  const double* a_hi = in.a_hi;
  const double* a_lo = in.a_lo;
  alignas(64) double g_hi[kMaxResidualTerms][kLanes] = {}, g_lo[kMaxResidualTerms][kLanes] = {};
  alignas(64) double sse_hi[kLanes] = {}, sse_lo[kLanes] = {};
  const double* x = in.x;
  const double* y = in.y;
  const double* w = in.w;
  auto rows = [&](int i, int lanes) {
    alignas(64) double zh[kLanes], zl[kLanes], fh[kLanes], fl[kLanes], th[kLanes], tl[kLanes];
    alignas(64) double yh[kLanes], yl[kLanes], wt[kLanes];
    for (int l = 0; l < lanes; ++l) {
      dd::TwoSum(x[i + l], -in.center, zh[l], zl[l]);
      zh[l] *= in.inverse_scale;
      zl[l] *= in.inverse_scale;
      dd::TwoSum(y[i + l], -in.intercept, yh[l], yl[l]);
      wt[l] = w ? w[i + l] : 1.0;
      fh[l] = a_hi[p - 1];
      fl[l] = a_lo[p - 1];
    }
    for (int j = p - 2; j >= 0; --j) {
      for (int l = 0; l < lanes; ++l) {
        dd::Mul(fh[l], fl[l], zh[l], zl[l], fh[l], fl[l]);
        dd::Add(fh[l], fl[l], a_hi[j], a_lo[j], fh[l], fl[l]);
      }
    }
    for (int l = 0; l < lanes; ++l) {
      if (first == 1) dd::Mul(fh[l], fl[l], zh[l], zl[l], fh[l], fl[l]);
      double rh, rl;
      dd::Add(yh[l], yl[l], -fh[l], -fl[l], rh, rl);
      dd::MulDouble(rh, rl, wt[l], th[l], tl[l]);
      double qh, ql;
      dd::Mul(th[l], tl[l], rh, rl, qh, ql);
      dd::Add(sse_hi[l], sse_lo[l], qh, ql, sse_hi[l], sse_lo[l]);
      if (first == 1) dd::Mul(th[l], tl[l], zh[l], zl[l], th[l], tl[l]);
    }
    for (int j = 0; j < p; ++j) {
      for (int l = 0; l < lanes; ++l) {
        dd::Add(g_hi[j][l], g_lo[j][l], th[l], tl[l], g_hi[j][l], g_lo[j][l]);
        dd::Mul(th[l], tl[l], zh[l], zl[l], th[l], tl[l]);
      }
    }
  };
  int i = begin;
  for (; i + kLanes <= end; i += kLanes) rows(i, kLanes);
  if (i < end) rows(i, end - i);
  sse[0] = sse[1] = 0;
  for (int j = 0; j < p; ++j) gradient[2 * j] = gradient[2 * j + 1] = 0;
  for (int l = 0; l < kLanes; ++l) {
    dd::Add(sse[0], sse[1], sse_hi[l], sse_lo[l], sse[0], sse[1]);
    for (int j = 0; j < p; ++j) {
      dd::Add(gradient[2 * j], gradient[2 * j + 1], g_hi[j][l], g_lo[j][l], gradient[2 * j], gradient[2 * j + 1]);
    }
  }
}


}  // namespace qcar::fit::internal
