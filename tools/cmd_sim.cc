// qcar sim and qcar compare: run a quarter car over a road (issue 3).

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/error.h"
#include "model/force_law.h"
#include "model/output_file.h"
#include "model/vehicle.h"
#include "model/version.h"
#include "sim/road.h"
#include "sim/simulator.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct SimArguments {
  std::string vehicle;
  std::string spring, damper, tire;
  std::string model = "nonlinear";
  std::string road;
  double t_end = 0.0;
  std::optional<double> dt;  // unset: the default step
  int every = 1;
  std::int64_t max_steps = sim::kDefaultMaxSteps;
  std::int64_t max_rows = sim::kDefaultMaxSeriesRows;
  std::string extrapolate = "polynomial";
  std::string out, json_path, plot;
  bool force = false;
  model::CsvOptions road_csv;  // for a file: road
};

void AddCommonOptions(CLI::App& command, SimArguments& a) {
  command.add_option("--vehicle", a.vehicle, "light, heavy or a vehicle JSON file")->required();
  command.add_option("--spring", a.spring, "spring law: a component model JSON (from qcar fit)");
  command.add_option("--damper", a.damper, "damper law: a component model JSON");
  command.add_option("--tire", a.tire, "tire law: a component model JSON");
  command.add_option("--road", a.road,
                     "sine:amplitude=A,frequency=F | step:height=H[,rise=T][,start=T0] | "
                     "bump:height=H,length=L[,shape=cosine|double-cosine][,speed=V][,start=X] | "
                     "iso8608:class=A..H,speed=V[,seed=S][,length=L] | file:PATH.csv[,speed=V]")
      ->required();
  command.add_option("--t-end", a.t_end, "simulated time [s]")->required();
  command.add_option("--dt", a.dt, "RK4 step [s] (default: from the highest natural frequency)");
  command.add_option("--extrapolate", a.extrapolate,
                     "outside a law's fitted domain: polynomial (default), linear or error")
      ->check(CLI::IsMember({"polynomial", "linear", "error"}));
  command.add_option("--every", a.every, "write every K-th step to --out (default 1)")
      ->check(CLI::Validator(
          [](const std::string& text) -> std::string {
            int k = 0;
            std::size_t used = 0;
            try {
              k = std::stoi(text, &used);
            } catch (const std::exception&) {
              used = 0;
            }
            if (used == 0 || used != text.size() || k < 1) {
              return "must be a whole number of steps, at least 1 (keep every K-th step), got '" + text + "'";
            }
            return "";
          },
          "K >= 1"));
  command.add_option("--max-steps", a.max_steps, "most RK4 steps the run may take (default 100000000)");
  command.add_option("--max-rows", a.max_rows, "most time-series rows kept for --out/--plot (default 5000000)");
  command.add_option("--out", a.out, "time series CSV (SI, units in the header; - for stdout)");
  command.add_option("--json", a.json_path, "metrics JSON (- for stdout)");
  command.add_option("--plot", a.plot, "figure of the responses (PNG/PDF/SVG, via matplotlib; - for stdout)");
  AddForceFlag(command, a.force);
  AddCsvOptions(command, a.road_csv, "a file: road");
}

model::Vehicle LoadVehicle(const SimArguments& a) {
  model::VehicleDefinition definition = model::LoadVehicleDefinition(a.vehicle);
  if (!a.spring.empty()) model::OverrideComponentLaw(definition.spring, a.spring);
  if (!a.damper.empty()) model::OverrideComponentLaw(definition.damper, a.damper);
  if (!a.tire.empty()) model::OverrideComponentLaw(definition.tire, a.tire);
  return model::ResolveVehicle(definition);
}

std::string Format(double value, int precision = 6) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", precision, value);
  return buffer;
}

// The metrics as named rows, shared by the printed tables and the JSON.
struct MetricRow {
  const char* key;
  const char* label;
  const char* unit;
  std::optional<double> value;
};

