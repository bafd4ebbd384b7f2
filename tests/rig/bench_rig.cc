// Speed of the quarter-car rig identification (not run by ctest):
//   cmake --build build --target bench_rig && build/tests/rig/bench_rig
// BM_RigIdentify60s is the target: a 60 s record at 1 kHz (60,000
// rows) with four measured signals (a_s, a_u, susp_travel, tire_force)
// identifies in at most 120 s on one core. The record comes from the tests'
// independent generator (tests/rig/rig_generator.h) with an 8 ms damper lag,
// so the loop runs a full step that adds an effect and a second that adds
// nothing. The counters give the processor time, the simulations run and
// what was added (1: the damper lag, as expected).

#include <benchmark/benchmark.h>

#include <ctime>

#include "fit/rig_identify.h"
#include "fit/rig_record.h"
#include "model/strict_json.h"
#include "model/table.h"
#include "model/vehicle.h"
#include "tests/rig/rig_csv.h"
#include "tests/rig/rig_generator.h"

namespace qcar {
namespace {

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

}  // namespace
}  // namespace qcar

BENCHMARK_MAIN();
