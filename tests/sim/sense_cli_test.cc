// `qcar sim --sense ROLE=compression|extension`: the sense of a law file
// whose input.convention names none ("as measured", e.g. qcar identify on a
// record without --component). The oracle is the same law in a file that
// names the sense itself: the declared run must equal it byte for byte. The
// law is asymmetric (a quadratic term), so the two senses differ, and it
// carries an acceleration term after which a lag follows (the Dyke law's
// structure), so `qcar sim` runs that path from a file. Files are written
// here as JSON text, not by the model writer.

#include <filesystem>
#include <string>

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

json Effect(const std::string& type, const std::string& name, double value, const std::string& unit,
            const std::string& stage, int states) {
  return {{"type", type},
          {"stage", stage},
          {"state_size", states},
          {"parameters", {{name, value}}},
          {"units", {{name, unit}}},
          {"intervals", {{name, {nullptr, nullptr}}}},
          {"settings", json::object()},
          {"settings_units", json::object()}};
}

// A version-2 damper model F = 1500 v + 300 v^2 (SI) + 3 kg dv/dt, lagged
// by 2 ms, its input counted in the sense `convention` names.
json Damper(const std::string& convention) {
  json stats = {{"n", 100},        {"dof", 96},        {"sse", nullptr},  {"sst", nullptr}, {"r2", nullptr},
                {"adj_r2", nullptr}, {"rmse", nullptr}, {"error_pct", nullptr}, {"aic", nullptr},
                {"bic", nullptr},  {"cond", nullptr},  {"rank", 3},       {"cv_rmse", nullptr},
                {"stderr", json::array()}, {"ci95", json::array()}};
  return {{"schema", "qcar.component_model"},
          {"version", 2},
          {"component", "generic"},
          {"input", {{"name", "V"}, {"unit", "m/s"}, {"convention", convention}}},
          {"output", {{"name", "F"}, {"unit", "N"}, {"convention", "as measured"}}},
          {"degree", 2},
          {"coefficients", {0.0, 1500.0, 300.0}},
          {"coefficients_si", {0.0, 1500.0, 300.0}},
          {"scaling", {{"center", 0.0}, {"scale", 1.0}}},
          {"scaled_coefficients", {0.0, 1500.0, 300.0}},
          {"domain", {-1.0, 1.0}},
          {"domain_si", {-1.0, 1.0}},
          {"stats", stats},
          {"degrees", json::array()},
          {"selection", "by hand"},
          {"warnings", json::array()},
          {"provenance", {{"file", ""}, {"sha256", ""}, {"columns", json::object()},
                          {"options", json::object()}, {"version", "test"}}},
          {"units", json::object()},
          {"effects", json::array({Effect("rate_dependence", "coefficient", 3.0, "kg", "additive", 0),
                                   Effect("lag", "time_constant", 0.002, "s", "filter", 1)})}};
}

class SenseCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    WriteText(dir_ / "measured.json", Damper("as measured").dump(2));
    WriteText(dir_ / "extension.json", Damper("extension positive").dump(2));
    WriteText(dir_ / "compression.json", Damper("compression positive").dump(2));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  // qcar sim on the damper file `file` with `extra` options, series to `out`.
  testing::CommandResult Sim(const std::string& file, const std::string& extra, const std::string& out) const {
    return RunQcar("sim --vehicle light --road bump:height=0.05,length=1,speed=10 --t-end 1 --dt 2e-4 --damper " +
                   Path(file) + extra + " --out " + Path(out + ".csv") + " --json " + Path(out + ".json"));
  }
  json Json(const std::string& out) const { return json::parse(ReadText(dir_ / (out + ".json"))); }

  std::filesystem::path dir_;
};