std::vector<MetricRow> MetricRows(const sim::SimulationSummary& s) {
  const sim::Metrics& m = s.metrics;
  std::vector<MetricRow> rows = {
      {"sprung_displacement_peak", "sprung displacement, peak", "m", m.sprung_displacement_peak},
      {"sprung_displacement_rms", "sprung displacement, RMS", "m", m.sprung_displacement_rms},
      {"sprung_acceleration_peak", "sprung acceleration, peak", "m/s^2", m.sprung_acceleration_peak},
      {"sprung_acceleration_rms", "sprung acceleration, RMS", "m/s^2", m.sprung_acceleration_rms},
      {"sprung_acceleration_wk_rms", "sprung acceleration, Wk RMS", "m/s^2", m.sprung_acceleration_wk_rms},
      {"unsprung_displacement_peak", "unsprung displacement, peak", "m", m.unsprung_displacement_peak},
      {"unsprung_displacement_rms", "unsprung displacement, RMS", "m", m.unsprung_displacement_rms},
      {"suspension_travel_peak_to_peak", "suspension travel, p-p", "m", m.suspension_travel_peak_to_peak},
      {"dynamic_tire_load_rms_ratio", "dynamic tire load RMS / static", "1", m.dynamic_tire_load_rms_ratio},
      {"lift_off_time", "lift-off time", "s", m.lift_off_time},
  };
  if (m.is_step) {
    rows.push_back({"overshoot_percent", "step overshoot", "%", m.overshoot_percent});
    rows.push_back({"settling_time", "2 % settling time", "s", m.settling_time});
  }
  return rows;
}

json OptionalJson(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

// The step-doubling estimate: states and forces (max over the run, SI) and
// every metric's own estimate (sim/simulator.h, ErrorEstimate).
json ErrorJson(const sim::ErrorEstimate& e) {
  if (!e.computed) return json(nullptr);
  json metrics = json::object();
  for (const sim::MetricError& m : e.metrics) {
    const bool finite = std::isfinite(m.relative);
    metrics[m.metric->key] = {{"estimate", finite ? json(m.estimate) : json(nullptr)},
                              {"relative", finite ? json(m.relative) : json(nullptr)},
                              {"at_dt", OptionalJson(m.at_dt)},
                              {"at_half_dt", OptionalJson(m.at_half_dt)}};
  }
  return {{"method", "step doubling (dt/2), Richardson factor 16/15"},
          {"units", "states and forces in SI (m, m/s, N), max over the run; metrics in their own units; "
                    "relative: of the metric's value, forces of their static load"},
          {"x_s", e.x_s},
          {"v_s", e.v_s},
          {"x_u", e.x_u},
          {"v_u", e.v_u},
          {"x_s_relative", e.x_s_relative},
          {"suspension_force", e.suspension_force},
          {"suspension_force_relative", e.suspension_force_relative},
          {"tire_force", e.tire_force},
          {"tire_force_relative", e.tire_force_relative},
          {"metrics", metrics},
          {"worst", {{"what", e.worst}, {"relative", std::isfinite(e.worst_relative) ? json(e.worst_relative)
                                                                                     : json(nullptr)}}},
          {"warning_level", sim::kErrorWarningLevel}};
}

json SummaryJson(const sim::SimulationSummary& s, const model::Vehicle& vehicle) {
  json metrics = json::object();
  for (const MetricRow& row : MetricRows(s)) metrics[row.key] = OptionalJson(row.value);
  metrics["lift_off_events"] = s.metrics.lift_off_events;
  metrics["first_lift_off"] = s.metrics.first_lift_off < 0 ? json(nullptr) : json(s.metrics.first_lift_off);
  json domains = json::array();
  for (const sim::DomainExcursion& d : s.domains) {
    domains.push_back({{"component", d.component},
                       {"quantity", d.quantity},
                       {"domain", {d.lower, d.upper}},
                       {"static_point_outside", d.static_point_outside},
                       {"time_outside", d.time_outside},
                       {"max_beyond", d.max_beyond},
                       {"first_time", d.first_time < 0 ? json(nullptr) : json(d.first_time)},
                       {"range", {d.min_value, d.max_value}}});
  }
  auto component = [](const model::ComponentLaws& c) {
    json effects = json::array();  // the effect types the law carries (version-2 files)
    for (const model::EffectTerm& e : c.effects) effects.push_back(e.type);
    return json{{"source", c.source},
                {"effects", effects},
                {"linear_fit_source", c.linear_fit_source},
                {"scaling", c.scaling},
                {"force_scale", c.scale.force},
                {"input_scale", c.scale.input},
                {"rig_sense", model::ToString(c.rig_sense)}};
  };
  return {
      {"model", sim::ToString(s.kind)},
      {"dt", s.dt},
      {"steps", s.steps},
      {"t_end", s.t_end},
      {"effective", {{"ms", s.effective.ms}, {"mus", s.effective.mus}, {"ks", s.effective.ks},
                     {"cs", s.effective.cs}, {"kt", s.effective.kt}}},
      {"natural_frequencies_hz", s.effective.natural_frequencies_hz},
      {"static", {{"spring_deflection", s.equilibrium.spring_compression},
                  {"tire_deflection", s.equilibrium.tire_compression},
                  {"spring_force", s.equilibrium.spring_force},
                  {"damper_force", s.equilibrium.damper_force},
                  {"tire_force", s.equilibrium.tire_force}}},
      {"error_estimate", ErrorJson(s.error)},
      {"metrics", metrics},
      {"domains", domains},
      {"components", {{"spring", component(vehicle.spring)}, {"damper", component(vehicle.damper)},
                      {"tire", component(vehicle.tire)}}},
      {"warnings", s.warnings},
  };
}

// "ts.csv" + "linear-fit" -> "ts-linear-fit.csv".
std::string WithSuffix(const std::string& path, const std::string& suffix) {
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "-" + suffix + p.extension().string())).string();
}

