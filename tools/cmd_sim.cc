// qcar sim and qcar compare: run a quarter car over a road.

#include <algorithm>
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
#include "model/format_number.h"
#include "model/force_law.h"
#include "model/output_file.h"
#include "model/table.h"
#include "model/vehicle.h"
#include "model/version.h"
#include "sim/report.h"
#include "sim/road.h"
#include "sim/schedule_check.h"
#include "sim/simulator.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/usage.h"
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
  std::vector<std::string> schedules;  // --schedule ROLE=VALUE[:UNIT]
  std::vector<std::string> senses;     // --sense ROLE=compression|extension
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
      ->check(OneOf({"polynomial", "linear", "error"}));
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
  command.add_option("--schedule", a.schedules,
                     "ROLE=VALUE[:UNIT] or ROLE=FILE:COL[:UNIT], repeatable: a scheduled law's input (voltage, current or "
                     "temperature), constant "
                     "or a column of a time file (first column t, linear, end values held)")
      ->delimiter(',');
  command.add_option("--sense", a.senses,
                     "ROLE=compression|extension, repeatable: the sense in which a law file that names none "
                     "(input.convention 'as measured') counts its input positive (the vehicle file's law_sense)")
      ->delimiter(',');
  AddForceFlag(command, a.force);
  AddCsvOptions(command, a.road_csv, "a file: road");
}

// Each --sense ROLE=SENSE as the component's declared law_sense
// (model/vehicle.h): ROLE spring, damper or tire, each at most once.
void DeclareSenses(const std::vector<std::string>& entries, model::VehicleDefinition& definition) {
  std::vector<std::string> seen;
  for (const std::string& entry : entries) {
    const std::size_t equals = entry.find('=');
    const std::string role = entry.substr(0, equals), sense = equals == std::string::npos ? "" : entry.substr(equals + 1);
    model::ComponentSpec* component = role == "spring"   ? &definition.spring
                                      : role == "damper" ? &definition.damper
                                      : role == "tire"   ? &definition.tire
                                                         : nullptr;
    if (!component || (sense != "compression" && sense != "extension")) {
      throw CLI::ValidationError("--sense", "'" + entry + "': expected ROLE=compression or ROLE=extension, ROLE "
                                                           "spring, damper or tire");
    }
    if (std::find(seen.begin(), seen.end(), role) != seen.end()) {
      throw CLI::ValidationError("--sense", "'" + entry + "': the " + role + "'s sense is given twice");
    }
    seen.push_back(role);
    component->law_sense = sense == "compression" ? model::Sense::kCompression : model::Sense::kExtension;
  }
}

