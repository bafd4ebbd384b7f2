// The output rules of model/output_file.h, one test per rule, on real files,
// links, devices and FIFOs in a scratch directory.

#include "model/output_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::Contains;
using testing::ExpectErrorAt;
using testing::ScratchDir;

mode_t PermissionsOf(const std::string& path) {
  struct stat status {};
  EXPECT_EQ(::stat(path.c_str(), &status), 0) << path;
  return status.st_mode & 07777;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void Put(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// Input recording is process-wide: each test that turns it on turns it off
// (which also forgets), even when an assertion fails.
struct RecordingInputs {
  RecordingInputs() { RecordInputFiles(true); }
  ~RecordingInputs() { RecordInputFiles(false); }
};

// ------------------------------------------------------------ atomic writes

TEST(OutputFile, WritesNewFileAndLeavesNoTemporary) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteOutputFile(path, "hello\n");
  EXPECT_EQ(ReadFile(path), "hello\n");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

TEST(OutputFile, NewFileGetsTheUmaskMode) {
  const ScratchDir dir;
  const std::string path = dir.File("out.json");
  const mode_t mask = ::umask(022);
  WriteOutputFile(path, "x");
  ::umask(mask);
  EXPECT_EQ(PermissionsOf(path), 0644u);  // not mkstemp's 0600
}

TEST(OutputFile, ReplacesContentAndKeepsMode) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteOutputFile(path, "a much longer old content that must not survive as a tail\n");
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  WriteOutputFile(path, "new\n");
  EXPECT_EQ(ReadFile(path), "new\n");
  EXPECT_EQ(PermissionsOf(path), 0640u);
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

TEST(OutputFile, EmptyAndBinaryContent) {
  const ScratchDir dir;
  const std::string path = dir.File("bytes");
  const std::string bytes("a\0b\r\n\xff", 6);
  WriteOutputFile(path, bytes);
  EXPECT_EQ(ReadFile(path), bytes);
  WriteOutputFile(path, "");
  EXPECT_EQ(ReadFile(path), "");
}

TEST(OutputFile, RelativePathInCurrentDirectory) {
  const ScratchDir dir;
  const std::filesystem::path previous = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  WriteOutputFile("plain.txt", "here");
  WriteOutputFile("-leading-dash.txt", "a name, not an option");
  std::filesystem::current_path(previous);
  EXPECT_EQ(ReadFile(dir.File("plain.txt")), "here");
  EXPECT_EQ(ReadFile(dir.File("-leading-dash.txt")), "a name, not an option");
  EXPECT_EQ(dir.Entries().size(), 2u);
}

TEST(OutputFile, LongNameStillGetsATemporary) {
  const ScratchDir dir;
  const std::string path = dir.File(std::string(250, 'n') + ".csv");  // 254 of NAME_MAX's 255
  WriteOutputFile(path, "long");
  EXPECT_EQ(ReadFile(path), "long");
  EXPECT_EQ(dir.Entries().size(), 1u);
}

TEST(OutputFile, MissingDirectoryIsNamed) {
  const ScratchDir dir;
  const std::string path = dir.File("no/such/dir/model.json");
  const OutputOptions options{false, "--json"};
  for (const auto& action : {std::function<void()>([&] { WriteOutputFile(path, "x", options); }),
                             std::function<void()>([&] { CheckOutputFile(path, options); })}) {
    const InputError error = CatchInputError(action);
    ExpectErrorAt(error, path, 0, "--json", "No such file or directory");
    EXPECT_TRUE(Contains(error.what(), "directory '" + dir.File("no/such/dir") + "'")) << error.what();
  }
  EXPECT_TRUE(dir.Entries().empty());
}

// A write that fails half-way (here: the file size limit, as a full disk
// would) leaves the old file untouched and no temporary behind.
TEST(OutputFile, FailedWriteKeepsOldContentAndRemovesTheTemporary) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteOutputFile(path, "old content\n");

  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  rlimit small = saved;
  small.rlim_cur = 4096;
  const auto previous_handler = std::signal(SIGXFSZ, SIG_IGN);  // get EFBIG, not a signal
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const InputError error = CatchInputError([&] { WriteOutputFile(path, std::string(1 << 20, 'n')); });
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, previous_handler);

  ExpectErrorAt(error, path, 0, "", "cannot write (write)");
  EXPECT_EQ(ReadFile(path), "old content\n");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

// A reader running alongside the writer only ever sees a complete version.
TEST(OutputFile, ConcurrentReaderSeesOldOrNewNeverPartial) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  const std::string first(64 * 1024, 'a');
  const std::string second(96 * 1024, 'b');
  WriteOutputFile(path, first);

  std::atomic<bool> done{false};
  std::atomic<int> reads{0};
  std::atomic<int> torn{0};
  std::thread reader([&] {
    while (!done) {
      const std::string seen = ReadFile(path);
      if (seen != first && seen != second) ++torn;
      ++reads;
    }
  });
  for (int i = 0; i < 100; ++i) WriteOutputFile(path, i % 2 == 0 ? second : first);
  done = true;
  reader.join();

  EXPECT_EQ(torn, 0);
  EXPECT_GT(reads, 0);
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

// ------------------------------------------------- what is never replaced

TEST(OutputFile, DirectoryIsRefusedAndKept) {
  const ScratchDir dir;
  const std::string path = dir.File("taken");
  std::filesystem::create_directory(path);
  Put(dir.File("taken/inside"), "keep");
  ExpectErrorAt(CatchInputError([&] { WriteOutputFile(path, "x"); }), path, 0, "", "is a directory");
  ExpectErrorAt(CatchInputError([&] { CheckOutputFile(path); }), path, 0, "", "is a directory");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"taken"}));
  EXPECT_EQ(Slurp(dir.File("taken/inside")), "keep");
}

