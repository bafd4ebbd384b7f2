#include "fit/identify_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "fit/aux_use.h"
#include "fit/plausibility.h"
#include "fit/uncertainty_report.h"
#include "model/effects/registry.h"
#include "model/error.h"
#include "model/plausibility.h"
#include "model/version.h"

namespace qcar::fit {
namespace {

using nlohmann::json;

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

json RowScoreJson(const RowScore& s) {
  return {{"n", s.n},
          {"rmse", Number(s.rmse)},
          {"r2", Number(s.r2)},
          {"error_pct", Number(s.error_pct)},
          {"relative_error_pct", Number(s.relative_error_pct)}};
}

// The `fit`, `select` or `test` object: the final law's score with the
// baseline's beside it, and what the rows are.
json ProtocolScoreJson(const RowScore& final_score, const RowScore& baseline_score, const std::string& rows,
                       bool chose_the_model) {
  json object = RowScoreJson(final_score);
  object["rows"] = rows;
  object["chose_the_model"] = chose_the_model;
  object["baseline"] = RowScoreJson(baseline_score);
  return object;
}

json BandwidthJson(const DifferentiatorChoice& d, double tolerance) {
  return {{"dominant_input_hz", Number(d.check.dominant_hz)},
          {"samples_per_period", Number(d.check.samples_per_period)},
          {"savitzky_golay_gain_error", Number(d.check.savitzky_golay_error)},
          {"central_differences_gain_error", Number(d.check.central_error)},
          {"max_gain_error", tolerance},
          {"chosen", d.automatic ? "automatically (fit/bandwidth.h)" : "by the user"},
          {"warning", d.warning.empty() ? json(nullptr) : json(d.warning)}};
}

json ScoreJson(const ModelScore& s, int degree) {
  return {{"degree", degree},
          {"n", s.n},
          {"parameters", s.parameters},
          {"rmse", Number(s.rmse)},
          {"r2", Number(s.r2)},
          {"error_pct", Number(s.error_pct)},
          {"bic", Number(s.bic)},
          {"select_rmse", Number(s.select_rmse)},
          {"fit_bic", Number(s.fit_bic)},
          {"relative_error_pct", Number(s.fit.relative_error_pct)},
          {"sse", Number(s.sse)}};
}

// "N" per "V": "N/V"; a compound unit in brackets, "(N*s/m)/V"; "1" per "V": "1/V".
std::string SlopeUnit(const std::string& unit, const std::string& per) {
  const bool compound = unit.find_first_of("/*.^") != std::string::npos;
  return (compound ? "(" + unit + ")" : unit.empty() ? std::string("1") : unit) + "/" + per;
}

// The column of the scheduling input `role` among `--aux ROLE=COL[:UNIT]`
// (the role itself when the entries name no column, as from arrays).
std::string ScheduleColumn(const IdentifySource& source, const std::string& role) {
  for (const std::string& entry : source.aux_columns) {
    if (entry.rfind(role + "=", 0) != 0) continue;
    const std::string rest = entry.substr(role.size() + 1);
    return rest.substr(0, rest.find(':'));
  }
  return role;
}

// A scheduled effect's affine laws (fit/identify.h, EffectSchedule), or null.
json ScheduleJson(const AddedEffect& e) {
  if (e.schedule.input.empty()) return nullptr;
  const std::size_t k = e.schedule.slopes.size();
  json intercepts = json::object(), slopes = json::object(), slope_units = json::object();
  for (std::size_t j = 0; j < k; ++j) {
    const std::string& full = e.names[j];
    const std::string name = full.substr(0, full.find('@'));
    const auto& ii = e.schedule.intercept_intervals[j];
    const auto& si = e.schedule.slope_intervals[j];
    intercepts[name] = {{"value", Number(e.schedule.intercepts[j])},
                        {"ci95", json::array({Number(ii[0]), Number(ii[1])})},
                        {"unit", e.units[j]}};
    slopes[name] = {{"value", Number(e.schedule.slopes[j])},
                    {"ci95", json::array({Number(si[0]), Number(si[1])})},
                    {"unit", SlopeUnit(e.units[j], e.schedule.unit)}};
  }
  return {{"input", e.schedule.input},
          {"unit", e.schedule.unit},
          {"range", json::array({Number(e.schedule.range[0]), Number(e.schedule.range[1])})},
          {"law", "p(s) = intercept + slope s, s the " + e.schedule.input + " in " + e.schedule.unit +
                      "; the parameters listed are p at the two ends of the range"},
          {"intercepts", intercepts},
          {"slopes", slopes}};
}

// The scheduled baseline (fit/identify.h, polynomial_schedule): the raw SI
// coefficients' affine laws, or null when the polynomial is not scheduled.
json PolynomialScheduleJson(const IdentifySummary& s) {
  const EffectSchedule& p = s.polynomial_schedule;
  if (p.input.empty()) return nullptr;
  json coefficients = json::array();
  for (std::size_t j = 0; j < p.slopes.size(); ++j) {
    const std::string& unit = s.uncertainty.parameters[j].unit;
    coefficients.push_back(
        {{"name", "c" + std::to_string(j)},
         {"intercept", {{"value", Number(p.intercepts[j])},
                        {"ci95", json::array({Number(p.intercept_intervals[j][0]), Number(p.intercept_intervals[j][1])})},
                        {"unit", unit}}},
         {"slope", {{"value", Number(p.slopes[j])},
                    {"ci95", json::array({Number(p.slope_intervals[j][0]), Number(p.slope_intervals[j][1])})},
                    {"unit", SlopeUnit(unit, p.unit)}}}});
  }
  return {{"input", p.input},
          {"unit", p.unit},
          {"range", json::array({Number(p.range[0]), Number(p.range[1])})},
          {"step", s.polynomial_scheduled_at_step},
          {"delta_bic", Number(s.polynomial_delta_bic)},
          {"select_rmse_after", Number(s.polynomial_select_rmse_after)},
          {"law", "c_k(s) = intercept + slope s (raw SI coefficients), s the " + p.input + " in " + p.unit +
                      "; the parameters listed are c_k at the two ends of the range"},
          {"coefficients", std::move(coefficients)}};
}

// The scheduling input's lag (fit/identify.h, schedule_lag_at_step), or null
// when the loop did not take it.
json ScheduleLagJson(const IdentifySummary& s, const Record& record) {
  if (!s.final_structure.schedule_lag) return nullptr;
  const ParameterEstimate& tau =
      s.uncertainty.parameters[static_cast<std::size_t>(s.final_structure.ScheduleLagOffset())];
  return {{"input", record.schedule_input},
          {"step", s.schedule_lag_at_step},
          {"delta_bic", Number(s.schedule_lag_delta_bic)},
          {"select_rmse_after", Number(s.schedule_lag_select_rmse_after)},
          {"law", "tau du/dt = s - u: every scheduled term sees u, the first-order lag of the measured " +
                      record.schedule_input + " s (u = s at each segment start)"},
          {"time_constant", {{"value", Number(tau.value)},
                             {"ci95", json::array({Number(tau.interval[0]), Number(tau.interval[1])})},
                             {"unit", "s"}}}};
}

// Which law --model-out writes (the report's `model_written`): the loop's
// final law unless a joint law was chosen (fit/identify_joint.h), which then
// replaces it in the model file while `final`, `parameters` and `test`
// still describe the loop's law.
const char* ModelWritten(const Identification& identification) {
  if (!identification.joint) return "loop";
  if (identification.joint->with_effects.chosen) return "joint_law_with_effects";
  return identification.joint->chosen ? "joint_law" : "loop";
}

json WhitenessJson(const WhitenessTest& w) {
  return {{"test", "Ljung-Box"}, {"q", Number(w.q)},          {"lags", w.lags},
          {"p_value", Number(w.p_value)}, {"level", w.level}, {"white", w.white}};
}

}  // namespace

json IdentifyReportJson(const Identification& identification, const IdentifySettings& args,
                        const IdentifySource& source) {
  const Record& record = identification.record;
  const IdentifySummary& s = identification.summary;
  const RecordUnits& units = identification.units;
  const InputUnit& input_unit = identification.input_unit;
  const std::string& test_source = identification.test_source;
  const std::string y_unit = units.y.symbol.empty() ? "1" : units.y.symbol;
  json effects = json::array();
  for (const auto& e : s.effects_added) {
    json parameters = json::object(), parameter_units = json::object(), intervals = json::object();
    for (std::size_t j = 0; j < e.names.size(); ++j) {
      parameters[e.names[j]] = Number(e.values[j]);
      parameter_units[e.names[j]] = e.units[j];
      intervals[e.names[j]] = json::array({Number(e.intervals[j][0]), Number(e.intervals[j][1])});
    }
    json settings = json::object();
    for (const auto& setting : e.settings) settings[setting.name] = {{"value", setting.value}, {"unit", setting.unit}};
    effects.push_back({{"type", e.type},
                       {"parameters", parameters},
                       {"units", parameter_units},
                       {"intervals", intervals},
                       {"settings", settings},
                       {"select_rmse_after", Number(e.select_rmse_after)},
                       {"delta_bic", Number(e.delta_bic)},
                       {"generalizes", e.generalizes.empty() ? json(nullptr) : json(e.generalizes)},
                       {"schedule", ScheduleJson(e)}});
  }
  json steps = json::array();
  for (const auto& trials : s.steps) {
    json list = json::array();
    for (const auto& t : trials) {
      json entry = {{"type", t.type}, {"applicable", t.applicable}};
      if (!t.applicable) {
        entry["why_not"] = t.why_not;
      } else {
        entry["select_rmse"] = Number(t.select_rmse);
        entry["delta_bic"] = Number(t.delta_bic);
        entry["qualifies"] = t.qualifies;
        entry["added"] = t.added;
        entry["screened_out"] = t.screened_out;
        if (!t.implausible.empty()) {
          entry["refusal"] = RefusalName(t.refusal);
          entry["implausible"] = t.implausible;
        }
      }
      list.push_back(entry);
    }
    steps.push_back(list);
  }
  json correlations = json::array();
  for (std::size_t i = 0; i < s.residual_before.correlations.size(); ++i) {
    const auto& before = s.residual_before.correlations[i];
    correlations.push_back({{"type", before.type},
                            {"signature", before.signature},
                            {"applicable", before.applicable},
                            {"before", Number(before.correlation)},
                            {"after", Number(s.residual_after.correlations[i].correlation)}});
  }
  const auto where = [&](const ResidualDiagnostics& d) {
    return json{{"dominant_frequency_hz", Number(d.where.dominant_frequency_hz)},
                {"frequency_power_fraction", Number(d.where.frequency_power_fraction)},
                {"input_range", json::array({Number(d.where.input_low / input_unit.to_si),
                                             Number(d.where.input_high / input_unit.to_si)})},
                {"input_range_rms_ratio", Number(d.where.range_rms_ratio)}};
  };
  json residual = {{"white", s.residual_after.whiteness.white},
                   {"whiteness", WhitenessJson(s.residual_after.whiteness)},
                   {"rms", Number(s.residual_after.rms / record.output_to_si)},
                   {"where", where(s.residual_after)},
                   {"structure_left_unexplained", s.structure_left_unexplained},
                   {"refusals_tried_against_the_final_law_at_step",
                    s.final_law_step > 0 ? json(s.final_law_step) : json(nullptr)},
                   {"statement", s.structure_left_unexplained ? s.unexplained_text : "the residual is white"},
                   {"before", {{"white", s.residual_before.whiteness.white},
                               {"whiteness", WhitenessJson(s.residual_before.whiteness)},
                               {"rms", Number(s.residual_before.rms / record.output_to_si)},
                               {"where", where(s.residual_before)}}},
                   {"correlations", correlations}};
  json removals = json::array(), refused = json::array(), pareto = json::array();
  for (const auto& r : s.removals) {
    removals.push_back({{"after", r.after},
                        {"removed", r.removed},
                        {"select_rmse_with", Number(r.select_rmse_with)},
                        {"select_rmse_without", Number(r.select_rmse_without)}});
  }
  for (const auto& r : s.refused) {
    json needed = json::array();
    for (const NeededValue& v : r.needed_values) {
      needed.push_back({{"name", v.name},
                        {"value", Number(v.value)},
                        {"unit", v.unit},
                        {"plausible", json::array({Number(v.plausible[0]), Number(v.plausible[1])})}});
    }
    refused.push_back({{"step", r.step},
                       {"type", r.type},
                       {"refusal", RefusalName(r.refusal)},
                       {"needed", needed},
                       {"reason", r.needed},
                       {"select_rmse", Number(r.select_rmse)},
                       {"delta_bic", Number(r.delta_bic)},
                       {"still_better", r.still_better}});
  }
  for (const auto& m : s.pareto) {
    pareto.push_back({{"model", m.description},
                      {"parameters", m.parameters},
                      {"select_rmse", Number(m.select_rmse)},
                      {"test_rmse", Number(m.test_rmse)},
                      {"final", m.final}});
  }
  json degree_changes = json::array();
  for (const auto& c : s.degree_changes) degree_changes.push_back({{"after", c.after}, {"from", c.from}, {"to", c.to}});
  const std::string split_text =
      args.split.empty() ? "" : Format(args.split[0]) + "," + Format(args.split[1]) + "," + Format(args.split[2]);
  const std::string method =
      !args.split.empty()
          ? "time-ordered split " + split_text + " of the record's samples (fit, select, test)"
          : "contiguous blocks: K = " + std::to_string(args.holdout_blocks) + " per segment" +
                (test_source.empty() ? ", the last tests, block (s + 2) mod (K - 1) of segment s selects"
                                     : ", block (s + 2) mod K of segment s selects") +
                ", the rest fit";
  const bool central = identification.differentiator.central_differences;
  // Version 2: refusals' `needed` is a list of values, the joint laws'
  // `parameters` the loop's list, `model_written` added.
  return {{"schema", "qcar.identify_report"},
          {"version", 2},
          {"units",
           {{"errors", "rmse, select_rmse, rms, sse: in the output column's unit (" + y_unit +
                           "; sse in its square); bic dimensionless, from SSE in that unit; a candidate's select_rmse is null "
                           "when it was not cross-validated (its BIC gain was at most the threshold)"},
            {"effects", "parameters, intervals and settings in SI, in the units listed with each"},
            {"parameters", "value, stderr and ci95 in SI, in the unit listed with each; c0..cd the raw "
                           "polynomial coefficients in the SI input"},
            {"input_range", input_unit.symbol},
            {"frequency", "Hz"}}},
          {"input",
           {{"file", source.file},
            {"sha256", source.sha256},
            {"csv", source.csv_format},
            {"x", units.x_name},
            {"y", units.y_name},
            {"t", source.t_column.empty() ? json(nullptr) : json(source.t_column)},
            {"aux", source.aux_columns},
            {"schedule", record.schedule.empty()
                             ? json(nullptr)
                             : json{{"input", record.schedule_input},
                                    {"unit", record.schedule_unit},
                                    {"range", json::array({Number(record.schedule_min), Number(record.schedule_max)})}}},
            {"x_unit", units.x.symbol},
            {"y_unit", units.y.symbol},
            {"x_unit_source", model::ToString(units.x_source)},
            {"y_unit_source", model::ToString(units.y_source)},
            {"assume_si", source.assume_si},
            {"model_input_unit", input_unit.symbol},
            {"x_is_position", args.x_is_position},
            {"component", model::ToString(args.component)},
            {"n", record.size()},
            {"segments", static_cast<int>(record.segment_starts.size())},
            {"differentiator",
             source.t_column.empty()
                 ? json(nullptr)
                 : json{{"method", central ? "central differences" : "Savitzky-Golay"},
                        {"window", central ? json(nullptr) : json(args.sg_window)},
                        {"order", central ? json(nullptr) : json(args.sg_order)},
                        {"trim_edges", args.trim_edges},
                        {"output_smoothed", args.smooth_y},
                        {"lowpass_hz", args.lowpass_hz > 0 ? json(args.lowpass_hz) : json(nullptr)},
                        {"lowpass", args.lowpass_hz > 0
                                        ? json("zero-phase Butterworth order " + std::to_string(args.lowpass_order) +
                                               " on x (before differentiation) and y")
                                        : json(nullptr)},
                        {"decimate", args.decimate},
                        {"bandwidth", BandwidthJson(identification.differentiator, args.max_rate_error)},
                        {"decimation_filter",
                         args.decimate > 1 ? json("zero-phase Butterworth order 8 at 0.8 x the new Nyquist "
                                                  "frequency, on y, the input, its rate and the displacement")
                                           : json(nullptr)}}}}},
          {"protocol",
           {{"method", method},
            {"test", test_source.empty() ? "test rows of the record" : "the record " + test_source},
            {"fit_rows", static_cast<int>(record.FitRows().size())},
            {"select_rows", static_cast<int>(record.SelectRows().size())},
            {"test_rows", test_source.empty() ? static_cast<int>(record.TestRows().size()) : s.final.test.n},
            {"selection_folds", static_cast<int>(record.Folds().size())},
            {"screen_rows", s.screen_rows},
            {"screening",
             s.screen_rows > 0
                 ? json("each step's candidates and each elimination's reductions were first judged by the same "
                        "rule on windows of " + std::to_string(s.screen_rows) +
                        " model rows (the start of every run of one role and fold) against the law refitted "
                        "there; only those that passed there (or, a candidate, predicted the windows' held-out "
                        "rows worse than that law) were judged on all model rows, and only those judgments "
                        "chose")
                 : json(nullptr)},
            {"chosen_by", "select"},
            {"statement", "laws are fitted on the fit and select rows; the baseline degree, each effect and each "
                          "degree change were chosen by their BIC there and by the select RMSE cross-validated "
                          "over the selection folds (each non-test block held out once, the law refitted "
                          "without it; optimistic, it made the choices); the final law is scored once on the "
                          "test rows, which no choice saw"},
            {"acceptance", "delta BIC (fit and select rows) > " + Format(args.min_delta_bic) +
                               ", the cross-validated select RMSE lower by " +
                               Format(100 * args.min_improvement) +
                               " % or more and physically plausible values; the largest select improvement is "
                               "added; after each addition an earlier effect this rule would no longer accept "
                               "is removed (backward elimination); a candidate refused (implausible values, or a "
                               "gain that is a function of the input alone) is structure left unexplained only if "
                               "the same move, tried against the final law, passes this rule and is refused again"}}},
          {"fit", ProtocolScoreJson(s.final.fit, s.baseline.fit, "fit and select rows (the final refit)", false)},
          {"select", ProtocolScoreJson(s.final.select, s.baseline.select,
                                       "every fold's held-out rows, each predicted by the law fitted without it", true)},
          {"test", ProtocolScoreJson(s.final.test, s.baseline.test,
                                     test_source.empty() ? "test rows" : "all rows of " + test_source, false)},
          {"baseline", ScoreJson(s.baseline, s.baseline_structure.degree)},
          {"final", ScoreJson(s.final, s.final_structure.degree)},
          {"parameters", ParameterListJson(s.uncertainty)},
          {"correlation", CorrelationJson(s.uncertainty)},
          {"uncertainty", UncertaintyMethodJson(s.uncertainty, "fit and select rows (the final refit)")},
          {"effects_added", effects},
          {"polynomial_schedule", PolynomialScheduleJson(s)},
          {"schedule_lag", ScheduleLagJson(s, record)},
          {"degree_changes", degree_changes},
          {"removals", removals},
          {"refused", refused},
          {"plausibility_rules", PlausibilityRules(record.traits.component)},
          {"pareto", pareto},
          {"steps", steps},
          {"residual", residual},
          {"warnings", s.warnings},
          {"joint_law", identification.joint ? JointLawReportJson(*identification.joint, y_unit) : json(nullptr)},
          {"model_written", ModelWritten(identification)},
          {"qcar_version", kVersion}};
}

model::ComponentModel IdentifiedModel(const Identification& identification, const IdentifySettings& args,
                                      const IdentifySource& source) {
  const Record& record = identification.record;
  const IdentifySummary& s = identification.summary;
  const RecordUnits& units = identification.units;
  const InputUnit& input_unit = identification.input_unit;
  model::ComponentModel m;
  m.component = args.component;
  m.input = {args.x_is_position ? units.x_name + " rate" : units.x_name, input_unit.symbol,
             args.x_is_position ? "the derivative of the position column, as measured" : "as measured"};
  if (m.component == model::ComponentKind::kDamper) m.input.convention = "extension (rebound) positive";
  if (m.component == model::ComponentKind::kSpring || m.component == model::ComponentKind::kTire) {
    m.input.convention = "compression positive";
  }
  m.output = {units.y_name, units.y.symbol,
              m.component == model::ComponentKind::kGeneric ? "as measured" : "force resisting the input positive"};
  const ModelStructure& law = s.final_structure;
  std::vector<double> scaled_si(s.final_parameters.begin(), s.final_parameters.begin() + law.degree + 1);
  const double y_to_si = record.output_to_si;
  m.degree = law.degree;
  m.scaling = {law.scaling.center / input_unit.to_si, law.scaling.scale / input_unit.to_si};
  std::vector<double> scaled_slopes_si;  // a scheduled polynomial: per SI unit of s
  if (law.scheduled) {
    // The two ends as intercept (s = 0) and slope, coefficient by coefficient.
    const double span = law.schedule_high - law.schedule_low;
    for (int j = 0; j <= law.degree; ++j) {
      const double low = scaled_si[j], high = s.final_parameters[law.degree + 1 + j];
      scaled_slopes_si.push_back((high - low) / span);
      scaled_si[j] = low - scaled_slopes_si.back() * law.schedule_low;
    }
  }
  for (double c : scaled_si) m.scaled_coefficients.push_back(c / y_to_si);
  m.coefficients = model::ScaledToRaw(m.scaled_coefficients, m.scaling);
  m.coefficients_si = model::ScaledToRaw(scaled_si, law.scaling);
  if (law.scheduled) {
    model::CoefficientSchedule schedule;
    for (double c : scaled_slopes_si) schedule.scaled_slopes.push_back(c / y_to_si);
    schedule.slopes = model::ScaledToRaw(schedule.scaled_slopes, m.scaling);
    schedule.slopes_si = model::ScaledToRaw(scaled_slopes_si, law.scaling);
    schedule.slope_intervals_si = s.polynomial_schedule.slope_intervals;
    m.coefficient_schedule = schedule;
  }
  m.domain_si = {record.traits.x_min, record.traits.x_max};
  m.domain = {record.traits.x_min / input_unit.to_si, record.traits.x_max / input_unit.to_si};
  const ModelScore& f = s.final;
  m.stats.n = f.n;
  m.stats.dof = f.n - f.parameters;
  m.stats.sse = f.sse;
  m.stats.sst = f.sse / std::max(1e-300, 1 - f.r2);
  m.stats.r2 = f.r2;
  m.stats.adj_r2 = 1 - (1 - f.r2) * (f.n - 1) / std::max(1, f.n - f.parameters);
  m.stats.rmse = f.rmse;
  m.stats.error_pct = f.error_pct;
  m.stats.aic = f.bic - (f.parameters + 1) * std::log(static_cast<double>(f.n)) + 2.0 * (f.parameters + 1);
  m.stats.bic = f.bic;
  m.stats.cond = std::nan("");
  m.stats.rank = f.parameters;
  m.stats.cv_rmse = std::nan("");
  if (!law.scheduled) {
    SetCoefficientIntervals(s.uncertainty, law.degree, input_unit.to_si, y_to_si, &m.stats);
  } else {
    // `coefficients` are the intercepts (at s = 0): their intervals are the
    // report's polynomial_schedule ones; the standard error is the
    // half-width over the quantile the intervals were drawn with (that of
    // the coefficient at the low end: half-width / stderr). The slopes'
    // intervals are coefficient_schedule.slope_intervals_si; the file has
    // no place for the slopes' standard errors.
    const EffectSchedule& p = s.polynomial_schedule;
    std::vector<double> stderr_si;
    for (int j = 0; j <= law.degree; ++j) {
      const ParameterEstimate& low = s.uncertainty.parameters[static_cast<std::size_t>(j)];
      const double t = (low.interval[1] - low.value) / low.stderr_si;
      stderr_si.push_back((p.intercept_intervals[j][1] - p.intercept_intervals[j][0]) / (2 * t));
    }
    SetCoefficientIntervals(stderr_si, p.intercept_intervals, input_unit.to_si, y_to_si, &m.stats);
  }
  for (const auto& fitted : s.degree_selection.fits) {
    const auto& st = fitted.stats;
    m.degrees.push_back({fitted.degree, st.r2, st.adj_r2, st.rmse / y_to_si, st.error_pct, st.aic, st.bic,
                         st.cv_rmse / y_to_si});
  }
  m.selection = "identify: baseline degree by " + args.select + " on the fit and select rows, effects by the "
                "cross-validated select RMSE (lower by " +
                Format(100 * args.min_improvement) + " % or more), delta BIC > " + Format(args.min_delta_bic) +
                " and plausibility";
  m.warnings = s.warnings;
  for (std::size_t e = 0; e < law.effects.size(); ++e) {
    const auto& added = s.effects_added[e];
    model::EffectTerm term;
    term.type = added.type;
    term.parameter_names = added.names;
    term.parameters = added.values;
    term.parameter_units = added.units;
    term.intervals = added.intervals;
    if (!added.schedule.input.empty()) {
      // The file holds p(s) = intercept + slope s under the plain names
      // (the report's names are those of the two ends, "force@voltage=0 V").
      const std::size_t k = added.schedule.slopes.size();
      term.parameter_names.resize(k);
      term.parameter_units.resize(k);
      for (std::string& name : term.parameter_names) name = name.substr(0, name.find('@'));
      term.parameters = added.schedule.intercepts;
      term.intervals = added.schedule.intercept_intervals;
      term.slopes = added.schedule.slopes;
      term.slope_intervals = added.schedule.slope_intervals;
      for (const std::string& unit : term.parameter_units) term.slope_units.push_back(SlopeUnit(unit, added.schedule.unit));
    }
    for (const auto& setting : added.settings) {
      term.setting_names.push_back(setting.name);
      term.settings.push_back(setting.value);
      term.setting_units.push_back(setting.unit);
    }
    m.effects.push_back(term);
  }
  const bool any_scheduled = law.scheduled || std::any_of(law.effects.begin(), law.effects.end(),
                                                          [](const EffectInstance& e) { return e.scheduled; });
  if (!record.schedule.empty() && any_scheduled) {
    m.schedule = model::ScheduleInput{record.schedule_input, ScheduleColumn(source, record.schedule_input),
                                      record.schedule_unit, "as measured",
                                      {record.schedule_min, record.schedule_max}, std::nullopt};
    // (A lag with no scheduled term left would act on nothing: the law is the same without it.)
    if (law.schedule_lag) {  // version 7: tau of tau du/dt = s - u, with its 95 % interval
      const auto at = static_cast<std::size_t>(law.ScheduleLagOffset());
      m.schedule->lag = model::ScheduleLag{s.final_parameters[at], s.uncertainty.parameters[at].interval};
    }
  }
  m.provenance.file = source.file;
  m.provenance.sha256 = source.sha256;
  m.provenance.columns = {{"x", units.x_name}, {"y", units.y_name},
                          {"t", source.t_column.empty() ? json(nullptr) : json(source.t_column)},
                          {"aux", source.aux_columns}, {"x_unit", units.x.symbol}, {"y_unit", units.y.symbol},
                          {"x_unit_source", model::ToString(units.x_source)},
                          {"y_unit_source", model::ToString(units.y_source)}};
  m.provenance.options = {{"command", "identify"},
                          {"x_is_position", args.x_is_position},
                          {"sg_window", args.sg_window},
                          {"sg_order", args.sg_order},
                          {"smooth_y", args.smooth_y},
                          {"lowpass_hz", args.lowpass_hz},
                          {"lowpass_order", args.lowpass_order},
                          {"decimate", args.decimate},
                          {"central_differences", identification.differentiator.central_differences},
                          {"trim_edges", args.trim_edges},
                          {"holdout_blocks", args.holdout_blocks},
                          {"split", args.split},
                          {"min_delta_bic", args.min_delta_bic},
                          {"min_improvement", args.min_improvement},
                          {"loss", args.loss},
                          {"select", args.select},
                          {"csv", source.csv_format},
                          {"assume_si", source.assume_si}};
  m.provenance.version = kVersion;
  if (std::string(ModelWritten(identification)) != "loop") {
    ApplyJointLaw(*identification.joint, input_unit.to_si, record.output_to_si, &m);
  }
  return m;
}

std::string IdentifySummaryText(const Identification& identification) {
  const IdentifySummary& s = identification.summary;
  const Record& record = identification.record;
  const RecordUnits& units = identification.units;
  const InputUnit& input_unit = identification.input_unit;
  const std::string test_source =
      identification.test_source.empty() ? "the test rows" : "the record " + identification.test_source;
  std::ostringstream out;
  const std::string u = units.y.symbol;
  out << "  step  effect               applicable   select RMSE      dBIC  result\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      char line[256];
      if (!t.applicable) {
        std::snprintf(line, sizeof line, "  %4zu  %-20s  no (%s)\n", step + 1, t.type.c_str(), t.why_not.c_str());
      } else {
        std::snprintf(line, sizeof line, "  %4zu  %-20s  yes  %14s %9s  %s\n", step + 1, t.type.c_str(),
                      Format(t.select_rmse).c_str(), Format(t.delta_bic, "%.1f").c_str(),
                      t.added ? "ADDED"
                      : t.qualifies ? "qualifies"
                      : t.screened_out ? "screened out"
                      : t.refusal == Refusal::kImplausible ? "implausible"
                      : t.refusal == Refusal::kInputShape ? "input shape"
                                                          : "-");
      }
      out << line;
    }
  }
  if (s.screen_rows > 0) {
    out << "  screened out: failed the rule on the screening windows (" << s.screen_rows
        << " model rows, --screen-samples),\n"
           "  predicting their held-out rows no worse than the current law; not judged on all rows, its\n"
           "  select RMSE and dBIC are the windows'\n";
  }
  out << "\n              degree  params   fit RMSE  select RMSE    test RMSE   test R2  test rel. %  [" << u
      << "]\n";
  const auto row = [&](const char* name, const ModelScore& m, int degree) {
    char line[256];
    std::snprintf(line, sizeof line, "  %-10s  %6d %7d %10s %12s %12s %9s %12s\n", name, degree, m.parameters,
                  Format(m.fit.rmse).c_str(), Format(m.select.rmse).c_str(), Format(m.test.rmse).c_str(),
                  Format(m.test.r2, "%.4f").c_str(), Format(m.test.relative_error_pct, "%.4g").c_str());
    out << line;
  };
  row("baseline", s.baseline, s.baseline_structure.degree);
  row("final", s.final, s.final_structure.degree);
  out << "  chosen by the select RMSE cross-validated over " << record.Folds().size()
      << " folds (optimistic: it made the choices); fit: the final\n"
         "  refit on the fit and select rows; test: "
      << test_source << ", never seen by a choice\n";
  for (const auto& r : s.removals) {
    // A schedule's removal (TYPE@input) keeps the term, constant in the input.
    const std::size_t at = r.removed.find('@');
    out << "  " << (at == std::string::npos ? "removed " + r.removed
                                             : "un-scheduled " + r.removed + " (kept, constant in the " +
                                                   r.removed.substr(at + 1) + ")")
        << " after adding " << r.after << " (select RMSE "
        << Format(r.select_rmse_with) << " with, " << Format(r.select_rmse_without)
        << " " << u << " without)\n";
  }
  for (const auto& r : s.refused) {
    const bool retry = r.step > static_cast<int>(s.steps.size());
    out << "  refused " << r.type << " (step " << r.step << (retry ? ", re-tried against the final law" : "") << ", "
        << (r.refusal == Refusal::kImplausible ? "implausible" : "input shape") << "): ";
    for (const NeededValue& v : r.needed_values) {
      const std::string range = std::isinf(v.plausible[1]) ? ">= " + Format(v.plausible[0], "%.4g")
                                : "in [" + Format(v.plausible[0], "%.4g") + ", " + Format(v.plausible[1], "%.4g") + "]";
      out << "needed " << v.name << " = " << Format(v.value, "%.4g") << " " << v.unit << " (plausible " << range
          << " " << v.unit << "); ";
    }
    if (r.refusal == Refusal::kInputShape) out << r.needed << "; ";
    out << (r.still_better ? "still better against the final law: structure left unexplained"
                           : "moot against the final law (the same move there does not pass the addition rule)")
        << "\n";
  }
  out << "\nPareto list (fewest parameters for each select RMSE; test RMSE of the same fit-row law, reported "
         "only):\n  params  select RMSE    test RMSE  model\n";
  for (const auto& m : s.pareto) {
    char line[320];
    std::snprintf(line, sizeof line, "  %6d %12s %12s  %s%s\n", m.parameters,
                  Format(m.select_rmse).c_str(), Format(m.test_rmse).c_str(),
                  m.description.c_str(), m.final ? "  (final)" : "");
    out << line;
  }
  out << "\neffects added:";
  if (s.effects_added.empty()) out << " none";
  out << "\n";
  for (const auto& e : s.effects_added) {
    out << "  " << e.type << (e.generalizes.empty() ? "" : " (generalizing " + e.generalizes + ")")
        << " (select RMSE after " << Format(e.select_rmse_after) << " " << u << ")\n";
    for (std::size_t j = 0; j < e.names.size(); ++j) {
      out << "      " << e.names[j] << " = " << Format(e.values[j], "%.6g") << " " << e.units[j] << "  [95 %: "
          << Format(e.intervals[j][0]) << ", " << Format(e.intervals[j][1]) << "]\n";
    }
    for (std::size_t j = 0; j < e.schedule.slopes.size(); ++j) {
      const std::string name = e.names[j].substr(0, e.names[j].find('@'));
      out << "      " << name << "(" << e.schedule.input << ") = " << Format(e.schedule.intercepts[j]) << " + "
          << Format(e.schedule.slopes[j]) << " s " << e.units[j] << ", s in " << e.schedule.unit
          << "  [slope 95 %: " << Format(e.schedule.slope_intervals[j][0]) << ", "
          << Format(e.schedule.slope_intervals[j][1]) << "]\n";
    }
  }
  if (s.final_structure.schedule_lag) {
    const ParameterEstimate& tau =
        s.uncertainty.parameters[static_cast<std::size_t>(s.final_structure.ScheduleLagOffset())];
    out << "\n" << record.schedule_input << " lag (step " << s.schedule_lag_at_step
        << "; select RMSE after " << Format(s.schedule_lag_select_rmse_after) << " " << u
        << "): the scheduled terms see u, tau du/dt = s - u, tau = " << Format(tau.value) << " s  [95 %: "
        << Format(tau.interval[0]) << ", " << Format(tau.interval[1]) << "]\n";
  }
  if (const EffectSchedule& p = s.polynomial_schedule; !p.input.empty()) {
    out << "\nscheduled baseline (step " << s.polynomial_scheduled_at_step << "; select RMSE after "
        << Format(s.polynomial_select_rmse_after) << " " << u << "): raw SI coefficients, s the " << p.input
        << " in " << p.unit << "\n";
    for (std::size_t j = 0; j < p.slopes.size(); ++j) {
      out << "      c" << j << "(s) = " << Format(p.intercepts[j]) << " + " << Format(p.slopes[j]) << " s "
          << s.uncertainty.parameters[j].unit << "  [slope 95 %: " << Format(p.slope_intervals[j][0]) << ", "
          << Format(p.slope_intervals[j][1]) << "]\n";
    }
  }
  out << "\nparameters of the final law (SI; " << s.uncertainty.method << "):\n" << ParameterTableText(s.uncertainty);
  out << "\nresidual signatures (correlation with the residual, polynomial projected out):\n";
  out << "  effect               signature                                   before     after\n";
  for (std::size_t i = 0; i < s.residual_before.correlations.size(); ++i) {
    const auto& b = s.residual_before.correlations[i];
    char line[256];
    std::snprintf(line, sizeof line, "  %-20s %-42s %7s %9s\n", b.type.c_str(), b.signature.c_str(),
                  Format(b.correlation, "%.3f").c_str(),
                  Format(s.residual_after.correlations[i].correlation, "%.3f").c_str());
    out << line;
  }
  const auto& w = s.residual_after.whiteness;
  out << "\nwhiteness (Ljung-Box, " << w.lags << " lags, level " << Format(w.level) << "): before p = "
      << Format(s.residual_before.whiteness.p_value, "%.3g") << ", after p = " << Format(w.p_value, "%.3g") << " -> "
      << (w.white ? "white" : "NOT white") << "\n";
  if (s.structure_left_unexplained) {
    const auto& where = s.residual_after.where;
    out << "structure left unexplained:";
    if (std::isfinite(where.dominant_frequency_hz)) {
      out << " dominant frequency " << Format(where.dominant_frequency_hz, "%.4g") << " Hz ("
          << Format(100 * where.frequency_power_fraction, "%.0f") << " % of the residual power);";
    }
    out << " largest residual for input in [" << Format(where.input_low / input_unit.to_si) << ", "
        << Format(where.input_high / input_unit.to_si) << "] " << input_unit.symbol << " ("
        << Format(where.range_rms_ratio, "%.2f") << " x the overall RMS)\n";
    std::string still;
    for (const auto& r : s.refused) {
      if (r.step == s.final_law_step) still += (still.empty() ? "" : ", ") + r.type;
    }
    if (!still.empty()) out << "  refused, and still better against the final law: " << still << "\n";
  }
  if (identification.joint) out << JointLawSummaryText(*identification.joint, units.y.symbol);
  const IdentifySummary::ProcessorSeconds& p = s.processor;
  const auto share = [&](const char* what, double seconds) {
    return std::string(what) + " " + Format(seconds, "%.1f") + " s (" +
           Format(p.total > 0 ? 100 * seconds / p.total : 0.0, "%.0f") + " %)";
  };
  out << "processor time " << Format(p.total, "%.1f") << " s: " << share("candidates", p.candidates) << ", "
      << share("degree reselections", p.reselection) << ", " << share("eliminations", p.elimination) << ", "
      << share("baseline", p.baseline) << ", "
      << share("final law", p.total - p.baseline - p.candidates - p.reselection - p.elimination) << "\n";
  return out.str();
}

