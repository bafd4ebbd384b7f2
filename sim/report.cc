#include "sim/report.h"

#include <cmath>
#include <cstdio>

#include "model/version.h"
#include "sim/default_step.h"

namespace qcar::sim {
namespace {

using nlohmann::json;

json OptionalJson(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

std::string Format(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

// The step-doubling estimate: states and forces (max over the run, SI) and
// every metric's own estimate (sim/simulator.h, ErrorEstimate).
json ErrorJson(const ErrorEstimate& e) {
  if (!e.computed) return json(nullptr);
  json metrics = json::object();
  for (const MetricError& m : e.metrics) {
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
          {"warning_level", kErrorWarningLevel}};
}

}  // namespace

std::vector<MetricRow> MetricRows(const SimulationSummary& s) {
  const Metrics& m = s.metrics;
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

json SummaryJson(const SimulationSummary& s, const model::Vehicle& vehicle) {
  json metrics = json::object();
  for (const MetricRow& row : MetricRows(s)) metrics[row.key] = OptionalJson(row.value);
  metrics["lift_off_events"] = s.metrics.lift_off_events;
  metrics["first_lift_off"] = s.metrics.first_lift_off < 0 ? json(nullptr) : json(s.metrics.first_lift_off);
  json domains = json::array();
  for (const DomainExcursion& d : s.domains) {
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
                {"rig_sense", model::ToString(c.rig_sense)},
                {"rig_sense_from", c.rig_sense_from}};
  };
  return {
      {"model", ToString(s.kind)},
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

json SimMetricsDocument(const SimulationSummary& summary, const model::Vehicle& vehicle, const std::string& road_spec,
                        model::Extrapolation extrapolation) {
  json document = {{"schema", "qcar.sim_metrics"},
                   {"version", 1},
                   {"qcar_version", kVersion},
                   {"vehicle", vehicle.name},
                   {"vehicle_source", vehicle.source},
                   {"road", road_spec},
                   {"extrapolate", model::ToString(extrapolation)}};
  document.update(SummaryJson(summary, vehicle));
  return document;
}

std::string CheckRequestedStep(const std::optional<double>& dt, const std::string& option) {
  if (!dt || *dt > 0) return "";
  return "must be a positive step in seconds, got " + Format(*dt) + " (omit " + option +
         " for the default step)";
}

const std::vector<ModelKind>& CompareKinds() {
  static const std::vector<ModelKind> kinds = {ModelKind::kNonlinear, ModelKind::kLinearFit, ModelKind::kTangentLinear};
  return kinds;
}

std::vector<QuarterCarSetup> CompareSetups(const model::Vehicle& vehicle, model::Extrapolation extrapolation,
                                           const std::vector<ScheduleSignal>& schedules) {
  std::vector<QuarterCarSetup> setups;
  for (ModelKind kind : CompareKinds()) {
    setups.push_back(BuildQuarterCar(vehicle, kind, extrapolation, schedules));
  }
  return setups;
}

Comparison Compare(const std::vector<QuarterCarSetup>& setups, const Road& road, SimulationOptions options) {
  if (options.dt <= 0) {
    double dt = DefaultTimeStep(setups[0], road);
    for (const auto& setup : setups) dt = std::min(dt, DefaultTimeStep(setup, road));
    options.dt = dt;
  }
  Comparison comparison;
  for (const auto& setup : setups) {
    comparison.kinds.push_back(setup.kind);
    comparison.runs.push_back(Simulate(setup, road, options));
  }
  return comparison;
}

std::optional<double> PercentDifference(std::optional<double> nonlinear, std::optional<double> reference) {
  if (!nonlinear || !reference || *reference == 0.0) return std::nullopt;
  return 100.0 * (*nonlinear - *reference) / std::abs(*reference);
}

json CompareDocument(const Comparison& comparison, const model::Vehicle& vehicle, const std::string& road_spec,
                     model::Extrapolation extrapolation) {
  const auto rows0 = MetricRows(comparison.runs[0]);
  const auto rows1 = MetricRows(comparison.runs[1]);
  const auto rows2 = MetricRows(comparison.runs[2]);
  json differences = json::object();
  for (std::size_t i = 0; i < rows0.size(); ++i) {
    differences[rows0[i].key] = {{"vs_linear_fit", OptionalJson(PercentDifference(rows0[i].value, rows1[i].value))},
                                 {"vs_tangent_linear", OptionalJson(PercentDifference(rows0[i].value, rows2[i].value))}};
  }
  json document = {{"schema", "qcar.compare_metrics"},
                   {"version", 1},
                   {"qcar_version", kVersion},
                   {"vehicle", vehicle.name},
                   {"vehicle_source", vehicle.source},
                   {"road", road_spec},
                   {"extrapolate", model::ToString(extrapolation)},
                   {"differences_percent", differences},
                   {"differences_definition", "100 (nonlinear - reference) / |reference|"}};
  json models = json::object();
  for (std::size_t i = 0; i < comparison.runs.size(); ++i) {
    models[ToString(comparison.kinds[i])] = SummaryJson(comparison.runs[i], vehicle);
  }
  document["models"] = models;
  return document;
}

}  // namespace qcar::sim
