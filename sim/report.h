#pragma once
// What a simulation reports, in one place for `qcar sim`/`qcar compare` and
// the Python module (python/): the named metric rows, the metrics JSON
// (schema qcar.sim_metrics) and the comparison of the three models (schema
// qcar.compare_metrics). A script and the command line therefore get the same
// document, field for field and bit for bit.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/force_law.h"
#include "model/vehicle.h"
#include "sim/road.h"
#include "sim/simulator.h"

namespace qcar::sim {

// A metric as a named row, for printed tables and the JSON.
struct MetricRow {
  const char* key;    // as in the JSON ("sprung_acceleration_wk_rms")
  const char* label;  // in words, for tables
  const char* unit;
  std::optional<double> value;  // nullopt: undefined for this run
};
// The rows of a run (the step metrics only for a step road).
std::vector<MetricRow> MetricRows(const SimulationSummary& summary);

// One run's summary: model, dt, steps, effective parameters, static point,
// error estimate, metrics, domain excursions, components, warnings.
nlohmann::json SummaryJson(const SimulationSummary& summary, const model::Vehicle& vehicle);

// The whole `qcar sim --json` document (schema qcar.sim_metrics, version 1).
// `road_spec` is the road as the user wrote it.
nlohmann::json SimMetricsDocument(const SimulationSummary& summary, const model::Vehicle& vehicle,
                                  const std::string& road_spec, model::Extrapolation extrapolation);

// A dt the user asked for: empty when acceptable (unset means the default
// step), else what is wrong ("must be a positive step ..., omit OPTION for
// the default step"), naming the option as the caller calls it.
std::string CheckRequestedStep(const std::optional<double>& dt, const std::string& option);

// `qcar compare`: the three models of one vehicle on one common dt (the
// smallest of their default steps unless options.dt is set), so that the
// differences are the models', not the grids'.
struct Comparison {
  std::vector<ModelKind> kinds;           // nonlinear, linear-fit, tangent-linear
  std::vector<SimulationSummary> runs;    // one per kind
};
// The models compared, in order.
const std::vector<ModelKind>& CompareKinds();
// The setups are built first (one per CompareKinds()), then run in order.
std::vector<QuarterCarSetup> CompareSetups(const model::Vehicle& vehicle, model::Extrapolation extrapolation,
                                           const std::vector<ScheduleSignal>& schedules = {});
Comparison Compare(const std::vector<QuarterCarSetup>& setups, const Road& road, SimulationOptions options);

// 100 (nonlinear - reference) / |reference|; nullopt when either is
// undefined or the reference is 0.
std::optional<double> PercentDifference(std::optional<double> nonlinear, std::optional<double> reference);

// The `qcar compare --json` document (schema qcar.compare_metrics, version 1).
nlohmann::json CompareDocument(const Comparison& comparison, const model::Vehicle& vehicle,
                               const std::string& road_spec, model::Extrapolation extrapolation);

}  // namespace qcar::sim
