// tools/process.h: programs run from an argument vector, with captured,
// bounded output, exit status, signals and a timeout.

#include "tools/process.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/qcar_cli.h"

namespace qcar::tools {
namespace {

using qcar::testing::TempDirTest;

class Process : public TempDirTest {};

// Arguments arrive byte for byte; none is parsed as shell syntax, so the
// marker file that every one of them would create under a shell never appears.
TEST_F(Process, ArgumentsAreNeverShellSyntax) {
  const std::string marker = Path("marker");
  const std::vector<std::string> hostile = {
      "$(touch " + marker + ")", "`touch " + marker + "`", "a b", "'", "\"", "; touch " + marker,
      "\"; touch " + marker + "; \"", "$HOME", "*", "-n", "", "\\", "x\ny"};
  std::vector<std::string> argv = {"printf", "[%s]\n"};
  argv.insert(argv.end(), hostile.begin(), hostile.end());
  const ProcessResult r = RunProcess(argv);
  ASSERT_TRUE(r.Succeeded()) << r.Describe() << r.err;
  std::string expected;
  for (const std::string& a : hostile) expected += "[" + a + "]\n";
  EXPECT_EQ(r.out, expected);
  EXPECT_FALSE(std::filesystem::exists(marker));
}

TEST_F(Process, ProgramNameIsNotShellSyntaxEither) {
  const std::string marker = Path("marker");
  for (const std::string& program : {"$(touch " + marker + ")", "/bin/true\"; touch " + marker + "; \"",
                                     "`touch " + marker + "`", "true; touch " + marker}) {
    const ProcessResult r = RunProcess({program, "scalar", "1", "1"});
    EXPECT_FALSE(r.started) << program;
    EXPECT_NE(r.start_error.find("No such file or directory"), std::string::npos) << r.start_error;
    EXPECT_NE(r.Describe().find("could not be started"), std::string::npos);
  }
  EXPECT_FALSE(std::filesystem::exists(marker));
}

TEST_F(Process, SearchesPathForABareName) {
  const ProcessResult r = RunProcess({"true"});
  EXPECT_TRUE(r.Succeeded()) << r.Describe();
}

TEST_F(Process, ExitStatusSignalAndSeparateStreams) {
  const ProcessResult status = RunProcess({"/bin/sh", "-c", "echo out; echo err >&2; exit 3"});
  EXPECT_TRUE(status.started);
  EXPECT_TRUE(status.exited);
  EXPECT_EQ(status.exit_code, 3);
  EXPECT_FALSE(status.Succeeded());
  EXPECT_EQ(status.out, "out\n");
  EXPECT_EQ(status.err, "err\n");
  EXPECT_EQ(status.Describe(), "exited with status 3");

  const ProcessResult killed = RunProcess({"/bin/sh", "-c", "kill -9 $$"});
  EXPECT_FALSE(killed.exited);
  EXPECT_EQ(killed.signal, 9);
  EXPECT_NE(killed.Describe().find("signal 9"), std::string::npos) << killed.Describe();
}

TEST_F(Process, StandardInputIsEmpty) {
  const ProcessResult r = RunProcess({"cat"});  // would wait forever on a terminal
  EXPECT_TRUE(r.Succeeded());
  EXPECT_EQ(r.out, "");
}

TEST_F(Process, OutputIsBoundedAndTheChildIsNotBlocked) {
  ProcessOptions options;
  options.max_output_bytes = 1000;
  // 3 MB, far beyond a pipe's buffer: the child finishes only if we keep reading.
  const ProcessResult r = RunProcess({"head", "-c", "3000000", "/dev/zero"}, options);
  EXPECT_TRUE(r.Succeeded()) << r.Describe();
  EXPECT_EQ(r.out.size(), 1000u);
  EXPECT_TRUE(r.out_truncated);
  EXPECT_FALSE(r.err_truncated);
}

TEST_F(Process, TimeoutKillsTheChild) {
  ProcessOptions options;
  options.timeout = std::chrono::milliseconds(200);
  const auto start = std::chrono::steady_clock::now();
  const ProcessResult r = RunProcess({"sleep", "30"}, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(r.timed_out);
  EXPECT_FALSE(r.Succeeded());
  EXPECT_EQ(r.signal, 9);
  EXPECT_LT(seconds, 20.0) << "killed, not waited for";
  EXPECT_NE(r.Describe().find("time limit"), std::string::npos);

  options.timeout = std::chrono::milliseconds(20000);  // a timeout that does not fire
  EXPECT_TRUE(RunProcess({"true"}, options).Succeeded());
}

TEST_F(Process, EnvironmentIsInheritedWithAdditions) {
  ProcessOptions options;
  options.environment = {"QCAR_TEST_ADDED=one $(two)", "HOME=/replaced"};
  const ProcessResult r = RunProcess({"/bin/sh", "-c", "printf '%s|%s|%s' \"$QCAR_TEST_ADDED\" \"$HOME\" \"$PATH\""},
                                     options);
  ASSERT_TRUE(r.Succeeded()) << r.err;
  const char* path = std::getenv("PATH");
  EXPECT_EQ(r.out, std::string("one $(two)|/replaced|") + (path ? path : ""));
}

TEST_F(Process, EmptyArgumentVector) {
  EXPECT_FALSE(RunProcess({}).started);
  EXPECT_FALSE(RunProcess({""}).started);
}

}  // namespace
}  // namespace qcar::tools