// BuildRecord's complaints about the data (a low-pass cutoff at or above
// half a segment's sampling frequency, a decimation that leaves too few
// samples) name the file and the option.
Record BuildRecordOrThrow(const RecordInput& input, const RecordOptions& options,
                               const std::string& file) {
  Record record;
  try {
    record = BuildRecord(input, options);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    const std::string field = what.find("trimming") != std::string::npos   ? "--trim-edges"
                              : what.find("low-pass") != std::string::npos ? "--lowpass-hz"
                                                                            : "--decimate";
    throw model::InputError(file, 0, field, what);
  }
  if (options.decimate > 1 && record.size() < 16) {
    throw model::InputError(file, 0, "--decimate",
                            "only " + std::to_string(record.size()) + " samples are left after decimation by " +
                                std::to_string(options.decimate));
  }
  return record;
}

bool IdentifySettings::ToOptions(bool has_time, double output_to_si, bool has_test_record,
                                 RecordOptions* record_options, IdentifyOptions* options, std::string* option,
                                 std::string* error) const {
  const auto fail = [&](const char* name, const std::string& why) {
    *option = name;
    *error = why;
    return false;
  };
  if (x_is_position && !has_time) return fail("--x-is-position", "needs a time column (--t)");
  *record_options = RecordOptions{};
  record_options->differentiator.window = sg_window;
  record_options->differentiator.order = sg_order;
  record_options->holdout_blocks = holdout_blocks;
  record_options->split = split;
  record_options->test_blocks = !has_test_record && split.empty();
  if (!split.empty() && split.size() != 3) return fail("--split", "needs three fractions FIT,SELECT,TEST");
  if (has_test_record && !split.empty() && split[2] > 0) {
    return fail("--split", "with --validate the test rows are that record's: give TEST = 0");
  }
  if (!(max_rate_error > 0 && max_rate_error < 1)) return fail("--max-rate-error", "must be in (0, 1)");
  record_options->gap_factor = gap_factor;
  record_options->smooth_output = smooth_y;
  record_options->lowpass_hz = lowpass_hz;
  record_options->lowpass_order = lowpass_order;
  record_options->decimate = decimate;
  record_options->central_differences = central_differences;
  record_options->trim_edges = trim_edges;
  if (!has_time) {
    if (lowpass_hz > 0) return fail("--lowpass-hz", "needs a time column (--t)");
    if (decimate > 1) return fail("--decimate", "needs a time column (--t)");
    if (trim_edges > 0) return fail("--trim-edges", "needs a time column (--t)");
  }
  if (std::string why; !record_options->IsValid(&why)) return fail("record options", why);

  *options = IdentifyOptions{};
  options->baseline.min_degree = min_degree;
  options->baseline.max_degree = max_degree;
  try {
    options->baseline.policy = ParseSelectionPolicy(select);
    options->joint.loss = ParseRobustLoss(loss);
  } catch (const std::invalid_argument& e) {
    return fail("options", e.what());
  }
  options->min_delta_bic = min_delta_bic;
  options->min_relative_improvement = min_improvement;
  options->max_effects = max_effects;
  options->threads = threads;
  options->screen_samples = screen_samples;
  options->allowed = effects;
  options->schedule_polynomial = schedule_polynomial;
  options->schedule_lag = schedule_lag;
  options->max_parameters = max_parameters;
  options->whiteness.lags = lb_lags;
  options->whiteness.level = lb_level;
  options->joint.loss_scale = loss_scale * output_to_si;
  if (std::string why; !options->IsValid(&why)) return fail("identify options", why);
  return true;
}

