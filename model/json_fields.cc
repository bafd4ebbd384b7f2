#include "model/json_fields.h"

namespace qcar::model {

std::string Describe(const nlohmann::json& value) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) return "a non-finite number";
  if (value.is_number()) return "the number " + value.dump();
  if (value.is_string()) return "the string " + value.dump();
  return value.type_name();
}

}  // namespace qcar::model
