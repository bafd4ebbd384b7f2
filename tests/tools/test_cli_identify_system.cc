// End-to-end tests of `qcar identify-system` and `qcar predict` on a record
// from the in-repo generator (fit/synthetic_system.h): the report's fields
// (qcar.system_report v1), the model file, predict reproducing the fit's own
// simulation on the training input, and the error paths (exit codes 1 and 2,
// messages naming the file and the option or field).

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fit/synthetic_system.h"
#include "model/system_model.h"
#include "model/table.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using nlohmann::json;

class IdentifySystemCli : public qcar::testing::TempDirTest {
 protected:
  // A Duffing oscillator's record with its output in millimetres and a
  // Silverbox-like header: quoted names, units in brackets, a time column.
  void SetUp() override {
    TempDirTest::SetUp();
    fit::SyntheticOscillatorSpec spec;
    spec.mass = 2;
    spec.k1 = 5e4;
    spec.k3 = 1e9;
    spec.c1 = 12;
    spec.sample_rate = 750;
    spec.samples = 5000;
    spec.f_low = 3;
    spec.f_high = 120;
    spec.input_rms = 30;
    spec.noise_sigma = 2e-6;
    spec.seed = 21;
    const fit::SyntheticSystemRecord r = fit::GenerateOscillatorRecord(spec);
    std::ostringstream csv;
    csv.precision(12);
    csv << "time [s],force [N],displacement [mm]\n";
    for (std::size_t i = 0; i < r.y.size(); ++i) csv << r.t[i] << "," << r.u[i] << "," << r.y[i] * 1e3 << "\n";
    record_ = Write("rig.csv", csv.str());
    noise_mm_ = spec.noise_sigma * 1e3;
  }

  std::string Identify(const std::string& extra = "") {
    return "identify-system " + record_ + " --structure oscillator --input force --output displacement --t time " +
           "--rows 0:4000 --test-rows held=4000:5000 " + extra;
  }

  std::string record_;
  double noise_mm_ = 0;
};

std::vector<double> ReadColumn(const std::string& path, const std::string& name) {
  const model::Table table = model::ReadTable(path);
  return model::SelectColumn(table, name, std::nullopt, std::nullopt).values;
}

