// `qcar sim --schedule`: a law whose effects are scheduled (a version-4
// component model) run with its scheduling input constant or from a time
// file. The oracle is a plain version-2 law whose parameters the test
// computes by hand from the affine law, p(V) = intercept + slope V; both
// files are written here as JSON text, not by the model writer.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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

// A damper file: 1500 N s/m plus a Coulomb friction (force, smoothing
// velocity); `schedule` null for version 2, else the slopes for version 4.
json Damper(double force, double smoothing, const json& slopes) {
  json effect = {{"type", "coulomb_friction"},
                 {"stage", "additive"},
                 {"state_size", 0},
                 {"parameters", {{"force", force}, {"smoothing_velocity", smoothing}}},
                 {"units", {{"force", "N"}, {"smoothing_velocity", "m/s"}}},
                 {"intervals", {{"force", {nullptr, nullptr}}, {"smoothing_velocity", {nullptr, nullptr}}}},
                 {"settings", json::object()},
                 {"settings_units", json::object()}};
  json stats = {{"n", 100},        {"dof", 96},        {"sse", nullptr},  {"sst", nullptr}, {"r2", nullptr},
                {"adj_r2", nullptr}, {"rmse", nullptr}, {"error_pct", nullptr}, {"aic", nullptr},
                {"bic", nullptr},  {"cond", nullptr},  {"rank", 2},       {"cv_rmse", nullptr},
                {"stderr", json::array()}, {"ci95", json::array()}};
  json document = {{"schema", "qcar.component_model"},
                   {"version", slopes.is_null() ? 2 : 4},
                   {"component", "damper"},
                   {"input", {{"name", "velocity"}, {"unit", "m/s"}, {"convention", "extension (rebound) positive"}}},
                   {"output", {{"name", "force"}, {"unit", "N"}, {"convention", "force resisting the input positive"}}},
                   {"degree", 1},
                   {"coefficients", {0.0, 1500.0}},
                   {"coefficients_si", {0.0, 1500.0}},
                   {"scaling", {{"center", 0.0}, {"scale", 1.0}}},
                   {"scaled_coefficients", {0.0, 1500.0}},
                   {"domain", {-1.0, 1.0}},
                   {"domain_si", {-1.0, 1.0}},
                   {"stats", stats},
                   {"degrees", json::array()},
                   {"selection", "by hand"},
                   {"warnings", json::array()},
                   {"provenance", {{"file", ""}, {"sha256", ""}, {"columns", json::object()},
                                   {"options", json::object()}, {"version", "test"}}},
                   {"units", json::object()}};
  if (!slopes.is_null()) {
    effect["schedule"] = {{"slopes", slopes},
                          {"slope_units", {{"force", "N/V"}, {"smoothing_velocity", "(m/s)/V"}}},
                          {"slope_intervals", {{"force", {nullptr, nullptr}}, {"smoothing_velocity", {nullptr, nullptr}}}}};
    document["schedule"] = {{"role", "voltage"}, {"name", "Y"}, {"unit", "V"}, {"convention", "as measured"},
                            {"domain", {0.0, 2.0}}};
  }
  document["effects"] = json::array({effect});
  return document;
}

// The same damper with a Bouc-Wen term in place of the friction (the
// Spencer-type MR damper: the hysteretic stiffness alpha grows with the
// voltage); `alpha_slope` null for version 2, else alpha's slope in N/(m V)
// for version 4, the other three parameters' slopes 0.
json BoucWenDamper(double alpha, const json& alpha_slope) {
  json document = Damper(0, 1, nullptr);
  const json names = {"alpha", "beta_gamma", "beta_delta", "nu"};
  json effect = {{"type", "bouc_wen"},
                 {"stage", "additive"},
                 {"state_size", 1},
                 {"parameters", {{"alpha", alpha}, {"beta_gamma", 150.0}, {"beta_delta", 50.0}, {"nu", 1.5}}},
                 {"units", {{"alpha", "N/m"}, {"beta_gamma", "1/m"}, {"beta_delta", "1/m"}, {"nu", "1"}}},
                 {"intervals", json::object()},
                 {"settings", {{"reference_force", 500.0}}},
                 {"settings_units", {{"reference_force", "N"}}}};
  for (const auto& name : names) effect["intervals"][name.get<std::string>()] = {nullptr, nullptr};
  if (!alpha_slope.is_null()) {
    effect["schedule"] = {{"slopes", {{"alpha", alpha_slope}, {"beta_gamma", 0.0}, {"beta_delta", 0.0}, {"nu", 0.0}}},
                          {"slope_units", {{"alpha", "(N/m)/V"}, {"beta_gamma", "(1/m)/V"}, {"beta_delta", "(1/m)/V"},
                                           {"nu", "1/V"}}},
                          {"slope_intervals", effect["intervals"]}};
    document["version"] = 4;
    document["schedule"] = {{"role", "voltage"}, {"name", "Y"}, {"unit", "V"}, {"convention", "as measured"},
                            {"domain", {0.0, 2.0}}};
  }
  document["effects"] = json::array({effect});
  return document;
}

class ScheduleCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    // force 40 + 80 V N, smoothing 0.03125 + 0.0078125 V m/s: binary fractions, so p(1.5) is exact.
    WriteText(dir_ / "mr.json", Damper(40.0, 0.03125, {{"force", 80.0}, {"smoothing_velocity", 0.0078125}}).dump(2));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

const char* const kRoad = " --vehicle light --road bump:height=0.05,length=1,speed=10 --t-end 1.5";

TEST_F(ScheduleCli, AtConstantVoltageTheScheduledDamperIsThePlainDamperAtThatVoltage) {
  // By hand: 40 + 80 * 1.5 = 160 N, 0.03125 + 0.0078125 * 1.5 = 0.04296875 m/s.
  WriteText(dir_ / "plain.json", Damper(160.0, 0.04296875, nullptr).dump(2));
  const auto scheduled = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                                 " --schedule voltage=1.5 --out " + Path("a.csv"));
  ASSERT_EQ(scheduled.exit_code, 0) << scheduled.output;
  const auto plain = RunQcar(std::string("sim") + kRoad + " --damper " + Path("plain.json") + " --out " + Path("b.csv"));
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  EXPECT_EQ(ReadText(dir_ / "a.csv"), ReadText(dir_ / "b.csv"));
  // The friction matters: at 0 V (40 N) the run differs.
  const auto low = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                           " --schedule voltage=0:V --out " + Path("c.csv"));
  ASSERT_EQ(low.exit_code, 0) << low.output;
  EXPECT_NE(ReadText(dir_ / "a.csv"), ReadText(dir_ / "c.csv"));
}

// A scheduled Bouc-Wen (what `qcar identify` writes for bouc_wen@voltage)
// runs: at 1.5 V it is the plain Bouc-Wen with alpha = 2e5 + 1e5 * 1.5 N/m
// (by hand), byte for byte, and at 0 V the run differs.
TEST_F(ScheduleCli, AScheduledBoucWenIsThePlainOneAtItsVoltage) {
  WriteText(dir_ / "bw.json", BoucWenDamper(2e5, 1e5).dump(2));
  WriteText(dir_ / "plain.json", BoucWenDamper(3.5e5, nullptr).dump(2));
  const auto scheduled = RunQcar(std::string("sim") + kRoad + " --damper " + Path("bw.json") +
                                 " --schedule voltage=1.5 --out " + Path("a.csv"));
  ASSERT_EQ(scheduled.exit_code, 0) << scheduled.output;
  const auto plain = RunQcar(std::string("sim") + kRoad + " --damper " + Path("plain.json") + " --out " + Path("b.csv"));
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  EXPECT_EQ(ReadText(dir_ / "a.csv"), ReadText(dir_ / "b.csv"));
  const auto low = RunQcar(std::string("sim") + kRoad + " --damper " + Path("bw.json") +
                           " --schedule voltage=0 --out " + Path("c.csv"));
  ASSERT_EQ(low.exit_code, 0) << low.output;
  EXPECT_NE(ReadText(dir_ / "a.csv"), ReadText(dir_ / "c.csv"));
}

TEST_F(ScheduleCli, TheValueIsConvertedFromItsUnit) {
  const auto volts = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                             " --schedule voltage=0.5 --json " + Path("v.json"));
  ASSERT_EQ(volts.exit_code, 0) << volts.output;
  const auto millivolts = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                                  " --schedule voltage=500:mV --json " + Path("mv.json"));
  ASSERT_EQ(millivolts.exit_code, 0) << millivolts.output;
  const json a = json::parse(ReadText(dir_ / "v.json")), b = json::parse(ReadText(dir_ / "mv.json"));
  const double x = a["metrics"]["sprung_displacement_peak"], y = b["metrics"]["sprung_displacement_peak"];
  EXPECT_NEAR(x, y, 1e-12 * std::abs(x));
}

