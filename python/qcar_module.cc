// The Python module's native part, qcar._qcar: a thin layer over the C++
// libraries (model/, fit/, sim/). Every computation is a library call, made
// with the GIL released; what is here converts arguments and results:
//  - numpy arrays come in as spans over their buffer when they are
//    C-contiguous float64 (others are converted once by numpy);
//  - results go out as numpy arrays that own the library's vectors (no copy)
//    and as the JSON documents the command line writes, parsed by Python's
//    json module (nlohmann writes the shortest text that reads back exactly,
//    so the numbers arrive bit for bit);
//  - model::InputError becomes qcar.InputError (a ValueError) with the file,
//    line and field; library exceptions that bad input causes are mapped the
//    way the command line maps them (model::RethrowAsInputError).
// The Python-side conveniences (pandas, tqdm, the result classes) live in
// python/qcar/__init__.py.

#include <cmath>
#include <map>

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <glog/logging.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fit/bands.h"
#include "fit/component_fit.h"
#include "fit/identify_report.h"
#include "fit/identify_system_report.h"
#include "fit/record_io.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/format_number.h"
#include "model/output_file.h"
#include "model/polynomial.h"
#include "model/strict_json.h"
#include "model/table.h"
#include "model/units.h"
#include "model/vehicle.h"
#include "model/version.h"
#include "sim/report.h"
#include "sim/road.h"
#include "sim/schedule_check.h"
#include "sim/simulator.h"
#include "sim/sweep.h"
#include "sim/sweep_file.h"
#include "sim/sweep_run.h"

namespace py = pybind11;
using nlohmann::json;

namespace qcar::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A read-only view of a 1-D array (numpy converts other layouts and dtypes
// once, in forcecast; a contiguous float64 array is used in place).
std::span<const double> View(const Array& array, const char* name) {
  if (array.ndim() != 1) throw model::InputError("", 0, name, "expected a 1-D array");
  return {array.data(), static_cast<std::size_t>(array.shape(0))};
}

// A numpy array that owns `values` (moved, not copied).
py::array_t<double> ToNumpy(std::vector<double>&& values) {
  auto* owned = new std::vector<double>(std::move(values));
  py::capsule free(owned, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  return py::array_t<double>({owned->size()}, {sizeof(double)}, owned->data(), free);
}

py::array_t<double> ToNumpy(const std::vector<double>& values) { return ToNumpy(std::vector<double>(values)); }

// A JSON document as Python objects, through Python's json module.
py::object ToPython(const json& document) {
  const std::string text = document.dump(-1, ' ', false, json::error_handler_t::replace);
  return py::module_::import("json").attr("loads")(text);
}

json FromPython(const py::handle& object) {
  const std::string text = py::module_::import("json").attr("dumps")(object).cast<std::string>();
  return model::ParseJsonStrictly(text, "(dict)");
}

std::optional<std::string> OptionalText(const py::object& value) {
  if (value.is_none()) return std::nullopt;
  return py::str(value).cast<std::string>();
}

// --- component models --------------------------------------------------------

struct Model {
  model::ComponentModel model;
};

// y = model(x) in the units asked for (the model's own by default), and
// whether each x lies in the fitted domain.
py::tuple Evaluate(const model::ComponentModel& m, const Array& x_array, const std::string& unit,
                   const std::string& output_unit) {
  const std::span<const double> x = View(x_array, "x");
  const double in = model::InputUnitFactor(m, unit, "unit");
  const double out = model::OutputUnitFactor(m, output_unit, "output_unit");
  std::vector<double> y(x.size());
  py::array_t<bool> inside(static_cast<py::ssize_t>(x.size()));
  bool* flags = inside.mutable_data();
  {
    py::gil_scoped_release release;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double xi = x[i] * in;
      y[i] = model::EvaluateModel(m, xi) / out;
      flags[i] = model::InModelDomain(m, xi);
    }
  }
  return py::make_tuple(ToNumpy(std::move(y)), inside);
}

// Confidence band or prediction interval at x (fit/bands.h, as `qcar eval
// --interval`): fitted value, low and high in the output unit asked for.
py::tuple Intervals(const model::ComponentModel& m, const Array& x_array, const std::string& kind, double level,
                    bool simultaneous, double new_weight, const std::string& unit, const std::string& output_unit) {
  fit::IntervalOptions options;
  try {
    options.kind = fit::ParseIntervalKind(kind);
  } catch (const std::invalid_argument& e) {
    throw model::InputError("", 0, "kind", e.what());
  }
  options.level = level;
  options.simultaneous = simultaneous;
  options.new_weight = new_weight;
  if (std::string error; !options.IsValid(&error)) throw model::InputError("", 0, "level", error);
  const std::span<const double> given = View(x_array, "x");
  const double in = model::InputUnitFactor(m, unit, "unit");
  const double out = model::OutputUnitFactor(m, output_unit, "output_unit");
  std::vector<double> x(given.begin(), given.end()), fitted(x.size()), low(x.size()), high(x.size());
  {
    py::gil_scoped_release release;
    for (double& v : x) v *= in;
    const std::vector<fit::Interval> bands = fit::ModelIntervals(m, x, options, "");
    for (std::size_t i = 0; i < bands.size(); ++i) {
      fitted[i] = bands[i].fitted / out;
      low[i] = bands[i].low / out;
      high[i] = bands[i].high / out;
    }
  }
  return py::make_tuple(ToNumpy(std::move(fitted)), ToNumpy(std::move(low)), ToNumpy(std::move(high)),
                        fit::DescribeInterval(options, m.uncertainty->parameters, m.uncertainty->dof) + ", " +
                            m.uncertainty->method);
}

py::array_t<double> CoefficientsIn(const model::ComponentModel& m, const std::string& x_unit,
                                   const std::string& y_unit) {
  const double x = model::InputUnitFactor(m, x_unit, "x_unit");
  const double y = model::OutputUnitFactor(m, y_unit, "y_unit");
  // value_in_model_unit = value * factor, so a coefficient of x^k in the
  // units asked for is c_k x^k / y (ConvertPolynomialUnits with 1/x, 1/y).
  return ToNumpy(model::ConvertPolynomialUnits(m.coefficients, 1.0 / x, 1.0 / y));
}

// --- fits --------------------------------------------------------------------

struct Fit {
  fit::ComponentFit result;
  fit::ComponentFitData data;  // its spans are cleared once the fit is done
};

Fit FitArrays(const Array& x_array, const Array& y_array, const std::optional<Array>& w_array,
              const std::optional<int>& degree, int min_degree, int max_degree, const std::string& select,
              double elbow_threshold, const py::object& x_unit, const py::object& y_unit,
              const std::string& component, bool through_origin, const std::optional<double>& fixed_intercept,
              int cv_folds, const std::string& x_name, const std::string& y_name, const std::string& x_convention,
              const std::string& y_convention, const std::string& robust, double level, bool simultaneous,
              bool assume_si) {
  fit::ComponentFitOptions options;
  options.component = model::ParseComponentKind(component, "component");
  options.degree = degree.value_or(-1);
  options.min_degree = min_degree;
  options.max_degree = max_degree;
  options.select = select;
  options.elbow_threshold = elbow_threshold;
  options.through_origin = through_origin;
  options.fixed_intercept = fixed_intercept;
  options.cv_folds = cv_folds;
  options.x_convention = x_convention;
  options.y_convention = y_convention;
  options.robust = robust;
  options.level = level;
  options.simultaneous = simultaneous;
  if (fit::DegreeSelectionOptions selection; true) {
    if (std::string error; !options.ToSelection(&selection, &error)) {
      throw model::InputError("", 0, "options", error);
    }
  }
  const fit::ComponentAxes axes = fit::AxesOf(options.component);
  Fit out;
  fit::ComponentFitData& data = out.data;
  data.x = View(x_array, "x");
  data.y = View(y_array, "y");
  if (w_array) {
    data.w = View(*w_array, "w");
    data.w_name = "w";
  }
  data.x_unit =
      model::ResolveUnit(OptionalText(x_unit), axes.x, "", 0, "x_unit", "unit given", assume_si, &data.x_unit_source);
  data.y_unit =
      model::ResolveUnit(OptionalText(y_unit), axes.y, "", 0, "y_unit", "unit given", assume_si, &data.y_unit_source);
  data.assume_si = assume_si;
  data.x_name = x_name;
  data.y_name = y_name;
  {
    py::gil_scoped_release release;
    out.result = fit::FitComponent(data, options);
  }
  data.x = data.y = data.w = {};
  return out;
}

py::dict DegreeTable(const std::vector<model::DegreeSummary>& degrees) {
  std::vector<double> degree, r2, adj_r2, rmse, error_pct, aic, bic, cv_rmse;
  for (const auto& d : degrees) {
    degree.push_back(d.degree);
    r2.push_back(d.r2);
    adj_r2.push_back(d.adj_r2);
    rmse.push_back(d.rmse);
    error_pct.push_back(d.error_pct);
    aic.push_back(d.aic);
    bic.push_back(d.bic);
    cv_rmse.push_back(d.cv_rmse);
  }
  py::dict table;
  table["degree"] = ToNumpy(std::move(degree)).attr("astype")("int64");
  table["r2"] = ToNumpy(std::move(r2));
  table["adj_r2"] = ToNumpy(std::move(adj_r2));
  table["rmse"] = ToNumpy(std::move(rmse));
  table["error_pct"] = ToNumpy(std::move(error_pct));
  table["aic"] = ToNumpy(std::move(aic));
  table["bic"] = ToNumpy(std::move(bic));
  table["cv_rmse"] = ToNumpy(std::move(cv_rmse));
  return table;
}

// Standard errors and 95 % intervals of the chosen degree, in the data's
// units and in SI (they scale like the coefficients they belong to).
py::dict CoefficientIntervals(const model::ComponentModel& m) {
  const double x = model::ParseUnit(m.input.unit).to_si, y = model::ParseUnit(m.output.unit).to_si;
  std::vector<double> low, high;
  for (const auto& interval : m.stats.ci95) {
    low.push_back(interval[0]);
    high.push_back(interval[1]);
  }
  py::dict d;
  d["stderr"] = ToNumpy(m.stats.stderr_raw);
  d["stderr_si"] = ToNumpy(model::ConvertPolynomialUnits(m.stats.stderr_raw, x, y));
  d["ci95_low"] = ToNumpy(low);
  d["ci95_high"] = ToNumpy(high);
  d["ci95_low_si"] = ToNumpy(model::ConvertPolynomialUnits(low, x, y));
  d["ci95_high_si"] = ToNumpy(model::ConvertPolynomialUnits(high, x, y));
  return d;
}

// --- vehicles ----------------------------------------------------------------

struct Vehicle {
  model::VehicleDefinition definition;
};

const char* const kRoles[] = {"spring", "damper", "tire"};

model::ComponentSpec& Component(model::VehicleDefinition& d, const std::string& role) {
  if (role == "spring") return d.spring;
  if (role == "damper") return d.damper;
  if (role == "tire") return d.tire;
  throw model::InputError("", 0, "role", "expected spring, damper or tire, got '" + role + "'");
}

// A law given by a script: a path or "builtin:NAME.json", a ComponentModel or a Fit.
void SetLaw(model::ComponentSpec& component, const py::handle& law, const std::string& role) {
  if (py::isinstance<Model>(law)) {
    model::OverrideComponentLaw(component, law.cast<const Model&>().model, role + " (a model given in Python)");
  } else if (py::isinstance<Fit>(law)) {
    model::OverrideComponentLaw(component, law.cast<const Fit&>().result.model, role + " (a fit made in Python)");
  } else if (py::isinstance<py::str>(law) || py::hasattr(law, "__fspath__")) {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(law)).cast<std::string>();
    if (path.rfind("builtin:", 0) == 0) {
      component.law = model::LawReference{};
      component.law.file = path;
      component.linear_fit.reset();
      (void)model::BuiltinFile(path.substr(8));  // validates the name
    } else {
      model::OverrideComponentLaw(component, path);
    }
  } else {
    throw model::InputError("", 0, role, "expected a model file path, a qcar.ComponentModel or a qcar.Fit");
  }
}