TEST_F(IdentifySystemCli, ReportModelAndPredictAgree) {
  const auto run = RunQcar(Identify("--report " + Path("r.json") + " --model-out " + Path("m.json") +
                                    " --residual-out " + Path("sim.csv")));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("r.json"));
  const json report = json::parse(in);
  EXPECT_EQ(report["schema"], "qcar.system_report");
  EXPECT_EQ(report["version"], 1);
  EXPECT_EQ(report["structure"], "oscillator");
  ASSERT_TRUE(report["parameters"].is_array());
  for (const json& p : report["parameters"]) {
    for (const char* key : {"name", "value", "unit", "stderr"}) EXPECT_TRUE(p.contains(key)) << p.dump();
  }
  EXPECT_TRUE(report["baseline"]["rmse"].is_number());
  EXPECT_TRUE(report["final"]["rmse"].is_number());
  EXPECT_TRUE(report["effects_added"].is_array());
  ASSERT_EQ(report["tests"].size(), 1u);
  const json& test = report["tests"][0];
  EXPECT_EQ(test["name"], "held");
  EXPECT_EQ(test["rows"], json::array({4000, 5000}));
  for (const char* key : {"rmse", "nrmse", "fit_pct"}) EXPECT_TRUE(test[key].is_number()) << key;
  EXPECT_TRUE(report["residual"]["white"].is_boolean());
  EXPECT_TRUE(report["residual"].contains("dominant_frequency_hz"));
  // Errors are in the output column's unit (mm): the test RMSE is the noise.
  EXPECT_LT(test["rmse"].get<double>(), 1.3 * noise_mm_);
  EXPECT_GT(test["rmse"].get<double>(), 0.7 * noise_mm_);
  // The cubic spring was found: spring_3 is in the parameters.
  bool cubic = false;
  for (const json& p : report["parameters"]) cubic = cubic || p["name"] == "spring_3";
  EXPECT_TRUE(cubic) << report["parameters"].dump();

  // The model file reads back and states its units.
  const model::SystemModel m = model::ReadSystemModel(Path("m.json"));
  EXPECT_EQ(m.output.unit, "mm");
  EXPECT_EQ(m.output.si_unit, "m");
  EXPECT_EQ(m.oscillator.equation_unit, "N");

  // predict on the training input from the fitted initial state (kept in
  // the model file) reproduces the fit's own simulation, sample for sample.
  // (From rest it does not: this lightly damped Duffing oscillator carries
  // a difference of 1e-3 of the noise in the initial state for seconds.)
  const auto predicted = RunQcar("predict " + Path("m.json") + " " + record_ +
                                 " --input force --t time --rows 0:4000 --initial-state fitted --out " + Path("y.csv"));
  ASSERT_EQ(predicted.exit_code, 0) << predicted.output;
  const std::vector<double> fit = ReadColumn(Path("sim.csv"), "simulated");
  const std::vector<double> again = ReadColumn(Path("y.csv"), "displacement");
  ASSERT_EQ(fit.size(), 4000u);
  ASSERT_EQ(again.size(), 4000u);
  double worst = 0;
  for (std::size_t i = 0; i < fit.size(); ++i) worst = std::max(worst, std::abs(fit[i] - again[i]));
  EXPECT_LT(worst, 1e-3 * noise_mm_);
  // fitted needs the first row of a training range.
  const auto elsewhere = RunQcar("predict " + Path("m.json") + " " + record_ +
                                 " --input force --t time --rows 10:4000 --initial-state fitted");
  EXPECT_EQ(elsewhere.exit_code, 1) << elsewhere.output;
  EXPECT_NE(elsewhere.output.find("fitted needs --rows"), std::string::npos) << elsewhere.output;

  // predict with the measured output scores itself like the report's test.
  const auto scored = RunQcar("predict " + Path("m.json") + " " + record_ +
                              " --input force --output displacement --t time --rows 4000:5000 --report " + Path("p.json"));
  ASSERT_EQ(scored.exit_code, 0) << scored.output;
  std::ifstream pin(Path("p.json"));
  const json p = json::parse(pin);
  EXPECT_NEAR(p["rmse"].get<double>(), test["rmse"].get<double>(), 1e-4 * test["rmse"].get<double>());
}

TEST_F(IdentifySystemCli, BadInputGivesExitCodesAndMessages) {
  struct Case {
    std::string arguments;
    int exit_code;
    std::string message;
  };
  const std::string base = "identify-system " + record_ + " --input force --output displacement";
  const std::vector<Case> cases = {
      {base + " --t time --fs 750", 1, "exactly one of --t and --fs"},
      {base + " --t time --rows 10:5", 2, "B <= A"},
      {base + " --t time --rows 0:6000", 2, "5000 data rows"},
      {base + " --t time --rows 0:4000 --test-rows a=3000:4500", 2, "overlap"},
      {base + " --t time --effects warp_drive", 1, "unknown effect type 'warp_drive'"},
      {base + " --t time --effects drift", 1, "does not take effect 'drift'"},
      {"identify-system " + record_ + " --input nope --output displacement --t time", 2, "nope"},
      {base + " --t time --test-rows 1:2:3", 2, "--test-rows"},
      {base + " --t time --test-initial nosuch=rest", 1, "--test-initial"},
      {"identify-system " + record_ + " --input force:furlong --output displacement --t time", 2, "unknown unit"},
  };
  for (const Case& c : cases) {
    const auto run = RunQcar(c.arguments);
    EXPECT_EQ(run.exit_code, c.exit_code) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
  // Non-uniform time names the line.
  const std::string uneven = Write("uneven.csv", "t,u,y\n0,1,0\n0.1,1,0\n0.2,1,0\n0.35,1,0\n0.4,1,0\n");
  const auto run = RunQcar("identify-system " + uneven + " --input u --output y --t t");
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find(uneven + ":5"), std::string::npos) << run.output;
}

