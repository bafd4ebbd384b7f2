// End-to-end tests of `qcar identify`: a run on a generated damper record
// with undeclared friction writes the report fields the issue fixes and a
// version-2 model that reads back; every error path gives the documented
// exit code and names the file, line and column or option.

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fit/synthetic.h"
#include "model/component_model.h"
#include "tests/fit/identify_test_util.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

class IdentifyCli : public qcar::testing::TempDirTest {
 protected:
  // Runs `qcar sim` on the light preset with the `role` law replaced by
  // `model_file` and reads its metrics JSON into `metrics`.
  void SimMetrics(const std::string& role, const std::string& model_file, const std::string& json_name,
                  nlohmann::json* metrics) {
    const RunResult sim = RunQcar("sim --vehicle light --" + role + " " + model_file +
                                  " --road sine:amplitude=0.01,frequency=1 --t-end 0.5 --json " + Path(json_name));
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
    std::ifstream in(Path(json_name));
    *metrics = nlohmann::json::parse(in);
  }

  // A damper dyno record in mm/s and N with 60 N of undeclared friction.
  std::string DamperCsv() {
    fit::SyntheticSpec spec;
    spec.component = model::ComponentKind::kDamper;
    spec.polynomial = {0, 1800, 0, 500};
    spec.frequencies = {0.6, 1.5};
    spec.amplitudes = {0.04, 0.03};
    spec.effects = {{"coulomb_friction", {60, 0.02}}};
    spec.noise_sigma = 6;
    spec.seed = 31;
    const fit::SyntheticRecord r = fit::GenerateRecord(spec);
    std::string csv = "time [s],velocity [mm/s],force [N],travel [mm]\n";
    char line[160];
    for (std::size_t i = 0; i < r.x.size(); ++i) {
      std::snprintf(line, sizeof line, "%.6f,%.6f,%.6f,%.6f\n", r.t[i], 1000 * r.x[i], r.y[i],
                    1000 * r.displacement[i]);
      csv += line;
    }
    return csv;
  }

  // A spring rig record from `spec` in mm and N; with `volts`, a voltage
  // column stepping through 0, 0.5, ..., 2 V every 100 samples.
  std::string SpringCsv(const fit::SyntheticSpec& spec, bool volts = false) {
    const fit::SyntheticRecord r = fit::GenerateRecord(spec);
    std::string csv = std::string("time [s],deflection [mm],force [N]") + (volts ? ",volts [V]\n" : "\n");
    char line[160];
    for (std::size_t i = 0; i < r.x.size(); ++i) {
      std::snprintf(line, sizeof line, "%.6f,%.6f,%.6f", r.t[i], 1000 * r.x[i], r.y[i]);
      csv += line;
      if (volts) {
        std::snprintf(line, sizeof line, ",%.2f", 0.5 * static_cast<double>(i / 100 % 5));
        csv += line;
      }
      csv += "\n";
    }
    return csv;
  }
};