// A modified vehicle: laws replaced first (as qcar sim --spring J), then the
// remaining fields edited in the definition's JSON and read back strictly,
// so every edit is checked exactly as a vehicle file would be.
Vehicle Replace(const Vehicle& base, const py::dict& edits) {
  model::VehicleDefinition definition = base.definition;
  json document;
  for (const char* role : kRoles) {
    if (edits.contains(role) && !edits[role].is_none()) SetLaw(Component(definition, role), edits[role], role);
  }
  document = model::VehicleDefinitionToJson(definition);
  for (auto item : edits) {
    const std::string key = py::str(item.first).cast<std::string>();
    if (key == "spring" || key == "damper" || key == "tire" || item.second.is_none()) continue;
    const std::size_t suffix = key.rfind("_scaling");
    const std::size_t sense = key.rfind("_sense");
    if (suffix != std::string::npos && suffix + 8 == key.size()) {
      const std::string role = key.substr(0, suffix);
      (void)Component(definition, role);
      document[role]["scaling"] = FromPython(item.second);
    } else if (sense != std::string::npos && sense + 6 == key.size()) {  // law_sense (qcar sim --sense)
      const std::string role = key.substr(0, sense);
      (void)Component(definition, role);
      document[role]["law_sense"] = FromPython(item.second);
    } else if (key == "sprung_mass" || key == "unsprung_mass" || key == "gravity" || key == "name" ||
               key == "description") {
      document[key] = FromPython(item.second);
    } else {
      throw model::InputError("", 0, key,
                              "unknown vehicle field (known: sprung_mass, unsprung_mass, gravity, name, description, "
                              "spring, damper, tire, spring_scaling, damper_scaling, tire_scaling, spring_sense, damper_sense, "
                              "tire_sense)");
    }
  }
  const std::string& source = base.definition.source;
  const std::string suffix = " (changed in Python)";
  const bool marked = source.size() >= suffix.size() && source.compare(source.size() - suffix.size(), suffix.size(), suffix) == 0;
  return {model::VehicleDefinitionFromJson(document, marked ? source : source + suffix, "")};
}

