// `qcar identify-system RIG.csv --structure quarter-car`: which component of
// a vehicle lacks which effect, from a quarter-car rig record (fit/
// rig_identify.h), with every signal's error before and after, and the
// updated component files and vehicle that `qcar sim` runs.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/rig_identify.h"
#include "fit/rig_record.h"
#include "model/atomic_file.h"
#include "model/error.h"
#include "model/json_fields.h"
#include "model/output_file.h"
#include "model/strict_json.h"
#include "model/table.h"
#include "model/vehicle.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/identify_rig.h"
#include "tools/outputs.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

std::string Format(double v, const char* format = "%.4g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

fit::RigRecord ReadRig(const RigArguments& a, const std::string& path) {
  const std::string bytes = model::ReadFile(path);
  const model::Table table = model::ParseTable(bytes, path, a.csv);
  fit::RigColumns columns;
  columns.t = a.t_column;
  columns.road = fit::ParseColumnSpec(a.road, table);
  for (const std::string& m : a.measures) columns.measures.push_back(fit::ParseRigMeasure(m, table));
  columns.rest_samples = a.rest_samples;
  return fit::ReadRigRecord(table, columns);
}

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

json ReportJson(const RigArguments& a, const fit::RigRecord& r, const std::vector<fit::RigRecord>& validation,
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
            {"sha256", model::Sha256Hex(model::ReadFile(a.data))},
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

void WriteModels(const RigArguments& a, const fit::RigIdentifySummary& s) {
  model::VehicleDefinition definition = model::LoadVehicleDefinition(a.vehicle);
  if (!a.spring.empty()) model::OverrideComponentLaw(definition.spring, a.spring);
  if (!a.damper.empty()) model::OverrideComponentLaw(definition.damper, a.damper);
  if (!a.tire.empty()) model::OverrideComponentLaw(definition.tire, a.tire);
  std::filesystem::create_directories(a.model_out);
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
    model::WriteComponentModel((std::filesystem::path(a.model_out) / file).string(), m, {a.force, "--model-out"});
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
  model::WriteOutputFile((std::filesystem::path(a.model_out) / "vehicle.json").string(), vehicle.dump(2) + "\n",
                         {a.force, "--model-out"});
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

void Plot(const RigArguments& a, const fit::RigRecord& r, const fit::RigIdentifySummary& s) {
  const std::string dir = MakeTemporaryDirectory();
  try {
    {
      std::ofstream data(dir + "/rig.csv");
      data << OverlayCsv(r, s);
    }
    std::string units;
    for (const auto& sig : r.signals) units += (units.empty() ? "" : ",") + sig.unit.symbol;
    std::string added;
    for (const auto& e : s.added) added += std::string(added.empty() ? "" : ", ") + fit::ToString(e.component) + " " + e.term.type;
    DrawFigure("plot_rig.py", a.plot_out,
               {"--data=" + dir + "/rig.csv", "--units=" + units,
                "--title=" + a.data + ": measured, baseline, final (added: " + (added.empty() ? "none" : added) + ")"},
               {a.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

}  // namespace

void AddRigOptions(CLI::App& cmd, RigArguments& a) {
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

int RunIdentifyRig(const RigArguments& a) {
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  if (a.vehicle.empty()) throw CLI::ValidationError("--vehicle", "--structure quarter-car needs --vehicle");
  if (a.road.empty()) throw CLI::ValidationError("--road", "--structure quarter-car needs --road COL[:UNIT]");
  if (a.t_column.empty()) throw CLI::ValidationError("--t", "--structure quarter-car needs the time column --t");
  const fit::RigRecord record = ReadRig(a, a.data);
  std::vector<fit::RigRecord> validation;
  for (const std::string& v : a.validate) validation.push_back(ReadRig(a, v));
  model::VehicleDefinition definition = model::LoadVehicleDefinition(a.vehicle);
  if (!a.spring.empty()) model::OverrideComponentLaw(definition.spring, a.spring);
  if (!a.damper.empty()) model::OverrideComponentLaw(definition.damper, a.damper);
  if (!a.tire.empty()) model::OverrideComponentLaw(definition.tire, a.tire);
  const model::Vehicle vehicle = model::ResolveVehicle(definition);
  if (!a.plot_out.empty()) FigureExtension(a.plot_out, "--plot");
  CheckOutputs({{"--report", a.report_out, ""}, {"--plot", a.plot_out, "a figure is not written to standard output"}},
               a.force);
  if (a.model_out == "-") throw CLI::ValidationError("--model-out", "names a directory, not standard output");

  fit::RigIdentifyOptions options;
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
  if (std::string error; !options.IsValid(&error)) throw CLI::ValidationError("identify-system options", error);

  fit::RigIdentifySummary summary;
  try {
    summary = fit::IdentifyRig(vehicle, record, validation, options);
  } catch (const std::invalid_argument& e) {
    throw model::InputError(a.data, 0, "", e.what());
  }
  for (const auto& w : summary.warnings) std::cerr << "qcar identify-system: warning: " << w << "\n";
  if (!a.quiet) {
    std::cout << a.data << ": " << record.size() << " rows at " << Format(1 / record.sample_period) << " Hz, "
              << record.signals.size() << " signals, structure quarter-car, vehicle " << a.vehicle << "\n\n";
    PrintSummary(record, summary, std::cout);
  }
  if (!a.report_out.empty()) {
    model::WriteOutputFile(a.report_out,
                           ReportJson(a, record, validation, summary).dump(2, ' ', false, json::error_handler_t::replace) + "\n",
                           {a.force, "--report"});
    if (!a.quiet) std::cout << "wrote " << a.report_out << "\n";
  }
  if (!a.model_out.empty()) {
    WriteModels(a, summary);
    if (!a.quiet) std::cout << "wrote " << a.model_out << "/vehicle.json and its component models\n";
  }
  if (!a.plot_out.empty()) {
    Plot(a, record, summary);
    if (!a.quiet) std::cout << "wrote " << a.plot_out << "\n";
  }
  return kExitOk;
}

}  // namespace qcar::tools
