#include "fit/orthogonal_kernel.h"

#include <initializer_list>

#include "fit/kernel_lanes.h"

namespace qcar::fit::internal {
namespace {

// Points side by side in lanes (fit/kernel_lanes.h). The sums do not depend
// on how a block is split into calls of the loops below.
double LaneSum(const Lanes& v) {
  double sum = 0;
  for (int l = 0; l < kLanes; ++l) sum += v[l];
  return sum;
}

template <bool Weighted, class Group>
void ForGroups(const OrthogonalPoints& points, double pad_x, int begin, int end, const Group& group) {
  ForLaneGroups<Weighted>(points.x, points.y, points.w, pad_x, points.intercept, begin, end,
                          [&](Lanes x, Lanes y, Lanes w, auto) { group(x, y, w); });
}

// T_{k+1} = 2 u T_k - T_{k-1}, stable for |u| <= 1.
template <bool Weighted>
MomentSums Moments(const OrthogonalPoints& points, double mid, double inverse_half, int begin, int end) {
  Lanes m[kOrthogonalMoments]{}, my[kOrthogonalTerms]{};
  ForGroups<Weighted>(points, mid, begin, end, [&](Lanes x, Lanes y, Lanes wt) {
    const Lanes u = (x - mid) * inverse_half;
    const Lanes wty = wt * (y - points.intercept);
    m[0] += wt;
    my[0] += wty;
    Lanes previous = Lanes{} + 1.0, current = u;
    for (int k = 1; k < kOrthogonalMoments; ++k) {
      m[k] += wt * current;
      if (k < kOrthogonalTerms) my[k] += wty * current;
      const Lanes next = 2 * u * current - previous;
      previous = current;
      current = next;
    }
  });
  MomentSums sums;
  for (int k = 0; k < kOrthogonalMoments; ++k) sums.m[k] = LaneSum(m[k]);
  for (int k = 0; k < kOrthogonalTerms; ++k) sums.my[k] = LaneSum(my[k]);
  return sums;
}

// Adds sum w (t - f_p)^2, p = 1..Count, of basis o into acc (Forsythe's
// method: the residuals carry no cancellation beyond eps |t|).
template <int Count>
void Evaluate(const Recurrence& o, const double* inverse_b, int first, Lanes z, Lanes t, Lanes wt, Lanes* acc) {
  Lanes q = first == 1 ? o.q0 * z : Lanes{} + o.q0;
  Lanes previous{}, fitted{};
  for (int k = 0; k < Count; ++k) {
    fitted += o.c[k] * q;
    const Lanes r = t - fitted;
    acc[k] += wt * r * r;
    if (k + 1 < Count) {
      const Lanes next = ((z - o.a[k]) * q - o.b[k] * previous) * inverse_b[k + 1];
      previous = q;
      q = next;
    }
  }
}

// Evaluate<Count> as a type, so that it is inlined into the loop.
template <int Count>
struct Unrolled {
  void operator()(const Recurrence& o, const double* inverse_b, int first, Lanes z, Lanes t, Lanes wt,
                  Lanes* acc) const {
    Evaluate<Count>(o, inverse_b, first, z, t, wt, acc);
  }
};

using EvaluateFunction = void (*)(const Recurrence&, const double*, int, Lanes, Lanes, Lanes, Lanes*);

EvaluateFunction EvaluatorFor(int count) {
  static constexpr EvaluateFunction kTable[] = {nullptr,      &Evaluate<1>, &Evaluate<2>,  &Evaluate<3>,
                                                &Evaluate<4>, &Evaluate<5>, &Evaluate<6>,  &Evaluate<7>,
                                                &Evaluate<8>, &Evaluate<9>, &Evaluate<10>, &Evaluate<11>};
  return kTable[count];
}

// evaluate(o, inverse_b, first, z, t, wt, acc) for the full basis and the
// held one (when there is one).
template <bool Weighted, class Full, class Held>
ResidualSums Residuals(const OrthogonalPoints& points, double center, double inverse_scale, int first, double mean,
                       const Recurrence& full, const Recurrence* held, int begin, int end, const Full& evaluate_full,
                       const Held& evaluate_held) {
  double inverse_full[kOrthogonalTerms] = {}, inverse_held[kOrthogonalTerms] = {};
  for (int k = 1; k < full.count; ++k) inverse_full[k] = 1 / full.b[k];
  for (int k = 1; held && k < held->count; ++k) inverse_held[k] = 1 / held->b[k];
  Lanes sse[kOrthogonalTerms]{}, out[kOrthogonalTerms]{}, sst{};
  ForGroups<Weighted>(points, center, begin, end, [&](Lanes x, Lanes y, Lanes wt) {
    const Lanes z = (x - center) * inverse_scale;
    const Lanes t = y - points.intercept;
    sst += wt * (t - mean) * (t - mean);
    evaluate_full(full, inverse_full, first, z, t, wt, sse);
    if (held) evaluate_held(*held, inverse_held, first, z, t, wt, out);
  });
  ResidualSums sums{};
  for (int k = 0; k < kOrthogonalTerms; ++k) {
    sums.sse[k] = LaneSum(sse[k]);
    sums.held_out[k] = LaneSum(out[k]);
  }
  sums.sst = LaneSum(sst);
  return sums;
}

template <class Full, class Held>
ResidualSums ResidualsOf(const OrthogonalPoints& points, double center, double inverse_scale, int first, double mean,
                         const Recurrence& full, const Recurrence* held, int begin, int end, const Full& evaluate_full,
                         const Held& evaluate_held) {
  return points.w ? Residuals<true>(points, center, inverse_scale, first, mean, full, held, begin, end, evaluate_full,
                                    evaluate_held)
                  : Residuals<false>(points, center, inverse_scale, first, mean, full, held, begin, end,
                                     evaluate_full, evaluate_held);
}

}  // namespace

MomentSums SumMoments(const OrthogonalPoints& points, double mid, double inverse_half, int begin, int end) {
  return points.w ? Moments<true>(points, mid, inverse_half, begin, end)
                  : Moments<false>(points, mid, inverse_half, begin, end);
}

ResidualSums SumResiduals(const OrthogonalPoints& points, double center, double inverse_scale, int first, double mean,
                          const Recurrence& full, const Recurrence* held, int begin, int end) {
  // The common shapes (every degree to 10, with or without a free constant,
  // and folds that separate as many) inlined into one loop; any other
  // through the table of evaluators.
  const int held_count = held ? held->count : 0;
  for (int count : {kOrthogonalTerms, kOrthogonalTerms - 1}) {
    if (full.count != count || (held && held_count != count)) continue;
    return count == kOrthogonalTerms
               ? ResidualsOf(points, center, inverse_scale, first, mean, full, held, begin, end, Unrolled<11>{},
                             Unrolled<11>{})
               : ResidualsOf(points, center, inverse_scale, first, mean, full, held, begin, end, Unrolled<10>{},
                             Unrolled<10>{});
  }
  return ResidualsOf(points, center, inverse_scale, first, mean, full, held, begin, end, EvaluatorFor(full.count),
                     EvaluatorFor(held_count));
}

}  // namespace qcar::fit::internal
