#pragma once
// Options about reading input, the same on every command: the size caps
// (global, `qcar --max-input-size SIZE` / `--max-json-size SIZE`, also
// accepted after the subcommand), the CSV dialect (`--delimiter`,
// `--decimal-comma`) and `--assume-si`, on each command that reads a table
// (CSV or .mat), and the unit options (`--x-unit U`...).

#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "model/json_fields.h"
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

// Registers `--delimiter`, `--decimal-comma` and `--assume-si` on a command
// that reads tables; `what` names the files they apply to in the help text.
// The command's help footer then lists the accepted units (UnitHelp).
void AddCsvOptions(CLI::App& command, model::CsvOptions& options, const std::string& what);

// Registers a unit option (`--x-unit U`). A symbol that model/units.h does
// not know is a usage error at once, listing the accepted ones.
CLI::Option* AddUnitOption(CLI::App& command, const std::string& name, std::string& unit,
                           const std::string& description);

// The accepted unit symbols by dimension, generated from model/units.h, and
// the header spellings that carry a unit: for help footers.
std::string UnitHelp();

// The format a table was read with, for provenance records (model/json_fields.h).
using model::CsvFormatJson;

}  // namespace qcar::tools
