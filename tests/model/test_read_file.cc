// model::ReadFile, the one door for every input file: regular files only,
// under a size cap that --max-input-size / --max-json-size raise.

#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/table.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::Contains;
using testing::ExpectErrorAt;
using testing::ScratchDir;

// Sets caps for one test and restores the defaults after it.
class ScopedLimits {
 public:
  explicit ScopedLimits(const InputLimits& limits) : saved_(CurrentInputLimits()) { SetInputLimits(limits); }
  ~ScopedLimits() { SetInputLimits(saved_); }

 private:
  InputLimits saved_;
};

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(ReadFile, RegularFileAndSymlinkToOne) {
  const ScratchDir dir;
  const std::string path = dir.File("data.csv");
  WriteBytes(path, "x,y\n1,2\n");
  EXPECT_EQ(ReadFile(path), "x,y\n1,2\n");
  const std::string link = dir.File("link.csv");
  std::filesystem::create_symlink(path, link);
  EXPECT_EQ(ReadFile(link), "x,y\n1,2\n");
}

TEST(ReadFile, DevZeroIsRefusedAtOnce) {
  // Read without limit, it would never end.
  ExpectErrorAt(CatchInputError([] { ReadFile("/dev/zero"); }), "/dev/zero", 0, "", "character device");
  ExpectErrorAt(CatchInputError([] { ReadTable("/dev/zero"); }), "/dev/zero", 0, "", "not a regular file");
  const ScratchDir dir;
  const std::string link = dir.File("zero.json");
  std::filesystem::create_symlink("/dev/zero", link);
  ExpectErrorAt(CatchInputError([&] { ReadFile(link, InputKind::kDocument); }), link, 0, "",
                "not a regular file");
}

TEST(ReadFile, FifoIsRefusedWithoutWaitingForAWriter) {
  const ScratchDir dir;
  const std::string fifo = dir.File("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto reading = std::async(std::launch::async, [&] { return CatchInputError([&] { ReadFile(fifo); }); });
  if (reading.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    ADD_FAILURE() << "ReadFile blocked on a FIFO";
    // Release the blocked open so the test can end.
    const int writer = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (writer >= 0) ::close(writer);
  }
  ExpectErrorAt(reading.get(), fifo, 0, "", "FIFO");
}

TEST(ReadFile, DirectoryIsRefused) {
  const ScratchDir dir;
  const std::string directory = dir.path().string();
  ExpectErrorAt(CatchInputError([&] { ReadFile(directory); }), directory, 0, "", "a directory, not a regular file");
}

TEST(ReadFile, DataCapIsStatedAndRaisedByItsOption) {
  const ScratchDir dir;
  const std::string path = dir.File("big.csv");
  WriteBytes(path, std::string(101, '1'));
  {
    const ScopedLimits limits({100, 1 << 20});
    const InputError error = CatchInputError([&] { ReadFile(path); });
    ExpectErrorAt(error, path, 0, "", "(101 bytes) is larger than the 100 bytes limit for data files");
    EXPECT_TRUE(Contains(error.what(), "--max-input-size")) << error.what();
    // A table read goes through the same door.
    ExpectErrorAt(CatchInputError([&] { ReadTable(path); }), path, 0, "", "--max-input-size");
    // The JSON cap is a different one.
    EXPECT_EQ(ReadFile(path, InputKind::kDocument).size(), 101u);
  }
  {
    const ScopedLimits limits({101, 1 << 20});
    EXPECT_EQ(ReadFile(path).size(), 101u);  // exactly at the cap
  }
}

TEST(ReadFile, DocumentCapNamesTheJsonOption) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteBytes(path, std::string(2048, ' '));
  const ScopedLimits limits({1 << 20, 1024});
  const InputError error = CatchInputError([&] { ReadFile(path, InputKind::kDocument); });
  ExpectErrorAt(error, path, 0, "", "(2 KiB) is larger than the 1 KiB limit for JSON files");
  EXPECT_TRUE(Contains(error.what(), "--max-json-size")) << error.what();
}

TEST(ReadFile, DefaultCaps) {
  const InputLimits defaults;
  EXPECT_EQ(defaults.max_data_bytes, std::uint64_t{1} << 30);
  EXPECT_EQ(defaults.max_document_bytes, std::uint64_t{64} << 20);
}

