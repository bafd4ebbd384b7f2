#pragma once
// Running another program: the plot scripts (python3) and the bench's
// yardstick binary. Programs are started from an argument vector with
// posix_spawnp, never through /bin/sh, so no argument - a file name, a title
// taken from a data file, a path from an environment variable - is ever
// parsed as shell syntax: "$(touch x)" is a program name that does not exist,
// not a command.
//
// The child's standard input is /dev/null; its standard output and error are
// captured, each up to a size bound (the rest is read and dropped, so a
// chatty child never blocks on a full pipe). A timeout, when given, kills the
// child (SIGKILL) and reports it.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace qcar::tools {

struct ProcessOptions {
  // Bytes kept of each of stdout and stderr.
  std::size_t max_output_bytes = std::size_t{1} << 20;
  // Wall-clock limit; none by default.
  std::optional<std::chrono::milliseconds> timeout;
  // "NAME=VALUE" entries added to the child's environment (replacing NAME
  // there); the rest is inherited.
  std::vector<std::string> environment;
};

struct ProcessResult {
  // False when the program could not be started (not found, not executable);
  // start_error then says why and nothing else is set.
  bool started = false;
  std::string start_error;

  bool exited = false;    // ended by exit(); exit_code is its status
  int exit_code = -1;
  int signal = 0;         // the signal that ended it, else 0
  bool timed_out = false;  // killed because the timeout passed

  std::string out, err;   // captured, at most max_output_bytes each
  bool out_truncated = false, err_truncated = false;

  bool Succeeded() const { return started && exited && exit_code == 0; }
  // "exited with status 3", "was killed by signal 9 (Killed)", ... for messages.
  std::string Describe() const;
};

// Runs argv[0] (searched on PATH when it has no '/', as a shell would) with
// the arguments argv[1..] and waits for it. Never throws: a program that
// cannot be started, or fails, is described in the result.
ProcessResult RunProcess(const std::vector<std::string>& argv, const ProcessOptions& options = {});

}  // namespace qcar::tools