model::VehicleDefinition DefinitionOf(const py::handle& vehicle) {
  if (py::isinstance<Vehicle>(vehicle)) return vehicle.cast<const Vehicle&>().definition;
  if (py::isinstance<py::str>(vehicle) || py::hasattr(vehicle, "__fspath__")) {
    return model::LoadVehicleDefinition(py::str(py::module_::import("os").attr("fspath")(vehicle)).cast<std::string>());
  }
  throw model::InputError("", 0, "vehicle", "expected a qcar.Vehicle, a preset name or a vehicle file path");
}

std::vector<double> CoefficientsOf(const model::ForceLaw& law) {
  return {law.coefficients().begin(), law.coefficients().begin() + law.degree() + 1};
}

// A law as the simulator holds it. A scheduled polynomial's coefficients
// depend on its input s: they are given at `at` (SI; default: the middle of
// the schedule's domain, where the model file's law was centred), and
// "schedule" says at which s and gives the slopes dc/ds, so nothing shows
// one voltage's coefficients as the law's.
py::dict LawInfo(const model::ComponentLaws& c, const std::optional<double>& at) {
  if (at && !c.schedule) {
    throw model::InputError(c.source, 0, "schedule", "the " + c.role + " law is not scheduled");
  }
  if (at) sim::CheckScheduleDomain(c, sim::ScheduleSignal{c.schedule->role, {}, {*at}});
  std::vector<double> coefficients = CoefficientsOf(at ? c.LawAt(*at) : c.law);
  py::object schedule = py::none();
  if (c.schedule) {
    py::dict d;
    d["role"] = c.schedule->role;
    d["unit"] = c.schedule->unit;
    d["domain_si"] = py::make_tuple(c.schedule->domain[0], c.schedule->domain[1]);
    d["coefficients_at_si"] = at.value_or(c.law_slope ? c.schedule_reference : std::nan(""));
    d["coefficient_slopes_si"] = c.law_slope ? py::object(ToNumpy(CoefficientsOf(*c.law_slope))) : py::none();
    // A lagged input (version 7): the scheduled terms see u, tau du/dt = s - u.
    d["lag_time_constant_s"] = c.schedule->lag ? py::object(py::float_(c.schedule->lag->time_constant)) : py::none();
    schedule = d;
  }
  py::list effects;
  for (const auto& e : c.effects) effects.append(e.type);
  py::dict d;
  d["source"] = c.source;
  d["coefficients_si"] = ToNumpy(std::move(coefficients));
  d["domain_si"] = py::make_tuple(c.law.lower(), c.law.upper());
  d["scaling"] = c.scaling;
  d["force_scale"] = c.scale.force;
  d["input_scale"] = c.scale.input;
  d["rig_sense"] = model::ToString(c.rig_sense);
  d["effects"] = effects;
  d["joint"] = c.joint ? py::module_::import("json").attr("loads")(model::JointLawToJson(*c.joint).dump())
                     : py::object(py::none());  // the file's `joint` object
  d["linear_fit_source"] = c.linear_fit_source;
  d["schedule"] = schedule;
  return d;
}

// --- simulation ----------------------------------------------------------------

py::dict SeriesDict(sim::TimeSeries&& s) {
  py::dict d;
  d["t"] = ToNumpy(std::move(s.t));
  d["road"] = ToNumpy(std::move(s.road));
  d["x_s"] = ToNumpy(std::move(s.x_s));
  d["v_s"] = ToNumpy(std::move(s.v_s));
  d["a_s"] = ToNumpy(std::move(s.a_s));
  d["x_u"] = ToNumpy(std::move(s.x_u));
  d["v_u"] = ToNumpy(std::move(s.v_u));
  d["a_u"] = ToNumpy(std::move(s.a_u));
  d["susp_travel"] = ToNumpy(std::move(s.susp_travel));
  d["tire_force"] = ToNumpy(std::move(s.tire_force));
  return d;
}

struct SimInputs {
  model::Vehicle vehicle;
  sim::Road road;
  model::Extrapolation extrapolation;
  sim::SimulationOptions options;
};

SimInputs PrepareSimulation(const py::handle& vehicle, const std::string& road, double t_end,
                            const std::optional<double>& dt, int every, const std::string& extrapolate,
                            std::int64_t max_steps, std::int64_t max_rows, bool series) {
  if (const std::string why = sim::CheckRequestedStep(dt, "dt"); !why.empty()) {
    throw model::InputError("", 0, "dt", why);
  }
  sim::SimulationOptions options;
  options.t_end = t_end;
  options.dt = dt.value_or(0.0);
  options.every = every;
  options.max_steps = max_steps;
  options.max_series_rows = max_rows;
  options.keep_series = series;
  if (const std::string why = options.Validate(); !why.empty()) throw model::InputError("", 0, "options", why);
  const model::Extrapolation extrapolation = model::ParseExtrapolation(extrapolate, "extrapolate");
  const model::VehicleDefinition definition = DefinitionOf(vehicle);
  py::gil_scoped_release release;
  model::Vehicle resolved = model::ResolveVehicle(definition);
  sim::Road parsed = sim::Road::Parse(road, t_end);
  return {std::move(resolved), std::move(parsed), extrapolation, options};
}

// Scheduling inputs {role: value} in SI, as qcar sim --schedule takes them:
// a number (ROLE=VALUE, constant over the run) or a pair (time s, value)
// of equal-length arrays (ROLE=FILE:COL, held at the ends and linear in
// between). A known role, a valid signal (ScheduleSignal::Check) and a law
// that uses it; a scheduled law without one is refused by BuildQuarterCar.
std::vector<sim::ScheduleSignal> Schedules(const py::dict& schedule, const model::Vehicle& vehicle) {
  std::vector<sim::ScheduleSignal> signals;
  for (const auto& [key, given] : schedule) {
    const std::string role = py::str(key);
    const std::string field = "schedule[" + role + "]";
    if (!model::ScheduleRoleDimension(role)) {
      throw model::InputError("", 0, "schedule", "unknown role '" + role + "' (roles: voltage, current, temperature)");
    }
    sim::ScheduleSignal signal{role, {}, {}};
    if (py::isinstance<py::float_>(given) || py::isinstance<py::int_>(given)) {
      signal.value = {given.cast<double>()};
    } else if (py::isinstance<py::sequence>(given) && py::len(given) == 2 && !py::isinstance<py::str>(given)) {
      const py::sequence pair = given.cast<py::sequence>();
      const Array time = pair[0].cast<Array>(), value = pair[1].cast<Array>();
      const std::span<const double> t = View(time, (field + "[0]").c_str()), v = View(value, (field + "[1]").c_str());
      signal.time.assign(t.begin(), t.end());
      signal.value.assign(v.begin(), v.end());
    } else {
      throw model::InputError("", 0, field, "expected a number or a pair (time [s], value) of arrays, in SI");
    }
    std::size_t row = 0;
    if (const std::string why = sim::CheckScheduleSignal(signal, &row); !why.empty()) {
      throw model::InputError("", 0, signal.time.empty() ? field : field + " row " + std::to_string(row), why);
    }
    if (!sim::ScheduledBy(vehicle, role)) throw model::InputError("", 0, "schedule", "the " + role + " is given but no law is scheduled by it");
    signals.push_back(std::move(signal));
  }
  return signals;
}

