#include "model/component_model.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string_view>
#include <utility>

#include "model/atomic_file.h"
#include "model/effects/registry.h"
#include "model/error.h"
#include "model/json_fields.h"
#include "model/output_file.h"
#include "model/strict_json.h"
#include "model/units.h"

namespace qcar::model {
namespace {

using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr std::array kComponentKinds{ComponentKind::kSpring, ComponentKind::kDamper,
                                     ComponentKind::kTire, ComponentKind::kGeneric};

std::optional<ComponentKind> FindComponentKind(const std::string& text) {
  for (ComponentKind kind : kComponentKinds) {
    if (text == ToString(kind)) return kind;
  }
  return std::nullopt;
}

std::string ComponentKindList() {
  std::string list;
  for (ComponentKind kind : kComponentKinds) {
    list += (list.empty() ? "" : ", ") + std::string(ToString(kind));
  }
  return list;
}

// ---------------------------------------------------------------- writing

// An unknown statistic (NaN) is written as null (NumberOrNull), and so is an
// infinite one (cond of a singular design, aic of an exact fit), which
// therefore reads back as NaN.
json StatisticArrayJson(const std::vector<double>& values) {
  json array = json::array();
  for (double value : values) array.push_back(NumberOrNull(value));
  return array;
}

json QuantityJson(const Quantity& quantity) {
  return {{"name", quantity.name}, {"unit", quantity.unit}, {"convention", quantity.convention}};
}

json StatsJson(const FitStatistics& stats) {
  json intervals = json::array();
  for (const auto& [low, high] : stats.ci95) {
    intervals.push_back(json::array({NumberOrNull(low), NumberOrNull(high)}));
  }
  return {{"n", stats.n},
          {"dof", stats.dof},
          {"sse", NumberOrNull(stats.sse)},
          {"sst", NumberOrNull(stats.sst)},
          {"r2", NumberOrNull(stats.r2)},
          {"adj_r2", NumberOrNull(stats.adj_r2)},
          {"rmse", NumberOrNull(stats.rmse)},
          {"error_pct", NumberOrNull(stats.error_pct)},
          {"aic", NumberOrNull(stats.aic)},
          {"bic", NumberOrNull(stats.bic)},
          {"cond", NumberOrNull(stats.cond)},
          {"rank", stats.rank},
          {"cv_rmse", NumberOrNull(stats.cv_rmse)},
          {"stderr", StatisticArrayJson(stats.stderr_raw)},
          {"ci95", std::move(intervals)}};
}

json DegreeJson(const DegreeSummary& summary) {
  return {{"degree", summary.degree},
          {"r2", NumberOrNull(summary.r2)},
          {"adj_r2", NumberOrNull(summary.adj_r2)},
          {"rmse", NumberOrNull(summary.rmse)},
          {"error_pct", NumberOrNull(summary.error_pct)},
          {"aic", NumberOrNull(summary.aic)},
          {"bic", NumberOrNull(summary.bic)},
          {"cv_rmse", NumberOrNull(summary.cv_rmse)}};
}

json ProvenanceJson(const Provenance& provenance) {
  return {{"file", provenance.file},
          {"sha256", provenance.sha256},
          {"columns", provenance.columns},
          {"options", provenance.options},
          {"version", provenance.version}};
}

// The named values of an effect as a {name: value} object.
json NamedValues(const std::vector<std::string>& names, const std::vector<double>& values) {
  json out = json::object();
  for (std::size_t i = 0; i < values.size(); ++i) out[names.at(i)] = values[i];
  return out;
}

json NamedIntervals(const std::vector<std::string>& names, const std::vector<std::array<double, 2>>& intervals,
                    std::size_t count) {
  json out = json::object();
  for (std::size_t i = 0; i < count; ++i) {
    const bool known = i < intervals.size();
    out[names.at(i)] = json::array({NumberOrNull(known ? intervals[i][0] : kNaN), NumberOrNull(known ? intervals[i][1] : kNaN)});
  }
  return out;
}

// `with_schedule`: the version-4 form, whose every effect has a `schedule`
// (null for a plain effect). Without it a scheduled effect has no form.
json EffectJson(const EffectTerm& effect, bool with_schedule) {
  if (effect.scheduled() && !with_schedule) {
    throw InputError("", 0, "effects", "a scheduled " + effect.type + " effect has no form in this file");
  }
  json units = json::object();
  for (std::size_t i = 0; i < effect.parameters.size(); ++i) units[effect.parameter_names.at(i)] = effect.parameter_units.at(i);
  json parameters = NamedValues(effect.parameter_names, effect.parameters);
  json intervals = NamedIntervals(effect.parameter_names, effect.intervals, effect.parameters.size());
  json settings = json::object(), settings_units = json::object();
  for (std::size_t i = 0; i < effect.settings.size(); ++i) {
    settings[effect.setting_names.at(i)] = effect.settings[i];
    settings_units[effect.setting_names.at(i)] = effect.setting_units.at(i);
  }
  std::string stage = "additive";
  int state_size = 0;
  if (const auto index = effects::FindEffectType(effect.type)) {
    effects::VisitEffect(*index, [&](auto e) {
      stage = effects::ToString(decltype(e)::kStage);
      state_size = decltype(e)::kStateSize;
      return 0;
    });
  }
  json document = {{"type", effect.type},
          {"stage", stage},
          {"state_size", state_size},
          {"parameters", std::move(parameters)},
          {"units", std::move(units)},
          {"intervals", std::move(intervals)},
          {"settings", std::move(settings)},
          {"settings_units", std::move(settings_units)}};
  if (with_schedule) {
    document["schedule"] = nullptr;
    if (effect.scheduled()) {
      json slope_units = json::object();
      for (std::size_t i = 0; i < effect.slopes.size(); ++i) {
        slope_units[effect.parameter_names.at(i)] = effect.slope_units.at(i);
      }
      document["schedule"] = {{"slopes", NamedValues(effect.parameter_names, effect.slopes)},
                              {"slope_units", std::move(slope_units)},
                              {"slope_intervals",
                               NamedIntervals(effect.parameter_names, effect.slope_intervals, effect.slopes.size())}};
    }
  }
  return document;
}

json ScheduleJson(const ScheduleInput& schedule) {
  return {{"role", schedule.role},
          {"name", schedule.name},
          {"unit", schedule.unit},
          {"convention", schedule.convention},
          {"domain", schedule.domain}};
}

json CoefficientScheduleJson(const CoefficientSchedule& schedule) {
  json intervals = json::array();
  for (const auto& [low, high] : schedule.slope_intervals_si) {
    intervals.push_back(json::array({NumberOrNull(low), NumberOrNull(high)}));
  }
  return {{"slopes", schedule.slopes},
          {"slopes_si", schedule.slopes_si},
          {"scaled_slopes", schedule.scaled_slopes},
          {"slope_intervals_si", std::move(intervals)}};
}

json UncertaintyJson(const std::optional<CoefficientUncertainty>& uncertainty) {
  if (!uncertainty) return nullptr;
  return {{"method", uncertainty->method},
          {"covariance", uncertainty->covariance},
          {"parameters", uncertainty->parameters},
          {"dof", uncertainty->dof},
          {"sigma", uncertainty->sigma}};
}

json RobustJson(const std::optional<RobustSummary>& robust) {
  if (!robust) return nullptr;
  return {{"method", robust->method},
          {"tuning", robust->tuning},
          {"scale", robust->scale},
          {"ols_sigma", robust->ols_sigma},
          {"robust_sigma", NumberOrNull(robust->robust_sigma)},
          {"sigma", robust->sigma},
          {"iterations", robust->iterations},
          {"max_iterations", robust->max_iterations},
          {"tolerance", robust->tolerance},
          {"converged", robust->converged},
          {"points", robust->points},
          {"downweighted", robust->downweighted},
          {"rejected", robust->rejected},
          {"min_weight", robust->min_weight}};
}

// "" is how a unit-less column is written; "1" reads better in a formula.
std::string ShownSymbol(const std::string& symbol) { return symbol.empty() ? "1" : symbol; }

std::string SiSymbolOf(const std::string& symbol) {
  const std::optional<Unit> unit = LookupUnit(symbol);
  return unit ? SiSymbol(unit->dimension) : "SI unit of '" + symbol + "'";
}

// "mm^k", but "(mm/s)^k": a compound symbol needs brackets under a power.
std::string Power(const std::string& symbol, const std::string& exponent) {
  const bool compound = symbol.find_first_of("/*.^") != std::string::npos;
  return (compound ? "(" + symbol + ")" : symbol) + "^" + exponent;
}

// For people and scripts reading the file; the reader ignores it.
json UnitsJson(const ComponentModel& model) {
  const std::string in = ShownSymbol(model.input.unit);
  const std::string out = ShownSymbol(model.output.unit);
  const std::string in_si = SiSymbolOf(model.input.unit);
  const std::string out_si = SiSymbolOf(model.output.unit);
  const std::string per_power = " for the coefficient of x^k";
  return {{"coefficients", out + " / " + Power(in, "k") + per_power},
          {"coefficients_si", out_si + " / " + Power(in_si, "k") + per_power},
          {"scaling", in},
          {"scaled_coefficients", out},
          {"domain", in},
          {"domain_si", in_si},
          {"stats", "rmse, cv_rmse: " + out + "; sse, sst: " + Power(out, "2") +
                        "; stderr, ci95: as coefficients; the rest dimensionless"},
          {"degrees", "rmse, cv_rmse: " + out + "; the rest dimensionless"},
          {"uncertainty", "covariance: " + Power(out, "2") +
                              ", of scaled_coefficients (basis z = (x - center) / scale); sigma: " + out +
                              " at unit weight (a new observation of weight w has variance sigma^2 / w)"},
          {"robust", "scale, ols_sigma, robust_sigma, sigma: " + out + " at unit weight; weights dimensionless"}};
}

// ---------------------------------------------------------------- reading


Quantity ReadQuantity(const FieldReader& reader, const json& value, const std::string& path) {
  const json& object = reader.Object(value, path, {"name", "unit", "convention"});
  Quantity quantity;
  quantity.name = reader.String(object["name"], Member(path, "name"));
  quantity.unit = reader.String(object["unit"], Member(path, "unit"));
  quantity.convention = reader.String(object["convention"], Member(path, "convention"));
  // The simulator converts with this unit, so an unknown one is caught here.
  double offset = 0;
  try {
    offset = ParseUnit(quantity.unit).offset_si;
  } catch (const InputError& error) {
    reader.Fail(Member(path, "unit"), error.what());
  }
  if (offset != 0) reader.Fail(Member(path, "unit"), "'" + quantity.unit + "' is offset from SI: a law's input and output are converted by a factor");
  return quantity;
}

// [min, max] with min <= max.
std::array<double, 2> ReadInterval(const FieldReader& reader, const json& value,
                                   const std::string& path) {
  const std::vector<double> bounds = reader.FiniteArray(value, path);
  reader.RequireSize(bounds.size(), 2, path, "[min, max]");
  if (bounds[0] > bounds[1]) {
    reader.Fail(path,
                "min " + json(bounds[0]).dump() + " is greater than max " + json(bounds[1]).dump());
  }
  return {bounds[0], bounds[1]};
}

Scaling ReadScaling(const FieldReader& reader, const json& value) {
  const json& object = reader.Object(value, "scaling", {"center", "scale"});
  Scaling scaling;
  scaling.center = reader.Finite(object["center"], "scaling.center");
  scaling.scale = reader.Finite(object["scale"], "scaling.scale");
  if (!(scaling.scale > 0)) {
    reader.Fail("scaling.scale", "must be > 0, found " + object["scale"].dump());
  }
  return scaling;
}

// Per-coefficient arrays are either absent (empty) or one entry per coefficient.
void RequireEmptyOrCoefficientCount(const FieldReader& reader, std::size_t size, int degree,
                                    const std::string& path) {
  const auto expected = static_cast<std::size_t>(degree) + 1;
  if (size != 0 && size != expected) {
    reader.Fail(path, "has " + std::to_string(size) +
                          " entries, expected 0 or degree + 1 = " + std::to_string(expected));
  }
}

FitStatistics ReadStats(const FieldReader& reader, const json& value, int degree) {
  const json& object = reader.Object(value, "stats",
                                     {"n", "dof", "sse", "sst", "r2", "adj_r2", "rmse", "error_pct",
                                      "aic", "bic", "cond", "rank", "cv_rmse", "stderr", "ci95"});
  const auto statistic = [&](const char* key) {
    return reader.Statistic(object[key], Member("stats", key));
  };
  FitStatistics stats;
  stats.n = reader.NonNegativeInteger(object["n"], "stats.n");
  stats.dof = reader.Integer(object["dof"], "stats.dof");
  stats.sse = statistic("sse");
  stats.sst = statistic("sst");
  stats.r2 = statistic("r2");
  stats.adj_r2 = statistic("adj_r2");
  stats.rmse = statistic("rmse");
  stats.error_pct = statistic("error_pct");
  stats.aic = statistic("aic");
  stats.bic = statistic("bic");
  stats.cond = statistic("cond");
  stats.rank = reader.NonNegativeInteger(object["rank"], "stats.rank");
  stats.cv_rmse = statistic("cv_rmse");

  stats.stderr_raw = reader.StatisticArray(object["stderr"], "stats.stderr");
  RequireEmptyOrCoefficientCount(reader, stats.stderr_raw.size(), degree, "stats.stderr");

  const json& intervals = reader.Array(object["ci95"], "stats.ci95");
  RequireEmptyOrCoefficientCount(reader, intervals.size(), degree, "stats.ci95");
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    const std::string path = Element("stats.ci95", i);
    const std::vector<double> bounds = reader.StatisticArray(intervals[i], path);
    reader.RequireSize(bounds.size(), 2, path, "[low, high]");
    stats.ci95.push_back({bounds[0], bounds[1]});
  }
  return stats;
}

DegreeSummary ReadDegreeSummary(const FieldReader& reader, const json& value,
                                const std::string& path) {
  const json& object = reader.Object(
      value, path, {"degree", "r2", "adj_r2", "rmse", "error_pct", "aic", "bic", "cv_rmse"});
  const auto statistic = [&](const char* key) {
    return reader.Statistic(object[key], Member(path, key));
  };
  DegreeSummary summary;
  summary.degree = reader.NonNegativeInteger(object["degree"], Member(path, "degree"));
  summary.r2 = statistic("r2");
  summary.adj_r2 = statistic("adj_r2");
  summary.rmse = statistic("rmse");
  summary.error_pct = statistic("error_pct");
  summary.aic = statistic("aic");
  summary.bic = statistic("bic");
  summary.cv_rmse = statistic("cv_rmse");
  return summary;
}

bool IsSha256Hex(const std::string& text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

Provenance ReadProvenance(const FieldReader& reader, const json& value) {
  const json& object =
      reader.Object(value, "provenance", {"file", "sha256", "columns", "options", "version"});
  Provenance provenance;
  provenance.file = reader.String(object["file"], "provenance.file");
  provenance.sha256 = reader.String(object["sha256"], "provenance.sha256");
  // Empty for a law that was not fitted from a file (transcribed from a paper).
  if (!provenance.sha256.empty() && !IsSha256Hex(provenance.sha256)) {
    reader.Fail("provenance.sha256", "expected 64 lower-case hex digits or \"\"");
  }
  for (const char* key : {"columns", "options"}) {
    if (!object[key].is_object()) {
      reader.Fail(Member("provenance", key), "expected an object, found " + Describe(object[key]));
    }
  }
  provenance.columns = object["columns"];
  provenance.options = object["options"];
  provenance.version = reader.String(object["version"], "provenance.version");
  return provenance;
}

// The covariance must be what a covariance is: square, symmetric (it is
// written symmetric, so exactly), with a non-negative diagonal.
CoefficientUncertainty ReadUncertainty(const FieldReader& reader, const json& value, int degree) {
  const json& object =
      reader.Object(value, "uncertainty", {"method", "covariance", "parameters", "dof", "sigma"});
  CoefficientUncertainty uncertainty;
  uncertainty.method = reader.String(object["method"], "uncertainty.method");
  const auto size = static_cast<std::size_t>(degree) + 1;
  const json& rows = reader.Array(object["covariance"], "uncertainty.covariance");
  reader.RequireSize(rows.size(), size, "uncertainty.covariance", "degree + 1");
  for (std::size_t i = 0; i < size; ++i) {
    const std::string path = Element("uncertainty.covariance", i);
    uncertainty.covariance.push_back(reader.FiniteArray(rows[i], path));
    reader.RequireSize(uncertainty.covariance[i].size(), size, path, "degree + 1");
  }
  for (std::size_t i = 0; i < size; ++i) {
    const std::string diagonal = Element(Element("uncertainty.covariance", i), i);
    if (uncertainty.covariance[i][i] < 0) reader.Fail(diagonal, "a variance must not be negative");
    for (std::size_t j = 0; j < i; ++j) {
      if (uncertainty.covariance[i][j] != uncertainty.covariance[j][i]) {
        reader.Fail(Element(Element("uncertainty.covariance", i), j),
                    "the covariance is not symmetric (differs from [" + std::to_string(j) + "][" +
                        std::to_string(i) + "])");
      }
    }
  }
  uncertainty.parameters = reader.Integer(object["parameters"], "uncertainty.parameters");
  if (uncertainty.parameters < 1 || uncertainty.parameters > degree + 1) {
    reader.Fail("uncertainty.parameters", "must be in 1..degree + 1 = " + std::to_string(degree + 1) +
                                              ", found " + std::to_string(uncertainty.parameters));
  }
  uncertainty.dof = reader.Integer(object["dof"], "uncertainty.dof");
  if (uncertainty.dof < 1) {
    reader.Fail("uncertainty.dof", "must be >= 1, found " + std::to_string(uncertainty.dof));
  }
  uncertainty.sigma = reader.Finite(object["sigma"], "uncertainty.sigma");
  if (uncertainty.sigma < 0) reader.Fail("uncertainty.sigma", "must not be negative");
  return uncertainty;
}

RobustSummary ReadRobust(const FieldReader& reader, const json& value) {
  const json& object = reader.Object(
      value, "robust",
      {"method", "tuning", "scale", "ols_sigma", "robust_sigma", "sigma", "iterations", "max_iterations",
       "tolerance", "converged", "points", "downweighted", "rejected", "min_weight"});
  const auto finite = [&](const char* key) { return reader.Finite(object[key], Member("robust", key)); };
  const auto count = [&](const char* key) {
    return reader.NonNegativeInteger(object[key], Member("robust", key));
  };
  RobustSummary robust;
  robust.method = reader.String(object["method"], "robust.method");
  if (robust.method != "bisquare" && robust.method != "huber") {
    reader.Fail("robust.method", "expected \"bisquare\" or \"huber\", found \"" + robust.method + "\"");
  }
  robust.tuning = finite("tuning");
  robust.scale = finite("scale");
  robust.ols_sigma = finite("ols_sigma");
  robust.robust_sigma = reader.Statistic(object["robust_sigma"], "robust.robust_sigma");
  robust.sigma = finite("sigma");
  robust.iterations = count("iterations");
  robust.max_iterations = count("max_iterations");
  robust.tolerance = finite("tolerance");
  if (!object["converged"].is_boolean()) {
    reader.Fail("robust.converged", "expected true or false, found " + Describe(object["converged"]));
  }
  robust.converged = object["converged"].get<bool>();
  robust.points = count("points");
  robust.downweighted = count("downweighted");
  robust.rejected = count("rejected");
  robust.min_weight = finite("min_weight");
  if (!(robust.min_weight >= 0 && robust.min_weight <= 1)) {
    reader.Fail("robust.min_weight", "must be in [0, 1]");
  }
  return robust;
}

// One entry of `effects`: a registered type, exactly its parameters and
// settings (by name), finite values, unit strings, and intervals that are
// [low, high] pairs of numbers or nulls.
// `with_schedule`: the version-4 form, with a `schedule` field (null, or
// the slopes of exactly the effect's parameters).
EffectTerm ReadEffect(const FieldReader& reader, const json& value, const std::string& path, bool with_schedule) {
  std::vector<std::string_view> fields = {"type",      "stage",    "state_size", "parameters",
                                          "units",     "intervals", "settings",  "settings_units"};
  if (with_schedule) fields.push_back("schedule");
  const json& object = reader.Object(value, path, fields);
  EffectTerm effect;
  effect.type = reader.String(object["type"], Member(path, "type"));
  const std::optional<int> index = effects::FindEffectType(effect.type);
  if (!index) {
    std::string known;
    for (const std::string& name : effects::EffectTypeNames()) known += (known.empty() ? "" : ", ") + name;
    reader.Fail(Member(path, "type"), "unknown effect type '" + effect.type + "' (expected one of: " + known + ")");
  }
  std::vector<std::string> parameter_names, setting_names;
  std::string stage;
  int state_size = 0;
  effects::VisitEffect(*index, [&](auto e) {
    using E = decltype(e);
    for (const auto& spec : E::Parameters(effects::RecordTraits{})) parameter_names.push_back(spec.name);
    for (const auto& setting : E::Settings(effects::RecordTraits{})) setting_names.push_back(setting.name);
    stage = effects::ToString(E::kStage);
    state_size = E::kStateSize;
    return 0;
  });
  if (reader.String(object["stage"], Member(path, "stage")) != stage) {
    reader.Fail(Member(path, "stage"), "a " + effect.type + " effect has stage \"" + stage + "\"");
  }
  if (reader.Integer(object["state_size"], Member(path, "state_size")) != state_size) {
    reader.Fail(Member(path, "state_size"),
                "a " + effect.type + " effect has " + std::to_string(state_size) + " states");
  }
  // Each of these objects must hold exactly the expected names.
  const auto named = [&](const char* key, const std::vector<std::string>& names) -> const json& {
    const std::string object_path = Member(path, key);
    const json& map = object[key];
    if (!map.is_object()) reader.Fail(object_path, "expected an object, found " + Describe(map));
    for (const auto& [name, ignored] : map.items()) {
      if (std::find(names.begin(), names.end(), name) == names.end()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        reader.Fail(Member(object_path, name), "unknown field (a " + effect.type + " effect has: " +
                                                   (list.empty() ? std::string("none") : list) + ")");
      }
    }
    for (const auto& name : names) {
      if (!map.contains(name)) reader.Fail(Member(object_path, name), "missing required field");
    }
    return map;
  };
  const json& parameters = named("parameters", parameter_names);
  const json& units = named("units", parameter_names);
  const json& intervals = named("intervals", parameter_names);
  for (const std::string& name : parameter_names) {
    effect.parameter_names.push_back(name);
    effect.parameters.push_back(reader.Finite(parameters[name], Member(Member(path, "parameters"), name)));
    effect.parameter_units.push_back(reader.String(units[name], Member(Member(path, "units"), name)));
    const std::string interval_path = Member(Member(path, "intervals"), name);
    const std::vector<double> bounds = reader.StatisticArray(intervals[name], interval_path);
    reader.RequireSize(bounds.size(), 2, interval_path, "[low, high]");
    effect.intervals.push_back({bounds[0], bounds[1]});
  }
  const json& settings = named("settings", setting_names);
  const json& settings_units = named("settings_units", setting_names);
  for (const std::string& name : setting_names) {
    effect.setting_names.push_back(name);
    effect.settings.push_back(reader.Finite(settings[name], Member(Member(path, "settings"), name)));
    effect.setting_units.push_back(
        reader.String(settings_units[name], Member(Member(path, "settings_units"), name)));
  }
  if (with_schedule && !object["schedule"].is_null()) {
    const std::string schedule_path = Member(path, "schedule");
    const json& schedule = reader.Object(object["schedule"], schedule_path, {"slopes", "slope_units", "slope_intervals"});
    const auto named_in = [&](const char* key) -> const json& {
      const std::string object_path = Member(schedule_path, key);
      const json& map = schedule[key];
      if (!map.is_object()) reader.Fail(object_path, "expected an object, found " + Describe(map));
      std::vector<std::string_view> names(parameter_names.begin(), parameter_names.end());
      return reader.Object(map, object_path, names);
    };
    const json& slopes = named_in("slopes");
    const json& slope_units = named_in("slope_units");
    const json& slope_intervals = named_in("slope_intervals");
    for (const std::string& name : parameter_names) {
      effect.slopes.push_back(reader.Finite(slopes[name], Member(Member(schedule_path, "slopes"), name)));
      effect.slope_units.push_back(reader.String(slope_units[name], Member(Member(schedule_path, "slope_units"), name)));
      const std::string interval_path = Member(Member(schedule_path, "slope_intervals"), name);
      const std::vector<double> bounds = reader.StatisticArray(slope_intervals[name], interval_path);
      reader.RequireSize(bounds.size(), 2, interval_path, "[low, high]");
      effect.slope_intervals.push_back({bounds[0], bounds[1]});
    }
    if (effect.slopes.empty()) reader.Fail(schedule_path, "a " + effect.type + " effect has no parameter to schedule");
  }
  return effect;
}

// The scheduled coefficients of a version-5 model: degree + 1 slopes in
// each of the three forms, and as many intervals (null bounds: unknown).
CoefficientSchedule ReadCoefficientSchedule(const FieldReader& reader, const json& value, int degree) {
  const json& object = reader.Object(value, "coefficient_schedule",
                                     {"slopes", "slopes_si", "scaled_slopes", "slope_intervals_si"});
  const std::size_t count = static_cast<std::size_t>(degree) + 1;
  CoefficientSchedule schedule;
  for (const auto& [field, target] : {std::pair{"slopes", &schedule.slopes}, std::pair{"slopes_si", &schedule.slopes_si},
                                      std::pair{"scaled_slopes", &schedule.scaled_slopes}}) {
    const std::string path = Member("coefficient_schedule", field);
    *target = reader.FiniteArray(object[field], path);
    reader.RequireSize(target->size(), count, path, "degree + 1");
  }
  const std::string path = Member("coefficient_schedule", "slope_intervals_si");
  const json& intervals = reader.Array(object["slope_intervals_si"], path);
  reader.RequireSize(intervals.size(), count, path, "degree + 1");
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    const std::vector<double> bounds = reader.StatisticArray(intervals[i], Element(path, i));
    reader.RequireSize(bounds.size(), 2, Element(path, i), "[low, high]");
    schedule.slope_intervals_si.push_back({bounds[0], bounds[1]});
  }
  return schedule;
}

// The scheduling input of a version-4 model: a known role, the SI symbol of
// its dimension (slopes are per that unit), a domain [min, max] in SI.
ScheduleInput ReadSchedule(const FieldReader& reader, const json& value) {
  const json& object = reader.Object(value, "schedule", {"role", "name", "unit", "convention", "domain"});
  ScheduleInput schedule;
  schedule.role = reader.String(object["role"], "schedule.role");
  const std::optional<Dimension> dimension = ScheduleRoleDimension(schedule.role);
  if (!dimension) {
    reader.Fail("schedule.role", "unknown scheduling role '" + schedule.role + "' (expected voltage, current or temperature)");
  }
  schedule.name = reader.String(object["name"], "schedule.name");
  schedule.unit = reader.String(object["unit"], "schedule.unit");
  if (schedule.unit != SiSymbol(*dimension)) {
    reader.Fail("schedule.unit", "a " + schedule.role + " schedule is written in SI, '" + SiSymbol(*dimension) +
                                     "', found '" + schedule.unit + "'");
  }
  schedule.convention = reader.String(object["convention"], "schedule.convention");
  schedule.domain = ReadInterval(reader, object["domain"], "schedule.domain");
  return schedule;
}

// Schema name and version come first: a file of another kind or version
// would otherwise be reported as a list of unknown fields.
int CheckSchema(const FieldReader& reader, const json& root) {
  if (!root.is_object()) {
    reader.Fail("", "expected a JSON object at the top level, found " + Describe(root));
  }
  if (!root.contains("schema")) {
    reader.Fail("schema",
                std::string("missing required field (expected \"") + kComponentModelSchema + "\")");
  }
  const std::string schema = reader.String(root["schema"], "schema");
  if (schema != kComponentModelSchema) {
    reader.Fail("schema", "not a component model: expected \"" +
                              std::string(kComponentModelSchema) + "\", found \"" + schema + "\"");
  }
  if (!root.contains("version")) reader.Fail("version", "missing required field");
  const int version = reader.Integer(root["version"], "version");
  if (version < kComponentModelVersion || version > kComponentModelJointVersion) {
    reader.Fail("version", "unsupported schema version " + std::to_string(version) +
                               " (this qcar reads versions " + std::to_string(kComponentModelVersion) + " to " +
                               std::to_string(kComponentModelJointVersion) + ")");
  }
  return version;
}



}  // namespace