namespace {

// A warning when the differentiator used misses the rate at the dominant
// input frequency, saying what would do.
std::string DifferentiatorWarning(const DifferentiatorCheck& c, bool central, double max_rate_error) {
  const bool sg_ok = c.savitzky_golay_adequate, central_ok = c.central_adequate;
  if (!std::isfinite(c.dominant_hz) || (central ? central_ok : sg_ok)) return "";
  return "the rates may be wrong: at the dominant input frequency " + Format(c.dominant_hz, "%.4g") + " Hz (" +
         Format(c.samples_per_period, "%.3g") + " samples per period) the " +
         (central ? "central differences" : "Savitzky-Golay filter") + " misses the rate by " +
         Format(100 * (central ? c.central_error : c.savitzky_golay_error), "%.3g") + " % (adequate: <= " +
         Format(100 * max_rate_error, "%.3g") + " %)" +
         (!sg_ok && !central_ok ? "; no differentiator is adequate: sample faster or filter the input"
          : central             ? "; Savitzky-Golay would do (drop --central-differences)"
                                : "; central differences would do (--central-differences)");
}

}  // namespace

Identification RunIdentification(const RecordInput& input, const RecordUnits& units, const IdentifySettings& settings,
                                 const RecordOptions& given_record_options, const IdentifyOptions& options,
                                 const std::string& file, const TestRecordInput* test) {
  Identification result;
  result.units = units;
  result.input_unit = settings.x_is_position ? InputUnit{"m/s", 1.0} : InputUnit{units.x.symbol, units.x.to_si};
  const int distinct = CountDistinct(input.x, {}, kDistinctCountCap);
  if (distinct < options.baseline.min_degree + 2) {
    throw model::InputError(file, 0, units.x_name,
                            "only " + std::to_string(distinct) + " distinct values; degree " +
                                std::to_string(options.baseline.min_degree) + " needs more");
  }
  RecordOptions record_options = given_record_options;
  result.record = BuildRecordOrThrow(input, record_options, file);
  DifferentiatorChoice& differentiator = result.differentiator;
  differentiator.central_differences = record_options.central_differences;
  if (result.record.traits.has_time) {
    BandwidthOptions bandwidth;
    bandwidth.max_gain_error = settings.max_rate_error;
    differentiator.checked = true;
    differentiator.check = CheckDifferentiators(result.record, settings.x_is_position, record_options.differentiator,
                                                settings.decimate, bandwidth);
    const DifferentiatorCheck& c = differentiator.check;
    differentiator.automatic = settings.auto_differentiator;
    if (differentiator.automatic && !c.savitzky_golay_adequate && !record_options.central_differences &&
        (c.central_adequate || c.central_error < c.savitzky_golay_error)) {
      record_options.central_differences = true;
      differentiator.central_differences = true;
      result.record = BuildRecordOrThrow(input, record_options, file);
    }
    differentiator.warning =
        DifferentiatorWarning(c, differentiator.central_differences, settings.max_rate_error);
  }
  const Record& record = result.record;
  if (record.SelectRows().size() < 4 || record.FitRows().size() < 8 || (!test && record.TestRows().size() < 4)) {
    throw model::InputError(file, 0, units.x_name, "too few rows for the fit, select and test rows");
  }
  std::vector<std::string> aux_roles;
  if (!input.displacement.empty()) aux_roles.push_back("displacement");
  if (!input.schedule.empty()) aux_roles.push_back(input.schedule_input);
  for (const std::string& role : aux_roles) {
    if (const std::string why = UnreadAuxReason(role, record, settings, options); !why.empty()) {
      std::string label = "aux " + role;
      for (const auto& [named, as] : settings.aux_labels) label = named == role ? as : label;
      throw model::OptionValueError(file, 0, label, why);  // a usage error (exit 1), as the other --aux errors
    }
  }
  std::optional<Record> test_record;
  if (test) {
    RecordOptions test_options = record_options;
    test_options.split.clear();
    test_record = BuildRecordOrThrow(test->input, test_options, test->file);
    result.test_source = test->file.empty() ? "(test arrays)" : test->file;
  }
  JointLawOptions joint;
  if (!settings.joint.empty()) {
    joint.roles = settings.joint;
    joint.max_degree = settings.joint_max_degree;
    std::string why;
    if (!joint.IsValid(&why)) throw model::InputError(file, 0, "--joint", why);
    for (const std::string& role : joint.roles) {
      if (!RecordHasRegressor(record, role, &why)) throw model::InputError(file, 0, "--joint", why);
    }
  }
  try {
    result.summary = Identify(record, options, test_record ? &*test_record : nullptr);
    if (!settings.joint.empty()) {
      result.joint = IdentifyJointLaw(record, test_record ? &*test_record : nullptr, result.summary, joint, options);
    }
  } catch (...) {
    model::RethrowAsInputError(file, "");
  }
  if (!differentiator.warning.empty()) {
    result.summary.warnings.insert(result.summary.warnings.begin(), differentiator.warning);
  }
  std::array<double, 2> x_range{record.samples.front().x, record.samples.front().x};
  for (const auto& sample : record.samples) x_range = {std::min(x_range[0], sample.x), std::max(x_range[1], sample.x)};
  const auto [low, high] = std::minmax_element(record.y.begin(), record.y.end());
  for (std::string& warning : model::PlausibilityWarnings(settings.component, x_range, {*low, *high}, units.x_name,
                                                          result.input_unit.symbol, units.y_name, units.y.symbol)) {
    result.summary.warnings.push_back(std::move(warning));
  }
  return result;
}

