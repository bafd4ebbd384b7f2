#pragma once
// Options about reading input, the same on every command: the size caps
// (global, `qcar --max-input-size SIZE` / `--max-json-size SIZE`, also
// accepted after the subcommand) and the CSV dialect (`--delimiter`,
// `--decimal-comma`, on each command that reads CSV).

#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "model/table.h"

namespace qcar::tools {

// The caps as given on the command line; empty keeps the default.
struct InputLimitArguments {
  std::string max_input_size, max_json_size;
};

// Registers the cap options on the top-level app.
void AddInputLimitOptions(CLI::App& app, InputLimitArguments& arguments);

// Sets model::SetInputLimits from the options. A size that does not parse is
// a usage error (CLI::ValidationError naming the option).
void ApplyInputLimits(const InputLimitArguments& arguments);

// Registers `--delimiter` and `--decimal-comma` on a command; `what` names
// the CSV files they apply to in the help text.
void AddCsvOptions(CLI::App& command, model::CsvOptions& options, const std::string& what);

// The format a table was read with, for provenance records:
// {"delimiter": ";", "delimiter_detected": true, "decimal_mark": ",",
//  "trailing_delimiter": false} ("delimiter": null for a single column).
nlohmann::json CsvFormatJson(const model::CsvFormat& format);

}  // namespace qcar::tools
