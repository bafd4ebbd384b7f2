// `qcar identify`: find the effects a polynomial force law lacks, add them,
// and report the error before and after on held-out data (fit/identify.h).
// Writes a terminal table, a JSON report, optionally the final model file
// (schema version 2, with `effects`) and a plot of the residuals.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "fit/bandwidth.h"
#include "fit/identify.h"
#include "fit/plausibility.h"
#include "fit/record.h"
#include "fit/record_io.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/table.h"
#include "model/units.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

using nlohmann::json;

struct IdentifyArguments {
  std::string data;
  std::string x_column, y_column, t_column;
  std::vector<std::string> aux_columns;
  std::string x_unit, y_unit, t_unit;
  std::vector<std::string> aux_units;
  std::string component = "generic";
  bool x_is_position = false;
  bool smooth_y = false;
  double lowpass_hz = 0;
  int lowpass_order = 4;
  int decimate = 1;
  bool central_differences = false;
  bool differentiator_given = false;  // --central-differences, --sg-window or --sg-order on the command line
  double max_rate_error = 0.1;
  int trim_edges = 0;
  std::string report_out, model_out, plot_out, residual_out, validate;
  int sg_window = 11, sg_order = 3;
  int holdout_blocks = 5;
  std::vector<double> split;  // FIT,SELECT,TEST fractions; empty: blocks
  double gap_factor = 1.5;
  double min_delta_bic = 10;
  double min_improvement = 0.01;
  int max_effects = 6;
  std::vector<std::string> effects;
  std::string loss = "squared";
  double loss_scale = 0;
  int min_degree = 1, max_degree = 10;
  std::string select = "bic";
  int lb_lags = 20;
  double lb_level = 0.01;
  bool force = false;
  bool quiet = false;
  model::CsvOptions csv;
};

// What the report and the model file say about the data file read.
struct DataFile {
  std::string sha256;
  model::CsvFormat format;  // the CSV dialect it was read with
};

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The result of the differentiator's bandwidth check (fit/bandwidth.h).
struct DifferentiatorChoice {
  fit::DifferentiatorCheck check;
  bool automatic = false;
  std::string warning;  // empty: adequate
};

json BandwidthJson(const DifferentiatorChoice& d, double tolerance) {
  return {{"dominant_input_hz", Number(d.check.dominant_hz)},
          {"samples_per_period", Number(d.check.samples_per_period)},
          {"savitzky_golay_gain_error", Number(d.check.savitzky_golay_error)},
          {"central_differences_gain_error", Number(d.check.central_error)},
          {"max_gain_error", tolerance},
          {"chosen", d.automatic ? "automatically (fit/bandwidth.h)" : "by the user"},
          {"warning", d.warning.empty() ? json(nullptr) : json(d.warning)}};
}

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// The model input's unit as reported: the x column's, or for a position
// column its derivative (SI m/s, since not every length unit has one).
struct InputUnit {
  std::string symbol;
  double to_si;
};

InputUnit ModelInputUnit(const IdentifyArguments& args, const fit::RecordUnits& units) {
  if (args.x_is_position) return {"m/s", 1.0};
  return {units.x.symbol, units.x.to_si};
}

json RowScoreJson(const fit::RowScore& s) {
  return {{"n", s.n},
          {"rmse", Number(s.rmse)},
          {"r2", Number(s.r2)},
          {"error_pct", Number(s.error_pct)},
          {"relative_error_pct", Number(s.relative_error_pct)}};
}

// The `fit`, `select` or `test` object: the final law's score with the
// baseline's beside it, and what the rows are.
json ProtocolScoreJson(const fit::RowScore& final_score, const fit::RowScore& baseline_score,
                       const std::string& rows, bool chose_the_model) {
  json object = RowScoreJson(final_score);
  object["rows"] = rows;
  object["chose_the_model"] = chose_the_model;
  object["baseline"] = RowScoreJson(baseline_score);
  return object;
}

