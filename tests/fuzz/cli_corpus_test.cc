// No saved fuzz input may reach exit 3 ("internal error", a bug in qcar by
// definition) through the command line (issue 9): every file of
// tests/fuzz/corpus/TARGET is run through the qcar binary as the input it
// stands for, and must end in 0 (ok), 1 (usage) or 2 (bad input). The runs
// are kept short (50 ms of simulated time, at most 2 x 10^4 steps, one run
// of a sweep) so that the whole corpus takes seconds, as in the harnesses.
//
// Like the harnesses' scratch directory (tests/fuzz/fuzz_harness.h), the
// directory a command runs in holds copies of model/presets/*.json, so that
// a vehicle naming "paper_spring_nonlinear.json" or a sweep naming
// "light.json" finds them.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/qcar_cli.h"

namespace {

namespace fs = std::filesystem;
using qcar::testing::RunQcarArgv;
using qcar::testing::SeparateResult;

const char* const kShortRun[] = {"--t-end", "0.05", "--max-steps", "20000"};
const char* const kSineRoad = "--road=sine:amplitude=0.01,frequency=2";

std::vector<fs::path> CorpusFiles(const std::string& target) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(fs::path(QCAR_FUZZ_CORPUS) / target)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class CliCorpusTest : public qcar::testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    for (const auto& entry : fs::directory_iterator(fs::path(QCAR_SOURCE_DIR) / "model" / "presets")) {
      if (entry.path().extension() == ".json") fs::copy_file(entry.path(), dir_ / entry.path().filename());
    }
  }

  // Runs qcar ARGUMENTS in the test's directory; exit 3, a signal or no
  // exit at all is a failure naming the input.
  void ExpectHandled(const fs::path& input, std::vector<std::string> arguments, bool short_run = false) {
    if (short_run) arguments.insert(arguments.end(), std::begin(kShortRun), std::end(kShortRun));
    const SeparateResult r = RunQcarArgv(arguments, {}, dir_.string());
    std::string command = "qcar";
    for (const std::string& a : arguments) command += " '" + a + "'";
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1 || r.exit_code == 2)
        << input.filename().string() << ": " << command << " exited " << r.exit_code << "\n"
        << r.err.substr(0, 2000);
    ++runs_;
  }

  // Every test must have run something: an empty corpus passes nothing.
  void TearDown() override {
    EXPECT_GT(runs_, 0) << "no corpus input was run";
    TempDirTest::TearDown();
  }

  int runs_ = 0;
};

TEST_F(CliCorpusTest, TablesAsFitData) {
  for (const fs::path& file : CorpusFiles("table")) {
    ExpectHandled(file, {"fit", file.string(), "--x", "1", "--y", "2", "--quiet"});
  }
}

TEST_F(CliCorpusTest, RecordsInIdentify) {
  // The layouts of tests/fuzz/fuzz_record.cc: time, input, output, displacement.
  const std::string report = Path("report.json");
  for (const fs::path& file : CorpusFiles("record")) {
    const std::string data = file.string();
    ExpectHandled(file, {"identify", data, "--t", "1", "--x", "2", "--y", "3", "--component", "spring", "--report",
                         report, "--max-effects", "1", "--max-degree", "3", "--force", "--quiet"});
    ExpectHandled(file, {"identify", data, "--t", "1", "--x", "2", "--y", "3", "--aux", "4", "--component", "damper",
                         "--x-is-position", "--smooth-y", "--lowpass-hz", "20", "--decimate", "2", "--report", report,
                         "--max-effects", "1", "--max-degree", "3", "--force", "--quiet"});
    ExpectHandled(file, {"identify", data, "--x", "1", "--y", "2", "--report", report, "--max-effects", "1",
                         "--max-degree", "3", "--force", "--quiet"});
  }
}

TEST_F(CliCorpusTest, ComponentModelsInEvalAndAsLaws) {
  for (const fs::path& file : CorpusFiles("component_model")) {
    ExpectHandled(file, {"eval", file.string(), "0", "1", "-1"});
    for (const char* role : {"--spring", "--damper", "--tire"}) {
      ExpectHandled(file, {"sim", "--vehicle", "light", role, file.string(), kSineRoad}, true);
    }
  }
}

TEST_F(CliCorpusTest, VehiclesInSimAndCompare) {
  const std::string vehicle = Path("fuzz_vehicle.json");
  for (const fs::path& file : CorpusFiles("vehicle")) {
    fs::copy_file(file, vehicle, fs::copy_options::overwrite_existing);
    ExpectHandled(file, {"sim", "--vehicle", vehicle, kSineRoad}, true);
    ExpectHandled(file, {"compare", "--vehicle", vehicle, kSineRoad}, true);
  }
}

TEST_F(CliCorpusTest, SweepSpecsRunTheirFirstRun) {
  const std::string spec = Path("fuzz_spec.json");
  const std::string out = Path("fuzz_sweep.csv");
  for (const fs::path& file : CorpusFiles("sweep_spec")) {
    fs::copy_file(file, spec, fs::copy_options::overwrite_existing);
    for (const std::string& stale : {out, out + ".partial", out + ".partial.owner"}) fs::remove(stale);
    // Shard 0 of 10^6: run 0 only, unless the spec has more than 10^6 runs.
    ExpectHandled(file, {"sweep", spec, "--out", out, "--threads", "1", "--shard", "0/1000000", "--max-runs", "16",
                         "--max-steps", "20000"});
  }
}

TEST_F(CliCorpusTest, RoadsInSim) {
  for (const fs::path& file : CorpusFiles("road")) {
    // As the road harness reads an input: the spec, then the road table.
    const std::string input = ReadBytes(file);
    const std::size_t newline = input.find('\n');
    std::string spec = input.substr(0, newline);
    spec = spec.substr(0, spec.find('\0'));
    std::ofstream(Path("road.csv"), std::ios::binary)
        << (newline == std::string::npos ? std::string() : input.substr(newline + 1));
    ExpectHandled(file, {"sim", "--vehicle", "light", "--road=" + spec}, true);
  }
}

}  // namespace
