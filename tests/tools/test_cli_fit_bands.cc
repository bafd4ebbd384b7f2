// `qcar fit` bands and robust fits and `qcar eval --interval`, end to end:
// what the commands print equals what the library computes from the same
// numbers, the model file carries what eval needs, and every misuse gets its
// documented exit code.

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/bands.h"
#include "fit/robust.h"
#include "fit/select.h"
#include "model/component_model.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;

class FitBandsCli : public qcar::testing::TempDirTest {
 protected:
  // A damper-like record in mm/s and N: 40 + 2.5 v + 0.004 v^2, noise 3 N;
  // every `outlier_every`-th row (0: none) is 120 N too high.
  std::string Record(int outlier_every, std::vector<double>* x = nullptr, std::vector<double>* y = nullptr) {
    std::mt19937_64 rng(8);
    std::normal_distribution<double> noise(0, 3);
    std::ostringstream csv;
    csv.precision(17);
    csv << "velocity [mm/s],force [N]\n";
    for (int i = 0; i < 80; ++i) {
      const double v = -200 + 5.0 * i;
      double f = 40 + 2.5 * v + 0.004 * v * v + noise(rng);
      if (outlier_every > 0 && i % outlier_every == outlier_every - 1) f += 120;
      csv << v << "," << f << "\n";
      if (x) x->push_back(v);
      if (y) y->push_back(f);
    }
    return Write("damper.csv", csv.str());
  }

  // The data lines of `qcar eval` (not its # header or warnings), split at commas.
  static std::vector<std::vector<std::string>> EvalRows(const std::string& output) {
    std::vector<std::vector<std::string>> rows;
    std::istringstream lines(output);
    for (std::string line; std::getline(lines, line);) {
      if (line.empty() || line[0] == '#' || line.rfind("qcar", 0) == 0) continue;
      std::vector<std::string> cells;
      std::istringstream parts(line);
      for (std::string cell; std::getline(parts, cell, ',');) cells.push_back(cell);
      rows.push_back(cells);
    }
    return rows;
  }
};

TEST_F(FitBandsCli, EvalPrintsTheBandsTheModelFileImplies) {
  std::vector<double> x, y;
  const std::string data = Record(0, &x, &y);
  const std::string json = Path("m.json");
  const auto fit = RunQcar("fit " + data + " --x 1 --y 2 --degree 2 --json " + json);
  ASSERT_EQ(fit.exit_code, 0) << fit.output;
  EXPECT_NE(fit.output.find("95 % pointwise confidence band of the fitted curve (t(77) = "), std::string::npos)
      << fit.output;
  EXPECT_NE(fit.output.find("prediction interval of a new observation of weight 1"), std::string::npos);

  const model::ComponentModel m = model::ReadComponentModel(json);
  ASSERT_TRUE(m.uncertainty);
  EXPECT_EQ(m.uncertainty->dof, 77);
  EXPECT_EQ(m.uncertainty->parameters, 3);
  EXPECT_EQ(m.uncertainty->method, "least squares");
  // The file's covariance is the library fit's, bit for bit: the degree
  // selection's (fit/select.h), whose factor comes from the all-degrees pass;
  // FitPolynomial's QR factor gives the same covariance to rounding.
  fit::DegreeSelectionOptions selection_options;
  selection_options.min_degree = selection_options.max_degree = 2;
  const fit::PolynomialFit direct = fit::SelectDegree(x, y, {}, selection_options).Chosen();
  EXPECT_EQ(m.uncertainty->covariance, direct.uncertainty->covariance);
  EXPECT_EQ(m.uncertainty->sigma, direct.stats.rmse);
  fit::PolynomialFitOptions options;
  options.degree = 2;
  const fit::PolynomialFit qr = fit::FitPolynomial(x, y, {}, options);
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) {
      const double scale = std::sqrt(qr.uncertainty->covariance[j][j] * qr.uncertainty->covariance[k][k]);
      EXPECT_NEAR(m.uncertainty->covariance[j][k], qr.uncertainty->covariance[j][k], 1e-12 * scale) << j << "," << k;
    }
  }
  EXPECT_NEAR(m.uncertainty->sigma, qr.stats.rmse, 1e-13 * qr.stats.rmse);

  struct Case {
    std::string flags;
    fit::IntervalOptions options;
  };
  fit::IntervalOptions confidence, prediction, wide;
  prediction.kind = fit::IntervalKind::kPrediction;
  prediction.new_weight = 4;
  prediction.level = 0.9;
  wide.simultaneous = true;
  wide.level = 0.99;
  for (const Case& c : {Case{"--interval confidence", confidence},
                        Case{"--interval prediction --weight 4 --level 0.9", prediction},
                        Case{"--interval confidence --simultaneous --level 0.99", wide}}) {
    SCOPED_TRACE(c.flags);
    const auto eval = RunQcar("eval " + json + " -200 0 37.5 195 " + c.flags);
    ASSERT_EQ(eval.exit_code, 0) << eval.output;
    const auto expected = fit::EvaluateIntervals(direct.scaled_coefficients, direct.scaling, *direct.uncertainty,
                                                 {-200, 0, 37.5, 195}, c.options);
    const auto rows = EvalRows(eval.output);
    ASSERT_EQ(rows.size(), 4u) << eval.output;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      ASSERT_EQ(rows[i].size(), 4u) << eval.output;
      EXPECT_EQ(std::stod(rows[i][1]), expected[i].fitted);
      EXPECT_EQ(std::stod(rows[i][2]), expected[i].low);
      EXPECT_EQ(std::stod(rows[i][3]), expected[i].high);
    }
  }
}