py::tuple Simulate(const py::handle& vehicle, const std::string& road, double t_end, const std::optional<double>& dt,
                   const std::string& model_kind, int every, const std::string& extrapolate, std::int64_t max_steps,
                   std::int64_t max_rows, bool series, const py::dict& schedule) {
  SimInputs in = PrepareSimulation(vehicle, road, t_end, dt, every, extrapolate, max_steps, max_rows, series);
  const sim::ModelKind kind = sim::ParseModelKind(model_kind, "model");
  const std::vector<sim::ScheduleSignal> schedules = Schedules(schedule, in.vehicle);
  sim::SimulationSummary summary;
  json document;
  {
    py::gil_scoped_release release;
    const sim::QuarterCarSetup setup = sim::BuildQuarterCar(in.vehicle, kind, in.extrapolation, schedules);
    summary = sim::Simulate(setup, in.road, in.options);
    document = sim::SimMetricsDocument(summary, in.vehicle, road, in.extrapolation);
  }
  std::string csv;
  if (series) {
    py::gil_scoped_release release;
    csv = sim::TimeSeriesCsv(summary.series);
  }
  return py::make_tuple(SeriesDict(std::move(summary.series)), ToPython(document), py::bytes(csv));
}

py::tuple Compare(const py::handle& vehicle, const std::string& road, double t_end, const std::optional<double>& dt,
                  int every, const std::string& extrapolate, std::int64_t max_steps, std::int64_t max_rows,
                  bool series, const py::dict& schedule) {
  SimInputs in = PrepareSimulation(vehicle, road, t_end, dt, every, extrapolate, max_steps, max_rows, series);
  const std::vector<sim::ScheduleSignal> schedules = Schedules(schedule, in.vehicle);
  sim::Comparison comparison;
  json document;
  {
    py::gil_scoped_release release;
    comparison = sim::Compare(sim::CompareSetups(in.vehicle, in.extrapolation, schedules), in.road, in.options);
    document = sim::CompareDocument(comparison, in.vehicle, road, in.extrapolation);
  }
  py::dict runs;
  for (std::size_t i = 0; i < comparison.runs.size(); ++i) {
    std::string csv;
    if (series) {
      py::gil_scoped_release release;
      csv = sim::TimeSeriesCsv(comparison.runs[i].series);
    }
    runs[sim::ToString(comparison.kinds[i])] =
        py::make_tuple(SeriesDict(std::move(comparison.runs[i].series)), py::bytes(csv));
  }
  return py::make_tuple(runs, ToPython(document));
}

// --- identification --------------------------------------------------------------

// The arrays of one record, in the units given (the test record's are the record's).
fit::RecordArrays RecordArraysOf(const std::optional<Array>& t, const Array& x, const Array& y,
                                 const std::vector<Array>& aux, const py::object& x_unit, const py::object& y_unit,
                                 const py::object& t_unit, const std::vector<py::object>& aux_units,
                                 const std::string& x_name, const std::string& y_name,
                                 const fit::IdentifySettings& given, const std::string& what,
                                 const std::vector<std::string>& aux_roles, bool assume_si) {
  fit::RecordArrays arrays;
  arrays.aux_roles = aux_roles;
  arrays.x = View(x, (what + "x").c_str());
  arrays.y = View(y, (what + "y").c_str());
  if (t) arrays.t = View(*t, (what + "t").c_str());
  for (std::size_t i = 0; i < aux.size(); ++i) arrays.aux.push_back(View(aux[i], (what + "aux").c_str()));
  arrays.x_unit = OptionalText(x_unit);
  arrays.y_unit = OptionalText(y_unit);
  arrays.t_unit = OptionalText(t_unit);
  for (const py::object& unit : aux_units) arrays.aux_units.push_back(OptionalText(unit));
  arrays.x_name = x_name;
  arrays.y_name = y_name;
  arrays.component = given.component;
  arrays.x_is_position = given.x_is_position;
  arrays.assume_si = assume_si;
  return arrays;
}

// `test` (None, or the test record's t, x, y, aux in the same units and
// columns) takes the place of the record's test rows, as --validate does.
py::tuple Identify(const std::optional<Array>& t, const Array& x, const Array& y, const std::vector<Array>& aux,
                   const py::object& x_unit, const py::object& y_unit, const py::object& t_unit,
                   const std::vector<py::object>& aux_units, const std::string& x_name, const std::string& y_name,
                   const fit::IdentifySettings& given, const std::optional<Array>& test_t,
                   const std::optional<Array>& test_x, const std::optional<Array>& test_y,
                   const std::vector<Array>& test_aux, const std::vector<std::string>& aux_roles,
                   bool assume_si) {
  const fit::RecordArrays arrays = RecordArraysOf(t, x, y, aux, x_unit, y_unit, t_unit, aux_units, x_name, y_name,
                                                  given, "", aux_roles, assume_si);
  const bool has_test = test_x.has_value();
  if (has_test != test_y.has_value()) throw model::InputError("", 0, "validate", "needs both x and y");
  if (has_test && test_t.has_value() != t.has_value()) {
    throw model::InputError("", 0, "validate", "has a time column exactly when the record has one");
  }
  fit::RecordArrays test_arrays;
  if (has_test) {
    test_arrays = RecordArraysOf(test_t, *test_x, *test_y, test_aux, x_unit, y_unit, t_unit, aux_units, x_name,
                                 y_name, given, "validate.", aux_roles, assume_si);
  }
  fit::RecordOptions record_options;
  fit::IdentifyOptions options;
  std::string option, error;
  json report, model_document;
  std::string summary_text;
  fit::ResidualTable residuals;
  {
    py::gil_scoped_release release;
    FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);  // Ceres' stopped searches: the report has the outcome
    fit::RecordUnits units;
    const fit::RecordInput input = fit::RecordInputFromArrays(arrays, &units);
    if (!given.ToOptions(!arrays.t.empty(), input.output_to_si, has_test, &record_options, &options, &option,
                         &error)) {
      throw model::InputError("", 0, option, error);
    }
    std::optional<fit::TestRecordInput> test;
    if (has_test) {
      fit::RecordUnits test_units;
      test = fit::TestRecordInput{fit::RecordInputFromArrays(test_arrays, &test_units), "validate"};
    }
    const fit::IdentifySource source{"", "", arrays.t.empty() ? "" : "t",
                                     std::vector<std::string>(aux.size(), "aux"), nullptr, assume_si};
    fit::IdentifySettings settings = given;
    for (std::size_t i = 0; i < aux.size(); ++i) {
      settings.aux_labels.emplace_back(aux_roles.empty() ? "displacement" : aux_roles[i],
                                       aux_roles.empty() ? "aux[" + std::to_string(i) + "]" : "aux['" + aux_roles[i] + "']");
    }
    const fit::Identification identification =
        fit::RunIdentification(input, units, settings, record_options, options, "", test ? &*test : nullptr);
    report = fit::IdentifyReportJson(identification, given, source);
    model_document = model::ToJson(fit::IdentifiedModel(identification, given, source));
    summary_text = fit::IdentifySummaryText(identification);
    residuals = fit::ResidualColumns(identification);
  }
  py::object identified = py::none();
  if (!model_document.is_null()) identified = py::cast(Model{model::ComponentModelFromJson(model_document, "identified model")});
  py::dict residual_columns;
  for (std::size_t c = 0; c < residuals.names.size(); ++c) {
    residual_columns[residuals.names[c].c_str()] = ToNumpy(std::move(residuals.columns[c]));
  }
  return py::make_tuple(ToPython(report), identified, summary_text, residual_columns);
}