void PrintWarnings(const std::vector<std::string>& warnings, const std::string& prefix) {
  for (const std::string& w : warnings) std::cerr << "qcar: warning: " << prefix << w << "\n";
}

// States how a `file:` road was read (the CSV dialect, detected or given).
void PrintRoadFormat(const sim::Road& road) {
  if (road.file_format()) std::cout << "road file: csv " << road.file_format()->Describe() << "\n";
}

void PrintSetup(const model::Vehicle& vehicle, const sim::SimulationSummary& s) {
  std::cout << "vehicle " << vehicle.name << " (" << vehicle.source << "), model " << sim::ToString(s.kind)
            << ", dt " << Format(s.dt) << " s, " << s.steps << " RK4 steps\n";
  std::cout << "static: spring deflection " << Format(s.equilibrium.spring_compression) << " m, tire deflection "
            << Format(s.equilibrium.tire_compression) << " m\n";
  std::cout << "effective: ms " << Format(s.effective.ms) << " kg, mus " << Format(s.effective.mus) << " kg, ks "
            << Format(s.effective.ks) << " N/m, cs " << Format(s.effective.cs) << " N*s/m, kt "
            << Format(s.effective.kt) << " N/m; natural frequencies " << Format(s.effective.natural_frequencies_hz[0], 4)
            << " and " << Format(s.effective.natural_frequencies_hz[1], 4) << " Hz\n";
}

struct RunInputs {
  model::Vehicle vehicle;
  sim::Road road;
  model::Extrapolation extrapolation;
  sim::SimulationOptions options;
};