TEST(OutputFile, DeviceAndLinkToDeviceAreRefused) {
  // Checking writes nothing, so the real /dev/null is safe to ask about.
  ExpectErrorAt(CatchInputError([&] { CheckOutputFile("/dev/null", {false, "--json"}); }), "/dev/null", 0, "--json",
                "is a character device");
  // Writing is tried on a device node of our own (the same device as
  // /dev/null, made in the scratch directory), so that a broken rule would
  // replace that node and not the machine's /dev/null.
  if (::geteuid() != 0) GTEST_SKIP() << "making a device node needs root";
  const ScratchDir dir;
  const std::string device = dir.File("null");
  ASSERT_EQ(::mknod(device.c_str(), S_IFCHR | 0666, ::makedev(1, 3)), 0);
  const std::string link = dir.File("null.json");
  std::filesystem::create_symlink(device, link);
  ExpectErrorAt(CatchInputError([&] { WriteOutputFile(device, "x"); }), device, 0, "", "is a character device");
  const InputError through = CatchInputError([&] { WriteOutputFile(link, "x", {false, "--out"}); });
  ExpectErrorAt(through, link, 0, "--out", "character device (behind a symbolic link)");
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_EQ(std::filesystem::read_symlink(link), device);
  struct stat status {};
  ASSERT_EQ(::lstat(device.c_str(), &status), 0);
  EXPECT_TRUE(S_ISCHR(status.st_mode)) << "the device node must still be a device";
  EXPECT_EQ(dir.Entries().size(), 2u);
}

TEST(OutputFile, FifoIsRefusedWithoutBlocking) {
  const ScratchDir dir;
  const std::string fifo = dir.File("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  ExpectErrorAt(CatchInputError([&] { WriteOutputFile(fifo, "x"); }), fifo, 0, "", "FIFO");
  ExpectErrorAt(CatchInputError([&] { CheckOutputFile(fifo); }), fifo, 0, "", "FIFO");
  struct stat status {};
  ASSERT_EQ(::lstat(fifo.c_str(), &status), 0);
  EXPECT_TRUE(S_ISFIFO(status.st_mode));
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"pipe"}));
}

TEST(OutputFile, SymlinkToRegularFileReplacesTheTargetAndKeepsTheLink) {
  const ScratchDir dir;
  std::filesystem::create_directory(dir.File("data"));
  std::filesystem::create_directory(dir.File("links"));
  const std::string target = dir.File("data/real.json");
  Put(target, "old");
  ASSERT_EQ(::chmod(target.c_str(), 0640), 0);
  const std::string link = dir.File("links/out.json");
  std::filesystem::create_symlink("../data/real.json", link);  // relative to the link's directory

  WriteOutputFile(link, "new");
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_EQ(std::filesystem::read_symlink(link), "../data/real.json");
  EXPECT_EQ(Slurp(target), "new");
  EXPECT_EQ(PermissionsOf(target), 0640u);
  // The temporary was made beside the target, and is gone.
  EXPECT_EQ(std::filesystem::directory_iterator(dir.File("data"))->path().filename(), "real.json");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.File("data")), {}), 1);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.File("links")), {}), 1);
}

