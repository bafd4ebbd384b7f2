#pragma once
// Typed access to the fields of qcar's JSON files (the component model, the
// system model), parsed by model/strict_json.h: every error names the file
// and the field path ("model.json: 'stats.rmse': expected a number or
// null"). Shared by model/component_model.cc and model/system_model.cc so
// that every file is read by the same rules.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/error.h"
#include "model/strict_json.h"
#include "model/table.h"

namespace qcar::model {

// "a.b", "a[3]": field paths for messages (model/strict_json.h).
inline std::string Member(const std::string& path, std::string_view key) { return JsonMember(path, key); }
inline std::string Element(const std::string& path, std::size_t index) { return JsonElement(path, index); }

// What was found instead, for messages: "null", "the string \"5\"", ...
std::string Describe(const nlohmann::json& value);

// JSON has no NaN or infinity: a value that is not finite is written as null.
inline nlohmann::json NumberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

// Typed access to JSON values; every error names the source and field path.
class FieldReader {
 public:
  explicit FieldReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& path, const std::string& message) const {
    throw InputError(source_, 0, path, message);
  }

  // Checks that `object` is an object holding exactly `fields`. Unknown fields
  // are reported first: a misspelt one would otherwise show up as missing.
  const nlohmann::json& Object(const nlohmann::json& object, const std::string& path,
                     const std::vector<std::string_view>& fields) const {
    if (!object.is_object()) Fail(path, "expected an object, found " + Describe(object));
    for (const auto& [key, value] : object.items()) {
      if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
        Fail(Member(path, key), "unknown field (expected one of: " + List(fields) + ")");
      }
    }
    for (std::string_view field : fields) {
      if (!object.contains(std::string(field))) Fail(Member(path, field), "missing required field");
    }
    return object;
  }

  double Finite(const nlohmann::json& value, const std::string& path) const {
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      Fail(path, "expected a finite number, found " + Describe(value));
    }
    return value.get<double>();
  }

  // A statistic: a finite number, or null for "not known" (read as NaN).
  double Statistic(const nlohmann::json& value, const std::string& path) const {
    if (value.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      Fail(path, "expected a number or null, found " + Describe(value));
    }
    return value.get<double>();
  }

  int Integer(const nlohmann::json& value, const std::string& path) const {
    if (!value.is_number_integer()) Fail(path, "expected an integer, found " + Describe(value));
    // nlohmann keeps non-negative integers unsigned, negative ones signed.
    const bool fits = value.is_number_unsigned()
                          ? value.get<std::uint64_t>() <= std::numeric_limits<int>::max()
                          : value.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                                value.get<std::int64_t>() <= std::numeric_limits<int>::max();
    if (!fits) Fail(path, "integer " + value.dump() + " is out of range");
    return value.get<int>();
  }

  int NonNegativeInteger(const nlohmann::json& value, const std::string& path) const {
    const int number = Integer(value, path);
    if (number < 0) Fail(path, "must not be negative, found " + std::to_string(number));
    return number;
  }

  std::string String(const nlohmann::json& value, const std::string& path) const {
    if (!value.is_string()) Fail(path, "expected a string, found " + Describe(value));
    return value.get<std::string>();
  }

  const nlohmann::json& Array(const nlohmann::json& value, const std::string& path) const {
    if (!value.is_array()) Fail(path, "expected an array, found " + Describe(value));
    return value;
  }

  std::vector<double> FiniteArray(const nlohmann::json& value, const std::string& path) const {
    return NumberArray(value, path, &FieldReader::Finite);
  }

  std::vector<double> StatisticArray(const nlohmann::json& value, const std::string& path) const {
    return NumberArray(value, path, &FieldReader::Statistic);
  }

  // An array whose every element is read by `element` (finite, or statistic).
  std::vector<double> NumberArray(const nlohmann::json& value, const std::string& path,
                                  double (FieldReader::*element)(const nlohmann::json&, const std::string&) const) const {
    const nlohmann::json& array = Array(value, path);
    std::vector<double> numbers;
    for (std::size_t i = 0; i < array.size(); ++i) {
      numbers.push_back((this->*element)(array[i], Element(path, i)));
    }
    return numbers;
  }

  void RequireSize(std::size_t size, std::size_t expected, const std::string& path,
                   const std::string& why) const {
    if (size != expected) {
      Fail(path, "has " + std::to_string(size) + " entries, expected " + why + " = " +
                     std::to_string(expected));
    }
  }

 private:
  static std::string List(const std::vector<std::string_view>& fields) {
    std::string list;
    for (std::string_view field : fields) list += (list.empty() ? "" : ", ") + std::string(field);
    return list;
  }

  std::string source_;
};

// The CSV dialect read, as reports and provenance records give it:
// {"format": "csv", "delimiter": ";", "delimiter_detected": true,
//  "decimal_mark": ",", "trailing_delimiter": false} ("delimiter": null for a
// single column); {"format": "mat", "mat_version": "7.3"} for a .mat file.
nlohmann::json CsvFormatJson(const CsvFormat& format);

}  // namespace qcar::model
