// Speed of the system identification (not run by ctest):
//   cmake --build build --target bench_system && build/tests/fit/bench_system
// BM_SilverboxIdentify is the target: identify-system on the
// Silverbox training range (65,062 samples) in at most 60 s on one core. It
// reads the repository's copy of the benchmark file
// (experiments/benchmarks/data/silverbox/SNLS80mV.csv).

#include <benchmark/benchmark.h>

#include <cmath>

#include "fit/oscillator_structure.h"
#include "fit/system_fit.h"
#include "fit/system_identify.h"
#include "fit/system_record_io.h"
#include "model/table.h"

namespace qcar::fit {
namespace {

const SystemRecord& Silverbox() {
  static const SystemRecord record = [] {
    const model::Table table =
        model::ReadTable(std::string(QCAR_SOURCE_DIR) + "/experiments/benchmarks/data/silverbox/SNLS80mV.csv");
    SystemColumns columns;
    columns.input = {"1", "V"};
    columns.output = {"2", "V"};
    columns.sample_rate = 1e7 / 16384;
    return ReadSystemRecord(table, columns, nullptr);
  }();
  return record;
}

constexpr SampleRange kTrainVal{40650, 105712};

OscillatorStructure Cubic(const SystemRecord& r) {
  OscillatorStructure s;
  const Moments y = RangeMoments(r.y, {kTrainVal}), u = RangeMoments(r.u, {kTrainVal});
  s.spring_degree = 3;
  s.scales = {y.std, u.std, u.std, 1 / (2 * M_PI * 60)};
  return s;
}

// Theta of a plausible cubic model (m, f0, k1, k2, k3, c in normalized units).
std::vector<double> Theta() { return {1.0, 0.0, 1.0, 0.01, 0.1, 0.05}; }

void BM_SimulateTrainVal(benchmark::State& state) {
  const SystemRecord& r = Silverbox();
  const OscillatorStructure s = Cubic(r);
  SimulationFitOptions options;
  options.substeps = static_cast<int>(state.range(0));
  std::vector<double> residuals;
  for (auto _ : state) {
    SimulationResiduals(s, r, kTrainVal, Theta(), {0.0, 0.0}, options, &residuals, nullptr);
    benchmark::DoNotOptimize(residuals.data());
  }
  state.SetItemsProcessed(state.iterations() * kTrainVal.size());
}
BENCHMARK(BM_SimulateTrainVal)->Arg(1)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_JacobianTrainVal(benchmark::State& state) {
  const SystemRecord& r = Silverbox();
  const OscillatorStructure s = Cubic(r);
  SimulationFitOptions options;
  options.substeps = static_cast<int>(state.range(0));
  std::vector<double> residuals, jacobian;
  for (auto _ : state) {
    SimulationResiduals(s, r, kTrainVal, Theta(), {0.0, 0.0}, options, &residuals, &jacobian);
    benchmark::DoNotOptimize(jacobian.data());
  }
  state.SetItemsProcessed(state.iterations() * kTrainVal.size());
}
BENCHMARK(BM_JacobianTrainVal)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond);

// The Jacobian of the cubic model with one effect added (its parameters
// after the cubic's, the initial state x0).
void JacobianWithEffect(benchmark::State& state, const char* type, std::vector<double> effect_theta,
                        std::vector<double> x0) {
  const SystemRecord& r = Silverbox();
  OscillatorStructure s = Cubic(r);
  model::effects::RecordTraits traits;
  traits.has_time = traits.has_motion = true;
  traits.displacement_scale = traits.motion_scale = 0.2;
  traits.y_min = -0.3;
  traits.y_max = 0.3;
  s.AddEffect(MakeEffectInstance(*model::effects::FindEffectType(type), traits));
  std::vector<double> theta = Theta();
  theta.insert(theta.end(), effect_theta.begin(), effect_theta.end());
  SimulationFitOptions options;
  options.substeps = static_cast<int>(state.range(0));
  std::vector<double> residuals, jacobian;
  for (auto _ : state) {
    SimulationResiduals(s, r, kTrainVal, theta, x0, options, &residuals, &jacobian);
    benchmark::DoNotOptimize(jacobian.data());
  }
  state.SetItemsProcessed(state.iterations() * kTrainVal.size());
}

// A Dahl hysteresis term: one effect state (N = 3 in the simulation).
void BM_JacobianTrainValDahl(benchmark::State& state) { JacobianWithEffect(state, "hysteresis", {0.001, 25.0}, {0, 0, 0}); }
BENCHMARK(BM_JacobianTrainValDahl)->Arg(3)->Unit(benchmark::kMillisecond);

// Coulomb friction: memoryless (N = 2), its tanh on Jets.
void BM_JacobianTrainValCoulomb(benchmark::State& state) { JacobianWithEffect(state, "coulomb_friction", {0.001, 0.004}, {0, 0}); }
BENCHMARK(BM_JacobianTrainValCoulomb)->Arg(3)->Unit(benchmark::kMillisecond);

// The speed target: the whole identification of the Silverbox
// training range, as experiments/benchmarks/run.sh runs it (one thread).
void BM_SilverboxIdentify(benchmark::State& state) {
  const SystemRecord& r = Silverbox();
  SystemIdentifyOptions options;
  for (auto _ : state) {
    const SystemIdentifySummary s = IdentifySystem(r, {kTrainVal}, {}, options);
    benchmark::DoNotOptimize(s.final_theta.data());
  }
}
BENCHMARK(BM_SilverboxIdentify)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace qcar::fit

BENCHMARK_MAIN();
