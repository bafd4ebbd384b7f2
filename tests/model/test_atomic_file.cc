#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>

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
using testing::ExpectErrorAt;
using testing::ScratchDir;

mode_t PermissionsOf(const std::string& path) {
  struct stat status {};
  EXPECT_EQ(::stat(path.c_str(), &status), 0) << path;
  return status.st_mode & 07777;
}

TEST(AtomicFile, WritesNewFileAndLeavesNoTemporary) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteFileAtomically(path, "hello\n");
  EXPECT_EQ(ReadFile(path), "hello\n");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

TEST(AtomicFile, NewFileGetsTheUmaskMode) {
  const ScratchDir dir;
  const std::string path = dir.File("out.json");
  const mode_t mask = ::umask(022);
  WriteFileAtomically(path, "x");
  ::umask(mask);
  EXPECT_EQ(PermissionsOf(path), 0644u);  // not mkstemp's 0600
}

TEST(AtomicFile, ReplacesContentAndKeepsMode) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteFileAtomically(path, "a much longer old content that must not survive as a tail\n");
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  WriteFileAtomically(path, "new\n");
  EXPECT_EQ(ReadFile(path), "new\n");
  EXPECT_EQ(PermissionsOf(path), 0640u);
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

TEST(AtomicFile, EmptyAndBinaryContent) {
  const ScratchDir dir;
  const std::string path = dir.File("bytes");
  const std::string bytes("a\0b\r\n\xff", 6);
  WriteFileAtomically(path, bytes);
  EXPECT_EQ(ReadFile(path), bytes);
  WriteFileAtomically(path, "");
  EXPECT_EQ(ReadFile(path), "");
}

TEST(AtomicFile, RelativePathInCurrentDirectory) {
  const ScratchDir dir;
  const std::filesystem::path previous = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  WriteFileAtomically("plain.txt", "here");
  std::filesystem::current_path(previous);
  EXPECT_EQ(ReadFile(dir.File("plain.txt")), "here");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"plain.txt"}));
}

TEST(AtomicFile, MissingDirectoryThrowsNamingThePath) {
  const ScratchDir dir;
  const std::string path = dir.File("no/such/dir/model.json");
  ExpectErrorAt(CatchInputError([&] { WriteFileAtomically(path, "x"); }), path, 0, "",
                "No such file or directory");
  EXPECT_TRUE(dir.Entries().empty());
}

TEST(AtomicFile, FailedRenameRemovesTheTemporary) {
  const ScratchDir dir;
  const std::string path = dir.File("taken");
  std::filesystem::create_directory(path);
  std::ofstream(dir.File("taken/inside")) << "keep";
  ExpectErrorAt(CatchInputError([&] { WriteFileAtomically(path, "x"); }), path, 0, "",
                "cannot write (rename)");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"taken"}));
  EXPECT_EQ(ReadFile(dir.File("taken/inside")), "keep");
}

// A write that fails half-way (here: the file size limit, as a full disk
// would) leaves the old file untouched and no temporary behind.
TEST(AtomicFile, FailedWriteKeepsOldContent) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteFileAtomically(path, "old content\n");

  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  rlimit small = saved;
  small.rlim_cur = 4096;
  const auto previous_handler = std::signal(SIGXFSZ, SIG_IGN);  // get EFBIG, not a signal
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const InputError error =
      CatchInputError([&] { WriteFileAtomically(path, std::string(1 << 20, 'n')); });
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, previous_handler);

  ExpectErrorAt(error, path, 0, "", "cannot write (write)");
  EXPECT_EQ(ReadFile(path), "old content\n");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

// A reader running alongside the writer only ever sees a complete version.
TEST(AtomicFile, ConcurrentReaderSeesOldOrNewNeverPartial) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  const std::string first(64 * 1024, 'a');
  const std::string second(96 * 1024, 'b');
  WriteFileAtomically(path, first);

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
  for (int i = 0; i < 100; ++i) WriteFileAtomically(path, i % 2 == 0 ? second : first);
  done = true;
  reader.join();

  EXPECT_EQ(torn, 0);
  EXPECT_GT(reads, 0);
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"model.json"}));
}

TEST(ReadFile, MissingFileAndDirectory) {
  const ScratchDir dir;
  const std::string missing = dir.File("missing.csv");
  ExpectErrorAt(CatchInputError([&] { ReadFile(missing); }), missing, 0, "",
                "cannot open: No such file or directory");
  const std::string directory = dir.path().string();
  ExpectErrorAt(CatchInputError([&] { ReadFile(directory); }), directory, 0, "", "cannot read");
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(Sha256Hex(std::string("\0", 1)),
            "6e340b9cffb37a989ca544e6bb780a2c78901d3fb33738768511a30617afa01d");
}

}  // namespace
}  // namespace qcar::model
