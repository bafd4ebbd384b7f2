#pragma once
// Central differences of a prediction, judged at the better of two steps.
// An integrated state's RK4 steps halve where the parameters cross a
// threshold (fit/effect_model.h, IntegrateStretch), so its prediction is
// piecewise smooth with jumps far below the step tolerance; a central
// difference across such a jump is off by jump / 2h, while a wrong
// derivative is off at both steps.

#include <algorithm>
#include <cmath>

namespace qcar::testing_differences {

struct DifferenceCheck {
  double worst = 0;  // largest |difference - derivative| over the rows
  double bound = 0;  // what the test allows at this step
};

// `check(h)` compares the derivative with central differences of step h;
// it runs at relative steps 1e-6 and 1e-5 of `value` (at least 1e-3 in
// absolute terms times those) and the one further inside its bound is kept.
template <class Check>
DifferenceCheck AtTheBetterStep(double value, Check check) {
  DifferenceCheck best;
  bool first = true;
  for (const double relative : {1e-6, 1e-5}) {
    const DifferenceCheck c = check(relative * std::max(std::abs(value), 1e-3));
    if (first || c.worst - c.bound < best.worst - best.bound) best = c;
    first = false;
  }
  return best;
}

}  // namespace qcar::testing_differences
