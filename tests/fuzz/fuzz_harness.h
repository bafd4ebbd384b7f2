#pragma once
// What every qcar fuzz harness shares (tests/fuzz/fuzz_*.cc).
//
// A harness feeds one input to a reader the way a qcar command would and
// judges the outcome. model::InputError is the expected outcome of bad
// input: the command turns it into "qcar: error: FILE:LINE: ..." and exit 2.
// Anything else that escapes - another exception type, even one that the
// command line would map to exit 2 without a location, or exit 3 as "a bug
// in qcar" - is a finding: it is printed and the process aborts, so that
// libFuzzer keeps the input as a crash and the replay driver fails. Crashes,
// sanitizer reports, leaks, timeouts and huge allocations are findings by
// libFuzzer's own rules (tools/fuzz.sh sets -rss_limit_mb, -malloc_limit_mb
// and -timeout).
//
// The same harness sources are linked either with libFuzzer (clang,
// -DQCAR_FUZZ=ON) or with replay_main.cc, a plain driver that runs each file
// of a corpus once (any compiler: the default suite replays the corpus).
//
// Adding a harness for a new reader: write tests/fuzz/fuzz_NAME.cc defining
// LLVMFuzzerTestOneInput through RunOneInput, seed tests/fuzz/corpus/NAME/
// from real files, and add one qcar_add_fuzz_target(NAME ...) line to
// tests/fuzz/CMakeLists.txt (and, for a file format the CLI reads, one case
// in cli_corpus_test.cc).

#include <cxxabi.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <typeinfo>

#include "model/error.h"
#include "model/vehicle.h"

namespace qcar::fuzz {

// Ends the process as a finding: libFuzzer reports the abort with the input.
[[noreturn]] inline void Finding(const std::string& what) {
  std::fprintf(stderr, "qcar fuzz: FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

// A property of a successful read that must hold (a model that was read
// must be written back and read again, ...); a finding when it does not.
inline void Require(bool holds, const std::string& what) {
  if (!holds) Finding("property violated: " + what);
}

inline std::string TypeName(const std::type_info& type) {
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> name(abi::__cxa_demangle(type.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? name.get() : type.name();
}

// Runs `body`; InputError is expected, anything else escaping is a finding.
template <typename Body>
int RunOneInput(Body&& body) {
  try {
    body();
  } catch (const model::InputError&) {
    // The expected outcome of bad input.
  } catch (const std::exception& e) {
    Finding("uncaught " + TypeName(typeid(e)) + ": " + e.what());
  } catch (...) {
    Finding("uncaught exception of unknown type");
  }
  return 0;
}

inline std::string AsText(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// A private directory for the files readers open by name (law files named
// in a vehicle, a road table), made once per process and removed at exit.
// It holds the built-in files (model/presets/*.json) under their names, so
// a vehicle or sweep seed naming "paper_spring_nonlinear.json" or
// "light.json" resolves there, as it does for tests/fuzz/cli_corpus_test.cc,
// which runs qcar in a directory holding copies of the same files.
inline const std::string& ScratchDirectory() {
  static const std::string directory = [] {
    std::string pattern = (std::filesystem::temp_directory_path() / "qcar-fuzz-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) Finding("cannot create a scratch directory in " + pattern);
    for (const std::string& name : model::BuiltinFileNames()) {
      std::ofstream(std::filesystem::path(pattern) / name, std::ios::binary) << model::BuiltinFile(name);
    }
    static const std::string removed_at_exit = pattern;
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(removed_at_exit, ignored);
    });
    return pattern;
  }();
  return directory;
}

// Writes `bytes` to NAME in the scratch directory and returns its path.
inline std::string WriteScratchFile(const std::string& name, std::string_view bytes) {
  const std::string path = (std::filesystem::path(ScratchDirectory()) / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) Finding("cannot write " + path);
  return path;
}

}  // namespace qcar::fuzz
