#pragma once

#include <cstddef>
#include <string>

#include "sim/road.h"

namespace qcar::sim {

// What is wrong with a scheduling signal, or empty: a constant has one
// finite value; a time series has at least 2 rows, as many times as values,
// all finite, and strictly increasing times. `row` is set to the first bad
// row (0-based) where there is one, so each reader (a schedule file, Python
// arrays) can name its own line or index.
std::string CheckScheduleSignal(const ScheduleSignal& signal, std::size_t* row = nullptr);

}  // namespace qcar::sim
