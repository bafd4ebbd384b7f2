#include "fit/component_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "model/error.h"
#include "model/plausibility.h"
#include "model/version.h"

namespace qcar::fit {
namespace {

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// Where row i is, for messages: its file line, or "NAME[i]" for arrays.
model::InputError RowError(const ComponentFitData& data, std::size_t row, const std::string& column,
                           const std::string& message) {
  if (data.line_of_row) return model::InputError(data.file, data.line_of_row(row), column, message);
  return model::InputError(data.file, 0, column + "[" + std::to_string(row) + "]", message);
}

nlohmann::json ProvenanceOptions(const ComponentFitOptions& o, const nlohmann::json& csv_format, bool assume_si) {
  nlohmann::json options = {{"select", o.degree >= 0 ? "fixed" : o.select},
                            {"through_origin", o.through_origin},
                            {"cv_folds", o.cv_folds},
                            {"weights", "w multiplies the squared residual (w = 1/sigma^2)"}};
  if (o.degree >= 0) {
    options["degree"] = o.degree;
  } else {
    options["min_degree"] = o.min_degree;
    options["max_degree"] = o.max_degree;
    options["elbow_threshold_pct"] = o.elbow_threshold;
  }
  options["fixed_intercept"] = o.fixed_intercept ? nlohmann::json(*o.fixed_intercept) : nlohmann::json(nullptr);
  options["csv"] = csv_format;
  options["assume_si"] = assume_si;
  options["robust"] = o.robust.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.robust);
  return options;
}

model::ComponentModel BuildModel(const ComponentFitData& data, const ComponentFitOptions& o,
                                 const DegreeSelection& selection, const std::vector<std::string>& plausibility) {
  const ComponentAxes axes = AxesOf(o.component);
  const PolynomialFit& chosen = selection.Chosen();
  model::ComponentModel m;
  m.component = o.component;
  m.input = {data.x_name.empty() ? axes.x_name : data.x_name, data.x_unit.symbol,
             o.x_convention.empty() ? axes.x_convention : o.x_convention};
  m.output = {data.y_name.empty() ? axes.y_name : data.y_name, data.y_unit.symbol,
              o.y_convention.empty() ? axes.y_convention : o.y_convention};
  m.degree = chosen.degree;
  m.coefficients = chosen.coefficients;
  m.coefficients_si = model::ConvertPolynomialUnits(chosen.coefficients, data.x_unit.to_si, data.y_unit.to_si);
  m.scaling = chosen.scaling;
  m.scaled_coefficients = chosen.scaled_coefficients;
  m.domain = chosen.domain;
  m.domain_si = {chosen.domain[0] * data.x_unit.to_si, chosen.domain[1] * data.x_unit.to_si};
  m.stats = chosen.stats;
  m.uncertainty = chosen.uncertainty;
  m.robust = chosen.robust;
  for (const auto& f : selection.fits) {
    const auto& s = f.stats;
    m.degrees.push_back({f.degree, s.r2, s.adj_r2, s.rmse, s.error_pct, s.aic, s.bic, s.cv_rmse});
  }
  m.selection = selection.rule;
  m.warnings = selection.warnings;
  m.warnings.insert(m.warnings.end(), chosen.warnings.begin(), chosen.warnings.end());
  m.warnings.insert(m.warnings.end(), plausibility.begin(), plausibility.end());
  m.provenance.file = data.file;
  m.provenance.sha256 = data.sha256;
  m.provenance.columns = {{"x", data.x_name},
                          {"y", data.y_name},
                          {"w", data.w_name.empty() ? nlohmann::json(nullptr) : nlohmann::json(data.w_name)},
                          {"x_unit", data.x_unit.symbol},
                          {"y_unit", data.y_unit.symbol},
                          {"x_unit_source", model::ToString(data.x_unit_source)},
                          {"y_unit_source", model::ToString(data.y_unit_source)}};
  m.provenance.options = ProvenanceOptions(o, data.csv_format, data.assume_si);
  m.provenance.version = kVersion;
  return m;
}

// [min, max] of values in `unit`, in SI.
std::array<double, 2> RangeSi(std::span<const double> values, const model::Unit& unit) {
  const auto [low, high] = std::minmax_element(values.begin(), values.end());
  return {*low * unit.to_si, *high * unit.to_si};
}

}  // namespace

