#pragma once
// One exception type for bad input, so that every command can turn it into the
// same kind of message ("FILE:LINE: column 'x': ...") and exit code 2.

#include <stdexcept>
#include <string>

namespace qcar::model {

// Thrown for anything wrong with what a user handed us: a file that is not
// there, a malformed CSV cell, an unknown unit, a JSON field of the wrong type,
// a simulation that diverges. The location parts are optional; what() always
// holds the full, human-readable message.
class InputError : public std::runtime_error {
 public:
  // file: path as the user gave it ("" when not from a file).
  // line: 1-based line number (0 when not applicable).
  // field: column name, JSON field path or option name ("" when not applicable).
  InputError(std::string file, int line, std::string field, const std::string& what);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  int line_;
  std::string field_;
};

// "FILE:LINE: field 'F': message", leaving out the parts that are empty.
std::string FormatLocation(const std::string& file, int line, const std::string& field);

// The message of an InputError without its "FILE:LINE: 'field': " prefix.
std::string BareMessage(const InputError& error);

// For a catch (...) block: rethrows the exception in flight as an InputError
// naming `file` and `field` when it is one that bad input can cause in
// library code - nlohmann's parse, type and range errors, std::bad_alloc
// (a count that asks for too much memory), std::length_error,
// std::invalid_argument and std::out_of_range (std::stoi on user text,
// argument checks in fit/) - so that it exits 2 with a location like any
// other bad input. Anything else is rethrown unchanged: it is a bug.
[[noreturn]] void RethrowAsInputError(const std::string& file, const std::string& field);

// The same, for a catch (...) block that goes on (a sweep records a failed
// run and continues): the exception in flight as an InputError; anything else
// is rethrown.
InputError CurrentInputError(const std::string& file, const std::string& field);

}  // namespace qcar::model
