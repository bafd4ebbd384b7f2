#pragma once
// The fit speed workload, shared by `qcar bench` (fit_1e6_all_degrees_s) and
// the Google Benchmark binary (tests/fit/bench_fit.cc), so that both measure
// the same thing: a spring rig stroke of 50..350 mm, evenly spaced, with a
// quartic force law (N) and Gaussian noise of 5 N from a fixed seed.

#include <cmath>
#include <random>
#include <vector>

namespace qcar::fit::bench {

inline void SpringRecord(int n, std::vector<double>* x, std::vector<double>* y) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 5);
  x->resize(static_cast<std::size_t>(n));
  y->resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double xi = 50 + 300.0 * i / (n - 1);
    (*x)[static_cast<std::size_t>(i)] = xi;
    (*y)[static_cast<std::size_t>(i)] =
        60 - 3.1 * xi + 0.081 * xi * xi - 0.00044 * std::pow(xi, 3) + 7.8e-7 * std::pow(xi, 4) + noise(rng);
  }
}

}  // namespace qcar::fit::bench
