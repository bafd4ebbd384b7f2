#include "model/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <vector>

#include "model/atomic_file.h"
#include "model/error.h"

namespace qcar::model {
namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

std::string DirectoryOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string BaseNameOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// What the process has read, and where "-" goes (see the header).
struct InputFile {
  dev_t device;
  ino_t inode;
  std::string path;
};
struct State {
  std::mutex mutex;
  bool recording = false;
  std::vector<InputFile> inputs;
  int standard_output = -1;  // the real stdout once reserved, else -1
};
State& Shared() {
  static State state;
  return state;
}

[[noreturn]] void Refuse(const std::string& path, const OutputOptions& options, const std::string& why) {
  throw InputError(path, 0, options.option, why);
}

std::string LinkText(const std::string& path) {
  std::string buffer(PATH_MAX, '\0');
  const ssize_t n = ::readlink(path.c_str(), buffer.data(), buffer.size());
  return n < 0 ? std::string("?") : buffer.substr(0, static_cast<std::size_t>(n));
}

bool IsSymbolicLink(const std::string& path) {
  struct stat link {};
  return ::lstat(path.c_str(), &link) == 0 && S_ISLNK(link.st_mode);
}

// The file a write to `path` would replace.
struct Target {
  std::string path;  // symlinks resolved: the name the rename replaces
  bool exists = false;
  struct stat status {};
};

Target Resolve(const std::string& path, const OutputOptions& options) {
  if (path.empty()) Refuse(path, options, "empty file name");
  Target target;
  if (::stat(path.c_str(), &target.status) == 0) {
    const bool link = IsSymbolicLink(path);
    if (!S_ISREG(target.status.st_mode)) {
      // A terminal or a pipe (/dev/stdout) is most likely meant as standard output.
      const bool stream = S_ISCHR(target.status.st_mode) || S_ISFIFO(target.status.st_mode);
      Refuse(path, options,
             std::string("is ") + FileTypeName(target.status.st_mode) + (link ? " (behind a symbolic link)" : "") +
                 ", not a regular file: refusing to replace it" + (stream ? " ('-' writes to standard output)" : ""));
    }
    target.exists = true;
    target.path = path;
    if (link) {  // replace the link's target, never the link
      char* real = ::realpath(path.c_str(), nullptr);
      if (real == nullptr) Refuse(path, options, "cannot resolve the symbolic link: " + ErrnoText(errno));
      target.path = real;
      std::free(real);
    }
    return target;
  }
  const int error = errno;
  if (error != ENOENT) Refuse(path, options, "cannot use this path: " + ErrnoText(error));
  if (IsSymbolicLink(path)) {
    Refuse(path, options,
           "is a symbolic link to '" + LinkText(path) + "', which does not exist: refusing to write through it");
  }
  const std::string directory = DirectoryOf(path);
  struct stat status {};
  if (::stat(directory.c_str(), &status) != 0) {
    Refuse(path, options, "cannot write here: directory '" + directory + "': " + ErrnoText(errno));
  }
  if (!S_ISDIR(status.st_mode)) Refuse(path, options, "cannot write here: '" + directory + "' is not a directory");
  target.path = path;
  return target;
}

// The rules that only an existing file can break.
void CheckReplaceable(const Target& target, const std::string& path, const OutputOptions& options) {
  if (!target.exists) return;
  {
    State& state = Shared();
    std::lock_guard<std::mutex> lock(state.mutex);
    for (const InputFile& input : state.inputs) {
      if (input.device == target.status.st_dev && input.inode == target.status.st_ino) {
        Refuse(path, options,
               "is the same file as the input '" + input.path + "'" +
                   (input.path == path ? "" : " (a link or another name for it)") + ": refusing to replace an input");
      }
    }
  }
  const bool read_only = ::access(target.path.c_str(), W_OK) != 0 || (target.status.st_mode & 0222) == 0;
  if (read_only && !options.force) {
    Refuse(path, options, "is read-only: refusing to replace it (--force replaces it)");
  }
}

// Writes all of `content`, retrying short writes and interrupted calls.
// Returns 0 or the errno of the failure.
int WriteAll(int fd, const std::string& content) {
  const char* data = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t written = ::write(fd, data, left);
    if (written < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data += written;
    left -= static_cast<std::size_t>(written);
  }
  return 0;
}

// The rename is durable only once the directory entry is on disk; a failure
// here cannot undo the rename, so it is not reported.
void SyncDirectory(const std::string& directory) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

mode_t NewFileMode() {
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return 0666 & ~mask;
}

void WriteStandardOutput(const std::string& content, const OutputOptions& options) {
  int fd = STDOUT_FILENO;
  {
    State& state = Shared();
    std::lock_guard<std::mutex> lock(state.mutex);
    if (state.standard_output >= 0) fd = state.standard_output;
  }
  // Unreserved, "-" shares the stream with what was printed before it.
  std::cout.flush();
  std::fflush(stdout);
  if (const int error = WriteAll(fd, content); error != 0) {
    throw InputError("-", 0, options.option, "cannot write to standard output: " + ErrnoText(error));
  }
}

}  // namespace

