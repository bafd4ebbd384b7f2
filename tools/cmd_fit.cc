// `qcar fit`: least-squares polynomial fit of one test curve, with the
// statistics of every degree tried, degree selection, confidence and
// prediction bands (fit/bands.h), an optional robust fit (fit/robust.h), a
// JSON model file and an optional plot.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "fit/bands.h"
#include "fit/polyfit.h"
#include "fit/robust.h"
#include "fit/select.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/output_file.h"
#include "model/table.h"
#include "model/units.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/input_options.h"
#include "tools/outputs.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

struct FitArguments {
  std::string data;
  std::string x_column, y_column, w_column;
  std::string x_unit, y_unit;
  std::string component = "generic";
  std::string x_convention, y_convention;
  int degree = -1;
  int min_degree = 1;
  int max_degree = 10;
  std::string select = "bic";
  double elbow_threshold = 1.0;
  bool through_origin = false;
  std::optional<double> fixed_intercept;
  int cv_folds = 5;
  std::string robust;       // "", "bisquare" or "huber"
  double level = 0.95;      // of the bands
  bool simultaneous = false;
  std::string json_out;
  std::string plot_out;
  std::string weights_out;
  bool force = false;
  bool quiet = false;
  model::CsvOptions csv;
};

// What each component's axes measure, and their default sign conventions.
struct ComponentAxes {
  std::optional<model::Dimension> x, y;
  std::string x_name, y_name, x_convention, y_convention;
};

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

std::optional<std::string> Optional(const std::string& s) {
  return s.empty() ? std::nullopt : std::optional<std::string>(s);
}

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// "N/mm^2" for the coefficient of x^k.
std::string CoefficientUnit(const std::string& y_unit, const std::string& x_unit, int k) {
  const std::string y = y_unit.empty() ? "1" : y_unit;
  if (k == 0 || x_unit.empty()) return y;
  std::string x = x_unit.find('/') != std::string::npos ? "(" + x_unit + ")" : x_unit;
  return y + "/" + x + (k > 1 ? "^" + std::to_string(k) : "");
}

void PrintDegreeTable(const fit::DegreeSelection& selection, std::ostream& out) {
  out << "  degree        R2    adj R2          RMSE   error %           AIC           BIC       CV-RMSE\n";
  for (std::size_t i = 0; i < selection.fits.size(); ++i) {
    const auto& s = selection.fits[i].stats;
    char line[256];
    std::snprintf(line, sizeof line, "%s %5d %9s %9s %13s %9s %13s %13s %13s\n",
                  static_cast<int>(i) == selection.chosen ? "*" : " ", selection.fits[i].degree,
                  Format(s.r2, "%.5f").c_str(), Format(s.adj_r2, "%.5f").c_str(),
                  Format(s.rmse).c_str(), Format(s.error_pct, "%.3f").c_str(),
                  Format(s.aic, "%.2f").c_str(), Format(s.bic, "%.2f").c_str(),
                  Format(s.cv_rmse).c_str());
    out << line;
  }
}

void PrintChosen(const fit::PolynomialFit& chosen, const std::string& rule,
                 const model::NumericColumn& x, const model::NumericColumn& y, std::ostream& out) {
  const auto& s = chosen.stats;
  out << "\nchosen: degree " << chosen.degree << " (" << rule << "), n = " << s.n
      << ", dof = " << s.dof << ", R2 = " << Format(s.r2, "%.6f") << ", RMSE = " << Format(s.rmse)
      << " " << y.unit.symbol << ", cond = " << Format(s.cond, "%.3g") << "\n";
  out << "domain: [" << Format(chosen.domain[0]) << ", " << Format(chosen.domain[1]) << "] "
      << x.unit.symbol << "\n";
  out << "  power     coefficient        std error        95 % interval                      unit\n";
  for (int k = 0; k <= chosen.degree; ++k) {
    char line[256];
    std::snprintf(line, sizeof line, "  x^%-3d %16.9e %16.4e   [%16.9e, %16.9e]  %s\n", k,
                  chosen.coefficients[k], s.stderr_raw[k], s.ci95[k][0], s.ci95[k][1],
                  CoefficientUnit(y.unit.symbol, x.unit.symbol, k).c_str());
    out << line;
  }
}

// The columns a fit uses, read from the data file, and what provenance
// records of it. Only these outlive the table: a 10^7-row file's bytes are
// freed before the fit starts.
struct FitData {
  model::NumericColumn x, y;
  std::vector<double> w;  // empty: unit weights
  int last_line = 0;      // the file line of the last data row
  std::vector<int> lines; // the file line of each row; only for --weights-out
  std::string sha256;
  model::CsvFormat format;
};