nlohmann::json EffectTermToJson(const EffectTerm& effect) { return EffectJson(effect, false); }

nlohmann::json ProvenanceToJson(const Provenance& provenance) { return ProvenanceJson(provenance); }

Provenance ProvenanceFromJson(const nlohmann::json& value, const std::string& source) {
  return ReadProvenance(FieldReader(source), value);
}

EffectTerm EffectTermFromJson(const nlohmann::json& value, const std::string& source, const std::string& path) {
  return ReadEffect(FieldReader(source), value, path, false);
}

std::optional<Dimension> ScheduleRoleDimension(const std::string& role) {
  if (role == "voltage") return Dimension::kVoltage;
  if (role == "current") return Dimension::kCurrent;
  if (role == "temperature") return Dimension::kTemperature;
  return std::nullopt;
}

const char* ToString(ComponentKind kind) {
  switch (kind) {
    case ComponentKind::kSpring: return "spring";
    case ComponentKind::kDamper: return "damper";
    case ComponentKind::kTire: return "tire";
    case ComponentKind::kGeneric: return "generic";
  }
  return "generic";  // unreachable for valid enumerators
}

ComponentKind ParseComponentKind(const std::string& text, const std::string& context) {
  if (std::optional<ComponentKind> kind = FindComponentKind(text)) return *kind;
  throw InputError(
      "", 0, context,
      "unknown component kind '" + text + "' (expected one of: " + ComponentKindList() + ")");
}

