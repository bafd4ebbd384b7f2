// RK4 steps per second on the simulator's per-step path (issue 3, "Speed").
//
//   linear    : the light preset's tangent-linear car (three degree-1 laws)
//   nonlinear : the light preset with the paper's laws (spring degree 4,
//               damper degree 3, tire degree 2, similarity-scaled)
// Both run a sine road evaluated at every stage time, h = 1 ms, and the full
// driver (road tabulation, metrics, Wk filter, domain monitors, no error
// estimate) for comparison.

#include <cmath>
#include <numbers>

#include <benchmark/benchmark.h>

#include "model/vehicle.h"
#include "sim/simulator.h"

namespace qcar::sim {
namespace {

QuarterCarSetup LightSetup(ModelKind kind) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  return BuildQuarterCar(light, kind, model::Extrapolation::kPolynomial);
}

void Rk4Steps(benchmark::State& state, ModelKind kind) {
  const QuarterCarSetup setup = LightSetup(kind);
  const QuarterCar car(setup.parameters);
  const auto road = [](double t) { return 0.05 * std::sin(6.0 * t); };
  constexpr std::int64_t kSteps = 10000;
  for (auto _ : state) {
    const State y = IntegrateFixedStep<ClassicRk4>(car, road, 0.0, 1e-3, kSteps, State{0, 0, 0, 0});
    benchmark::DoNotOptimize(y);
  }
  state.SetItemsProcessed(state.iterations() * kSteps);
}

void Driver(benchmark::State& state, ModelKind kind) {
  const QuarterCarSetup setup = LightSetup(kind);
  const Road road = Road::Parse("sine:amplitude=0.05,frequency=0.954929658551372", 10.0);
  SimulationOptions options;
  options.t_end = 10.0;
  options.dt = 1e-3;
  options.keep_series = false;
  options.estimate_error = false;
  for (auto _ : state) {
    const SimulationSummary s = Simulate(setup, road, options);
    benchmark::DoNotOptimize(s.metrics.sprung_displacement_peak);
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}

BENCHMARK_CAPTURE(Rk4Steps, linear, ModelKind::kTangentLinear);
BENCHMARK_CAPTURE(Rk4Steps, paper_nonlinear, ModelKind::kNonlinear);
BENCHMARK_CAPTURE(Driver, linear, ModelKind::kTangentLinear);
BENCHMARK_CAPTURE(Driver, paper_nonlinear, ModelKind::kNonlinear);

}  // namespace
}  // namespace qcar::sim

BENCHMARK_MAIN();