ComponentAxes AxesOf(model::ComponentKind kind) {
  using model::Dimension;
  switch (kind) {
    case model::ComponentKind::kSpring:
      return {Dimension::kLength, Dimension::kForce, "deflection", "force",
              "compression positive (the spring shortens)", "compressive force positive"};
    case model::ComponentKind::kTire:
      return {Dimension::kLength, Dimension::kForce, "deflection", "force",
              "compression positive (the tire is squeezed)", "compressive contact force positive"};
    case model::ComponentKind::kDamper:
      return {Dimension::kVelocity, Dimension::kForce, "velocity", "force",
              "extension (rebound) positive", "force resisting extension positive"};
    case model::ComponentKind::kGeneric:
      break;
  }
  return {std::nullopt, std::nullopt, "x", "y", "as measured", "as measured"};
}

bool ComponentFitOptions::ToSelection(DegreeSelectionOptions* options, std::string* error) const {
  *options = DegreeSelectionOptions{};
  if (through_origin && fixed_intercept) {
    *error = "through_origin and fixed_intercept exclude each other";
    return false;
  }
  options->fit.through_origin = through_origin;
  options->fit.fixed_intercept = fixed_intercept;
  options->fit.cv_folds = cv_folds;
  if (degree >= 0) {
    options->min_degree = options->max_degree = degree;
  } else {
    options->min_degree = min_degree;
    options->max_degree = max_degree;
    try {
      options->policy = ParseSelectionPolicy(select);
    } catch (const std::invalid_argument& e) {
      *error = e.what();
      return false;
    }
    options->elbow_threshold_pct = elbow_threshold;
  }
  if (!robust.empty()) {
    options->robust = RobustOptions{};
    try {
      options->robust->weight_function = ParseRobustWeightFunction(robust);
    } catch (const std::invalid_argument& e) {
      *error = e.what();
      return false;
    }
  }
  if (!BandOptions(*this, IntervalKind::kConfidence).IsValid(error)) return false;
  return options->IsValid(error);
}

IntervalOptions BandOptions(const ComponentFitOptions& o, IntervalKind kind) {
  IntervalOptions options;
  options.kind = kind;
  options.level = o.level;
  options.simultaneous = o.simultaneous;
  return options;
}

ComponentFit FitComponent(const ComponentFitData& data, const ComponentFitOptions& o) {
  DegreeSelectionOptions options;
  if (std::string error; !o.ToSelection(&options, &error)) throw std::invalid_argument(error);
  if (data.x.size() != data.y.size() || (!data.w.empty() && data.w.size() != data.x.size())) {
    throw model::InputError(data.file, 0, data.y_name,
                            "x, y and w differ in length (" + std::to_string(data.x.size()) + ", " +
                                std::to_string(data.y.size()) + ", " + std::to_string(data.w.size()) + ")");
  }
  // A CSV reader has checked its cells already; arrays from a script have not.
  const auto check_finite = [&](std::span<const double> values, const std::string& name) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) throw RowError(data, i, name, "not a finite number");
    }
  };
  check_finite(data.x, data.x_name.empty() ? "x" : data.x_name);
  check_finite(data.y, data.y_name.empty() ? "y" : data.y_name);
  check_finite(data.w, data.w_name.empty() ? "w" : data.w_name);
  for (std::size_t i = 0; i < data.w.size(); ++i) {
    if (data.w[i] < 0) {
      throw RowError(data, i, data.w_name.empty() ? "w" : data.w_name,
                     "weight " + Format(data.w[i]) + " is negative (weights are 1/sigma^2 >= 0)");
    }
  }
  const std::span<const double> x = data.x, y = data.y, w = data.w;  // read in place

  // Too few distinct points is the data's fault: say where the data end.
  PolynomialFitOptions lowest = options.fit;
  lowest.degree = options.min_degree;
  const int needed = EstimatedCoefficientCount(lowest);
  const int distinct = CountDistinct(x, w, kDistinctCountCap);
  if (distinct < needed) {
    const std::string message = "only " + std::to_string(distinct) + " distinct values (with weight > 0); degree " +
                                std::to_string(options.min_degree) + " needs at least " + std::to_string(needed);
    const std::string column = data.x_name.empty() ? "x" : data.x_name;
    if (data.x.empty() || !data.line_of_row) throw model::InputError(data.file, 0, column, message);
    throw RowError(data, data.x.size() - 1, column, message);
  }

  ComponentFit fit;
  try {
    fit.selection = SelectDegree(x, y, w, options);
  } catch (...) {
    model::RethrowAsInputError(data.file, "");
  }
  const ComponentAxes axes = AxesOf(o.component);
  fit.plausibility = model::PlausibilityWarnings(
      o.component, RangeSi(x, data.x_unit), RangeSi(y, data.y_unit), data.x_name.empty() ? axes.x_name : data.x_name,
      data.x_unit.symbol, data.y_name.empty() ? axes.y_name : data.y_name, data.y_unit.symbol);
  fit.model = BuildModel(data, o, fit.selection, fit.plausibility);
  fit.options = o;
  return fit;
}

