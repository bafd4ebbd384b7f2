#include "fit/loop_rules.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace qcar::fit {

ResidualSummary SummarizeResidual(const std::vector<double>& residual, double dt, const WhitenessOptions& whiteness) {
  ResidualSummary r;
  r.whiteness = LjungBox(residual, {0}, whiteness);
  double sum = 0;
  for (double e : residual) sum += e * e;
  r.rms = std::sqrt(sum / static_cast<double>(std::max<std::size_t>(1, residual.size())));
  // A power-of-two piece keeps the FFT fast whatever the record's length.
  std::size_t length = 1;
  while (2 * length <= residual.size()) length *= 2;
  r.peak = FindDominantFrequency(std::vector<double>(residual.begin(), residual.begin() + static_cast<long>(length)), dt);
  return r;
}

}  // namespace qcar::fit
