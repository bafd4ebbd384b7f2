// Speed of FitPolynomial on large records, and of the identification loop
// (fit/identify_benchmark.h). Run: build/tests/fit/bench_fit
// The targets: 10^6 points at degree 10 well under a second;
// identify on 10^5 damper samples <= 10 s with stateful effects, <= 2 s
// with memoryless ones (1 core).

#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "fit/fit_benchmark.h"
#include "fit/identify.h"
#include "fit/identify_benchmark.h"
#include "fit/polyfit.h"
#include "fit/select.h"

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

}  // namespace

BENCHMARK_MAIN();