TEST(ReadFile, FileWhoseStatedSizeIsZeroIsReadToItsEndUnderTheCap) {
  // /proc files state size 0 but have content: the reader must not trust
  // the size, and must still stop at the cap.
  const std::string status = ReadFile("/proc/self/status");
  EXPECT_TRUE(Contains(status, "Name:")) << status.substr(0, 100);
  const ScopedLimits limits({16, 16});
  ExpectErrorAt(CatchInputError([] { ReadFile("/proc/self/status"); }), "/proc/self/status", 0, "",
                "grew while being read");
}

TEST(MapFile, SameBytesAsReadFileAndTheSameChecks) {
  const ScratchDir dir;
  const std::string path = dir.File("data.csv");
  std::string bytes;
  for (int i = 0; i < 5000; ++i) bytes += std::to_string(i) + "," + std::to_string(i * i) + "\n";
  WriteBytes(path, bytes);
  EXPECT_EQ(MapFile(path).view(), bytes);
  EXPECT_EQ(MapFile(path).view(), ReadFile(path));
  const std::string empty = dir.File("empty.csv");
  WriteBytes(empty, "");
  EXPECT_EQ(MapFile(empty).view(), "");
  // Nothing to map: a /proc file is read instead.
  EXPECT_TRUE(Contains(std::string(MapFile("/proc/self/status").view()), "Name:"));
  ExpectErrorAt(CatchInputError([] { MapFile("/dev/zero"); }), "/dev/zero", 0, "", "character device");
  ExpectErrorAt(CatchInputError([&] { MapFile(dir.path().string()); }), dir.path().string(), 0, "",
                "a directory");
  const ScopedLimits limits({100, 100});
  ExpectErrorAt(CatchInputError([&] { MapFile(path); }), path, 0, "", "--max-input-size");
}

TEST(InputBytes, MovesKeepTheBytesOfShortAndMappedText) {
  // A short string lives inside the object, so a move must re-point the view.
  InputBytes short_text(std::string("1,2\n"));
  InputBytes moved(std::move(short_text));
  EXPECT_EQ(moved.view(), "1,2\n");
  EXPECT_EQ(short_text.view(), "");
  InputBytes assigned;
  assigned = std::move(moved);
  EXPECT_EQ(assigned.view(), "1,2\n");

  const ScratchDir dir;
  const std::string path = dir.File("m.csv");
  WriteBytes(path, "x,y\n3,4\n");
  InputBytes mapped = MapFile(path);
  InputBytes taken(std::move(mapped));
  EXPECT_EQ(taken.view(), "x,y\n3,4\n");
  taken = std::move(assigned);  // unmaps the file, holds the string
  EXPECT_EQ(taken.view(), "1,2\n");
}

TEST(ByteSize, ParsesBytesAndBinaryMultiples) {
  EXPECT_EQ(ParseByteSize("123"), 123u);
  EXPECT_EQ(ParseByteSize("64K"), 65536u);
  EXPECT_EQ(ParseByteSize("64k"), 65536u);
  EXPECT_EQ(ParseByteSize("512M"), 512u * 1024 * 1024);
  EXPECT_EQ(ParseByteSize("1.5G"), 3u * 512 * 1024 * 1024);
  EXPECT_EQ(ParseByteSize("2GiB"), 2ull * 1024 * 1024 * 1024);
  EXPECT_EQ(ParseByteSize("1KB"), 1024u);
  EXPECT_EQ(ParseByteSize("1 M"), 1024u * 1024);
  EXPECT_EQ(ParseByteSize("1T"), 1ull << 40);
  EXPECT_EQ(ParseByteSize("100B"), 100u);
  for (const char* bad : {"", "0", "0.1", "abc", "1X", "-1", "1.2.3", "G", "1GG", "1e3", "99999999999T"}) {
    EXPECT_FALSE(ParseByteSize(bad).has_value()) << bad;
  }
}

TEST(ByteSize, FormatsForMessages) {
  EXPECT_EQ(FormatByteSize(1), "1 byte");
  EXPECT_EQ(FormatByteSize(300), "300 bytes");
  EXPECT_EQ(FormatByteSize(1536), "1.5 KiB");
  EXPECT_EQ(FormatByteSize(64ull << 20), "64 MiB");
  EXPECT_EQ(FormatByteSize(1ull << 30), "1 GiB");
  EXPECT_EQ(FormatByteSize(5ull << 40), "5 TiB");
}

}  // namespace
}  // namespace qcar::model
