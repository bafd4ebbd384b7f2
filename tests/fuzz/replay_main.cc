// The replay driver: runs a fuzz harness (LLVMFuzzerTestOneInput) once on
// every file of the corpus directories and files given, in name order, as
// libFuzzer would with -runs=0, but with any compiler and no libFuzzer. The
// default test suite replays the saved corpus this way, so every reproducer
// kept there stays fixed in the main (GCC) build and under tools/sanitize.sh.
// A finding aborts (tests/fuzz/fuzz_harness.h); an argument that holds no
// input is an error, so that a missing corpus cannot pass as a test.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR_OR_FILE...\n", argv[0]);
    return 1;
  }
  std::size_t replayed = 0;
  for (int a = 1; a < argc; ++a) {
    std::vector<fs::path> inputs;
    std::error_code error;
    if (fs::is_directory(argv[a], error)) {
      for (const fs::directory_entry& entry : fs::directory_iterator(argv[a])) {
        if (entry.is_regular_file()) inputs.push_back(entry.path());
      }
      std::sort(inputs.begin(), inputs.end());
    } else if (fs::is_regular_file(argv[a], error)) {
      inputs.emplace_back(argv[a]);
    }
    if (inputs.empty()) {
      std::fprintf(stderr, "%s: no input in %s\n", argv[0], argv[a]);
      return 1;
    }
    for (const fs::path& path : inputs) {
      std::ifstream in(path, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (!in.good() && !in.eof()) {
        std::fprintf(stderr, "%s: cannot read %s\n", argv[0], path.c_str());
        return 1;
      }
      std::fprintf(stderr, "replay %s\n", path.c_str());
      LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      ++replayed;
    }
  }
  std::printf("replayed %zu inputs\n", replayed);
  return 0;
}
