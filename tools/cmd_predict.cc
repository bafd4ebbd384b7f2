// `qcar predict`: run an identified system model (model/system_model.h) free
// on a new input, with the integration settings it was fitted with, and
// score it when the measured output is given.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/system_fit.h"
#include "fit/system_model_io.h"
#include "fit/system_record_io.h"
#include "model/atomic_file.h"
#include "model/error.h"
#include "model/json_fields.h"
#include "model/output_file.h"
#include "model/system_model.h"
#include "model/table.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/usage.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct PredictArguments {
  std::string model, data;
  model::CsvOptions csv;
  std::string input, output, t_column;
  double fs = 0;
  int init_samples = -1;  // -1: 50 with a measured output, else 0
  std::string initial_state;  // "": estimate with a measured output, else rest
  std::string out, report;
  std::string rows;        // A:B, or all rows
  std::string input_hold;  // "": the model's
  bool quiet = false;
  bool force = false;
};

std::string Shortest(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

int RunPredict(const PredictArguments& args) {
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  if (args.t_column.empty() == !(args.fs > 0)) throw CLI::ValidationError("--t/--fs", "give exactly one of --t and --fs");
  const model::SystemModel file = model::ReadSystemModel(args.model);
  std::vector<double> theta;
  fit::OscillatorStructure structure;
  try {
    structure = fit::FromOscillatorModel(file.oscillator, file, &theta);
  } catch (const model::InputError& e) {
    throw model::InputError(args.model, 0, e.field(), model::BareMessage(e));
  }
  const bool has_output = !args.output.empty();
  const std::string initial_text = !args.initial_state.empty() ? args.initial_state : has_output ? "estimate" : "rest";
  // fitted: the state the fit estimated for the training range that starts at --rows' first row.
  const bool fitted = initial_text == "fitted";
  const fit::InitialState initial = fitted ? fit::InitialState::kGiven : fit::ParseInitialState(initial_text);
  if (initial == fit::InitialState::kEstimate && !has_output) {
    throw CLI::ValidationError("--initial-state", "estimate needs the measured output (--output)");
  }
  const int init_samples = args.init_samples >= 0 ? args.init_samples : (initial == fit::InitialState::kEstimate ? 50 : 0);

  const std::string bytes = model::ReadFile(args.data);
  const model::Table table = model::ParseTable(bytes, args.data, args.csv);
  fit::SystemColumns columns;
  columns.input = fit::ParseColumnSpec(args.input, table);
  if (has_output) columns.output = fit::ParseColumnSpec(args.output, table);
  columns.t = args.t_column;
  columns.sample_rate = args.fs;
  columns.input_dimension = model::ParseUnit(file.input.si_unit).dimension;
  columns.output_dimension = model::ParseUnit(file.output.si_unit).dimension;
  fit::SystemSignals signals;
  fit::SystemRecord record = fit::ReadSystemRecord(table, columns, &signals);
  CheckOutputs({{"--out", args.out, ""}, {"--report", args.report, ""}}, args.force);
  const int table_rows = record.size();
  if (!args.rows.empty()) {
    const fit::SampleRange r = fit::ParseRowRange(args.rows, record.size(), false, "--rows").rows;
    record.u = std::vector<double>(record.u.begin() + r.begin, record.u.begin() + r.end);
    record.y = std::vector<double>(record.y.begin() + r.begin, record.y.begin() + r.end);
  }
  if (record.size() < 2) throw model::InputError(args.data, 0, "--input", "needs at least 2 rows");
  if (init_samples >= record.size()) {
    throw model::InputError(args.data, 0, "--init-samples", "not fewer than the " + std::to_string(record.size()) + " rows");
  }
  // The model was fitted as simulated: keep its integration step (or shorter).
  const double fitted_step = 1 / (file.simulation.sample_rate_hz * file.simulation.substeps);
  const int substeps = std::max(1, static_cast<int>(std::ceil(record.sample_period / fitted_step - 1e-9)));
  const std::string hold_name = args.input_hold.empty() ? file.simulation.input_hold : args.input_hold;
  const sim::InputHold hold = sim::ParseInputHold(hold_name);
  if (hold_name != file.simulation.input_hold) {
    std::cerr << "qcar predict: warning: the input hold is " << hold_name << ", the model was fitted with "
              << file.simulation.input_hold << "\n";
  }
  if (std::abs(record.sample_period * file.simulation.sample_rate_hz - 1) > 1e-6) {
    std::cerr << "qcar predict: warning: the data are sampled at " << 1 / record.sample_period << " Hz, the model was "
              << "fitted at " << file.simulation.sample_rate_hz << " Hz; it runs with " << substeps
              << " RK4 steps per sample and the " << hold_name << " input hold\n";
  }

  fit::FreeRunOptions run_options;
  run_options.initial = initial;
  if (fitted) {
    const int first = args.rows.empty() ? 0 : fit::ParseRowRange(args.rows, table_rows, false, "--rows").rows.begin;
    const auto& ranges = file.fit.training_rows;
    std::size_t which = 0;
    while (which < ranges.size() && ranges[which][0] != first) ++which;
    if (which == ranges.size() || which >= file.fit.initial_states_si.size()) {
      throw CLI::ValidationError("--initial-state", "fitted needs --rows starting at the first row of a training range "
                                                    "whose initial state the model file keeps (fit.initial_states_si)");
    }
    const std::vector<double>& si = file.fit.initial_states_si[which];
    const std::vector<double> scales = structure.StateScales();
    if (si.size() != scales.size()) {
      throw model::InputError(args.model, 0, "fit.initial_states_si", "has " + std::to_string(si.size()) +
                                                                         " states, the model " + std::to_string(scales.size()));
    }
    for (std::size_t j = 0; j < si.size(); ++j) run_options.x0.push_back(si[j] / scales[j]);
  }
  run_options.init_samples = init_samples;
  run_options.substeps = substeps;
  run_options.hold = hold;
  run_options.divergence_factor = has_output ? 100 : HUGE_VAL;
  fit::FreeRun run;
  if (has_output) {
    run = fit::RunFree(structure, record, {0, record.size()}, theta, run_options);
  } else {
    run.x0 = initial == fit::InitialState::kPeriodic
                 ? fit::PeriodicInitialState(structure, record.u, record.sample_period, theta, substeps, hold)
             : fitted ? run_options.x0
                      : structure.InitialStateGuess(theta, 0.0, 0.0);
    run.y = fit::SimulateInput(structure, record.u, record.sample_period, theta, run.x0, substeps, hold, &run.diverged);
  }
  if (run.diverged) {
    throw model::InputError(args.data, 0, "", "the model's simulation diverges on this input");
  }
  // Outside the data the model was fitted on?
  double u_lo = HUGE_VAL, u_hi = -HUGE_VAL;
  for (double u : record.u) {
    u_lo = std::min(u_lo, u);
    u_hi = std::max(u_hi, u);
  }
  const double span = file.input_domain_si[1] - file.input_domain_si[0];
  if (u_lo < file.input_domain_si[0] - 0.05 * span || u_hi > file.input_domain_si[1] + 0.05 * span) {
    std::cerr << "qcar predict: warning: the input leaves the range the model was fitted on ([" << file.input_domain_si[0]
              << ", " << file.input_domain_si[1] << "] " << file.input.si_unit << ")\n";
  }
  const double to_output = 1 / model::ParseUnit(file.output.unit).to_si;
  if (!args.out.empty()) {
    std::ostringstream csv;
    // Header first (numpy and pandas read it as it is); how the rows were
    // simulated is in --report.
    csv << "t [s]," << file.output.name << " [" << file.output.unit << "]";
    if (has_output) csv << ",measured [" << file.output.unit << "],residual [" << file.output.unit << "]";
    csv << "\n";
    for (int i = 0; i < record.size(); ++i) {
      const auto k = static_cast<std::size_t>(i);
      csv << Shortest(i * record.sample_period) << "," << Shortest(run.y[k] * to_output);
      if (has_output) csv << "," << Shortest(record.y[k] * to_output) << "," << Shortest((run.y[k] - record.y[k]) * to_output);
      csv << "\n";
    }
    model::WriteOutputFile(args.out, csv.str(), {args.force, "--out"});
  }
  if (has_output) {  // the one-line result, also with --quiet
    std::cout << "rmse " << Shortest(run.rmse * to_output) << " " << file.output.unit << " over " << run.scored
              << " samples (after " << init_samples << " initial), nrmse " << run.nrmse << ", fit " << run.fit_pct << " %\n";
  }
  if (!args.report.empty()) {
    const json report = {{"schema", "qcar.predict_report"},
                         {"version", 1},
                         {"model", args.model},
                         {"data", args.data},
                         {"sha256", model::Sha256Hex(bytes)},
                         {"rows", record.size()},
                         {"init_samples", init_samples},
                         {"initial_state", fitted ? "fitted" : fit::ToString(initial)},
                         {"substeps", substeps},
                         {"input_hold", hold_name},
                         {"rows_used", args.rows.empty() ? json(nullptr) : json(args.rows)},
                         {"csv", CsvFormatJson(table.format())},
                         {"input_unit", signals.input_unit.symbol},
                         {"input_unit_source", model::ToString(signals.input_unit_source)},
                         {"output_unit", has_output ? json(signals.output_unit.symbol) : json(nullptr)},
                         {"output_unit_source",
                          has_output ? json(model::ToString(signals.output_unit_source)) : json(nullptr)},
                         {"assume_si", args.csv.assume_si},
                         {"rmse", has_output ? model::NumberOrNull(run.rmse * to_output) : json(nullptr)},
                         {"nrmse", has_output ? model::NumberOrNull(run.nrmse) : json(nullptr)},
                         {"fit_pct", has_output ? model::NumberOrNull(run.fit_pct) : json(nullptr)},
                         {"scored", has_output ? json(run.scored) : json(nullptr)},
                         {"units", "rmse in the model's output unit (" + file.output.unit + ")"},
                         {"qcar_version", kVersion}};
    model::WriteOutputFile(args.report, report.dump(2) + "\n", {args.force, "--report"});
  }
  return kExitOk;
}

}  // namespace

void AddPredictCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<PredictArguments>();
  CLI::App* cmd = app.add_subcommand("predict", "Run an identified system model free on a new input");
  cmd->add_option("model", args->model, "system model file (qcar.system_model, from identify-system --model-out)")
      ->required();
  cmd->add_option("data", args->data, "CSV file with the input (and optionally the measured output)")->required();
  cmd->add_option("--input", args->input, "input column, COL[:UNIT]")->required();
  cmd->add_option("--output", args->output, "measured output column, COL[:UNIT]: score the prediction");
  cmd->add_option("--t", args->t_column, "time column, COL[:UNIT] (uniformly sampled)");
  cmd->add_option("--fs", args->fs, "sample rate [Hz], without a time column")->check(CLI::PositiveNumber);
  cmd->add_option("--init-samples", args->init_samples,
                  "samples the initial state is estimated on, not scored (default 50 with --output, else 0)")
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--initial-state", args->initial_state,
                  "estimate (default with --output), rest (default without), periodic, or fitted (the state the "
                  "fit estimated for the training range starting at --rows' first row)")
      ->check(OneOf({"estimate", "rest", "periodic", "fitted"}));
  cmd->add_option("--rows", args->rows, "run on data rows A:B only (0-based, half-open)");
  cmd->add_option("--input-hold", args->input_hold, "override the model's input hold: zoh, linear or cubic")
      ->check(OneOf({"zoh", "linear", "cubic"}));
  cmd->add_option("--out", args->out, "write the simulated output (and measured, residual) to a CSV");
  cmd->add_option("--report", args->report, "write the scores as JSON (qcar.predict_report v1)");
  cmd->add_flag("--quiet", args->quiet, "print only the one-line result (the rmse with --output), warnings and errors");
  AddCsvOptions(*cmd, args->csv, "DATA.csv");
  AddForceFlag(*cmd, args->force);
  cmd->callback([&action, args] { action = [args] { return RunPredict(*args); }; });
}

}  // namespace qcar::tools
