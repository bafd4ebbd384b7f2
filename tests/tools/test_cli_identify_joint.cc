// `qcar identify --joint` end to end: a damper record generated here (in
// mm/s and mm, F = 1500 v + 20000 d + 60000 d v + N(0, 5 N), SI truth)
// gives a report whose joint_law is chosen, with parameters, intervals and
// correlation, and a version-6 model (regressors in SI) that `qcar sim`
// runs and `qcar eval` refuses; bad --joint requests fail naming --joint.

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "model/component_model.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

class IdentifyJointCli : public qcar::testing::TempDirTest {
 protected:
  // `friction`: + friction tanh(v / 0.02) N (0: none).
  std::string DamperCsv(bool with_time = true, double friction = 0) {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 5.0);
    std::string csv = with_time ? "time [s],velocity [mm/s],force [N],travel [mm]\n" : "velocity [mm/s],force [N]\n";
    const double w1 = 2 * std::numbers::pi * 0.7, w2 = 2 * std::numbers::pi * 1.9;
    char line[160];
    for (int i = 0; i < 3000; ++i) {
      const double t = 0.002 * i;
      const double d = 0.02 * std::sin(w1 * t) + 0.015 * std::sin(w2 * t + 1);
      const double v = 0.02 * w1 * std::cos(w1 * t) + 0.015 * w2 * std::cos(w2 * t + 1);
      const double f = 1500 * v + 20000 * d + 60000 * d * v + friction * std::tanh(v / 0.02) + noise(rng);
      if (with_time) {
        std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g\n", t, 1000 * v, f, 1000 * d);
      } else {
        std::snprintf(line, sizeof line, "%.9g,%.9g\n", 1000 * v, f);
      }
      csv += line;
    }
    return csv;
  }
};

TEST_F(IdentifyJointCli, ChosenJointLawIsReportedWrittenAsVersion6AndSimulated) {
  const std::string data = Write("dyno.csv", DamperCsv());
  const RunResult run = RunQcar("identify " + data +
                                " --x velocity --y force --t time --aux displacement=travel --component damper "
                                "--effects position_dependence --joint displacement --report " +
                                Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("joint law in velocity x displacement"), std::string::npos) << run.output;
  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json& joint = report["joint_law"];
  ASSERT_TRUE(joint.is_object()) << report.dump();
  EXPECT_TRUE(joint["chosen"].get<bool>()) << joint["reason"];
  // The model file holds the joint law; `final` and `parameters` are still the loop's.
  EXPECT_EQ(report["model_written"], "joint_law");
  EXPECT_EQ(joint["total_degree"], 2);
  ASSERT_EQ(joint["parameters"].size(), 6u);
  ASSERT_EQ(joint["correlation"].size(), 6u);
  for (const auto& p : joint["parameters"]) {
    EXPECT_TRUE(p["stderr"].is_number()) << p.dump();
    EXPECT_LE(p["ci95"][0].get<double>(), p["value"].get<double>());
    EXPECT_GE(p["ci95"][1].get<double>(), p["value"].get<double>());
  }
  for (const char* part : {"fit", "select", "test"}) EXPECT_TRUE(joint[part]["rmse"].is_number()) << part;
  EXPECT_LT(joint["test"]["rmse"].get<double>(), 6.0);  // the 5 N noise; the loop's is far above
  EXPECT_GT(report["test"]["rmse"].get<double>(), 20.0);

  const model::ComponentModel m = model::ReadComponentModel(Path("m.json"));
  ASSERT_TRUE(m.joint.has_value());
  EXPECT_TRUE(m.effects.empty());
  EXPECT_EQ(m.input.unit, "mm/s");
  // Regressors in SI: the stroke reaches 35 mm = 0.035 m at most.
  EXPECT_EQ(m.joint->regressors[1].role, "displacement");
  EXPECT_LT(m.joint->regressors[1].domain[1], 0.036);
  EXPECT_GT(m.joint->regressors[1].domain[1], 0.030);
  // The file's pure part in SI: 1500 N/(m/s) within a few percent.
  EXPECT_NEAR(m.coefficients_si[1], 1500, 60);

  const RunResult sim = RunQcar("sim --vehicle light --damper " + Path("m.json") +
                                " --road sine:amplitude=0.01,frequency=1 --t-end 0.5 --json " + Path("s.json"));
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
  const RunResult eval = RunQcar("eval " + Path("m.json") + " 10");
  EXPECT_NE(eval.exit_code, 0);
  EXPECT_NE(eval.output.find("joint"), std::string::npos) << eval.output;
}

