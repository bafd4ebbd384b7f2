// `qcar fit`: least-squares polynomial fit of one test curve, with the
// statistics of every degree tried, degree selection, a JSON model file and
// an optional plot.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>

#include "fit/component_fit.h"
#include "fit/polyfit.h"
#include "fit/select.h"
#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/table.h"
#include "model/units.h"
#include "model/version.h"
#include "tools/commands.h"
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
  std::string json_out;
  std::string plot_out;
  bool force = false;
  bool quiet = false;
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

// Axes are labelled with the component's quantities ("deflection", "force")
// or, for a generic fit, the column names; the title names the data file
// without its directories.
void Plot(const FitArguments& args, const fit::ComponentAxes& axes, const fit::PolynomialFit& chosen,
          const model::NumericColumn& x, const model::NumericColumn& y) {
  const std::string dir = MakeTemporaryDirectory();
  std::ofstream data(dir + "/data.csv"), curve(dir + "/curve.csv");
  data.precision(17);
  curve.precision(17);
  data << "x,y,fitted,residual\n";
  for (std::size_t i = 0; i < x.values.size(); ++i) {
    const double fitted = chosen(x.values[i]);
    data << x.values[i] << "," << y.values[i] << "," << fitted << "," << y.values[i] - fitted << "\n";
  }
  curve << "x,fitted\n";
  constexpr int kCurvePoints = 400;
  for (int i = 0; i < kCurvePoints; ++i) {
    const double xi = chosen.domain[0] + (chosen.domain[1] - chosen.domain[0]) * i / (kCurvePoints - 1);
    curve << xi << "," << chosen(xi) << "\n";
  }
  data.close();
  curve.close();
  const std::string title = std::filesystem::path(args.data).filename().string() + ": degree " +
                            std::to_string(chosen.degree) + ", R² = " +
                            Format(chosen.stats.r2, "%.4f") + ", RMSE = " + Format(chosen.stats.rmse, "%.4g") +
                            " " + y.unit.symbol;
  const bool generic = !axes.x.has_value();
  try {
    DrawFigure("plot_fit.py", args.plot_out,
               {"--data=" + dir + "/data.csv", "--curve=" + dir + "/curve.csv",
                "--x-name=" + (generic ? x.name : axes.x_name), "--x-unit=" + x.unit.symbol,
                "--y-name=" + (generic ? y.name : axes.y_name), "--y-unit=" + y.unit.symbol, "--title=" + title},
               {args.force, "--plot"});
  } catch (...) {
    RemoveDirectory(dir);
    throw;
  }
  RemoveDirectory(dir);
}

int RunFit(const FitArguments& args) {
  const model::ComponentKind kind = model::ParseComponentKind(args.component, "--component");
  const fit::ComponentAxes axes = fit::AxesOf(kind);
  const std::string bytes = model::ReadFile(args.data);
  const model::Table table = model::ParseTable(bytes, args.data);
  if (!args.plot_out.empty()) FigureExtension(args.plot_out, "--plot");
  CheckOutputs({{"--json", args.json_out, ""}, {"--plot", args.plot_out, ""}}, args.force);
  const model::NumericColumn x = model::SelectColumn(table, args.x_column, Optional(args.x_unit), axes.x);
  const model::NumericColumn y = model::SelectColumn(table, args.y_column, Optional(args.y_unit), axes.y);
  std::optional<model::NumericColumn> w;
  if (!args.w_column.empty()) {
    w = model::SelectColumn(table, args.w_column, std::nullopt, model::Dimension::kDimensionless);
  }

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
  {
    fit::DegreeSelectionOptions selection;
    if (std::string error; !options.ToSelection(&selection, &error)) throw CLI::ValidationError("fit options", error);
  }

  fit::ComponentFitData data;
  data.x = x.values;
  data.y = y.values;
  if (w) data.w = w->values;
  data.x_unit = x.unit;
  data.y_unit = y.unit;
  data.x_name = x.name;
  data.y_name = y.name;
  data.w_name = args.w_column;
  data.file = args.data;
  data.sha256 = model::Sha256Hex(bytes);
  data.line_of_row = [&x](std::size_t row) { return x.line_numbers[row]; };
  const fit::ComponentFit result = fit::FitComponent(data, options);
  const fit::PolynomialFit& chosen = result.selection.Chosen();
  for (const auto& warning : result.selection.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";
  for (const auto& warning : chosen.warnings) std::cerr << "qcar fit: warning: " << warning << "\n";

  if (!args.quiet) {
    std::cout << fit::FitHeadline(result, data) << "\n\n"
              << fit::DegreeTableText(result.selection) << fit::ChosenModelText(result);
  }
  if (!args.json_out.empty()) {
    model::WriteComponentModel(args.json_out, result.model, {args.force, "--json"});
    if (!args.quiet) std::cout << "\nwrote " << args.json_out << "\n";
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
  cmd->add_option("data", args->data, "CSV file (header optional; comma, semicolon or tab)")->required();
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
  cmd->add_option("--json", args->json_out, "write the model file (schema qcar.component_model; - for stdout)");
  cmd->add_option("--plot", args->plot_out, "draw data, fit and residuals (PNG, or PDF/SVG by extension; - for stdout)");
  AddForceFlag(*cmd, args->force);
  cmd->add_flag("--quiet", args->quiet, "print warnings and errors only");
  cmd->callback([&action, args] { action = [args] { return RunFit(*args); }; });
}

}  // namespace qcar::tools
