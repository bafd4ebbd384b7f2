#include "fit/system_record.h"

#include <cmath>
#include <stdexcept>

namespace qcar::fit {

std::string SystemRecord::Validate() const {
  if (u.size() != y.size()) return "input and output differ in length";
  if (!(sample_period > 0) || !std::isfinite(sample_period)) return "the sample period must be > 0";
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (!std::isfinite(u[i]) || !std::isfinite(y[i])) return "row " + std::to_string(i) + " is not finite";
  }
  return "";
}

HoldoutSplit SplitForHoldout(const std::vector<SampleRange>& ranges, int blocks, int min_block) {
  if (blocks < 2) throw std::invalid_argument("SplitForHoldout: at least 2 blocks");
  HoldoutSplit split;
  for (std::size_t s = 0; s < ranges.size(); ++s) {
    const SampleRange range = ranges[s];
    const int n = range.size();
    if (n / blocks < min_block) {
      split.training.push_back(range);
      continue;
    }
    const int held = static_cast<int>((s + 2) % static_cast<std::size_t>(blocks));
    for (int b = 0; b < blocks; ++b) {
      const SampleRange block{range.begin + static_cast<int>(static_cast<long long>(n) * b / blocks),
                              range.begin + static_cast<int>(static_cast<long long>(n) * (b + 1) / blocks)};
      if (b == held) {
        split.select.push_back(block);
      } else if (!split.training.empty() && split.training.back().end == block.begin) {
        split.training.back().end = block.end;
      } else {
        split.training.push_back(block);
      }
    }
  }
  return split;
}

Moments RangeMoments(const std::vector<double>& v, const std::vector<SampleRange>& ranges) {
  Moments m;
  double sum = 0;
  for (const SampleRange& r : ranges) {
    for (int i = r.begin; i < r.end; ++i) sum += v[static_cast<std::size_t>(i)];
    m.n += r.size();
  }
  if (m.n == 0) return m;
  m.mean = sum / m.n;
  double ss = 0;
  for (const SampleRange& r : ranges) {
    for (int i = r.begin; i < r.end; ++i) {
      const double d = v[static_cast<std::size_t>(i)] - m.mean;
      ss += d * d;
    }
  }
  m.std = std::sqrt(ss / m.n);
  return m;
}

}  // namespace qcar::fit
