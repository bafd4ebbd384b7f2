// `qcar identify-system`: identify a dynamic system from an input/output
// record by simulation error (fit/system_identify.h), report the error
// before and after on held-out data and on test rows no choice has seen, and
// write the model `qcar predict` runs (model/system_model.h).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/system_identify.h"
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
#include "tools/identify_rig.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"
#include "tools/usage.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct IdentifySystemArguments {
  std::string data;
  std::string structure = "oscillator";
  model::CsvOptions csv;
  std::string input, output, t_column;
  double fs = 0;
  std::string rows;
  std::vector<std::string> test_rows;
  int init_samples = 50;
  int max_degree = 3;
  std::vector<std::string> effects;
  bool effects_given = false;
  int substeps = 0;
  std::string input_hold = "cubic";
  std::string initial_state = "estimate";
  std::vector<std::string> test_initial;
  int holdout_blocks = 5;
  double min_delta_bic = 10;
  double min_improvement_pct = 2;
  int shooting_samples = 0;
  double mass = 0;
  int lb_lags = 20;
  double lb_level = 0.01;
  std::string report_out, model_out, plot_out, residual_out;
  bool quiet = false;
  bool force = false;
  RigArguments rig;  // --structure quarter-car (tools/identify_rig.h)
};

// The options both structures share, handed to the quarter car's run.
int RunQuarterCar(const IdentifySystemArguments& args) {
  RigArguments rig = args.rig;
  rig.data = args.data;
  rig.csv = args.csv;
  rig.t_column = args.t_column;
  rig.effects = args.effects;
  rig.effects_given = args.effects_given;
  rig.substeps = args.substeps;
  rig.holdout_blocks = args.holdout_blocks;
  rig.min_delta_bic = args.min_delta_bic;
  rig.min_improvement_pct = args.min_improvement_pct;
  rig.report_out = args.report_out;
  rig.model_out = args.model_out;
  rig.plot_out = args.plot_out;
  rig.quiet = args.quiet;
  rig.force = args.force;
  if (!args.input.empty() || !args.output.empty()) {
    throw CLI::ValidationError("--input/--output", "--structure quarter-car takes --road and --measure instead");
  }
  return RunIdentifyRig(rig);
}

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

json RowsJson(const std::vector<fit::SampleRange>& ranges) {
  json out = json::array();
  for (const auto& r : ranges) out.push_back(json::array({r.begin, r.end}));
  return out;
}

// Everything the report and the model file need besides the summary.
struct Context {
  const IdentifySystemArguments& args;
  const fit::SystemRecord& record;
  const fit::SystemSignals& signals;
  const std::vector<fit::SampleRange>& training;
  std::string sha256;
  double to_output;  // SI -> the output's unit as given
  model::CsvFormat format;  // the CSV dialect read
};

json StructureJson(const fit::OscillatorStructure& s) {
  json effects = json::array();
  for (const auto& e : s.effects) effects.push_back(e.type());
  return {{"spring_degree", s.spring_degree}, {"damper_degree", s.damper_degree}, {"effects", effects}};
}

json ParametersJson(const fit::OscillatorStructure& s, const std::vector<double>& theta, const std::vector<double>& se) {
  json out = json::array();
  const std::vector<fit::ParameterInfo> info = s.Describe();
  for (std::size_t i = 0; i < info.size(); ++i) {
    out.push_back({{"name", info[i].name},
                   {"value", theta[i] * info[i].scale},
                   {"unit", info[i].unit},
                   {"stderr", model::NumberOrNull(i < se.size() ? se[i] * info[i].scale : NAN)}});
  }
  return out;
}

json RunJson(const fit::FreeRun& run, double to_output) {
  return {{"rmse", model::NumberOrNull(run.rmse * to_output)},
          {"nrmse", model::NumberOrNull(run.nrmse)},
          {"fit_pct", model::NumberOrNull(run.fit_pct)},
          {"diverged", run.diverged}};
}

json ResidualJson(const fit::ResidualSummary& r, double to_output) {
  return {{"white", r.whiteness.white},
          {"dominant_frequency_hz", model::NumberOrNull(r.peak.frequency_hz)},
          {"frequency_power_fraction", model::NumberOrNull(r.peak.power_fraction)},
          {"rms", model::NumberOrNull(r.rms * to_output)},
          {"whiteness",
           {{"test", "Ljung-Box"},
            {"q", model::NumberOrNull(r.whiteness.q)},
            {"lags", r.whiteness.lags},
            {"p_value", model::NumberOrNull(r.whiteness.p_value)},
            {"level", r.whiteness.level}}}};
}

