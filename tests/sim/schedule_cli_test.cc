// `qcar sim --schedule`: a law whose effects are scheduled (a version-4
// component model) run with its scheduling input constant or from a time
// file. The oracle is a plain version-2 law whose parameters the test
// computes by hand from the affine law, p(V) = intercept + slope V; both
// files are written here as JSON text, not by the model writer.

#include <cmath>
#include <fstream>
#include <sstream>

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

// Rows of a --out series, header dropped.
std::vector<std::string> Rows(const std::string& text) {
  std::vector<std::string> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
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
  const std::vector<std::string> s = Rows(ReadText(dir_ / "s.csv")), z = Rows(ReadText(dir_ / "z.csv"));
  ASSERT_EQ(s.size(), z.size());
  std::size_t same_before = 0, differ_after = 0, before = 0, after = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = std::stod(s[i].substr(0, s[i].find(',')));
    if (t < 0.499) {
      ++before;
      same_before += s[i] == z[i];
    } else if (t > 0.6) {
      ++after;
      differ_after += s[i] != z[i];
    }
  }
  EXPECT_GT(before, 100u);
  EXPECT_GT(after, 100u);
  EXPECT_EQ(same_before, before);
  EXPECT_EQ(differ_after, after);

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

}  // namespace
}  // namespace qcar::sim
