// `qcar eval`: evaluates a model file at given inputs, in the model's units,
// and warns for inputs outside the domain the model was fitted on.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "model/component_model.h"
#include "model/units.h"
#include "tools/commands.h"

namespace qcar::tools {
namespace {

struct EvalArguments {
  std::string model;
  std::vector<double> inputs;
  std::string unit;  // unit of the inputs; default: the model's input unit
};

int RunEval(const EvalArguments& args) {
  const model::ComponentModel m = model::ReadComponentModel(args.model);
  const double factor = model::InputUnitFactor(m, args.unit, "--unit");
  std::printf("# %s [%s] -> %s [%s]\n", m.input.name.c_str(), m.input.unit.c_str(),
              m.output.name.c_str(), m.output.unit.c_str());
  int outside = 0;
  for (double value : args.inputs) {
    const double x = value * factor;
    const double y = model::EvaluateModel(m, x);
    const bool inside = model::InModelDomain(m, x);
    outside += !inside;
    std::printf("%.17g,%.17g%s\n", x, y, inside ? "" : ",outside");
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
  cmd->callback([&action, args] { action = [args] { return RunEval(*args); }; });
}

}  // namespace qcar::tools
