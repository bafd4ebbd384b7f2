#include "tools/input_options.h"

#include "model/atomic_file.h"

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
}

nlohmann::json CsvFormatJson(const model::CsvFormat& format) {
  return {{"delimiter", format.single_column ? nlohmann::json(nullptr) : nlohmann::json(format.DelimiterText())},
          {"delimiter_detected", format.delimiter_detected},
          {"decimal_mark", format.decimal_comma ? "," : "."},
          {"trailing_delimiter", format.trailing_delimiter}};
}

}  // namespace qcar::tools
