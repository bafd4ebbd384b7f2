// Speed of the quarter-car rig identification (not run by ctest):
//   cmake --build build --target bench_rig && build/tests/rig/bench_rig
// BM_RigIdentify60s is the target: a 60 s record at 1 kHz (60,000
// rows) with four measured signals (a_s, a_u, susp_travel, tire_force)
// identifies in at most 120 s on one core. The record comes from the tests'
// independent generator (tests/rig/rig_generator.h) with an 8 ms damper lag,
// so the loop runs a full step that adds an effect and a second that adds
// nothing. The counters give the processor time, the simulations run and
// what was added (1: the damper lag, as expected).
//
// With $QCAR_REFERENCE_RK4 (the yardstick, reference_rk4.cpp or a build of
// it; never looked up by itself) the yardstick's batched and scalar kernels
// run before and after it in the same run, on `qcar bench`'s default
// workload (1024 and 128 members, 10^4 steps), as M steps/s counters: the
// figure to compare a loaded machine's rig time against.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <ctime>
#include <string>

#include "fit/rig_identify.h"
#include "fit/rig_record.h"
#include "model/strict_json.h"
#include "model/table.h"
#include "model/vehicle.h"
#include "tests/rig/rig_csv.h"
#include "tests/rig/rig_generator.h"
#include "tools/yardstick.h"

namespace qcar {
namespace {

// The yardstick's binary, built once from its source when it is one; "" without $QCAR_REFERENCE_RK4.
const std::string& Yardstick() {
  static const std::string path = [] {
    const char* env = std::getenv("QCAR_REFERENCE_RK4");
    if (!env || !*env) return std::string();
    return tools::IsSourceFile(env) ? tools::BuildReference(env, "$QCAR_REFERENCE_RK4") : std::string(env);
  }();
  return path;
}

void BM_Yardstick(benchmark::State& state, const char* mode, int members) {
  if (Yardstick().empty()) {
    state.SkipWithError("$QCAR_REFERENCE_RK4 is not set");
    return;
  }
  double msteps = 0;
  for (auto _ : state) msteps = tools::RunReference(Yardstick(), "$QCAR_REFERENCE_RK4", mode, members, 10000);
  state.counters["msteps_per_s"] = msteps;
}
BENCHMARK_CAPTURE(BM_Yardstick, batched_before, "batched", 1024)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_Yardstick, scalar_before, "scalar", 128)->Iterations(1)->UseRealTime();

void BM_RigIdentify60s(benchmark::State& state) {
  testing::RigTruth truth;
  truth.damper_lag = 0.008;
  testing::RigRun run;
  run.duration = 60;
  run.sample_rate = 1000;
  run.seed = 60;
  const std::string csv = testing::RigCsv(testing::GenerateRig(truth, run, {}));
  const model::Table table = model::ParseTable(csv, "bench.csv");
  fit::RigColumns columns;
  columns.t = "t";
  columns.road = fit::ParseColumnSpec("road", table);
  for (const char* m : {"a_s=a_s", "a_u=a_u", "susp_travel=susp_travel", "tire_force=tire_force"}) {
    columns.measures.push_back(fit::ParseRigMeasure(m, table));
  }
  const fit::RigRecord record = fit::ReadRigRecord(table, columns);
  const model::Vehicle vehicle = model::ResolveVehicle(model::VehicleDefinitionFromJson(
      model::ParseJsonStrictly(testing::RigVehicleJson(truth), "vehicle.json"), "vehicle.json", "."));
  fit::RigIdentifySummary summary;
  const std::clock_t cpu = std::clock();
  for (auto _ : state) {
    summary = fit::IdentifyRig(vehicle, record, {}, fit::RigIdentifyOptions{});
    benchmark::DoNotOptimize(summary.final_score.training_bic);
  }
  state.counters["cpu_s"] = static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC / static_cast<double>(state.iterations());
  state.counters["simulations"] = summary.simulations;
  state.counters["rows"] = record.size();
  state.counters["lag_added"] = summary.added.size() == 1 && summary.added[0].term.type == "lag" &&
                                        summary.added[0].component == fit::RigComponent::kDamper
                                    ? 1
                                    : 0;
}
BENCHMARK(BM_RigIdentify60s)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_Yardstick, batched_after, "batched", 1024)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_Yardstick, scalar_after, "scalar", 128)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace qcar

BENCHMARK_MAIN();
