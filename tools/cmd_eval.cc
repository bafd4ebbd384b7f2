// `qcar eval`: evaluates a model file at given inputs, in the model's units,
// and warns for inputs outside the domain the model was fitted on. With
// --interval it adds the confidence band or prediction interval (fit/bands.h)
// from the covariance the file carries.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "fit/bands.h"
#include "fit/component_fit.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/units.h"
#include "tools/commands.h"
#include "tools/usage.h"

namespace qcar::tools {
namespace {

struct EvalArguments {
  std::string model;
  std::vector<double> inputs;
  std::string unit;  // unit of the inputs; default: the model's input unit
  std::string interval;  // "", "confidence" or "prediction"
  fit::IntervalOptions interval_options;
};

int RunEval(const EvalArguments& args) {
  const model::ComponentModel m = model::ReadComponentModel(args.model);
  if (m.coefficient_schedule) {
    throw model::InputError(args.model, 0, "coefficient_schedule",
                            "the polynomial's coefficients depend on the " + m.schedule->role +
                                ", which qcar eval does not take (qcar sim --schedule runs the law)");
  }
  if (m.joint) {
    throw model::InputError(args.model, 0, "joint",
                            "the law is a joint polynomial in several regressors, which qcar eval does not take "
                            "(qcar sim runs the law)");
  }
  if (!args.unit.empty()) {
    // A unit of the wrong kind is a usage error (exit 1), as for every unit option.
    const model::Unit model_unit = model::ParseUnit(m.input.unit, args.model + ": input.unit");
    if (model::ParseUnit(args.unit, "--unit").dimension != model_unit.dimension) {
      throw CLI::ValidationError("--unit", "'" + args.unit + "' does not measure the model's input (" + m.input.unit + ")");
    }
  }
  const double factor = model::InputUnitFactor(m, args.unit, "--unit");
  fit::IntervalOptions interval = args.interval_options;
  if (!args.interval.empty()) {
    interval.kind = fit::ParseIntervalKind(args.interval);
    if (std::string error; !interval.IsValid(&error)) throw CLI::ValidationError("--level/--weight", error);
    (void)fit::ModelIntervals(m, {}, interval, args.model);  // throws, saying why, when the model has no covariance
  }
  std::printf("# %s [%s] -> %s [%s]\n", m.input.name.c_str(), m.input.unit.c_str(),
              m.output.name.c_str(), m.output.unit.c_str());
  if (m.uncertainty && !args.interval.empty()) {
    std::printf("# %s, %s; columns x,y,low,high\n",
                fit::DescribeInterval(interval, m.uncertainty->parameters, m.uncertainty->dof).c_str(),
                m.uncertainty->method.c_str());
  }
  int outside = 0;
  for (double value : args.inputs) {
    const double x = value * factor;
    const bool inside = model::InModelDomain(m, x);
    outside += !inside;
    if (args.interval.empty()) {
      const double y = model::EvaluateModel(m, x);
      std::printf("%.17g,%.17g%s\n", x, y, inside ? "" : ",outside");
    } else {
      const fit::Interval band = fit::ModelIntervals(m, {x}, interval, args.model)[0];
      std::printf("%.17g,%.17g,%.17g,%.17g%s\n", x, band.fitted, band.low, band.high, inside ? "" : ",outside");
    }
  }
  if (!m.effects.empty()) {
    // Effects need a record's rates and time (and a schedule's input): eval gives the polynomial part.
    std::cerr << "qcar eval: warning: " << args.model << " has " << m.effects.size() << " effect(s)"
              << (m.schedule ? ", scheduled by the " + m.schedule->role : std::string())
              << ", which eval does not include: the values are its polynomial part alone\n";
  }
  if (outside > 0) {
    std::cerr << "qcar eval: warning: " << outside << " of " << args.inputs.size()
              << " inputs lie outside the fitted domain [" << m.domain[0] << ", " << m.domain[1]
              << "] " << m.input.unit << " of " << args.model << "; the polynomial is extrapolated there\n";
  }
  return kExitOk;
}

}  // namespace

void AddEvalCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a model file at given inputs");
  cmd->add_option("model", args->model, "model file (qcar.component_model)")->required();
  cmd->add_option("inputs", args->inputs, "input values")->required();
  cmd->add_option("--unit", args->unit, "unit of the inputs (default: the model's input unit)");
  auto* interval = cmd->add_option("--interval", args->interval,
                  "add low,high: the confidence band of the curve or the prediction interval of a new observation")
      ->check(OneOf({"confidence", "prediction"}));
  cmd->add_option("--level", args->interval_options.level, "confidence level of --interval, in (0, 1) (default 0.95)")
      ->needs(interval);
  cmd->add_flag("--simultaneous", args->interval_options.simultaneous,
                "simultaneous interval (Working-Hotelling/Scheffe) instead of a pointwise one")
      ->needs(interval);
  cmd->add_option("--weight", args->interval_options.new_weight,
                  "prediction: weight of the new observation, in the fit's weight units (default 1)")
      ->needs(interval);
  cmd->callback([&action, args] { action = [args] { return RunEval(*args); }; });
}

}  // namespace qcar::tools
