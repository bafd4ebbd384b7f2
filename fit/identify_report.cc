#include "fit/identify_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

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

// The EMPS benchmark's figure: 100 ||y - F|| / ||y||.
double RelativeErrorPct(const std::vector<double>& residual, const std::vector<double>& y) {
  double e = 0, n = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    e += residual[i] * residual[i];
    n += y[i] * y[i];
  }
  return n > 0 ? 100 * std::sqrt(e / n) : std::nan("");
}

// A law's errors on a record (output units).
json RecordScoreJson(const ModelStructure& law, const std::vector<double>& parameters,
                     const Record& record) {
  const std::vector<double> predicted = PredictAll(law, parameters, record.samples);
  std::vector<double> residual(predicted.size());
  double sse = 0, mean = 0, sst = 0;
  for (std::size_t i = 0; i < residual.size(); ++i) {
    residual[i] = record.y[i] - predicted[i];
    sse += residual[i] * residual[i];
    mean += record.y[i];
  }
  mean /= static_cast<double>(record.y.size());
  for (double v : record.y) sst += (v - mean) * (v - mean);
  const double u = record.output_to_si;
  return {{"n", record.size()},
          {"rms_error", Number(std::sqrt(sse / static_cast<double>(record.y.size())) / u)},
          {"r2", Number(sst > 0 ? 1 - sse / sst : std::nan(""))},
          {"relative_error_pct", Number(RelativeErrorPct(residual, record.y))}};
}

json ScoreJson(const ModelScore& s, int degree) {
  return {{"degree", degree},
          {"n", s.n},
          {"parameters", s.parameters},
          {"rmse", Number(s.rmse)},
          {"r2", Number(s.r2)},
          {"error_pct", Number(s.error_pct)},
          {"bic", Number(s.bic)},
          {"holdout_rmse", Number(s.holdout_rmse)},
          {"training_bic", Number(s.training_bic)},
          {"sse", Number(s.sse)}};
}

json Extend(json object, const std::string& key, json value) {
  object[key] = std::move(value);
  return object;
}

json WhitenessJson(const WhitenessTest& w) {
  return {{"test", "Ljung-Box"}, {"q", Number(w.q)},          {"lags", w.lags},
          {"p_value", Number(w.p_value)}, {"level", w.level}, {"white", w.white}};
}

}  // namespace