json ToJson(const ComponentModel& model) {
  json degrees = json::array();
  for (const DegreeSummary& summary : model.degrees) degrees.push_back(DegreeJson(summary));
  const bool has_effects = !model.effects.empty();
  const bool scheduled = model.schedule.has_value();
  json document = {{"schema", kComponentModelSchema},
          {"version", model.joint                ? kComponentModelJointVersion
                      : model.coefficient_schedule ? kComponentModelCoefficientScheduleVersion
                      : scheduled                ? kComponentModelScheduleVersion
                      : has_effects ? kComponentModelEffectsVersion
                                    : kComponentModelUncertaintyVersion},
          {"component", ToString(model.component)},
          {"input", QuantityJson(model.input)},
          {"output", QuantityJson(model.output)},
          {"degree", model.degree},
          {"coefficients", model.coefficients},
          {"coefficients_si", model.coefficients_si},
          {"scaling", {{"center", model.scaling.center}, {"scale", model.scaling.scale}}},
          {"scaled_coefficients", model.scaled_coefficients},
          {"domain", model.domain},
          {"domain_si", model.domain_si},
          {"stats", StatsJson(model.stats)},
          {"degrees", std::move(degrees)},
          {"selection", model.selection},
          {"warnings", model.warnings},
          {"provenance", ProvenanceJson(model.provenance)},
          {"units", UnitsJson(model)}};
  if (model.joint) {
    json list = json::array();
    for (const EffectTerm& effect : model.effects) list.push_back(EffectJson(effect, false));
    document["effects"] = std::move(list);
    document["joint"] = JointLawToJson(*model.joint);
    document["units"]["joint"] =
        "regressors in SI (center, scale, domain in the unit beside each), counted in the sense of input.convention "
        "(velocity = d displacement/dt); the force is the polynomial plus sum_m scaled_coefficients[m] prod_k "
        "((r_k - center_k) / scale_k)^monomials[m][k] plus the effects; scaled_coefficients, stderr, ci95 (95 %) in "
        "N (SI output)";
  } else if (!has_effects && !scheduled) {
    document["uncertainty"] = UncertaintyJson(model.uncertainty);
    document["robust"] = RobustJson(model.robust);
  } else {
    json list = json::array();
    for (const EffectTerm& effect : model.effects) list.push_back(EffectJson(effect, scheduled));
    document["effects"] = std::move(list);
    if (scheduled) {
      document["schedule"] = ScheduleJson(*model.schedule);
      document["units"]["schedule"] = "domain: " + model.schedule->unit +
                                      " (SI); a scheduled effect's parameters p_i(s) = parameters[i] + slopes[i] s, "
                                      "s in " + model.schedule->unit + ", slopes in the units beside them";
    }
    if (model.coefficient_schedule) {
      document["coefficient_schedule"] = CoefficientScheduleJson(*model.coefficient_schedule);
      const std::string per = " per " + (model.schedule ? model.schedule->unit : std::string("SI unit of s"));
      document["units"]["coefficient_schedule"] =
          "c_k(s) = coefficients[k] + slopes[k] s (likewise _si, scaled_): coefficients are the values at s = 0; "
          "slopes in the units of coefficients" + per + ", slopes_si and slope_intervals_si (95 %) in those of "
          "coefficients_si" + per + ", scaled_slopes in those of scaled_coefficients" + per;
    }
    document["units"]["effects"] =
        "each effect's parameters and settings are SI, in the units listed beside them; the "
        "force is the polynomial plus the effects, combined by stage: prefilter (polynomial_lag, "
        "on the polynomial alone), additive terms, then filter (lag), scale (drift), bound (lift_off)";
  }
  return document;
}