FitData ReadFitData(const FitArguments& args, const ComponentAxes& axes) {
  const model::Table table = model::ReadTable(args.data, args.csv);
  std::vector<model::ColumnRequest> requests = {{args.x_column, Optional(args.x_unit), axes.x},
                                                {args.y_column, Optional(args.y_unit), axes.y}};
  if (!args.w_column.empty()) {
    requests.push_back({args.w_column, std::nullopt, model::Dimension::kDimensionless});
  }
  std::vector<model::NumericColumn> columns = model::SelectColumns(table, requests);
  FitData data{std::move(columns[0]), std::move(columns[1]), {}, table.LineOfRow(table.RowCount() - 1), {},
               model::Sha256Hex(table.text()), table.format()};
  if (!args.w_column.empty()) {
    const model::NumericColumn& weights = columns[2];
    for (std::size_t i = 0; i < weights.values.size(); ++i) {
      if (weights.values[i] < 0) {
        throw model::InputError(args.data, table.LineOfRow(static_cast<int>(i)), weights.name,
                                "weight " + Format(weights.values[i]) + " is negative (weights are 1/sigma^2 >= 0)");
      }
    }
    data.w = std::move(columns[2].values);
  }
  if (!args.weights_out.empty()) {
    data.lines.resize(data.x.values.size());
    for (std::size_t i = 0; i < data.lines.size(); ++i) data.lines[i] = table.LineOfRow(static_cast<int>(i));
  }
  return data;
}

void PrintRobust(const model::RobustSummary& r, const std::string& unit, std::ostream& out) {
  out << "robust: " << r.method << " (tuning " << Format(r.tuning, "%.4g") << "), " << r.iterations
      << (r.iterations == 1 ? " iteration, " : " iterations, ")
      << (r.converged ? "converged" : "NOT converged") << " (tolerance " << Format(r.tolerance, "%.2g")
      << ", limit " << r.max_iterations << "); scale MAD/0.6745 = " << Format(r.scale, "%.5g") << " " << unit
      << ", sigma = " << Format(r.sigma, "%.5g") << " " << unit << " (least squares "
      << Format(r.ols_sigma, "%.5g") << "); of " << r.points << " points " << r.downweighted
      << " down-weighted below 0.5, " << r.rejected << " rejected (weight 0)\n";
}

fit::IntervalOptions BandOptions(const FitArguments& args, fit::IntervalKind kind) {
  fit::IntervalOptions options;
  options.kind = kind;
  options.level = args.level;
  options.simultaneous = args.simultaneous;
  return options;
}

// The bands at five points across the domain; `qcar eval --interval` gives
// them anywhere.
void PrintBands(const FitArguments& args, const fit::PolynomialFit& chosen, const model::NumericColumn& y,
                std::ostream& out) {
  if (!chosen.uncertainty) {
    out << "bands: not available (the fit has no degree of freedom or is rank deficient)\n";
    return;
  }
  const model::CoefficientUncertainty& u = *chosen.uncertainty;
  const fit::IntervalOptions confidence = BandOptions(args, fit::IntervalKind::kConfidence);
  const fit::IntervalOptions prediction = BandOptions(args, fit::IntervalKind::kPrediction);
  out << "bands (" << u.method << "): " << fit::DescribeInterval(confidence, u.parameters, u.dof) << ";\n  "
      << fit::DescribeInterval(prediction, u.parameters, u.dof) << "\n";
  std::vector<double> at;
  for (int i = 0; i <= 4; ++i) at.push_back(chosen.domain[0] + (chosen.domain[1] - chosen.domain[0]) * i / 4);
  const auto c = fit::EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, u, at, confidence);
  const auto p = fit::EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, u, at, prediction);
  out << "               x          fitted        confidence band                    prediction interval      ["
      << y.unit.symbol << "]\n";
  for (std::size_t i = 0; i < at.size(); ++i) {
    char line[256];
    std::snprintf(line, sizeof line, "  %14.7g  %14.7g   [%14.7g, %14.7g]   [%14.7g, %14.7g]\n", at[i], c[i].fitted,
                  c[i].low, c[i].high, p[i].low, p[i].high);
    out << line;
  }
}

