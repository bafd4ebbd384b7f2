#pragma once
// Running the runs of a sweep shard on the batched engine: what `qcar sweep`
// and the Python module's qcar.sweep() share. Runs are generated on demand
// from their index (SweepPoint), set up 1024 at a time (fewer when their
// sampled roads would hold more than 256 MB), and run by RunBatches; a run
// that cannot be set up (no static equilibrium, a bad road value) is a
// failed run with its error, never dropped. Each result depends only on the
// spec and the run index, whatever batch or thread it lands on.

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "sim/sweep.h"
#include "sim/sweep_file.h"

namespace qcar::sim {

// The most runs one process takes on by default (qcar sweep --max-runs): the
// finished file is assembled in memory, about 300 bytes a run with every
// metric, so 10^6 runs need about 300 MB; split larger sweeps into shards.
inline constexpr std::int64_t kDefaultMaxRuns = 1'000'000;

// Throws InputError naming 'axes' (grid) or 'sampling.samples' when the
// shard holds more than max_runs runs, with the advice to shard.
void CheckSweepRunLimit(const SweepSpec& spec, const ShardRuns& shard, std::int64_t max_runs);

struct SweepRunOptions {
  int threads = 0;                             // 0: all hardware threads
  std::int64_t max_steps = kDefaultMaxSteps;   // RK4 steps per run
  // Asked before each chunk of runs is set up; false stops the sweep there
  // (a script's Ctrl-C). Unset: run to the end.
  std::function<bool()> keep_going;
};

// Runs every run of `shard` whose slot is not marked in `done` (empty: none
// done). `finished` is called, never concurrently, with each group of
// finished runs in no particular order (setup failures, then each batch as
// it completes), from the calling thread or a worker thread.
void RunSweepShard(const SweepSpec& spec, const ShardRuns& shard, const std::vector<bool>& done,
                   const SweepRunOptions& options,
                   const std::function<void(std::span<const SweepRunResult>)>& finished);

}  // namespace qcar::sim
