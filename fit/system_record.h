#pragma once
// A record of a dynamic system for identification by simulation error: one
// input u and one output y, uniformly sampled, in SI, with the row ranges the
// fit, the held-out checks and the tests use. (fit/record.h is the other
// kind of record, a component's force against its deflection or velocity.)

#include <string>
#include <vector>

#include "model/units.h"

namespace qcar::fit {

// Rows [begin, end) of a record: 0-based, half-open, counting data rows.
struct SampleRange {
  int begin = 0;
  int end = 0;
  int size() const { return end - begin; }
  bool Contains(int row) const { return row >= begin && row < end; }
};

struct NamedRange {
  std::string name;
  SampleRange rows;
};

struct SystemRecord {
  std::vector<double> u;      // input, SI (N, V, ...)
  std::vector<double> y;      // output, SI (m, V, ...)
  double sample_period = 0;   // s
  model::Dimension input = model::Dimension::kForce;
  model::Dimension output = model::Dimension::kLength;

  int size() const { return static_cast<int>(y.size()); }
  // Empty when consistent, else what is wrong.
  std::string Validate() const;
};

// The training ranges split for held-out validation, as fit/record.h holds
// out one block of each segment: range s is cut into `blocks` contiguous
// blocks of (nearly) equal size and block (s + 2) mod blocks is held out
// (never random samples: a simulation needs contiguous time). A range whose
// blocks would be shorter than `min_block` samples is trained on whole.
struct HoldoutSplit {
  std::vector<SampleRange> training;  // the pieces fitted on, merged where adjacent
  std::vector<SampleRange> select;    // the blocks held out of the fit, scored to choose (select rows)
};
HoldoutSplit SplitForHoldout(const std::vector<SampleRange>& ranges, int blocks, int min_block);

// Standard deviation and mean of v over the ranges.
struct Moments {
  double mean = 0, std = 0;
  int n = 0;
};
Moments RangeMoments(const std::vector<double>& v, const std::vector<SampleRange>& ranges);

}  // namespace qcar::fit