// A --schedule's value: a number, or nullopt when `text` is not one.
std::optional<double> ScheduleNumber(const std::string& text) {
  double value = 0;
  std::size_t used = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used != text.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

// The signals of every --schedule: ROLE=VALUE[:UNIT] (a constant) or
// ROLE=FILE:COL[:UNIT] (a column of a CSV whose first column is the time,
// on the road's time base; read with the road's CSV options). Then the
// checks against the vehicle: a scheduled law without a schedule for its
// role, and a schedule that no law uses, are usage errors.
std::vector<sim::ScheduleSignal> ReadSchedules(const std::vector<std::string>& entries, const model::Vehicle& vehicle,
                                               const model::CsvOptions& csv) {
  std::vector<sim::ScheduleSignal> signals;
  for (const std::string& entry : entries) {
    const std::size_t equals = entry.find('=');
    if (equals == std::string::npos || equals == 0) {
      throw CLI::ValidationError("--schedule", "'" + entry + "': expected ROLE=VALUE[:UNIT] or ROLE=FILE:COL[:UNIT]");
    }
    sim::ScheduleSignal signal;
    signal.role = entry.substr(0, equals);
    const std::string rest = entry.substr(equals + 1);
    const std::optional<model::Dimension> dimension = model::ScheduleRoleDimension(signal.role);
    if (!dimension) {
      throw CLI::ValidationError("--schedule", "'" + entry + "': unknown role '" + signal.role + "' (roles: voltage, current, temperature)");
    }
    for (const sim::ScheduleSignal& other : signals) {
      if (other.role == signal.role) throw CLI::ValidationError("--schedule", "'" + entry + "': the " + signal.role + " is given twice");
    }
    const std::size_t colon = rest.find(':');
    const std::string head = rest.substr(0, colon);
    if (const std::optional<double> value = ScheduleNumber(head)) {
      const std::string unit = colon == std::string::npos ? model::SiSymbol(*dimension) : rest.substr(colon + 1);
      const model::Unit parsed = model::ParseUnit(unit, "--schedule");
      if (parsed.dimension != *dimension) {
        throw CLI::ValidationError("--schedule", "'" + entry + "': '" + unit + "' does not measure a " + signal.role +
                                                     " (e.g. " + model::SiSymbol(*dimension) + ")");
      }
      signal.value = {parsed.ToSi(*value)};
    } else {
      if (colon == std::string::npos || colon + 1 == rest.size()) {
        throw CLI::ValidationError("--schedule", "'" + entry + "': '" + head +
                                                     "' is neither a number nor FILE:COL (the column of a time file)");
      }
      const std::string column_and_unit = rest.substr(colon + 1);
      const std::size_t unit_colon = column_and_unit.find(':');
      const std::string column = column_and_unit.substr(0, unit_colon);
      const std::optional<std::string> unit =
          unit_colon == std::string::npos ? std::nullopt : std::optional<std::string>(column_and_unit.substr(unit_colon + 1));
      const model::Table table = model::ReadTable(head, csv);
      std::vector<model::NumericColumn> columns = model::SelectColumns(
          table, {{"1", std::nullopt, model::Dimension::kTime}, {column, unit, *dimension, "--schedule"}});
      signal.time = std::move(columns[0]).ToSi();
      signal.value = std::move(columns[1]).ToSi();
      std::size_t row = 0;
      if (const std::string why = sim::CheckScheduleSignal(signal, &row); !why.empty()) {
        if (signal.time.size() < 2) throw model::InputError(head, 0, "--schedule", why);
        throw model::InputError(head, table.LineOfRow(static_cast<int>(row)), table.names()[0], why);
      }
    }
    if (!sim::ScheduledBy(vehicle, signal.role)) {
      throw CLI::ValidationError("--schedule", "'" + entry + "' is given but nothing uses it: no law of the vehicle "
                                                   "is scheduled by the " + signal.role);
    }
    signals.push_back(std::move(signal));
  }
  for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
    if (!c->schedule) continue;
    const model::ScheduleInput& in = *c->schedule;
    if (std::any_of(signals.begin(), signals.end(), [&](const sim::ScheduleSignal& s) { return s.role == in.role; })) continue;
    throw CLI::ValidationError("--schedule", "the " + c->role + " law (" + c->source + ") is scheduled by the " +
                                                 in.role + " (fitted over [" + model::FormatNumber(in.domain[0]) + ", " +
                                                 model::FormatNumber(in.domain[1]) + "] " + in.unit + "): give --schedule " +
                                                 in.role + "=VALUE[:UNIT] or " + in.role + "=FILE:COL[:UNIT]");
  }
  return signals;
}

model::Vehicle LoadVehicle(const SimArguments& a) {
  model::VehicleDefinition definition = model::LoadVehicleDefinition(a.vehicle);
  if (!a.spring.empty()) model::OverrideComponentLaw(definition.spring, a.spring);
  if (!a.damper.empty()) model::OverrideComponentLaw(definition.damper, a.damper);
  if (!a.tire.empty()) model::OverrideComponentLaw(definition.tire, a.tire);
  DeclareSenses(a.senses, definition);
  return model::ResolveVehicle(definition);
}

// "ts.csv" + "linear-fit" -> "ts-linear-fit.csv".
std::string WithSuffix(const std::string& path, const std::string& suffix) {
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "-" + suffix + p.extension().string())).string();
}

void PrintWarnings(const std::vector<std::string>& warnings, const std::string& prefix) {
  for (const std::string& w : warnings) std::cerr << "qcar: warning: " << prefix << w << "\n";
}

// States the sense of each law whose file names none and was declared
// (--sense, law_sense): the run depends on that declaration.
void PrintDeclaredSenses(const model::Vehicle& vehicle) {
  for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
    if (c->rig_sense_from != "declared") continue;
    std::cout << c->role << " law " << c->source << ": its file names no sense; run as " << model::ToString(c->rig_sense)
              << " positive, as declared (--sense " << c->role << "=" << model::ToString(c->rig_sense) << ")\n";
  }
}

// States how a `file:` road was read (the CSV dialect, detected or given).
void PrintRoadFormat(const sim::Road& road) {
  if (road.file_format()) std::cout << "road file: csv " << road.file_format()->Describe() << "\n";
}

