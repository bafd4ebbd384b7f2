// Fuzz harness: the road parser (sim/road.h), as qcar sim --road SPEC reads
// it. An input is the spec on its first line (cut at a NUL byte, as an
// argument would be) and, after it, the content of a road table: a spec
// naming a relative file (`file:road.csv,speed=10`) reads that file from
// the scratch directory, where the rest of the input has been written. The
// road is then evaluated as the simulator samples it.

#include <cmath>
#include <string>

#include "sim/road.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::RunOneInput;
namespace sim = qcar::sim;

constexpr double kEnd = 2.0;  // s, sizes the default ISO 8608 length

void Exercise(const std::string& input) {
  const std::size_t newline = input.find('\n');
  std::string spec = input.substr(0, newline);
  spec = spec.substr(0, spec.find('\0'));
  const std::string table = newline == std::string::npos ? "" : input.substr(newline + 1);
  qcar::fuzz::WriteScratchFile("road.csv", table);
  const std::string prefix = "file:";
  if (spec.rfind(prefix, 0) == 0 && spec.size() > prefix.size() && spec[prefix.size()] != '/') {
    spec.insert(prefix.size(), qcar::fuzz::ScratchDirectory() + "/");
  }
  const sim::Road road = sim::Road::Parse(spec, kEnd);
  (void)road.highest_frequency();
  (void)road.memory_bytes();
  (void)road.step();
  if (const auto jump = road.jump_time()) (void)road.LeftLimit(*jump);
  for (int k = 0; k <= 64; ++k) (void)road(kEnd * k / 64.0);
  (void)road(-1.0);
  (void)road(1e9);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return RunOneInput([&] { Exercise(qcar::fuzz::AsText(data, size)); });
}