RunInputs Prepare(const SimArguments& a, bool keep_series) {
  sim::SimulationOptions options;
  options.t_end = a.t_end;
  if (a.dt && !(*a.dt > 0)) {
    throw CLI::ValidationError("--dt", "must be a positive step in seconds, got " + Format(*a.dt) +
                                           " (omit --dt for the default step)");
  }
  options.dt = a.dt.value_or(0.0);
  options.every = a.every;
  options.max_steps = a.max_steps;
  options.max_series_rows = a.max_rows;
  options.keep_series = keep_series;
  if (const std::string why = options.Validate(); !why.empty()) throw CLI::ValidationError(why);
  const model::Extrapolation extrapolation = model::ParseExtrapolation(a.extrapolate, "--extrapolate");
  if (!a.plot.empty()) FigureExtension(a.plot, "--plot");
  model::Vehicle vehicle = LoadVehicle(a);
  sim::Road road = sim::Road::Parse(a.road, a.t_end, a.road_csv);
  return {std::move(vehicle), std::move(road), extrapolation, options};
}

// Every input is read by now (the vehicle, its law files, a road file):
// check the outputs before simulating.
// `series_files` are the --out files: one for sim, one per model for compare.
void CheckSimOutputs(const SimArguments& a, const std::vector<std::string>& series_files, bool compare) {
  std::vector<PlannedOutput> outputs = {{"--json", a.json_path, ""}, {"--plot", a.plot, ""}};
  for (const std::string& file : series_files) {
    outputs.push_back({"--out", file, compare ? "qcar compare writes one series per model (OUT-MODEL.csv)" : ""});
  }
  CheckOutputs(outputs, a.force);
}

// The figure's title: the vehicle and the road, a profile file by its name
// only ("file:bumps.csv,speed=10"), never by the path it was read from.
std::string PlotTitle(const model::Vehicle& vehicle, const std::string& road) {
  std::string shown = road;
  if (road.rfind("file:", 0) == 0) {
    const std::size_t comma = road.find(',');
    const std::string path = road.substr(5, comma == std::string::npos ? std::string::npos : comma - 5);
    shown = "file:" + std::filesystem::path(path).filename().string() +
            (comma == std::string::npos ? std::string() : road.substr(comma));
  }
  return vehicle.name + " vehicle, road " + shown;
}

void Plot(const SimArguments& a, const std::vector<std::pair<std::string, const sim::TimeSeries*>>& runs,
          const std::string& title) {
  const std::string temp = MakeTemporaryDirectory();
  try {
    std::vector<std::string> args = {"--title=" + title, "--"};
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const std::string csv = temp + "/run" + std::to_string(i) + ".csv";
      model::WriteOutputFile(csv, sim::TimeSeriesCsv(*runs[i].second));
      args.push_back(runs[i].first + "=" + csv);
    }
    DrawFigure("plot_sim.py", a.plot, args, {a.force, "--plot"});
  } catch (...) {
    RemoveDirectory(temp);
    throw;
  }
  RemoveDirectory(temp);
}