std::vector<Interval> ModelIntervals(const model::ComponentModel& m, const std::vector<double>& x,
                                     const IntervalOptions& options, const std::string& file) {
  if (!m.uncertainty) {
    // An identify model file has each coefficient's stderr/ci95 (stats) but
    // not their covariance, which a band of the curve needs: say so.
    const std::string carried =
        m.stats.ci95.empty() ? std::string()
                             : "; its stats.stderr and stats.ci95 are each coefficient's own standard error and "
                               "95 % interval, without the correlations a band of the curve needs";
    throw model::InputError(file, 0, "uncertainty",
                            std::string("the model carries no coefficient covariance, so it has no ") +
                                ToString(options.kind) +
                                " interval (a version-1, -2, -4, -5, -6 or -7 file, a law transcribed from a "
                                "paper, or a fit without degrees of freedom" + carried +
                                "); refit with qcar fit --json");
  }
  return EvaluateIntervals(m.scaled_coefficients, m.scaling, *m.uncertainty, x, options);
}

std::string CoefficientUnit(const std::string& y_unit, const std::string& x_unit, int k) {
  const std::string y = y_unit.empty() ? "1" : y_unit;
  if (k == 0 || x_unit.empty()) return y;
  std::string x = x_unit.find('/') != std::string::npos ? "(" + x_unit + ")" : x_unit;
  return y + "/" + x + (k > 1 ? "^" + std::to_string(k) : "");
}

std::string FitHeadline(const ComponentFit& fit, const ComponentFitData& data) {
  const model::ComponentModel& m = fit.model;
  return (data.file.empty() ? std::string() : data.file + ": ") + (data.y_name.empty() ? m.output.name : data.y_name) +
         " [" + data.y_unit.symbol + "] vs " + (data.x_name.empty() ? m.input.name : data.x_name) + " [" +
         data.x_unit.symbol + "], " + std::to_string(fit.selection.Chosen().stats.n) + " points, " +
         model::ToString(m.component);
}

std::string DegreeTableText(const DegreeSelection& selection) {
  std::string out = "  degree        R2    adj R2          RMSE   error %           AIC           BIC       CV-RMSE\n";
  for (std::size_t i = 0; i < selection.fits.size(); ++i) {
    const auto& s = selection.fits[i].stats;
    char line[256];
    std::snprintf(line, sizeof line, "%s %5d %9s %9s %13s %9s %13s %13s %13s\n",
                  static_cast<int>(i) == selection.chosen ? "*" : " ", selection.fits[i].degree,
                  Format(s.r2, "%.5f").c_str(), Format(s.adj_r2, "%.5f").c_str(), Format(s.rmse).c_str(),
                  Format(s.error_pct, "%.3f").c_str(), Format(s.aic, "%.2f").c_str(), Format(s.bic, "%.2f").c_str(),
                  Format(s.cv_rmse).c_str());
    out += line;
  }
  return out;
}

std::string ChosenLine(const ComponentFit& fit) {
  const PolynomialFit& chosen = fit.selection.Chosen();
  const auto& s = chosen.stats;
  return "chosen: degree " + std::to_string(chosen.degree) + " (" + fit.selection.rule + "), n = " +
         std::to_string(s.n) + ", dof = " + std::to_string(s.dof) + ", R2 = " + Format(s.r2, "%.6f") +
         ", RMSE = " + Format(s.rmse) + " " + fit.model.output.unit + ", cond = " + Format(s.cond, "%.3g") + "\n";
}

