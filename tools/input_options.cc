#include "tools/input_options.h"

#include <map>

#include "model/atomic_file.h"
#include "model/units.h"

namespace qcar::tools {
namespace {

std::uint64_t SizeOption(const std::string& option, const std::string& text, std::uint64_t fallback) {
  if (text.empty()) return fallback;
  const std::optional<std::uint64_t> bytes = model::ParseByteSize(text);
  if (!bytes) {
    throw CLI::ValidationError(option, "'" + text + "' is not a size: give bytes, or a number with K, M, G or T " +
                                           "(binary multiples: 1K = 1024), e.g. 2G");
  }
  return *bytes;
}

}  // namespace

void AddInputLimitOptions(CLI::App& app, InputLimitArguments& arguments) {
  const model::InputLimits defaults;
  app.add_option("--max-input-size", arguments.max_input_size,
                 "largest CSV data file read, e.g. 4G (default " + model::FormatByteSize(defaults.max_data_bytes) +
                     ")")
      ->type_name("SIZE");
  app.add_option("--max-json-size", arguments.max_json_size,
                 "largest JSON model, vehicle or sweep-spec file read (default " +
                     model::FormatByteSize(defaults.max_document_bytes) + ")")
      ->type_name("SIZE");
}

void ApplyInputLimits(const InputLimitArguments& arguments) {
  model::InputLimits limits;
  limits.max_data_bytes = SizeOption("--max-input-size", arguments.max_input_size, limits.max_data_bytes);
  limits.max_document_bytes = SizeOption("--max-json-size", arguments.max_json_size, limits.max_document_bytes);
  model::SetInputLimits(limits);
}

void AddCsvOptions(CLI::App& command, model::CsvOptions& options, const std::string& what) {
  command
      .add_option_function<std::string>(
          "--delimiter",
          [&options](const std::string& text) {
            options.delimiter = model::ParseDelimiterName(text);
            if (options.delimiter == '\0') {
              throw CLI::ValidationError("--delimiter", "'" + text + "': use ',', ';', '|' or tab");
            }
          },
          "cell delimiter of " + what + ": ',', ';', '|' or tab (default: detected)")
      ->type_name("CHAR");
  command.add_flag("--decimal-comma", options.decimal_comma,
                   "numbers in " + what + " are written with a decimal comma (1,5); ',' is then not a delimiter");
  command.add_flag("--assume-si", options.assume_si,
                   "read columns of " + what +
                       " whose unit neither the header nor a unit option gives as SI (recorded in the provenance); "
                       "without it such a column is an error");
  const std::string footer = command.get_footer();
  if (footer.find("Units (") == std::string::npos) {
    command.footer(footer + (footer.empty() ? "" : "\n\n") + UnitHelp());
  }
}

CLI::Option* AddUnitOption(CLI::App& command, const std::string& name, std::string& unit,
                           const std::string& description) {
  return command
      .add_option_function<std::string>(
          name,
          [&unit, name](const std::string& symbol) {
            if (!model::LookupUnit(symbol)) {
              std::string known;
              for (const std::string& s : model::KnownUnitSymbols()) {
                if (!s.empty()) known += (known.empty() ? "" : " ") + s;
              }
              throw CLI::ValidationError(name, "unknown unit '" + symbol + "' (accepted: " + known + ")");
            }
            unit = symbol;
          },
          description)
      ->type_name("UNIT");
}

std::string UnitHelp() {
  std::vector<model::Dimension> order;
  std::map<model::Dimension, std::string> symbols;
  for (const std::string& symbol : model::KnownUnitSymbols()) {
    const model::Unit unit = *model::LookupUnit(symbol);
    if (symbol.empty()) continue;
    std::string& list = symbols[unit.dimension];
    if (list.empty()) order.push_back(unit.dimension);
    list += " " + symbol;
  }
  std::string text = "Units (everything is SI inside; a column's unit comes from its header, 'x [mm]', 'x (mm)', "
                     "'x_mm' or 'x in mm', or from a unit option, and is never guessed):";
  for (model::Dimension dimension : order) {
    text += std::string("\n  ") + model::DimensionName(dimension) + ":" + symbols[dimension];
  }
  return text;
}


}  // namespace qcar::tools