// --- system identification -------------------------------------------------------

// A record given as (header, array) pairs, or None for a file: a table over
// the arrays (used in place when contiguous float64), which `keep` holds
// alive. `name` names the record in messages.
std::optional<model::Table> ColumnTable(const py::object& columns, const std::string& name, bool assume_si,
                                        std::vector<Array>& keep) {
  if (columns.is_none()) return std::nullopt;
  std::vector<model::MemoryColumn> memory;
  for (const py::handle item : columns) {
    const py::tuple pair = item.cast<py::tuple>();
    const std::string header = pair[0].cast<std::string>();
    Array array = Array::ensure(pair[1]);
    if (!array) throw model::InputError(name, 0, header, "expected an array of numbers");
    if (array.ndim() != 1) throw model::InputError(name, 0, header, "expected a 1-D array");
    memory.push_back({header, {array.data(), static_cast<std::size_t>(array.shape(0))}});
    keep.push_back(std::move(array));
  }
  return model::MemoryTable(std::move(memory), name, assume_si);
}

// `qcar identify-system` on a record file or arrays (`data_columns`, and per
// --validate record `validate_columns`, see ColumnTable): the report, the
// terminal summary, the oscillator's model document (None for the quarter
// car) and, with `model_out`, the quarter car's component files and vehicle
// written to that directory (as --model-out).
py::tuple IdentifySystem(const fit::IdentifySystemSettings& settings, const std::string& model_out, bool force,
                         const py::object& data_columns, const std::vector<py::object>& validate_columns) {
  json report, model_document;
  std::string summary_text;
  std::vector<std::string> warnings;
  std::vector<Array> keep;
  fit::SystemRecordTables tables;
  tables.data = ColumnTable(data_columns, settings.data, settings.csv.assume_si, keep);
  for (std::size_t i = 0; i < validate_columns.size(); ++i) {
    const std::string name = i < settings.validate.size() ? settings.validate[i] : "validate";
    tables.validate.push_back(ColumnTable(validate_columns[i], name, settings.csv.assume_si, keep));
  }
  {
    py::gil_scoped_release release;
    FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
    fit::SystemIdentification identification = fit::PrepareSystemIdentification(settings, std::move(tables));
    if (!model_out.empty() && !identification.rig) {
      throw model::InputError("", 0, "model_out", "is the quarter car's directory; the oscillator's model is returned");
    }
    fit::IdentifySystemRun(identification);
    report = fit::SystemReportJson(identification);
    summary_text = fit::SystemSummaryText(identification);
    warnings = fit::SystemWarnings(identification);
    if (identification.oscillator) model_document = model::ToJson(fit::IdentifiedSystemModel(identification));
    if (!model_out.empty()) fit::WriteRigModels(identification, model_out, {force, "model_out"});
  }
  return py::make_tuple(ToPython(report), model_document.is_null() ? py::object(py::none()) : ToPython(model_document),
                        summary_text, warnings);
}

// --- sweeps ----------------------------------------------------------------------

sim::SweepSpec ParseSpec(const std::string& text, const std::string& source, std::int64_t max_steps) {
  return sim::ParseSweepSpec(text, source, max_steps);
}

py::dict SpecInfo(const std::string& text, const std::string& source) {
  const sim::SweepSpec spec = ParseSpec(text, source, sim::kDefaultMaxSteps);
  py::list parameters, metrics;
  for (const auto& axis : spec.axes) parameters.append(axis.parameter);
  for (const auto* metric : spec.metrics) metrics.append(metric->key);
  py::dict d;
  d["runs"] = spec.RunCount();
  d["sha256"] = spec.sha256;
  d["parameters"] = parameters;
  d["metrics"] = metrics;
  return d;
}

