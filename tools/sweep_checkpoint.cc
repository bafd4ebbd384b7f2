#include "tools/sweep_checkpoint.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>

#include "model/atomic_file.h"
#include "model/output_file.h"
#include "model/error.h"
#include "sim/sweep_file.h"

namespace qcar::tools {
namespace {

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string OwnerPath(const std::string& path) { return path + ".owner"; }

// Who holds the lock, from the owner file ("pid N on HOST since T").
std::string Holder(const std::string& path) {
  std::string text;
  try {
    text = model::ReadFile(OwnerPath(path));
  } catch (const model::InputError&) {
    return "a process that has not named itself yet";
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text.empty() ? "a process that has not named itself yet" : text;
}

[[noreturn]] void FailHeld(const std::string& path) {
  throw model::InputError(path, 0, "--out",
                          "another sweep (" + Holder(path) +
                              ") is writing this checkpoint; wait for it to finish or stop it (two writers would "
                              "run the same runs twice)");
}

[[noreturn]] void FailSystem(const std::string& path, const std::string& what) {
  throw model::InputError(path, 0, "--out", what + ": " + std::strerror(errno));
}

void WriteOwner(const std::string& path) {
  char host[256] = "unknown host";
  if (::gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "unknown host");
  host[sizeof host - 1] = '\0';
  const std::time_t now = std::time(nullptr);
  char when[32] = "";
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  model::WriteOutputFile(OwnerPath(path), "pid " + std::to_string(::getpid()) + " on " + host + " since " +
                                                  when + "\n");
}

// Locks fd without waiting; false when another process holds it.
bool TryLock(int fd) {
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    if (errno == EWOULDBLOCK) return false;
    return false;
  }
  return true;
}

// Whether fd is still the file at path (it may have been finished and
// removed, or replaced by a repair, between our open and our lock).
bool StillAt(int fd, const std::string& path) {
  struct stat a, b;
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

void WriteAll(int fd, const char* data, std::size_t size, const std::string& path) {
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd, data + written, size - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      FailSystem(path, "write failed");
    }
    written += static_cast<std::size_t>(n);
  }
}

// A new file beside `path`, locked: where a checkpoint is built before it
// is linked or renamed into place.
int CreateLockedTemporary(const std::string& path, std::string& temp) {
  std::vector<char> name(path.begin(), path.end());
  const char suffix[] = ".XXXXXX";
  name.insert(name.end(), suffix, suffix + sizeof suffix);  // with the terminating NUL
  const int fd = ::mkstemp(name.data());
  if (fd < 0) FailSystem(path, "cannot create the checkpoint file");
  temp = name.data();
  if (!TryLock(fd)) {  // nobody else knows the name yet
    ::close(fd);
    ::unlink(temp.c_str());
    FailSystem(path, "cannot lock the checkpoint file");
  }
  return fd;
}

// Reads fd from the start line by line, with each line's byte offset.
class LineScanner {
 public:
  explicit LineScanner(int fd) : fd_(fd) {}

