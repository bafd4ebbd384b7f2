#pragma once
// Reading whole input files, and hashing them for provenance. Writing is in
// model/output_file.h. Input is bounded: every file qcar reads goes through
// ReadFile or MapFile, which take only regular files no larger than a stated
// cap, and note each file read so that no output replaces it.

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace qcar::model {

// What a file read is for; each kind has its own size cap, because a record
// of 10^7 samples is a normal CSV file while a JSON model or vehicle file of
// a gigabyte is a mistake or an attack (nesting can make parsing superlinear).
enum class InputKind {
  kData,      // CSV tables, road profiles, sweep results: default cap 1 GiB
  kDocument,  // JSON component models, vehicles, sweep specs: default cap 64 MiB
};

// The caps in force. They are process-wide because the files are opened deep
// inside loaders (a vehicle file names law files); the qcar binary sets them
// once from --max-input-size and --max-json-size before a command runs.
struct InputLimits {
  std::uint64_t max_data_bytes = std::uint64_t{1} << 30;
  std::uint64_t max_document_bytes = std::uint64_t{64} << 20;
};
const InputLimits& CurrentInputLimits();
void SetInputLimits(const InputLimits& limits);

// "123", "64K", "512M", "1.5G", "2GiB", "1T": bytes, with binary multiples
// (K = 1024). Returns nothing for text that is not such a size or is 0.
std::optional<std::uint64_t> ParseByteSize(std::string_view text);
// The inverse for messages: "1 GiB", "64 MiB", "1.5 KiB", "300 bytes".
std::string FormatByteSize(std::uint64_t bytes);

// Reads a whole file. It must be a regular file (or a symlink to one): a FIFO
// would block, /dev/zero never ends, a directory or device has no content to
// parse; it is opened without blocking and refused. A file over the cap for
// `kind` is refused before anything is read, naming its size, the cap and the
// option that raises it; a file that grows past the cap while it is read is
// refused too. Throws InputError naming the path.
std::string ReadFile(const std::string& path, InputKind kind = InputKind::kData);

// A whole input file held read-only, checked as by ReadFile. A file with
// content is mapped from the page cache (no copy and no fresh memory: a
// 10^7-row CSV costs no second gigabyte); otherwise (a /proc file, or mmap
// refused) it is read. Text already in memory can be held the same way.
// Another process truncating a mapped file while qcar reads it would end
// qcar with SIGBUS; input files are not expected to shrink under a command.
class InputBytes {
 public:
  InputBytes() = default;
  explicit InputBytes(std::string text);
  InputBytes(InputBytes&& other) noexcept;
  InputBytes& operator=(InputBytes&& other) noexcept;
  InputBytes(const InputBytes&) = delete;
  InputBytes& operator=(const InputBytes&) = delete;
  ~InputBytes();

  std::string_view view() const { return view_; }

 private:
  friend InputBytes MapFile(const std::string& path, InputKind kind);
  std::string owned_;
  void* map_ = nullptr;
  std::size_t map_size_ = 0;
  std::string_view view_;
};
InputBytes MapFile(const std::string& path, InputKind kind = InputKind::kData);

// How messages name a file that is not a regular one, from its stat mode:
// "a directory", "a character device", "a pipe or FIFO"...
const char* FileTypeName(mode_t mode);

// Lower-case hex SHA-256 of a byte string (for provenance records).
std::string Sha256Hex(std::string_view bytes);

}  // namespace qcar::model
