// `qcar identify-system`: identify a dynamic system from a record by
// simulation error - an oscillator from an input/output record (fit/
// system_identify.h) or a vehicle's quarter car from a rig record (fit/
// rig_identify.h) - and write what fit/identify_system_report.h reports: the
// JSON report, the model (`qcar predict`'s, or the updated component files
// and vehicle `qcar sim` runs), the residual CSV and the figure.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/identify_system_report.h"
#include "model/output_file.h"
#include "model/system_model.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"
#include "tools/usage.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct IdentifySystemArguments {
  fit::IdentifySystemSettings settings;
  std::string report_out, model_out, plot_out, residual_out;
  bool quiet = false;
  bool force = false;
};

std::string Format(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// Draws `script`'s figure from `csv` (written to a temporary directory).
void Plot(const std::string& script, const std::string& csv, std::vector<std::string> arguments,
          const IdentifySystemArguments& args) {
  const std::string dir = MakeTemporaryDirectory();
  try {
    {
      std::ofstream data(dir + "/data.csv");
      data << csv;
    }
    arguments.insert(arguments.begin(), "--data=" + dir + "/data.csv");
    DrawFigure(script, args.plot_out, arguments, {args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

void PlotOscillator(const fit::SystemIdentification& id, const IdentifySystemArguments& args) {
  const fit::OscillatorRun& run = *id.oscillator;
  const std::string& unit = run.signals.output_unit.symbol;
  const std::string title = id.settings.data + ": training simulation, residual RMS " +
                            Format(run.summary.residual_after.rms * run.to_output, "%.4g") + " " + unit;
  Plot("plot_system.py", fit::SystemSimulationCsv(id, false),
       {"--ylabel=" + run.signals.output_name + " [" + unit + "]", "--title=" + title}, args);
}

void PlotRig(const fit::SystemIdentification& id, const IdentifySystemArguments& args) {
  const fit::RigRun& run = *id.rig;
  std::string units;
  for (const auto& sig : run.record.signals) units += (units.empty() ? "" : ",") + sig.unit.symbol;
  std::string added;
  for (const auto& e : run.summary.added) {
    added += std::string(added.empty() ? "" : ", ") + fit::ToString(e.component) + " " + e.term.type;
  }
  Plot("plot_rig.py", fit::RigOverlayCsv(id),
       {"--units=" + units,
        "--title=" + id.settings.data + ": measured, baseline, final (added: " + (added.empty() ? "none" : added) + ")"},
       args);
}

int RunIdentifySystem(const IdentifySystemArguments& args) {
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  const bool rig = args.settings.structure == "quarter-car";
  fit::SystemIdentification id = fit::PrepareSystemIdentification(args.settings);
  // After the input is read (so that no output can replace it), before the work.
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  if (rig) {
    CheckOutputs({{"--report", args.report_out, ""}, {"--plot", args.plot_out, "a figure is not written to standard output"}},
                 args.force);
    if (args.model_out == "-") throw CLI::ValidationError("--model-out", "names a directory, not standard output");
    if (!args.residual_out.empty()) throw CLI::ValidationError("--residual-out", "is an oscillator option");
  } else {
    CheckOutputs({{"--report", args.report_out, ""},
                  {"--model-out", args.model_out, ""},
                  {"--residual-out", args.residual_out, ""},
                  {"--plot", args.plot_out, "a figure is not written to standard output"}},
                 args.force);
  }
  fit::IdentifySystemRun(id);
  for (const auto& warning : fit::SystemWarnings(id)) std::cerr << "qcar identify-system: warning: " << warning << "\n";
  if (!args.quiet) {
    std::cout << fit::SystemSummaryText(id);
  } else {
    std::cout << fit::SystemResultLine(id);
  }
  if (!args.report_out.empty()) {
    model::WriteOutputFile(args.report_out,
                           fit::SystemReportJson(id).dump(2, ' ', false, json::error_handler_t::replace) + "\n",
                           {args.force, "--report"});
    if (!args.quiet) std::cout << "wrote " << args.report_out << "\n";
  }
  if (!args.model_out.empty()) {
    if (rig) {
      fit::WriteRigModels(id, args.model_out, {args.force, "--model-out"});
      if (!args.quiet) std::cout << "wrote " << args.model_out << "/vehicle.json and its component models\n";
    } else {
      model::WriteSystemModel(args.model_out, fit::IdentifiedSystemModel(id), {args.force, "--model-out"});
      if (!args.quiet) std::cout << "wrote " << args.model_out << "\n";
    }
  }
  if (!args.residual_out.empty()) {
    model::WriteOutputFile(args.residual_out, fit::SystemSimulationCsv(id, true), {args.force, "--residual-out"});
    if (!args.quiet) std::cout << "wrote " << args.residual_out << "\n";
  }
  if (!args.plot_out.empty()) {
    if (rig) {
      PlotRig(id, args);
    } else {
      PlotOscillator(id, args);
    }
    if (!args.quiet) std::cout << "wrote " << args.plot_out << "\n";
  }
  return kExitOk;
}

// The quarter car's options (README, "qcar identify-system --structure quarter-car").
void AddRigOptions(CLI::App& cmd, fit::IdentifySystemSettings& a) {
  cmd.add_option("--vehicle", a.vehicle, "quarter-car: the vehicle (light, heavy or a vehicle JSON file)");
  cmd.add_option("--spring", a.spring, "quarter-car: replace the vehicle's spring law by this component model file");
  cmd.add_option("--damper", a.damper, "quarter-car: replace the damper law");
  cmd.add_option("--tire", a.tire, "quarter-car: replace the tire law");
  cmd.add_option("--road", a.road, "quarter-car: the post (road) displacement column, COL[:UNIT]");
  cmd.add_option("--measure", a.measures,
                 "quarter-car: SIGNAL=COL[:UNIT], SIGNAL one of a_s, a_u, x_s, x_u, susp_travel, susp_compression, "
                 "tire_force (repeatable)");
  cmd.add_option("--validate", a.validate, "quarter-car: another rig record with the same columns, a test (repeatable)");
  cmd.add_flag("--fit-masses", a.fit_masses, "quarter-car: fit factors on the sprung and unsprung masses");
  cmd.add_flag("--no-law-factors", a.no_law_factors, "quarter-car: keep the laws' polynomials exactly as given");
  cmd.add_option("--rest-samples", a.rest_samples,
                 "quarter-car: rows at the start, at rest, that define the static displacements (50)")
      ->check(CLI::Range(1, 100000000));
  cmd.add_option("--test-fraction", a.test_fraction, "quarter-car: final fraction of the record kept as a test (0.2)")
      ->check(CLI::Range(0.0, 0.89));
  cmd.add_option("--max-misfit", a.max_misfit,
                 "quarter-car: held-out misfit (mean square error in noise units) an effect must bring the model to (4)")
      ->check(CLI::Range(1.0, 1e12));
  cmd.add_option("--max-changes", a.max_changes, "quarter-car: effects added at most (3)")->check(CLI::Range(0, 20));
  cmd.add_option("--extrapolate", a.extrapolate, "quarter-car: laws outside their domain, as qcar sim (polynomial)");
}

}  // namespace

void AddIdentifySystemCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<IdentifySystemArguments>();
  CLI::App* cmd = app.add_subcommand(
      "identify-system", "Identify a dynamic system by simulation error; score it on held-out and test rows");
  cmd->add_option("data", args->settings.data, "CSV file with the input and output columns")->required();
  cmd->add_option("--structure", args->settings.structure, "system structure: oscillator (default) or quarter-car (a rig record)")
      ->check(OneOf({"oscillator", "quarter-car"}));
  cmd->add_option("--input", args->settings.input, "oscillator: input column, COL[:UNIT] (name or 1-based index)");
  cmd->add_option("--output", args->settings.output, "oscillator: output column, COL[:UNIT]");
  cmd->add_option("--t", args->settings.t_column, "time column, COL[:UNIT] (uniformly sampled)");
  cmd->add_option("--fs", args->settings.fs, "sample rate [Hz], without a time column")->check(CLI::PositiveNumber);
  AddCsvOptions(*cmd, args->settings.csv, "DATA.csv");
  cmd->add_option("--rows", args->settings.rows, "training rows A:B (0-based, half-open; default: all rows not in --test-rows)");
  cmd->add_option("--test-rows", args->settings.test_rows, "test rows [NAME=]A:B, never used for any choice (repeatable)");
  cmd->add_option("--init-samples", args->settings.init_samples,
                  "samples at the start of each held-out and test range for the initial state, not scored (50)")
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--max-degree", args->settings.max_degree, "highest degree of F_s and F_d tried (default 3)")
      ->check(CLI::Range(1, sim::kOscillatorMaxDegree));
  cmd->add_option("--effects", args->settings.effects, "effect types to try, comma separated, or none (default: all)")
      ->delimiter(',')
      ->each([args](const std::string&) { args->settings.effects_given = true; });
  cmd->add_option("--substeps", args->settings.substeps, "RK4 steps per sample (default: from the linear model)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--input-hold", args->settings.input_hold, "input between samples: zoh, linear or cubic (default cubic)")
      ->check(OneOf({"zoh", "linear", "cubic"}));
  cmd->add_option("--initial-state", args->settings.initial_state,
                  "initial state of held-out and test runs: estimate (default), rest or periodic (tests only)")
      ->check(OneOf({"estimate", "rest", "periodic"}));
  cmd->add_option("--test-initial", args->settings.test_initial,
                  "NAME=estimate|rest|periodic: the initial state of one test range (repeatable)");
  cmd->add_option("--holdout-blocks", args->settings.holdout_blocks, "contiguous blocks per training range, one held out (5)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--min-delta-bic", args->settings.min_delta_bic, "BIC drop a change needs (default 10)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-improvement", args->settings.min_improvement_pct,
                  "select RMSE drop a change needs, percent (default 2)")
      ->check(CLI::Range(0.0, 99.0));
  cmd->add_option("--shooting-samples", args->settings.shooting_samples,
                  "multiple-shooting segment length for the linear start (0: about 20 periods; -1: none)")
      ->check(CLI::Range(-1, 100000000));
  cmd->add_option("--mass", args->settings.mass, "hold the mass at this value [kg] and fit the input gain instead")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lb-lags", args->settings.lb_lags, "Ljung-Box lags (default 20)")->check(CLI::Range(1, 10000));
  cmd->add_option("--lb-level", args->settings.lb_level, "Ljung-Box significance level (default 0.01)")->check(CLI::Range(1e-12, 0.5));
  cmd->add_option("--report", args->report_out, "write the JSON report (qcar.system_report v1)");
  cmd->add_option("--model-out", args->model_out, "oscillator: the model file (qcar.system_model v1) for qcar predict; quarter-car: a directory for the "
                  "updated component models and vehicle.json (qcar sim --vehicle DIR/vehicle.json)");
  cmd->add_option("--plot", args->plot_out, "draw the training simulation and its residual (quarter-car: measured, baseline and final per signal) "
                  "to a PNG");
  cmd->add_option("--residual-out", args->residual_out,
                  "write the final model's simulation over the longest training range (t, measured, simulated, "
                  "residual) to a CSV");
  cmd->add_flag("--quiet", args->quiet,
                "print only the one-line result (select RMSE of the baseline and final model), warnings and errors");
  AddRigOptions(*cmd, args->settings);
  AddForceFlag(*cmd, args->force);
  cmd->callback([&action, args] { action = [args] { return RunIdentifySystem(*args); }; });
}

}  // namespace qcar::tools