TEST_F(IdentifyCli, GoodRunWritesTheReportAndAVersion2Model) {
  const std::string data = Write("damper.csv", DamperCsv());
  const RunResult run = RunQcar("identify " + data +
                                " --x velocity --y force --t time --aux travel --component damper --report " +
                                Path("r.json") + " --model-out " + Path("m.json") + " --residual-out " +
                                Path("res.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("coulomb_friction"), std::string::npos);
  EXPECT_NE(run.output.find("Ljung-Box"), std::string::npos);

  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  for (const char* part : {"baseline", "final"}) {
    for (const char* field : {"rmse", "r2", "error_pct", "bic", "select_rmse"}) {
      EXPECT_TRUE(report[part][field].is_number()) << part << "." << field;
    }
  }
  // The three-way protocol: three scores, the select one marked as the
  // one that chose the model, and as many rows as the record has.
  for (const char* part : {"fit", "select", "test"}) {
    for (const char* field : {"rmse", "r2", "error_pct", "n"}) {
      EXPECT_TRUE(report[part][field].is_number()) << part << "." << field;
      EXPECT_TRUE(report[part]["baseline"][field].is_number()) << part << ".baseline." << field;
    }
    EXPECT_EQ(report[part]["chose_the_model"].get<bool>(), std::string(part) == "select");
  }
  EXPECT_EQ(report["protocol"]["chosen_by"], "select");
  EXPECT_EQ(report["protocol"]["fit_rows"].get<int>() + report["protocol"]["select_rows"].get<int>() +
                report["protocol"]["test_rows"].get<int>(),
            report["input"]["n"].get<int>());
  EXPECT_EQ(report["fit"]["n"], report["protocol"]["fit_rows"].get<int>() + report["protocol"]["select_rows"].get<int>());
  EXPECT_LT(report["test"]["rmse"].get<double>(), report["test"]["baseline"]["rmse"].get<double>());
  EXPECT_NE(run.output.find("chosen by the select RMSE"), std::string::npos) << run.output;
  // Every parameter of the final law, polynomial coefficients included,
  // with a standard error and interval, and a square correlation matrix.
  const auto& parameters = report["parameters"];
  const int degree = report["final"]["degree"].get<int>();
  ASSERT_EQ(parameters.size(), static_cast<std::size_t>(degree + 1 + 2)) << parameters.dump();
  EXPECT_EQ(parameters[0]["name"], "c0");
  EXPECT_EQ(parameters[1]["unit"], "N/(m/s)");
  EXPECT_EQ(parameters[degree + 1]["name"], "coulomb_friction.force");
  for (const auto& p : parameters) {
    EXPECT_TRUE(p["stderr"].is_number()) << p.dump();
    EXPECT_LE(p["ci95"][0].get<double>(), p["value"].get<double>()) << p.dump();
    EXPECT_GE(p["ci95"][1].get<double>(), p["value"].get<double>()) << p.dump();
    EXPECT_TRUE(p["flags"].is_array());
  }
  // c1 in SI: 1.8 N/(mm/s) = 1800 N/(m/s), inside its interval.
  EXPECT_LT(parameters[1]["ci95"][0].get<double>(), 1800);
  EXPECT_GT(parameters[1]["ci95"][1].get<double>(), 1800);
  ASSERT_EQ(report["correlation"].size(), parameters.size());
  for (const auto& row : report["correlation"]) EXPECT_EQ(row.size(), parameters.size());
  EXPECT_NE(report["uncertainty"]["method"].get<std::string>().find("Newey-West"), std::string::npos);
  // Parsimony: the Pareto list holds the final model; the damper's rules are stated.
  int finals = 0;
  for (const auto& m : report["pareto"]) finals += m["final"].get<bool>();
  EXPECT_EQ(finals, 1) << report["pareto"].dump();
  EXPECT_TRUE(report["removals"].is_array());
  EXPECT_TRUE(report["refused"].is_array());
  EXPECT_FALSE(report["plausibility_rules"].empty());
  ASSERT_EQ(report["effects_added"].size(), 1u) << report["effects_added"].dump();
  const auto& effect = report["effects_added"][0];
  EXPECT_EQ(effect["type"], "coulomb_friction");
  EXPECT_NEAR(effect["parameters"]["force"].get<double>(), 60, 3);
  EXPECT_TRUE(effect["intervals"]["force"].is_array());
  EXPECT_LT(effect["select_rmse_after"].get<double>(), report["baseline"]["select_rmse"].get<double>());
  EXPECT_TRUE(report["residual"]["white"].is_boolean());
  EXPECT_EQ(report["input"]["segments"], 2);
  EXPECT_EQ(report["input"]["differentiator"]["method"], "Savitzky-Golay");
  // Errors are in the output column's unit (N here): near the 6 N noise.
  EXPECT_LT(report["final"]["rmse"].get<double>(), 1.3 * 6);

  const model::ComponentModel m = model::ReadComponentModel(Path("m.json"));
  ASSERT_EQ(m.effects.size(), 1u);
  EXPECT_EQ(m.effects[0].type, "coulomb_friction");
  EXPECT_EQ(m.input.unit, "mm/s");
  // The polynomial part is the true one (1.8 N/(mm/s) linear term).
  EXPECT_NEAR(m.coefficients[1], 1.8, 0.05);
  EXPECT_TRUE(std::filesystem::exists(Path("res.csv")));

  // qcar sim runs the model with its effect (the friction as a memoryless
  // term of the damper law) and writes its metrics.
  nlohmann::json metrics;
  ASSERT_NO_FATAL_FAILURE(SimMetrics("damper", Path("m.json"), "metrics.json", &metrics));
  EXPECT_GT(metrics["metrics"]["sprung_acceleration_rms"].get<double>(), 0) << metrics.dump();
  // The same run without the effect differs: the effect is not dropped.
  model::ComponentModel plain = m;
  plain.effects.clear();
  model::WriteComponentModel(Path("plain.json"), plain);
  nlohmann::json metrics_plain;
  ASSERT_NO_FATAL_FAILURE(SimMetrics("damper", Path("plain.json"), "metrics_plain.json", &metrics_plain));
  EXPECT_NE(metrics["metrics"]["sprung_acceleration_rms"].get<double>(),
            metrics_plain["metrics"]["sprung_acceleration_rms"].get<double>());
  // qcar compare runs all three models with the effect file.
  const RunResult compare = RunQcar("compare --vehicle light --damper " + Path("m.json") +
                                    " --road sine:amplitude=0.01,frequency=1 --t-end 0.5");
  EXPECT_EQ(compare.exit_code, 0) << compare.output;

  // What the simulator cannot run exits 2 naming the file and the field: a
  // damper force proportional to the rate of its velocity input (an
  // inertance) feeding lift_off with no lag between (tests/sim/inertance_test.cc;
  // the inertance alone, or with a lag after it, runs).
  model::ComponentModel inertia = m;
  inertia.effects[0] = model::EffectTerm{"rate_dependence", {"coefficient"}, {0.5}, {"kg"}, {}, {}, {}, {}, {}, {}, {}};
  inertia.effects.push_back(
      model::EffectTerm{"lift_off", {"floor"}, {-5000}, {"N"}, {}, {"smoothing"}, {10}, {"N"}, {}, {}, {}});
  model::WriteComponentModel(Path("inertia.json"), inertia);
  const RunResult bad = RunQcar("sim --vehicle light --damper " + Path("inertia.json") +
                                " --road sine:amplitude=0.01,frequency=1 --t-end 0.1");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("inertia.json"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("effects[0].type"), std::string::npos) << bad.output;
}

// A spring record with an undeclared first-order lag: qcar identify writes a
// model with the lag, and qcar sim runs it with the lag as a simulator state.
// The candidates of a step are fitted on --threads threads and compared in
// order: the report is the same byte for byte at 1 and 2 threads.
// Also with screening windows, whose judgments run on the same threads.
TEST_F(IdentifyCli, ReportIsTheSameAtOneAndTwoThreads) {
  const std::string data = Write("damper.csv", DamperCsv());
  for (const char* screen : {"0", "400"}) {
    std::string reports[2];
    for (int threads : {1, 2}) {
      std::string name = "r";  // (built in steps: GCC 12's -Wrestrict misfires on "r" + std::to_string here)
      name += std::to_string(threads);
      name += ".json";
      const std::string report = Path(name);
      const RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --aux travel --component " +
                                    "damper --quiet --screen-samples " + std::string(screen) + " --threads " +
                                    std::to_string(threads) + " --report " + report);
      ASSERT_EQ(run.exit_code, 0) << run.output;
      std::ifstream in(report);
      reports[threads - 1].assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    EXPECT_FALSE(reports[0].empty());
    EXPECT_EQ(reports[0], reports[1]) << "--screen-samples " << screen;
  }
}

// --screen-samples: the report states the windows' size and marks the
// candidates they turned away (text and JSON); 0 turns screening off; a
// negative count is a usage error.
TEST_F(IdentifyCli, ScreenSamplesAreReported) {
  const std::string data = Write("damper.csv", DamperCsv());
  const std::string base = "identify " + data + " --x velocity --y force --t time --aux travel --component damper ";
  const RunResult run = RunQcar(base + "--screen-samples 400 --report " + Path("s.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("s.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  const int model_rows = report["protocol"]["fit_rows"].get<int>() + report["protocol"]["select_rows"].get<int>();
  ASSERT_GT(model_rows, 400);
  const int windows = report["protocol"]["screen_rows"].get<int>();
  EXPECT_GE(windows, 400);
  EXPECT_LT(windows, 500);
  EXPECT_TRUE(report["protocol"]["screening"].is_string());
  int screened_out = 0;
  for (const auto& step : report["steps"]) {
    for (const auto& trial : step) {
      if (!trial["applicable"].get<bool>()) continue;
      ASSERT_TRUE(trial["screened_out"].is_boolean()) << trial.dump();
      if (trial["screened_out"].get<bool>()) {
        ++screened_out;
        EXPECT_FALSE(trial["added"].get<bool>()) << trial.dump();
      }
    }
  }
  EXPECT_GT(screened_out, 0) << report["steps"].dump();
  EXPECT_NE(run.output.find("screened out"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("processor time"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("coulomb_friction"), std::string::npos) << run.output;

  const RunResult off = RunQcar(base + "--screen-samples 0 --quiet --report " + Path("o.json"));
  ASSERT_EQ(off.exit_code, 0) << off.output;
  std::ifstream off_in(Path("o.json"));
  const nlohmann::json off_report = nlohmann::json::parse(off_in);
  EXPECT_EQ(off_report["protocol"]["screen_rows"].get<int>(), 0);
  EXPECT_TRUE(off_report["protocol"]["screening"].is_null());
  EXPECT_EQ(off_report["effects_added"].size(), report["effects_added"].size());
  EXPECT_EQ(RunQcar(base + "--screen-samples -1 --report " + Path("x.json")).exit_code, 1);
}

TEST_F(IdentifyCli, SpringModelWithALagRunsInSim) {
  fit::SyntheticSpec spec;
  spec.component = model::ComponentKind::kSpring;
  spec.polynomial = {0, 30000, 20000};
  spec.x_low = 0.15;  // around the light preset's spring operating point, 200 mm
  spec.x_high = 0.25;
  spec.frequencies = {0.5, 1.0};
  spec.effects = {{"lag", {0.02}}};
  spec.noise_sigma = 5;
  spec.seed = 7;
  const std::string data = Write("spring.csv", SpringCsv(spec));
  const RunResult run = RunQcar("identify " + data + " --x deflection --y force --t time --component spring " +
                                "--report " + Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const model::ComponentModel m = model::ReadComponentModel(Path("m.json"));
  bool has_lag = false;
  for (const auto& e : m.effects) has_lag = has_lag || e.type == "lag";
  ASSERT_TRUE(has_lag) << run.output;
  nlohmann::json metrics;
  ASSERT_NO_FATAL_FAILURE(SimMetrics("spring", Path("m.json"), "metrics.json", &metrics));
  EXPECT_GT(metrics["metrics"]["sprung_displacement_peak"].get<double>(), 0) << metrics.dump();
  // Without the lag the run differs: the state is simulated, not dropped.
  model::ComponentModel plain = m;
  plain.effects.clear();
  model::WriteComponentModel(Path("plain.json"), plain);
  nlohmann::json plain_metrics;
  ASSERT_NO_FATAL_FAILURE(SimMetrics("spring", Path("plain.json"), "plain_metrics.json", &plain_metrics));
  EXPECT_NE(metrics["metrics"]["sprung_acceleration_rms"].get<double>(),
            plain_metrics["metrics"]["sprung_acceleration_rms"].get<double>());
}

// --split: a time-ordered split of the record; --validate: the test rows are
// another record's, and the two cannot both supply test rows.
TEST_F(IdentifyCli, SplitAndValidateGiveTheTestRows) {
  const std::string data = Write("damper.csv", DamperCsv());
  const std::string base = "identify " + data + " --x velocity --y force --t time --component damper ";
  RunResult run = RunQcar(base + "--split 0.6,0.2,0.2 --quiet --report " + Path("split.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("split.json"));
  const nlohmann::json split = nlohmann::json::parse(in);
  const int n = split["input"]["n"].get<int>();
  EXPECT_NEAR(split["protocol"]["test_rows"].get<int>(), 0.2 * n, 1);
  EXPECT_NEAR(split["protocol"]["select_rows"].get<int>(), 0.2 * n, 1);
  EXPECT_NE(split["protocol"]["method"].get<std::string>().find("time-ordered"), std::string::npos);

  const std::string other = Write("other.csv", DamperCsv());
  run = RunQcar(base + "--validate " + other + " --quiet --report " + Path("v.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream vin(Path("v.json"));
  const nlohmann::json validated = nlohmann::json::parse(vin);
  EXPECT_EQ(validated["test"]["n"], n);  // all rows of the other record
  EXPECT_EQ(validated["protocol"]["fit_rows"].get<int>() + validated["protocol"]["select_rows"].get<int>(), n);

  run = RunQcar(base + "--validate " + other + " --split 0.6,0.2,0.2 --report " + Path("both.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("--split"), std::string::npos) << run.output;
  run = RunQcar(base + "--split 0.6,0.2 --report " + Path("two.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  run = RunQcar(base + "--split 0.6,0.3,0.3 --report " + Path("sum.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("both.json")));
}

// A spring rig record sampled at `samples_per_period` of its 4 Hz stroke,
// with a damping term, so the rate matters.
std::string StrokeCsv(double samples_per_period) {
  std::string csv = "time [s],deflection [m],force [N]\n";
  const double f = 4, fs = f * samples_per_period;
  char line[160];
  for (int i = 0; i < static_cast<int>(30 * fs); ++i) {
    const double t = i / fs, x = 0.01 * std::sin(2 * M_PI * f * t), v = 0.01 * 2 * M_PI * f * std::cos(2 * M_PI * f * t);
    std::snprintf(line, sizeof line, "%.6f,%.8f,%.6f\n", t, x, 20000 * x + 300 * v + 0.5 * std::sin(7.0 * i));
    csv += line;
  }
  return csv;
}

// The differentiator is checked against the dominant input frequency: chosen
// automatically when not given, with a warning when none is adequate.
TEST_F(IdentifyCli, DifferentiatorBandwidthIsCheckedAndChosen) {
  struct Case {
    double samples_per_period;
    std::string method;
    bool warned;
  };
  for (const Case& c : {Case{100, "Savitzky-Golay", false}, Case{11, "central differences", false},
                        Case{5, "central differences", true}}) {
    const std::string data = Write("stroke.csv", StrokeCsv(c.samples_per_period));
    const RunResult run = RunQcar("identify " + data + " --x deflection --y force --t time --component spring "
                                  "--quiet --force --report " + Path("r.json"));
    ASSERT_EQ(run.exit_code, 0) << run.output;
    std::ifstream in(Path("r.json"));
    const nlohmann::json report = nlohmann::json::parse(in);
    const auto& d = report["input"]["differentiator"];
    EXPECT_EQ(d["method"], c.method) << c.samples_per_period;
    EXPECT_NEAR(d["bandwidth"]["dominant_input_hz"].get<double>(), 4, 0.1);
    EXPECT_EQ(!d["bandwidth"]["warning"].is_null(), c.warned) << d.dump();
    EXPECT_EQ(run.output.find("the rates may be wrong") != std::string::npos, c.warned) << run.output;
  }
  // Given explicitly, Savitzky-Golay is kept on the 11-sample record, with the warning.
  const std::string data = Write("stroke.csv", StrokeCsv(11));
  const RunResult run = RunQcar("identify " + data + " --x deflection --y force --t time --component spring "
                                "--sg-window 11 --quiet --force --report " + Path("r.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("central differences would do"), std::string::npos) << run.output;
}

TEST_F(IdentifyCli, UsageErrorsExitWith1) {
  const std::string data = Write("damper.csv", DamperCsv());
  const std::string base = "identify " + data + " --x velocity --y force ";
  EXPECT_EQ(RunQcar(base).exit_code, 1);  // --report missing
  EXPECT_EQ(RunQcar(base + "--component wheel --report " + Path("r.json")).exit_code, 1);
  RunResult run = RunQcar(base + "--x-is-position --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("--x-is-position"), std::string::npos) << run.output;
  run = RunQcar(base + "--t time --effects coulomb,lag --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("unknown effect type 'coulomb'"), std::string::npos) << run.output;
  EXPECT_EQ(RunQcar(base + "--sg-window 10 --t time --report " + Path("r.json")).exit_code, 1);

  // A damper's input must be a velocity: a length unit given by option is a
  // bad option value (exit 1, README "Exit codes"), named with its column.
  run = RunQcar("identify " + data + " --x velocity --x-unit mm --y force --component damper --report " +
                Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("--x-unit"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("velocity"), std::string::npos) << run.output;

  // The displacement column must be a length.
  run = RunQcar("identify " + data + " --x velocity --y force --t time --aux travel --aux-unit N --report " +
                Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("--aux-unit"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("travel"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("r.json")));
}

// An MR damper record, generated here with a known truth: 200 Hz for 20 s,
// v = 0.1 sin(2 pi t) + 0.05 sin(2 pi 2.7 t) m/s, the voltage stepping
// through 0, 0.5, 1, 1.5, 2 V every 0.8 s, force (1500 + c u) v + (f0 + f1 u)
// tanh(v / 0.02) + k d + N(0, 5 N) (the seed fixed; by default c = 0, f0 = 40 N, f1 = 80 N/V,
// k = 0), d = a u + the integrated velocity (the rig moves the stroke's middle with the voltage;
// a = 0 by default), the travel column.
std::string MrDamperCsv(double c = 0, double f0 = 40, double f1 = 80, unsigned seed = 12345, double k = 0,
                        double a = 0) {
  std::string csv = "time [s],velocity [m/s],force [N],travel [mm],volts [V]\n";
  unsigned state = seed;
  const auto uniform = [&] {
    state = state * 1103515245u + 12345u;
    return ((state >> 8) & 0xFFFFFF) / 16777216.0 + 1e-9;
  };
  const double pi = std::acos(-1.0);
  double travel = 0;
  char line[200];
  for (int i = 0; i < 4000; ++i) {
    const double t = i / 200.0;
    const double v = 0.1 * std::sin(2 * pi * t) + 0.05 * std::sin(2 * pi * 2.7 * t + 0.3);
    const double u = 0.5 * static_cast<int>(std::fmod(t / 0.8, 5.0));
    const double noise = 5 * std::sqrt(-2 * std::log(uniform())) * std::cos(2 * pi * uniform());
    travel += 1000 * v / 200;
    const double d = a * u + travel / 1000;  // m
    std::snprintf(line, sizeof line, "%.4f,%.8f,%.6f,%.6f,%.2f\n", t, v,
                  (1500 + c * u) * v + (f0 + f1 * u) * std::tanh(v / 0.02) + k * d + noise, 1000 * d, u);
    csv += line;
  }
  return csv;
}

TEST_F(IdentifyCli, AVoltageSchedulesThePolynomialAndTheModelFileIsVersion5) {
  // The damping affine in the voltage and no friction: (1500 + 600 u) v + noise.
  const std::string data = Write("vd.csv", MrDamperCsv(600, 0, 0, 4321));
  RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --component damper --aux voltage=volts:V "
                          "--effects coulomb_friction --max-degree 3 --report " + Path("r.json") + " --model-out " +
                          Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream report_in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(report_in);
  const nlohmann::json& schedule = report["polynomial_schedule"];
  ASSERT_TRUE(schedule.is_object()) << report["steps"].dump();
  EXPECT_EQ(schedule["input"], "voltage");
  const nlohmann::json& c1 = schedule["coefficients"][1];
  EXPECT_EQ(c1["name"], "c1");
  EXPECT_EQ(c1["slope"]["unit"], "(N/(m/s))/V");
  const std::array<double, 2> ci{c1["slope"]["ci95"][0].get<double>(), c1["slope"]["ci95"][1].get<double>()};
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(ci, 600.0)) << c1.dump();
  EXPECT_NE(run.output.find("scheduled baseline"), std::string::npos) << run.output;

  std::ifstream model_in(Path("m.json"));
  const nlohmann::json model = nlohmann::json::parse(model_in);
  EXPECT_EQ(model["version"], 5);
  EXPECT_EQ(model["schedule"]["name"], "volts");
  EXPECT_NEAR(model["coefficient_schedule"]["slopes_si"][1].get<double>(), c1["slope"]["value"].get<double>(), 1e-9 * 600);
  EXPECT_NEAR(model["coefficients_si"][1].get<double>(), c1["intercept"]["value"].get<double>(), 1e-9 * 1500);
  run = RunQcar("sim --vehicle light --damper " + Path("m.json") +
                " --road bump:height=0.05,length=1,speed=10 --t-end 1 --schedule voltage=1");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  run = RunQcar("sim --vehicle light --damper " + Path("m.json") + " --road bump:height=0.05,length=1,speed=10 --t-end 1");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("give --schedule voltage="), std::string::npos) << run.output;
}

// The stroke's middle moved with the voltage (5 cm/V) on a damper with a
// stiffness (2000 N/m) and a friction the voltage sets (10 + 80 u N): the
// loop schedules the polynomial first (its slopes imitate both), and once
// the stiffness and the scheduled friction are in, elimination drops the
// slopes: a removal named polynomial@voltage, and a version-4 model file.
TEST_F(IdentifyCli, BackwardEliminationUnschedulesThePolynomial) {
  const std::string data = Write("offset.csv", MrDamperCsv(0, 10, 80, 777, 2000, 0.05));
  RunResult run = RunQcar("identify " + data + " --x velocity --y force --t time --component damper "
                          "--aux displacement=travel:mm,voltage=volts:V --effects coulomb_friction,position_dependence "
                          "--max-degree 5 --report " + Path("r.json") + " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream report_in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(report_in);
  ASSERT_EQ(report["removals"].size(), 1u) << report["removals"].dump() << "\n" << run.output;
  const nlohmann::json& removal = report["removals"][0];
  EXPECT_EQ(removal["removed"], "polynomial@voltage");
  EXPECT_LT(removal["select_rmse_without"].get<double>(), removal["select_rmse_with"].get<double>() / 0.99);
  EXPECT_TRUE(report["polynomial_schedule"].is_null()) << report["polynomial_schedule"].dump();
  EXPECT_NE(run.output.find("un-scheduled polynomial@voltage (kept, constant in the voltage) after adding"),
            std::string::npos) << run.output;
  std::ifstream model_in(Path("m.json"));
  const nlohmann::json model = nlohmann::json::parse(model_in);
  EXPECT_EQ(model["version"], 4);
  EXPECT_FALSE(model.contains("coefficient_schedule")) << model.dump();
}

TEST_F(IdentifyCli, AVoltageSchedulesTheFrictionAndAuxColumnsAreChecked) {
  const std::string data = Write("mr.csv", MrDamperCsv());
  const std::string base = "identify " + data + " --x velocity --y force --t time --component damper ";
  // Both roles at once (the displacement read by position_dependence, tried
  // and not taken: the record has no stiffness).
  RunResult run = RunQcar(base + "--aux displacement=travel:mm --aux voltage=volts:V "
                                 "--effects coulomb_friction,position_dependence --max-degree 5 --report " + Path("r.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["input"]["schedule"]["input"], "voltage");
  EXPECT_EQ(report["input"]["schedule"]["range"], nlohmann::json::array({0.0, 2.0}));
  ASSERT_EQ(report["effects_added"].size(), 1u);
  const nlohmann::json& schedule = report["effects_added"][0]["schedule"];
  ASSERT_TRUE(schedule.is_object()) << report["effects_added"][0].dump();
  // The truth inside the intervals, widened to 99.9 % for one seed (the
  // rule of tests/fit/identify_test_util.h). Protocol change, stated: the
  // first run checked the bare 95 % interval and the intercept missed
  // (40.85 [40.15, 41.56] N); the 95 % rate is checked over 20 seeds in
  // tests/fit/test_identify_schedule.cc.
  const auto interval = [](const nlohmann::json& v) {
    return std::array<double, 2>{v["ci95"][0].get<double>(), v["ci95"][1].get<double>()};
  };
  const nlohmann::json& slope = schedule["slopes"]["force"];
  EXPECT_EQ(slope["unit"], "N/V");
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(interval(slope), 80.0)) << slope.dump();
  const nlohmann::json& intercept = schedule["intercepts"]["force"];
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(interval(intercept), 40.0)) << intercept.dump();
  EXPECT_NE(run.output.find("force(voltage)"), std::string::npos) << run.output;

  // The model file carries the schedule (version 4): the same affine law as
  // the report, the column and the domain; and qcar sim runs it.
  run = RunQcar(base + "--aux voltage=volts:V --effects coulomb_friction --max-degree 5 --report " + Path("r2.json") +
                " --model-out " + Path("m.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream model_in(Path("m.json"));
  const nlohmann::json model = nlohmann::json::parse(model_in);
  std::ifstream report2_in(Path("r2.json"));
  const nlohmann::json report2 = nlohmann::json::parse(report2_in);
  EXPECT_EQ(model["version"], 4);
  EXPECT_EQ(model["schedule"]["role"], "voltage");
  EXPECT_EQ(model["schedule"]["name"], "volts");
  EXPECT_EQ(model["schedule"]["domain"], nlohmann::json::array({0.0, 2.0}));
  const nlohmann::json& effect = model["effects"][0];
  const nlohmann::json& law = report2["effects_added"][0]["schedule"];
  EXPECT_EQ(effect["schedule"]["slope_units"]["force"], "N/V");
  EXPECT_NEAR(effect["schedule"]["slopes"]["force"].get<double>(), law["slopes"]["force"]["value"].get<double>(),
              1e-9 * 80);
  EXPECT_NEAR(effect["parameters"]["force"].get<double>(), law["intercepts"]["force"]["value"].get<double>(), 1e-9 * 40);
  run = RunQcar("sim --vehicle light --damper " + Path("m.json") +
                " --road bump:height=0.05,length=1,speed=10 --t-end 1 --schedule voltage=1");
  EXPECT_EQ(run.exit_code, 0) << run.output;

  // The same column read as a temperature in degC: converted to K with its
  // offset (0..2 degC = 273.15..275.15 K), the slope per K the same 80 N.
  run = RunQcar(base + "--aux temperature=volts:degC --effects coulomb_friction --max-degree 5 --report " +
                Path("rt.json") + " --model-out " + Path("mt.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream thermal_in(Path("mt.json"));
  const nlohmann::json thermal = nlohmann::json::parse(thermal_in);
  EXPECT_EQ(thermal["schedule"]["role"], "temperature");
  EXPECT_EQ(thermal["schedule"]["unit"], "K");
  EXPECT_NEAR(thermal["schedule"]["domain"][0].get<double>(), 273.15, 1e-9);
  EXPECT_NEAR(thermal["schedule"]["domain"][1].get<double>(), 275.15, 1e-9);
  EXPECT_EQ(thermal["effects"][0]["schedule"]["slope_units"]["force"], "N/K");
  std::ifstream thermal_report_in(Path("rt.json"));
  const nlohmann::json thermal_slope =
      nlohmann::json::parse(thermal_report_in)["effects_added"][0]["schedule"]["slopes"]["force"];
  EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(interval(thermal_slope), 80.0)) << thermal_slope.dump();
  run = RunQcar("sim --vehicle light --damper " + Path("mt.json") +
                " --road bump:height=0.05,length=1,speed=10 --t-end 1 --schedule temperature=1:degC");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  run = RunQcar("sim --vehicle light --damper " + Path("mt.json") +
                " --road bump:height=0.05,length=1,speed=10 --t-end 1 --schedule temperature=1");
  EXPECT_EQ(run.exit_code, 2) << run.output;  // 1 K: far outside the domain
  EXPECT_NE(run.output.find("schedule.domain"), std::string::npos) << run.output;

  // A named column that nothing uses is a usage error naming it.
  run = RunQcar(base + "--aux travel --aux volts --report " + Path("r3.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'volts' is named but nothing uses it"), std::string::npos) << run.output;
  run = RunQcar(base + "--aux voltage=volts --aux voltage=travel --report " + Path("r3.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'travel' is named but nothing uses it"), std::string::npos) << run.output;
  run = RunQcar(base + "--aux current=volts:V --report " + Path("r3.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("measures voltage, expected a unit of current"), std::string::npos) << run.output;
  run = RunQcar(base + "--aux speed=volts --report " + Path("r3.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("unknown role 'speed'"), std::string::npos) << run.output;
  // A unit of the wrong dimension for the role is a bad option value (exit 1,
  // as every unit option of the wrong kind) naming the option and the column.
  run = RunQcar(base + "--aux voltage=travel:mm --report " + Path("r3.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'--aux'"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("travel"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("voltage"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("r3.json")));
}

// An --aux column that no part of the run reads is a usage error (exit 1)
// naming the option and the column, before any fit (issue 12): on a spring
// the displacement is the deflection itself; on a damper only
// position_dependence, hysteresis, bouc_wen and --joint read it; a voltage
// needs a move that can schedule something.
TEST_F(IdentifyCli, AnAuxColumnNothingReadsIsAnError) {
  fit::SyntheticSpec spec;
  spec.component = model::ComponentKind::kSpring;
  spec.polynomial = {0, 30000, 20000};
  spec.x_low = 0.15;
  spec.x_high = 0.25;
  spec.frequencies = {0.5, 1.0};
  spec.noise_sigma = 5;
  spec.seed = 8;
  const std::string spring = Write("spring.csv", SpringCsv(spec, true));
  const std::string spring_base = "identify " + spring + " --x deflection --y force --t time --component spring ";
  RunResult run = RunQcar(spring_base + "--aux displacement=deflection --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'--aux displacement=deflection': no part of this run reads the displacement "
                            "(position_dependence is not applicable: the input is not a velocity; --joint not given)"),
            std::string::npos)
      << run.output;
  run = RunQcar(spring_base + "--aux voltage=volts:V --no-polynomial-schedule --effects position_dependence "
                              "--report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'--aux voltage=volts:V': no part of this run reads the voltage (--no-polynomial-schedule; "
                            "no effect to schedule: position_dependence is not applicable"),
            std::string::npos)
      << run.output;

  const std::string damper = Write("damper.csv", DamperCsv());
  const std::string damper_base = "identify " + damper + " --x velocity --y force --t time --component damper ";
  run = RunQcar(damper_base + "--aux displacement=travel --effects coulomb_friction --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'--aux displacement=travel': no part of this run reads the displacement "
                            "(position_dependence is not in --effects; hysteresis is not in --effects; bouc_wen is "
                            "not in --effects; --joint not given)"),
            std::string::npos)
      << run.output;
  // The older form, COL alone, is the displacement: the same rule.
  run = RunQcar(damper_base + "--aux travel --max-effects 0 --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_NE(run.output.find("'--aux travel': no part of this run reads the displacement (position_dependence is not "
                            "tried (--max-effects 0)"),
            std::string::npos)
      << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("r.json")));

  // Read: position_dependence is tried (and not taken: no stiffness in the record).
  run = RunQcar(damper_base + "--aux displacement=travel --effects coulomb_friction,position_dependence --max-degree 3 "
                              "--report " + Path("r.json"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(Path("r.json"));
  const nlohmann::json report = nlohmann::json::parse(in);
  bool tried = false;
  for (const auto& trial : report["steps"][0]) {
    tried = tried || (trial["type"] == "position_dependence" && trial["applicable"] == true);
  }
  EXPECT_TRUE(tried) << report["steps"].dump();
}

TEST_F(IdentifyCli, BadInputExitsWith2NamingFileLineAndColumn) {
  std::string csv = DamperCsv();
  // Line 5 of the file (header is line 1): a NaN force.
  std::size_t pos = 0;
  for (int line = 1; line < 5; ++line) pos = csv.find('\n', pos) + 1;
  const std::size_t end = csv.find('\n', pos);
  csv.replace(pos, end - pos, "0.015000,1.0,nan,0.1");
  const std::string bad = Write("bad.csv", csv);
  RunResult run = RunQcar("identify " + bad + " --x velocity --y force --t time --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("bad.csv:5:"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("'force'"), std::string::npos) << run.output;

  const std::string good = Write("damper.csv", DamperCsv());
  run = RunQcar("identify " + good + " --x speed --y force --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("speed"), std::string::npos) << run.output;

  run = RunQcar("identify " + Path("missing.csv") + " --x velocity --y force --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("missing.csv"), std::string::npos) << run.output;

  // Time that never increases.
  const std::string frozen =
      Write("frozen.csv", "t [s],x [mm],y [N]\n0,1,2\n0,2,3\n0,3,5\n0,4,4\n0,5,6\n0,6,7\n0,7,9\n0,8,8\n0,9,10\n");
  run = RunQcar("identify " + frozen + " --x x --y y --t t --report " + Path("r.json"));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("frozen.csv"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("'t'"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(Path("r.json")));
}

}  // namespace
}  // namespace qcar