// Runs a shard of a sweep; returns its columns and the result file's text,
// byte for byte what `qcar sweep SPEC --shard i/n --out FILE` writes.
py::dict Sweep(const std::string& text, const std::string& source, std::int64_t shard_index,
               std::int64_t shard_count, int threads, std::int64_t max_steps, std::int64_t max_runs,
               const py::object& progress) {
  if (max_steps < 1) throw model::InputError("", 0, "max_steps", "must be at least 1");
  if (max_runs < 1) throw model::InputError("", 0, "max_runs", "must be at least 1");
  sim::Shard shard;
  if (std::string error; !sim::ParseShard(std::to_string(shard_index) + "/" + std::to_string(shard_count), shard,
                                          error)) {
    throw model::InputError("", 0, "shard", error);
  }
  std::optional<sim::SweepSpec> parsed;
  {
    py::gil_scoped_release release;
    parsed = ParseSpec(text, source, max_steps);
  }
  const sim::SweepSpec& spec = *parsed;
  const sim::ShardRuns runs{shard.index, shard.count, spec.RunCount()};
  sim::CheckSweepRunLimit(spec, runs, max_runs);
  const auto total = static_cast<std::size_t>(runs.size());

  std::vector<sim::SweepRunResult> results(total);
  std::atomic<std::int64_t> done{0};
  std::atomic<bool> stop{false};
  std::optional<py::error_already_set> failure;
  auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  // At most every 0.1 s, and at the end: what Python sees of the progress.
  const auto report = [&](bool final) {
    if (progress.is_none()) return;
    const auto now = std::chrono::steady_clock::now();
    if (!final && now - last < std::chrono::milliseconds(100)) return;
    last = now;
    py::gil_scoped_acquire acquire;
    try {
      progress(done.load(), static_cast<std::int64_t>(total));
    } catch (py::error_already_set& e) {
      if (!failure) failure.emplace(std::move(e));
      stop = true;
    }
  };
  sim::SweepRunOptions options;
  options.threads = threads;
  options.max_steps = max_steps;
  options.keep_going = [&] {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0 && !failure) {
      failure.emplace();  // KeyboardInterrupt (or another signal's exception)
      stop = true;
    }
    return !stop.load();
  };
  {
    py::gil_scoped_release release;
    sim::RunSweepShard(spec, runs, {}, options, [&](std::span<const sim::SweepRunResult> finished) {
      for (const sim::SweepRunResult& r : finished) results[static_cast<std::size_t>(runs.Slot(r.run))] = r;
      done += static_cast<std::int64_t>(finished.size());
      report(false);
    });
    if (!stop) report(true);
  }
  if (failure) throw std::move(*failure);

  // The columns, and the file the command line would write.
  std::string file = sim::SweepHeader(spec);
  std::vector<double> run_index(total);
  std::int64_t ok = 0, failed = 0, diverged = 0;
  py::list status, error;
  for (std::size_t k = 0; k < total; ++k) {
    const sim::SweepRunResult& r = results[k];
    file += sim::SweepRow(spec, r);
    run_index[k] = static_cast<double>(r.run);
    const std::string s = sim::SweepStatus(r);
    (s == "ok" ? ok : s == "diverged" ? diverged : failed) += 1;
    status.append(s);
    error.append(r.ok ? std::string() : r.error);
  }
  py::dict columns;
  columns["run"] = ToNumpy(std::move(run_index)).attr("astype")("int64");
  py::dict units;
  units["run"] = "-";
  for (std::size_t a = 0; a < spec.axes.size(); ++a) {
    const std::string& name = spec.axes[a].parameter;
    units[name.c_str()] = sim::ParameterUnit(name);
    if (std::holds_alternative<std::string>(results.empty() ? sim::SweepValue(0.0) : results[0].values[a])) {
      py::list values;
      for (const auto& r : results) values.append(std::get<std::string>(r.values[a]));
      columns[name.c_str()] = py::module_::import("numpy").attr("array")(values, "object");
    } else {
      std::vector<double> values(total);
      for (std::size_t k = 0; k < total; ++k) values[k] = std::get<double>(results[k].values[a]);
      columns[name.c_str()] = ToNumpy(std::move(values));
    }
  }
  for (const sim::MetricDefinition* m : spec.metrics) {
    std::vector<double> values(total, std::nan(""));
    for (std::size_t k = 0; k < total; ++k) {
      if (!results[k].ok) continue;
      if (const std::optional<double> value = m->value(results[k].metrics)) values[k] = *value;
    }
    columns[m->key] = ToNumpy(std::move(values));
    units[m->key] = m->unit;
  }
  auto numpy = py::module_::import("numpy");
  columns["status"] = numpy.attr("array")(status, "object");
  columns["error"] = numpy.attr("array")(error, "object");
  units["status"] = "-";
  units["error"] = "-";
  py::dict counts;
  counts["ok"] = ok;
  counts["failed"] = failed;
  counts["diverged"] = diverged;
  py::dict out;
  out["columns"] = columns;
  out["units"] = units;
  out["text"] = py::bytes(file);
  out["counts"] = counts;
  out["runs"] = spec.RunCount();
  out["sha256"] = spec.sha256;
  const sim::SweepIdentity identity = sim::IdentityOf(spec, shard);
  out["spec_name"] = identity.spec;
  return out;
}

// The sidecar (sim/sweep_file.h) of a result file named `results` holding `text`.
std::string SweepSidecar(const std::string& spec_name, const std::string& sha256, std::int64_t runs,
                         std::int64_t shard_index, std::int64_t shard_count, const std::string& results,
                         const std::string& text) {
  return sim::SweepSidecarText({spec_name, sha256, runs, {shard_index, shard_count}}, results, text);
}

// Returns the merged text and its sidecar (naming `out`).
py::tuple MergeShards(const std::vector<std::tuple<std::string, std::string, std::optional<std::string>>>& files,
                      const std::string& out) {
  std::vector<sim::SweepFile> inputs;
  for (const auto& [name, text, sidecar] : files) inputs.push_back({name, text, sidecar});
  sim::MergedSweep merged;
  {
    py::gil_scoped_release release;
    merged = sim::MergeSweepShards(inputs, out);
  }
  return py::make_tuple(merged.text, sim::SweepSidecarText(merged.identity, out, merged.text));
}

// --- tables ----------------------------------------------------------------------

// Columns of a CSV file as qcar's reader reads them (model/table.h): values in
// the file's units, and the units (the header's, "" when none: nothing is
// converted here, and qcar.fit then asks for the unit or assume_si).
py::tuple ReadCsv(const std::string& path, const std::vector<std::string>& wanted, const std::string& delimiter,
                  bool decimal_comma) {
  model::CsvOptions csv;
  if (!delimiter.empty()) {
    csv.delimiter = model::ParseDelimiterName(delimiter);
    if (csv.delimiter == '\0') {
      throw model::InputError("", 0, "delimiter", "'" + delimiter + "': use ',', ';', '|' or tab");
    }
  }
  csv.decimal_comma = decimal_comma;
  csv.assume_si = true;  // a column without a unit is read as it is, its unit reported as ""
  std::vector<model::NumericColumn> columns;
  std::vector<std::string> keys;
  std::string format;
  {
    py::gil_scoped_release release;
    const model::Table table = model::ReadTable(path, csv);
    const std::vector<std::string>& names = wanted.empty() ? table.names() : wanted;
    std::vector<model::ColumnRequest> requests;
    for (const std::string& name : names) {
      requests.push_back({name, std::nullopt, std::nullopt});
      // The key: the name asked for, or the column's name - with its unit
      // suffix ("velocity_mm_s") when the unit came from one, as written.
      const int index = table.FindColumn(name);
      const std::string& header = table.headers()[static_cast<std::size_t>(index)];
      const bool by_name = !wanted.empty() && !std::all_of(name.begin(), name.end(), [](char c) {
        return c >= '0' && c <= '9';
      });
      if (by_name) {
        keys.push_back(name);
      } else {
        keys.push_back(model::SplitHeaderCell(header).from_suffix ? header
                                                                  : table.names()[static_cast<std::size_t>(index)]);
      }
    }
    columns = model::SelectColumns(table, requests);
    format = table.format().Describe();
  }
  py::dict values, units;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    model::NumericColumn& column = columns[c];
    units[keys[c].c_str()] = column.unit.symbol == "1" ? std::string() : column.unit.symbol;
    values[keys[c].c_str()] = ToNumpy(std::move(column.values));
  }
  return py::make_tuple(values, units, format);
}

// --- errors ----------------------------------------------------------------------

PyObject* input_error_type = nullptr;

void RaiseInputError(const model::InputError& e) {
  py::object error = py::reinterpret_borrow<py::object>(input_error_type)(e.what());
  error.attr("file") = e.file();
  error.attr("line") = e.line();
  error.attr("field") = e.field();
  PyErr_SetObject(input_error_type, error.ptr());
}

}  // namespace
}  // namespace qcar::python

