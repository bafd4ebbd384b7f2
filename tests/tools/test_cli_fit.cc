// End-to-end tests of `qcar fit`: every error path gives the documented exit
// code and a message naming the file, line and column; a good run writes a
// model file that reads back to the same fit.

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "fit/polyfit.h"
#include "model/component_model.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

RunResult RunFit(const std::string& arguments) { return RunQcar("fit " + arguments); }

class FitCli : public qcar::testing::TempDirTest {};

// A spring curve in mm and N with noise (truth: 20 + 3 x + 0.01 x^2).
std::string SpringCsv(int n = 40) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 2);
  std::string csv = "deflection [mm],force [N]\n";
  for (int i = 0; i < n; ++i) {
    const double x = 10 + 5.0 * i;
    csv += std::to_string(x) + "," + std::to_string(20 + 3 * x + 0.01 * x * x + noise(rng)) + "\n";
  }
  return csv;
}

TEST_F(FitCli, GoodRunPrintsTheTableAndWritesAModelThatReadsBack) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string json = (dir_ / "spring.json").string();
  const RunResult run = RunFit(data + " --x deflection --y force --component spring --json " + json);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("CV-RMSE"), std::string::npos);
  EXPECT_NE(run.output.find("chosen: degree"), std::string::npos);

  const model::ComponentModel m = model::ReadComponentModel(json);
  EXPECT_EQ(m.component, model::ComponentKind::kSpring);
  EXPECT_EQ(m.input.unit, "mm");
  EXPECT_EQ(m.output.unit, "N");
  EXPECT_EQ(m.degrees.size(), 10u);
  // The CLI's model is the library's fit of the same numbers, bit for bit.
  std::vector<double> x, y;
  std::istringstream lines(SpringCsv());
  std::string line;
  std::getline(lines, line);
  while (std::getline(lines, line)) {
    x.push_back(std::stod(line.substr(0, line.find(','))));
    y.push_back(std::stod(line.substr(line.find(',') + 1)));
  }
  fit::PolynomialFitOptions options;
  options.degree = m.degree;
  const fit::PolynomialFit direct = fit::FitPolynomial(x, y, {}, options);
  ASSERT_EQ(m.coefficients.size(), direct.coefficients.size());
  for (std::size_t k = 0; k < m.coefficients.size(); ++k) {
    EXPECT_EQ(m.coefficients[k], direct.coefficients[k]);
    // mm -> m: the x^k coefficient grows by 1000^k.
    EXPECT_NEAR(m.coefficients_si[k], direct.coefficients[k] * std::pow(1000.0, k),
                1e-12 * std::fabs(direct.coefficients[k] * std::pow(1000.0, k)));
  }
  EXPECT_DOUBLE_EQ(m.domain_si[0], 0.010);
  EXPECT_EQ(m.provenance.file, data);
  EXPECT_EQ(m.provenance.sha256.size(), 64u);
}

TEST_F(FitCli, FixedDegreeAndUnitFlagsOverrideTheHeader) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string json = (dir_ / "m.json").string();
  const RunResult run = RunFit(data + " --x 1 --y 2 --x-unit m --y-unit kN --degree 2 --json " + json);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const model::ComponentModel m = model::ReadComponentModel(json);
  EXPECT_EQ(m.degree, 2);
  EXPECT_EQ(m.degrees.size(), 1u);
  EXPECT_EQ(m.input.unit, "m");
  EXPECT_NEAR(m.coefficients_si[2], m.coefficients[2] * 1000.0, 1e-9 * std::fabs(m.coefficients[2] * 1000));
}

struct BadInput {
  const char* name;
  const char* csv;
  const char* arguments;     // after the file name
  const char* must_contain;  // besides the file name
};

class FitCliBadInput : public FitCli, public ::testing::WithParamInterface<BadInput> {};

TEST_P(FitCliBadInput, ExitsTwoAndSaysWhere) {
  const BadInput& bad = GetParam();
  const std::string data = Write("bad.csv", bad.csv);
  const RunResult run = RunFit(data + " " + bad.arguments);
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find(data), std::string::npos) << run.output;
  EXPECT_NE(run.output.find(bad.must_contain), std::string::npos) << run.output;
}