int RunSim(const SimArguments& a) {
  RunInputs in = Prepare(a, !a.out.empty() || !a.plot.empty());
  CheckSimOutputs(a, {a.out}, false);
  const sim::ModelKind kind = sim::ParseModelKind(a.model, "--model");
  const sim::QuarterCarSetup setup = sim::BuildQuarterCar(in.vehicle, kind, in.extrapolation);
  const sim::SimulationSummary s = sim::Simulate(setup, in.road, in.options);

  PrintSetup(in.vehicle, s);
  PrintRoadFormat(in.road);
  for (const MetricRow& row : MetricRows(s)) {
    std::printf("  %-32s %14s %s\n", row.label, row.value ? Format(*row.value).c_str() : "-", row.unit);
  }
  std::printf("  %-32s %14s\n", "lift-off events", std::to_string(s.metrics.lift_off_events).c_str());
  std::printf("error estimate (step doubling): x_s %s m (%s of its peak), x_u %s m; suspension force %s N, "
              "tire force %s N (%s of the static load); worst relative %s (%s)\n",
              Format(s.error.x_s, 3).c_str(), Format(s.error.x_s_relative, 3).c_str(), Format(s.error.x_u, 3).c_str(),
              Format(s.error.suspension_force, 3).c_str(), Format(s.error.tire_force, 3).c_str(),
              Format(s.error.tire_force_relative, 3).c_str(), Format(s.error.worst_relative, 3).c_str(),
              s.error.worst.empty() ? "-" : s.error.worst.c_str());
  PrintWarnings(s.warnings, "");

  if (!a.out.empty()) model::WriteOutputFile(a.out, sim::TimeSeriesCsv(s.series), {a.force, "--out"});
  if (!a.json_path.empty()) {
    json document = {{"schema", "qcar.sim_metrics"},
                     {"version", 1},
                     {"qcar_version", kVersion},
                     {"vehicle", in.vehicle.name},
                     {"vehicle_source", in.vehicle.source},
                     {"road", a.road},
                     {"extrapolate", model::ToString(in.extrapolation)}};
    document.update(SummaryJson(s, in.vehicle));
    model::WriteOutputFile(a.json_path, document.dump(2) + "\n", {a.force, "--json"});
  }
  if (!a.plot.empty()) {
    Plot(a, {{sim::ToString(kind), &s.series}}, PlotTitle(in.vehicle, a.road));
  }
  return kExitOk;
}