ComponentModel ComponentModelFromJson(const json& json_value, const std::string& source) {
  const FieldReader reader(source);
  const int version = CheckSchema(reader, json_value);
  const auto fields_of = [&](std::initializer_list<std::string_view> extra) -> const json& {
    std::vector<std::string_view> fields = {
        "schema",  "version",  "component", "input", "output", "degree", "coefficients", "coefficients_si",
        "scaling", "scaled_coefficients", "domain", "domain_si", "stats", "degrees", "selection",
        "warnings", "provenance", "units"};
    fields.insert(fields.end(), extra.begin(), extra.end());
    return reader.Object(json_value, "", fields);
  };
  const json& root = version == kComponentModelVersion            ? fields_of({})
                     : version == kComponentModelEffectsVersion   ? fields_of({"effects"})
                     : version == kComponentModelScheduleVersion  ? fields_of({"effects", "schedule"})
                     : version == kComponentModelCoefficientScheduleVersion
                         ? fields_of({"effects", "schedule", "coefficient_schedule"})
                     : version == kComponentModelJointVersion     ? fields_of({"effects", "joint"})
                                                                  : fields_of({"uncertainty", "robust"});

  ComponentModel model;
  const std::string component = reader.String(root["component"], "component");
  try {
    model.component = ParseComponentKind(component, "");
  } catch (const InputError& error) {
    reader.Fail("component", error.what());
  }
  model.input = ReadQuantity(reader, root["input"], "input");
  model.output = ReadQuantity(reader, root["output"], "output");

  model.degree = reader.NonNegativeInteger(root["degree"], "degree");
  const std::size_t coefficient_count = static_cast<std::size_t>(model.degree) + 1;
  for (const auto& [field, target] :
       {std::pair{"coefficients", &model.coefficients},
        std::pair{"coefficients_si", &model.coefficients_si},
        std::pair{"scaled_coefficients", &model.scaled_coefficients}}) {
    *target = reader.FiniteArray(root[field], field);
    reader.RequireSize(target->size(), coefficient_count, field, "degree + 1");
  }
  model.scaling = ReadScaling(reader, root["scaling"]);
  model.domain = ReadInterval(reader, root["domain"], "domain");
  model.domain_si = ReadInterval(reader, root["domain_si"], "domain_si");
  model.stats = ReadStats(reader, root["stats"], model.degree);

  const json& degrees = reader.Array(root["degrees"], "degrees");
  for (std::size_t i = 0; i < degrees.size(); ++i) {
    model.degrees.push_back(ReadDegreeSummary(reader, degrees[i], Element("degrees", i)));
  }
  model.selection = reader.String(root["selection"], "selection");
  const json& warnings = reader.Array(root["warnings"], "warnings");
  for (std::size_t i = 0; i < warnings.size(); ++i) {
    model.warnings.push_back(reader.String(warnings[i], Element("warnings", i)));
  }
  model.provenance = ReadProvenance(reader, root["provenance"]);
  if (!root["units"].is_object()) {
    reader.Fail("units", "expected an object, found " + Describe(root["units"]));
  }
  if (version == kComponentModelEffectsVersion || version == kComponentModelScheduleVersion ||
      version == kComponentModelCoefficientScheduleVersion) {
    const bool with_schedule = version != kComponentModelEffectsVersion;
    const json& list = reader.Array(root["effects"], "effects");
    for (std::size_t i = 0; i < list.size(); ++i) {
      model.effects.push_back(ReadEffect(reader, list[i], Element("effects", i), with_schedule));
    }
    if (with_schedule) {
      model.schedule = ReadSchedule(reader, root["schedule"]);
      if (version == kComponentModelCoefficientScheduleVersion) {
        model.coefficient_schedule = ReadCoefficientSchedule(reader, root["coefficient_schedule"], model.degree);
      } else if (std::none_of(model.effects.begin(), model.effects.end(), [](const EffectTerm& e) { return e.scheduled(); })) {
        reader.Fail("schedule", "no effect is scheduled: a version-4 model needs at least one effect whose "
                                "'schedule' is not null (a plain law is version 2)");
      }
    }
  }
  if (version == kComponentModelJointVersion) {
    const json& list = reader.Array(root["effects"], "effects");
    for (std::size_t i = 0; i < list.size(); ++i) {
      model.effects.push_back(ReadEffect(reader, list[i], Element("effects", i), false));
    }
    const Dimension input = ParseUnit(model.input.unit).dimension;
    if (input != Dimension::kVelocity && input != Dimension::kLength) {
      reader.Fail("joint", "a joint law needs an input that is a displacement or a velocity, found '" +
                               model.input.unit + "'");
    }
    model.joint = JointLawFromJson(root["joint"], source, input == Dimension::kVelocity ? "velocity" : "displacement");
  }
  if (version == kComponentModelUncertaintyVersion) {
    if (!root["uncertainty"].is_null()) model.uncertainty = ReadUncertainty(reader, root["uncertainty"], model.degree);
    if (!root["robust"].is_null()) model.robust = ReadRobust(reader, root["robust"]);
  }
  return model;
}