json IdentifyReportJson(const Identification& identification, const IdentifySettings& args,
                        const IdentifySource& source, const json& validation) {
  const Record& record = identification.record;
  const IdentifySummary& s = identification.summary;
  const RecordUnits& units = identification.units;
  const InputUnit& input_unit = identification.input_unit;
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
                       {"holdout_rmse_after", Number(e.holdout_rmse_after)},
                       {"delta_bic", Number(e.delta_bic)},
                       {"generalizes", e.generalizes.empty() ? json(nullptr) : json(e.generalizes)}});
  }
  json steps = json::array();
  for (const auto& trials : s.steps) {
    json list = json::array();
    for (const auto& t : trials) {
      json entry = {{"type", t.type}, {"applicable", t.applicable}};
      if (!t.applicable) {
        entry["why_not"] = t.why_not;
      } else {
        entry["holdout_rmse"] = Number(t.holdout_rmse);
        entry["delta_bic"] = Number(t.delta_bic);
        entry["qualifies"] = t.qualifies;
        entry["added"] = t.added;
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
                   {"statement", s.structure_left_unexplained ? s.unexplained_text : "the residual is white"},
                   {"before", {{"white", s.residual_before.whiteness.white},
                               {"whiteness", WhitenessJson(s.residual_before.whiteness)},
                               {"rms", Number(s.residual_before.rms / record.output_to_si)},
                               {"where", where(s.residual_before)}}},
                   {"correlations", correlations}};
  json degree_changes = json::array();
  for (const auto& c : s.degree_changes) degree_changes.push_back({{"after", c.after}, {"from", c.from}, {"to", c.to}});
  const int holdout_rows = static_cast<int>(record.HoldoutRows().size());
  return {{"schema", "qcar.identify_report"},
          {"version", 1},
          {"units",
           {{"errors", "rmse, holdout_rmse, rms, sse: in the output column's unit (" + y_unit +
                           "; sse in its square); bic dimensionless, from SSE in that unit"},
            {"effects", "parameters, intervals and settings in SI, in the units listed with each"},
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
                 : json{{"method", args.central_differences ? "central differences" : "Savitzky-Golay"},
                        {"window", args.central_differences ? json(nullptr) : json(args.sg_window)},
                        {"order", args.central_differences ? json(nullptr) : json(args.sg_order)},
                        {"trim_edges", args.trim_edges},
                        {"output_smoothed", args.smooth_y},
                        {"lowpass_hz", args.lowpass_hz > 0 ? json(args.lowpass_hz) : json(nullptr)},
                        {"lowpass", args.lowpass_hz > 0
                                        ? json("zero-phase Butterworth order " + std::to_string(args.lowpass_order) +
                                               " on x (before differentiation) and y")
                                        : json(nullptr)},
                        {"decimate", args.decimate},
                        {"decimation_filter",
                         args.decimate > 1 ? json("zero-phase Butterworth order 8 at 0.8 x the new Nyquist "
                                                  "frequency, on y, the input, its rate and the displacement")
                                           : json(nullptr)}}}}},
          {"validation",
           {{"method", "contiguous held-out blocks: block (s + 2) mod K of K in each segment s"},
            {"blocks", args.holdout_blocks},
            {"training_rows", record.size() - holdout_rows},
            {"holdout_rows", holdout_rows},
            {"acceptance", "delta BIC (training) > " + Format(args.min_delta_bic) +
                               " and a lower held-out RMSE; the largest held-out improvement is added"}}},
          {"baseline", Extend(ScoreJson(s.baseline, s.baseline_structure.degree), "relative_error_pct",
                              Number(RelativeErrorPct(s.baseline_residual, record.y)))},
          {"final", Extend(ScoreJson(s.final, s.final_structure.degree), "relative_error_pct",
                           Number(RelativeErrorPct(s.final_residual, record.y)))},
          {"validation_record", validation},
          {"effects_added", effects},
          {"degree_changes", degree_changes},
          {"steps", steps},
          {"residual", residual},
          {"warnings", s.warnings},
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
  const std::vector<double> scaled_si(s.final_parameters.begin(), s.final_parameters.begin() + law.degree + 1);
  const double y_to_si = record.output_to_si;
  m.degree = law.degree;
  m.scaling = {law.scaling.center / input_unit.to_si, law.scaling.scale / input_unit.to_si};
  for (double c : scaled_si) m.scaled_coefficients.push_back(c / y_to_si);
  m.coefficients = model::ScaledToRaw(m.scaled_coefficients, m.scaling);
  m.coefficients_si = model::ScaledToRaw(scaled_si, law.scaling);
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
  for (const auto& fitted : s.degree_selection.fits) {
    const auto& st = fitted.stats;
    m.degrees.push_back({fitted.degree, st.r2, st.adj_r2, st.rmse / y_to_si, st.error_pct, st.aic, st.bic,
                         st.cv_rmse / y_to_si});
  }
  m.selection = "identify: baseline degree by " + args.select + ", effects by held-out RMSE and delta BIC > " +
                Format(args.min_delta_bic);
  m.warnings = s.warnings;
  for (std::size_t e = 0; e < law.effects.size(); ++e) {
    const auto& added = s.effects_added[e];
    model::EffectTerm term;
    term.type = added.type;
    term.parameter_names = added.names;
    term.parameters = added.values;
    term.parameter_units = added.units;
    term.intervals = added.intervals;
    for (const auto& setting : added.settings) {
      term.setting_names.push_back(setting.name);
      term.settings.push_back(setting.value);
      term.setting_units.push_back(setting.unit);
    }
    m.effects.push_back(term);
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
                          {"central_differences", args.central_differences},
                          {"trim_edges", args.trim_edges},
                          {"holdout_blocks", args.holdout_blocks},
                          {"min_delta_bic", args.min_delta_bic},
                          {"loss", args.loss},
                          {"select", args.select},
                          {"csv", source.csv_format},
                          {"assume_si", source.assume_si}};
  m.provenance.version = kVersion;
  return m;
}

std::string IdentifySummaryText(const Identification& identification) {
  const IdentifySummary& s = identification.summary;
  const RecordUnits& units = identification.units;
  const InputUnit& input_unit = identification.input_unit;
  std::ostringstream out;
  const std::string u = units.y.symbol;
  out << "  step  effect               applicable  holdout RMSE      dBIC  result\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      char line[256];
      if (!t.applicable) {
        std::snprintf(line, sizeof line, "  %4zu  %-20s  no (%s)\n", step + 1, t.type.c_str(), t.why_not.c_str());
      } else {
        std::snprintf(line, sizeof line, "  %4zu  %-20s  yes  %14s %9s  %s\n", step + 1, t.type.c_str(),
                      Format(t.holdout_rmse).c_str(), Format(t.delta_bic, "%.1f").c_str(),
                      t.added ? "ADDED" : (t.qualifies ? "qualifies" : "-"));
      }
      out << line;
    }
  }
  out << "\n              degree        RMSE          R2   error %           BIC  holdout RMSE  [" << u << "]\n";
  const auto row = [&](const char* name, const ModelScore& m, int degree) {
    char line[256];
    std::snprintf(line, sizeof line, "  %-10s  %6d %11s %11s %9s %13s %13s\n", name, degree, Format(m.rmse).c_str(),
                  Format(m.r2, "%.6f").c_str(), Format(m.error_pct, "%.4f").c_str(), Format(m.bic, "%.2f").c_str(),
                  Format(m.holdout_rmse).c_str());
    out << line;
  };
  row("baseline", s.baseline, s.baseline_structure.degree);
  row("final", s.final, s.final_structure.degree);
  out << "\neffects added:";
  if (s.effects_added.empty()) out << " none";
  out << "\n";
  for (const auto& e : s.effects_added) {
    out << "  " << e.type << (e.generalizes.empty() ? "" : " (generalizing " + e.generalizes + ")")
        << " (holdout RMSE after " << Format(e.holdout_rmse_after) << " " << u << ")\n";
    for (std::size_t j = 0; j < e.names.size(); ++j) {
      out << "      " << e.names[j] << " = " << Format(e.values[j], "%.6g") << " " << e.units[j] << "  [95 %: "
          << Format(e.intervals[j][0]) << ", " << Format(e.intervals[j][1]) << "]\n";
    }
  }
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
  }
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