std::string IdentifyResultLine(const Identification& identification) {
  const IdentifySummary& s = identification.summary;
  std::string effects;
  for (const auto& e : s.effects_added) effects += (effects.empty() ? "" : ", ") + e.type;
  return "result: " + (effects.empty() ? std::string("no effect added") : "added " + effects) + "; test RMSE " +
         Format(s.baseline.test.rmse) + " -> " + Format(s.final.test.rmse) + " " + identification.units.y.symbol +
         ", degree " + std::to_string(s.baseline_structure.degree) + " -> " + std::to_string(s.final_structure.degree);
}

ResidualTable ResidualColumns(const Identification& identification) {
  const Record& record = identification.record;
  const IdentifySummary& s = identification.summary;
  ResidualTable table;
  table.names = {"t", "x", "y", "baseline", "final", "residual_before", "residual_after", "role"};
  table.columns.assign(table.names.size(), std::vector<double>(static_cast<std::size_t>(record.size())));
  const double uy = record.output_to_si;
  for (int i = 0; i < record.size(); ++i) {
    const auto& smp = record.samples[i];
    const auto k = static_cast<std::size_t>(i);
    table.columns[0][k] = record.traits.has_time ? smp.t : i;
    table.columns[1][k] = smp.x / identification.input_unit.to_si;
    table.columns[2][k] = record.y[i] / uy;
    table.columns[3][k] = (record.y[i] - s.baseline_residual[i]) / uy;
    table.columns[4][k] = (record.y[i] - s.final_residual[i]) / uy;
    table.columns[5][k] = s.baseline_residual[i] / uy;
    table.columns[6][k] = s.final_residual[i] / uy;
    table.columns[7][k] = static_cast<double>(record.role[i]);
  }
  return table;
}

