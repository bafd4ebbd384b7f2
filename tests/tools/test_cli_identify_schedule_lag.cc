// `qcar identify --model-out` on a law whose scheduling input is lagged
// (voltage_lag) writes a version-7 model (schedule.lag), and `qcar sim`
// runs it with the lag. The record is generated here with a known truth:
// an MR damper 1500 v + (40 + 80 u) tanh(v / 0.02) + N(0, 5 N), the field u
// lagging the command voltage s by tau = 30 ms, tau du/dt = s - u, u(0) =
// s(0), integrated by the test's own RK4 at 40 substeps a sample.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/fit/identify_test_util.h"
#include "tests/qcar_cli.h"
#include "tests/sim/test_util.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTau = 0.03;  // s

double Velocity(double t) { return 0.1 * std::sin(2 * kPi * t) + 0.05 * std::sin(2 * kPi * 2.7 * t + 0.3); }
// A smooth square wave between 0 and 2 V, period 0.5 s.
double Command(double t) { return 1 + std::tanh(4 * std::sin(2 * kPi * 2 * t)); }

std::string LaggedMrDamperCsv() {
  const double rate = 500;  // Hz, 20 s
  const int substeps = 40;
  const double h = 1 / (rate * substeps);
  std::mt19937 rng(20261224);
  std::normal_distribution<double> noise(0, 5);
  std::string csv = "time [s],velocity [m/s],force [N],volts [V]\n";
  double u = Command(0);
  char line[160];
  for (int i = 0; i < 20 * static_cast<int>(rate); ++i) {
    const double t = i / rate;
    if (i > 0) {
      const double t0 = (i - 1) / rate;
      for (int j = 0; j < substeps; ++j) {
        const double s = t0 + j * h;
        const double k1 = (Command(s) - u) / kTau;
        const double k2 = (Command(s + h / 2) - (u + h / 2 * k1)) / kTau;
        const double k3 = (Command(s + h / 2) - (u + h / 2 * k2)) / kTau;
        const double k4 = (Command(s + h) - (u + h * k3)) / kTau;
        u += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      }
    }
    const double v = Velocity(t);
    std::snprintf(line, sizeof line, "%.4f,%.10f,%.8f,%.10f\n", t, v,
                  1500 * v + (40 + 80 * u) * std::tanh(v / 0.02) + noise(rng), Command(t));
    csv += line;
  }
  return csv;
}

using sim::testing::ReadText;

class IdentifyScheduleLagCli : public qcar::testing::TempDirTest {};

TEST_F(IdentifyScheduleLagCli, TheLaggedLawIsWrittenAsVersion7AndQcarSimRunsItWithTheLag) {
  const std::string data = Write("mr.csv", LaggedMrDamperCsv());
  RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --component damper "
                          "--aux voltage=volts:V --effects coulomb_friction --max-degree 3 --no-polynomial-schedule "
                          "--report " + Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json report = nlohmann::json::parse(ReadText(Path("r.json")));
  ASSERT_TRUE(report["schedule_lag"].is_object()) << "the voltage lag was not taken: " << run.output;
  const nlohmann::json model = nlohmann::json::parse(ReadText(Path("m.json")));
  EXPECT_EQ(model["version"], 7);
  const nlohmann::json& lag = model["schedule"]["lag"];
  ASSERT_TRUE(lag.is_object()) << model["schedule"].dump();
  EXPECT_EQ(lag["unit"], "s");
  EXPECT_EQ(lag["model"], "tau du/dt = s - u, u(0) = s(0)");
  // The file's tau is the report's, and the truth lies in its interval.
  const double tau = lag["time_constant"].get<double>();
  EXPECT_EQ(tau, report["schedule_lag"]["time_constant"]["value"].get<double>());
  const std::array<double, 2> ci{lag["ci95"][0].get<double>(), lag["ci95"][1].get<double>()};
  EXPECT_EQ(ci[0], report["schedule_lag"]["time_constant"]["ci95"][0].get<double>());
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(ci, kTau)) << lag.dump();
  EXPECT_NEAR(tau, kTau, 0.05 * kTau);
  std::printf("  voltage lag in the model file: tau = %.5g s [%.5g, %.5g] (truth %.5g)\n", tau, ci[0], ci[1], kTau);

  // qcar sim runs it; the same law without its lag (version 4) runs the
  // same rows before a 0.1 -> 1.9 V step at 0.5 s (inside the record's
  // range of the voltage) and different ones after.
  nlohmann::json unlagged = model;
  unlagged["version"] = 4;
  unlagged["schedule"].erase("lag");
  unlagged.erase("coefficient_schedule");
  Write("unlagged.json", unlagged.dump(2));
  Write("step.csv", "t [s],u [V]\n0,0.1\n0.5,0.1\n0.501,1.9\n3,1.9\n");
  const std::string sim = "sim --vehicle light --road bump:height=0.05,length=1,speed=10 --t-end 1.5 --schedule voltage=" +
                          Path("step.csv") + ":u";
  run = RunQcar(sim + " --damper " + Path("m.json") + " --out " + Path("lagged.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = RunQcar(sim + " --damper " + Path("unlagged.json") + " --out " + Path("plain.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  sim::testing::ExpectSameBeforeAndDifferentAfterTheStep(ReadText(Path("lagged.csv")), ReadText(Path("plain.csv")), 0.5,
                                                        0.51);

  // At a constant voltage the lag is a no-op: the same bytes.
  const std::string constant = "sim --vehicle light --road bump:height=0.05,length=1,speed=10 --t-end 1.5 "
                               "--schedule voltage=1.5 --out ";
  run = RunQcar(constant + Path("c7.csv") + " --damper " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = RunQcar(constant + Path("c4.csv") + " --damper " + Path("unlagged.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(ReadText(Path("c7.csv")), ReadText(Path("c4.csv")));
}

}  // namespace
}  // namespace qcar
