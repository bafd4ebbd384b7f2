// `qcar identify --model-out` carries the report's uncertainty of the
// polynomial: stats.stderr / stats.ci95 are the report's c0..cd standard
// errors and 95 % intervals in the file's units (a coefficient of v^j in
// kN/(mm/s)^j is the SI one times 0.001^j / 1000), for the loop's plain law
// (version 2) and for a polynomial scheduled on a voltage (version 5: the
// intercepts' intervals); the strict reader reads them back bit for bit;
// `qcar eval --interval` refuses the file, saying what it carries; the
// report's `model_written` names the loop's law. Records generated here
// with a known truth (DamperCsv).

#include <array>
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

// The velocity column is in mm/s, the force in N or kN: a coefficient of
// v^j in the file is the SI one times (1e-3)^j / (1 or 1000).
double ToFile(int j, double output_to_si = 1) { return std::pow(1e-3, j) / output_to_si; }

void ExpectRelativelyEqual(double file, double si_times_factor, const std::string& what) {
  EXPECT_NEAR(file, si_times_factor, 1e-12 * std::abs(si_times_factor)) << what;
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

class IdentifyModelIntervalsCli : public qcar::testing::TempDirTest {
 protected:
  // A damper record in mm/s and N (kN with `kilonewton`), 200 Hz for 20 s: v = 0.1 sin(2 pi t) +
  // 0.05 sin(2 pi 2.7 t + 0.3) m/s, a voltage u stepping through 1, 1.5,
  // ..., 3 V every 0.8 s (the volts column), force (1500 + damping_per_volt
  // u) v + friction tanh(v / 0.02) + N(0, 5 N), SI truth.
  static std::string DamperCsv(double damping_per_volt, double friction, bool kilonewton = false) {
    std::mt19937 rng(4321);
    std::normal_distribution<double> noise(0.0, 5.0);
    std::string csv = std::string("time [s],velocity [mm/s],force [") + (kilonewton ? "kN" : "N") + "],volts [V]\n";
    char line[200];
    for (int i = 0; i < 4000; ++i) {
      const double t = i / 200.0;
      const double v =
          0.1 * std::sin(2 * std::numbers::pi * t) + 0.05 * std::sin(2 * std::numbers::pi * 2.7 * t + 0.3);
      const double u = 1 + 0.5 * static_cast<int>(std::fmod(t / 0.8, 5.0));
      const double force = (1500 + damping_per_volt * u) * v + friction * std::tanh(v / 0.02) + noise(rng);
      std::snprintf(line, sizeof line, "%.4f,%.8f,%.9f,%.2f\n", t, 1000 * v, kilonewton ? force / 1000 : force, u);
      csv += line;
    }
    return csv;
  }

  // The strict reader reads the file's stats back exactly, and what it read
  // writes the same stats again.
  void ExpectStrictRoundTrip(const nlohmann::json& file, const std::string& path) {
    const model::ComponentModel m = model::ReadComponentModel(path);
    ASSERT_EQ(m.stats.stderr_raw.size(), file["stats"]["stderr"].size());
    ASSERT_EQ(m.stats.ci95.size(), file["stats"]["ci95"].size());
    for (std::size_t j = 0; j < m.stats.ci95.size(); ++j) {
      EXPECT_EQ(m.stats.stderr_raw[j], file["stats"]["stderr"][j].get<double>()) << j;
      EXPECT_EQ(m.stats.ci95[j][0], file["stats"]["ci95"][j][0].get<double>()) << j;
      EXPECT_EQ(m.stats.ci95[j][1], file["stats"]["ci95"][j][1].get<double>()) << j;
    }
    const nlohmann::json again = nlohmann::json::parse(model::ComponentModelText(m, path));
    EXPECT_EQ(again["stats"], file["stats"]);
  }
};

TEST_F(IdentifyModelIntervalsCli, TheLoopsLawCarriesTheReportsCoefficientIntervalsInFileUnits) {
  // The force in kN, so both units' conversions count; the volts column not used.
  const std::string data = Write("damper.csv", DamperCsv(0, 60, true));
  const double kN = 1000;
  const RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --component damper --report " +
                                Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json report = ReadJson(Path("r.json"));
  const nlohmann::json file = ReadJson(Path("m.json"));
  EXPECT_EQ(report["schema"], "qcar.identify_report");
  EXPECT_EQ(report["version"], 2);
  EXPECT_EQ(report["model_written"], "loop");
  EXPECT_EQ(file["version"], 2) << file.dump();
  ASSERT_EQ(file["effects"].size(), 1u) << file["effects"].dump();

  const int degree = file["degree"].get<int>();
  EXPECT_EQ(degree, report["final"]["degree"].get<int>());
  const nlohmann::json& stats = file["stats"];
  ASSERT_EQ(stats["stderr"].size(), static_cast<std::size_t>(degree + 1)) << stats.dump();
  ASSERT_EQ(stats["ci95"].size(), static_cast<std::size_t>(degree + 1)) << stats.dump();
  for (int j = 0; j <= degree; ++j) {
    const nlohmann::json& c = report["parameters"][j];
    ASSERT_EQ(c["name"], "c" + std::to_string(j));
    const std::string what = "c" + std::to_string(j);
    // The conversion is the one `coefficients` has.
    ExpectRelativelyEqual(file["coefficients"][j].get<double>(), c["value"].get<double>() * ToFile(j, kN), what);
    ExpectRelativelyEqual(stats["stderr"][j].get<double>(), c["stderr"].get<double>() * ToFile(j, kN), what);
    ExpectRelativelyEqual(stats["ci95"][j][0].get<double>(), c["ci95"][0].get<double>() * ToFile(j, kN), what);
    ExpectRelativelyEqual(stats["ci95"][j][1].get<double>(), c["ci95"][1].get<double>() * ToFile(j, kN), what);
    EXPECT_GT(stats["stderr"][j].get<double>(), 0) << what;
    EXPECT_LT(stats["ci95"][j][0].get<double>(), file["coefficients"][j].get<double>()) << what;
    EXPECT_GT(stats["ci95"][j][1].get<double>(), file["coefficients"][j].get<double>()) << what;
  }
  // The effect's intervals are the report's (SI in both).
  const nlohmann::json& force = file["effects"][0]["intervals"]["force"];
  const nlohmann::json& reported = report["parameters"][degree + 1];
  ASSERT_EQ(reported["name"], "coulomb_friction.force");
  EXPECT_EQ(force, reported["ci95"]);
  ExpectStrictRoundTrip(file, Path("m.json"));

  // eval --interval: no covariance in the file, so no band; it says so and
  // what the file has instead.
  const RunResult eval = RunQcar("eval " + Path("m.json") + " 100 --interval confidence");
  EXPECT_EQ(eval.exit_code, 2) << eval.output;
  EXPECT_NE(eval.output.find("no coefficient covariance"), std::string::npos) << eval.output;
  EXPECT_NE(eval.output.find("stats.stderr and stats.ci95 are each coefficient's own"), std::string::npos)
      << eval.output;
}

// The damping scheduled on the voltage, 1500 + 600 u N/(m/s), on a range
// that does not start at 0 (so the file's intercepts at u = 0 are not the
// coefficients at either end), no friction.
TEST_F(IdentifyModelIntervalsCli, AScheduledPolynomialCarriesItsInterceptsIntervals) {
  const std::string data = Write("mr.csv", DamperCsv(600, 0));
  const RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --component damper "
                                "--aux voltage=volts:V --effects coulomb_friction --max-degree 3 --report " +
                                Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json report = ReadJson(Path("r.json"));
  const nlohmann::json file = ReadJson(Path("m.json"));
  EXPECT_EQ(report["model_written"], "loop");
  const nlohmann::json& schedule = report["polynomial_schedule"];
  ASSERT_TRUE(schedule.is_object()) << report["steps"].dump();
  EXPECT_EQ(file["version"], 5) << file.dump();
  const int degree = file["degree"].get<int>();
  const nlohmann::json& stats = file["stats"];
  ASSERT_EQ(stats["stderr"].size(), static_cast<std::size_t>(degree + 1)) << stats.dump();
  ASSERT_EQ(stats["ci95"].size(), static_cast<std::size_t>(degree + 1)) << stats.dump();
  for (int j = 0; j <= degree; ++j) {
    const std::string what = "c" + std::to_string(j);
    const nlohmann::json& c = schedule["coefficients"][j];
    ASSERT_EQ(c["name"], what);
    const nlohmann::json& intercept = c["intercept"];
    ExpectRelativelyEqual(file["coefficients"][j].get<double>(), intercept["value"].get<double>() * ToFile(j), what);
    ExpectRelativelyEqual(stats["ci95"][j][0].get<double>(), intercept["ci95"][0].get<double>() * ToFile(j), what);
    ExpectRelativelyEqual(stats["ci95"][j][1].get<double>(), intercept["ci95"][1].get<double>() * ToFile(j), what);
    EXPECT_LT(stats["ci95"][j][0].get<double>(), file["coefficients"][j].get<double>()) << what;
    EXPECT_GT(stats["ci95"][j][1].get<double>(), file["coefficients"][j].get<double>()) << what;
    // The standard error: the interval's half-width over the quantile the
    // report's intervals use (c_j at the low end: half-width / stderr).
    const nlohmann::json& low = report["parameters"][j];
    ASSERT_EQ(low["name"].get<std::string>().rfind(what + "@voltage=", 0), 0u) << low.dump();
    const double t = (low["ci95"][1].get<double>() - low["value"].get<double>()) / low["stderr"].get<double>();
    EXPECT_GT(t, 1.9);
    EXPECT_LT(t, 2.0);
    ExpectRelativelyEqual(stats["stderr"][j].get<double>() * t,
                          0.5 * (stats["ci95"][j][1].get<double>() - stats["ci95"][j][0].get<double>()), what);
    // The slopes' intervals, SI (coefficient_schedule.slope_intervals_si).
    EXPECT_EQ(file["coefficient_schedule"]["slope_intervals_si"][j], c["slope"]["ci95"]) << what;
  }
  // The truth's damping at u = 0: 1500 N/(m/s) = 1.5 N/(mm/s), inside the
  // file's interval (widened to 99.9 % for one seed, as
  // tests/fit/identify_test_util.h does).
  const double centre = 0.5 * (stats["ci95"][1][0].get<double>() + stats["ci95"][1][1].get<double>());
  const double half = 0.5 * (stats["ci95"][1][1].get<double>() - stats["ci95"][1][0].get<double>()) * 3.2905 / 1.96;
  EXPECT_NEAR(1.5, centre, half) << stats.dump();
  ExpectStrictRoundTrip(file, Path("m.json"));
}

}  // namespace
}  // namespace qcar
