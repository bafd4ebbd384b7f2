#include "tools/process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <string_view>

extern char** environ;

namespace qcar::tools {
namespace {

// Closes a descriptor once; -1 means already closed.
void Close(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

// One captured stream: its read end and what was kept of it.
struct Capture {
  int fd = -1;
  std::string* text = nullptr;
  bool* truncated = nullptr;
};

// Reads what is there; closes the descriptor at end of file or on error.
void Drain(Capture& capture, std::size_t limit) {
  std::array<char, 1 << 14> buffer;
  const ssize_t got = ::read(capture.fd, buffer.data(), buffer.size());
  if (got < 0 && (errno == EINTR || errno == EAGAIN)) return;
  if (got <= 0) {
    Close(capture.fd);
    return;
  }
  const std::size_t n = static_cast<std::size_t>(got);
  const std::size_t room = limit > capture.text->size() ? limit - capture.text->size() : 0;
  capture.text->append(buffer.data(), std::min(n, room));
  if (n > room) *capture.truncated = true;
}

}  // namespace

std::string ProcessResult::Describe() const {
  if (!started) return "could not be started: " + start_error;
  if (timed_out) return "ran past its time limit and was killed";
  if (exited) return "exited with status " + std::to_string(exit_code);
  if (signal != 0) return "was killed by signal " + std::to_string(signal) + " (" + ::strsignal(signal) + ")";
  return "ended in an unknown way";
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const ProcessOptions& options) {
  ProcessResult result;
  if (argv.empty() || argv[0].empty()) {
    result.start_error = "no program given";
    return result;
  }
  int out_pipe[2] = {-1, -1}, err_pipe[2] = {-1, -1};
  if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0) {
    result.start_error = std::string("cannot create a pipe: ") + std::strerror(errno);
    for (int* fd : {&out_pipe[0], &out_pipe[1], &err_pipe[0], &err_pipe[1]}) Close(*fd);
    return result;
  }

  // In the child: stdin from /dev/null, stdout and stderr into the pipes.
  // Every other descriptor of ours is O_CLOEXEC and closes at exec.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::vector<char*> env;
  for (const std::string& e : options.environment) env.push_back(const_cast<char*>(e.c_str()));
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string_view entry(*e);
    const std::string_view name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const std::string& extra : options.environment) {
      replaced = replaced || std::string_view(extra).substr(0, extra.find('=')) == name;
    }
    if (!replaced) env.push_back(*e);
  }
  env.push_back(nullptr);
  pid_t pid = -1;
  // glibc reports a failed exec (ENOENT, EACCES, ENOEXEC) as the return value.
  const int spawn_error = ::posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  Close(out_pipe[1]);
  Close(err_pipe[1]);
  if (spawn_error != 0) {
    Close(out_pipe[0]);
    Close(err_pipe[0]);
    result.start_error = std::strerror(spawn_error);
    return result;
  }
  result.started = true;

  std::array<Capture, 2> captures = {Capture{out_pipe[0], &result.out, &result.out_truncated},
                                     Capture{err_pipe[0], &result.err, &result.err_truncated}};
  const auto deadline = std::chrono::steady_clock::now() + options.timeout.value_or(std::chrono::milliseconds(0));
  for (;;) {
    std::array<pollfd, 2> polled{};
    nfds_t count = 0;
    std::array<Capture*, 2> which{};
    for (Capture& c : captures) {
      if (c.fd < 0) continue;
      polled[count] = {c.fd, POLLIN, 0};
      which[count++] = &c;
    }
    if (count == 0) break;
    int wait_ms = -1;
    if (options.timeout) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      wait_ms = static_cast<int>(std::max<std::chrono::milliseconds::rep>(0, left.count()));
    }
    const int ready = ::poll(polled.data(), count, wait_ms);
    if (ready < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (ready == 0) {  // only with a timeout
      ::kill(pid, SIGKILL);
      result.timed_out = true;
      break;
    }
    for (nfds_t i = 0; i < count; ++i) {
      if (polled[i].revents != 0) Drain(*which[i], options.max_output_bytes);
    }
  }
  for (Capture& c : captures) Close(c.fd);

  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return result;
  }
  if (WIFEXITED(status)) {
    result.exited = true;
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
  }
  return result;
}

}  // namespace qcar::tools