TEST_F(ScheduleCli, MissingUnusedAndBadSchedulesAreClearErrors) {
  const std::string damper = " --damper " + Path("mr.json");
  const auto missing = RunQcar(std::string("sim") + kRoad + damper);
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_NE(missing.output.find("is scheduled by the voltage (fitted over [0, 2] V): give --schedule voltage="),
            std::string::npos)
      << missing.output;
  const auto unused = RunQcar(std::string("sim") + kRoad + " --schedule voltage=1");
  EXPECT_EQ(unused.exit_code, 1) << unused.output;
  EXPECT_NE(unused.output.find("'voltage=1' is given but nothing uses it"), std::string::npos) << unused.output;
  const auto outside = RunQcar(std::string("sim") + kRoad + damper + " --schedule voltage=2.5");
  EXPECT_EQ(outside.exit_code, 2) << outside.output;
  EXPECT_NE(outside.output.find("mr.json: 'schedule.domain'"), std::string::npos) << outside.output;
  EXPECT_NE(outside.output.find("schedule was fitted over [0, 2] V; the run's value 2.5 V"), std::string::npos)
      << outside.output;
  for (const char* bad : {"voltage=1:mm", "pressure=1", "voltage", "voltage=abc", "voltage=1,voltage=2"}) {
    SCOPED_TRACE(bad);
    const auto r = RunQcar(std::string("sim") + kRoad + damper + " --schedule " + bad);
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("--schedule"), std::string::npos) << r.output;
  }
}

TEST_F(ScheduleCli, AScheduleFromATimeFileActsAtItsTimes) {
  // A constant column is the constant schedule, byte for byte.
  WriteText(dir_ / "flat.csv", "t [s],u [V]\n0,1.5\n0.7,1.5\n2,1.5\n");
  const auto file = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") + " --schedule voltage=" +
                            Path("flat.csv") + ":u --out " + Path("f.csv"));
  ASSERT_EQ(file.exit_code, 0) << file.output;
  const auto constant = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                                " --schedule voltage=1.5 --out " + Path("c.csv"));
  ASSERT_EQ(constant.exit_code, 0) << constant.output;
  EXPECT_EQ(ReadText(dir_ / "f.csv"), ReadText(dir_ / "c.csv"));

  // 0 V until t = 0.5 s, then 2000 mV: the run is the 0 V run until then
  // (the bump is over by 0.1 s; the car still moves) and differs after.
  WriteText(dir_ / "step.csv", "t [s],u [mV]\n0,0\n0.5,0\n0.501,2000\n3,2000\n");
  const auto stepped = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") + " --schedule voltage=" +
                               Path("step.csv") + ":u --out " + Path("s.csv"));
  ASSERT_EQ(stepped.exit_code, 0) << stepped.output;
  const auto zero = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                            " --schedule voltage=0 --out " + Path("z.csv"));
  ASSERT_EQ(zero.exit_code, 0) << zero.output;
  testing::ExpectSameBeforeAndDifferentAfterTheStep(ReadText(dir_ / "s.csv"), ReadText(dir_ / "z.csv"));

  // The file's values must stay in the schedule's domain, and its time increase.
  WriteText(dir_ / "high.csv", "t [s],u [V]\n0,0\n1,2.5\n");
  const auto high = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") + " --schedule voltage=" +
                            Path("high.csv") + ":u");
  EXPECT_EQ(high.exit_code, 2) << high.output;
  EXPECT_NE(high.output.find("the run's values reach [0, 2.5] V"), std::string::npos) << high.output;
  WriteText(dir_ / "back.csv", "t [s],u [V]\n0,0\n1,1\n1,1\n");
  const auto back = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") + " --schedule voltage=" +
                            Path("back.csv") + ":u");
  EXPECT_EQ(back.exit_code, 2) << back.output;
  EXPECT_NE(back.output.find("back.csv:4: 't': the time must increase strictly"), std::string::npos) << back.output;
  const auto wrong_unit = RunQcar(std::string("sim") + kRoad + " --damper " + Path("mr.json") +
                                  " --schedule voltage=" + Path("high.csv") + ":u:mm");
  EXPECT_EQ(wrong_unit.exit_code, 1) << wrong_unit.output;
}

