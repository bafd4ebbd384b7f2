#pragma once
// Running the qcar binary from a test: one helper for every CLI test suite.
// QCAR_BINARY is defined for each test target by tests/CMakeLists.txt.

#include <fcntl.h>
#include <sys/wait.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace qcar::testing {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs `qcar ARGUMENTS` (already shell-quoted where needed) and waits.
inline CommandResult RunQcar(const std::string& arguments) {
  const std::string command = std::string("\"") + QCAR_BINARY + "\" " + arguments + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

struct SeparateResult {
  int exit_code = -1;  // -1: did not exit normally
  std::string out, err;
};

// Runs QCAR_BINARY with exactly `arguments` - no shell, so an argument may
// hold quotes, $() or a leading '-' unchanged - with standard input from
// /dev/null and standard output and error kept apart. `environment` entries
// ("NAME=VALUE") are added to the test's environment, replacing a NAME there;
// a non-empty `working_directory` is the child's current directory.
inline SeparateResult RunQcarArgv(const std::vector<std::string>& arguments,
                                  const std::vector<std::string>& environment = {},
                                  const std::string& working_directory = "") {
  SeparateResult result;
  char out_name[] = "/tmp/qcar-test-out-XXXXXX";
  char err_name[] = "/tmp/qcar-test-err-XXXXXX";
  const int out_fd = ::mkstemp(out_name);
  const int err_fd = ::mkstemp(err_name);
  if (out_fd < 0 || err_fd < 0) return result;
  std::vector<std::string> env = environment;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const std::string& extra : environment) replaced = replaced || extra.substr(0, extra.find('=')) == name;
    if (!replaced) env.push_back(entry);
  }
  std::vector<char*> argv = {const_cast<char*>(QCAR_BINARY)};
  for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_RDONLY);
    ::dup2(null, 0);
    ::dup2(out_fd, 1);
    ::dup2(err_fd, 2);
    if (!working_directory.empty() && ::chdir(working_directory.c_str()) != 0) ::_exit(126);
    ::execve(QCAR_BINARY, argv.data(), envp.data());
    ::_exit(127);
  }
  int status = 0;
  if (pid > 0) ::waitpid(pid, &status, 0);
  ::close(out_fd);
  ::close(err_fd);
  auto slurp = [](const char* name) {
    std::ifstream in(name, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  result.out = slurp(out_name);
  result.err = slurp(err_name);
  ::unlink(out_name);
  ::unlink(err_name);
  if (pid > 0 && WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

// A test fixture with a private temporary directory, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Parameterized names hold '/' ("Errors/FitCliBadInput.ExitsTwo/0"):
    // one directory, not a nest that TearDown would only partly remove.
    std::string name = std::string("qcar-test-") + std::to_string(::getpid()) + "-" +
                       ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() + "-" +
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
    for (char& c : name) c = c == '/' ? '_' : c;
    dir_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& content) const {
    const std::string path = Path(name);
    std::ofstream(path) << content;
    return path;
  }

  std::filesystem::path dir_;
};

}  // namespace qcar::testing