PYBIND11_MODULE(_qcar, m) {
  using namespace qcar;
  using namespace qcar::python;
  m.doc() = "qcar's native part (see the qcar package for the documented API)";
  m.attr("__version__") = kVersion;

  static py::exception<model::InputError> input_error(m, "InputError", PyExc_ValueError);
  input_error_type = input_error.ptr();
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const model::InputError& e) {
      RaiseInputError(e);
    } catch (const py::builtin_exception&) {
      throw;
    } catch (const py::error_already_set&) {
      throw;
    } catch (...) {
      // Library exceptions that bad input causes, as the command line maps them.
      try {
        model::RethrowAsInputError("", "");
      } catch (const model::InputError& e) {
        RaiseInputError(e);
      }
    }
  });

  py::class_<Model>(m, "ComponentModel")
      .def_static("load", [](const std::string& path) { return Model{model::ReadComponentModel(path)}; })
      .def_static("from_json",
                  [](const std::string& text, const std::string& name) {
                    return Model{model::ComponentModelFromJson(model::ParseJsonStrictly(text, name), name)};
                  })
      .def("to_json", [](const Model& self) { return model::ComponentModelText(self.model, "model"); })
      .def("save",
           [](const Model& self, const std::string& path, bool force) {
             model::WriteComponentModel(path, self.model, {force, "path"});
           })
      .def("evaluate", [](const Model& self, const Array& x, const std::string& unit,
                          const std::string& output_unit) { return Evaluate(self.model, x, unit, output_unit); })
      .def("coefficients_in", [](const Model& self, const std::string& x_unit, const std::string& y_unit) {
        return CoefficientsIn(self.model, x_unit, y_unit);
      })
      .def_property_readonly("document", [](const Model& self) { return ToPython(model::ToJson(self.model)); })
      .def_property_readonly("coefficient_intervals", [](const Model& self) { return CoefficientIntervals(self.model); })
      .def("intervals", [](const Model& self, const Array& x, const std::string& kind, double level, bool simultaneous,
                           double new_weight, const std::string& unit, const std::string& output_unit) {
        return Intervals(self.model, x, kind, level, simultaneous, new_weight, unit, output_unit);
      })
      .def_property_readonly("degree_table", [](const Model& self) { return DegreeTable(self.model.degrees); })
      .def(py::pickle([](const Model& self) { return model::ComponentModelText(self.model, "model"); },
                      [](const std::string& text) {
                        return Model{model::ComponentModelFromJson(model::ParseJsonStrictly(text, "(pickle)"),
                                                                   "(pickle)")};
                      }));

  py::class_<Fit>(m, "Fit")
      .def_property_readonly("model", [](const Fit& self) { return Model{self.result.model}; })
      .def_property_readonly("summary", [](const Fit& self) { return fit::FitSummaryText(self.result, self.data); })
      .def_property_readonly("robust_weights",
                             [](const Fit& self) -> py::object {
                               const auto& weights = self.result.selection.Chosen().robust_weights;
                               if (weights.empty()) return py::none();
                               return ToNumpy(weights);
                             })
      .def_property_readonly("chosen_index", [](const Fit& self) { return self.result.selection.chosen; });

  m.def("fit", &FitArrays, py::arg("x"), py::arg("y"), py::arg("w"), py::arg("degree"), py::arg("min_degree"),
        py::arg("max_degree"), py::arg("select"), py::arg("elbow_threshold"), py::arg("x_unit"), py::arg("y_unit"),
        py::arg("component"), py::arg("through_origin"), py::arg("fixed_intercept"), py::arg("cv_folds"),
        py::arg("x_name"), py::arg("y_name"), py::arg("x_convention"), py::arg("y_convention"), py::arg("robust"),
        py::arg("level"), py::arg("simultaneous"), py::arg("assume_si"));

  py::class_<Vehicle>(m, "Vehicle")
      .def(py::init([](const std::string& preset_or_path) {
        return Vehicle{model::LoadVehicleDefinition(preset_or_path)};
      }))
      .def_static("from_dict",
                  [](const py::dict& document, const std::string& source, const std::string& base_dir) {
                    return Vehicle{model::VehicleDefinitionFromJson(FromPython(document), source, base_dir)};
                  })
      .def("to_dict", [](const Vehicle& self) { return ToPython(model::VehicleDefinitionToJson(self.definition)); })
      .def("to_json",
           [](const Vehicle& self) { return model::VehicleDefinitionToJson(self.definition).dump(2) + "\n"; })
      .def("replace", &Replace)
      .def("laws",
           [](const Vehicle& self, const py::dict& schedule) {
             const model::Vehicle v = [&] {
               py::gil_scoped_release release;
               return model::ResolveVehicle(self.definition);
             }();
             const std::vector<sim::ScheduleSignal> signals = Schedules(schedule, v);
             for (const sim::ScheduleSignal& s : signals) {
               if (!s.time.empty()) throw model::InputError("", 0, "schedule[" + s.role + "]", "expected a number");
             }
             auto at = [&](const model::ComponentLaws& c) -> std::optional<double> {
               for (const sim::ScheduleSignal& s : signals) {
                 if (c.schedule && c.schedule->role == s.role) return s.value.front();
               }
               return std::nullopt;
             };
             py::dict d;
             d["spring"] = LawInfo(v.spring, at(v.spring));
             d["damper"] = LawInfo(v.damper, at(v.damper));
             d["tire"] = LawInfo(v.tire, at(v.tire));
             return d;
           },
           py::arg("schedule"))
      .def_property_readonly("name", [](const Vehicle& self) { return self.definition.name; })
      .def_property_readonly("source", [](const Vehicle& self) { return self.definition.source; })
      .def_property_readonly("description", [](const Vehicle& self) { return self.definition.description; })
      .def_property_readonly("sprung_mass", [](const Vehicle& self) { return self.definition.sprung_mass; })
      .def_property_readonly("unsprung_mass", [](const Vehicle& self) { return self.definition.unsprung_mass; })
      .def_property_readonly("gravity", [](const Vehicle& self) { return self.definition.gravity; })
      .def(py::pickle(
          [](const Vehicle& self) {
            return py::make_tuple(model::VehicleDefinitionToJson(self.definition).dump(), self.definition.source);
          },
          [](const py::tuple& state) {
            const std::string source = state[1].cast<std::string>();
            return Vehicle{model::VehicleDefinitionFromJson(
                model::ParseJsonStrictly(state[0].cast<std::string>(), source), source, "")};
          }));
  m.def("presets", &model::PresetNames);

  m.def("simulate", &Simulate, py::arg("vehicle"), py::arg("road"), py::arg("t_end"), py::arg("dt"),
        py::arg("model"), py::arg("every"), py::arg("extrapolate"), py::arg("max_steps"), py::arg("max_rows"),
        py::arg("series"), py::arg("schedule"));
  m.def("compare", &Compare, py::arg("vehicle"), py::arg("road"), py::arg("t_end"), py::arg("dt"), py::arg("every"),
        py::arg("extrapolate"), py::arg("max_steps"), py::arg("max_rows"), py::arg("series"), py::arg("schedule"));
  m.attr("DEFAULT_MAX_STEPS") = sim::kDefaultMaxSteps;
  m.attr("DEFAULT_MAX_ROWS") = sim::kDefaultMaxSeriesRows;
  m.attr("DEFAULT_MAX_RUNS") = sim::kDefaultMaxRuns;

  py::class_<fit::IdentifySettings>(m, "IdentifySettings")
      .def(py::init<>())
      .def_property(
          "component", [](const fit::IdentifySettings& s) { return std::string(model::ToString(s.component)); },
          [](fit::IdentifySettings& s, const std::string& text) {
            s.component = model::ParseComponentKind(text, "component");
          })
      .def_readwrite("x_is_position", &fit::IdentifySettings::x_is_position)
      .def_readwrite("smooth_y", &fit::IdentifySettings::smooth_y)
      .def_readwrite("lowpass_hz", &fit::IdentifySettings::lowpass_hz)
      .def_readwrite("lowpass_order", &fit::IdentifySettings::lowpass_order)
      .def_readwrite("decimate", &fit::IdentifySettings::decimate)
      .def_readwrite("central_differences", &fit::IdentifySettings::central_differences)
      .def_readwrite("trim_edges", &fit::IdentifySettings::trim_edges)
      .def_readwrite("sg_window", &fit::IdentifySettings::sg_window)
      .def_readwrite("sg_order", &fit::IdentifySettings::sg_order)
      .def_readwrite("auto_differentiator", &fit::IdentifySettings::auto_differentiator)
      .def_readwrite("max_rate_error", &fit::IdentifySettings::max_rate_error)
      .def_readwrite("holdout_blocks", &fit::IdentifySettings::holdout_blocks)
      .def_readwrite("split", &fit::IdentifySettings::split)
      .def_readwrite("gap_factor", &fit::IdentifySettings::gap_factor)
      .def_readwrite("min_delta_bic", &fit::IdentifySettings::min_delta_bic)
      .def_readwrite("min_improvement", &fit::IdentifySettings::min_improvement)
      .def_readwrite("max_effects", &fit::IdentifySettings::max_effects)
      .def_readwrite("screen_samples", &fit::IdentifySettings::screen_samples)
      .def_readwrite("effects", &fit::IdentifySettings::effects)
      .def_readwrite("schedule_polynomial", &fit::IdentifySettings::schedule_polynomial)
      .def_readwrite("schedule_lag", &fit::IdentifySettings::schedule_lag)
      .def_readwrite("max_parameters", &fit::IdentifySettings::max_parameters)
      .def_readwrite("loss", &fit::IdentifySettings::loss)
      .def_readwrite("loss_scale", &fit::IdentifySettings::loss_scale)
      .def_readwrite("min_degree", &fit::IdentifySettings::min_degree)
      .def_readwrite("max_degree", &fit::IdentifySettings::max_degree)
      .def_readwrite("select", &fit::IdentifySettings::select)
      .def_readwrite("lb_lags", &fit::IdentifySettings::lb_lags)
      .def_readwrite("lb_level", &fit::IdentifySettings::lb_level)
      .def_readwrite("joint", &fit::IdentifySettings::joint)
      .def_readwrite("joint_max_degree", &fit::IdentifySettings::joint_max_degree);
  m.def("identify", &Identify, py::arg("t"), py::arg("x"), py::arg("y"), py::arg("aux"), py::arg("x_unit"),
        py::arg("y_unit"), py::arg("t_unit"), py::arg("aux_units"), py::arg("x_name"), py::arg("y_name"),
        py::arg("settings"), py::arg("test_t"), py::arg("test_x"), py::arg("test_y"), py::arg("test_aux"),
        py::arg("aux_roles"), py::arg("assume_si"));

  py::class_<fit::IdentifySystemSettings>(m, "IdentifySystemSettings")
      .def(py::init<>())
      .def_property(
          "delimiter",
          [](const fit::IdentifySystemSettings& s) { return std::string(s.csv.delimiter ? 1 : 0, s.csv.delimiter); },
          [](fit::IdentifySystemSettings& s, const std::string& text) {
            s.csv.delimiter = model::ParseDelimiterName(text);
            if (s.csv.delimiter == '\0') {
              throw model::InputError("", 0, "delimiter", "'" + text + "': use ',', ';', '|' or tab");
            }
          })
      .def_property(
          "decimal_comma", [](const fit::IdentifySystemSettings& s) { return s.csv.decimal_comma; },
          [](fit::IdentifySystemSettings& s, bool v) { s.csv.decimal_comma = v; })
      .def_property(
          "assume_si", [](const fit::IdentifySystemSettings& s) { return s.csv.assume_si; },
          [](fit::IdentifySystemSettings& s, bool v) { s.csv.assume_si = v; })