std::string ComponentModelText(const ComponentModel& model, const std::string& name) {
  if (model.coefficient_schedule && !model.schedule) {
    throw InputError(name, 0, "coefficient_schedule",
                     "refusing to write an invalid model: scheduled coefficients need the model's schedule");
  }
  for (std::size_t i = 0; i < model.effects.size(); ++i) {
    if (model.effects[i].scheduled() && !model.schedule) {
      throw InputError(name, 0, "effects[" + std::to_string(i) + "].schedule",
                       "refusing to write an invalid model: a scheduled effect needs the model's schedule");
    }
  }
  if (model.joint && model.schedule) {
    throw InputError(name, 0, "joint",
                     "refusing to write an invalid model: no schema version holds both a joint law and a schedule");
  }
  if ((!model.effects.empty() || model.schedule || model.joint) && (model.uncertainty || model.robust)) {
    throw InputError(name, 0, "uncertainty",
                     "refusing to write an invalid model: no schema version holds both effects and an "
                     "uncertainty or robust summary");
  }
  const json document = ToJson(model);
  // Never write a file that ReadComponentModel would reject (a NaN
  // coefficient, a size mismatch): fail now, while the cause is at hand.
  try {
    ComponentModelFromJson(document, name);
  } catch (const InputError& error) {
    throw InputError(error.file(), 0, error.field(),
                     "refusing to write an invalid model: " + BareMessage(error));
  }
  // Column names come from user files that may not be UTF-8; replace bad
  // bytes rather than fail after the whole fit.
  return document.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

void WriteComponentModel(const std::string& path, const ComponentModel& model, const OutputOptions& options) {
  WriteOutputFile(path, ComponentModelText(model, path), options);
}

double EvaluateModel(const ComponentModel& model, double x) {
  if (model.coefficient_schedule) {
    throw InputError("", 0, "coefficient_schedule",
                     "the polynomial's coefficients depend on the " +
                         (model.schedule ? model.schedule->role : std::string("scheduling input")) +
                         "; evaluating it needs that input (qcar sim --schedule runs it)");
  }
  if (model.joint) {
    throw InputError("", 0, "joint",
                     "the law is a joint polynomial in several regressors; evaluating it needs all of them "
                     "(qcar sim runs it)");
  }
  return EvaluatePolynomial(model.scaled_coefficients, model.scaling.ToScaled(x));
}

bool InModelDomain(const ComponentModel& model, double x) { return x >= model.domain[0] && x <= model.domain[1]; }

namespace {

double UnitFactor(const std::string& model_symbol, const std::string& side, const std::string& unit,
                  const std::string& context) {
  const Unit own = ParseUnit(model_symbol, side + ".unit");
  if (unit.empty()) return 1.0;
  const Unit given = ParseUnit(unit, context);
  if (given.dimension != own.dimension) {
    throw InputError("", 0, context, "'" + unit + "' does not measure the model's " + side + " (" + model_symbol + ")");
  }
  return given.to_si / own.to_si;
}

}  // namespace

double InputUnitFactor(const ComponentModel& model, const std::string& unit, const std::string& context) {
  return UnitFactor(model.input.unit, "input", unit, context);
}

double OutputUnitFactor(const ComponentModel& model, const std::string& unit, const std::string& context) {
  return UnitFactor(model.output.unit, "output", unit, context);
}

ComponentModel ReadComponentModel(const std::string& path) {
  return ComponentModelFromJson(ParseJsonStrictly(ReadFile(path, InputKind::kDocument), path), path);
}

}  // namespace qcar::model