bool IsStandardOutput(const std::string& path) { return path == "-"; }

void CheckOutputFile(const std::string& path, const OutputOptions& options) {
  if (IsStandardOutput(path)) return;
  const Target target = Resolve(path, options);
  CheckReplaceable(target, path, options);
  const std::string directory = DirectoryOf(target.path);
  if (::access(directory.c_str(), W_OK) != 0) {
    Refuse(path, options, "cannot write in directory '" + directory + "': " + ErrnoText(errno));
  }
}

void WriteOutputFile(const std::string& path, const std::string& content, const OutputOptions& options) {
  if (IsStandardOutput(path)) {
    WriteStandardOutput(content, options);
    return;
  }
  const Target target = Resolve(path, options);
  CheckReplaceable(target, path, options);

  // A name that stays within NAME_MAX however long the target's is.
  const std::string directory = DirectoryOf(target.path);
  std::string temp = directory + "/." + BaseNameOf(target.path).substr(0, 200) + ".tmp.XXXXXX";
  const int fd = ::mkostemp(temp.data(), O_CLOEXEC);  // O_CREAT | O_EXCL, mode 0600
  if (fd < 0) {
    Refuse(path, options, "cannot create a temporary file in '" + directory + "': " + ErrnoText(errno));
  }

  // Each step runs only if the ones before it succeeded; the first failure
  // is the one reported.
  const char* step = "write";
  int error = WriteAll(fd, content);
  const mode_t mode = target.exists ? target.status.st_mode & 07777 : NewFileMode();
  if (error == 0 && ::fchmod(fd, mode) != 0) {
    error = errno;
    step = "chmod";
  }
  if (error == 0 && target.exists && ::geteuid() == 0 &&
      (target.status.st_uid != 0 || target.status.st_gid != 0)) {
    // Root replacing a user's file gives it back to the user; not fatal.
    (void)::fchown(fd, target.status.st_uid, target.status.st_gid);
  }
  if (error == 0 && ::fsync(fd) != 0) {
    error = errno;
    step = "fsync";
  }
  if (::close(fd) != 0 && error == 0) {
    error = errno;
    step = "close";
  }
  // What was checked may have changed while we wrote (a file became a
  // FIFO, a link was put in its place): look once more, just before.
  struct stat now {};
  if (error == 0 && ::lstat(target.path.c_str(), &now) == 0 && !S_ISREG(now.st_mode)) {
    ::unlink(temp.c_str());
    Refuse(path, options, std::string("became ") + (S_ISLNK(now.st_mode) ? "a symbolic link" : FileTypeName(now.st_mode)) +
                              " while it was being written: refusing to replace it");
  }
  if (error == 0 && ::rename(temp.c_str(), target.path.c_str()) != 0) {
    error = errno;
    step = "rename";
  }
  if (error != 0) {
    ::unlink(temp.c_str());
    Refuse(path, options, std::string("cannot write (") + step + "): " + ErrnoText(error));
  }
  SyncDirectory(directory);
}

void ReserveStandardOutput() {
  State& state = Shared();
  std::lock_guard<std::mutex> lock(state.mutex);
  if (state.standard_output >= 0) return;
  std::cout.flush();
  std::fflush(stdout);
  const int saved = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
  if (saved < 0) throw InputError("-", 0, "", "cannot use standard output: " + ErrnoText(errno));
  if (::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
    const int error = errno;
    ::close(saved);
    throw InputError("-", 0, "", "cannot redirect standard output: " + ErrnoText(error));
  }
  state.standard_output = saved;
}

void RecordInputFiles(bool on) {
  State& state = Shared();
  std::lock_guard<std::mutex> lock(state.mutex);
  state.recording = on;
  if (!on) state.inputs.clear();
}

void NoteInputFile(int fd, const std::string& path) {
  State& state = Shared();
  std::lock_guard<std::mutex> lock(state.mutex);
  if (!state.recording) return;
  struct stat status {};
  if (::fstat(fd, &status) != 0) return;
  for (const InputFile& input : state.inputs) {
    if (input.device == status.st_dev && input.inode == status.st_ino) return;
  }
  state.inputs.push_back({status.st_dev, status.st_ino, path});
}

}  // namespace qcar::model