json ReportJson(const Context& c, const fit::SystemIdentifySummary& s) {
  const double u = c.to_output;
  json steps = json::array();
  for (const auto& trials : s.steps) {
    json list = json::array();
    for (const auto& t : trials) {
      json entry = {{"change", t.change}, {"applicable", t.applicable}};
      if (!t.applicable) {
        entry["why_not"] = t.why_not;
      } else if (t.failed) {
        entry["failed"] = true;
        entry["message"] = t.message;
      } else {
        entry["select_rmse"] = model::NumberOrNull(t.select_rmse * u);
        entry["delta_bic"] = model::NumberOrNull(t.delta_bic);
        entry["qualifies"] = t.qualifies;
        entry["added"] = t.added;
      }
      list.push_back(entry);
    }
    steps.push_back(list);
  }
  json effects = json::array();
  const std::vector<fit::ParameterInfo> info = s.final_structure.Describe();
  for (std::size_t e = 0; e < s.final_structure.effects.size(); ++e) {
    const auto& instance = s.final_structure.effects[e];
    json parameters = json::object(), units = json::object(), stderrs = json::object();
    const int offset = s.final_structure.EffectOffset(static_cast<int>(e));
    for (std::size_t j = 0; j < instance.parameters.size(); ++j) {
      const std::size_t i = static_cast<std::size_t>(offset) + j;
      parameters[instance.parameters[j].name] = s.final_theta[i] * info[i].scale;
      units[instance.parameters[j].name] = instance.parameters[j].unit;
      stderrs[instance.parameters[j].name] = model::NumberOrNull(s.final_stderr[i] * info[i].scale);
    }
    std::string generalizes;
    for (const auto& change : s.changes) {
      if (change.effect == instance.type()) generalizes = change.generalizes;
    }
    effects.push_back({{"type", instance.type()},
                       {"generalizes", generalizes.empty() ? json(nullptr) : json(generalizes)},
                       {"parameters", parameters},
                       {"units", units},
                       {"stderr", stderrs}});
  }
  json changes = json::array();
  for (const auto& ch : s.changes) {
    changes.push_back({{"change", ch.change},
                       {"select_rmse_after", model::NumberOrNull(ch.select_rmse_after * u)},
                       {"delta_bic", model::NumberOrNull(ch.delta_bic)}});
  }
  json tests = json::array();
  for (const auto& t : s.tests) {
    json entry = {{"name", t.range.name},
                  {"rows", json::array({t.range.rows.begin, t.range.rows.end})},
                  {"rmse", model::NumberOrNull(t.final_run.rmse * u)},
                  {"nrmse", model::NumberOrNull(t.final_run.nrmse)},
                  {"fit_pct", model::NumberOrNull(t.final_run.fit_pct)},
                  {"scored", t.final_run.scored},
                  {"diverged", t.final_run.diverged},
                  {"baseline", RunJson(t.baseline_run, u)},
                  {"equation_error", RunJson(t.equation_error_run, u)}};
    tests.push_back(entry);
  }
  const std::string out_unit = c.signals.output_unit.symbol.empty() ? "1" : c.signals.output_unit.symbol;
  const auto score = [&](const fit::SystemScore& sc, const fit::OscillatorStructure& st) {
    return json{{"rmse", model::NumberOrNull(sc.training_rmse * u)},
                {"select_rmse", model::NumberOrNull(sc.select_rmse * u)},
                {"fit_bic", model::NumberOrNull(sc.fit_bic)},
                {"parameters", sc.parameters},
                {"n", sc.n},
                {"structure", StructureJson(st)}};
  };
  return {{"schema", "qcar.system_report"},
          {"version", 1},
          {"structure", c.args.structure},
          {"equation", "m y'' + F_d(y') + F_s(y) + effects(y, y', z) = b u + f0"},
          {"units",
           {{"errors", "rmse, select_rmse, rms in the output column's unit (" + out_unit +
                           "); nrmse = rmse / std(y) of the scored rows; fit_pct = 100 (1 - nrmse)"},
            {"parameters", "SI, the unit beside each"},
            {"frequency", "Hz"}}},
          {"input",
           {{"file", c.args.data},
            {"sha256", c.sha256},
            {"input", c.signals.input_name},
            {"input_unit", c.signals.input_unit.symbol},
            {"output", c.signals.output_name},
            {"output_unit", c.signals.output_unit.symbol},
            {"input_unit_source", model::ToString(c.signals.input_unit_source)},
            {"output_unit_source", model::ToString(c.signals.output_unit_source)},
            {"assume_si", c.args.csv.assume_si},
            {"csv", CsvFormatJson(c.format)},
            {"sample_rate_hz", 1 / c.record.sample_period},
            {"rows", c.record.size()}}},
          {"protocol",
           {{"training_rows", RowsJson(c.training)},
            {"fit_rows", RowsJson(s.split.training)},
            {"select_rows", RowsJson(s.split.select)},
            {"chosen_by", "select"},
            {"select", "contiguous blocks: block (s + 2) mod " + std::to_string(c.args.holdout_blocks) +
                            " of each training range s; free run from an initial state estimated on its first " +
                            std::to_string(c.args.init_samples > 0 ? c.args.init_samples : 50) +
                            " samples, scored after them"},
            {"acceptance", "training delta BIC > " + Format(c.args.min_delta_bic) + " and a select RMSE lower by " +
                               Format(c.args.min_improvement_pct) + " % or more, screened on the first " +
                               std::to_string(fit::SystemIdentifyOptions{}.screen_samples) +
                               " training samples and confirmed on all; the lowest select RMSE is taken"},
            {"init_samples", c.args.init_samples},
            {"initial_state", c.args.initial_state},
            {"test_initial", c.args.test_initial},
            {"tests", "scored once, after every choice, never used in fitting or selection"}}},
          {"simulation",
           {{"method", "rk4"},
            {"substeps", s.substeps},
            {"input_hold", c.args.input_hold},
            {"omega0_rad_s", s.omega0},
            {"shooting_samples", s.shooting_samples}}},
          {"parameters", ParametersJson(s.final_structure, s.final_theta, s.final_stderr)},
          {"baseline", score(s.baseline, s.baseline_structure)},
          {"final", score(s.final, s.final_structure)},
          {"equation_error",
           {{"parameters", ParametersJson(s.final_structure, s.equation_error_theta, {})},
            {"note", "the final structure fitted by equation error on the training rows (started from the "
                     "simulation-error solution), scored by simulation on the tests"}}},
          {"effects_added", effects},
          {"changes", changes},
          {"steps", steps},
          {"tests", tests},
          {"residual",
           [&] {
             json r = ResidualJson(s.residual_after, u);
             r["rows"] = json::array({s.residual_range.begin, s.residual_range.end});
             r["before"] = ResidualJson(s.residual_before, u);
             return r;
           }()},
          {"warnings", s.warnings},
          {"seconds", s.seconds},
          {"cpu_seconds", s.cpu_seconds},
          {"qcar_version", kVersion}};
}