void PrintSetup(const model::Vehicle& vehicle, const sim::SimulationSummary& s) {
  std::cout << "vehicle " << vehicle.name << " (" << vehicle.source << "), model " << sim::ToString(s.kind)
            << ", dt " << model::FormatNumber(s.dt) << " s, " << s.steps << " RK4 steps\n";
  std::cout << "static: spring deflection " << model::FormatNumber(s.equilibrium.spring_compression) << " m, tire deflection "
            << model::FormatNumber(s.equilibrium.tire_compression) << " m\n";
  std::cout << "effective: ms " << model::FormatNumber(s.effective.ms) << " kg, mus " << model::FormatNumber(s.effective.mus) << " kg, ks "
            << model::FormatNumber(s.effective.ks) << " N/m, cs " << model::FormatNumber(s.effective.cs) << " N*s/m, kt "
            << model::FormatNumber(s.effective.kt) << " N/m; natural frequencies " << model::FormatNumber(s.effective.natural_frequencies_hz[0], 4)
            << " and " << model::FormatNumber(s.effective.natural_frequencies_hz[1], 4) << " Hz\n";
}

struct RunInputs {
  model::Vehicle vehicle;
  sim::Road road;
  model::Extrapolation extrapolation;
  sim::SimulationOptions options;
  std::vector<sim::ScheduleSignal> schedules;
};

