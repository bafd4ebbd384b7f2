// qcar sweep: parameter sweeps on the batched engine.
//
//   qcar sweep SPEC.json --out RESULTS.csv [--threads N] [--shard i/N] [--resume]
//   qcar sweep merge SHARD1.csv SHARD2.csv ... --out ALL.csv
//
// Output safety. Rows are appended to RESULTS.csv.partial as batches finish
// and the file is fsync'd at most every 0.25 s (a checkpoint): a kill loses
// at most the work since the last checkpoint, never a written row. One
// process writes it, under an exclusive lock (tools/sweep_checkpoint.h: a
// second writer fails at once naming the first; --resume repairs identical
// duplicate rows and refuses differing ones). A torn last line (a kill in the
// middle of a write) is cut off on --resume. When every run is in, the rows
// are sorted by run index and written to RESULTS.csv atomically
// (model/output_file.h), its identity (spec, hash, runs, shard, units) in
// the JSON sidecar RESULTS.csv.json (sim/sweep_file.h), and the partial file
// is removed; the results file starts with its column header, so numpy and
// pandas read it with no options. Runs are generated
// on demand from their index (sim/sweep.h, SweepPoint). Because
// each run's result depends only on the spec and its index (the engine's lanes
// agree bitwise with the scalar path whatever batch a run lands in), a
// resumed sweep writes the same bytes as an uninterrupted one.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/output_file.h"
#include "sim/metrics.h"
#include "sim/sweep.h"
#include "sim/sweep_file.h"
#include "sim/sweep_run.h"
#include "tools/commands.h"
#include "tools/outputs.h"
#include "tools/sweep_checkpoint.h"

namespace qcar::tools {
namespace {

using Clock = std::chrono::steady_clock;

struct SweepArguments {
  std::string spec;
  std::string out;
  int threads = 0;
  std::string shard = "0/1";
  bool resume = false;
  bool force = false;
  std::int64_t max_runs = 0;   // set from kDefaultMaxRuns
  std::int64_t max_steps = 0;  // set from sim::kDefaultMaxSteps
  double checkpoint_every_s = 0.25;
  std::vector<std::string> merge_inputs;
  std::string merge_out;
};

sim::Shard ParseShard(const std::string& text) {
  sim::Shard shard;
  if (std::string error; !sim::ParseShard(text, shard, error)) throw CLI::ValidationError("--shard", error);
  return shard;
}

// Draws a bar with rate and ETA on stderr, when stderr is a terminal.
class Progress {
 public:
  Progress(std::int64_t total, std::int64_t done) : total_(total), done_(done), start_done_(done) {
    enabled_ = ::isatty(STDERR_FILENO) != 0 && total > 0;
  }
  void Add(std::int64_t n) {
    done_ += n;
    if (!enabled_) return;
    const auto now = Clock::now();
    if (now - last_ < std::chrono::milliseconds(100) && done_ < total_) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? static_cast<double>(done_ - start_done_) / elapsed : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total_ - done_) / rate : 0.0;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * static_cast<double>(done_) / static_cast<double>(total_));
    std::fprintf(stderr, "\r[%s%s] %lld/%lld runs  %.0f runs/s  ETA %d:%02d ", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(kWidth - filled), '.').c_str(), static_cast<long long>(done_),
                 static_cast<long long>(total_), rate, static_cast<int>(eta) / 60, static_cast<int>(eta) % 60);
    std::fflush(stderr);
  }
  void End() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  std::int64_t total_, done_, start_done_;
  bool enabled_ = false;
  Clock::time_point start_ = Clock::now(), last_ = Clock::now() - std::chrono::seconds(1);
};