std::string ResidualCsv(const Identification& identification) {
  const ResidualTable table = ResidualColumns(identification);
  std::ostringstream csv;
  csv.precision(10);
  const Record& record = identification.record;
  const std::string x = " [" + identification.input_unit.symbol + "]";
  const std::string y = " [" + (identification.units.y.symbol.empty() ? "1" : identification.units.y.symbol) + "]";
  const std::vector<std::string> units = {record.traits.has_time ? " [s]" : " [1]", x, y, y, y, y, y, " [1]"};
  for (std::size_t c = 0; c < table.names.size(); ++c) {
    csv << (c ? "," : "") << (c == 0 && !record.traits.has_time ? "sample" : table.names[c]) << units[c];
  }
  csv << "\n";
  for (std::size_t k = 0; k < table.columns[0].size(); ++k) {
    for (std::size_t c = 0; c < table.columns.size(); ++c) csv << (c ? "," : "") << table.columns[c][k];
    csv << "\n";
  }
  return csv.str();
}

// ---- fit/uncertainty_report.h (here, beside the helpers the rest of the report uses)

void SetCoefficientIntervals(const std::vector<double>& stderr_si, const std::vector<std::array<double, 2>>& ci95_si,
                             double input_to_si, double output_to_si, model::FitStatistics* stats) {
  stats->stderr_raw.clear();
  stats->ci95.clear();
  for (std::size_t j = 0; j < stderr_si.size(); ++j) {
    const double to_file = std::pow(input_to_si, static_cast<double>(j)) / output_to_si;
    stats->stderr_raw.push_back(stderr_si[j] * to_file);
    stats->ci95.push_back({ci95_si[j][0] * to_file, ci95_si[j][1] * to_file});
  }
}

