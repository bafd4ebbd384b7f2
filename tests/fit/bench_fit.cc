// Speed of FitPolynomial on large records, of the identification loop
// (fit/identify_benchmark.h) and of one sweep of a scheduled Bouc-Wen law.
// Run: build/tests/fit/bench_fit
// The targets: 10^6 points at degree 10 well under a second;
// identify on 10^5 damper samples <= 10 s with stateful effects, <= 2 s
// with memoryless ones (1 core).

#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include "fit/effect_model.h"
#include "fit/fit_benchmark.h"
#include "fit/identify.h"
#include "fit/identify_benchmark.h"
#include "fit/polyfit.h"
#include "fit/select.h"
#include "model/effects/registry.h"

namespace {

using qcar::fit::bench::SpringRecord;

// What `qcar fit` does: every degree 1..10 with 5-fold CV, then the chosen one.
void BM_SelectDegree(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<double> x, y;
  SpringRecord(n, &x, &y);
  qcar::fit::DegreeSelectionOptions options;
  options.fit.cv_folds = 5;
  for (auto _ : state) {
    benchmark::DoNotOptimize(qcar::fit::SelectDegree(x, y, {}, options));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
// CPU time of the process (every thread), the figure that counts on a shared machine.
BENCHMARK(BM_SelectDegree)->Arg(1000000)->Arg(10000)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_FitPolynomial(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int degree = static_cast<int>(state.range(1));
  const int folds = static_cast<int>(state.range(2));
  std::vector<double> x, y;
  SpringRecord(n, &x, &y);
  qcar::fit::PolynomialFitOptions options;
  options.degree = degree;
  options.cv_folds = folds;
  for (auto _ : state) {
    benchmark::DoNotOptimize(qcar::fit::FitPolynomial(x, y, {}, options));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_FitPolynomial)
    ->Args({1000000, 10, 0})
    ->Args({1000000, 10, 5})
    ->Args({1000000, 4, 5})
    ->Args({10000, 10, 5})
    ->Unit(benchmark::kMillisecond);

// `qcar identify` on the damper workload: range(0) samples, range(1) 1 for
// lag + Dahl hysteresis, 0 for Coulomb friction.
void BM_Identify(benchmark::State& state) {
  const qcar::fit::Record record =
      qcar::fit::bench::DamperRecord(static_cast<int>(state.range(0)), state.range(1) != 0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(qcar::fit::Identify(record, qcar::fit::IdentifyOptions{}));
  }
  state.SetItemsProcessed(state.iterations() * record.size());
}
BENCHMARK(BM_Identify)
    ->Args({100000, 1})
    ->Args({100000, 0})
    ->Args({10000, 1})
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

// One sweep of a law with a Bouc-Wen state affine in a voltage, the Dyke MR
// damper's kind (experiments/identify/dyke: its lag20 law's Bouc-Wen ends,
// nu 0.5 at the low voltage and 2.55 at the high), over a 3 kHz record of
// range(0) samples: on doubles (range(1) = 0, a cost) and on Jets of the
// law's 12 parameters (range(1) = 1, a linearization). What the Dyke
// identification spends most of its time on, measured apart from the loop,
// whose path (and so its time) moves with the rounding of its fits.
void BM_ScheduledBoucWenSweep(benchmark::State& state) {
  using qcar::fit::ModelStructure;
  const int n = static_cast<int>(state.range(0));
  qcar::fit::RecordInput input;
  input.component = qcar::model::ComponentKind::kDamper;
  input.input = qcar::model::Dimension::kVelocity;
  input.schedule_input = "voltage";
  input.schedule_unit = std::string("V");
  const double rate = 3004.8, pi = std::acos(-1.0);
  for (int k = 0; k < n; ++k) {
    const double t = k / rate;
    const double v = 0.08 * std::sin(2 * pi * 2.5 * t) + 0.04 * std::sin(2 * pi * 6.1 * t + 0.7);
    input.t.push_back(t);
    input.x.push_back(v);
    input.schedule.push_back(-0.43 + 3.12 * (0.5 + 0.5 * std::sin(2 * pi * 0.3 * t)));
    input.y.push_back(6000 * v + 900 * std::tanh(v / 0.01));
  }
  const qcar::fit::Record record = qcar::fit::BuildRecord(input, qcar::fit::RecordOptions{});
  ModelStructure plain;
  plain.degree = 3;
  plain.effects = {qcar::fit::MakeEffectInstance(qcar::model::effects::EffectIndex<qcar::model::effects::BoucWen>(),
                                                 record.traits)};
  // The plain law (polynomial, then Bouc-Wen at the low-voltage end);
  // ScheduleEffect starts both ends there, then the high end is set.
  const std::vector<double> low_end = {0, 5000, 0, 0, 1.777e7, 1.40158e5, -7.79318e4, 0.5};
  ModelStructure m;
  std::vector<double> p = qcar::fit::ScheduleEffect(plain, low_end, 0, record.schedule_min, record.schedule_max,
                                                    "voltage", "V", &m);
  const double high_end[4] = {-1.10773e6, 1.63363e5, -1.45608e5, 2.55465};
  for (int i = 0; i < 4; ++i) p[static_cast<std::size_t>(m.EffectOffset(0) + 4 + i)] = high_end[i];
  if (state.range(1) == 0) {
    for (auto _ : state) benchmark::DoNotOptimize(qcar::fit::PredictAll(m, p, record.samples, record.Schedule()));
  } else {
    using Jet = ceres::Jet<double, 12>;
    std::vector<Jet> jets(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) jets[i] = Jet(p[i], static_cast<int>(i));
    for (auto _ : state) {
      double sum = 0;
      qcar::fit::PredictEach(m, jets.data(), record.samples, record.Schedule(),
                             [&sum](std::size_t, const Jet& force) { sum += force.a + force.v[11]; });
      benchmark::DoNotOptimize(sum);
    }
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_ScheduledBoucWenSweep)->Args({30000, 0})->Args({30000, 1})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
