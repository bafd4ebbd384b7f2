#include "model/error.h"

#include <algorithm>
#include <new>
#include <stdexcept>

#include <nlohmann/json.hpp>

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

void RethrowAsInputError(const std::string& file, const std::string& field) {
  try {
    throw;
  } catch (const InputError&) {
    throw;
  } catch (const nlohmann::json::exception& e) {
    // "[json.exception.type_error.302] type must be number, but is string"
    std::string what = e.what();
    if (const std::size_t tag_end = what.find("] "); what.rfind("[json.", 0) == 0 && tag_end != std::string::npos) {
      what.erase(0, tag_end + 2);
    }
    throw InputError(file, 0, field, "unexpected JSON content: " + what);
  } catch (const std::bad_alloc&) {
    throw InputError(file, 0, field, "out of memory: the input asks for more memory than this machine has");
  } catch (const std::length_error& e) {
    throw InputError(file, 0, field, std::string("a size in the input is too large to allocate (") + e.what() + ")");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();  // std::stoi says only "stoi"
    throw InputError(file, 0, field, what.rfind("sto", 0) == 0 ? "expected a number (" + what + ")" : what);
  } catch (const std::out_of_range& e) {
    throw InputError(file, 0, field, std::string("a value in the input is out of range (") + e.what() + ")");
  }
}

InputError CurrentInputError(const std::string& file, const std::string& field) {
  try {
    RethrowAsInputError(file, field);
  } catch (const InputError& error) {
    return error;
  }
}

}  // namespace qcar::model