TEST_F(FitBandsCli, EvalIntervalMisuseGetsTheDocumentedExitCodes) {
  const std::string data = Record(0);
  const std::string json = Path("m.json");
  ASSERT_EQ(RunQcar("fit " + data + " --x 1 --y 2 --degree 2 --json " + json).exit_code, 0);
  EXPECT_EQ(RunQcar("eval " + json + " 1 --level 0.9").exit_code, 1);  // --level needs --interval
  EXPECT_EQ(RunQcar("eval " + json + " 1 --interval functional").exit_code, 1);
  EXPECT_EQ(RunQcar("eval " + json + " 1 --interval confidence --level 1.5").exit_code, 1);
  EXPECT_EQ(RunQcar("eval " + json + " 1 --interval prediction --weight 0").exit_code, 1);
  EXPECT_EQ(RunQcar("fit " + data + " --x 1 --y 2 --level 0").exit_code, 1);
  EXPECT_EQ(RunQcar("fit " + data + " --x 1 --y 2 --robust cauchy").exit_code, 1);
  EXPECT_EQ(RunQcar("fit " + data + " --x 1 --y 2 --weights-out " + Path("w.csv")).exit_code, 1);

  // A version-1 file (older qcar, or transcribed) has no covariance: bad input, naming the field.
  std::ifstream in(json);
  nlohmann::json document = nlohmann::json::parse(in);
  document["version"] = 1;
  document.erase("uncertainty");
  document.erase("robust");
  const std::string old = Write("old.json", document.dump());
  const auto eval = RunQcar("eval " + old + " 1 --interval confidence");
  EXPECT_EQ(eval.exit_code, 2) << eval.output;
  EXPECT_NE(eval.output.find(old + ": 'uncertainty': the model carries no coefficient covariance"),
            std::string::npos)
      << eval.output;
  EXPECT_EQ(RunQcar("eval " + old + " 1").exit_code, 0);  // plain evaluation still works
}

TEST_F(FitBandsCli, RobustFitReportsConvergenceAndWritesTheWeights) {
  std::vector<double> x, y;
  const std::string data = Record(10, &x, &y);
  const std::string json = Path("m.json"), weights = Path("w.csv");
  const auto run = RunQcar("fit " + data + " --x 1 --y 2 --degree 2 --robust bisquare --json " + json +
                           " --weights-out " + weights);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("robust: bisquare (tuning 4.685), "), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("converged (tolerance 1.5e-08, limit 50)"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("of 80 points 8 down-weighted below 0.5, 8 rejected (weight 0)"), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("bands (robust (bisquare))"), std::string::npos);

  fit::PolynomialFitOptions options;
  options.degree = 2;
  const fit::PolynomialFit direct = fit::FitRobustPolynomial(x, y, {}, options, fit::RobustOptions{});
  const model::ComponentModel m = model::ReadComponentModel(json);
  ASSERT_TRUE(m.robust);
  EXPECT_EQ(m.coefficients, direct.coefficients);
  EXPECT_EQ(m.robust->iterations, direct.robust->iterations);
  EXPECT_TRUE(m.robust->converged);
  EXPECT_EQ(m.robust->rejected, 8);
  EXPECT_EQ(m.uncertainty->sigma, direct.robust->sigma);
  EXPECT_EQ(m.uncertainty->method, "robust (bisquare)");
  EXPECT_EQ(m.provenance.options["robust"], "bisquare");

  std::ifstream in(weights);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "line,x [mm/s],y [N],prior_weight,robust_weight,weight,residual [N]");
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::istringstream parts(line);
    for (std::string cell; std::getline(parts, cell, ',');) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 7u) << line;
    EXPECT_EQ(std::stoi(cells[0]), rows + 2);  // file line: the header is line 1
    EXPECT_EQ(std::stod(cells[4]), direct.robust_weights[rows]);
    if (rows % 10 == 9) {
      EXPECT_EQ(std::stod(cells[4]), 0.0) << line;  // the outliers
    }
    ++rows;
  }
  EXPECT_EQ(rows, 80);
}

}  // namespace
}  // namespace qcar