json ScoreJson(const fit::ModelScore& s, int degree) {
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

json WhitenessJson(const fit::WhitenessTest& w) {
  return {{"test", "Ljung-Box"}, {"q", Number(w.q)},          {"lags", w.lags},
          {"p_value", Number(w.p_value)}, {"level", w.level}, {"white", w.white}};
}

json ReportJson(const IdentifyArguments& args, const fit::Record& record, const fit::IdentifySummary& s,
                const fit::RecordUnits& units, const InputUnit& input_unit, const DataFile& data,
                const std::string& test_source, const DifferentiatorChoice& differentiator) {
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
                       {"delta_bic", Number(e.delta_bic)}});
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
        if (!t.implausible.empty()) entry["implausible"] = t.implausible;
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
  const auto where = [&](const fit::ResidualDiagnostics& d) {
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
  json parameter_list = json::array(), correlation = json::array();
  for (const auto& p : s.uncertainty.parameters) {
    parameter_list.push_back({{"name", p.name},
                              {"value", Number(p.value)},
                              {"unit", p.unit},
                              {"stderr", Number(p.stderr_si)},
                              {"ci95", json::array({Number(p.interval[0]), Number(p.interval[1])})},
                              {"flags", p.flags}});
  }
  for (const auto& row : s.uncertainty.correlation) {
    json r = json::array();
    for (double v : row) r.push_back(Number(v));
    correlation.push_back(r);
  }
  json removals = json::array(), refused = json::array(), pareto = json::array();
  for (const auto& r : s.removals) {
    removals.push_back({{"after", r.after},
                        {"removed", r.removed},
                        {"select_rmse_with", Number(r.select_rmse_with)},
                        {"select_rmse_without", Number(r.select_rmse_without)}});
  }
  for (const auto& r : s.refused) {
    refused.push_back({{"step", r.step},
                       {"type", r.type},
                       {"needed", r.needed},
                       {"select_rmse", Number(r.select_rmse)},
                       {"delta_bic", Number(r.delta_bic)}});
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
  return {{"schema", "qcar.identify_report"},
          {"version", 1},
          {"units",
           {{"errors", "rmse, select_rmse, rms, sse: in the output column's unit (" + y_unit +
                           "; sse in its square); bic dimensionless, from SSE in that unit"},
            {"effects", "parameters, intervals and settings in SI, in the units listed with each"},
            {"parameters", "value, stderr and ci95 in SI, in the unit listed with each; c0..cd the raw "
                           "polynomial coefficients in the SI input"},
            {"input_range", input_unit.symbol},
            {"frequency", "Hz"}}},
          {"input",
           {{"file", args.data},
            {"sha256", data.sha256},
            {"csv", CsvFormatJson(data.format)},
            {"x", units.x_name},
            {"y", units.y_name},
            {"t", args.t_column.empty() ? json(nullptr) : json(args.t_column)},
            {"aux", args.aux_columns},
            {"x_unit", units.x.symbol},
            {"y_unit", units.y.symbol},
            {"model_input_unit", input_unit.symbol},
            {"x_is_position", args.x_is_position},
            {"component", args.component},
            {"n", record.size()},
            {"segments", static_cast<int>(record.segment_starts.size())},
            {"differentiator",
             args.t_column.empty()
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
                        {"bandwidth", BandwidthJson(differentiator, args.max_rate_error)},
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
            {"chosen_by", "select"},
            {"statement", "parameters are fitted on the fit rows; the baseline degree, each effect and each degree "
                          "change were chosen by the error on the select rows (optimistic); the final law is "
                          "refitted on the fit and select rows and scored once on the test rows, which no "
                          "choice saw"},
            {"acceptance", "delta BIC (fit rows) > " + Format(args.min_delta_bic) + ", the select RMSE lower by " +
                               Format(100 * args.min_improvement) +
                               " % or more and physically plausible values; the largest select improvement is "
                               "added; after each addition an earlier effect this rule would no longer accept "
                               "is removed (backward elimination)"}}},
          {"fit", ProtocolScoreJson(s.final.fit, s.baseline.fit, "fit and select rows (the final refit)", false)},
          {"select", ProtocolScoreJson(s.final.select, s.baseline.select,
                                       "select rows, the law fitted on the fit rows", true)},
          {"test", ProtocolScoreJson(s.final.test, s.baseline.test,
                                     test_source.empty() ? "test rows" : "all rows of " + test_source, false)},
          {"baseline", ScoreJson(s.baseline, s.baseline_structure.degree)},
          {"final", ScoreJson(s.final, s.final_structure.degree)},
          {"parameters", parameter_list},
          {"correlation", correlation},
          {"uncertainty",
           {{"method", s.uncertainty.method},
            {"rows", "fit and select rows (the final refit)"},
            {"newey_west_lags", s.uncertainty.bandwidth},
            {"residual_lag1_autocorrelation", Number(s.uncertainty.residual_rho)},
            {"variance_ratio", Number(s.uncertainty.variance_ratio)},
            {"flags",
             {{"at_bound", "at a bound of its box: held there, one-sided interval [bound, bound + t_0.95 s]"},
              {"unidentifiable", "in a direction the data do not determine: no standard error"},
              {"rel_stderr_gt_1", "standard error larger than |value|: not distinguished from zero"},
              {"corr>0.99:NAME", "|correlation| with NAME above 0.99"},
              {"degree_at_maximum", "the polynomial degree is the largest tried"}}}}},
          {"effects_added", effects},
          {"degree_changes", degree_changes},
          {"removals", removals},
          {"refused", refused},
          {"plausibility_rules", fit::PlausibilityRules(record.traits.component)},
          {"pareto", pareto},
          {"steps", steps},
          {"residual", residual},
          {"warnings", s.warnings},
          {"qcar_version", kVersion}};
}

model::ComponentModel BuildModel(const IdentifyArguments& args, const fit::Record& record,
                                 const fit::IdentifySummary& s, const fit::RecordUnits& units,
                                 const InputUnit& input_unit, const DataFile& data) {
  model::ComponentModel m;
  m.component = model::ParseComponentKind(args.component, "--component");
  m.input = {args.x_is_position ? units.x_name + " rate" : units.x_name, input_unit.symbol,
             args.x_is_position ? "the derivative of the position column, as measured" : "as measured"};
  if (m.component == model::ComponentKind::kDamper) m.input.convention = "extension (rebound) positive";
  if (m.component == model::ComponentKind::kSpring || m.component == model::ComponentKind::kTire) {
    m.input.convention = "compression positive";
  }
  m.output = {units.y_name, units.y.symbol,
              m.component == model::ComponentKind::kGeneric ? "as measured" : "force resisting the input positive"};
  const fit::ModelStructure& law = s.final_structure;
  const std::vector<double> scaled_si(s.final_parameters.begin(), s.final_parameters.begin() + law.degree + 1);
  const double y_to_si = record.output_to_si;
  m.degree = law.degree;
  m.scaling = {law.scaling.center / input_unit.to_si, law.scaling.scale / input_unit.to_si};
  for (double c : scaled_si) m.scaled_coefficients.push_back(c / y_to_si);
  m.coefficients = model::ScaledToRaw(m.scaled_coefficients, m.scaling);
  m.coefficients_si = model::ScaledToRaw(scaled_si, law.scaling);
  m.domain_si = {record.traits.x_min, record.traits.x_max};
  m.domain = {record.traits.x_min / input_unit.to_si, record.traits.x_max / input_unit.to_si};
  const fit::ModelScore& f = s.final;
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
  m.provenance.file = args.data;
  m.provenance.sha256 = data.sha256;
  m.provenance.columns = {{"x", units.x_name}, {"y", units.y_name},
                          {"t", args.t_column.empty() ? json(nullptr) : json(args.t_column)},
                          {"aux", args.aux_columns}, {"x_unit", units.x.symbol}, {"y_unit", units.y.symbol}};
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
                          {"split", args.split},
                          {"min_delta_bic", args.min_delta_bic},
                          {"min_improvement", args.min_improvement},
                          {"loss", args.loss},
                          {"select", args.select},
                          {"csv", CsvFormatJson(data.format)}};
  m.provenance.version = kVersion;
  return m;
}

void PrintSummary(const fit::IdentifySummary& s, const fit::Record& record, const fit::RecordUnits& units,
                  const InputUnit& input_unit, const std::string& test_source, std::ostream& out) {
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
                      t.added ? "ADDED" : (t.qualifies ? "qualifies" : (t.implausible.empty() ? "-" : "implausible")));
      }
      out << line;
    }
  }
  out << "\n              degree  params   fit RMSE  select RMSE    test RMSE   test R2  test rel. %  [" << u
      << "]\n";
  const auto row = [&](const char* name, const fit::ModelScore& m, int degree) {
    char line[256];
    std::snprintf(line, sizeof line, "  %-10s  %6d %7d %10s %12s %12s %9s %12s\n", name, degree, m.parameters,
                  Format(m.fit.rmse).c_str(), Format(m.select.rmse).c_str(), Format(m.test.rmse).c_str(),
                  Format(m.test.r2, "%.4f").c_str(), Format(m.test.relative_error_pct, "%.4g").c_str());
    out << line;
  };
  row("baseline", s.baseline, s.baseline_structure.degree);
  row("final", s.final, s.final_structure.degree);
  out << "  chosen by the select RMSE (optimistic: it made the choices); fit: the final refit on the fit and\n"
         "  select rows; test: "
      << test_source << ", never seen by a choice\n";
  for (const auto& r : s.removals) {
    out << "  removed " << r.removed << " after adding " << r.after << " (select RMSE "
        << Format(r.select_rmse_with) << " with, " << Format(r.select_rmse_without)
        << " " << u << " without)\n";
  }
  for (const auto& r : s.refused) {
    out << "  refused " << r.type << " (step " << r.step << "): " << r.needed << "\n";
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
    out << "  " << e.type << " (select RMSE after " << Format(e.select_rmse_after) << " " << u << ")\n";
    for (std::size_t j = 0; j < e.names.size(); ++j) {
      out << "      " << e.names[j] << " = " << Format(e.values[j], "%.6g") << " " << e.units[j] << "  [95 %: "
          << Format(e.intervals[j][0]) << ", " << Format(e.intervals[j][1]) << "]\n";
    }
  }
  out << "\nparameters of the final law (SI; " << s.uncertainty.method << "):\n";
  for (const auto& p : s.uncertainty.parameters) {
    char line[512];
    std::string flags;
    for (const auto& f : p.flags) flags += (flags.empty() ? "" : ", ") + f;
    std::snprintf(line, sizeof line, "  %-34s %13s %-12s  stderr %10s  95 %%: [%s, %s]%s%s\n", p.name.c_str(),
                  Format(p.value).c_str(), p.unit.c_str(), Format(p.stderr_si, "%.3g").c_str(),
                  Format(p.interval[0]).c_str(), Format(p.interval[1]).c_str(), flags.empty() ? "" : "  ",
                  flags.c_str());
    out << line;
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
  (void)record;
}