model::SystemModel BuildModel(const Context& c, const fit::SystemIdentifySummary& s) {
  model::SystemModel m;
  m.structure = model::kOscillatorStructure;
  m.input = {c.signals.input_name, c.signals.input_unit.symbol, model::SiSymbol(c.signals.input_unit.dimension)};
  m.output = {c.signals.output_name, c.signals.output_unit.symbol, model::SiSymbol(c.signals.output_unit.dimension)};
  m.oscillator = fit::ToOscillatorModel(s.final_structure, s.final_theta, s.final_stderr);
  m.simulation.sample_rate_hz = 1 / c.record.sample_period;
  m.simulation.substeps = s.substeps;
  m.simulation.input_hold = c.args.input_hold;
  m.input_domain_si = {HUGE_VAL, -HUGE_VAL};
  m.output_domain_si = {HUGE_VAL, -HUGE_VAL};
  for (const auto& r : c.training) {
    for (int i = r.begin; i < r.end; ++i) {
      const auto k = static_cast<std::size_t>(i);
      m.input_domain_si = {std::min(m.input_domain_si[0], c.record.u[k]), std::max(m.input_domain_si[1], c.record.u[k])};
      m.output_domain_si = {std::min(m.output_domain_si[0], c.record.y[k]), std::max(m.output_domain_si[1], c.record.y[k])};
    }
  }
  for (const auto& r : c.training) m.fit.training_rows.push_back({r.begin, r.end});
  m.fit.training_rmse = std::sqrt(s.final_fit.sse / std::max(1, s.final_fit.samples)) * c.to_output;
  m.fit.select_rmse = s.final.select_rmse * c.to_output;
  m.fit.init_samples = c.args.init_samples;
  bool per_range = s.final_fit.segments.size() == c.training.size();
  for (std::size_t i = 0; per_range && i < c.training.size(); ++i) {
    per_range = s.final_fit.segments[i].begin == c.training[i].begin;
  }
  if (per_range) {
    const std::vector<double> scales = s.final_structure.StateScales();
    for (const std::vector<double>& x0 : s.final_fit.initial_states) {
      std::vector<double> si(x0.size());
      for (std::size_t j = 0; j < x0.size(); ++j) si[j] = x0[j] * scales[j];
      m.fit.initial_states_si.push_back(si);
    }
  }
  m.provenance.file = c.args.data;
  m.provenance.sha256 = c.sha256;
  m.provenance.columns = {{"input", c.signals.input_name}, {"output", c.signals.output_name},
                          {"input_unit", c.signals.input_unit.symbol}, {"output_unit", c.signals.output_unit.symbol},
                          {"input_unit_source", model::ToString(c.signals.input_unit_source)},
                          {"output_unit_source", model::ToString(c.signals.output_unit_source)},
                          {"t", c.args.t_column.empty() ? json(nullptr) : json(c.args.t_column)}};
  m.provenance.options = {{"command", "identify-system"},
                          {"max_degree", c.args.max_degree},
                          {"effects", c.args.effects_given ? json(c.args.effects) : json("all")},
                          {"input_hold", c.args.input_hold},
                          {"init_samples", c.args.init_samples},
                          {"holdout_blocks", c.args.holdout_blocks},
                          {"min_delta_bic", c.args.min_delta_bic},
                          {"csv", CsvFormatJson(c.format)},
                          {"assume_si", c.args.csv.assume_si}};
  m.provenance.version = kVersion;
  return m;
}

