#pragma once
// The command-line side of model/output_file.h: a command lists the files it
// will write, and CheckOutputs checks them all before the command does its
// work (after reading its inputs, so that they are known), so that a bad
// output path costs a second, not the hour a sweep takes.

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace qcar::tools {

struct PlannedOutput {
  std::string option;  // "--json"
  std::string path;    // "" when the option was not given
  // Why "-" (standard output) cannot be this output; "" when it can.
  std::string no_standard_output;
};

// Checks every planned output with model::CheckOutputFile (regular file or
// new, not an input, not read-only unless `force`, directory there), that no
// two name the same file and that at most one is "-". "-" where it is not
// allowed, or twice, is a usage error (CLI::ValidationError). When one output
// is "-", standard output is reserved for it (model::ReserveStandardOutput):
// the command's printed summary then goes to standard error.
void CheckOutputs(const std::vector<PlannedOutput>& outputs, bool force);

// --force, the same on every command that writes files.
void AddForceFlag(CLI::App& command, bool& force);

}  // namespace qcar::tools