  // The next complete line (without '\n'); false at the end. A last line
  // without '\n' is torn: it is not returned, and complete_bytes() stops
  // before it.
  bool Next(std::string& line, std::int64_t& offset) {
    while (true) {
      const std::size_t newline = buffer_.find('\n', position_);
      if (newline != std::string::npos) {
        line.assign(buffer_, position_, newline - position_);
        offset = buffer_start_ + static_cast<std::int64_t>(position_);
        position_ = newline + 1;
        complete_ = buffer_start_ + static_cast<std::int64_t>(position_);
        return true;
      }
      buffer_start_ += static_cast<std::int64_t>(position_);
      buffer_.erase(0, position_);
      position_ = 0;
      char chunk[1 << 16];
      const ssize_t n = ::pread(fd_, chunk, sizeof chunk, buffer_start_ + static_cast<std::int64_t>(buffer_.size()));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }
  std::int64_t complete_bytes() const { return complete_; }
  bool torn() const { return !buffer_.empty() && position_ < buffer_.size(); }

 private:
  int fd_;
  std::string buffer_;
  std::size_t position_ = 0;
  std::int64_t buffer_start_ = 0, complete_ = 0;
};

// The line starting at byte `offset` (without '\n').
std::string ReadLineAt(int fd, std::int64_t offset) {
  std::string line;
  char chunk[512];
  while (true) {
    const ssize_t n = ::pread(fd, chunk, sizeof chunk, offset + static_cast<std::int64_t>(line.size()));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return line;
    const void* newline = std::memchr(chunk, '\n', static_cast<std::size_t>(n));
    if (newline != nullptr) {
      line.append(chunk, static_cast<std::size_t>(static_cast<const char*>(newline) - chunk));
      return line;
    }
    line.append(chunk, static_cast<std::size_t>(n));
  }
}

// The 1-based line number of the line starting at byte `offset`.
int LineNumberAt(int fd, std::int64_t offset) {
  LineScanner scanner(fd);
  std::string line;
  std::int64_t at = 0;
  int number = 0;
  while (scanner.Next(line, at)) {
    ++number;
    if (at == offset) return number;
  }
  return 0;
}

// One pass over a checkpoint's rows: the offset of each slot's first row,
// the byte ranges of identical extra copies, the status counts. Throws for
// a foreign row, a wrong preamble, or a run held twice with different rows.
struct Scan {
  std::vector<std::int64_t> first;  // per slot, -1 when missing
  std::vector<std::pair<std::int64_t, std::int64_t>> extra;  // [offset, end) of duplicate rows
  std::vector<std::int64_t> extra_runs;
  StatusCounts counts;
  std::int64_t complete_bytes = 0;
  bool torn = false;
};

Scan ScanRows(int fd, const std::string& path, const std::string& preamble, const ShardRuns& shard) {
  Scan scan;
  scan.first.assign(static_cast<std::size_t>(shard.size()), -1);
  const std::vector<std::string> expected = sim::SplitLines(preamble);
  LineScanner scanner(fd);
  std::string line;
  std::int64_t offset = 0;
  int number = 0;
  while (scanner.Next(line, offset)) {
    ++number;
    if (static_cast<std::size_t>(number) <= expected.size()) {
      if (line != expected[static_cast<std::size_t>(number - 1)]) {
        throw model::InputError(path, number, "--resume",
                                "this checkpoint belongs to another spec, shard or column set (expected '" +
                                    expected[0] + "')");
      }
      continue;
    }
    const std::int64_t run = sim::SweepRowIndex(line);
    if (!shard.Holds(run)) {
      throw model::InputError(path, number, "run", "not a run of this shard: '" + line + "'");
    }
    std::int64_t& first = scan.first[static_cast<std::size_t>(shard.Slot(run))];
    if (first < 0) {
      first = offset;
      const std::string status = sim::SweepRowStatus(line);
      if (status == "ok") ++scan.counts.ok;
      else if (status == "diverged") ++scan.counts.diverged;
      else ++scan.counts.failed;
      continue;
    }
    if (ReadLineAt(fd, first) != line) {
      throw model::InputError(path, number, "run",
                              "run " + std::to_string(run) + " appears twice with different results (lines " +
                                  std::to_string(LineNumberAt(fd, first)) + " and " + std::to_string(number) +
                                  "): the checkpoint was written by sweeps that disagree (another qcar version or "
                                  "machine?); delete one of the two lines, or the checkpoint, and resume");
    }
    scan.extra.emplace_back(offset, offset + static_cast<std::int64_t>(line.size()) + 1);
    scan.extra_runs.push_back(run);
  }
  if (static_cast<std::size_t>(number) < expected.size()) {
    throw model::InputError(path, number + 1, "--resume",
                            "this checkpoint belongs to another spec, shard or column set (expected '" +
                                expected[0] + "')");
  }
  scan.complete_bytes = scanner.complete_bytes();
  scan.torn = scanner.torn();
  return scan;
}

}  // namespace

bool SweepCheckpoint::Exists(const std::string& path) {
  struct stat s;
  return ::lstat(path.c_str(), &s) == 0;
}

void SweepCheckpoint::FailIfHeld(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  const bool held = !TryLock(fd);
  ::close(fd);
  if (held) FailHeld(path);
}

SweepCheckpoint::SweepCheckpoint(std::string path, int fd, std::string preamble)
    : path_(std::move(path)), fd_(fd), preamble_(std::move(preamble)), last_flush_ns_(NowNs()) {}

SweepCheckpoint::SweepCheckpoint(SweepCheckpoint&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(other.fd_),
      preamble_(std::move(other.preamble_)),
      pending_(std::move(other.pending_)),
      last_flush_ns_(other.last_flush_ns_),
      flush_interval_ns_(other.flush_interval_ns_) {
  other.fd_ = -1;
}

SweepCheckpoint::~SweepCheckpoint() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock; the file stays for --resume
}

SweepCheckpoint SweepCheckpoint::Create(const std::string& path, const std::string& preamble) {
  std::string temp;
  const int fd = CreateLockedTemporary(path, temp);
  try {
    WriteAll(fd, preamble.data(), preamble.size(), path);
    if (::fsync(fd) != 0) FailSystem(path, "fsync failed");
    // Linked into place only now, preamble written and locked: no other
    // process ever sees it empty or unlocked. (The owner file follows; until
    // then a second writer is told the holder has not named itself yet.)
    if (::link(temp.c_str(), path.c_str()) != 0) {
      if (errno != EEXIST) FailSystem(path, "cannot create the checkpoint file");
      FailIfHeld(path);
      throw model::InputError(path, 0, "--resume",
                              "an interrupted sweep left this checkpoint: continue it with --resume, or delete it");
    }
  } catch (...) {
    ::close(fd);
    ::unlink(temp.c_str());
    throw;
  }
  ::unlink(temp.c_str());
  SweepCheckpoint checkpoint(path, fd, preamble);
  WriteOwner(path);
  return checkpoint;
}

SweepCheckpoint SweepCheckpoint::Resume(const std::string& path, const std::string& preamble, const ShardRuns& shard,
                                        std::vector<bool>& done, std::vector<std::string>& notes) {
  int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) FailSystem(path, "cannot open the checkpoint");
  if (!TryLock(fd)) {
    ::close(fd);
    FailHeld(path);
  }
  if (!StillAt(fd, path)) {  // finished or repaired by another process meanwhile
    ::close(fd);
    throw model::InputError(path, 0, "--resume",
                            "another sweep finished or replaced this checkpoint while it was being opened; run again");
  }
  SweepCheckpoint checkpoint(path, fd, preamble);
  WriteOwner(path);
  const Scan scan = ScanRows(fd, path, preamble, shard);
  if (scan.torn && ::ftruncate(fd, scan.complete_bytes) != 0) FailSystem(path, "cannot cut off the torn last row");
  if (!scan.extra.empty()) {
    // Rewrite without the extra copies under a locked temporary name, then
    // rename it into place: a kill during the repair leaves the old file.
    std::string temp;
    const int repaired = CreateLockedTemporary(path, temp);
    try {
      std::int64_t from = 0;
      auto copy = [&](std::int64_t begin, std::int64_t end) {
        char chunk[1 << 16];
        while (begin < end) {
          const auto want = static_cast<std::size_t>(std::min<std::int64_t>(end - begin, sizeof chunk));
          const ssize_t n = ::pread(fd, chunk, want, begin);
          if (n < 0 && errno == EINTR) continue;
          if (n <= 0) FailSystem(path, "read failed");
          WriteAll(repaired, chunk, static_cast<std::size_t>(n), path);
          begin += n;
        }
      };
      for (const auto& [begin, end] : scan.extra) {
        copy(from, begin);
        from = end;
      }
      copy(from, scan.complete_bytes);
      if (::fsync(repaired) != 0) FailSystem(path, "fsync failed");
      if (::rename(temp.c_str(), path.c_str()) != 0) FailSystem(path, "cannot replace the checkpoint");
    } catch (...) {
      ::close(repaired);
      ::unlink(temp.c_str());
      throw;
    }
    ::close(checkpoint.fd_);  // the old file's lock: whoever takes it now sees it is no longer at the path
    checkpoint.fd_ = repaired;
    std::string runs;
    for (std::size_t k = 0; k < scan.extra_runs.size() && k < 10; ++k) {
      runs += (k ? ", " : "") + std::to_string(scan.extra_runs[k]);
    }
    notes.push_back("repaired " + path + ": dropped " + std::to_string(scan.extra.size()) +
                    " duplicate row(s) of identical content (run " + runs + (scan.extra_runs.size() > 10 ? ", ..." : "") +
                    ")");
  }
  done.assign(scan.first.size(), false);
  for (std::size_t k = 0; k < scan.first.size(); ++k) done[k] = scan.first[k] >= 0;
  return checkpoint;
}