INSTANTIATE_TEST_SUITE_P(
    Errors, FitCliBadInput,
    ::testing::Values(
        BadInput{"NonNumeric", "x [mm],y [N]\n1,2\n2,abc\n3,4\n", "--x x --y y", ":3: 'y'"},
        BadInput{"NaN", "x [mm],y [N]\n1,2\n2,nan\n3,4\n", "--x x --y y", ":3: 'y'"},
        BadInput{"Inf", "x [mm],y [N]\n1,2\n2,3\ninf,4\n", "--x x --y y", ":4: 'x'"},
        BadInput{"MissingColumn", "x [mm],y [N]\n1,2\n2,3\n", "--x x --y force", "force"},
        BadInput{"Empty", "", "--x x --y y", "bad.csv"},
        BadInput{"HeaderOnly", "x [mm],y [N]\n", "--x x --y y", "bad.csv"},
        BadInput{"RaggedRow", "x [mm],y [N]\n1,2\n2\n3,4\n", "--x x --y y", ":3"},
        BadInput{"TooFewDistinct", "x [mm],y [N]\n1,2\n1,3\n2,4\n2,5\n", "--x x --y y --degree 2", "distinct"},
        BadInput{"NegativeWeight", "x [mm],y [N],w\n1,2,1\n2,3,-1\n3,4,1\n", "--x x --y y --w w --degree 1",
                 ":3: 'w'"},
        BadInput{"WrongDimension", "x [mm/s],y [N]\n1,2\n2,3\n3,5\n", "--x x --y y --component spring",
                 "'x'"}),
    [](const ::testing::TestParamInfo<BadInput>& param) { return std::string(param.param.name); });

TEST_F(FitCli, MissingFileIsBadInputAndUsageErrorsExitOne) {
  const RunResult missing = RunFit((dir_ / "nope.csv").string() + " --x 1 --y 2");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nope.csv"), std::string::npos);

  const std::string data = Write("ok.csv", SpringCsv());
  EXPECT_EQ(RunFit(data + " --y 2").exit_code, 1);                          // --x missing
  EXPECT_EQ(RunFit(data + " --x 1 --y 2 --degree 11").exit_code, 1);        // out of range
  EXPECT_EQ(RunFit(data + " --x 1 --y 2 --degree 2 --max-degree 4").exit_code, 1);  // exclusive
  EXPECT_EQ(RunFit(data + " --x 1 --y 2 --select best").exit_code, 1);
  EXPECT_EQ(RunFit(data + " --x 1 --y 2 --cv-folds 1").exit_code, 1);
  EXPECT_EQ(RunQcar("").exit_code, 1);  // no subcommand
  // A unit option the table does not know is a bad option, named with the unit.
  const RunResult unknown_unit = RunFit(data + " --x 1 --y 2 --x-unit furlong");
  EXPECT_EQ(unknown_unit.exit_code, 1) << unknown_unit.output;
  EXPECT_NE(unknown_unit.output.find("--x-unit"), std::string::npos) << unknown_unit.output;
  EXPECT_NE(unknown_unit.output.find("furlong"), std::string::npos) << unknown_unit.output;
}

TEST_F(FitCli, AFailedRunLeavesNoModelFileBehind) {
  const std::string data = Write("bad.csv", "x,y\n1,2\n2,oops\n");
  const std::string json = (dir_ / "out.json").string();
  EXPECT_EQ(RunFit(data + " --x x --y y --json " + json).exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(json));
  // An unwritable destination is bad input too, and names the path.
  const std::string good = Write("good.csv", SpringCsv());
  const RunResult run = RunFit(good + " --x 1 --y 2 --json " + (dir_ / "no/such/dir/m.json").string());
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("no/such/dir"), std::string::npos) << run.output;
}

TEST_F(FitCli, EvalReproducesTheFitAndWarnsOutsideTheDomain) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string json = (dir_ / "m.json").string();
  ASSERT_EQ(RunFit(data + " --x 1 --y 2 --degree 2 --json " + json).exit_code, 0);
  const model::ComponentModel m = model::ReadComponentModel(json);
  // Inside the domain [10, 205] mm: no warning, values from the raw coefficients.
  const RunResult inside = RunQcar("eval " + json + " 10 100 205");
  ASSERT_EQ(inside.exit_code, 0) << inside.output;
  EXPECT_EQ(inside.output.find("warning"), std::string::npos) << inside.output;
  std::istringstream lines(inside.output);
  std::string line;
  std::getline(lines, line);  // header comment
  for (double x : {10.0, 100.0, 205.0}) {
    ASSERT_TRUE(std::getline(lines, line));
    const double y = std::stod(line.substr(line.find(',') + 1));
    const double expected = m.coefficients[0] + m.coefficients[1] * x + m.coefficients[2] * x * x;
    EXPECT_NEAR(y, expected, 1e-10 * std::fabs(expected)) << line;
  }
  // 0.3 m = 300 mm is outside: flagged on the line and warned about.
  const RunResult outside = RunQcar("eval " + json + " 0.3 --unit m");
  ASSERT_EQ(outside.exit_code, 0) << outside.output;
  EXPECT_NE(outside.output.find("300,"), std::string::npos) << outside.output;
  EXPECT_NE(outside.output.find("outside the fitted domain"), std::string::npos) << outside.output;
  EXPECT_EQ(RunQcar("eval " + json + " 1 --unit N").exit_code, 1);
  EXPECT_EQ(RunQcar("eval " + data + " 1").exit_code, 2);  // not a model file
}

TEST_F(FitCli, PlotWritesAPng) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string png = (dir_ / "fit.png").string();
  const RunResult run = RunFit(data + " --x 1 --y 2 --degree 2 --plot " + png);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(png, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

}  // namespace
}  // namespace qcar
