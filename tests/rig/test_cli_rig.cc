// `qcar identify-system --structure quarter-car` end to end through the
// binary: the report's fields and units, --model-out runnable by qcar sim,
// and usage errors. A short record (tests/rig/rig_generator.h) with a
// damper friction and the loop limited to two effect types, to stay fast.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/qcar_cli.h"
#include "tests/rig/rig_csv.h"
#include "tests/rig/rig_generator.h"

namespace qcar {
namespace {

namespace fs = std::filesystem;

struct Files {
  fs::path dir;
  Files() {
    dir = fs::temp_directory_path() / ("qcar-rig-cli-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    testing::RigTruth truth;
    truth.damper_friction = 60;
    testing::RigRun run;
    run.duration = 8;
    run.sample_rate = 250;
    run.seed = 5;
    const auto record = testing::GenerateRig(truth, run, {});
    std::ofstream(dir / "rig.csv") << testing::RigCsv(record);
    testing::RigCsvUnits metres;
    metres.x = "m";
    metres.x_si = 1;
    std::ofstream(dir / "rig_m.csv") << testing::RigCsv(record, metres);
    std::ofstream(dir / "vehicle.json") << testing::RigVehicleJson(truth);
  }
  ~Files() { fs::remove_all(dir); }
  std::string operator()(const std::string& name) const { return (dir / name).string(); }
};

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::vector<std::string> Args(const Files& f, const std::string& csv, const std::string& report) {
  return {"identify-system", f(csv), "--structure", "quarter-car", "--vehicle", f("vehicle.json"), "--t", "t",
          "--road", "road", "--measure", "a_s=a_s", "--measure", "susp_travel=susp_travel", "--effects",
          "coulomb_friction,lag", "--max-changes", "1", "--report", f(report), "--quiet"};
}

TEST(CliRig, ReportModelOutAndSim) {
  const Files f;
  std::vector<std::string> args = Args(f, "rig.csv", "report.json");
  args.insert(args.end(), {"--model-out", f("identified")});
  const auto run = testing::RunQcarArgv(args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json r = ReadJson(f("report.json"));
  EXPECT_EQ(r["schema"], "qcar.system_report");
  EXPECT_EQ(r["structure"], "quarter-car");
  for (const char* part : {"baseline", "reference", "final"}) {
    ASSERT_TRUE(r[part]["rmse"].contains("a_s")) << part;
    ASSERT_TRUE(r[part]["rmse"].contains("susp_travel")) << part;
  }
  ASSERT_EQ(r["effects_added"].size(), 1u);
  EXPECT_EQ(r["effects_added"][0]["component"], "damper");
  EXPECT_EQ(r["effects_added"][0]["type"], "coulomb_friction");
  ASSERT_EQ(r["tests"].size(), 1u);
  EXPECT_EQ(r["tests"][0]["name"], "tail");
  EXPECT_LT(r["tests"][0]["rmse"]["susp_travel"].get<double>(), r["tests"][0]["baseline"]["rmse"]["susp_travel"].get<double>());
  // The component files and the vehicle run in qcar sim.
  const nlohmann::json damper = ReadJson(f("identified/damper.json"));
  EXPECT_EQ(damper["version"], 2);
  EXPECT_EQ(damper["effects"][0]["type"], "coulomb_friction");
  const auto sim = testing::RunQcarArgv({"sim", "--vehicle", f("identified/vehicle.json"), "--road",
                                         "sine:amplitude=0.01,frequency=2", "--t-end", "1"});
  EXPECT_EQ(sim.exit_code, 0) << sim.err;

  // The same record with travel in metres: the travel errors are reported
  // in metres, 1000 times smaller; the rest is unchanged.
  const auto metres = testing::RunQcarArgv(Args(f, "rig_m.csv", "report_m.json"));
  ASSERT_EQ(metres.exit_code, 0) << metres.err;
  const nlohmann::json m = ReadJson(f("report_m.json"));
  EXPECT_NEAR(m["baseline"]["rmse"]["susp_travel"].get<double>() * 1000, r["baseline"]["rmse"]["susp_travel"].get<double>(),
              1e-6 * r["baseline"]["rmse"]["susp_travel"].get<double>());
  EXPECT_EQ(m["signals"][1]["unit"], "m");
}

TEST(CliRig, UsageErrors) {
  const Files f;
  const auto no_vehicle = testing::RunQcarArgv({"identify-system", f("rig.csv"), "--structure", "quarter-car", "--t",
                                                "t", "--road", "road", "--measure", "a_s=a_s"});
  EXPECT_NE(no_vehicle.exit_code, 0);
  EXPECT_NE(no_vehicle.err.find("--vehicle"), std::string::npos) << no_vehicle.err;
  const auto bad_signal = testing::RunQcarArgv({"identify-system", f("rig.csv"), "--structure", "quarter-car",
                                                "--vehicle", f("vehicle.json"), "--t", "t", "--road", "road",
                                                "--measure", "a_s=tire_force"});
  EXPECT_EQ(bad_signal.exit_code, 2);
  EXPECT_NE(bad_signal.err.find("tire_force"), std::string::npos) << bad_signal.err;
  const auto oscillator_flags = testing::RunQcarArgv({"identify-system", f("rig.csv"), "--structure", "quarter-car",
                                                      "--vehicle", f("vehicle.json"), "--t", "t", "--road", "road",
                                                      "--measure", "a_s=a_s", "--input", "road"});
  EXPECT_NE(oscillator_flags.exit_code, 0);
  EXPECT_NE(oscillator_flags.err.find("--measure"), std::string::npos) << oscillator_flags.err;
}

}  // namespace
}  // namespace qcar