TEST(OutputFile, DanglingSymlinkIsRefused) {
  const ScratchDir dir;
  const std::string link = dir.File("out.json");
  std::filesystem::create_symlink(dir.File("nowhere.json"), link);
  ExpectErrorAt(CatchInputError([&] { WriteOutputFile(link, "x"); }), link, 0, "", "which does not exist");
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_FALSE(std::filesystem::exists(dir.File("nowhere.json")));
}

TEST(OutputFile, ReadOnlyFileNeedsForce) {
  const ScratchDir dir;
  const std::string path = dir.File("kept.json");
  Put(path, "precious");
  ASSERT_EQ(::chmod(path.c_str(), 0444), 0);
  ExpectErrorAt(CatchInputError([&] { WriteOutputFile(path, "x", {false, "--json"}); }), path, 0, "--json",
                "read-only");
  ExpectErrorAt(CatchInputError([&] { CheckOutputFile(path, {false, "--json"}); }), path, 0, "--json",
                "read-only");
  EXPECT_EQ(Slurp(path), "precious");

  CheckOutputFile(path, {true, "--json"});
  WriteOutputFile(path, "replaced", {true, "--json"});
  EXPECT_EQ(Slurp(path), "replaced");
  EXPECT_EQ(PermissionsOf(path), 0444u) << "the mode is the file's, --force does not change it";
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"kept.json"}));
}

TEST(OutputFile, RootKeepsTheOwnerOfAReplacedFile) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to give a file to another user";
  const ScratchDir dir;
  const std::string path = dir.File("users.json");
  Put(path, "old");
  ASSERT_EQ(::chown(path.c_str(), 12345, 23456), 0);
  WriteOutputFile(path, "new");
  struct stat status {};
  ASSERT_EQ(::stat(path.c_str(), &status), 0);
  EXPECT_EQ(status.st_uid, 12345u);
  EXPECT_EQ(status.st_gid, 23456u);
}

// ------------------------------------------------------ inputs are kept

TEST(OutputFile, AnInputIsNeverReplacedByAnyName) {
  const ScratchDir dir;
  const RecordingInputs recording;
  const std::string input = dir.File("data.csv");
  Put(input, "x,y\n1,2\n");
  const std::string hard_link = dir.File("hard.csv");
  ASSERT_EQ(::link(input.c_str(), hard_link.c_str()), 0);
  const std::string soft_link = dir.File("soft.json");
  std::filesystem::create_symlink("data.csv", soft_link);
  const std::string other = dir.File("other.csv");
  Put(other, "unrelated");
  ASSERT_EQ(ReadFile(input), "x,y\n1,2\n");

  for (const std::string& name : {input, hard_link, soft_link, dir.path().string() + "/./data.csv"}) {
    const InputError error = CatchInputError([&] { WriteOutputFile(name, "clobbered", {false, "--json"}); });
    ExpectErrorAt(error, name, 0, "--json", "is the same file as the input '" + input + "'");
    ExpectErrorAt(CatchInputError([&] { CheckOutputFile(name, {true, "--json"}); }), name, 0, "--json",
                  "refusing to replace an input");  // --force does not change that
  }
  EXPECT_EQ(Slurp(input), "x,y\n1,2\n");
  EXPECT_TRUE(std::filesystem::is_symlink(soft_link));
  WriteOutputFile(other, "fine");  // a file that was not read is an ordinary output
  EXPECT_EQ(Slurp(other), "fine");
}

TEST(OutputFile, WithoutRecordingAReadFileMayBeWrittenBack) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  Put(path, "v1");
  {
    const RecordingInputs recording;
    ReadFile(path);
    EXPECT_THROW(WriteOutputFile(path, "v2"), InputError);
  }
  // Off (the default for library callers): a read-then-rewrite is allowed.
  ReadFile(path);
  WriteOutputFile(path, "v2");
  EXPECT_EQ(Slurp(path), "v2");
}

}  // namespace
}  // namespace qcar::model
