// Fuzz harness: the sweep spec reader (sim/sweep.h), as qcar sweep reads a
// spec: the strict JSON parse, the schema, the vehicle it names (a preset,
// or a file beside the spec: the scratch directory holds the built-in
// files), the axes and the overflow-checked run count; then the points of
// the first, a middle and the last run, computed on demand, and the first
// run set up and run on the batched engine, as the sweep's first chunk is.

#include <string>
#include <vector>

#include "sim/batch.h"
#include "sim/sweep.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::Require;
using qcar::fuzz::RunOneInput;
namespace sim = qcar::sim;

// A run above 2 x 10^4 RK4 steps is refused (as --max-steps would), so a
// fuzzed t_end cannot turn one input into minutes of integration.
constexpr std::int64_t kMaxSteps = 20000;

void RunFirst(const sim::SweepSpec& spec, const std::vector<sim::SweepValue>& point) {
  sim::SweepBuilder builder(spec, kMaxSteps);
  const sim::SweepBuilder::Run run = builder.Build(point);
  sim::BatchRun batch;
  batch.parameters = &run.setup.parameters;
  batch.static_tire_force = run.setup.equilibrium.tire_force;
  batch.road = run.road.get();
  batch.h = run.grid.h;
  batch.steps = run.grid.steps;
  batch.t_end = run.t_end;
  batch.divergence_limit = spec.divergence_limit;
  batch.effects = &run.setup.effects;
  std::vector<sim::BatchResult> results(1);
  sim::RunBatches({&batch, 1}, results, 1);
}

void Exercise(const std::string& text) {
  static const std::string path = qcar::fuzz::ScratchDirectory() + "/spec.json";
  const sim::SweepSpec spec = sim::ParseSweepSpec(text, path, kMaxSteps);
  Require(spec.RunCount() >= 1, "a sweep that was read has a run");
  for (const sim::SweepAxis& axis : spec.axes) (void)sim::ParameterUnit(axis.parameter);
  for (std::int64_t run : {std::int64_t{0}, spec.RunCount() / 2, spec.RunCount() - 1}) {
    const std::vector<sim::SweepValue> point = sim::SweepPoint(spec, run);
    Require(point.size() == spec.axes.size(), "one value per axis");
    for (const sim::SweepValue& value : point) (void)sim::FormatSweepValue(value);
  }
  RunOneInput([&] { RunFirst(spec, sim::SweepPoint(spec, 0)); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return RunOneInput([&] { Exercise(qcar::fuzz::AsText(data, size)); });
}