// With a friction as well (40 tanh(v / 0.02) N), neither law holds the
// truth alone: the joint law with the loop's friction is chosen, written as
// version 6 with the effect (the loop's position_dependence left out: the
// joint law's d monomial), and `qcar sim` runs it.
TEST_F(IdentifyJointCli, JointLawWithTheLoopsEffectsIsChosenWrittenAndSimulated) {
  const std::string data = Write("dyno.csv", DamperCsv(true, 40));
  const RunResult run = RunQcar("identify " + data +
                                " --x velocity --y force --t time --aux displacement=travel --component damper "
                                "--effects coulomb_friction,position_dependence --joint displacement --report " +
                                Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("with the loop's effects (coulomb_friction,"), std::string::npos) << run.output;
  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json& with = report["joint_law"]["with_effects"];
  ASSERT_TRUE(with["tried"].get<bool>()) << with.dump();
  EXPECT_TRUE(with["chosen"].get<bool>()) << with["reason"];
  EXPECT_EQ(report["model_written"], "joint_law_with_effects");
  EXPECT_EQ(with["held_by_joint"], nlohmann::json::array({"position_dependence"})) << with.dump();
  EXPECT_LT(with["test"]["rmse"].get<double>(), 6.0);  // the 5 N noise
  EXPECT_LT(with["test"]["rmse"].get<double>(), report["joint_law"]["test"]["rmse"].get<double>());
  // Every parameter of the combined law with a standard error and an
  // interval, in the loop's `parameters` shape, and its correlation matrix.
  const nlohmann::json& parameters = with["parameters"];
  ASSERT_TRUE(parameters.is_array()) << with.dump();
  EXPECT_EQ(parameters.size(), with["parameter_count"].get<std::size_t>());
  EXPECT_EQ(parameters[0]["name"], "c0");
  bool friction = false, cross = false;
  for (const nlohmann::json& p : parameters) {
    EXPECT_TRUE(p["stderr"].is_number()) << p.dump();
    EXPECT_TRUE(p["flags"].is_array()) << p.dump();
    ASSERT_TRUE(p["ci95"][0].is_number() && p["ci95"][1].is_number()) << p.dump();
    EXPECT_LT(p["ci95"][0].get<double>(), p["value"].get<double>()) << p.dump();
    EXPECT_GT(p["ci95"][1].get<double>(), p["value"].get<double>()) << p.dump();
    friction = friction || p["name"] == "coulomb_friction.force";
    cross = cross || p["name"] == "joint v^1 d^1";
  }
  EXPECT_TRUE(friction && cross) << parameters.dump();
  ASSERT_EQ(with["correlation"].size(), parameters.size());
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    EXPECT_DOUBLE_EQ(with["correlation"][i][i].get<double>(), 1.0);
  }
  EXPECT_NE(with["uncertainty"]["method"].get<std::string>().find("Newey-West"), std::string::npos);
  EXPECT_TRUE(with["effects"][0]["parameters"]["force"]["ci95"][0].is_number()) << with["effects"].dump();
  EXPECT_NE(run.output.find("its parameters (SI;"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("coulomb_friction.force"), std::string::npos) << run.output;

  const model::ComponentModel m = model::ReadComponentModel(Path("m.json"));
  ASSERT_TRUE(m.joint.has_value());
  ASSERT_EQ(m.effects.size(), 1u);
  EXPECT_EQ(m.effects[0].type, "coulomb_friction");
  EXPECT_NEAR(m.effects[0].parameters[0], 40, 4);  // N
  // The file's intervals: the effect's, the joint monomials' and the pure part's (file units, like `coefficients`).
  ASSERT_EQ(m.effects[0].intervals.size(), m.effects[0].parameters.size());
  for (std::size_t j = 0; j < m.effects[0].parameters.size(); ++j) {
    EXPECT_LT(m.effects[0].intervals[j][0], m.effects[0].parameters[j]) << j;
    EXPECT_GT(m.effects[0].intervals[j][1], m.effects[0].parameters[j]) << j;
  }
  ASSERT_EQ(m.joint->stderr_scaled.size(), m.joint->scaled_coefficients.size());
  for (std::size_t j = 0; j < m.joint->scaled_coefficients.size(); ++j) {
    EXPECT_TRUE(std::isfinite(m.joint->stderr_scaled[j]) && m.joint->stderr_scaled[j] > 0) << j;
    EXPECT_LT(m.joint->ci95[j][0], m.joint->scaled_coefficients[j]) << j;
    EXPECT_GT(m.joint->ci95[j][1], m.joint->scaled_coefficients[j]) << j;
  }
  ASSERT_EQ(m.stats.ci95.size(), m.coefficients.size());
  for (std::size_t j = 0; j < m.coefficients.size(); ++j) {
    EXPECT_LT(m.stats.ci95[j][0], m.coefficients[j]) << j;
    EXPECT_GT(m.stats.ci95[j][1], m.coefficients[j]) << j;
  }
  // The report's c1 (SI) and the file's (N per mm/s: the CSV's units) are one coefficient.
  std::size_t c1 = 0;
  while (c1 < parameters.size() && parameters[c1]["name"] != "c1") ++c1;
  ASSERT_LT(c1, parameters.size());
  EXPECT_NEAR(m.stats.stderr_raw[1], parameters[c1]["stderr"].get<double>() * m.coefficients[1] / m.coefficients_si[1],
              1e-9 * m.stats.stderr_raw[1]);
  const RunResult sim = RunQcar("sim --vehicle light --damper " + Path("m.json") +
                                " --road sine:amplitude=0.01,frequency=1 --t-end 0.5 --json " + Path("s.json"));
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
}

