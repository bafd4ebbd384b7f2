#pragma once
// The inverse moves of ScheduleEffect, SchedulePolynomial and LagSchedule
// (fit/effect_model.h), for backward elimination (fit/identify.h): a
// schedule is a term the loop added, so once a later term explains what its
// slopes did, the law must be able to give them back. Each returns the
// parameters of the reduced law, a start for its refit.

#include <vector>

#include "fit/effect_model.h"

namespace qcar::fit {

// effects[position] (scheduled) made constant in the scheduling input, its
// parameters started at their values at `at` (SI; inside the effect's range,
// so inside its box, which holds at both ends), its parameter names without
// the "@input=value unit" of the ends.
std::vector<double> UnscheduleEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                     int position, double at, ModelStructure* out);

// The scheduled polynomial made constant, its coefficients started at their
// values at `at` (SI).
std::vector<double> UnschedulePolynomial(const ModelStructure& structure, const std::vector<double>& parameters,
                                         double at, ModelStructure* out);

// The law with its scheduling input no longer lagged (tau_s taken out).
std::vector<double> UnlagSchedule(const ModelStructure& structure, const std::vector<double>& parameters,
                                  ModelStructure* out);

}  // namespace qcar::fit