void SetCoefficientIntervals(const ParameterUncertainty& u, int degree, double input_to_si, double output_to_si,
                             model::FitStatistics* stats) {
  std::vector<double> stderr_si;
  std::vector<std::array<double, 2>> ci95_si;
  for (int j = 0; j <= degree; ++j) {
    stderr_si.push_back(u.parameters[static_cast<std::size_t>(j)].stderr_si);
    ci95_si.push_back(u.parameters[static_cast<std::size_t>(j)].interval);
  }
  SetCoefficientIntervals(stderr_si, ci95_si, input_to_si, output_to_si, stats);
}

json ParameterListJson(const ParameterUncertainty& u) {
  json list = json::array();
  for (const auto& p : u.parameters) {
    list.push_back({{"name", p.name},
                    {"value", Number(p.value)},
                    {"unit", p.unit},
                    {"stderr", Number(p.stderr_si)},
                    {"ci95", json::array({Number(p.interval[0]), Number(p.interval[1])})},
                    {"flags", p.flags}});
  }
  return list;
}

json CorrelationJson(const ParameterUncertainty& u) {
  json correlation = json::array();
  for (const auto& row : u.correlation) {
    json r = json::array();
    for (double v : row) r.push_back(Number(v));
    correlation.push_back(r);
  }
  return correlation;
}