TEST_F(ScheduleCli, CompareNeedsTheScheduleToo) {
  // Never run with its intercepts as if they were the law.
  const auto compare = RunQcar(std::string("compare") + kRoad + " --damper " + Path("mr.json"));
  EXPECT_EQ(compare.exit_code, 1) << compare.output;
  EXPECT_NE(compare.output.find("give --schedule voltage="), std::string::npos) << compare.output;
}

// ------------------------------------------------- scheduled polynomials (v5)
//
// A damper whose polynomial coefficients are affine in the voltage: c(u) =
// {0, 1500, 0, 4000} + u {0, 250, 0, -500} (N, N s/m, ..., N s^3/m^3) over [0, 2] V,
// with or without a plain Coulomb friction. The oracle is the fixed law
// whose coefficients the test computes by hand at the run's voltage (binary
// fractions: exact), written as a version-3 (no effect) or version-2 file.
json PolynomialDamper(const std::vector<double>& coefficients, const json& slopes, bool with_friction) {
  json document = Damper(60.0, 0.03125, nullptr);
  document["degree"] = static_cast<int>(coefficients.size()) - 1;
  document["coefficients"] = coefficients;
  document["coefficients_si"] = coefficients;
  document["scaled_coefficients"] = coefficients;
  document["stats"]["rank"] = static_cast<int>(coefficients.size());
  if (!with_friction) document["effects"] = json::array();
  if (slopes.is_null()) {
    if (!with_friction) {
      document["version"] = 3;
      document.erase("effects");
      document["uncertainty"] = nullptr;
      document["robust"] = nullptr;
    }
    return document;
  }
  document["version"] = 5;
  for (json& effect : document["effects"]) effect["schedule"] = nullptr;
  document["schedule"] = {{"role", "voltage"}, {"name", "Y"}, {"unit", "V"}, {"convention", "as measured"},
                          {"domain", {0.0, 2.0}}};
  document["coefficient_schedule"] = {{"slopes", slopes},
                                      {"slopes_si", slopes},
                                      {"scaled_slopes", slopes},
                                      {"slope_intervals_si", json::array()}};
  for (std::size_t k = 0; k < coefficients.size(); ++k) {
    document["coefficient_schedule"]["slope_intervals_si"].push_back({nullptr, nullptr});
  }
  return document;
}

// The light car's spring and tire with the damper unscaled: a similarity
// scaling is fixed once per law (for a scheduled polynomial from the law at
// the middle of its schedule's domain), so the oracle's own law would get
// other factors.
json UnscaledDamperCar(const std::string& damper) {
  return {{"schema", "qcar.vehicle"}, {"version", 1}, {"name", "scheduled"},
          {"sprung_mass", 300.0},    {"unsprung_mass", 40.0}, {"gravity", 9.80665},
          {"spring", {{"law", "builtin:paper_spring_nonlinear.json"},
                      {"scaling", {{"method", "similarity"}, {"operating_point", 200.0}, {"rate", 18000.0}}}}},
          {"damper", {{"law", damper}}},
          {"tire", {{"law", "builtin:paper_tire_nonlinear.json"},
                    {"scaling", {{"method", "similarity"}, {"operating_point", 2.0}, {"rate", 180000.0}}}}}};
}

class PolynomialScheduleCli : public ScheduleCli {
 protected:
  void SetUp() override {
    ScheduleCli::SetUp();
    const json slopes = {0.0, 250.0, 0.0, -500.0};
    WriteText(dir_ / "poly5.json", PolynomialDamper({0.0, 1500.0, 0.0, 4000.0}, slopes, false).dump(2));
    WriteText(dir_ / "poly5_friction.json", PolynomialDamper({0.0, 1500.0, 0.0, 4000.0}, slopes, true).dump(2));
    WriteText(dir_ / "car.json", UnscaledDamperCar(Path("poly5.json")).dump(2));
    road_ = " --vehicle " + Path("car.json") + " --road bump:height=0.05,length=1,speed=10 --t-end 1.5";
  }
  std::string road_;
};