int RunCompare(const SimArguments& a) {
  RunInputs in = Prepare(a, !a.out.empty() || !a.plot.empty());
  const std::vector<sim::ModelKind> kinds = {sim::ModelKind::kNonlinear, sim::ModelKind::kLinearFit,
                                             sim::ModelKind::kTangentLinear};
  std::vector<std::string> series_files;
  if (model::IsStandardOutput(a.out)) {
    series_files = {a.out};  // refused as such
  } else if (!a.out.empty()) {
    for (sim::ModelKind kind : kinds) series_files.push_back(WithSuffix(a.out, sim::ToString(kind)));
  }
  CheckSimOutputs(a, series_files, true);
  std::vector<sim::QuarterCarSetup> setups;
  for (sim::ModelKind kind : kinds) setups.push_back(sim::BuildQuarterCar(in.vehicle, kind, in.extrapolation));
  // One dt for all three, so that differences are the models', not the grids'.
  if (in.options.dt <= 0) {
    double dt = sim::DefaultTimeStep(setups[0].effective, in.road);
    for (const auto& setup : setups) dt = std::min(dt, sim::DefaultTimeStep(setup.effective, in.road));
    in.options.dt = dt;
  }
  std::vector<sim::SimulationSummary> runs;
  for (const auto& setup : setups) runs.push_back(sim::Simulate(setup, in.road, in.options));

  std::cout << "vehicle " << in.vehicle.name << " (" << in.vehicle.source << "), road " << a.road << ", dt "
            << Format(runs[0].dt) << " s, " << runs[0].steps << " RK4 steps\n";
  PrintRoadFormat(in.road);
  std::printf("%-32s %-6s %13s %13s %13s %12s %12s\n", "metric", "unit", "nonlinear", "linear-fit",
              "tangent-lin", "NL vs LF %", "NL vs TL %");
  const auto rows0 = MetricRows(runs[0]);
  const auto rows1 = MetricRows(runs[1]);
  const auto rows2 = MetricRows(runs[2]);
  json differences = json::object();
  auto percent = [](std::optional<double> nl, std::optional<double> ref) -> std::optional<double> {
    if (!nl || !ref || *ref == 0.0) return std::nullopt;
    return 100.0 * (*nl - *ref) / std::abs(*ref);
  };
  auto cell = [](std::optional<double> v) { return v ? Format(*v, 5) : std::string("-"); };
  for (std::size_t i = 0; i < rows0.size(); ++i) {
    const auto d1 = percent(rows0[i].value, rows1[i].value);
    const auto d2 = percent(rows0[i].value, rows2[i].value);
    std::printf("%-32s %-6s %13s %13s %13s %12s %12s\n", rows0[i].label, rows0[i].unit, cell(rows0[i].value).c_str(),
                cell(rows1[i].value).c_str(), cell(rows2[i].value).c_str(), cell(d1).c_str(), cell(d2).c_str());
    differences[rows0[i].key] = {{"vs_linear_fit", OptionalJson(d1)}, {"vs_tangent_linear", OptionalJson(d2)}};
  }
  std::printf("%-32s %-6s %13s %13s %13s\n", "static spring deflection", "m",
              Format(runs[0].equilibrium.spring_compression, 5).c_str(),
              Format(runs[1].equilibrium.spring_compression, 5).c_str(),
              Format(runs[2].equilibrium.spring_compression, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective ks", "N/m", Format(runs[0].effective.ks, 5).c_str(),
              Format(runs[1].effective.ks, 5).c_str(), Format(runs[2].effective.ks, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective cs", "N*s/m", Format(runs[0].effective.cs, 5).c_str(),
              Format(runs[1].effective.cs, 5).c_str(), Format(runs[2].effective.cs, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective kt", "N/m", Format(runs[0].effective.kt, 5).c_str(),
              Format(runs[1].effective.kt, 5).c_str(), Format(runs[2].effective.kt, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "error estimate x_s", "m", Format(runs[0].error.x_s, 3).c_str(),
              Format(runs[1].error.x_s, 3).c_str(), Format(runs[2].error.x_s, 3).c_str());
  std::cout << "differences: 100 (nonlinear - reference) / |reference|\n";
  for (std::size_t i = 0; i < runs.size(); ++i) PrintWarnings(runs[i].warnings, std::string(sim::ToString(kinds[i])) + ": ");

  if (!a.out.empty()) {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      model::WriteOutputFile(series_files[i], sim::TimeSeriesCsv(runs[i].series), {a.force, "--out"});
    }
  }
  if (!a.json_path.empty()) {
    json document = {{"schema", "qcar.compare_metrics"},
                     {"version", 1},
                     {"qcar_version", kVersion},
                     {"vehicle", in.vehicle.name},
                     {"vehicle_source", in.vehicle.source},
                     {"road", a.road},
                     {"extrapolate", model::ToString(in.extrapolation)},
                     {"differences_percent", differences},
                     {"differences_definition", "100 (nonlinear - reference) / |reference|"}};
    json models = json::object();
    for (std::size_t i = 0; i < runs.size(); ++i) models[sim::ToString(kinds[i])] = SummaryJson(runs[i], in.vehicle);
    document["models"] = models;
    model::WriteOutputFile(a.json_path, document.dump(2) + "\n", {a.force, "--json"});
  }
  if (!a.plot.empty()) {
    std::vector<std::pair<std::string, const sim::TimeSeries*>> series;
    for (std::size_t i = 0; i < runs.size(); ++i) series.push_back({sim::ToString(kinds[i]), &runs[i].series});
    Plot(a, series, PlotTitle(in.vehicle, a.road));
  }
  return kExitOk;
}

}  // namespace

void AddSimCommands(CLI::App& app, CommandAction& action) {
  static SimArguments sim_arguments;
  CLI::App* sim = app.add_subcommand("sim", "Simulate the quarter car over a road");
  AddCommonOptions(*sim, sim_arguments);
  sim->add_option("--model", sim_arguments.model, "nonlinear (default), linear-fit or tangent-linear")
      ->check(CLI::IsMember({"nonlinear", "linear-fit", "tangent-linear"}));
  sim->callback([&action] { action = [] { return RunSim(sim_arguments); }; });

  static SimArguments compare_arguments;
  CLI::App* compare = app.add_subcommand(
      "compare", "Simulate nonlinear, linear-fit and tangent-linear models and compare their metrics");
  AddCommonOptions(*compare, compare_arguments);
  compare->callback([&action] { action = [] { return RunCompare(compare_arguments); }; });
}

}  // namespace qcar::tools
