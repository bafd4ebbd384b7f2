#pragma once
// The checkpoint of a running sweep, RESULTS.csv.partial: a preamble (the
// sweep's identity, units note and column header) and one row per finished
// run, appended as runs finish. The checkpoint is qcar's own working file;
// the finished RESULTS.csv starts with its column header instead, its
// identity in a JSON sidecar (tools/cmd_sweep.cc).
//
// One writer. The process that writes the checkpoint holds an exclusive
// flock(2) on it from the moment it appears until it is removed, and names
// itself in a sidecar file (PATH.owner: "pid N on HOST"), so a second sweep
// started on the same output (a Slurm array task started twice, a resubmission
// while the first still runs) fails at once with a message naming the holder,
// instead of both appending the same runs. A fresh checkpoint is built and
// locked under a temporary name and linked into place, so it is never
// visible unlocked or without its preamble. flock works across NFS clients
// on Linux (emulated with byte-range locks since 2.6.12); the host name in
// the owner file says where a PID lives.
//
// Repair on resume. A checkpoint written before locking existed, or by hand,
// may hold a run twice. Rows of identical content are the same deterministic
// result written twice: the extra copies are dropped (rewritten under a
// temporary name and renamed into place, the lock moving with it) and the
// sweep goes on, saying so. Rows that differ cannot both be right: the
// checkpoint is refused, naming the run and both lines.
//
// Memory. Scanning and finishing stream the file; what is kept per run is
// one 64-bit offset (for the finished file, the rows are assembled in memory
// in run order: about the file's size).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/output_file.h"
#include "sim/sweep_file.h"

namespace qcar::tools {

using sim::ShardRuns;

// Row counts by status, read from the file.
struct StatusCounts {
  std::int64_t ok = 0, diverged = 0, failed = 0;
};

class SweepCheckpoint {
 public:
  // Creates PATH holding `preamble`, locked. Throws InputError when it
  // exists (naming --resume, or the process that holds it).
  static SweepCheckpoint Create(const std::string& path, const std::string& preamble);
  // Takes over an existing PATH for --resume: locks it (or throws naming the
  // holder), checks its preamble, cuts off a torn last line, checks every row
  // belongs to `shard`, repairs identical duplicates (appending a note to
  // `notes`) and refuses differing ones. done[slot] tells which runs it holds.
  static SweepCheckpoint Resume(const std::string& path, const std::string& preamble, const ShardRuns& shard,
                                std::vector<bool>& done, std::vector<std::string>& notes);
  // Whether PATH exists (as anything).
  static bool Exists(const std::string& path);
  // Throws InputError naming the holder when another process holds PATH's
  // lock; returns otherwise (also when PATH cannot be opened).
  static void FailIfHeld(const std::string& path);

  SweepCheckpoint(SweepCheckpoint&& other) noexcept;
  SweepCheckpoint& operator=(SweepCheckpoint&&) = delete;
  ~SweepCheckpoint();

  // Rows (each ending in '\n'); durable at the next Flush, which Append runs
  // once `flush_interval_s` has passed since the last one (0: every Append).
  // Each Flush is an fsync, so the interval trades work lost at a kill
  // against time spent waiting on the disk.
  void Append(const std::string& rows);
  void set_flush_interval_s(double seconds) { flush_interval_ns_ = static_cast<std::int64_t>(seconds * 1e9); }
  void Flush();

  // Every run of `shard` exactly once: writes `header` and then the rows
  // sorted by run to `out` (model::WriteOutputFile with `options`), calls
  // `written` with that text (to write what describes it, before the
  // checkpoint goes), removes the checkpoint and its owner file, and returns
  // the counts by status, read from the file. Throws InputError when a run is
  // missing or held twice with different content.
  StatusCounts Finish(const std::string& out, const ShardRuns& shard, const std::string& header,
                      const std::function<void(const std::string& text)>& written,
                      const model::OutputOptions& options = {});

 private:
  SweepCheckpoint(std::string path, int fd, std::string preamble);

  std::string path_;
  int fd_ = -1;
  std::string preamble_;
  std::string pending_;
  std::int64_t last_flush_ns_ = 0;
  std::int64_t flush_interval_ns_ = 250'000'000;
};

}  // namespace qcar::tools