TEST_F(IdentifySystemCli, PredictRejectsBadModelsAndInputs) {
  // A model file with an unknown field names it.
  const std::string bad = Write("bad.json", R"({"schema": "qcar.system_model", "version": 1, "structure": "oscillator", "extra": 1})");
  auto run = RunQcar("predict " + bad + " " + record_ + " --input force --t time");
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("'extra'"), std::string::npos) << run.output;
  const std::string version = Write("v.json", R"({"schema": "qcar.system_model", "version": 7})");
  run = RunQcar("predict " + version + " " + record_ + " --input force --t time");
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("version 7"), std::string::npos) << run.output;
  const std::string other = Write("c.json", R"({"schema": "qcar.component_model", "version": 1})");
  run = RunQcar("predict " + other + " " + record_ + " --input force --t time");
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("not a system model"), std::string::npos) << run.output;
  // estimate needs the measured output.
  ASSERT_EQ(RunQcar(Identify("--model-out " + Path("m.json") + " --quiet")).exit_code, 0);
  run = RunQcar("predict " + Path("m.json") + " " + record_ + " --input force --t time --initial-state estimate");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  // An input in another dimension than the model's.
  run = RunQcar("predict " + Path("m.json") + " " + record_ + " --input displacement --t time");
  EXPECT_EQ(run.exit_code, 2) << run.output;
}

// A record written the European way (';' between cells, decimal commas)
// reads with --delimiter/--decimal-comma into the same numbers: the
// identified model and its scores are those of the plain CSV, and predict
// reads the same dialect.
TEST_F(IdentifySystemCli, ReadsTheSameRecordInAnotherCsvDialect) {
  std::ifstream in(record_);
  std::stringstream plain;
  plain << in.rdbuf();
  std::string european = plain.str();
  for (char& ch : european) ch = ch == ',' ? ';' : ch == '.' ? ',' : ch;
  const std::string semicolons = Write("rig_eu.csv", european);

  ASSERT_EQ(RunQcar(Identify("--quiet --report " + Path("plain.json"))).exit_code, 0);
  const std::string eu = "identify-system " + semicolons +
                         " --structure oscillator --input force --output displacement --t time --rows 0:4000 "
                         "--test-rows held=4000:5000 --delimiter ';' --decimal-comma --quiet";
  const auto run = RunQcar(eu + " --report " + Path("eu.json") + " --model-out " + Path("eu_model.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream a(Path("plain.json")), b(Path("eu.json"));
  const json plain_report = json::parse(a), eu_report = json::parse(b);
  EXPECT_EQ(plain_report["parameters"], eu_report["parameters"]);
  EXPECT_EQ(plain_report["tests"], eu_report["tests"]);

  const auto predicted = RunQcar("predict " + Path("eu_model.json") + " " + semicolons +
                                 " --input force --output displacement --t time --rows 4000:5000 --delimiter ';' "
                                 "--decimal-comma --report " + Path("p.json"));
  ASSERT_EQ(predicted.exit_code, 0) << predicted.output;
  std::ifstream pin(Path("p.json"));
  const json p = json::parse(pin);
  EXPECT_NEAR(p["rmse"].get<double>(), eu_report["tests"][0]["rmse"].get<double>(),
              1e-4 * eu_report["tests"][0]["rmse"].get<double>());
  // Without the flag the decimal commas are not numbers: a clear error, not a guess.
  const auto wrong = RunQcar("identify-system " + semicolons + " --input force --output displacement --t time --quiet");
  EXPECT_NE(wrong.exit_code, 0) << wrong.output;
  EXPECT_NE(wrong.output.find("rig_eu.csv"), std::string::npos) << wrong.output;
}

}  // namespace
}  // namespace qcar
