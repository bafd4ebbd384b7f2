#include "fit/confound.h"

#include <algorithm>
#include <cmath>

#include "fit/identify.h"

namespace qcar::fit {

InputShapeNull GainBeyondInputShape(const std::vector<double>& input, const std::vector<double>& residual,
                                    const std::vector<double>& regressor, const std::vector<int>& rows,
                                    int max_bins) {
  constexpr int kMinRowsPerBin = 20;
  InputShapeNull out;
  const int n = static_cast<int>(rows.size());
  out.bins = std::max(1, std::min(max_bins, n / kMinRowsPerBin));
  std::vector<int> order = rows;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return input[a] < input[b]; });
  double sse_bins = 0, gr = 0, gg = 0;
  for (int b = 0; b < out.bins; ++b) {
    const int first = static_cast<int>(static_cast<long long>(n) * b / out.bins);
    const int last = static_cast<int>(static_cast<long long>(n) * (b + 1) / out.bins);
    double mean_r = 0, mean_g = 0;
    for (int i = first; i < last; ++i) {
      mean_r += residual[order[i]];
      mean_g += regressor[order[i]];
    }
    const double count = std::max(1, last - first);
    mean_r /= count;
    mean_g /= count;
    for (int i = first; i < last; ++i) {
      const double r = residual[order[i]] - mean_r, g = regressor[order[i]] - mean_g;
      sse_bins += r * r;
      gr += g * r;
      gg += g * g;
    }
  }
  const double sse_with = gg > 0 ? std::max(0.0, sse_bins - gr * gr / gg) : sse_bins;
  out.delta_bic = Bic(sse_bins, n, out.bins) - Bic(sse_with, n, out.bins + 1);
  return out;
}

}  // namespace qcar::fit
