#include "model/atomic_file.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "model/error.h"
#include "model/output_file.h"

namespace qcar::model {
namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

InputLimits& MutableInputLimits() {
  static InputLimits limits;
  return limits;
}

struct CapFor {
  std::uint64_t bytes;
  const char* what;    // "data files"
  const char* option;  // the flag that raises it
};

CapFor CapForKind(InputKind kind) {
  const InputLimits& limits = CurrentInputLimits();
  if (kind == InputKind::kDocument) {
    return {limits.max_document_bytes, "JSON files", "--max-json-size"};
  }
  return {limits.max_data_bytes, "data files", "--max-input-size"};
}

// `what` says how big the file is: "(3 GiB) is" or "grew while being read and is".
[[noreturn]] void ThrowOverCap(const std::string& path, const std::string& what, const CapFor& cap) {
  throw InputError(path, 0, "",
                   "cannot read: the file " + what + " larger than the " + FormatByteSize(cap.bytes) +
                       " limit for " + cap.what + "; raise it with `qcar " + cap.option + " SIZE`");
}

// Closes the descriptor on every path out of ReadFile.
struct FileDescriptor {
  int fd = -1;
  explicit FileDescriptor(int descriptor) : fd(descriptor) {}
  FileDescriptor(FileDescriptor&& other) noexcept : fd(std::exchange(other.fd, -1)) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

const char* FileTypeName(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a pipe or FIFO";  // standard output is often an anonymous pipe
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

const InputLimits& CurrentInputLimits() { return MutableInputLimits(); }

void SetInputLimits(const InputLimits& limits) { MutableInputLimits() = limits; }

std::optional<std::uint64_t> ParseByteSize(std::string_view text) {
  std::size_t digits = 0;
  while (digits < text.size() && ((text[digits] >= '0' && text[digits] <= '9') || text[digits] == '.')) {
    ++digits;
  }
  if (digits == 0 || digits > 24) return std::nullopt;
  const std::string number(text.substr(0, digits));
  char* stop = nullptr;
  const double value = std::strtod(number.c_str(), &stop);
  if (stop != number.c_str() + number.size()) return std::nullopt;  // "1.2.3"

  std::string_view suffix = text.substr(digits);
  if (!suffix.empty() && suffix.front() == ' ') suffix.remove_prefix(1);
  double multiple = 1;
  if (!suffix.empty()) {
    static constexpr std::string_view kPrefixes = "KMGT";
    const char prefix = static_cast<char>(std::toupper(static_cast<unsigned char>(suffix.front())));
    const std::size_t power = kPrefixes.find(prefix);
    if (power != std::string_view::npos) {
      multiple = std::ldexp(1.0, 10 * static_cast<int>(power + 1));
      suffix.remove_prefix(1);
      if (suffix == "iB" || suffix == "B") suffix = {};
    } else if (suffix == "B") {
      suffix = {};
    }
    if (!suffix.empty()) return std::nullopt;
  }
  const double bytes = std::floor(value * multiple);
  if (!(bytes >= 1) || bytes > std::ldexp(1.0, 62)) return std::nullopt;
  return static_cast<std::uint64_t>(bytes);
}

std::string FormatByteSize(std::uint64_t bytes) {
  static constexpr const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB"};
  if (bytes < 1024) return std::to_string(bytes) + (bytes == 1 ? " byte" : " bytes");
  double value = static_cast<double>(bytes);
  int unit = -1;
  while (value >= 1024 && unit < 3) {
    value /= 1024;
    ++unit;
  }
  char text[32];
  std::snprintf(text, sizeof text, value == std::floor(value) ? "%.0f %s" : "%.3g %s", value, kUnits[unit]);
  return text;
}

namespace {

// An input file opened and checked: a regular file under its cap.
struct CheckedInput {
  FileDescriptor file;
  std::uint64_t size;
  CapFor cap;
};

CheckedInput OpenChecked(const std::string& path, InputKind kind) {
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) throw InputError(path, 0, "", "cannot open: " + ErrnoText(errno));
  CheckedInput input{FileDescriptor(fd), 0, CapForKind(kind)};
  NoteInputFile(fd, path);  // no output may replace it (model/output_file.h)
  struct stat status {};
  if (::fstat(fd, &status) != 0) throw InputError(path, 0, "", "cannot read: " + ErrnoText(errno));
  if (!S_ISREG(status.st_mode)) {
    throw InputError(path, 0, "",
                     std::string("cannot read: ") + FileTypeName(status.st_mode) +
                         ", not a regular file (qcar reads only regular files)");
  }
  input.size = static_cast<std::uint64_t>(status.st_size);
  if (input.size > input.cap.bytes) ThrowOverCap(path, "(" + FormatByteSize(input.size) + ") is", input.cap);
  return input;
}

// One allocation of the stated size; a file that grows meanwhile (or a
// /proc file that states 0) is read on in chunks, still under the cap.
std::string ReadAll(const std::string& path, const CheckedInput& input) {
  std::string content(static_cast<std::size_t>(input.size), '\0');
  std::size_t filled = 0;
  std::array<char, 1 << 16> chunk;
  for (;;) {
    const bool in_place = filled < content.size();
    char* target = in_place ? content.data() + filled : chunk.data();
    const std::size_t room = in_place ? content.size() - filled : chunk.size();
    const ssize_t got = ::read(input.file.fd, target, room);
    if (got == 0) break;
    if (got < 0) {
      if (errno == EINTR) continue;
      throw InputError(path, 0, "", "cannot read: " + ErrnoText(errno));
    }
    const auto count = static_cast<std::size_t>(got);
    if (!in_place) {
      if (filled + count > input.cap.bytes) ThrowOverCap(path, "grew while being read and is", input.cap);
      content.append(chunk.data(), count);
    }
    filled += count;
  }
  content.resize(filled);  // the file shrank while it was read
  return content;
}

}  // namespace

std::string ReadFile(const std::string& path, InputKind kind) {
  return ReadAll(path, OpenChecked(path, kind));
}

InputBytes::InputBytes(std::string text) : owned_(std::move(text)), view_(owned_) {}

InputBytes::InputBytes(InputBytes&& other) noexcept
    : owned_(std::move(other.owned_)),
      map_(std::exchange(other.map_, nullptr)),
      map_size_(std::exchange(other.map_size_, 0)) {
  view_ = map_ != nullptr ? other.view_ : std::string_view(owned_);  // a short string's bytes move
  other.view_ = {};
}

InputBytes& InputBytes::operator=(InputBytes&& other) noexcept {
  if (this == &other) return *this;
  if (map_ != nullptr) ::munmap(map_, map_size_);
  owned_ = std::move(other.owned_);
  map_ = std::exchange(other.map_, nullptr);
  map_size_ = std::exchange(other.map_size_, 0);
  view_ = map_ != nullptr ? other.view_ : std::string_view(owned_);
  other.view_ = {};
  return *this;
}

InputBytes::~InputBytes() {
  if (map_ != nullptr) ::munmap(map_, map_size_);
}

InputBytes MapFile(const std::string& path, InputKind kind) {
  const CheckedInput input = OpenChecked(path, kind);
  InputBytes bytes;
  if (input.size > 0) {
    const auto size = static_cast<std::size_t>(input.size);
    void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, input.file.fd, 0);
    if (map != MAP_FAILED) {
      // Advice only (read ahead, in order); a refusal changes nothing.
      ::madvise(map, size, MADV_SEQUENTIAL);
      ::madvise(map, size, MADV_WILLNEED);
      bytes.map_ = map;
      bytes.map_size_ = size;
      bytes.view_ = std::string_view(static_cast<const char*>(map), size);
      return bytes;
    }
  }
  return InputBytes(ReadAll(path, input));  // nothing to map (a /proc file), or mmap refused
}

std::string Sha256Hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("OpenSSL SHA-256 failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 0x0f];
  }
  return hex;
}

}  // namespace qcar::model