void PrintSummary(const Context& c, const fit::SystemIdentifySummary& s, std::ostream& out) {
  const double u = c.to_output;
  const std::string unit = c.signals.output_unit.symbol;
  out << "  step  change                                         select RMSE       dBIC  result\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      char line[320];
      if (!t.applicable) {
        std::snprintf(line, sizeof line, "  %4zu  %-44s  not tried (%s)\n", step + 1, t.change.c_str(), t.why_not.c_str());
      } else if (t.failed) {
        std::snprintf(line, sizeof line, "  %4zu  %-44s  failed (%s)\n", step + 1, t.change.c_str(), t.message.c_str());
      } else {
        std::snprintf(line, sizeof line, "  %4zu  %-44s  %12s %10s  %s\n", step + 1, t.change.c_str(),
                      Format(t.select_rmse * u).c_str(), Format(t.delta_bic, "%.1f").c_str(),
                      t.added ? "ADDED" : (t.qualifies ? "qualifies" : "-"));
      }
      out << line;
    }
  }
  out << "\n              parameters  training RMSE   select RMSE  [" << unit << "]\n";
  const auto row = [&](const char* name, const fit::SystemScore& sc) {
    char line[200];
    std::snprintf(line, sizeof line, "  %-10s  %10d  %13s %13s\n", name, sc.parameters, Format(sc.training_rmse * u).c_str(),
                  Format(sc.select_rmse * u).c_str());
    out << line;
  };
  row("baseline", s.baseline);
  row("final", s.final);
  out << "\nfinal model (SI, +- one standard error):\n";
  const std::vector<fit::ParameterInfo> info = s.final_structure.Describe();
  for (std::size_t i = 0; i < info.size(); ++i) {
    out << "  " << info[i].name << " = " << Format(s.final_theta[i] * info[i].scale, "%.8g") << " "
        << info[i].unit << "  +- " << Format(s.final_stderr[i] * info[i].scale, "%.3g") << "\n";
  }
  out << "effects added:";
  if (s.final_structure.effects.empty()) out << " none";
  for (const auto& e : s.final_structure.effects) out << " " << e.type();
  out << "\n";
  if (!s.tests.empty()) {
    out << "\ntests (free run, " << c.args.init_samples << " initial samples not scored), RMSE [" << unit << "]:\n";
    out << "  name                        final   fit %    baseline (linear)   equation error (same structure)\n";
    for (const auto& t : s.tests) {
      char line[320];
      std::snprintf(line, sizeof line, "  %-20s %12s %7s %19s %33s\n", t.range.name.c_str(),
                    Format(t.final_run.rmse * u).c_str(), Format(t.final_run.fit_pct, "%.2f").c_str(),
                    Format(t.baseline_run.rmse * u).c_str(), Format(t.equation_error_run.rmse * u).c_str());
      out << line;
    }
  }
  const auto& w = s.residual_after.whiteness;
  out << "\nresidual (training simulation): RMS " << Format(s.residual_after.rms * u) << " " << unit
      << ", Ljung-Box p = " << Format(w.p_value, "%.3g") << " -> " << (w.white ? "white" : "NOT white")
      << ", dominant frequency " << Format(s.residual_after.peak.frequency_hz, "%.4g") << " Hz ("
      << Format(100 * s.residual_after.peak.power_fraction, "%.0f") << " % of the power)\n";
  out << "substeps " << s.substeps << ", input hold " << c.args.input_hold << ", " << Format(s.seconds, "%.1f")
      << " s (" << Format(s.cpu_seconds, "%.1f") << " s of processor time)\n";
}

