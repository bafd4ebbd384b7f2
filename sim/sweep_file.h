#pragma once
// The sweep result file (what `qcar sweep --out` writes, what
// `qcar sweep merge` joins, what the Python module returns as text) starts
// with its column header, so that numpy and pandas read it with no options:
//
//   run,PARAMETER [unit]...,METRIC [unit]...,status,error    header
//   RUN,VALUE...,METRIC...,STATUS,ERROR                       one row per run
//
// Its identity (spec name and hash, run count, shard, the columns and their
// units, the results' own SHA-256) is in the JSON sidecar RESULTS.csv.json
// (schema qcar.sweep_results). The checkpoint RESULTS.csv.partial is qcar's
// working file: it carries the same identity as its first line
//
//   # qcar sweep: spec=NAME sha256=HEX runs=N shard=i/n
//   # one row per run; SI units in brackets ...
//   run,...                                                   the header
//
// STATUS is ok, diverged or failed; ERROR is empty or the message with no
// comma, quote or line break (',' as ';', '"' as '\''), so no cell needs
// quoting. Numbers are the shortest text that reads back to the same double,
// so a row is a function of the spec and the run index only: a resumed,
// sharded or merged sweep has exactly the bytes of a single run.

#include <cstdint>
#include <optional>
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

// The checkpoint's first three lines (identity, units note, header), each
// ending in '\n'.
std::string SweepPreamble(const SweepSpec& spec, const Shard& shard);
// The column header, the result file's first line, ending in '\n'.
std::string SweepHeader(const SweepSpec& spec);

// What a result file's rows belong to.
struct SweepIdentity {
  std::string spec;         // the spec file's name, without directories
  std::string spec_sha256;  // of the spec's bytes
  std::int64_t runs = 0;    // of the whole sweep
  Shard shard;
};
SweepIdentity IdentityOf(const SweepSpec& spec, const Shard& shard);

// "RESULTS.csv" -> "RESULTS.csv.json".
std::string SweepSidecarPath(const std::string& results);
// The sidecar of the result file `results` (its name, for the document)
// holding `text`: schema qcar.sweep_results version 1 with results,
// results_sha256, rows, spec, spec_sha256, runs, shard {index, count},
// columns [{name, unit}] (unit null for status and error), units, status,
// qcar_version. Ends in '\n'.
std::string SweepSidecarText(const SweepIdentity& identity, const std::string& results, const std::string& text);
// The identity in the sidecar `sidecar_name` (holding `sidecar_text`) of the
// result file `results` (holding `text`). Throws model::InputError naming
// the sidecar and the field: not the schema, a field missing or of the wrong
// type, a results_sha256 that does not match `text` (the file changed, or
// the sidecar belongs to another run).
SweepIdentity ReadSweepSidecar(const std::string& sidecar_name, const std::string& sidecar_text,
                               const std::string& results, const std::string& text);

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

// A result file to merge: its name (for messages), its bytes and its
// sidecar's (nullopt: there is none).
struct SweepFile {
  std::string name;
  std::string text;
  std::optional<std::string> sidecar;
};
// The merged file and its identity (shard 0/1), for its sidecar.
struct MergedSweep {
  std::string text;
  SweepIdentity identity;
};
// `qcar sweep merge`: checks that the files are shards of the same sweep
// (each sidecar matching its file; same spec hash, run count, shard count
// and column header), that no shard
// is given twice, that no run appears twice (naming both files) and that
// every run is present (else listing the missing runs and shards, naming
// `out_name`), and returns the merged file: the rows sorted by run after the
// header, byte for byte what `qcar sweep` without --shard writes. Throws
// model::InputError naming the file (or sidecar), line and field.
MergedSweep MergeSweepShards(const std::vector<SweepFile>& files, const std::string& out_name);

}  // namespace qcar::sim
