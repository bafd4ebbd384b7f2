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
#include "fit/component_fit.h"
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

std::optional<std::string> Optional(const std::string& s) {
  return s.empty() ? std::nullopt : std::optional<std::string>(s);
}

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// The columns a fit uses, read from the data file, and what provenance
// records of it. Only these outlive the table: a 10^7-row file's bytes are
// freed before the fit starts.
struct FitData {
  model::NumericColumn x, y;
  std::vector<double> w;  // empty: unit weights
  std::vector<int> lines; // the file line of each row
  std::string sha256;
  model::CsvFormat format;
};

FitData ReadFitData(const FitArguments& args, const fit::ComponentAxes& axes) {
  const model::Table table = model::ReadTable(args.data, args.csv);
  std::vector<model::ColumnRequest> requests = {{args.x_column, Optional(args.x_unit), axes.x},
                                                {args.y_column, Optional(args.y_unit), axes.y}};
  if (!args.w_column.empty()) {
    requests.push_back({args.w_column, std::nullopt, model::Dimension::kDimensionless});
  }
  std::vector<model::NumericColumn> columns = model::SelectColumns(table, requests);
  FitData data{std::move(columns[0]), std::move(columns[1]), {}, {}, model::Sha256Hex(table.text()), table.format()};
  if (!args.w_column.empty()) data.w = std::move(columns[2].values);
  data.lines.resize(data.x.values.size());
  for (std::size_t i = 0; i < data.lines.size(); ++i) data.lines[i] = table.LineOfRow(static_cast<int>(i));
  return data;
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

// Axes are labelled with the component's quantities ("deflection", "force")
// or, for a generic fit, the column names; the title names the data file
// without its directories.
void Plot(const FitArguments& args, const fit::ComponentFitOptions& options, const fit::ComponentAxes& axes, const fit::PolynomialFit& chosen,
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
                                          fit::BandOptions(options, fit::IntervalKind::kConfidence));
    const auto p = fit::EvaluateIntervals(chosen.scaled_coefficients, chosen.scaling, *chosen.uncertainty, grid,
                                          fit::BandOptions(options, fit::IntervalKind::kPrediction));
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
  const fit::ComponentAxes axes = fit::AxesOf(kind);
  const FitData data = ReadFitData(args, axes);
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--json", args.json_out, ""}, {"--plot", args.plot_out, ""}, {"--weights-out", args.weights_out, ""}},
               args.force);
  const model::NumericColumn& x = data.x;
  const model::NumericColumn& y = data.y;

  fit::ComponentFitOptions options;
  options.component = kind;
  options.x_convention = args.x_convention;
  options.y_convention = args.y_convention;
  options.degree = args.degree;
  options.min_degree = args.min_degree;
  options.max_degree = args.max_degree;
  options.select = args.select;
  options.elbow_threshold = args.elbow_threshold;
  options.through_origin = args.through_origin;
  options.fixed_intercept = args.fixed_intercept;
  options.cv_folds = args.cv_folds;
  options.robust = args.robust;
  options.level = args.level;
  options.simultaneous = args.simultaneous;
  if (std::string error; !fit::BandOptions(options, fit::IntervalKind::kConfidence).IsValid(&error)) {
    throw CLI::ValidationError("--level", error);
  }
  if (args.robust.empty() && !args.weights_out.empty()) {
    throw CLI::ValidationError("--weights-out", "needs --robust (without it every weight is the prior one)");
  }
  {
    fit::DegreeSelectionOptions selection;
    if (std::string error; !options.ToSelection(&selection, &error)) throw CLI::ValidationError("fit options", error);
  }

  fit::ComponentFitData input;
  input.x = x.values;
  input.y = y.values;
  input.w = data.w;
  input.x_unit = x.unit;
  input.y_unit = y.unit;
  input.x_name = x.name;
  input.y_name = y.name;
  input.w_name = args.w_column;
  input.file = args.data;
  input.sha256 = data.sha256;
  input.line_of_row = [&data](std::size_t row) { return data.lines[row]; };
  input.csv_format = CsvFormatJson(data.format);
  input.csv_description = data.format.Describe();
  const fit::ComponentFit result = fit::FitComponent(input, options);
  const fit::PolynomialFit& chosen = result.selection.Chosen();
  for (const auto& warning : result.selection.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";
  for (const auto& warning : chosen.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";

  if (!args.quiet) std::cout << fit::FitSummaryText(result, input);
  if (!args.json_out.empty()) {
    model::WriteComponentModel(args.json_out, result.model, {args.force, "--json"});
    if (!args.quiet) std::cout << "\nwrote " << args.json_out << "\n";
  }
  if (!args.weights_out.empty()) {
    WriteWeights(args, chosen, x, y, data.w, data.lines);
    if (!args.quiet) std::cout << "wrote " << args.weights_out << "\n";
  }
  if (!args.plot_out.empty()) {
    Plot(args, options, axes, chosen, x, y);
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