std::string ChosenModelText(const ComponentFit& fit) {
  const PolynomialFit& chosen = fit.selection.Chosen();
  const std::string& x_unit = fit.model.input.unit;
  const std::string& y_unit = fit.model.output.unit;
  const auto& s = chosen.stats;
  std::string out = "\n" + ChosenLine(fit);
  out += "domain: [" + Format(chosen.domain[0]) + ", " + Format(chosen.domain[1]) + "] " + x_unit + "\n";
  out += "  power     coefficient        std error        95 % interval                      unit\n";
  for (int k = 0; k <= chosen.degree; ++k) {
    char line[256];
    std::snprintf(line, sizeof line, "  x^%-3d %16.9e %16.4e   [%16.9e, %16.9e]  %s\n", k, chosen.coefficients[k],
                  s.stderr_raw[k], s.ci95[k][0], s.ci95[k][1], CoefficientUnit(y_unit, x_unit, k).c_str());
    out += line;
  }
  return out;
}

std::string RobustText(const model::RobustSummary& r, const std::string& unit) {
  return "robust: " + r.method + " (tuning " + Format(r.tuning, "%.4g") + "), " + std::to_string(r.iterations) +
         (r.iterations == 1 ? " iteration, " : " iterations, ") + (r.converged ? "converged" : "NOT converged") +
         " (tolerance " + Format(r.tolerance, "%.2g") + ", limit " + std::to_string(r.max_iterations) +
         "); scale MAD/0.6745 = " + Format(r.scale, "%.5g") + " " + unit + ", sigma = " + Format(r.sigma, "%.5g") +
         " " + unit + " (least squares " + Format(r.ols_sigma, "%.5g") + "); of " + std::to_string(r.points) +
         " points " + std::to_string(r.downweighted) + " down-weighted below 0.5, " + std::to_string(r.rejected) +
         " rejected (weight 0)\n";
}

std::string BandsText(const ComponentFit& fit) {
  const PolynomialFit& chosen = fit.selection.Chosen();
  if (!chosen.uncertainty) return "bands: not available (the fit has no degree of freedom or is rank deficient)\n";
  const model::CoefficientUncertainty& u = *chosen.uncertainty;
  const IntervalOptions confidence = BandOptions(fit.options, IntervalKind::kConfidence);
  const IntervalOptions prediction = BandOptions(fit.options, IntervalKind::kPrediction);
  std::string out = "bands (" + u.method + "): " + DescribeInterval(confidence, u.parameters, u.dof) + ";\n  " +
                    DescribeInterval(prediction, u.parameters, u.dof) + "\n";
  std::vector<double> at;
  for (int i = 0; i <= 4; ++i) at.push_back(chosen.domain[0] + (chosen.domain[1] - chosen.domain[0]) * i / 4);
  const auto c = EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, u, at, confidence);
  const auto p = EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, u, at, prediction);
  out += "               x          fitted        confidence band                    prediction interval      [" +
         fit.model.output.unit + "]\n";
  for (std::size_t i = 0; i < at.size(); ++i) {
    char line[256];
    std::snprintf(line, sizeof line, "  %14.7g  %14.7g   [%14.7g, %14.7g]   [%14.7g, %14.7g]\n", at[i], c[i].fitted,
                  c[i].low, c[i].high, p[i].low, p[i].high);
    out += line;
  }
  return out;
}

std::string FitSummaryText(const ComponentFit& fit, const ComponentFitData& data) {
  const PolynomialFit& chosen = fit.selection.Chosen();
  std::string out = FitHeadline(fit, data) + "\n";
  if (!data.csv_description.empty()) out += (data.matlab ? "file: " : "csv: ") + data.csv_description + "\n";
  out += "\n" + DegreeTableText(fit.selection) + ChosenModelText(fit);
  if (chosen.robust) out += RobustText(*chosen.robust, fit.model.output.unit);
  return out + BandsText(fit);
}

}  // namespace qcar::fit