json UncertaintyMethodJson(const ParameterUncertainty& u, const std::string& rows) {
  return {{"method", u.method},
          {"rows", rows},
          {"newey_west_lags", u.bandwidth},
          {"residual_lag1_autocorrelation", Number(u.residual_rho)},
          {"variance_ratio", Number(u.variance_ratio)},
          {"flags",
           {{"at_bound", "at a bound of its box: held there, one-sided interval [bound, bound + t_0.95 s]"},
            {"unidentifiable", "in a direction the data do not determine: no standard error"},
            {"rel_stderr_gt_1", "standard error larger than |value|: not distinguished from zero"},
            {"corr>0.99:NAME", "|correlation| with NAME above 0.99"},
            {"degree_at_maximum", "the polynomial degree is the largest tried"}}}};
}

std::string ParameterTableText(const ParameterUncertainty& u) {
  std::string out;
  for (const auto& p : u.parameters) {
    char line[512];
    std::string flags;
    for (const auto& f : p.flags) flags += (flags.empty() ? "" : ", ") + f;
    std::snprintf(line, sizeof line, "  %-34s %13s %-12s  stderr %10s  95 %%: [%s, %s]%s%s\n", p.name.c_str(),
                  Format(p.value).c_str(), p.unit.c_str(), Format(p.stderr_si, "%.3g").c_str(),
                  Format(p.interval[0]).c_str(), Format(p.interval[1]).c_str(), flags.empty() ? "" : "  ",
                  flags.c_str());
    out += line;
  }
  return out;
}

}  // namespace qcar::fit