bool IdentifySettings::ToOptions(bool has_time, double output_to_si, RecordOptions* record_options,
                                 IdentifyOptions* options, std::string* option, std::string* error) const {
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
  options->max_effects = max_effects;
  options->allowed = effects;
  options->whiteness.lags = lb_lags;
  options->whiteness.level = lb_level;
  options->joint.loss_scale = loss_scale * output_to_si;
  if (std::string why; !options->IsValid(&why)) return fail("identify options", why);
  return true;
}

Identification RunIdentification(const RecordInput& input, const RecordUnits& units, const IdentifySettings& settings,
                                 const RecordOptions& record_options, const IdentifyOptions& options,
                                 const std::string& file) {
  Identification result;
  result.units = units;
  result.input_unit = settings.x_is_position ? InputUnit{"m/s", 1.0} : InputUnit{units.x.symbol, units.x.to_si};
  const int distinct = CountDistinct(input.x, {}, kDistinctCountCap);
  if (distinct < options.baseline.min_degree + 2) {
    throw model::InputError(file, 0, units.x_name,
                            "only " + std::to_string(distinct) + " distinct values; degree " +
                                std::to_string(options.baseline.min_degree) + " needs more");
  }
  result.record = BuildRecordOrThrow(input, record_options, file);
  if (result.record.HoldoutRows().size() < 4 || result.record.TrainingRows().size() < 8) {
    throw model::InputError(file, 0, units.x_name, "too few rows for held-out validation");
  }
  try {
    result.summary = Identify(result.record, options);
  } catch (...) {
    model::RethrowAsInputError(file, "");
  }
  const Record& record = result.record;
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
  return "result: " + (effects.empty() ? std::string("no effect added") : "added " + effects) + "; holdout RMSE " +
         Format(s.baseline.holdout_rmse) + " -> " + Format(s.final.holdout_rmse) + " " + identification.units.y.symbol +
         ", degree " + std::to_string(s.baseline_structure.degree) + " -> " + std::to_string(s.final_structure.degree);
}

json ValidationJson(const std::string& file, const IdentifySummary& summary, const Record& other) {
  return {{"file", file},
          {"baseline", RecordScoreJson(summary.baseline_structure, summary.baseline_parameters, other)},
          {"final", RecordScoreJson(summary.final_structure, summary.final_parameters, other)}};
}

ResidualTable ResidualColumns(const Identification& identification) {
  const Record& record = identification.record;
  const IdentifySummary& s = identification.summary;
  ResidualTable table;
  table.names = {"t", "x", "y", "baseline", "final", "residual_before", "residual_after", "holdout"};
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
    table.columns[7][k] = record.holdout[i];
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

}  // namespace qcar::fit