int RunSweep(const SweepArguments& a) {
  if (a.out.empty()) throw CLI::ValidationError("--out", "qcar sweep needs --out RESULTS.csv");
  if (a.max_runs < 1) throw CLI::ValidationError("--max-runs", "must be at least 1");
  if (a.max_steps < 1) throw CLI::ValidationError("--max-steps", "must be at least 1");
  if (!(a.checkpoint_every_s >= 0 && a.checkpoint_every_s <= 86400)) {  // NaN fails too
    throw CLI::ValidationError("--checkpoint-every", "must be between 0 and 86400 seconds");
  }
  const sim::Shard shard = ParseShard(a.shard);
  const sim::SweepSpec spec =
      sim::ParseSweepSpec(model::ReadFile(a.spec, model::InputKind::kDocument), a.spec, a.max_steps);
  // The spec, its vehicle and law files and a road file are read: check the
  // output now, not after the sweep.
  CheckOutputs({{"--out", a.out, "the sweep keeps a checkpoint (OUT.partial) beside its output; write to a file"},
                {"--out (its sidecar)", sim::SweepSidecarPath(a.out), ""}},
               a.force);
  const std::string preamble = sim::SweepPreamble(spec, shard);
  const std::string partial = a.out + ".partial";
  const sim::ShardRuns runs{shard.index, shard.count, spec.RunCount()};
  const std::int64_t in_shard = runs.size();
  sim::CheckSweepRunLimit(spec, runs, a.max_runs);

  std::vector<bool> done;
  std::vector<std::string> notes;
  const bool fresh = !SweepCheckpoint::Exists(partial);
  if (!fresh && !a.resume) {
    SweepCheckpoint::FailIfHeld(partial);  // another sweep may be writing it right now: say so
    throw model::InputError(partial, 0, "--resume",
                            "an interrupted sweep left this checkpoint: continue it with --resume, or delete it");
  }
  SweepCheckpoint checkpoint = fresh ? SweepCheckpoint::Create(partial, preamble)
                                     : SweepCheckpoint::Resume(partial, preamble, runs, done, notes);
  if (fresh) done.assign(static_cast<std::size_t>(in_shard), false);
  checkpoint.set_flush_interval_s(a.checkpoint_every_s);
  for (const std::string& note : notes) std::cerr << "qcar: " << note << "\n";
  const auto already = static_cast<std::int64_t>(std::count(done.begin(), done.end(), true));
  if (!fresh) {
    std::cerr << "qcar: resuming " << a.out << ": " << already << " of " << in_shard << " runs already done\n";
  }

  Progress progress(in_shard, already);
  sim::RunSweepShard(spec, runs, done, {a.threads, a.max_steps, nullptr}, [&](std::span<const sim::SweepRunResult> finished) {
    std::string rows;
    for (const sim::SweepRunResult& r : finished) rows += sim::SweepRow(spec, r);
    checkpoint.Append(rows);
    progress.Add(static_cast<std::int64_t>(finished.size()));
  });
  progress.End();

  // Every run of the shard exactly once, sorted, written atomically; the
  // counts come from the file, so a resumed sweep counts the earlier rows too.
  const StatusCounts counts = checkpoint.Finish(
      a.out, runs, sim::SweepHeader(spec),
      [&](const std::string& text) {
        model::WriteOutputFile(sim::SweepSidecarPath(a.out),
                               sim::SweepSidecarText(sim::IdentityOf(spec, shard), a.out, text),
                               {a.force, "--out (its sidecar)"});
      },
      {a.force, "--out"});
  std::cerr << "qcar: " << in_shard << " runs (" << counts.ok << " ok, " << counts.failed << " failed, "
            << counts.diverged << " diverged) -> " << a.out << "\n";
  return kExitOk;
}

int RunMerge(const SweepArguments& a) {
  if (a.merge_out.empty()) throw CLI::ValidationError("--out", "qcar sweep merge needs --out ALL.csv");
  if (a.merge_inputs.empty()) throw CLI::ValidationError("merge", "give the shard files to merge");
  std::vector<sim::SweepFile> files;
  for (const std::string& file : a.merge_inputs) {
    const std::string sidecar = sim::SweepSidecarPath(file);
    files.push_back({file, model::ReadFile(file),
                     SweepCheckpoint::Exists(sidecar)
                         ? std::optional<std::string>(model::ReadFile(sidecar, model::InputKind::kDocument))
                         : std::nullopt});
  }
  const sim::MergedSweep merged = sim::MergeSweepShards(files, a.merge_out);
  const bool to_stdout = model::IsStandardOutput(a.merge_out);
  CheckOutputs({{"--out", a.merge_out, ""},
                {"--out (its sidecar)", to_stdout ? "" : sim::SweepSidecarPath(a.merge_out), ""}},
               a.force);
  model::WriteOutputFile(a.merge_out, merged.text, {a.force, "--out"});
  if (!to_stdout) {
    model::WriteOutputFile(sim::SweepSidecarPath(a.merge_out),
                           sim::SweepSidecarText(merged.identity, a.merge_out, merged.text),
                           {a.force, "--out (its sidecar)"});
  }
  std::cerr << "qcar: merged " << a.merge_inputs.size() << " shard(s), " << merged.identity.runs << " runs -> "
            << a.merge_out << "\n";
  return kExitOk;
}