// One row per data row: where it is in the file, its weights and residual.
void WriteWeights(const FitArguments& args, const fit::PolynomialFit& chosen, const model::NumericColumn& x,
                  const model::NumericColumn& y, const std::vector<double>& prior,
                  const std::vector<int>& lines) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "line,x [" << x.unit.symbol << "],y [" << y.unit.symbol << "],prior_weight,robust_weight,weight,residual ["
      << y.unit.symbol << "]\n";
  for (std::size_t i = 0; i < x.values.size(); ++i) {
    const double w0 = prior.empty() ? 1.0 : prior[i];
    const double robust = chosen.robust_weights.empty() ? 1.0 : chosen.robust_weights[i];
    csv << lines[i] << "," << x.values[i] << "," << y.values[i] << "," << w0 << "," << robust << ","
        << w0 * robust << "," << y.values[i] - chosen(x.values[i]) << "\n";
  }
  model::WriteOutputFile(args.weights_out, csv.str(), {args.force, "--weights-out"});
}

model::ComponentModel BuildModel(const FitArguments& args, model::ComponentKind kind,
                                 const fit::DegreeSelection& selection, const FitData& data) {
  const model::NumericColumn& x = data.x;
  const model::NumericColumn& y = data.y;
  const ComponentAxes axes = AxesOf(kind);
  const fit::PolynomialFit& chosen = selection.Chosen();
  model::ComponentModel m;
  m.component = kind;
  m.input = {x.name.empty() ? axes.x_name : x.name, x.unit.symbol,
             args.x_convention.empty() ? axes.x_convention : args.x_convention};
  m.output = {y.name.empty() ? axes.y_name : y.name, y.unit.symbol,
              args.y_convention.empty() ? axes.y_convention : args.y_convention};
  m.degree = chosen.degree;
  m.coefficients = chosen.coefficients;
  m.coefficients_si = model::ConvertPolynomialUnits(chosen.coefficients, x.unit.to_si, y.unit.to_si);
  m.scaling = chosen.scaling;
  m.scaled_coefficients = chosen.scaled_coefficients;
  m.domain = chosen.domain;
  m.domain_si = {chosen.domain[0] * x.unit.to_si, chosen.domain[1] * x.unit.to_si};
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
  m.provenance.file = args.data;
  m.provenance.sha256 = data.sha256;
  m.provenance.columns = {{"x", x.name}, {"y", y.name},
                          {"w", args.w_column.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.w_column)},
                          {"x_unit", x.unit.symbol}, {"y_unit", y.unit.symbol}};
  nlohmann::json options = {{"select", args.degree >= 0 ? "fixed" : args.select},
                            {"through_origin", args.through_origin},
                            {"cv_folds", args.cv_folds},
                            {"weights", "w multiplies the squared residual (w = 1/sigma^2)"}};
  if (args.degree >= 0) {
    options["degree"] = args.degree;
  } else {
    options["min_degree"] = args.min_degree;
    options["max_degree"] = args.max_degree;
    options["elbow_threshold_pct"] = args.elbow_threshold;
  }
  options["fixed_intercept"] = args.fixed_intercept ? nlohmann::json(*args.fixed_intercept) : nlohmann::json(nullptr);
  options["csv"] = CsvFormatJson(data.format);
  options["robust"] = args.robust.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.robust);
  m.provenance.options = options;
  m.provenance.version = kVersion;
  return m;
}

