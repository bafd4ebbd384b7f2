#include "model/error.h"

namespace qcar::model {

std::string FormatLocation(const std::string& file, int line, const std::string& field) {
  std::string where = file;
  if (line > 0) {
    where.append(where.empty() ? "line " : ":");
    where.append(std::to_string(line));
  }
  if (!field.empty()) {
    if (!where.empty()) where.append(": ");
    where.append("'").append(field).append("'");
  }
  return where;
}

InputError::InputError(std::string file, int line, std::string field, const std::string& what)
    : std::runtime_error([&] {
        std::string message = FormatLocation(file, line, field);
        if (!message.empty()) message.append(": ");
        return message.append(what);
      }()),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)) {}

}  // namespace qcar::model