void Plot(const IdentifyArguments& args, const fit::Record& record, const fit::IdentifySummary& s,
          const fit::RecordUnits& units, const InputUnit& input_unit) {
  const std::string dir = MakeTemporaryDirectory();
  {
    std::ofstream data(dir + "/residual.csv");
    data.precision(10);
    data << "t,x,y,baseline,final,residual_before,residual_after,role\n";
    const double uy = record.output_to_si;
    for (int i = 0; i < record.size(); ++i) {
      const auto& smp = record.samples[i];
      data << (record.traits.has_time ? smp.t : i) << "," << smp.x / input_unit.to_si << "," << record.y[i] / uy << ","
           << (record.y[i] - s.baseline_residual[i]) / uy << "," << (record.y[i] - s.final_residual[i]) / uy << ","
           << s.baseline_residual[i] / uy << "," << s.final_residual[i] / uy << ","
           << static_cast<int>(record.role[i]) << "\n";
    }
  }
  // The title names the data file without its directories and the effects
  // in words ("coulomb friction").
  std::string effects;
  for (const auto& e : s.effects_added) {
    std::string words = e.type;
    std::replace(words.begin(), words.end(), '_', ' ');
    effects += (effects.empty() ? "" : ", ") + words;
  }
  const std::string title = std::filesystem::path(args.data).filename().string() + ": " +
                            (effects.empty() ? std::string("no effect added") : effects) + "; test RMSE " +
                            Format(s.baseline.test.rmse, "%.4g") + " → " + Format(s.final.test.rmse, "%.4g") +
                            " " + units.y.symbol;
  std::vector<std::string> plot_args = {"--data=" + dir + "/residual.csv",
                                        "--x-name=" + units.x_name + (args.x_is_position ? " rate" : ""),
                                        "--x-unit=" + input_unit.symbol, "--y-name=" + units.y_name,
                                        "--y-unit=" + units.y.symbol, "--title=" + title};
  if (record.traits.has_time) plot_args.push_back("--time");
  try {
    DrawFigure("plot_identify.py", args.plot_out, plot_args, {args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

// BuildRecord's complaints about the data (a low-pass cutoff at or above
// half a segment's sampling frequency, a decimation that leaves too few
// samples) name the file and the option.
fit::Record BuildRecordOrThrow(const fit::RecordInput& input, const fit::RecordOptions& options,
                               const std::string& file) {
  fit::Record record;
  try {
    record = fit::BuildRecord(input, options);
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

int RunIdentify(const IdentifyArguments& given) {
  IdentifyArguments args = given;  // the differentiator may be chosen below
  // Ceres logs a stopped trust-region search at ERROR level; the report
  // carries the fit's outcome, so the terminal stays clean.
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 3);
  fit::RecordColumns columns;
  columns.x = args.x_column;
  columns.y = args.y_column;
  columns.t = args.t_column;
  columns.aux = args.aux_columns;
  columns.x_unit = args.x_unit;
  columns.y_unit = args.y_unit;
  columns.t_unit = args.t_unit;
  columns.aux_units = args.aux_units;
  columns.component = model::ParseComponentKind(args.component, "--component");
  columns.x_is_position = args.x_is_position;
  if (args.x_is_position && args.t_column.empty()) {
    throw CLI::ValidationError("--x-is-position", "needs a time column (--t)");
  }

  fit::RecordOptions record_options;
  record_options.differentiator.window = args.sg_window;
  record_options.differentiator.order = args.sg_order;
  record_options.holdout_blocks = args.holdout_blocks;
  record_options.split = args.split;
  record_options.test_blocks = args.validate.empty() && args.split.empty();
  if (!args.split.empty() && !args.validate.empty() && args.split[2] > 0) {
    throw CLI::ValidationError("--split", "with --validate the test rows are that record's: give TEST = 0");
  }
  record_options.gap_factor = args.gap_factor;
  record_options.smooth_output = args.smooth_y;
  record_options.lowpass_hz = args.lowpass_hz;
  record_options.lowpass_order = args.lowpass_order;
  record_options.decimate = args.decimate;
  record_options.central_differences = args.central_differences;
  record_options.trim_edges = args.trim_edges;
  if (args.t_column.empty()) {
    if (args.lowpass_hz > 0) throw CLI::ValidationError("--lowpass-hz", "needs a time column (--t)");
    if (args.decimate > 1) throw CLI::ValidationError("--decimate", "needs a time column (--t)");
    if (args.trim_edges > 0) throw CLI::ValidationError("--trim-edges", "needs a time column (--t)");
  }
  if (std::string error; !record_options.IsValid(&error)) throw CLI::ValidationError("record options", error);

  fit::IdentifyOptions options;
  options.baseline.min_degree = args.min_degree;
  options.baseline.max_degree = args.max_degree;
  try {
    options.baseline.policy = fit::ParseSelectionPolicy(args.select);
    options.joint.loss = fit::ParseRobustLoss(args.loss);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("options", e.what());
  }
  options.min_delta_bic = args.min_delta_bic;
  options.min_relative_improvement = args.min_improvement;
  options.max_effects = args.max_effects;
  options.allowed = args.effects;
  options.whiteness.lags = args.lb_lags;
  options.whiteness.level = args.lb_level;

  // The table (the file's bytes) is dropped once the columns are read.
  DataFile data;
  fit::RecordInput input;
  fit::RecordUnits units;
  {
    const model::Table table = model::ReadTable(args.data, args.csv);
    data = {model::Sha256Hex(table.text()), table.format()};
    input = fit::ReadRecordInput(table, columns);
    units = fit::ReadRecordUnits(table, columns);
  }
  // The validation record is read now, so that no output can replace it
  // and a broken one stops us before the work.
  std::optional<model::Table> other_table;
  if (!args.validate.empty()) other_table = model::ReadTable(args.validate, args.csv);
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--report", args.report_out, ""},
                {"--model-out", args.model_out, ""},
                {"--plot", args.plot_out, ""},
                {"--residual-out", args.residual_out, ""}},
               args.force);
  const InputUnit input_unit = ModelInputUnit(args, units);
  options.joint.loss_scale = args.loss_scale * input.output_to_si;
  if (std::string error; !options.IsValid(&error)) throw CLI::ValidationError("identify options", error);

  const int distinct = fit::CountDistinct(input.x, {});
  if (distinct < options.baseline.min_degree + 2) {
    throw model::InputError(args.data, 0, units.x_name,
                            "only " + std::to_string(distinct) + " distinct values; degree " +
                                std::to_string(options.baseline.min_degree) + " needs more");
  }
  fit::Record record = BuildRecordOrThrow(input, record_options, args.data);
  DifferentiatorChoice differentiator;
  if (!args.t_column.empty()) {
    fit::BandwidthOptions bandwidth;
    bandwidth.max_gain_error = args.max_rate_error;
    differentiator.check = fit::CheckDifferentiators(record, args.x_is_position, record_options.differentiator,
                                                     args.decimate, bandwidth);
    const auto& c = differentiator.check;
    const bool sg_ok = c.savitzky_golay_adequate, central_ok = c.central_adequate;
    differentiator.automatic = !args.differentiator_given;
    if (differentiator.automatic && !sg_ok && (central_ok || c.central_error < c.savitzky_golay_error)) {
      args.central_differences = true;
      record_options.central_differences = true;
      record = BuildRecordOrThrow(input, record_options, args.data);
    }
    const bool chosen_ok = args.central_differences ? central_ok : sg_ok;
    if (std::isfinite(c.dominant_hz) && !chosen_ok) {
      differentiator.warning =
          "the rates may be wrong: at the dominant input frequency " + Format(c.dominant_hz, "%.4g") + " Hz (" +
          Format(c.samples_per_period, "%.3g") + " samples per period) the " +
          (args.central_differences ? "central differences" : "Savitzky-Golay filter") + " misses the rate by " +
          Format(100 * (args.central_differences ? c.central_error : c.savitzky_golay_error), "%.3g") +
          " % (adequate: <= " + Format(100 * args.max_rate_error, "%.3g") + " %)" +
          (!sg_ok && !central_ok ? "; no differentiator is adequate: sample faster or filter the input"
           : args.central_differences ? "; Savitzky-Golay would do (drop --central-differences)"
                                      : "; central differences would do (--central-differences)");
    }
  }
  if (record.SelectRows().size() < 4 || record.FitRows().size() < 8 ||
      (args.validate.empty() && record.TestRows().size() < 4)) {
    throw model::InputError(args.data, 0, units.x_name, "too few rows for the fit, select and test rows");
  }
  std::optional<fit::Record> test_record;
  if (!args.validate.empty()) {
    fit::RecordOptions test_options = record_options;
    test_options.split.clear();
    test_record = BuildRecordOrThrow(fit::ReadRecordInput(*other_table, columns), test_options, args.validate);
  }
  const std::string test_source = args.validate.empty() ? "the test rows" : "the record " + args.validate;
  fit::IdentifySummary summary = [&] {
    try {
      return fit::Identify(record, options, test_record ? &*test_record : nullptr);
    } catch (...) {
      model::RethrowAsInputError(args.data, "");
    }
  }();
  if (!differentiator.warning.empty()) summary.warnings.insert(summary.warnings.begin(), differentiator.warning);
  for (const auto& warning : summary.warnings) std::cerr << "qcar identify: warning: " << warning << "\n";

  if (!args.quiet) {
    std::cout << args.data << ": " << units.y_name << " [" << units.y.symbol << "] vs " << units.x_name
              << (args.x_is_position ? " rate" : "") << " [" << input_unit.symbol << "], " << record.size()
              << " points, " << record.segment_starts.size() << " segment(s), " << args.component << "\n"
              << "csv: " << data.format.Describe() << "\n\n";
    PrintSummary(summary, record, units, input_unit, test_source, std::cout);
  }
  if (!args.residual_out.empty()) {
    std::ostringstream csv;
    csv.precision(10);
    csv << "# qcar identify residuals of " << args.data << "; x in " << input_unit.symbol << ", the rest in "
        << units.y.symbol << "; t in s (sample index without time)\n";
    csv << "t,x,y,baseline,final,residual_before,residual_after,role\n";
    const double uy = record.output_to_si;
    for (int i = 0; i < record.size(); ++i) {
      const auto& smp = record.samples[i];
      csv << (record.traits.has_time ? smp.t : i) << "," << smp.x / input_unit.to_si << "," << record.y[i] / uy
          << "," << (record.y[i] - summary.baseline_residual[i]) / uy << ","
          << (record.y[i] - summary.final_residual[i]) / uy << "," << summary.baseline_residual[i] / uy << ","
          << summary.final_residual[i] / uy << "," << static_cast<int>(record.role[i]) << "\n";
    }
    model::WriteOutputFile(args.residual_out, csv.str(), {args.force, "--residual-out"});
  }
  model::WriteOutputFile(args.report_out,
                         ReportJson(args, record, summary, units, input_unit, data, args.validate, differentiator)
                                 .dump(2, ' ', false, json::error_handler_t::replace) +
                             "\n",
                         {args.force, "--report"});
  if (!args.quiet) std::cout << "\nwrote " << args.report_out << "\n";
  if (!args.model_out.empty()) {
    model::WriteComponentModel(args.model_out, BuildModel(args, record, summary, units, input_unit, data),
                               {args.force, "--model-out"});
    if (!args.quiet) std::cout << "wrote " << args.model_out << "\n";
  }
  if (!args.plot_out.empty()) {
    Plot(args, record, summary, units, input_unit);
    if (!args.quiet) std::cout << "wrote " << args.plot_out << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddIdentifyCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<IdentifyArguments>();
  CLI::App* cmd = app.add_subcommand(
      "identify", "Find the effects a polynomial law lacks, add them, report the error before and after");
  cmd->add_option("data", args->data, "CSV file (header optional; comma, semicolon or tab; quotes as RFC 4180)")->required();
  cmd->add_option("--x", args->x_column, "input column (deflection or velocity): name or 1-based index")->required();
  cmd->add_option("--y", args->y_column, "output column (force): name or 1-based index")->required();
  cmd->add_option("--t", args->t_column, "time column; rates are derived from it (Savitzky-Golay)");
  cmd->add_option("--aux", args->aux_columns, "auxiliary columns; the first is the displacement")->delimiter(',');
  cmd->add_option("--x-unit", args->x_unit, "unit of x (overrides a header unit; default SI)");
  cmd->add_option("--y-unit", args->y_unit, "unit of y (overrides a header unit; default SI)");
  cmd->add_option("--t-unit", args->t_unit, "unit of t (default s)");
  cmd->add_option("--aux-unit", args->aux_units, "units of the --aux columns, in order")->delimiter(',');
  cmd->add_option("--component", args->component, "spring, damper, tire or generic")
      ->check(CLI::IsMember({"spring", "damper", "tire", "generic"}));
  cmd->add_flag("--x-is-position", args->x_is_position,
                "x is a position: the input is its time derivative (a velocity), its rate the second");
  cmd->add_flag("--smooth-y", args->smooth_y,
                "smooth the output with the same Savitzky-Golay filter as the rates (needs --t)");
  cmd->add_option("--lowpass-hz", args->lowpass_hz,
                  "zero-phase Butterworth low-pass [Hz] on x before differentiation and on y (needs --t)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lowpass-order", args->lowpass_order, "order of the --lowpass-hz filter (default 4)")
      ->check(CLI::Range(1, 12));
  cmd->add_option("--decimate", args->decimate,
                  "keep every K-th sample after a zero-phase anti-alias low-pass applied in parallel to y and "
                  "to the input, its rate and the displacement (needs --t; default 1)")
      ->check(CLI::Range(1, 10000));
  cmd->add_flag("--central-differences", args->central_differences,
                "rates by central differences (twice for a second derivative) instead of Savitzky-Golay");
  cmd->add_option("--trim-edges", args->trim_edges,
                  "drop N samples at both ends of every segment after filtering and differentiation (needs --t)")
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--report", args->report_out, "write the JSON report (- for stdout)")->required();
  cmd->add_option("--model-out", args->model_out, "write the final model file (qcar.component_model v2; - for stdout)");
  cmd->add_option("--plot", args->plot_out, "draw the residual before and after (PNG, or PDF/SVG by extension; - for stdout)");
  cmd->add_option("--residual-out", args->residual_out,
                  "write t, x, y, both laws and both residuals to a CSV (- for stdout)");
  AddForceFlag(*cmd, args->force);
  cmd->add_option("--validate", args->validate,
                  "a test record (same columns and units): the test rows are its, the data file only fits and "
                  "selects");
  cmd->add_option("--split", args->split,
                  "FIT,SELECT,TEST fractions of a time-ordered split of the record (e.g. 0.7,0.15,0.15) instead "
                  "of blocks")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--sg-window", args->sg_window, "Savitzky-Golay window, samples (odd; default 11)")
      ->check(CLI::Range(3, 100001));
  cmd->add_option("--sg-order", args->sg_order, "Savitzky-Golay order (default 3)")->check(CLI::Range(1, 6));
  cmd->add_option("--holdout-blocks", args->holdout_blocks, "contiguous blocks per segment: the last tests, one selects (default 5)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--gap-factor", args->gap_factor, "a time step this many times the median starts a segment (1.5)");
  cmd->add_option("--min-delta-bic", args->min_delta_bic, "BIC drop an addition needs (default 10)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-improvement", args->min_improvement,
                  "fraction by which an addition must lower the select RMSE (default 0.01)")
      ->check(CLI::Range(0.0, 0.99));
  cmd->add_option("--max-effects", args->max_effects, "most effects added (default 6)")->check(CLI::Range(0, 20));
  cmd->add_option("--effects", args->effects, "effect types to try (default: all)")->delimiter(',');
  cmd->add_option("--loss", args->loss, "squared (default), huber or cauchy")
      ->check(CLI::IsMember({"squared", "huber", "cauchy"}));
  cmd->add_option("--loss-scale", args->loss_scale, "robust loss scale, output units")->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-degree", args->min_degree, "lowest degree tried (default 1)")->check(CLI::Range(0, 10));
  cmd->add_option("--max-degree", args->max_degree, "highest degree tried (default 10)")->check(CLI::Range(0, 10));
  cmd->add_option("--select", args->select, "baseline degree selection: bic (default), aic, cv, elbow")
      ->check(CLI::IsMember({"elbow", "bic", "aic", "cv"}));
  cmd->add_option("--lb-lags", args->lb_lags, "Ljung-Box lags (default 20)")->check(CLI::Range(1, 10000));
  cmd->add_option("--lb-level", args->lb_level, "Ljung-Box significance level (default 0.01)")
      ->check(CLI::Range(1e-12, 0.5));
  cmd->add_flag("--quiet", args->quiet, "print warnings and errors only");
  AddCsvOptions(*cmd, args->csv, "DATA.csv and --validate");
  cmd->add_option("--max-rate-error", args->max_rate_error,
                  "largest relative gain error of the differentiator at the dominant input frequency before a "
                  "warning (default 0.1)")
      ->check(CLI::Range(1e-6, 0.99));
  cmd->callback([&action, args, cmd] {
    args->differentiator_given =
        args->central_differences || cmd->count("--sg-window") > 0 || cmd->count("--sg-order") > 0;
    action = [args] { return RunIdentify(*args); };
  });
}

}  // namespace qcar::tools
