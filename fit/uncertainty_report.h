#pragma once
// How a law's parameter uncertainty (fit/uncertainty.h) is reported: the
// JSON `parameters` list [{name, value, unit, stderr, ci95, flags}], the
// `correlation` matrix, the `uncertainty` object (method, Newey-West lags,
// the flags' meaning) and the terminal table. One form for the loop's final
// law (fit/identify_report.h) and the joint law with the loop's effects
// (fit/identify_joint.h), so a reader parses both alike. Defined in
// fit/identify_report.cc with the rest of the report's formatting.

#include <string>

#include <nlohmann/json.hpp>

#include "fit/uncertainty.h"

namespace qcar::fit {

// Unknown numbers are null.
nlohmann::json ParameterListJson(const ParameterUncertainty& u);
nlohmann::json CorrelationJson(const ParameterUncertainty& u);
// `rows`: the rows the law was fitted on, in words.
nlohmann::json UncertaintyMethodJson(const ParameterUncertainty& u, const std::string& rows);

// One line per parameter: name, value, unit, stderr, 95 % interval, flags.
std::string ParameterTableText(const ParameterUncertainty& u);

}  // namespace qcar::fit
