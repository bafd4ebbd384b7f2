// `qcar identify --lowpass-hz / --decimate / --central-differences / --trim-edges` end to end: the report states the
// filtering and counts the decimated samples; a cutoff at or above half the
// sampling frequency is bad input (exit 2, naming the file and the option);
// filtering without a time column is a usage error (exit 1).

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

class IdentifyFilterCli : public qcar::testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    // An axis record at 1 kHz: position [m] and force [N] = 90 a + 200 v + 20 sign(v).
    std::string csv = "t_s,q_m,force_N\n";
    char line[128];
    for (int i = 0; i < 4001; ++i) {
      const double t = i * 1e-3, w = 2 * 3.141592653589793 * 0.7;
      const double q = 0.05 * std::sin(w * t), v = 0.05 * w * std::cos(w * t), a = -0.05 * w * w * std::sin(w * t);
      const double f = 90 * a + 200 * v + 20 * std::tanh(v / 1e-3) + 0.5 * std::sin(1.0 * i * i);
      std::snprintf(line, sizeof line, "%.6f,%.9f,%.6f\n", t, q, f);
      csv += line;
    }
    data_ = (dir_ / "axis.csv").string();
    std::ofstream(data_) << csv;
  }
  std::string data_;
};

TEST_F(IdentifyFilterCli, DecimatedRunReportsTheFilterAndTheSampleCount) {
  const RunResult run = RunQcar("identify " + data_ +
                                " --x q_m --x-is-position --y force_N --t t_s --max-degree 1 --max-effects 1"
                                " --effects rate_dependence --lowpass-hz 100 --central-differences --trim-edges 50"
                                " --decimate 10 --quiet --report " + Path("r.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["input"]["n"], 391);  // ceil((4001 - 100) / 10)
  EXPECT_EQ(report["input"]["differentiator"]["method"], "central differences");
  EXPECT_EQ(report["input"]["differentiator"]["trim_edges"], 50);
  EXPECT_EQ(report["input"]["differentiator"]["decimate"], 10);
  EXPECT_EQ(report["input"]["differentiator"]["lowpass_hz"], 100.0);
  ASSERT_EQ(report["effects_added"].size(), 1u);
  EXPECT_NEAR(report["effects_added"][0]["parameters"]["coefficient"].get<double>(), 90, 5);
}

TEST_F(IdentifyFilterCli, BadCutoffExitsWith2AndMissingTimeWith1) {
  RunResult run = RunQcar("identify " + data_ + " --x q_m --x-is-position --y force_N --t t_s --lowpass-hz 600"
                          " --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("axis.csv"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("--lowpass-hz"), std::string::npos) << run.output;
  run = RunQcar("identify " + data_ + " --x q_m --y force_N --t t_s --decimate 1000 --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("--decimate"), std::string::npos) << run.output;
  run = RunQcar("identify " + data_ + " --x q_m --y force_N --t t_s --trim-edges 2001 --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("--trim-edges"), std::string::npos) << run.output;
  run = RunQcar("identify " + data_ + " --x q_m --y force_N --decimate 4 --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("--decimate"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("r.json")));
}

}  // namespace
}  // namespace qcar
