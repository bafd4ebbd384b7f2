// `qcar sim` and `qcar compare` end to end, through the binary: outputs,
// verification test 5 (a `qcar fit` file runs in `qcar sim`) and error paths.

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace qcar::sim {
namespace {

using nlohmann::json;
using testing::ReadText;
using testing::RunQcar;
using testing::TempDir;
using testing::WriteText;

class SimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  json ReadJson(const std::string& name) const { return json::parse(ReadText(dir_ / name)); }

  std::filesystem::path dir_;
};

TEST_F(SimCli, WritesTimeSeriesAndMetrics) {
  const auto r = RunQcar("sim --vehicle light --road step:height=0.05,rise=0.05 --t-end 3 --out " + Path("ts.csv") +
                         " --json " + Path("m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string csv = ReadText(dir_ / "ts.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t [s],road [m],x_s [m],v_s [m/s],a_s [m/s^2],x_u [m],v_u [m/s],a_u [m/s^2],susp_travel [m],"
            "tire_force [N]");
  const json m = ReadJson("m.json");
  EXPECT_EQ(m["schema"], "qcar.sim_metrics");
  const auto steps = m["steps"].get<long>();
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), steps + 2);  // header + steps + 1 rows
  for (const char* key : {"ms", "mus", "ks", "cs", "kt"}) EXPECT_TRUE(m["effective"][key].is_number()) << key;
  EXPECT_NEAR(m["effective"]["ks"].get<double>(), 18000, 1e-6);
  EXPECT_GT(m["static"]["spring_deflection"].get<double>(), 0);
  EXPECT_GT(m["dt"].get<double>(), 0);
  EXPECT_TRUE(m["error_estimate"]["x_s"].is_number());
  EXPECT_LT(m["error_estimate"]["x_s_relative"].get<double>(), 1e-4);
  EXPECT_TRUE(m["metrics"]["overshoot_percent"].is_number());
  EXPECT_TRUE(m["metrics"]["sprung_acceleration_wk_rms"].is_number());

  const auto thin = RunQcar("sim --vehicle light --road step:height=0.05,rise=0.05 --t-end 3 --every 10 --out " +
                            Path("thin.csv"));
  ASSERT_EQ(thin.exit_code, 0) << thin.output;
  const std::string thin_csv = ReadText(dir_ / "thin.csv");
  EXPECT_EQ(std::count(thin_csv.begin(), thin_csv.end(), '\n'), steps / 10 + 2);
}