TEST_F(SenseCli, ADeclaredSenseRunsTheFileAsIfItNamedThatSense) {
  for (const std::string sense : {"extension", "compression"}) {
    SCOPED_TRACE(sense);
    const auto declared = Sim("measured.json", " --sense damper=" + sense, "declared-" + sense);
    ASSERT_EQ(declared.exit_code, 0) << declared.output;
    EXPECT_NE(declared.output.find("its file names no sense; run as " + sense + " positive, as declared (--sense damper=" +
                                   sense + ")"),
              std::string::npos)
        << declared.output;
    const auto named = Sim(sense + ".json", "", "named-" + sense);
    ASSERT_EQ(named.exit_code, 0) << named.output;
    EXPECT_EQ(named.output.find("as declared"), std::string::npos) << named.output;
    EXPECT_EQ(ReadText(dir_ / ("declared-" + sense + ".csv")), ReadText(dir_ / ("named-" + sense + ".csv")));
    const json d = Json("declared-" + sense)["components"]["damper"], n = Json("named-" + sense)["components"]["damper"];
    EXPECT_EQ(d["rig_sense"], sense);
    EXPECT_EQ(d["rig_sense_from"], "declared");
    EXPECT_EQ(n["rig_sense"], sense);
    EXPECT_EQ(n["rig_sense_from"], "file");
    EXPECT_EQ(d["effects"], json::array({"rate_dependence", "lag"}));
  }
  // The senses differ for this law (its quadratic term), so the declaration matters.
  EXPECT_NE(ReadText(dir_ / "declared-extension.csv"), ReadText(dir_ / "declared-compression.csv"));
  // A file that names the sense it is declared in runs as without the declaration.
  const auto agreeing = Sim("extension.json", " --sense damper=extension", "agreeing");
  ASSERT_EQ(agreeing.exit_code, 0) << agreeing.output;
  EXPECT_EQ(ReadText(dir_ / "agreeing.csv"), ReadText(dir_ / "named-extension.csv"));
  EXPECT_EQ(Json("agreeing")["components"]["damper"]["rig_sense_from"], "file");
}

TEST_F(SenseCli, WithoutADeclarationTheErrorSaysHowToDeclareIt) {
  const auto r = Sim("measured.json", "", "none");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("measured.json: 'input.convention': 'as measured' does not name one sense"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("--sense damper=compression or --sense damper=extension"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "none.json"));
}

TEST_F(SenseCli, BadOrContradictingDeclarationsAreRefused) {
  for (const char* bad : {"damper=up", "wheel=compression", "damper", "damper=extension,damper=extension"}) {
    SCOPED_TRACE(bad);
    const auto r = Sim("measured.json", std::string(" --sense ") + bad, "bad");
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("--sense"), std::string::npos) << r.output;
  }
  // The file names extension; the declaration says compression.
  const auto contradicting = Sim("extension.json", " --sense damper=compression", "contradicting");
  EXPECT_EQ(contradicting.exit_code, 2) << contradicting.output;
  EXPECT_NE(contradicting.output.find("extension.json: 'input.convention': counts extension positive, and law_sense "
                                      "(qcar sim --sense damper=...) declares compression"),
            std::string::npos)
      << contradicting.output;
  // A tire must count compression positive, declared or not.
  const auto tire = RunQcar("sim --vehicle light --road bump:height=0.05,length=1,speed=10 --t-end 1 --sense "
                            "tire=extension");
  EXPECT_EQ(tire.exit_code, 2) << tire.output;
}

TEST_F(SenseCli, QcarSweepRefusesTheAccelerationTerm) {
  const json vehicle = {{"schema", "qcar.vehicle"},
                        {"version", 1},
                        {"name", "v"},
                        {"sprung_mass", 300},
                        {"unsprung_mass", 40},
                        {"gravity", 9.80665},
                        {"spring", {{"law", {{"coefficients_si", {0.0, 18000.0}}}}}},
                        {"damper", {{"law", "extension.json"}}},
                        {"tire", {{"law", {{"coefficients_si", {0.0, 180000.0}}}}}}};
  WriteText(dir_ / "car.json", vehicle.dump(2));
  const json spec = {{"schema", "qcar.sweep"},
                     {"version", 1},
                     {"vehicle", "car.json"},
                     {"road", "sine:amplitude=0.01,frequency=2"},
                     {"t_end", 1},
                     {"axes", json::array({{{"parameter", "sprung_mass"}, {"values", {300, 320}}}})}};
  WriteText(dir_ / "sweep.json", spec.dump(2));
  const auto r = RunQcar("sweep " + Path("sweep.json") + " --out " + Path("sweep.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'effects[0].type': rate_dependence on the damper's velocity is an inertance"),
            std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace qcar::sim