#define QCAR_FIELD(name) .def_readwrite(#name, &fit::IdentifySystemSettings::name)
      QCAR_FIELD(data) QCAR_FIELD(structure) QCAR_FIELD(t_column) QCAR_FIELD(effects) QCAR_FIELD(effects_given)
      QCAR_FIELD(substeps) QCAR_FIELD(holdout_blocks) QCAR_FIELD(min_delta_bic) QCAR_FIELD(min_improvement_pct)
      QCAR_FIELD(input) QCAR_FIELD(output) QCAR_FIELD(fs) QCAR_FIELD(rows) QCAR_FIELD(test_rows)
      QCAR_FIELD(init_samples) QCAR_FIELD(max_degree) QCAR_FIELD(input_hold) QCAR_FIELD(initial_state)
      QCAR_FIELD(test_initial) QCAR_FIELD(shooting_samples) QCAR_FIELD(mass) QCAR_FIELD(lb_lags) QCAR_FIELD(lb_level)
      QCAR_FIELD(vehicle) QCAR_FIELD(spring) QCAR_FIELD(damper) QCAR_FIELD(tire) QCAR_FIELD(road) QCAR_FIELD(measures)
      QCAR_FIELD(validate) QCAR_FIELD(fit_masses) QCAR_FIELD(no_law_factors) QCAR_FIELD(rest_samples)
      QCAR_FIELD(test_fraction) QCAR_FIELD(max_misfit) QCAR_FIELD(max_changes) QCAR_FIELD(extrapolate);
#undef QCAR_FIELD
  m.def("identify_system", &IdentifySystem, py::arg("settings"), py::arg("model_out"), py::arg("force"),
        py::arg("data_columns") = py::none(), py::arg("validate_columns") = std::vector<py::object>());

  m.def("spec_info", &SpecInfo, py::arg("text"), py::arg("source"));
  m.def("sweep", &Sweep, py::arg("text"), py::arg("source"), py::arg("shard_index"), py::arg("shard_count"),
        py::arg("threads"), py::arg("max_steps"), py::arg("max_runs"), py::arg("progress"));
  m.def("merge_shards", &MergeShards, py::arg("files"), py::arg("out"));
  m.def("sweep_sidecar", &SweepSidecar, py::arg("spec_name"), py::arg("sha256"), py::arg("runs"),
        py::arg("shard_index"), py::arg("shard_count"), py::arg("results"), py::arg("text"));
  m.def("read_csv", &ReadCsv, py::arg("path"), py::arg("columns"), py::arg("delimiter"), py::arg("decimal_comma"));
  m.def("read_file", [](const std::string& path) { return py::bytes(model::ReadFile(path)); });
  m.def("write_output", [](const std::string& path, const std::string& bytes, bool force, const std::string& option) {
    py::gil_scoped_release release;
    model::WriteOutputFile(path, bytes, {force, option});
  });
}