void SweepCheckpoint::Append(const std::string& rows) {
  pending_ += rows;
  if (NowNs() - last_flush_ns_ >= flush_interval_ns_) Flush();
}

void SweepCheckpoint::Flush() {
  if (::lseek(fd_, 0, SEEK_END) < 0) FailSystem(path_, "seek failed");
  WriteAll(fd_, pending_.data(), pending_.size(), path_);
  if (::fsync(fd_) != 0) FailSystem(path_, "fsync failed");
  pending_.clear();
  last_flush_ns_ = NowNs();
}

StatusCounts SweepCheckpoint::Finish(const std::string& out, const ShardRuns& shard, const std::string& header,
                                     const std::function<void(const std::string& text)>& written,
                                     const model::OutputOptions& options) {
  Flush();
  const Scan scan = ScanRows(fd_, path_, preamble_, shard);
  std::vector<std::int64_t> missing;
  for (std::size_t k = 0; k < scan.first.size(); ++k) {
    if (scan.first[k] < 0) missing.push_back(shard.Run(static_cast<std::int64_t>(k)));
  }
  if (!missing.empty() || scan.torn) {
    std::string list;
    for (std::size_t k = 0; k < missing.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    throw model::InputError(path_, 0, "run",
                            std::to_string(missing.size()) + " of " + std::to_string(shard.size()) +
                                " runs missing (" + list + (missing.size() > 10 ? ", ..." : "") + ")" +
                                (scan.torn ? " and a torn last row" : ""));
  }
  std::string output = header;
  for (const std::int64_t offset : scan.first) output.append(ReadLineAt(fd_, offset)).push_back('\n');
  model::WriteOutputFile(out, output, options);
  if (written) written(output);
  ::unlink(path_.c_str());
  ::unlink(OwnerPath(path_).c_str());
  ::close(fd_);
  fd_ = -1;
  return scan.counts;
}

}  // namespace qcar::tools
