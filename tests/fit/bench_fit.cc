// Speed of FitPolynomial on large records. Run: build/tests/fit/bench_fit
// The target: 10^6 points at degree 10 well under a second.

#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "fit/polyfit.h"

namespace {

void BM_FitPolynomial(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int degree = static_cast<int>(state.range(1));
  const int folds = static_cast<int>(state.range(2));
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 5);
  std::vector<double> x(n), y(n);
  for (int i = 0; i < n; ++i) {
    x[i] = 50 + 300.0 * i / (n - 1);  // a spring rig stroke in mm
    y[i] = 60 - 3.1 * x[i] + 0.081 * x[i] * x[i] - 0.00044 * std::pow(x[i], 3) +
           7.8e-7 * std::pow(x[i], 4) + noise(rng);
  }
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

}  // namespace

BENCHMARK_MAIN();
