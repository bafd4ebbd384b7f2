#include "model/error.h"

namespace qcar::model {

std::string FormatLocation(const std::string& file, int line, const std::string& field) {
  std::string where;
  if (!file.empty()) where += file;
  if (line > 0) where += (where.empty() ? "line " : ":") + std::to_string(line);
  if (!field.empty()) where += (where.empty() ? "" : ": ") + std::string("'") + field + "'";
  return where;
}

InputError::InputError(std::string file, int line, std::string field, const std::string& what)
    : std::runtime_error([&] {
        const std::string where = FormatLocation(file, line, field);
        return where.empty() ? what : where + ": " + what;
      }()),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)) {}

}  // namespace qcar::model