// The final model's simulation over the longest training range: t (s from
// the record's first row), measured, simulated and residual (simulated -
// measured) in the output's unit.
std::string SimulationCsv(const Context& c, const fit::SystemIdentifySummary& s, bool with_units) {
  std::ostringstream csv;
  csv.precision(17);
  const std::string u = c.signals.output_unit.symbol;
  if (with_units) {
    // Header first (numpy and pandas read it as it is); the rows are the
    // report's residual range, simulated from its fitted initial state.
    csv << "t [s],measured [" << u << "],simulated [" << u << "],residual [" << u << "]\n";
  } else {
    csv << "t,measured,simulated,residual\n";
  }
  const fit::SampleRange r = s.residual_range;
  for (int i = 0; i < r.size(); ++i) {
    const double y = c.record.y[static_cast<std::size_t>(r.begin + i)];
    const double e = s.final_residual[static_cast<std::size_t>(i)];
    csv << (r.begin + i) * c.record.sample_period << "," << y * c.to_output << "," << (y + e) * c.to_output << ","
        << e * c.to_output << "\n";
  }
  return csv.str();
}

void Plot(const Context& c, const fit::SystemIdentifySummary& s) {
  const std::string dir = MakeTemporaryDirectory();
  {
    std::ofstream data(dir + "/system.csv");
    data << SimulationCsv(c, s, false);
  }
  std::string title = c.args.data + ": training simulation, residual RMS " +
                      Format(s.residual_after.rms * c.to_output, "%.4g") + " " + c.signals.output_unit.symbol;
  try {
    DrawFigure("plot_system.py", c.args.plot_out,
               {"--data=" + dir + "/system.csv",
                "--ylabel=" + c.signals.output_name + " [" + c.signals.output_unit.symbol + "]", "--title=" + title},
               {c.args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

int RunIdentifySystem(const IdentifySystemArguments& args) {
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  if (args.structure == "quarter-car") return RunQuarterCar(args);
  if (args.structure != "oscillator") {
    throw CLI::ValidationError("--structure", "'" + args.structure + "' is not a structure qcar identifies (oscillator, quarter-car)");
  }
  if (args.input.empty() || args.output.empty()) {
    throw CLI::ValidationError("--input/--output", "--structure oscillator needs --input and --output");
  }
  if (args.t_column.empty() == !(args.fs > 0)) throw CLI::ValidationError("--t/--fs", "give exactly one of --t and --fs");
  const std::string bytes = model::ReadFile(args.data);
  const model::Table table = model::ParseTable(bytes, args.data, args.csv);
  fit::SystemColumns columns;
  columns.input = fit::ParseColumnSpec(args.input, table);
  columns.output = fit::ParseColumnSpec(args.output, table);
  columns.t = args.t_column;
  columns.sample_rate = args.fs;
  fit::SystemSignals signals;
  const fit::SystemRecord record = fit::ReadSystemRecord(table, columns, &signals);
  // After the input is read (so that no output can replace it), before the work.
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--report", args.report_out, ""},
                {"--model-out", args.model_out, ""},
                {"--residual-out", args.residual_out, ""},
                {"--plot", args.plot_out, "a figure is not written to standard output"}},
               args.force);

  std::vector<fit::NamedRange> tests;
  std::vector<fit::SampleRange> taken;
  for (std::size_t i = 0; i < args.test_rows.size(); ++i) {
    fit::NamedRange r = fit::ParseRowRange(args.test_rows[i], record.size(), true, "--test-rows");
    if (r.name.empty()) r.name = "test" + std::to_string(i + 1);
    for (const auto& other : tests) {
      if (other.name == r.name) throw model::InputError("", 0, "--test-rows", "two test ranges are named '" + r.name + "'");
    }
    tests.push_back(r);
    taken.push_back(r.rows);
  }
  std::vector<fit::SampleRange> training;
  if (!args.rows.empty()) {
    const fit::SampleRange r = fit::ParseRowRange(args.rows, record.size(), false, "--rows").rows;
    for (const auto& t : tests) {
      if (t.rows.begin < r.end && r.begin < t.rows.end) {
        throw model::InputError("", 0, "--rows", "the training rows overlap the test rows '" + t.name + "'");
      }
    }
    training.push_back(r);
  } else {
    training = fit::ComplementRanges(record.size(), taken);
  }
  if (training.empty()) throw model::InputError("", 0, "--rows", "no training rows are left");

  fit::SystemIdentifyOptions options;
  options.max_degree = args.max_degree;
  options.all_effects = !args.effects_given;
  for (const std::string& e : args.effects) {
    if (e != "none") options.effects.push_back(e);
  }
  options.fixed_mass = args.mass;
  options.substeps = args.substeps;
  try {
    options.hold = sim::ParseInputHold(args.input_hold);
    options.test_initial = fit::ParseInitialState(args.initial_state);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("options", e.what());
  }
  options.init_samples = args.init_samples;
  for (const std::string& entry : args.test_initial) {
    const std::size_t equals = entry.find('=');
    const std::string name = equals == std::string::npos ? "" : entry.substr(0, equals);
    if (std::none_of(tests.begin(), tests.end(), [&](const fit::NamedRange& t) { return t.name == name; })) {
      throw CLI::ValidationError("--test-initial", "'" + entry + "': expected NAME=RULE with NAME a --test-rows name");
    }
    try {
      options.test_initial_by_name[name] = fit::ParseInitialState(entry.substr(equals + 1));
    } catch (const std::invalid_argument& e) {
      throw CLI::ValidationError("--test-initial", e.what());
    }
  }
  options.holdout_blocks = args.holdout_blocks;
  options.min_delta_bic = args.min_delta_bic;
  options.min_improvement = args.min_improvement_pct / 100;
  options.shooting_samples = args.shooting_samples;
  options.whiteness.lags = args.lb_lags;
  options.whiteness.level = args.lb_level;
  if (std::string error; !options.IsValid(&error)) throw CLI::ValidationError("identify-system options", error);
  if (args.mass > 0 && record.output != model::Dimension::kLength) {
    throw CLI::ValidationError("--mass", "a fixed mass needs an output in a length unit");
  }

  fit::SystemIdentifySummary summary;
  try {
    summary = fit::IdentifySystem(record, training, tests, options);
  } catch (const std::invalid_argument& e) {
    throw model::InputError(args.data, 0, "--rows", e.what());
  } catch (const std::runtime_error& e) {
    throw model::InputError(args.data, 0, "", e.what());
  }
  for (const auto& warning : summary.warnings) std::cerr << "qcar identify-system: warning: " << warning << "\n";
  const Context context{args,     record, signals, training, model::Sha256Hex(bytes), 1 / signals.output_unit.to_si,
                        table.format()};
  if (args.quiet) {
    std::cout << "result: select RMSE " << Format(summary.baseline.select_rmse * context.to_output) << " -> "
              << Format(summary.final.select_rmse * context.to_output) << " " << signals.output_unit.symbol << ", "
              << summary.baseline.parameters << " -> " << summary.final.parameters << " parameters\n";
  } else {
    std::cout << args.data << ": " << signals.output_name << " [" << signals.output_unit.symbol << "] driven by "
              << signals.input_name << " [" << signals.input_unit.symbol << "], " << record.size() << " rows at "
              << Format(1 / record.sample_period) << " Hz, structure oscillator\n\n";
    PrintSummary(context, summary, std::cout);
  }
  if (!args.report_out.empty()) {
    model::WriteOutputFile(args.report_out,
                           ReportJson(context, summary).dump(2, ' ', false, json::error_handler_t::replace) + "\n",
                           {args.force, "--report"});
    if (!args.quiet) std::cout << "wrote " << args.report_out << "\n";
  }
  if (!args.model_out.empty()) {
    model::WriteSystemModel(args.model_out, BuildModel(context, summary), {args.force, "--model-out"});
    if (!args.quiet) std::cout << "wrote " << args.model_out << "\n";
  }
  if (!args.residual_out.empty()) {
    model::WriteOutputFile(args.residual_out, SimulationCsv(context, summary, true), {args.force, "--residual-out"});
    if (!args.quiet) std::cout << "wrote " << args.residual_out << "\n";
  }
  if (!args.plot_out.empty()) {
    Plot(context, summary);
    if (!args.quiet) std::cout << "wrote " << args.plot_out << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddIdentifySystemCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<IdentifySystemArguments>();
  CLI::App* cmd = app.add_subcommand(
      "identify-system", "Identify a dynamic system by simulation error; score it on held-out and test rows");
  cmd->add_option("data", args->data, "CSV file with the input and output columns")->required();
  cmd->add_option("--structure", args->structure, "system structure: oscillator (default) or quarter-car (a rig record)")
      ->check(OneOf({"oscillator", "quarter-car"}));
  cmd->add_option("--input", args->input, "oscillator: input column, COL[:UNIT] (name or 1-based index)");
  cmd->add_option("--output", args->output, "oscillator: output column, COL[:UNIT]");
  cmd->add_option("--t", args->t_column, "time column, COL[:UNIT] (uniformly sampled)");
  cmd->add_option("--fs", args->fs, "sample rate [Hz], without a time column")->check(CLI::PositiveNumber);
  AddCsvOptions(*cmd, args->csv, "DATA.csv");
  cmd->add_option("--rows", args->rows, "training rows A:B (0-based, half-open; default: all rows not in --test-rows)");
  cmd->add_option("--test-rows", args->test_rows, "test rows [NAME=]A:B, never used for any choice (repeatable)");
  cmd->add_option("--init-samples", args->init_samples,
                  "samples at the start of each held-out and test range for the initial state, not scored (50)")
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--max-degree", args->max_degree, "highest degree of F_s and F_d tried (default 3)")
      ->check(CLI::Range(1, sim::kOscillatorMaxDegree));
  cmd->add_option("--effects", args->effects, "effect types to try, comma separated, or none (default: all)")
      ->delimiter(',')
      ->each([args](const std::string&) { args->effects_given = true; });
  cmd->add_option("--substeps", args->substeps, "RK4 steps per sample (default: from the linear model)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--input-hold", args->input_hold, "input between samples: zoh, linear or cubic (default cubic)")
      ->check(OneOf({"zoh", "linear", "cubic"}));
  cmd->add_option("--initial-state", args->initial_state,
                  "initial state of held-out and test runs: estimate (default), rest or periodic (tests only)")
      ->check(OneOf({"estimate", "rest", "periodic"}));
  cmd->add_option("--test-initial", args->test_initial,
                  "NAME=estimate|rest|periodic: the initial state of one test range (repeatable)");
  cmd->add_option("--holdout-blocks", args->holdout_blocks, "contiguous blocks per training range, one held out (5)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--min-delta-bic", args->min_delta_bic, "BIC drop a change needs (default 10)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-improvement", args->min_improvement_pct,
                  "select RMSE drop a change needs, percent (default 2)")
      ->check(CLI::Range(0.0, 99.0));
  cmd->add_option("--shooting-samples", args->shooting_samples,
                  "multiple-shooting segment length for the linear start (0: about 20 periods; -1: none)")
      ->check(CLI::Range(-1, 100000000));
  cmd->add_option("--mass", args->mass, "hold the mass at this value [kg] and fit the input gain instead")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lb-lags", args->lb_lags, "Ljung-Box lags (default 20)")->check(CLI::Range(1, 10000));
  cmd->add_option("--lb-level", args->lb_level, "Ljung-Box significance level (default 0.01)")->check(CLI::Range(1e-12, 0.5));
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
  AddRigOptions(*cmd, args->rig);
  AddForceFlag(*cmd, args->force);
  cmd->callback([&action, args] { action = [args] { return RunIdentifySystem(*args); }; });
}

}  // namespace qcar::tools
