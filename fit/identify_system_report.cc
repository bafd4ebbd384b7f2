// `qcar identify-system` as a library (fit/identify_system_report.h): the
// reports of both structures, shared by the command line and the Python
// module.

#include "fit/identify_system_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "fit/system_model_io.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/json_fields.h"
#include "model/strict_json.h"
#include "model/vehicle.h"
#include "model/version.h"
#include "sim/sampled_input.h"

namespace qcar::fit {
namespace {

using nlohmann::json;

// A number as the summaries print it ("-" when not finite).
std::string FormatNumber(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// --- oscillator ------------------------------------------------------------------
namespace oscillator_report {

std::string Format(double v, const char* format = "%.6g") { return FormatNumber(v, format); }

json RowsJson(const std::vector<fit::SampleRange>& ranges) {
  json out = json::array();
  for (const auto& r : ranges) out.push_back(json::array({r.begin, r.end}));
  return out;
}

// Everything the report and the model file need besides the summary.
struct Context {
  const IdentifySystemSettings& args;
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
            {"sha256", c.sha256.empty() ? json(nullptr) : json(c.sha256)},
            {"input", c.signals.input_name},
            {"input_unit", c.signals.input_unit.symbol},
            {"output", c.signals.output_name},
            {"output_unit", c.signals.output_unit.symbol},
            {"input_unit_source", model::ToString(c.signals.input_unit_source)},
            {"output_unit_source", model::ToString(c.signals.output_unit_source)},
            {"assume_si", c.args.csv.assume_si},
            {"csv", model::CsvFormatJson(c.format)},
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
                          {"csv", model::CsvFormatJson(c.format)},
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


}  // namespace oscillator_report

// --- quarter car -----------------------------------------------------------------
namespace rig_report {

std::string Format(double v, const char* format = "%.4g") { return FormatNumber(v, format); }

// Per signal: SI values in the column's unit, keyed by signal name.
json PerSignal(const fit::RigRecord& r, const std::vector<double>& si) {
  json out = json::object();
  for (std::size_t j = 0; j < r.signals.size() && j < si.size(); ++j) {
    out[fit::RigSignalName(r.signals[j].kind)] = model::NumberOrNull(si[j] / r.signals[j].unit.to_si);
  }
  return out;
}

json ScoreJson(const fit::RigRecord& r, const fit::RigScore& s, const fit::RigModel& m) {
  return {{"rmse", PerSignal(r, s.training_rmse)},
          {"holdout_rmse", PerSignal(r, s.holdout_rmse)},
          {"holdout_misfit", model::NumberOrNull(s.holdout_misfit)},
          {"training_bic", model::NumberOrNull(s.training_bic)},
          {"parameters", s.parameters},
          {"law_factors", {{"spring", m.law_factor[0]}, {"damper", m.law_factor[1]}, {"tire", m.law_factor[2]}}},
          {"mass_factors", {{"sprung", m.mass_factor[0]}, {"unsprung", m.mass_factor[1]}}},
          {"sprung_mass_kg", m.vehicle.sprung_mass * m.mass_factor[0]},
          {"unsprung_mass_kg", m.vehicle.unsprung_mass * m.mass_factor[1]}};
}

json EffectJson(const fit::RigEffect& e) {
  json parameters = json::object(), units = json::object(), settings = json::object();
  for (std::size_t i = 0; i < e.term.parameters.size(); ++i) {
    parameters[e.term.parameter_names[i]] = e.term.parameters[i];
    units[e.term.parameter_names[i]] = e.term.parameter_units[i];
  }
  for (std::size_t i = 0; i < e.term.settings.size(); ++i) settings[e.term.setting_names[i]] = e.term.settings[i];
  return {{"component", fit::ToString(e.component)},
          {"type", e.term.type},
          {"parameters", parameters},
          {"units", units},
          {"settings", settings},
          {"equivalent_components", e.equivalent},
          {"coordinates", "the component law file's: its input sense and unit scale, SI"}};
}

json ReportJson(const IdentifySystemSettings& a, const std::string& sha256, const fit::RigRecord& r, const std::vector<fit::RigRecord>& validation,
                const fit::RigIdentifySummary& s) {
  json signals = json::array();
  for (std::size_t j = 0; j < r.signals.size(); ++j) {
    const auto& sig = r.signals[j];
    signals.push_back({{"name", fit::RigSignalName(sig.kind)},
                       {"column", sig.column},
                       {"unit", sig.unit.symbol.empty() ? model::SiSymbol(sig.unit.dimension) : sig.unit.symbol},
                       {"noise", s.noise[j] / sig.unit.to_si},
                       {"rest_level", sig.rest_level / sig.unit.to_si}});
  }
  json steps = json::array();
  for (const auto& trials : s.steps) {
    json list = json::array();
    for (const auto& t : trials) {
      json e = {{"change", t.label}, {"component", fit::ToString(t.component)}, {"effect", t.effect},
                {"applicable", t.applicable}};
      if (!t.applicable) {
        e["why_not"] = t.why_not;
      } else if (t.failed) {
        e["failed"] = true;
        e["message"] = t.message;
      } else {
        e["holdout_misfit"] = model::NumberOrNull(t.holdout_misfit);
        e["delta_bic"] = model::NumberOrNull(t.delta_bic);
        e["explained"] = model::NumberOrNull(t.explained);
        e["qualifies"] = t.qualifies;
        e["added"] = t.added;
        if (!t.message.empty()) e["message"] = t.message;
      }
      list.push_back(e);
    }
    steps.push_back(list);
  }
  json effects = json::array();
  for (const auto& e : s.added) effects.push_back(EffectJson(e));
  json tests = json::array();
  for (std::size_t i = 0; i < s.tests.size(); ++i) {
    const auto& t = s.tests[i];
    const fit::RigRecord& rec = i == 0 && t.name == "tail" ? r : validation[i - (s.tests[0].name == "tail" ? 1 : 0)];
    tests.push_back({{"name", t.name},
                     {"rows", json::array({t.rows.begin, t.rows.end})},
                     {"diverged", t.diverged},
                     {"rmse", PerSignal(rec, t.final_rmse)},
                     {"baseline", {{"rmse", PerSignal(rec, t.baseline_rmse)}}}});
  }
  json residual = json::object();
  bool all_white = true;
  for (std::size_t j = 0; j < r.signals.size(); ++j) {
    const auto& after = s.residual_after[j];
    const auto& before = s.residual_before[j];
    all_white = all_white && after.whiteness.white;
    const double to = 1 / r.signals[j].unit.to_si;
    residual[fit::RigSignalName(r.signals[j].kind)] = {
        {"white", after.whiteness.white},
        {"p_value", model::NumberOrNull(after.whiteness.p_value)},
        {"rms", model::NumberOrNull(after.rms * to)},
        {"dominant_frequency_hz", model::NumberOrNull(after.peak.frequency_hz)},
        {"before", {{"white", before.whiteness.white}, {"rms", model::NumberOrNull(before.rms * to)}}}};
  }
  residual["white"] = all_white;
  return {{"schema", "qcar.system_report"},
          {"version", 1},
          {"structure", "quarter-car"},
          {"units",
           {{"errors", "rmse, holdout_rmse, rms, noise in each signal's column unit"},
            {"misfit", "mean square error over signals and rows in units of each signal's noise (1: at the noise)"},
            {"parameters", "SI, in the coordinates of the component's law file"}}},
          {"input",
           {{"file", a.data},
            {"sha256", sha256.empty() ? json(nullptr) : json(sha256)},
            {"road", r.road_column},
            {"road_unit", r.road_unit.symbol},
            {"sample_rate_hz", 1 / r.sample_period},
            {"rows", r.size()},
            {"rest_samples", a.rest_samples},
            {"vehicle", a.vehicle}}},
          {"signals", signals},
          {"protocol",
           {{"test_rows", json::array({s.test_rows.begin, s.test_rows.end})},
            {"fit_rows", [&] {
               json out = json::array();
               for (const auto& p : s.split.training) out.push_back(json::array({p.begin, p.end}));
               return out;
             }()},
            {"holdout_rows", [&] {
               json out = json::array();
               for (const auto& p : s.split.select) out.push_back(json::array({p.begin, p.end}));
               return out;
             }()},
            {"acceptance", "training delta BIC > " + Format(a.min_delta_bic) + ", held-out misfit lower by " +
                               Format(a.min_improvement_pct) +
                               " % or more, and a held-out misfit (mean square error in noise units) of at most " +
                               Format(a.max_misfit) + " after it"},
            {"simulation", "qcar sim's quarter car (RK4, " + std::to_string(s.substeps) +
                               " steps per sample, the road a cubic B-spline through its samples) from static equilibrium"}}},
          {"baseline", ScoreJson(r, s.baseline_score, s.baseline)},
          {"reference", ScoreJson(r, s.reference_score, s.reference)},
          {"final", ScoreJson(r, s.final_score, s.final)},
          {"effects_added", effects},
          {"steps", steps},
          {"tests", tests},
          {"residual", residual},
          {"warnings", s.warnings},
          {"simulations", s.simulations},
          {"seconds", s.seconds},
          {"cpu_seconds", s.cpu_seconds},
          {"qcar_version", kVersion}};
}

void PrintSummary(const fit::RigRecord& r, const fit::RigIdentifySummary& s, std::ostream& out) {
  out << "  step  change                                             misfit      dBIC  explained  result\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      char line[400];
      if (!t.applicable) continue;
      if (t.failed) {
        std::snprintf(line, sizeof line, "  %4zu  %-48s  failed (%.80s)\n", step + 1, t.label.c_str(), t.message.c_str());
      } else {
        std::snprintf(line, sizeof line, "  %4zu  %-48s  %9s %9s %9s %%  %s\n", step + 1, t.label.c_str(),
                      Format(t.holdout_misfit).c_str(), Format(t.delta_bic, "%.1f").c_str(),
                      Format(100 * t.explained, "%.0f").c_str(),
                      t.added ? "ADDED" : (t.qualifies ? "qualifies" : "-"));
      }
      out << line;
    }
  }
  out << "\nRMSE per signal (training rows; tests below)   baseline    factors     final     noise\n";
  for (std::size_t j = 0; j < r.signals.size(); ++j) {
    const double to = 1 / r.signals[j].unit.to_si;
    char line[300];
    std::snprintf(line, sizeof line, "  %-18s [%-6s]                  %10s %10s %10s %10s\n",
                  fit::RigSignalName(r.signals[j].kind).c_str(), r.signals[j].unit.symbol.c_str(),
                  Format(s.baseline_score.training_rmse[j] * to).c_str(),
                  Format(s.reference_score.training_rmse[j] * to).c_str(),
                  Format(s.final_score.training_rmse[j] * to).c_str(), Format(s.noise[j] * to).c_str());
    out << line;
  }
  out << "effects added:";
  if (s.added.empty()) out << " none";
  for (const auto& e : s.added) {
    out << " " << fit::ToString(e.component) << " " << e.term.type;
    for (std::size_t i = 0; i < e.term.parameters.size(); ++i) {
      out << (i == 0 ? " (" : ", ") << e.term.parameter_names[i] << " " << Format(e.term.parameters[i]) << " "
          << e.term.parameter_units[i];
    }
    if (!e.term.parameters.empty()) out << ")";
    if (!e.equivalent.empty()) out << " [the same force on the spring]";
  }
  out << "\nlaw factors (final): spring " << Format(s.final.law_factor[0], "%.4f") << ", damper "
      << Format(s.final.law_factor[1], "%.4f") << ", tire " << Format(s.final.law_factor[2], "%.4f") << "\n";
  bool white = true;
  for (const auto& res : s.residual_after) white = white && res.whiteness.white;
  out << "residual: " << (white ? "white on every signal" : "NOT white") << " (Ljung-Box per signal)\n";
  for (const auto& t : s.tests) {
    out << "test " << t.name << (t.diverged ? " (diverged)" : "") << ":";
    for (std::size_t j = 0; j < t.final_rmse.size() && j < r.signals.size(); ++j) {
      out << " " << fit::RigSignalName(r.signals[j].kind) << " " << Format(t.baseline_rmse[j] / r.signals[j].unit.to_si)
          << " -> " << Format(t.final_rmse[j] / r.signals[j].unit.to_si);
    }
    out << "\n";
  }
  out << Format(s.seconds, "%.1f") << " s (" << Format(s.cpu_seconds, "%.1f") << " s of processor time), "
      << s.simulations << " simulations, " << s.substeps << " RK4 steps per sample\n";
}

model::ComponentModel LoadComponent(const model::LawReference& law) {
  if (law.model) return *law.model;
  if (law.file.rfind("builtin:", 0) == 0) {
    return model::ComponentModelFromJson(model::ParseJsonStrictly(model::BuiltinFile(law.file.substr(8)), law.file),
                                         law.file);
  }
  return model::ReadComponentModel(law.file);
}

// A component model for an inline law (coefficients in the vehicle file).
model::ComponentModel InlineComponent(const model::LawReference& law, fit::RigComponent c) {
  model::ComponentModel m;
  m.component = c == fit::RigComponent::kSpring ? model::ComponentKind::kSpring
                                                : (c == fit::RigComponent::kDamper ? model::ComponentKind::kDamper
                                                                                   : model::ComponentKind::kTire);
  const bool velocity = c == fit::RigComponent::kDamper;
  m.input = {velocity ? "velocity" : "deflection", velocity ? "m/s" : "m",
             law.sense == model::Sense::kExtension ? "extension positive" : "compression positive"};
  m.output = {"force", "N", law.sense == model::Sense::kExtension ? "resisting extension positive"
                                                                    : "resisting compression positive"};
  m.degree = static_cast<int>(law.coefficients_si.size()) - 1;
  m.coefficients = m.coefficients_si = m.scaled_coefficients = law.coefficients_si;
  const double lo = std::isfinite(law.lower) ? law.lower : -1e3, hi = std::isfinite(law.upper) ? law.upper : 1e3;
  m.domain = m.domain_si = {lo, hi};
  m.selection = "inline law of the vehicle file";
  m.stats.cv_rmse = NAN;
  m.provenance.version = kVersion;
  return m;
}

void WriteModels(const IdentifySystemSettings& a, const model::VehicleDefinition& given,
                 const fit::RigIdentifySummary& s, const std::string& dir, const model::OutputOptions& options) {
  model::VehicleDefinition definition = given;
  std::filesystem::create_directories(dir);
  definition.sprung_mass *= s.final.mass_factor[0];
  definition.unsprung_mass *= s.final.mass_factor[1];
  json vehicle = model::VehicleDefinitionToJson(definition);
  const fit::RigComponent components[] = {fit::RigComponent::kSpring, fit::RigComponent::kDamper,
                                          fit::RigComponent::kTire};
  for (fit::RigComponent c : components) {
    const std::string role = fit::ToString(c);
    model::ComponentSpec& spec = c == fit::RigComponent::kSpring
                                     ? definition.spring
                                     : (c == fit::RigComponent::kDamper ? definition.damper : definition.tire);
    const double factor = s.final.law_factor[static_cast<std::size_t>(c)];
    model::ComponentModel m = spec.law.file.empty() && !spec.law.model ? InlineComponent(spec.law, c)
                                                                         : LoadComponent(spec.law);
    for (auto* list : {&m.coefficients, &m.coefficients_si, &m.scaled_coefficients}) {
      for (double& v : *list) v *= factor;
    }
    for (const fit::RigEffect& e : s.final.effects) {
      if (e.component == c) m.effects.push_back(e.term);
    }
    m.uncertainty.reset();
    m.robust.reset();
    m.provenance.options["identify_system"] = {{"rig_record", a.data}, {"law_factor", factor}};
    const std::string file = role + ".json";
    model::WriteComponentModel((std::filesystem::path(dir) / file).string(), m, options);
    vehicle[role]["law"] = file;
    // A similarity scaling would be recomputed from the new law (and undo the
    // factor); the resolved factors keep the mapping exactly.
    const model::ComponentLaws& laws = c == fit::RigComponent::kSpring
                                           ? s.baseline.vehicle.spring
                                           : (c == fit::RigComponent::kDamper ? s.baseline.vehicle.damper
                                                                              : s.baseline.vehicle.tire);
    if (spec.scaling.method == model::ScalingSpec::Method::kSimilarity) {
      vehicle[role]["scaling"] = {{"method", "factors"}, {"force_scale", laws.scale.force},
                                  {"input_scale", laws.scale.input}};
    }
    if (vehicle[role].contains("linear_fit")) vehicle[role].erase("linear_fit");
  }
  vehicle["name"] = definition.name + "-identified";
  vehicle["description"] = "identified by qcar identify-system --structure quarter-car on " + a.data;
  model::WriteOutputFile((std::filesystem::path(dir) / "vehicle.json").string(), vehicle.dump(2) + "\n", options);
}

std::string OverlayCsv(const fit::RigRecord& r, const fit::RigIdentifySummary& s) {
  std::ostringstream csv;
  csv.precision(9);
  csv << "t";
  for (const auto& sig : r.signals) {
    const std::string n = fit::RigSignalName(sig.kind);
    csv << "," << n << ":measured," << n << ":baseline," << n << ":final";
  }
  csv << "\n";
  for (int k = 0; k < r.size(); ++k) {
    csv << k * r.sample_period;
    for (std::size_t j = 0; j < r.signals.size(); ++j) {
      const double to = 1 / r.signals[j].unit.to_si;
      const auto i = static_cast<std::size_t>(k);
      csv << "," << r.signals[j].values[i] * to << "," << s.baseline_signals[j][i] * to << ","
          << s.final_signals[j][i] * to;
    }
    csv << "\n";
  }
  return csv.str();
}


}  // namespace rig_report
}  // namespace

namespace {

[[noreturn]] void BadOption(const std::string& option, const std::string& message) {
  throw model::OptionValueError("", 0, option, message);
}

// A record's table: the one given in memory, else the file `path` (its
// bytes' hash in `sha256`; "" for arrays).
model::Table RecordTable(const std::string& path, std::optional<model::Table>* given, const model::CsvOptions& csv,
                         std::string* sha256) {
  if (given && *given) {
    if (sha256) sha256->clear();
    return std::move(**given);
  }
  std::string bytes = model::ReadFile(path);
  if (sha256) *sha256 = model::Sha256Hex(bytes);
  return model::ParseTable(std::move(bytes), path, csv);
}

RigRecord ReadRig(const IdentifySystemSettings& a, const model::Table& table) {
  RigColumns columns;
  columns.t = a.t_column;
  columns.road = ParseColumnSpec(a.road, table);
  for (const std::string& m : a.measures) columns.measures.push_back(ParseRigMeasure(m, table));
  columns.rest_samples = a.rest_samples;
  return ReadRigRecord(table, columns);
}

void PrepareRig(SystemIdentification& id, SystemRecordTables& tables) {
  const IdentifySystemSettings& a = id.settings;
  if (!a.input.empty() || !a.output.empty()) {
    BadOption("--input/--output", "--structure quarter-car takes --road and --measure instead");
  }
  if (a.vehicle.empty()) BadOption("--vehicle", "--structure quarter-car needs --vehicle");
  if (a.road.empty()) BadOption("--road", "--structure quarter-car needs --road COL[:UNIT]");
  if (a.t_column.empty()) BadOption("--t", "--structure quarter-car needs the time column --t");
  RigRun run;
  run.record = ReadRig(a, RecordTable(a.data, &tables.data, a.csv, &id.sha256));
  if (!tables.validate.empty() && tables.validate.size() != a.validate.size()) {
    throw std::logic_error("SystemRecordTables::validate: one entry per --validate record");
  }
  for (std::size_t i = 0; i < a.validate.size(); ++i) {
    std::optional<model::Table>* given = tables.validate.empty() ? nullptr : &tables.validate[i];
    run.validation.push_back(ReadRig(a, RecordTable(a.validate[i], given, a.csv, nullptr)));
  }
  run.definition = model::LoadVehicleDefinition(a.vehicle);
  if (!a.spring.empty()) model::OverrideComponentLaw(run.definition.spring, a.spring);
  if (!a.damper.empty()) model::OverrideComponentLaw(run.definition.damper, a.damper);
  if (!a.tire.empty()) model::OverrideComponentLaw(run.definition.tire, a.tire);
  run.vehicle = model::ResolveVehicle(run.definition);

  RigIdentifyOptions& options = run.options;
  options.all_effects = !a.effects_given;
  for (const std::string& e : a.effects) {
    if (e != "none") options.effects.push_back(e);
  }
  options.fit_masses = a.fit_masses;
  options.law_factors = !a.no_law_factors;
  options.substeps = a.substeps;
  options.test_fraction = a.test_fraction;
  options.holdout_blocks = a.holdout_blocks;
  options.rule = {a.min_delta_bic, a.min_improvement_pct / 100};
  options.max_misfit = a.max_misfit;
  options.max_changes = a.max_changes;
  options.extrapolation = model::ParseExtrapolation(a.extrapolate, "--extrapolate");
  if (std::string error; !options.IsValid(&error)) BadOption("identify-system options", error);
  id.rig = std::move(run);
}

void PrepareOscillator(SystemIdentification& id, SystemRecordTables& tables) {
  const IdentifySystemSettings& args = id.settings;
  if (args.input.empty() || args.output.empty()) {
    BadOption("--input/--output", "--structure oscillator needs --input and --output");
  }
  if (args.t_column.empty() == !(args.fs > 0)) BadOption("--t/--fs", "give exactly one of --t and --fs");
  OscillatorRun run;
  if (!args.validate.empty()) BadOption("--validate", "--structure oscillator takes --test-rows instead");
  const model::Table table = RecordTable(args.data, &tables.data, args.csv, &id.sha256);
  run.format = table.format();
  SystemColumns columns;
  columns.input = ParseColumnSpec(args.input, table);
  columns.output = ParseColumnSpec(args.output, table);
  columns.t = args.t_column;
  columns.sample_rate = args.fs;
  run.record = ReadSystemRecord(table, columns, &run.signals);
  run.to_output = 1 / run.signals.output_unit.to_si;
  const SystemRecord& record = run.record;

  std::vector<SampleRange> taken;
  for (std::size_t i = 0; i < args.test_rows.size(); ++i) {
    NamedRange r = ParseRowRange(args.test_rows[i], record.size(), true, "--test-rows");
    if (r.name.empty()) r.name = "test" + std::to_string(i + 1);
    for (const auto& other : run.tests) {
      if (other.name == r.name) throw model::InputError("", 0, "--test-rows", "two test ranges are named '" + r.name + "'");
    }
    run.tests.push_back(r);
    taken.push_back(r.rows);
  }
  if (!args.rows.empty()) {
    const SampleRange r = ParseRowRange(args.rows, record.size(), false, "--rows").rows;
    for (const auto& t : run.tests) {
      if (t.rows.begin < r.end && r.begin < t.rows.end) {
        throw model::InputError("", 0, "--rows", "the training rows overlap the test rows '" + t.name + "'");
      }
    }
    run.training.push_back(r);
  } else {
    run.training = ComplementRanges(record.size(), taken);
  }
  if (run.training.empty()) throw model::InputError("", 0, "--rows", "no training rows are left");

  SystemIdentifyOptions& options = run.options;
  options.max_degree = args.max_degree;
  options.all_effects = !args.effects_given;
  for (const std::string& e : args.effects) {
    if (e != "none") options.effects.push_back(e);
  }
  options.fixed_mass = args.mass;
  options.substeps = args.substeps;
  try {
    options.hold = sim::ParseInputHold(args.input_hold);
    options.test_initial = ParseInitialState(args.initial_state);
  } catch (const std::invalid_argument& e) {
    BadOption("options", e.what());
  }
  options.init_samples = args.init_samples;
  for (const std::string& entry : args.test_initial) {
    const std::size_t equals = entry.find('=');
    const std::string name = equals == std::string::npos ? "" : entry.substr(0, equals);
    if (std::none_of(run.tests.begin(), run.tests.end(), [&](const NamedRange& t) { return t.name == name; })) {
      BadOption("--test-initial", "'" + entry + "': expected NAME=RULE with NAME a --test-rows name");
    }
    try {
      options.test_initial_by_name[name] = ParseInitialState(entry.substr(equals + 1));
    } catch (const std::invalid_argument& e) {
      BadOption("--test-initial", e.what());
    }
  }
  options.holdout_blocks = args.holdout_blocks;
  options.min_delta_bic = args.min_delta_bic;
  options.min_improvement = args.min_improvement_pct / 100;
  options.shooting_samples = args.shooting_samples;
  options.whiteness.lags = args.lb_lags;
  options.whiteness.level = args.lb_level;
  if (std::string error; !options.IsValid(&error)) BadOption("identify-system options", error);
  if (args.mass > 0 && record.output != model::Dimension::kLength) {
    BadOption("--mass", "a fixed mass needs an output in a length unit");
  }
  id.oscillator = std::move(run);
}

oscillator_report::Context ContextOf(const SystemIdentification& id) {
  const OscillatorRun& run = *id.oscillator;
  return {id.settings, run.record, run.signals, run.training, id.sha256, run.to_output, run.format};
}

const OscillatorRun& Oscillator(const SystemIdentification& id) {
  if (!id.oscillator) throw std::logic_error("not an oscillator identification");
  return *id.oscillator;
}

const RigRun& Rig(const SystemIdentification& id) {
  if (!id.rig) throw std::logic_error("not a quarter-car identification");
  return *id.rig;
}

}  // namespace

SystemIdentification PrepareSystemIdentification(const IdentifySystemSettings& settings, SystemRecordTables tables) {
  SystemIdentification id;
  id.settings = settings;
  if (settings.structure == "quarter-car") {
    PrepareRig(id, tables);
  } else if (settings.structure == "oscillator") {
    PrepareOscillator(id, tables);
  } else {
    BadOption("--structure", "'" + settings.structure + "' is not a structure qcar identifies (oscillator, quarter-car)");
  }
  return id;
}

void IdentifySystemRun(SystemIdentification& id) {
  const std::string& file = id.settings.data;
  if (id.rig) {
    RigRun& run = *id.rig;
    try {
      run.summary = IdentifyRig(run.vehicle, run.record, run.validation, run.options);
    } catch (const std::invalid_argument& e) {
      throw model::InputError(file, 0, "", e.what());
    }
    return;
  }
  OscillatorRun& run = *id.oscillator;
  try {
    run.summary = IdentifySystem(run.record, run.training, run.tests, run.options);
  } catch (const std::invalid_argument& e) {
    throw model::InputError(file, 0, "--rows", e.what());
  } catch (const std::runtime_error& e) {
    throw model::InputError(file, 0, "", e.what());
  }
}

json SystemReportJson(const SystemIdentification& id) {
  if (id.rig) return rig_report::ReportJson(id.settings, id.sha256, id.rig->record, id.rig->validation, id.rig->summary);
  return oscillator_report::ReportJson(ContextOf(id), Oscillator(id).summary);
}

const std::vector<std::string>& SystemWarnings(const SystemIdentification& id) {
  return id.rig ? id.rig->summary.warnings : Oscillator(id).summary.warnings;
}

std::string SystemSummaryText(const SystemIdentification& id) {
  std::ostringstream out;
  const IdentifySystemSettings& a = id.settings;
  if (id.rig) {
    const RigRun& run = *id.rig;
    out << a.data << ": " << run.record.size() << " rows at " << rig_report::Format(1 / run.record.sample_period)
        << " Hz, " << run.record.signals.size() << " signals, structure quarter-car, vehicle " << a.vehicle << "\n\n";
    rig_report::PrintSummary(run.record, run.summary, out);
    return out.str();
  }
  const OscillatorRun& run = Oscillator(id);
  out << a.data << ": " << run.signals.output_name << " [" << run.signals.output_unit.symbol << "] driven by "
      << run.signals.input_name << " [" << run.signals.input_unit.symbol << "], " << run.record.size() << " rows at "
      << oscillator_report::Format(1 / run.record.sample_period) << " Hz, structure oscillator\n\n";
  oscillator_report::PrintSummary(ContextOf(id), run.summary, out);
  return out.str();
}

std::string SystemResultLine(const SystemIdentification& id) {
  if (id.rig) return "";
  const OscillatorRun& run = Oscillator(id);
  const SystemIdentifySummary& s = run.summary;
  using oscillator_report::Format;
  return "result: select RMSE " + Format(s.baseline.select_rmse * run.to_output) + " -> " +
         Format(s.final.select_rmse * run.to_output) + " " + run.signals.output_unit.symbol + ", " +
         std::to_string(s.baseline.parameters) + " -> " + std::to_string(s.final.parameters) + " parameters\n";
}

model::SystemModel IdentifiedSystemModel(const SystemIdentification& id) {
  return oscillator_report::BuildModel(ContextOf(id), Oscillator(id).summary);
}

std::string SystemSimulationCsv(const SystemIdentification& id, bool with_units) {
  return oscillator_report::SimulationCsv(ContextOf(id), Oscillator(id).summary, with_units);
}

void WriteRigModels(const SystemIdentification& id, const std::string& dir, const model::OutputOptions& options) {
  const RigRun& run = Rig(id);
  rig_report::WriteModels(id.settings, run.definition, run.summary, dir, options);
}

std::string RigOverlayCsv(const SystemIdentification& id) {
  const RigRun& run = Rig(id);
  return rig_report::OverlayCsv(run.record, run.summary);
}

}  // namespace qcar::fit