TEST_F(SimCli, CompareRunsAllThreeModels) {
  const auto r = RunQcar("compare --vehicle heavy --road sine:amplitude=0.01,frequency=2 --t-end 3 --json " +
                         Path("c.json") + " --out " + Path("ts.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* model : {"nonlinear", "linear-fit", "tangent-lin"}) {
    EXPECT_NE(r.output.find(model), std::string::npos) << model;
  }
  const json c = ReadJson("c.json");
  for (const char* model : {"nonlinear", "linear-fit", "tangent-linear"}) {
    EXPECT_TRUE(c["models"][model]["metrics"]["sprung_displacement_peak"].is_number()) << model;
    EXPECT_TRUE(std::filesystem::exists(dir_ / (std::string("ts-") + model + ".csv"))) << model;
  }
  // Tangent-linear shares the small-signal rates of the nonlinear model.
  EXPECT_NEAR(c["models"]["tangent-linear"]["effective"]["ks"].get<double>(),
              c["models"]["nonlinear"]["effective"]["ks"].get<double>(), 1e-6);
  const double nl = c["models"]["nonlinear"]["metrics"]["sprung_displacement_peak"];
  const double lf = c["models"]["linear-fit"]["metrics"]["sprung_displacement_peak"];
  EXPECT_NEAR(c["differences_percent"]["sprung_displacement_peak"]["vs_linear_fit"].get<double>(),
              100 * (nl - lf) / lf, 1e-9);
}

// Verification 5: the JSON written by `qcar fit` runs in `qcar sim`, and
// gives the same response as the built-in copy of the same law. The damper is
// fitted in the paper's sense (extension positive), which the simulator must
// read from the file's convention.
TEST_F(SimCli, Verification5_FitOutputRunsInSim) {
  std::ofstream spring(Path("spring.csv"));
  spring.precision(17);
  spring << "x [mm],F [N]\n";
  for (int i = 0; i <= 60; ++i) {
    const double x = 50.0 + 5.0 * i;
    spring << x << "," << ((((7.8e-7 * x - 0.00044) * x + 0.081) * x - 3.1) * x + 60) << "\n";
  }
  spring.close();
  std::ofstream damper(Path("damper.csv"));
  damper.precision(17);
  damper << "v [mm/s],F [N]\n";
  for (int i = 0; i <= 60; ++i) {
    const double v = -600.0 + 20.0 * i;
    damper << v << "," << (((2.7e-6 * v + 0.0026) * v + 1.3) * v - 190) << "\n";
  }
  damper.close();
  const auto fit_spring = RunQcar("fit " + Path("spring.csv") + " --x x --y F --degree 4 --component spring "
                                  "--x-convention 'compression positive' --json " + Path("spring.json"));
  ASSERT_EQ(fit_spring.exit_code, 0) << fit_spring.output;
  const auto fit_damper = RunQcar("fit " + Path("damper.csv") + " --x v --y F --degree 3 --component damper "
                                  "--x-convention 'extension positive' --json " + Path("damper.json"));
  ASSERT_EQ(fit_damper.exit_code, 0) << fit_damper.output;

  const std::string road = " --road bump:height=0.05,length=1,speed=10 --t-end 2";
  const auto fitted = RunQcar("sim --vehicle light --spring " + Path("spring.json") + " --damper " +
                              Path("damper.json") + road + " --json " + Path("a.json"));
  ASSERT_EQ(fitted.exit_code, 0) << fitted.output;
  EXPECT_EQ(fitted.output.find("names no sense"), std::string::npos) << fitted.output;
  const auto builtin = RunQcar("sim --vehicle light" + road + " --json " + Path("b.json"));
  ASSERT_EQ(builtin.exit_code, 0) << builtin.output;
  const json a = ReadJson("a.json"), b = ReadJson("b.json");
  EXPECT_EQ(a["components"]["spring"]["source"], Path("spring.json"));
  EXPECT_EQ(a["components"]["damper"]["source"], Path("damper.json"));
  EXPECT_EQ(a["components"]["damper"]["rig_sense"], "extension");
  for (const char* key : {"sprung_displacement_peak", "sprung_acceleration_rms", "suspension_travel_peak_to_peak",
                          "dynamic_tire_load_rms_ratio"}) {
    const double x = a["metrics"][key], y = b["metrics"][key];
    EXPECT_NEAR(x, y, 1e-6 * std::abs(y)) << key;
  }
  EXPECT_NEAR(a["static"]["spring_deflection"].get<double>(), b["static"]["spring_deflection"].get<double>(), 1e-9);
  EXPECT_NEAR(a["static"]["damper_force"].get<double>(), b["static"]["damper_force"].get<double>(), 1e-6);
}

TEST_F(SimCli, Verification7_LiftOffIsReported) {
  const auto r = RunQcar("sim --vehicle light --road bump:height=0.1,length=0.5,speed=20 --t-end 1 --json " +
                         Path("m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("lifted off"), std::string::npos) << r.output;
  const json m = ReadJson("m.json");
  EXPECT_GT(m["metrics"]["lift_off_time"].get<double>(), 0);
  EXPECT_GE(m["metrics"]["lift_off_events"].get<int>(), 1);
}

TEST_F(SimCli, PlotsWithMatplotlib) {
  const auto r = RunQcar("compare --vehicle light --road step:height=0.05,rise=0.05 --t-end 2 --plot " +
                         Path("c.png"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string png = ReadText(dir_ / "c.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
}

TEST_F(SimCli, BadRoadSpecIsBadInput) {
  const auto r = RunQcar("sim --vehicle light --road sine:amplitude=0.1 --t-end 1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--road"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frequency"), std::string::npos) << r.output;
}

TEST_F(SimCli, UnknownVehicleFieldIsBadInput) {
  const std::string text = ReadText(std::filesystem::path(QCAR_SOURCE_DIR) / "model/presets/light.json");
  json vehicle = json::parse(text);
  vehicle["tire"]["scaling"]["rated"] = 1.0;
  WriteText(dir_ / "car.json", vehicle.dump(2));
  const auto r = RunQcar("sim --vehicle " + Path("car.json") + " --road sine:amplitude=0.01,frequency=1 --t-end 1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("car.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("tire.scaling.rated"), std::string::npos) << r.output;
}

TEST_F(SimCli, DivergingSimulationIsBadInput) {
  // The light car's wheel hop (11 Hz) makes RK4 unstable for dt > 2.83 / w = 40 ms.
  const auto r = RunQcar("sim --vehicle light --road sine:amplitude=0.01,frequency=1 --t-end 5 --dt 0.05");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("diverged"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--dt"), std::string::npos) << r.output;
}

TEST_F(SimCli, LeavingTheDomainUnderPolicyErrorIsBadInput) {
  const auto r = RunQcar("sim --vehicle light --road bump:height=0.1,length=0.5,speed=20 --t-end 1 "
                         "--extrapolate error");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("left its fitted domain"), std::string::npos) << r.output;
}

TEST_F(SimCli, UsageErrors) {
  EXPECT_EQ(RunQcar("sim --vehicle light --t-end 1").exit_code, 1);  // no --road
  EXPECT_EQ(RunQcar("sim --vehicle light --road sine:amplitude=1,frequency=1 --t-end -1").exit_code, 1);
  EXPECT_EQ(RunQcar("sim --vehicle light --road sine:amplitude=1,frequency=1 --t-end 1 --model cubic").exit_code, 1);
  EXPECT_EQ(RunQcar("sim --vehicle light --road sine:amplitude=1,frequency=1 --t-end 1 --extrapolate x").exit_code, 1);
  // A bare name that is no preset is a misspelt preset: a bad option value.
  EXPECT_EQ(RunQcar("sim --vehicle medium --road sine:amplitude=1,frequency=1 --t-end 1").exit_code, 1);
  // A path that is not there is a file that cannot be read: bad input.
  EXPECT_EQ(RunQcar("sim --vehicle nosuch/medium.json --road sine:amplitude=1,frequency=1 --t-end 1").exit_code, 2);
}

// Issue 9: the messages of the smaller hardening items, the work limits, and
// the forces and metrics in the error estimate's output.
TEST_F(SimCli, BadStepOptionsAndWorkLimitsGiveClearErrors) {
  const std::string base = "sim --vehicle light --road sine:amplitude=0.01,frequency=2 ";
  auto r = RunQcar(base + "--t-end 2 --dt 0");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--dt: must be a positive step in seconds, got 0 (omit --dt for the default step)"),
            std::string::npos)
      << r.output;
  r = RunQcar(base + "--t-end 2 --every 0");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--every: must be a whole number of steps, at least 1"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("179769313486231570814"), std::string::npos) << r.output;
  // A speed that drives past the longest ISO 8608 profile names the speed.
  r = RunQcar("sim --vehicle light --road iso8608:class=C,speed=1e9 --t-end 2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'speed' 1e+09 m/s over t_end 2 s drives more road than one profile holds"),
            std::string::npos)
      << r.output;
  // 10^12 steps: refused at once, with or without a time series.
  for (const std::string& out : {std::string(), " --out " + Path("f.csv")}) {
    r = RunQcar(base + "--t-end 1e9" + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("'--t-end': the run needs 1e+12 RK4 steps (t_end 1e+09 s / dt 0.001 s), more than the "
                            "limit of 1e+08"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("--max-steps"), std::string::npos) << r.output;
  }
  // Raised, the same run is allowed as far as the time series' limit.
  r = RunQcar(base + "--t-end 1e5 --max-steps 200000000 --out " + Path("f.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'--out': the time series would hold 100000001 rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--every 21"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "f.csv"));
}

TEST_F(SimCli, ErrorEstimateReportsForcesAndMetricsAndWarnsOnACoarseStep) {
  const auto r = RunQcar("sim --vehicle light --road bump:height=0.05,length=0.5,speed=10 --t-end 1 --dt 0.005 --json " +
                         Path("m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("suspension force"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("qcar: warning: --dt 0.005 s: the step-doubling estimate puts relative errors above 0.001"),
            std::string::npos)
      << r.output;
  const json e = ReadJson("m.json")["error_estimate"];
  for (const char* key : {"tire_force", "suspension_force", "tire_force_relative", "suspension_force_relative"}) {
    EXPECT_TRUE(e[key].is_number()) << key;
  }
  EXPECT_GT(e["suspension_force"].get<double>(), 0);
  EXPECT_TRUE(e["metrics"]["sprung_acceleration_wk_rms"]["relative"].is_number());
  EXPECT_GT(e["worst"]["relative"].get<double>(), 1e-3);
}

}  // namespace
}  // namespace qcar::sim
