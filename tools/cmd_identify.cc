// `qcar identify`: find the effects a polynomial force law lacks, add them,
// and report the error before and after: fit, select and test scores
// (fit/identify.h; the report is fit/identify_report.h's).
// Writes a terminal table, a JSON report, optionally the final model file
// (schema version 2, with `effects`) and a plot of the residuals.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/identify.h"
#include "fit/identify_report.h"
#include "fit/record.h"
#include "fit/record_io.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/table.h"
#include "model/units.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"
#include "tools/usage.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct IdentifyArguments {
  std::string data;
  std::string x_column, y_column, t_column;
  std::vector<std::string> aux_columns;
  std::string x_unit, y_unit, t_unit;
  std::vector<std::string> aux_units;
  std::string component = "generic";
  bool x_is_position = false;
  std::string report_out, model_out, plot_out, residual_out, validate;
  fit::IdentifySettings settings;  // the loop's options (component and x_is_position set from the above)
  bool force = false;
  bool quiet = false;
  model::CsvOptions csv;
};

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

void Plot(const IdentifyArguments& args, const fit::Identification& identification) {
  const fit::Record& record = identification.record;
  const fit::IdentifySummary& s = identification.summary;
  const fit::RecordUnits& units = identification.units;
  const fit::InputUnit& input_unit = identification.input_unit;
  const std::string dir = MakeTemporaryDirectory();
  model::WriteOutputFile(dir + "/residual.csv", fit::ResidualCsv(identification));
  // The title names the data file without its directories and the effects
  // in words ("coulomb friction").
  std::string effects;
  for (const auto& e : s.effects_added) {
    std::string words = e.type;
    std::replace(words.begin(), words.end(), '_', ' ');
    effects += (effects.empty() ? "" : ", ") + words;
  }
  const std::string title = std::filesystem::path(args.data).filename().string() + ": " +
                            (effects.empty() ? std::string("no effect added") : effects) + "; test RMSE " +
                            Format(s.baseline.test.rmse, "%.4g") + " → " + Format(s.final.test.rmse, "%.4g") +
                            " " + units.y.symbol;
  std::vector<std::string> plot_args = {"--data=" + dir + "/residual.csv",
                                        "--x-name=" + units.x_name + (args.x_is_position ? " rate" : ""),
                                        "--x-unit=" + input_unit.symbol, "--y-name=" + units.y_name,
                                        "--y-unit=" + units.y.symbol, "--title=" + title};
  if (record.traits.has_time) plot_args.push_back("--time");
  try {
    DrawFigure("plot_identify.py", args.plot_out, plot_args, {args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

// The --aux arguments as columns, units and roles: ROLE=COL[:UNIT]
// (repeatable; roles fit/record_io.h, AuxRoles), or the older COL form with
// --aux-unit (one column, the displacement).
void ParseAuxArguments(const IdentifyArguments& args, fit::RecordColumns* columns) {
  std::size_t with_role = 0;
  for (const std::string& entry : args.aux_columns) with_role += entry.find('=') != std::string::npos;
  if (with_role == 0) {
    columns->aux = args.aux_columns;
    columns->aux_units = args.aux_units;
  } else {
    if (with_role != args.aux_columns.size()) {
      throw CLI::ValidationError("--aux", "give every column as ROLE=COL[:UNIT], or one column without a role");
    }
    if (!args.aux_units.empty()) throw CLI::ValidationError("--aux-unit", "with ROLE=COL[:UNIT] the unit follows the column");
    bool any_unit = false;
    for (const std::string& entry : args.aux_columns) any_unit = any_unit || entry.find(':') != std::string::npos;
    for (const std::string& entry : args.aux_columns) {
      const std::size_t equals = entry.find('=');
      const std::size_t colon = entry.rfind(':');
      const bool has_unit = colon != std::string::npos && colon > equals;
      columns->aux_roles.push_back(entry.substr(0, equals));
      columns->aux.push_back(entry.substr(equals + 1, has_unit ? colon - equals - 1 : std::string::npos));
      // A column without a unit takes its header's unit (or SI), as --aux-unit "" does.
      if (any_unit) columns->aux_units.push_back(has_unit ? entry.substr(colon + 1) : "");
      if (columns->aux.back().empty()) throw CLI::ValidationError("--aux", "'" + entry + "': no column named");
    }
  }
  if (const std::string error = fit::AuxRoleError(columns->aux, columns->aux_roles); !error.empty()) {
    throw CLI::ValidationError("--aux", error);
  }
}

int RunIdentify(const IdentifyArguments& args) {
  // Ceres logs a stopped trust-region search at ERROR level; the report
  // carries the fit's outcome, so the terminal stays clean.
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  fit::RecordColumns columns;
  columns.x = args.x_column;
  columns.y = args.y_column;
  columns.t = args.t_column;
  ParseAuxArguments(args, &columns);
  columns.x_unit = args.x_unit;
  columns.y_unit = args.y_unit;
  columns.t_unit = args.t_unit;
  columns.component = model::ParseComponentKind(args.component, "--component");
  columns.x_is_position = args.x_is_position;
  fit::IdentifySettings settings = args.settings;
  settings.component = columns.component;
  settings.x_is_position = args.x_is_position;
  for (std::size_t i = 0; i < columns.aux.size(); ++i) {
    settings.aux_labels.emplace_back(columns.aux_roles.empty() ? "displacement" : columns.aux_roles[i],
                                     "--aux " + args.aux_columns[i]);
  }
  fit::RecordOptions record_options;
  fit::IdentifyOptions options;
  std::string option, error;
  // Checked once without the output unit (the file is not read yet), again with it.
  const bool has_test_record = !args.validate.empty();
  if (!settings.ToOptions(!args.t_column.empty(), 1.0, has_test_record, &record_options, &options, &option, &error)) {
    throw CLI::ValidationError(option, error);
  }

  // The table (the file's bytes) is dropped once the columns are read.
  fit::IdentifySource source{args.data, "", args.t_column, args.aux_columns, nullptr, args.csv.assume_si};
  std::string csv_description;
  fit::RecordInput input;
  fit::RecordUnits units;
  {
    const model::Table table = model::ReadTable(args.data, args.csv);
    source.sha256 = model::Sha256Hex(table.text());
    source.csv_format = CsvFormatJson(table.format());
    csv_description = (table.format().IsMatlab() ? "file: " : "csv: ") + table.format().Describe();
    input = fit::ReadRecordInput(table, columns);
    units = fit::ReadRecordUnits(table, columns);
  }
  // The validation record is read now, so that no output can replace it
  // and a broken one stops us before the work.
  std::optional<model::Table> other_table;
  if (!args.validate.empty()) other_table = model::ReadTable(args.validate, args.csv);
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--report", args.report_out, ""},
                {"--model-out", args.model_out, ""},
                {"--plot", args.plot_out, ""},
                {"--residual-out", args.residual_out, ""}},
               args.force);
  if (!settings.ToOptions(!args.t_column.empty(), input.output_to_si, has_test_record, &record_options, &options,
                          &option, &error)) {
    throw CLI::ValidationError(option, error);
  }
  std::optional<fit::TestRecordInput> test;
  if (other_table) test = fit::TestRecordInput{fit::ReadRecordInput(*other_table, columns), args.validate};
  other_table.reset();
  const fit::Identification identification =
      fit::RunIdentification(input, units, settings, record_options, options, args.data, test ? &*test : nullptr);
  const fit::Record& record = identification.record;
  const fit::IdentifySummary& summary = identification.summary;
  for (const auto& warning : summary.warnings) std::cerr << "qcar identify: warning: " << warning << "\n";

  if (args.quiet) {
    std::cout << fit::IdentifyResultLine(identification) << "\n";
  } else {
    std::cout << args.data << ": " << units.y_name << " [" << units.y.symbol << "] vs " << units.x_name
              << (args.x_is_position ? " rate" : "") << " [" << identification.input_unit.symbol << "], "
              << record.size() << " points, " << record.segment_starts.size() << " segment(s), " << args.component
              << "\n"
              << csv_description << "\n\n"
              << fit::IdentifySummaryText(identification);
  }
  if (!args.residual_out.empty()) {
    // Header first, units in brackets (numpy and pandas read it as it is);
    // what the rows came from is in the report.
    model::WriteOutputFile(args.residual_out, fit::ResidualCsv(identification), {args.force, "--residual-out"});
  }
  model::WriteOutputFile(args.report_out,
                         fit::IdentifyReportJson(identification, settings, source)
                                 .dump(2, ' ', false, nlohmann::json::error_handler_t::replace) +
                             "\n",
                         {args.force, "--report"});
  if (!args.quiet) std::cout << "\nwrote " << args.report_out << "\n";
  if (!args.model_out.empty()) {
    model::WriteComponentModel(args.model_out, fit::IdentifiedModel(identification, settings, source),
                               {args.force, "--model-out"});
    if (!args.quiet) std::cout << "wrote " << args.model_out << "\n";
  }
  if (!args.plot_out.empty()) {
    Plot(args, identification);
    if (!args.quiet) std::cout << "wrote " << args.plot_out << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddIdentifyCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<IdentifyArguments>();
  CLI::App* cmd = app.add_subcommand(
      "identify", "Find the effects a polynomial law lacks, add them, report the error before and after");
  cmd->add_option("data", args->data, "CSV file (header optional; comma, semicolon or tab; quotes as RFC 4180)")->required();
  cmd->add_option("--x", args->x_column, "input column (deflection or velocity): name or 1-based index")->required();
  cmd->add_option("--y", args->y_column, "output column (force): name or 1-based index")->required();
  cmd->add_option("--t", args->t_column, "time column; rates are derived from it (Savitzky-Golay)");
  cmd->add_option("--aux", args->aux_columns,
                  "auxiliary column ROLE=COL[:UNIT], repeatable: displacement (a length), or one scheduling input the "
                  "effects' parameters may depend on affinely: voltage (V, mV), current (A, mA) or temperature "
                  "(K, degC); COL alone is the displacement")
      ->delimiter(',');
  AddUnitOption(*cmd, "--x-unit", args->x_unit,
                "unit of x (overrides a header unit; needed when the header gives none, unless --assume-si)");
  AddUnitOption(*cmd, "--y-unit", args->y_unit,
                "unit of y (overrides a header unit; needed when the header gives none, unless --assume-si)");
  AddUnitOption(*cmd, "--t-unit", args->t_unit,
                "unit of t (overrides a header unit; needed when the header gives none, unless --assume-si)");
  cmd->add_option("--aux-unit", args->aux_units, "unit of an --aux COL given without a role")->delimiter(',');
  cmd->add_option("--component", args->component, "spring, damper, tire or generic")
      ->check(OneOf({"spring", "damper", "tire", "generic"}));
  cmd->add_flag("--x-is-position", args->x_is_position,
                "x is a position: the input is its time derivative (a velocity), its rate the second");
  cmd->add_flag("--smooth-y", args->settings.smooth_y,
                "smooth the output with the same Savitzky-Golay filter as the rates (needs --t)");
  cmd->add_option("--lowpass-hz", args->settings.lowpass_hz,
                  "zero-phase Butterworth low-pass [Hz] on x before differentiation and on y (needs --t)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lowpass-order", args->settings.lowpass_order, "order of the --lowpass-hz filter (default 4)")
      ->check(CLI::Range(1, 12));
  cmd->add_option("--decimate", args->settings.decimate,
                  "keep every K-th sample after a zero-phase anti-alias low-pass applied in parallel to y and "
                  "to the input, its rate and the displacement (needs --t; default 1)")
      ->check(CLI::Range(1, 10000));
  cmd->add_flag("--central-differences", args->settings.central_differences,
                "rates by central differences (twice for a second derivative) instead of Savitzky-Golay");
  cmd->add_option("--trim-edges", args->settings.trim_edges,
                  "drop N samples at both ends of every segment after filtering and differentiation (needs --t)")
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--report", args->report_out, "write the JSON report (- for stdout)")->required();
  cmd->add_option("--model-out", args->model_out, "write the final model file (qcar.component_model v2, v4 with a scheduled effect, v5 with a scheduled polynomial, v6 with a --joint law, v7 with a lagged scheduling input; - for stdout)");
  cmd->add_option("--plot", args->plot_out, "draw the residual before and after (PNG, or PDF/SVG by extension; - for stdout)");
  cmd->add_option("--residual-out", args->residual_out,
                  "write t, x, y, both laws and both residuals to a CSV (- for stdout)");
  AddForceFlag(*cmd, args->force);
  cmd->add_option("--validate", args->validate,
                  "a test record (same columns and units): the test rows are its, the data file only fits and "
                  "selects");
  cmd->add_option("--split", args->settings.split,
                  "FIT,SELECT,TEST fractions of a time-ordered split of the record (e.g. 0.7,0.15,0.15) instead "
                  "of blocks")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--sg-window", args->settings.sg_window, "Savitzky-Golay window, samples (odd; default 11)")
      ->check(CLI::Range(3, 100001));
  cmd->add_option("--sg-order", args->settings.sg_order, "Savitzky-Golay order (default 3)")->check(CLI::Range(1, 6));
  cmd->add_option("--holdout-blocks", args->settings.holdout_blocks, "contiguous blocks per segment: the last tests, one selects (default 5)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--gap-factor", args->settings.gap_factor, "a time step this many times the median starts a segment (1.5)");
  cmd->add_option("--min-delta-bic", args->settings.min_delta_bic, "BIC drop an addition needs (default 10)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-improvement", args->settings.min_improvement,
                  "fraction by which an addition must lower the select RMSE (default 0.01)")
      ->check(CLI::Range(0.0, 0.99));
  cmd->add_option("--max-effects", args->settings.max_effects, "most effects added (default 6)")->check(CLI::Range(0, 20));
  cmd->add_option("--screen-samples", args->settings.screen_samples,
                  "on a record of more model rows, judge each candidate and each elimination first on windows of "
                  "about this many (the start of every run of one role and fold), and in full only those that pass "
                  "there or predict its held-out rows worse than the current law (default 0: every one in full; "
                  "README, Speed, for when it pays)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("!--no-polynomial-schedule", args->settings.schedule_polynomial,
                "with a scheduling input (--aux voltage=...), do not propose the scheduled baseline (polynomial "
                "coefficients affine in it)");
  cmd->add_option("--max-parameters", args->settings.max_parameters,
                  "parameter budget of the law the loop builds: a candidate over it is judged at a lower degree "
                  "that fits, else not taken (default 0: none; the baseline polynomial is not bounded)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("!--no-schedule-lag", args->settings.schedule_lag,
                "with a scheduled term in the law, do not propose the scheduling input's first-order lag "
                "(voltage_lag: tau du/dt = s - u, e.g. an MR fluid's field behind the coil voltage)");
  cmd->add_option("--threads", args->settings.threads,
                  "threads the candidates of a step are fitted on (default: all hardware threads; the result "
                  "does not depend on it)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--effects", args->settings.effects, "effect types to try (default: all)")->delimiter(',');
  cmd->add_option("--joint", args->settings.joint,
                  "after the loop, try a joint law: a polynomial in the input and these regressors at once "
                  "(displacement, velocity, acceleration; cross terms included), chosen by the loop's rule "
                  "against its final law; the model file is then version 6")
      ->delimiter(',')
      ->check(OneOf({"displacement", "velocity", "acceleration"}));
  cmd->add_option("--joint-max-degree", args->settings.joint_max_degree,
                  "largest total degree of the --joint law (default 4)")
      ->check(CLI::Range(1, 7));
  cmd->add_option("--loss", args->settings.loss, "squared (default), huber or cauchy")
      ->check(OneOf({"squared", "huber", "cauchy"}));
  cmd->add_option("--loss-scale", args->settings.loss_scale, "robust loss scale, output units")->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-degree", args->settings.min_degree, "lowest degree tried (default 1)")->check(CLI::Range(0, 10));
  cmd->add_option("--max-degree", args->settings.max_degree, "highest degree tried (default 10)")->check(CLI::Range(0, 10));
  cmd->add_option("--select", args->settings.select, "baseline degree selection: bic (default), aic, cv, elbow")
      ->check(OneOf({"elbow", "bic", "aic", "cv"}));
  cmd->add_option("--lb-lags", args->settings.lb_lags, "Ljung-Box lags (default 20)")->check(CLI::Range(1, 10000));
  cmd->add_option("--lb-level", args->settings.lb_level, "Ljung-Box significance level (default 0.01)")
      ->check(CLI::Range(1e-12, 0.5));
  cmd->add_flag("--quiet", args->quiet,
                "print only the one-line result (effects added, test RMSE before and after), warnings and errors");
  AddCsvOptions(*cmd, args->csv, "DATA.csv and --validate");
  cmd->add_option("--max-rate-error", args->settings.max_rate_error,
                  "largest relative gain error of the differentiator at the dominant input frequency before a "
                  "warning (default 0.1)")
      ->check(CLI::Range(1e-6, 0.99));
  cmd->callback([&action, args, cmd] {
    args->settings.auto_differentiator = !args->settings.central_differences && cmd->count("--sg-window") == 0 &&
                                         cmd->count("--sg-order") == 0;
    action = [args] { return RunIdentify(*args); };
  });
}

}  // namespace qcar::tools
