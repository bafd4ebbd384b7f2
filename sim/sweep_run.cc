#include "sim/sweep_run.h"

#include <mutex>
#include <set>

#include "model/error.h"
#include "sim/batch.h"

namespace qcar::sim {
namespace {

// Sampled roads (ISO 8608, files) set up at a time, in bytes: up to 1024 runs
// are set up together, and a long ISO 8608 road holds up to 32 MB.
constexpr std::size_t kRoadBytesPerChunk = std::size_t{256} << 20;
constexpr std::size_t kChunk = 1024;  // runs set up at a time (bounds memory)

}  // namespace

void CheckSweepRunLimit(const SweepSpec& spec, const ShardRuns& shard, std::int64_t max_runs) {
  const std::int64_t in_shard = shard.size();
  if (in_shard <= max_runs) return;
  const bool grid = spec.sampling == SamplingMethod::kGrid || spec.sampling == SamplingMethod::kList;
  throw model::InputError(spec.source, 0, grid ? "axes" : "sampling.samples",
                          std::to_string(spec.RunCount()) + " runs" +
                              (shard.count > 1 ? " (" + std::to_string(in_shard) + " in this shard)" : "") +
                              ", more than the limit of " + std::to_string(max_runs) +
                              " per process: split the sweep with --shard i/N, or raise the limit with --max-runs "
                              "(the finished file is assembled in memory, about 300 bytes a run)");
}

void RunSweepShard(const SweepSpec& spec, const ShardRuns& shard, const std::vector<bool>& done,
                   const SweepRunOptions& options,
                   const std::function<void(std::span<const SweepRunResult>)>& finished) {
  const std::int64_t in_shard = shard.size();
  SweepBuilder builder(spec, options.max_steps);
  std::mutex mutex;
  std::int64_t slot = 0;
  while (slot < in_shard) {
    if (options.keep_going && !options.keep_going()) return;
    // The next chunk of runs still to do, each run's values computed on demand.
    std::vector<SweepBuilder::Run> built;
    std::vector<SweepRunResult> runs;  // the built runs' index and values
    std::vector<SweepRunResult> setup_failures;
    std::set<const Road*> roads;
    std::size_t road_bytes = 0;
    for (; slot < in_shard && runs.size() + setup_failures.size() < kChunk && road_bytes <= kRoadBytesPerChunk;
         ++slot) {
      if (!done.empty() && done[static_cast<std::size_t>(slot)]) continue;
      SweepRunResult run;
      run.run = shard.Run(slot);
      run.values = SweepPoint(spec, run.run);
      try {
        built.push_back(builder.Build(run.values));
        if (roads.insert(built.back().road.get()).second) road_bytes += built.back().road->memory_bytes();
        runs.push_back(std::move(run));
      } catch (...) {  // bad input (or a library error it causes) fails this run only
        run.error = model::CurrentInputError("", "").what();
        setup_failures.push_back(std::move(run));
      }
    }
    if (!setup_failures.empty()) finished(setup_failures);
    std::vector<BatchRun> batch(built.size());
    for (std::size_t k = 0; k < built.size(); ++k) {
      BatchRun& r = batch[k];
      r.parameters = &built[k].setup.parameters;
      r.static_tire_force = built[k].setup.equilibrium.tire_force;
      r.road = built[k].road.get();
      r.h = built[k].grid.h;
      r.steps = built[k].grid.steps;
      r.t_end = built[k].t_end;
      r.divergence_limit = spec.divergence_limit;
      r.effects = &built[k].setup.effects;  // members with effects run on their own batched kernel
    }
    std::vector<BatchResult> results(batch.size());
    RunBatches(batch, results, options.threads, [&](std::span<const std::size_t> batch_done) {
      std::vector<SweepRunResult> group;
      group.reserve(batch_done.size());
      for (std::size_t k : batch_done) {
        SweepRunResult r = runs[k];
        r.ok = results[k].ok;
        r.error = results[k].error;
        r.metrics = results[k].metrics;
        group.push_back(std::move(r));
      }
      std::lock_guard<std::mutex> lock(mutex);
      finished(group);
    });
  }
}

}  // namespace qcar::sim
