#pragma once
// The identification speed workload, shared by `qcar bench`
// (identify_1e5_stateful_s, identify_1e5_memoryless_s) and the Google
// Benchmark binary (tests/fit/bench_fit.cc), so that both measure the same
// thing: a damper dyno record from the generator of fit/synthetic.h (known
// truth), velocity input, sine displacement segments at 0.5, 1.2 and 2.5 Hz
// (amplitudes 20, 12, 8 mm) sampled at 200 Hz, as many cycles per segment as
// make about `samples` samples; a cubic static law 800 v + 150 v^3 (N, v in
// m/s), Gaussian noise of 8 N from a fixed seed, and either
//   stateful:   a first-order lag tau = 20 ms of the static law and a Dahl
//               hysteresis {k_w = 200 N, rho = 333 1/m} unlagged beside it
//               (the library's polynomial_lag + hysteresis), or
//   memoryless: Coulomb friction {Fc = 150 N, v_s = 10 mm/s}.

#include <cmath>
#include <vector>

#include "fit/record.h"
#include "fit/synthetic.h"

namespace qcar::fit::bench {

inline SyntheticSpec DamperSpec(int samples, bool stateful) {
  SyntheticSpec spec;
  spec.component = model::ComponentKind::kDamper;
  spec.polynomial = {0, 800, 0, 150};
  spec.frequencies = {0.5, 1.2, 2.5};
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.sample_rate = 200;
  double period_sum = 0;
  for (double f : spec.frequencies) period_sum += 1 / f;
  spec.cycles = std::max(1.0, std::round(samples / (spec.sample_rate * period_sum)));
  spec.noise_sigma = 8;
  spec.seed = 15;
  if (stateful) {
    spec.effects = {{"lag", {0.02}}, {"hysteresis", {200, 333}}};
  } else {
    spec.effects = {{"coulomb_friction", {150, 0.01}}};
  }
  return spec;
}

// The record `qcar identify` builds from a damper generator's columns
// (time, velocity, force, displacement), default record options.
inline Record DamperRecordOf(const SyntheticRecord& generated) {
  RecordInput input;
  input.component = model::ComponentKind::kDamper;
  input.input = model::Dimension::kVelocity;
  input.t = generated.t;
  input.x = generated.x;
  input.y = generated.y;
  input.displacement = generated.displacement;
  return BuildRecord(input, RecordOptions{});
}

inline Record DamperRecord(int samples, bool stateful) {
  return DamperRecordOf(GenerateRecord(DamperSpec(samples, stateful)));
}

}  // namespace qcar::fit::bench