// Axes are labelled with the component's quantities ("deflection", "force")
// or, for a generic fit, the column names; the title names the data file
// without its directories.
void Plot(const FitArguments& args, const ComponentAxes& axes, const fit::PolynomialFit& chosen,
          const model::NumericColumn& x, const model::NumericColumn& y) {
  const std::string dir = MakeTemporaryDirectory();
  std::ofstream data(dir + "/data.csv"), curve(dir + "/curve.csv");
  data.precision(17);
  curve.precision(17);
  data << "x,y,fitted,residual,robust_weight\n";
  for (std::size_t i = 0; i < x.values.size(); ++i) {
    const double fitted = chosen(x.values[i]);
    data << x.values[i] << "," << y.values[i] << "," << fitted << "," << y.values[i] - fitted << ","
         << (chosen.robust_weights.empty() ? 1.0 : chosen.robust_weights[i]) << "\n";
  }
  constexpr int kCurvePoints = 400;
  std::vector<double> grid;
  for (int i = 0; i < kCurvePoints; ++i) {
    grid.push_back(chosen.domain[0] + (chosen.domain[1] - chosen.domain[0]) * i / (kCurvePoints - 1));
  }
  std::vector<std::string> band_args;
  if (chosen.uncertainty) {
    const auto c = fit::EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, *chosen.uncertainty, grid,
                                          BandOptions(args, fit::IntervalKind::kConfidence));
    const auto p = fit::EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, *chosen.uncertainty, grid,
                                          BandOptions(args, fit::IntervalKind::kPrediction));
    curve << "x,fitted,confidence_low,confidence_high,prediction_low,prediction_high\n";
    for (std::size_t i = 0; i < grid.size(); ++i) {
      curve << grid[i] << "," << c[i].fitted << "," << c[i].low << "," << c[i].high << "," << p[i].low << ","
            << p[i].high << "\n";
    }
    const std::string level = Format(100 * args.level, "%.4g") + " %" + (args.simultaneous ? " simultaneous" : "");
    band_args = {"--confidence-label=" + level + " confidence band",
                 "--prediction-label=" + level + " prediction interval"};
  } else {
    curve << "x,fitted\n";
    for (double xi : grid) curve << xi << "," << chosen(xi) << "\n";
  }
  data.close();
  curve.close();
  const std::string title = std::filesystem::path(args.data).filename().string() + ": degree " +
                            std::to_string(chosen.degree) +
                            (chosen.robust ? ", robust (" + chosen.robust->method + ")" : std::string()) +
                            ", R² = " + Format(chosen.stats.r2, "%.4f") + ", " +
                            (chosen.robust ? "sigma = " : "RMSE = ") + Format(chosen.stats.rmse, "%.4g") + " " +
                            y.unit.symbol;
  const bool generic = !axes.x.has_value();
  std::vector<std::string> plot_args = {"--data=" + dir + "/data.csv", "--curve=" + dir + "/curve.csv",
                                        "--x-name=" + (generic ? x.name : axes.x_name), "--x-unit=" + x.unit.symbol,
                                        "--y-name=" + (generic ? y.name : axes.y_name), "--y-unit=" + y.unit.symbol,
                                        "--title=" + title};
  plot_args.insert(plot_args.end(), band_args.begin(), band_args.end());
  try {
    DrawFigure("plot_fit.py", args.plot_out, plot_args, {args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

int RunFit(const FitArguments& args) {
  const model::ComponentKind kind = model::ParseComponentKind(args.component, "--component");
  const ComponentAxes axes = AxesOf(kind);
  const FitData data = ReadFitData(args, axes);
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--json", args.json_out, ""}, {"--plot", args.plot_out, ""}, {"--weights-out", args.weights_out, ""}},
               args.force);
  const model::NumericColumn& x = data.x;
  const model::NumericColumn& y = data.y;
  const std::vector<double>& w = data.w;

  fit::DegreeSelectionOptions options;
  options.fit.through_origin = args.through_origin;
  options.fit.fixed_intercept = args.fixed_intercept;
  options.fit.cv_folds = args.cv_folds;
  if (args.degree >= 0) {
    options.min_degree = options.max_degree = args.degree;
  } else {
    options.min_degree = args.min_degree;
    options.max_degree = args.max_degree;
    try {
      options.policy = fit::ParseSelectionPolicy(args.select);
    } catch (const std::invalid_argument& e) {
      throw CLI::ValidationError("--select", e.what());
    }
    options.elbow_threshold_pct = args.elbow_threshold;
  }
  if (std::string error; !BandOptions(args, fit::IntervalKind::kConfidence).IsValid(&error)) {
    throw CLI::ValidationError("--level", error);
  }
  if (!args.robust.empty()) {
    options.robust = fit::RobustOptions{};
    options.robust->weight_function = fit::ParseRobustWeightFunction(args.robust);
  } else if (!args.weights_out.empty()) {
    throw CLI::ValidationError("--weights-out", "needs --robust (without it every weight is the prior one)");
  }
  if (std::string error; !options.IsValid(&error)) throw CLI::ValidationError("fit options", error);

  // Too few distinct points is the data's fault: say where the data end.
  fit::PolynomialFitOptions lowest = options.fit;
  lowest.degree = options.min_degree;
  const int needed = fit::EstimatedCoefficientCount(lowest);
  const int distinct = fit::CountDistinct(x.values, w);
  if (distinct < needed) {
    throw model::InputError(args.data, data.last_line, x.name,
                            "only " + std::to_string(distinct) + " distinct values (with weight > 0); degree " +
                                std::to_string(options.min_degree) + " needs at least " + std::to_string(needed));
  }

  const fit::DegreeSelection selection = [&] {
    try {
      return fit::SelectDegree(x.values, y.values, w, options);
    } catch (...) {
      model::RethrowAsInputError(args.data, "");
    }
  }();
  const fit::PolynomialFit& chosen = selection.Chosen();
  for (const auto& warning : selection.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";
  for (const auto& warning : chosen.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";

  if (!args.quiet) {
    std::cout << args.data << ": " << y.name << " [" << y.unit.symbol << "] vs " << x.name << " ["
              << x.unit.symbol << "], " << chosen.stats.n << " points, " << ToString(kind) << "\n"
              << "csv: " << data.format.Describe() << "\n\n";
    PrintDegreeTable(selection, std::cout);
    PrintChosen(chosen, selection.rule, x, y, std::cout);
    if (chosen.robust) PrintRobust(*chosen.robust, y.unit.symbol, std::cout);
    PrintBands(args, chosen, y, std::cout);
  }
  if (!args.json_out.empty()) {
    model::WriteComponentModel(args.json_out, BuildModel(args, kind, selection, data), {args.force, "--json"});
    if (!args.quiet) std::cout << "\nwrote " << args.json_out << "\n";
  }
  if (!args.weights_out.empty()) {
    WriteWeights(args, chosen, x, y, w, data.lines);
    if (!args.quiet) std::cout << "wrote " << args.weights_out << "\n";
  }
  if (!args.plot_out.empty()) {
    Plot(args, axes, chosen, x, y);
    if (!args.quiet) std::cout << "wrote " << args.plot_out << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddFitCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<FitArguments>();
  CLI::App* cmd = app.add_subcommand("fit", "Fit a least-squares polynomial to a test curve");
  cmd->add_option("data", args->data, "CSV file (header optional; comma, semicolon or tab; quotes as RFC 4180)")->required();
  cmd->add_option("--x", args->x_column, "input column: name, or 1-based index")->required();
  cmd->add_option("--y", args->y_column, "output column: name, or 1-based index")->required();
  cmd->add_option("--w", args->w_column, "weight column (w = 1/sigma^2, multiplies the squared residual)");
  cmd->add_option("--x-unit", args->x_unit, "unit of x (overrides a header unit; default SI)");
  cmd->add_option("--y-unit", args->y_unit, "unit of y (overrides a header unit; default SI)");
  cmd->add_option("--component", args->component, "spring, damper, tire or generic")
      ->check(CLI::IsMember({"spring", "damper", "tire", "generic"}));
  cmd->add_option("--x-convention", args->x_convention, "sign convention of x, in words");
  cmd->add_option("--y-convention", args->y_convention, "sign convention of y, in words");
  auto* degree = cmd->add_option("--degree", args->degree, "fit this degree only")->check(CLI::Range(0, 10));
  auto* max_degree = cmd->add_option("--max-degree", args->max_degree, "highest degree tried (default 10)")
                         ->check(CLI::Range(0, 10));
  auto* min_degree = cmd->add_option("--min-degree", args->min_degree, "lowest degree tried (default 1)")
                         ->check(CLI::Range(0, 10));
  auto* select = cmd->add_option("--select", args->select, "degree selection: bic (default), aic, cv, or elbow (the paper's rule)")
                     ->check(CLI::IsMember({"elbow", "bic", "aic", "cv"}));
  auto* threshold = cmd->add_option("--elbow-threshold", args->elbow_threshold,
                                    "elbow rule threshold in percentage points of error % (default 1)")
                        ->check(CLI::NonNegativeNumber);
  degree->excludes(max_degree)->excludes(min_degree)->excludes(select)->excludes(threshold);
  auto* origin = cmd->add_flag("--through-origin", args->through_origin, "no constant term");
  auto* intercept = cmd->add_option("--fixed-intercept", args->fixed_intercept,
                                    "fix the constant term (output units)");
  origin->excludes(intercept);
  cmd->add_option("--cv-folds", args->cv_folds, "contiguous cross-validation folds (0: off; default 5)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--robust", args->robust,
                  "robust fit by iteratively reweighted least squares: bisquare (tuning 4.685) or huber (1.345), "
                  "as MATLAB robustfit")
      ->check(CLI::IsMember({"bisquare", "huber"}));
  cmd->add_option("--level", args->level, "confidence level of the printed and plotted bands, in (0, 1) (default 0.95)");
  cmd->add_flag("--simultaneous", args->simultaneous,
                "simultaneous bands (Working-Hotelling/Scheffe) instead of pointwise ones");
  cmd->add_option("--json", args->json_out, "write the model file (schema qcar.component_model; - for stdout)");
  cmd->add_option("--weights-out", args->weights_out,
                  "with --robust: write each row's file line, x, y, prior, robust and final weight and residual "
                  "(CSV; - for stdout)");
  cmd->add_option("--plot", args->plot_out,
                  "draw data, fit, bands and residuals (PNG, or PDF/SVG by extension; - for stdout)");
  AddForceFlag(*cmd, args->force);
  cmd->add_flag("--quiet", args->quiet, "print warnings and errors only");
  AddCsvOptions(*cmd, args->csv, "DATA.csv");
  cmd->callback([&action, args] { action = [args] { return RunFit(*args); }; });
}

}  // namespace qcar::tools
