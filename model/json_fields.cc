#include "model/json_fields.h"

namespace qcar::model {

std::string Describe(const nlohmann::json& value) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) return "a non-finite number";
  if (value.is_number()) return "the number " + value.dump();
  if (value.is_string()) return "the string " + value.dump();
  return value.type_name();
}

nlohmann::json CsvFormatJson(const CsvFormat& format) {
  if (format.IsMatlab()) return {{"format", "mat"}, {"mat_version", format.matlab_version}};
  if (format.in_memory) return {{"format", "arrays"}};
  return {{"format", "csv"},
          {"delimiter", format.single_column ? nlohmann::json(nullptr) : nlohmann::json(format.DelimiterText())},
          {"delimiter_detected", format.delimiter_detected},
          {"decimal_mark", format.decimal_comma ? "," : "."},
          {"trailing_delimiter", format.trailing_delimiter}};
}

}  // namespace qcar::model