TEST_F(PolynomialScheduleCli, AtConstantVoltageTheScheduledPolynomialIsTheFixedLawAtThatVoltage) {
  // By hand at 1.5 V: 1500 + 1.5 * 250 = 1875, 4000 - 1.5 * 500 = 3250.
  WriteText(dir_ / "fixed.json", PolynomialDamper({0.0, 1875.0, 0.0, 3250.0}, nullptr, false).dump(2));
  WriteText(dir_ / "fixed_friction.json", PolynomialDamper({0.0, 1875.0, 0.0, 3250.0}, nullptr, true).dump(2));
  const auto run = [&](const std::string& damper, const std::string& schedule, const std::string& out) {
    const auto r = RunQcar("sim" + road_ + " --damper " + Path(damper) + schedule + " --out " + Path(out));
    EXPECT_EQ(r.exit_code, 0) << r.output;
  };
  // With a plain friction beside it both laws run on the effects engine.
  run("poly5_friction.json", " --schedule voltage=1.5", "a.csv");
  run("fixed_friction.json", "", "b.csv");
  EXPECT_EQ(ReadText(dir_ / "a.csv"), ReadText(dir_ / "b.csv"));
  // Without one the fixed law runs on the 4-state engine and the scheduled
  // one on the engine with effect states (its clock): the same bytes too.
  run("poly5.json", " --schedule voltage=1.5", "c.csv");
  run("fixed.json", "", "d.csv");
  EXPECT_EQ(ReadText(dir_ / "c.csv"), ReadText(dir_ / "d.csv"));
  EXPECT_GT(testing::SeriesRows(ReadText(dir_ / "c.csv")).size(), 1000u);
  // The schedule matters: at 0 V (1500, 4000) the run differs.
  run("poly5.json", " --schedule voltage=0", "e.csv");
  EXPECT_NE(ReadText(dir_ / "c.csv"), ReadText(dir_ / "e.csv"));
}

TEST_F(PolynomialScheduleCli, AVoltageStepMovesTheCoefficientsAtItsTime) {
  WriteText(dir_ / "step.csv", "t [s],u [V]\n0,0\n0.5,0\n0.501,2\n3,2\n");
  const auto stepped = RunQcar("sim" + road_ + " --schedule voltage=" + Path("step.csv") + ":u --out " + Path("s.csv"));
  ASSERT_EQ(stepped.exit_code, 0) << stepped.output;
  const auto zero = RunQcar("sim" + road_ + " --schedule voltage=0 --out " + Path("z.csv"));
  ASSERT_EQ(zero.exit_code, 0) << zero.output;
  testing::ExpectSameBeforeAndDifferentAfterTheStep(ReadText(dir_ / "s.csv"), ReadText(dir_ / "z.csv"));
}

TEST_F(PolynomialScheduleCli, WithoutAScheduleTheScheduledPolynomialIsRefusedClearly) {
  const auto sim = RunQcar("sim" + road_);
  EXPECT_EQ(sim.exit_code, 1) << sim.output;
  EXPECT_NE(sim.output.find("is scheduled by the voltage (fitted over [0, 2] V): give --schedule voltage="),
            std::string::npos)
      << sim.output;
  const auto compare = RunQcar(std::string("compare") + kRoad + " --damper " + Path("poly5.json"));
  EXPECT_EQ(compare.exit_code, 1) << compare.output;
  EXPECT_NE(compare.output.find("give --schedule voltage="), std::string::npos) << compare.output;
  // eval has no scheduling input.
  const auto eval = RunQcar("eval " + Path("poly5.json") + " 0.1");
  EXPECT_EQ(eval.exit_code, 2) << eval.output;
  EXPECT_NE(eval.output.find("poly5.json: 'coefficient_schedule'"), std::string::npos) << eval.output;
  // A sweep has no schedule: refused when the spec is read, naming the law's file.
  const auto car = RunQcar("sim" + road_ + " --schedule voltage=1");
  EXPECT_EQ(car.exit_code, 0) << car.output;  // the vehicle itself runs
  WriteText(dir_ / "sweep.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "car.json",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0,
    "axes": [{"parameter": "sprung_mass", "values": [250, 300]}]})");
  const auto sweep = RunQcar("sweep " + Path("sweep.json") + " --out " + Path("sweep.csv"));
  EXPECT_EQ(sweep.exit_code, 2) << sweep.output;
  EXPECT_NE(sweep.output.find("poly5.json: 'coefficient_schedule'"), std::string::npos) << sweep.output;
  EXPECT_NE(sweep.output.find("qcar sweep takes no schedule"), std::string::npos) << sweep.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "sweep.csv"));
}

}  // namespace
}  // namespace qcar::sim