RunInputs Prepare(const SimArguments& a, bool keep_series) {
  sim::SimulationOptions options;
  options.t_end = a.t_end;
  if (const std::string why = sim::CheckRequestedStep(a.dt, "--dt"); !why.empty()) {
    throw CLI::ValidationError("--dt", why);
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
  std::vector<sim::ScheduleSignal> schedules = ReadSchedules(a.schedules, vehicle, a.road_csv);
  sim::Road road = sim::Road::Parse(a.road, a.t_end, a.road_csv);
  return {std::move(vehicle), std::move(road), extrapolation, options, std::move(schedules)};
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
  const sim::QuarterCarSetup setup = sim::BuildQuarterCar(in.vehicle, kind, in.extrapolation, in.schedules);
  const sim::SimulationSummary s = sim::Simulate(setup, in.road, in.options);

  PrintSetup(in.vehicle, s);
  PrintDeclaredSenses(in.vehicle);
  PrintRoadFormat(in.road);
  for (const sim::MetricRow& row : sim::MetricRows(s)) {
    std::printf("  %-32s %14s %s\n", row.label, row.value ? model::FormatNumber(*row.value).c_str() : "-", row.unit);
  }
  std::printf("  %-32s %14s\n", "lift-off events", std::to_string(s.metrics.lift_off_events).c_str());
  std::printf("error estimate (step doubling): x_s %s m (%s of its peak), x_u %s m; suspension force %s N, "
              "tire force %s N (%s of the static load); worst relative %s (%s)\n",
              model::FormatNumber(s.error.x_s, 3).c_str(), model::FormatNumber(s.error.x_s_relative, 3).c_str(), model::FormatNumber(s.error.x_u, 3).c_str(),
              model::FormatNumber(s.error.suspension_force, 3).c_str(), model::FormatNumber(s.error.tire_force, 3).c_str(),
              model::FormatNumber(s.error.tire_force_relative, 3).c_str(), model::FormatNumber(s.error.worst_relative, 3).c_str(),
              s.error.worst.empty() ? "-" : s.error.worst.c_str());
  PrintWarnings(s.warnings, "");

  if (!a.out.empty()) model::WriteOutputFile(a.out, sim::TimeSeriesCsv(s.series), {a.force, "--out"});
  if (!a.json_path.empty()) {
    const json document = sim::SimMetricsDocument(s, in.vehicle, a.road, in.extrapolation);
    model::WriteOutputFile(a.json_path, document.dump(2) + "\n", {a.force, "--json"});
  }
  if (!a.plot.empty()) {
    Plot(a, {{sim::ToString(kind), &s.series}}, PlotTitle(in.vehicle, a.road));
  }
  return kExitOk;
}

int RunCompare(const SimArguments& a) {
  RunInputs in = Prepare(a, !a.out.empty() || !a.plot.empty());
  const std::vector<sim::ModelKind>& kinds = sim::CompareKinds();
  std::vector<std::string> series_files;
  if (model::IsStandardOutput(a.out)) {
    series_files = {a.out};  // refused as such
  } else if (!a.out.empty()) {
    for (sim::ModelKind kind : kinds) series_files.push_back(WithSuffix(a.out, sim::ToString(kind)));
  }
  CheckSimOutputs(a, series_files, true);
  const sim::Comparison comparison = sim::Compare(sim::CompareSetups(in.vehicle, in.extrapolation, in.schedules), in.road,
                                                  in.options);
  const std::vector<sim::SimulationSummary>& runs = comparison.runs;

  std::cout << "vehicle " << in.vehicle.name << " (" << in.vehicle.source << "), road " << a.road << ", dt "
            << model::FormatNumber(runs[0].dt) << " s, " << runs[0].steps << " RK4 steps\n";
  PrintDeclaredSenses(in.vehicle);
  PrintRoadFormat(in.road);
  std::printf("%-32s %-6s %13s %13s %13s %12s %12s\n", "metric", "unit", "nonlinear", "linear-fit",
              "tangent-lin", "NL vs LF %", "NL vs TL %");
  const auto rows0 = sim::MetricRows(runs[0]);
  const auto rows1 = sim::MetricRows(runs[1]);
  const auto rows2 = sim::MetricRows(runs[2]);
  auto cell = [](std::optional<double> v) { return v ? model::FormatNumber(*v, 5) : std::string("-"); };
  for (std::size_t i = 0; i < rows0.size(); ++i) {
    const auto d1 = sim::PercentDifference(rows0[i].value, rows1[i].value);
    const auto d2 = sim::PercentDifference(rows0[i].value, rows2[i].value);
    std::printf("%-32s %-6s %13s %13s %13s %12s %12s\n", rows0[i].label, rows0[i].unit, cell(rows0[i].value).c_str(),
                cell(rows1[i].value).c_str(), cell(rows2[i].value).c_str(), cell(d1).c_str(), cell(d2).c_str());
  }
  std::printf("%-32s %-6s %13s %13s %13s\n", "static spring deflection", "m",
              model::FormatNumber(runs[0].equilibrium.spring_compression, 5).c_str(),
              model::FormatNumber(runs[1].equilibrium.spring_compression, 5).c_str(),
              model::FormatNumber(runs[2].equilibrium.spring_compression, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective ks", "N/m", model::FormatNumber(runs[0].effective.ks, 5).c_str(),
              model::FormatNumber(runs[1].effective.ks, 5).c_str(), model::FormatNumber(runs[2].effective.ks, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective cs", "N*s/m", model::FormatNumber(runs[0].effective.cs, 5).c_str(),
              model::FormatNumber(runs[1].effective.cs, 5).c_str(), model::FormatNumber(runs[2].effective.cs, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "effective kt", "N/m", model::FormatNumber(runs[0].effective.kt, 5).c_str(),
              model::FormatNumber(runs[1].effective.kt, 5).c_str(), model::FormatNumber(runs[2].effective.kt, 5).c_str());
  std::printf("%-32s %-6s %13s %13s %13s\n", "error estimate x_s", "m", model::FormatNumber(runs[0].error.x_s, 3).c_str(),
              model::FormatNumber(runs[1].error.x_s, 3).c_str(), model::FormatNumber(runs[2].error.x_s, 3).c_str());
  std::cout << "differences: 100 (nonlinear - reference) / |reference|\n";
  for (std::size_t i = 0; i < runs.size(); ++i) PrintWarnings(runs[i].warnings, std::string(sim::ToString(kinds[i])) + ": ");

  if (!a.out.empty()) {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      model::WriteOutputFile(series_files[i], sim::TimeSeriesCsv(runs[i].series), {a.force, "--out"});
    }
  }
  if (!a.json_path.empty()) {
    const json document = sim::CompareDocument(comparison, in.vehicle, a.road, in.extrapolation);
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
      ->check(OneOf({"nonlinear", "linear-fit", "tangent-linear"}));
  sim->callback([&action] { action = [] { return RunSim(sim_arguments); }; });

  static SimArguments compare_arguments;
  CLI::App* compare = app.add_subcommand(
      "compare", "Simulate nonlinear, linear-fit and tangent-linear models and compare their metrics");
  AddCommonOptions(*compare, compare_arguments);
  compare->callback([&action] { action = [] { return RunCompare(compare_arguments); }; });
}

}  // namespace qcar::tools
