// RK4 steps per second of the batched engine (issue 6, "Speed"), beside the
// scalar path and Boost.Odeint's runge_kutta4 on the same model: the workload
// of sim/batch_benchmark.h (the paper's nonlinear quarter car, sine road,
// h = 1 ms). items_per_second is RK4 steps (member-steps) per second.
//
// `qcar bench` measures the same functions and also runs the hand-written
// yardstick kernel when given its binary.

#include <benchmark/benchmark.h>

#include "sim/batch_benchmark.h"

namespace qcar::sim::bench {
namespace {

constexpr int kMembers = 256;
constexpr std::int64_t kSteps = 10000;

const Workload& Shared() {
  static const Workload w = PaperWorkload(kMembers, kSteps);
  return w;
}

void Scalar(benchmark::State& state) {
  const Workload& w = Shared();
  for (auto _ : state) benchmark::DoNotOptimize(RunScalar(w));
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

void Batched(benchmark::State& state) {
  const Workload& w = Shared();
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(RunBatched(w, threads));
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

// Every law at degree N (the generic polynomial path, up to kMaxLawDegree).
void BatchedDegree(benchmark::State& state) {
  static const Workload w10 = WithDegree(Shared(), 10);
  static const Workload w6 = WithDegree(Shared(), 6);
  const Workload& w = state.range(0) == 10 ? w10 : w6;
  for (auto _ : state) benchmark::DoNotOptimize(RunBatched(w, 1));
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

void ScalarDegree10(benchmark::State& state) {
  static const Workload w10 = WithDegree(Shared(), 10);
  for (auto _ : state) benchmark::DoNotOptimize(RunScalar(w10));
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

void Odeint(benchmark::State& state) {
  const Workload& w = Shared();
  for (auto _ : state) benchmark::DoNotOptimize(RunOdeint(w));
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

// The sweep runner (RunBatches) on the same members with every metric, and
// members with a lag and a Dahl hysteresis (PaperWorkloadWithEffects), one
// thread: what `qcar bench` reports as sweep_metrics_1thread and
// batched_effects_1thread.
void RunSweep(benchmark::State& state, const SweepWorkload& sweep) {
  std::vector<BatchResult> results(sweep.runs.size());
  for (auto _ : state) {
    RunBatches(sweep.runs, results, 1);
    benchmark::DoNotOptimize(results[0].metrics.sprung_acceleration_rms);
  }
  state.SetItemsProcessed(state.iterations() * kMembers * kSteps);
}

void SweepMetrics(benchmark::State& state) { RunSweep(state, SweepRuns(Shared())); }

void BatchedEffects(benchmark::State& state) {
  static const EffectsWorkload effects = PaperWorkloadWithEffects(kMembers, kSteps);
  RunSweep(state, SweepRuns(effects));
}

BENCHMARK(Scalar)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(Batched)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BatchedDegree)->Arg(6)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(ScalarDegree10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(Odeint)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(SweepMetrics)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BatchedEffects)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace qcar::sim::bench

BENCHMARK_MAIN();
