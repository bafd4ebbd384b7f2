#pragma once

#include <cstddef>
#include <string>

#include "model/vehicle.h"
#include "sim/road.h"

namespace qcar::sim {

// What is wrong with a scheduling signal, or empty: a constant has one
// finite value; a time series has at least 2 rows, as many times as values,
// all finite, and strictly increasing times. `row` is set to the first bad
// row (0-based) where there is one, so each reader (a schedule file, Python
// arrays) can name its own line or index.
std::string CheckScheduleSignal(const ScheduleSignal& signal, std::size_t* row = nullptr);

// Throws InputError (the law's file, `schedule.domain`) when `signal`'s
// values leave the domain law `c`'s schedule was fitted on: the affine law
// is not extrapolated. `c` must be scheduled.
void CheckScheduleDomain(const model::ComponentLaws& c, const ScheduleSignal& signal);

// Whether a law of `vehicle` is scheduled by `role`: a schedule nothing
// uses is refused by every reader (it is likely a typo for another role).
inline bool ScheduledBy(const model::Vehicle& vehicle, const std::string& role) {
  for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
    if (c->schedule && c->schedule->role == role) return true;
  }
  return false;
}

}  // namespace qcar::sim
