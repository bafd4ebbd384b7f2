// qcar sweep: parameter sweeps on the batched engine (issue 6).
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
// (model/output_file.h), and the partial file is removed. Runs are generated
// on demand from their index (sim/sweep.h, SweepPoint). Because
// each run's result depends only on the spec and its index (the engine's lanes
// agree bitwise with the scalar path whatever batch a run lands in), a
// resumed sweep writes the same bytes as an uninterrupted one.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/output_file.h"
#include "sim/batch.h"
#include "sim/sweep.h"
#include "tools/commands.h"
#include "tools/outputs.h"
#include "tools/sweep_checkpoint.h"
#include "tools/sweep_rows.h"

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
  std::vector<std::string> merge_inputs;
  std::string merge_out;
};

struct Shard {
  std::int64_t index = 0, count = 1;
};

Shard ParseShard(const std::string& text) {
  Shard s;
  const std::size_t slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    s.index = std::stoll(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    s.count = std::stoll(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw CLI::ValidationError("--shard", "expected i/N with 0 <= i < N, e.g. 3/8, got '" + text + "'");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) {
    throw CLI::ValidationError("--shard", "expected i/N with 0 <= i < N (0-based, as Slurm's array index), got '" +
                                              text + "'");
  }
  return s;
}

// The first line of every output file: what the rows belong to. Resume and
// merge compare it.
std::string IdentityLine(const sim::SweepSpec& spec, const Shard& shard) {
  return "# qcar sweep: spec=" + std::filesystem::path(spec.source).filename().string() + " sha256=" + spec.sha256 +
         " runs=" + std::to_string(spec.RunCount()) + " shard=" + std::to_string(shard.index) + "/" +
         std::to_string(shard.count);
}

std::string Header(const sim::SweepSpec& spec) {
  std::string h = "run";
  for (const sim::SweepAxis& a : spec.axes) h += "," + a.parameter + " [" + sim::ParameterUnit(a.parameter) + "]";
  for (const sim::MetricDefinition* m : spec.metrics) h += "," + std::string(m->key) + " [" + m->unit + "]";
  return h + ",status,error\n";
}

std::string Preamble(const sim::SweepSpec& spec, const Shard& shard) {
  return IdentityLine(spec, shard) + "\n" +
         "# one row per run; SI units in brackets ([1]: dimensionless, [-]: text); status ok|diverged|failed\n" +
         Header(spec);
}

std::string Quote(const std::string& text) {
  std::string q = "\"";
  for (char c : text) {
    if (c == '"') q += '"';
    q += c == '\n' ? ' ' : c;
  }
  return q + "\"";
}

std::string Row(std::int64_t run, const std::vector<sim::SweepValue>& values, const sim::SweepSpec& spec,
                const sim::BatchResult* result, const std::string& error) {
  std::string row = std::to_string(run);
  for (const sim::SweepValue& v : values) row += "," + sim::FormatSweepValue(v);
  const bool ok = result != nullptr && result->ok;
  for (const sim::MetricDefinition* m : spec.metrics) {
    row += ",";
    if (!ok) continue;
    if (const std::optional<double> value = m->value(result->metrics)) row += sim::FormatSweepValue(*value);
  }
  const std::string why = result != nullptr && !result->ok ? result->error : error;
  const char* status = ok ? "ok" : why.rfind("the simulation diverged", 0) == 0 ? "diverged" : "failed";
  row += std::string(",") + status + "," + (ok ? "" : Quote(why));
  return row + "\n";
}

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


// The most runs one process takes on by default (qcar sweep --max-runs): the
// finished file is assembled in memory, about 300 bytes a run with every
// metric, so 10^6 runs need about 300 MB; split larger sweeps with --shard.
constexpr std::int64_t kDefaultMaxRuns = 1'000'000;
// Sampled roads (ISO 8608, files) set up at a time, in bytes: up to 1024 runs
// are set up together, and a long ISO 8608 road holds up to 32 MB.
constexpr std::size_t kRoadBytesPerChunk = std::size_t{256} << 20;

int RunSweep(const SweepArguments& a) {
  if (a.out.empty()) throw CLI::ValidationError("--out", "qcar sweep needs --out RESULTS.csv");
  if (a.max_runs < 1) throw CLI::ValidationError("--max-runs", "must be at least 1");
  if (a.max_steps < 1) throw CLI::ValidationError("--max-steps", "must be at least 1");
  const Shard shard = ParseShard(a.shard);
  const sim::SweepSpec spec = sim::ParseSweepSpec(model::ReadFile(a.spec, model::InputKind::kDocument), a.spec, a.max_steps);
  // The spec, its vehicle and law files and a road file are read: check the
  // output now, not after the sweep.
  CheckOutputs({{"--out", a.out, "the sweep keeps a checkpoint (OUT.partial) beside its output; write to a file"}},
               a.force);
  const std::string preamble = Preamble(spec, shard);
  const std::string partial = a.out + ".partial";
  const ShardRuns runs{shard.index, shard.count, spec.RunCount()};
  const std::int64_t in_shard = runs.size();
  if (in_shard > a.max_runs) {
    const bool grid = spec.sampling == sim::SamplingMethod::kGrid;
    throw model::InputError(a.spec, 0, grid ? "axes" : "sampling.samples",
                            std::to_string(spec.RunCount()) + " runs" +
                                (shard.count > 1 ? " (" + std::to_string(in_shard) + " in this shard)" : "") +
                                ", more than the limit of " + std::to_string(a.max_runs) +
                                " per process: split the sweep with --shard i/N, or raise the limit with --max-runs "
                                "(the finished file is assembled in memory, about 300 bytes a run)");
  }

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
  for (const std::string& note : notes) std::cerr << "qcar: " << note << "\n";
  const auto already = static_cast<std::int64_t>(std::count(done.begin(), done.end(), true));
  if (!fresh) {
    std::cerr << "qcar: resuming " << a.out << ": " << already << " of " << in_shard << " runs already done\n";
  }

  Progress progress(in_shard, already);
  sim::SweepBuilder builder(spec, a.max_steps);
  constexpr std::size_t kChunk = 1024;  // runs set up at a time (bounds memory)
  std::mutex mutex;
  std::int64_t slot = 0;
  while (slot < in_shard) {
    // The next chunk of runs still to do, each run's values computed on demand.
    std::vector<sim::SweepBuilder::Run> built;
    std::vector<std::int64_t> index;
    std::vector<std::vector<sim::SweepValue>> values;
    std::string setup_failures;
    std::int64_t setup_failed = 0;
    std::set<const sim::Road*> roads;
    std::size_t road_bytes = 0;
    for (; slot < in_shard && index.size() + static_cast<std::size_t>(setup_failed) < kChunk &&
           road_bytes <= kRoadBytesPerChunk;
         ++slot) {
      if (done[static_cast<std::size_t>(slot)]) continue;
      const std::int64_t run = runs.Run(slot);
      std::vector<sim::SweepValue> point = sim::SweepPoint(spec, run);
      try {
        built.push_back(builder.Build(point));
        if (roads.insert(built.back().road.get()).second) road_bytes += built.back().road->memory_bytes();
        index.push_back(run);
        values.push_back(std::move(point));
      } catch (...) {  // bad input (or a library error it causes) fails this run only
        const model::InputError e = model::CurrentInputError("", "");
        setup_failures += Row(run, point, spec, nullptr, e.what());
        ++setup_failed;
      }
    }
    if (!setup_failures.empty()) {
      checkpoint.Append(setup_failures);
      progress.Add(setup_failed);
    }
    std::vector<sim::BatchRun> batch(built.size());
    for (std::size_t k = 0; k < built.size(); ++k) {
      sim::BatchRun& r = batch[k];
      r.parameters = &built[k].setup.parameters;
      r.static_tire_force = built[k].setup.equilibrium.tire_force;
      r.road = built[k].road.get();
      r.h = built[k].grid.h;
      r.steps = built[k].grid.steps;
      r.t_end = built[k].t_end;
      r.divergence_limit = spec.divergence_limit;
      r.effects = &built[k].setup.effects;  // members with effects run on their own batched kernel
    }
    std::vector<sim::BatchResult> results(batch.size());
    sim::RunBatches(batch, results, a.threads, [&](std::span<const std::size_t> finished) {
      std::string rows;
      for (std::size_t k : finished) rows += Row(index[k], values[k], spec, &results[k], "");
      std::lock_guard<std::mutex> lock(mutex);
      checkpoint.Append(rows);
      progress.Add(static_cast<std::int64_t>(finished.size()));
    });
  }
  progress.End();

  // Every run of the shard exactly once, sorted, written atomically; the
  // counts come from the file, so a resumed sweep counts the earlier rows too.
  const StatusCounts counts = checkpoint.Finish(a.out, runs, {a.force, "--out"});
  std::cerr << "qcar: " << in_shard << " runs (" << counts.ok << " ok, " << counts.failed << " failed, "
            << counts.diverged << " diverged) -> " << a.out << "\n";
  return kExitOk;
}

// "# qcar sweep: spec=... sha256=H runs=N shard=i/n" -> its fields.
std::map<std::string, std::string> IdentityFields(const std::string& line, const std::string& file) {
  const std::string prefix = "# qcar sweep: ";
  if (line.rfind(prefix, 0) != 0) throw model::InputError(file, 1, "", "not a qcar sweep result file");
  std::map<std::string, std::string> fields;
  std::stringstream stream(line.substr(prefix.size()));
  std::string item;
  while (stream >> item) {
    const std::size_t eq = item.find('=');
    if (eq != std::string::npos) fields[item.substr(0, eq)] = item.substr(eq + 1);
  }
  for (const char* key : {"spec", "sha256", "runs", "shard"}) {
    if (!fields.count(key)) throw model::InputError(file, 1, key, "missing in the identity line");
  }
  return fields;
}

int RunMerge(const SweepArguments& a) {
  if (a.merge_out.empty()) throw CLI::ValidationError("--out", "qcar sweep merge needs --out ALL.csv");
  if (a.merge_inputs.empty()) throw CLI::ValidationError("merge", "give the shard files to merge");
  std::map<std::string, std::string> identity;
  std::vector<std::string> rest;  // preamble lines after the identity line
  std::map<std::int64_t, std::pair<std::string, std::string>> rows;  // run -> (row, file)
  std::int64_t shard_count = 0;
  std::set<std::int64_t> shards_seen;
  for (const std::string& file : a.merge_inputs) {
    const std::string text = model::ReadFile(file);
    std::size_t complete = 0;
    const std::vector<std::string> lines = SplitLines(text, &complete);
    if (complete != text.size()) throw model::InputError(file, static_cast<int>(lines.size() + 1), "", "torn last line");
    if (lines.size() < 3) throw model::InputError(file, 1, "", "not a qcar sweep result file");
    auto fields = IdentityFields(lines[0], file);
    const Shard shard = ParseShard(fields["shard"]);
    if (identity.empty()) {
      identity = fields;
      rest = {lines[1], lines[2]};
      shard_count = shard.count;
    } else {
      for (const char* key : {"sha256", "runs"}) {
        if (fields[key] != identity[key]) {
          throw model::InputError(file, 1, key, "differs from " + a.merge_inputs[0] + " ('" + fields[key] + "' vs '" +
                                                    identity[key] + "'): not shards of the same sweep");
        }
      }
      if (shard.count != shard_count) throw model::InputError(file, 1, "shard", "shard count differs from the first file's");
      if (lines[2] != rest[1]) throw model::InputError(file, 3, "", "column header differs from the first file's");
    }
    if (!shards_seen.insert(shard.index).second) {
      throw model::InputError(file, 1, "shard", "shard " + fields["shard"] + " given twice");
    }
    for (std::size_t i = 3; i < lines.size(); ++i) {
      const std::int64_t run = RowIndex(lines[i]);
      if (run < 0) throw model::InputError(file, static_cast<int>(i + 1), "run", "not a result row");
      if (run % shard.count != shard.index) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "run " + std::to_string(run) + " does not belong to shard " + fields["shard"]);
      }
      auto [it, inserted] = rows.emplace(run, std::make_pair(lines[i] + "\n", file));
      if (!inserted) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "duplicate: run " + std::to_string(run) + " is also in " + it->second.second);
      }
    }
  }
  std::int64_t total = 0;
  try {
    total = std::stoll(identity["runs"]);
  } catch (const std::exception&) {
    throw model::InputError(a.merge_inputs[0], 1, "runs", "expected a run count, found '" + identity["runs"] + "'");
  }
  std::vector<std::int64_t> missing;
  for (std::int64_t i = 0; i < total; ++i) {
    if (!rows.count(i)) missing.push_back(i);
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(missing.size(), 10); ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    std::string shards;
    for (std::int64_t s = 0; s < shard_count; ++s) {
      if (!shards_seen.count(s)) shards += (shards.empty() ? "" : ", ") + std::to_string(s) + "/" + std::to_string(shard_count);
    }
    throw model::InputError(a.merge_out, 0, "run",
                            "incomplete: " + std::to_string(missing.size()) + " of " + std::to_string(total) +
                                " runs missing (" + list + (missing.size() > 10 ? ", ..." : "") + ")" +
                                (shards.empty() ? "" : "; shards not given: " + shards));
  }
  CheckOutputs({{"--out", a.merge_out, ""}}, a.force);
  std::string output = "# qcar sweep: spec=" + identity["spec"] + " sha256=" + identity["sha256"] +
                       " runs=" + identity["runs"] + " shard=0/1\n" + rest[0] + "\n" + rest[1] + "\n";
  for (const auto& [run, row] : rows) output += row.first;
  model::WriteOutputFile(a.merge_out, output, {a.force, "--out"});
  std::cerr << "qcar: merged " << a.merge_inputs.size() << " shard(s), " << total << " runs -> " << a.merge_out << "\n";
  return kExitOk;
}

}  // namespace

void AddSweepCommand(CLI::App& app, CommandAction& action) {
  static SweepArguments arguments;
  CLI::App* sweep = app.add_subcommand("sweep", "Run a parameter sweep on the batched engine (see README)");
  sweep->add_option("spec", arguments.spec, "sweep specification (JSON, schema qcar.sweep)");
  sweep->add_option("--out", arguments.out, "results CSV (one row per run, SI units in the header)");
  sweep->add_option("--threads", arguments.threads, "worker threads (default: all hardware threads)")
      ->check(CLI::NonNegativeNumber);
  sweep->add_option("--shard", arguments.shard, "run shard i of N (0-based, e.g. $SLURM_ARRAY_TASK_ID/8)");
  sweep->add_flag("--resume", arguments.resume, "continue an interrupted sweep from its checkpoint");
  AddForceFlag(*sweep, arguments.force);
  arguments.max_runs = kDefaultMaxRuns;
  arguments.max_steps = sim::kDefaultMaxSteps;
  sweep->add_option("--max-runs", arguments.max_runs, "most runs this process takes on (default 1000000)");
  sweep->add_option("--max-steps", arguments.max_steps, "most RK4 steps per run (default 100000000)");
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