TEST_F(IdentifyJointCli, BadJointRequestsFailNamingTheOption) {
  const std::string data = Write("dyno.csv", DamperCsv());
  const RunResult unknown = RunQcar("identify " + data +
                                    " --x velocity --y force --t time --aux displacement=travel --component damper "
                                    "--joint jerk --report " + Path("r.json"));
  EXPECT_EQ(unknown.exit_code, 1);  // a usage error
  EXPECT_NE(unknown.output.find("--joint"), std::string::npos) << unknown.output;
  EXPECT_NE(unknown.output.find("jerk"), std::string::npos) << unknown.output;
  const RunResult input = RunQcar("identify " + data +
                                  " --x velocity --y force --t time --aux displacement=travel --component damper "
                                  "--joint velocity --report " + Path("r.json"));
  EXPECT_EQ(input.exit_code, 2);  // what the record holds
  EXPECT_NE(input.output.find("model input itself"), std::string::npos) << input.output;
  const std::string untimed = Write("untimed.csv", DamperCsv(false));
  const RunResult none = RunQcar("identify " + untimed +
                                 " --x velocity --y force --component damper --joint displacement --report " +
                                 Path("r.json"));
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.output.find("--joint"), std::string::npos) << none.output;
  EXPECT_NE(none.output.find("no displacement"), std::string::npos) << none.output;
}

}  // namespace
}  // namespace qcar
