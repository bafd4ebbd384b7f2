#include "model/error.h"

#include <algorithm>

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

std::string BareMessage(const InputError& error) {
  const std::string where = FormatLocation(error.file(), error.line(), error.field());
  const std::string what = error.what();
  if (where.empty()) return what;
  const std::size_t skip = std::min(what.size(), where.size() + 2);
  return std::string(what.begin() + static_cast<std::ptrdiff_t>(skip), what.end());
}

}  // namespace qcar::model
