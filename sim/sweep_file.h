#pragma once
// The sweep result file (what `qcar sweep --out` writes, what
// `qcar sweep merge` joins, what the Python module returns as text):
//
//   # qcar sweep: spec=NAME sha256=HEX runs=N shard=i/n     identity line
//   # one row per run; SI units in brackets ...              units note
//   run,PARAMETER [unit]...,METRIC [unit]...,status,error    header
//   RUN,VALUE...,METRIC...,STATUS,ERROR                       one row per run
//
// STATUS is ok, diverged or failed; ERROR is empty or one double-quoted field
// ("" for a quote inside). Numbers are the shortest text that reads back to
// the same double, so a row is a function of the spec and the run index only:
// a resumed, sharded or merged sweep has exactly the bytes of a single run.

#include <cstdint>
#include <string>
#include <vector>

#include "sim/sweep.h"

namespace qcar::sim {

// The runs of one shard: run = index + k count for slot k = 0, 1, ...
struct ShardRuns {
  std::int64_t index = 0, count = 1, total = 0;  // total: runs of the whole sweep
  std::int64_t size() const { return total > index ? (total - index + count - 1) / count : 0; }
  bool Holds(std::int64_t run) const { return run >= 0 && run < total && run % count == index; }
  std::int64_t Slot(std::int64_t run) const { return (run - index) / count; }
  std::int64_t Run(std::int64_t slot) const { return index + slot * count; }
};

// A shard as given: "i/N" with 0 <= i < N.
struct Shard {
  std::int64_t index = 0, count = 1;
};
// Parses "i/N"; returns false (and `error`) for anything else.
bool ParseShard(const std::string& text, Shard& shard, std::string& error);

// The file's first three lines, each ending in '\n'.
std::string SweepPreamble(const SweepSpec& spec, const Shard& shard);

// One finished run, as the sweep runner (sim/sweep_run.h) reports it.
struct SweepRunResult {
  std::int64_t run = 0;
  std::vector<SweepValue> values;  // the parameter values, one per axis
  bool ok = false;
  std::string error;               // why not ok
  Metrics metrics;                 // when ok
};
// "diverged" for a run stopped by divergence, "failed" for any other error, "ok".
const char* SweepStatus(const SweepRunResult& result);

// The row of a run, ending in '\n'.
std::string SweepRow(const SweepSpec& spec, const SweepRunResult& result);

// The run index of a row ("17,0.5,..." -> 17), or -1 when it has none.
std::int64_t SweepRowIndex(const std::string& line);
// The STATUS cell of a row (ok, diverged, failed), or "" when malformed.
std::string SweepRowStatus(const std::string& line);
// Splits text into lines (without '\n'); a last line without '\n' is torn
// and not returned (complete_bytes stops before it).
std::vector<std::string> SplitLines(const std::string& text, std::size_t* complete_bytes = nullptr);

// A result file to merge: its name (for messages) and its bytes.
struct SweepFile {
  std::string name;
  std::string text;
};
// `qcar sweep merge`: checks that the files are shards of the same sweep
// (same spec hash, run count, shard count and column header), that no shard
// is given twice, that no run appears twice (naming both files) and that
// every run is present (else listing the missing runs and shards, naming
// `out_name`), and returns the merged file: the rows sorted by run after the
// preamble of an unsharded run, byte for byte what `qcar sweep` without
// --shard writes. Throws model::InputError naming the file, line and field.
std::string MergeSweepShards(const std::vector<SweepFile>& files, const std::string& out_name);

}  // namespace qcar::sim