// The spec format, for --help: its fields, parameter paths and metrics (the
// full description is sim/sweep.h and the README's "qcar sweep").
std::string SpecHelp() {
  std::string metrics;
  for (const sim::MetricDefinition& m : sim::MetricDefinitions()) {
    metrics += (metrics.empty() ? "" : ", ") + std::string(m.key) + " [" + m.unit + "]";
  }
  return "SPEC.json (schema qcar.sweep, version 1), fields:\n"
         "  vehicle       preset (light, heavy), vehicle file (relative to the spec) or vehicle object\n"
         "  road          the base road, qcar sim --road syntax (SI); a file: road's unitless columns need\n"
         "                \"assume_si\": true\n"
         "  t_end         s;  dt  s (optional; default: qcar sim's choice per run)\n"
         "  model         nonlinear | linear-fit | tangent-linear (optional)\n"
         "  extrapolate   polynomial | linear | error (optional)\n"
         "  sampling      {\"method\": \"grid\"} | {\"method\": \"lhs\"|\"random\", \"samples\": N, \"seed\": S}\n"
         "                | {\"method\": \"list\"}\n"
         "  axes          [{\"parameter\": PATH, \"values\": [...]} | {\"parameter\": PATH, \"range\": [lo, hi],\n"
         "                \"count\": n, \"spacing\": \"linear\"|\"log\"}, ...]\n"
         "  metrics       metric keys (optional; default all);  divergence_limit  m (optional, default 10)\n"
         "PATH: sprung_mass, unsprung_mass [kg], gravity [m/s^2]; spring|damper|tire.rate [N/m, N*s/m],\n"
         "  .rate_scale, .force_scale, .input_scale [1], .coefficient[k] [SI]; road.KEY (road.speed [m/s],\n"
         "  road.class [A..H], road.seed, ...); t_end, dt [s]\n"
         "Metrics: " + metrics + "\n"
         "RESULTS.csv starts with its header (run, parameters and metrics with SI units in brackets, status,\n"
         "error); its identity (spec, hashes, runs, shard, columns) is in the sidecar RESULTS.csv.json.";
}

}  // namespace

void AddSweepCommand(CLI::App& app, CommandAction& action) {
  static SweepArguments arguments;
  CLI::App* sweep = app.add_subcommand("sweep", "Run a parameter sweep on the batched engine");
  sweep->footer(SpecHelp());
  sweep->add_option("spec", arguments.spec, "sweep specification (JSON, schema qcar.sweep)");
  sweep->add_option("--out", arguments.out, "results CSV (one row per run, SI units in the header)");
  sweep->add_option("--threads", arguments.threads, "worker threads (default: all hardware threads)")
      ->check(CLI::NonNegativeNumber);
  sweep->add_option("--shard", arguments.shard, "run shard i of N (0-based, e.g. $SLURM_ARRAY_TASK_ID/8)");
  sweep->add_flag("--resume", arguments.resume, "continue an interrupted sweep from its checkpoint");
  AddForceFlag(*sweep, arguments.force);
  arguments.max_runs = sim::kDefaultMaxRuns;
  arguments.max_steps = sim::kDefaultMaxSteps;
  sweep->add_option("--max-runs", arguments.max_runs, "most runs this process takes on (default 1000000)");
  sweep->add_option("--max-steps", arguments.max_steps, "most RK4 steps per run (default 100000000)");
  sweep->add_option("--checkpoint-every", arguments.checkpoint_every_s,
                    "seconds between fsyncs of the checkpoint (default 0.25; 0: after every batch of runs)");
  CLI::App* merge = sweep->add_subcommand("merge", "Join shard result files, checking completeness and duplicates");
  merge->add_option("files", arguments.merge_inputs, "shard result files")->required();
  merge->add_option("--out", arguments.merge_out, "merged results CSV (- for stdout)")->required();
  AddForceFlag(*merge, arguments.force);
  sweep->callback([&action, sweep, merge] {
    if (merge->parsed()) {
      action = [] { return RunMerge(arguments); };
    } else {
      if (arguments.spec.empty()) throw CLI::RequiredError("SPEC.json");
      (void)sweep;
      action = [] { return RunSweep(arguments); };
    }
  });
}

}  // namespace qcar::tools
