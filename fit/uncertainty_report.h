#pragma once
// How a law's parameter uncertainty (fit/uncertainty.h) is reported: the
// JSON `parameters` list [{name, value, unit, stderr, ci95, flags}], the
// `correlation` matrix, the `uncertainty` object (method, Newey-West lags,
// the flags' meaning) and the terminal table. One form for the loop's final
// law (fit/identify_report.h) and the joint law with the loop's effects
// (fit/identify_joint.h), so a reader parses both alike. Defined in
// fit/identify_report.cc with the rest of the report's formatting.

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/uncertainty.h"

namespace qcar::model {
struct FitStatistics;
}

namespace qcar::fit {

// Unknown numbers are null.
nlohmann::json ParameterListJson(const ParameterUncertainty& u);
nlohmann::json CorrelationJson(const ParameterUncertainty& u);
// `rows`: the rows the law was fitted on, in words.
nlohmann::json UncertaintyMethodJson(const ParameterUncertainty& u, const std::string& rows);

// One line per parameter: name, value, unit, stderr, 95 % interval, flags.
std::string ParameterTableText(const ParameterUncertainty& u);

// A model file's `stats.stderr` and `stats.ci95`: the raw SI coefficients'
// standard errors and intervals (c0..cd) in the file's units, converted as
// `coefficients` are (c_j x input_to_si^j / output_to_si). One conversion
// for the loop's law (fit/identify_report.h) and the joint laws
// (fit/identify_joint.h). The second form takes c0..cd from `u`'s first
// degree + 1 parameters.
void SetCoefficientIntervals(const std::vector<double>& stderr_si, const std::vector<std::array<double, 2>>& ci95_si,
                             double input_to_si, double output_to_si, model::FitStatistics* stats);
void SetCoefficientIntervals(const ParameterUncertainty& u, int degree, double input_to_si, double output_to_si,
                             model::FitStatistics* stats);

}  // namespace qcar::fit
