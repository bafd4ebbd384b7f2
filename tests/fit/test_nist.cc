// Accuracy against the NIST StRD linear regression reference data (see
// tests/data/nist/SOURCE.md). The targets are the issue's: LRE >= 11 for every
// certified coefficient, >= 12 for the residual SD and R^2, and >= 8 in the
// absolute form where the certified residual SD is exactly zero.

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/polyfit.h"

namespace qcar::fit {
namespace {

struct NistProblem {
  std::string name;
  int degree = 0;
  bool through_origin = false;
  std::vector<double> coefficients;  // certified B0..Bk (B1.. for NoInt)
  std::vector<double> stddevs;       // certified standard deviations of the estimates
  double residual_sd = 0;
  double r2 = 0;
  std::vector<double> x, y;
};

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

// Parses the fixed StRD layout: "Certified Values (lines A to B)" and
// "Data (lines C to D)" in the header say where everything is.
NistProblem LoadNist(const std::string& name, int degree, bool through_origin) {
  NistProblem p;
  p.name = name;
  p.degree = degree;
  p.through_origin = through_origin;
  const auto lines = ReadLines(std::string(QCAR_TEST_DATA_DIR) + "/nist/" + name + ".dat");
  int cert_begin = 0, cert_end = 0, data_begin = 0, data_end = 0;
  for (const auto& line : lines) {
    if (line.find("Certified Values") != std::string::npos && line.find("lines") != std::string::npos) {
      std::sscanf(line.c_str() + line.find("lines"), "lines %d to %d", &cert_begin, &cert_end);
    }
    if (line.find("Data") == line.find_first_not_of(' ') && line.find("lines") != std::string::npos) {
      std::sscanf(line.c_str() + line.find("lines"), "lines %d to %d", &data_begin, &data_end);
    }
  }
  EXPECT_GT(cert_begin, 0);
  EXPECT_GT(data_begin, 0);
  for (int l = cert_begin; l <= cert_end; ++l) {
    std::istringstream s(lines[l - 1]);
    std::string first;
    s >> first;
    if (first.size() >= 2 && first[0] == 'B' && std::isdigit(static_cast<unsigned char>(first[1]))) {
      double value = 0, sd = 0;
      s >> value >> sd;
      p.coefficients.push_back(value);
      p.stddevs.push_back(sd);
    } else if (first == "Standard") {
      // "Residual" stands alone on the line before "Standard Deviation  value".
      std::string word;
      s >> word >> p.residual_sd;
    } else if (first == "R-Squared") {
      s >> p.r2;
    }
  }
  for (int l = data_begin; l <= data_end; ++l) {
    std::istringstream s(lines[l - 1]);
    double y = 0, x = 0;
    if (s >> y >> x) {
      p.y.push_back(y);
      p.x.push_back(x);
    }
  }
  return p;
}

// Log relative error clipped to [0, 15], or the absolute form for c = 0.
double Lre(double q, double c) {
  const double error = c == 0 ? std::fabs(q) : std::fabs(q - c) / std::fabs(c);
  if (error == 0) return 15.0;
  return std::clamp(-std::log10(error), 0.0, 15.0);
}

struct Case {
  const char* name;
  int degree;
  bool through_origin;
  int observations;
};

class NistAccuracy : public ::testing::TestWithParam<Case> {};

TEST_P(NistAccuracy, MeetsLreTargets) {
  const Case c = GetParam();
  const NistProblem p = LoadNist(c.name, c.degree, c.through_origin);
  ASSERT_EQ(static_cast<int>(p.x.size()), c.observations);
  const int certified = c.degree + (c.through_origin ? 0 : 1);
  ASSERT_EQ(static_cast<int>(p.coefficients.size()), certified);

  PolynomialFitOptions options;
  options.degree = c.degree;
  options.through_origin = c.through_origin;
  options.cv_folds = 0;
  const PolynomialFit fit = FitPolynomial(p.x, p.y, {}, options);
  ASSERT_EQ(fit.stats.rank, certified);

  const int offset = c.through_origin ? 1 : 0;  // NoInt files certify B1 only
  double min_coef = 15, min_sd = 15;
  for (int k = 0; k < certified; ++k) {
    const double lre = Lre(fit.coefficients[k + offset], p.coefficients[k]);
    EXPECT_GE(lre, 11.0) << c.name << " B" << k + offset << " = " << fit.coefficients[k + offset]
                         << " certified " << p.coefficients[k];
    min_coef = std::min(min_coef, lre);
    // Certified standard deviations of the estimates: zero for exact data.
    const double sd_lre = Lre(fit.stats.stderr_raw[k + offset], p.stddevs[k]);
    min_sd = std::min(min_sd, sd_lre);
  }
  const double rsd_lre = Lre(fit.stats.rmse, p.residual_sd);
  const double r2_lre = Lre(fit.stats.r2, p.r2);
  if (p.residual_sd == 0) {
    EXPECT_GE(rsd_lre, 8.0) << c.name << " residual SD " << fit.stats.rmse;
  } else {
    EXPECT_GE(rsd_lre, 12.0) << c.name << " residual SD " << fit.stats.rmse;
  }
  EXPECT_GE(r2_lre, 12.0) << c.name << " R^2 " << fit.stats.r2;
  // The standard errors come from the double-precision factorization; they
  // are not a target of the issue, but a regression here would be a bug.
  EXPECT_GE(min_sd, 8.0) << c.name;
  RecordProperty("min_lre_coefficients", std::to_string(min_coef));
  RecordProperty("lre_residual_sd", std::to_string(rsd_lre));
  RecordProperty("lre_r2", std::to_string(r2_lre));
  std::printf("LRE %-9s degree %2d: coefficients %.1f  residual SD %.1f  R^2 %.1f  stderr %.1f  "
              "(refinement sweeps %d)\n",
              c.name, c.degree, min_coef, rsd_lre, r2_lre, min_sd, fit.refinement_iterations);
}

INSTANTIATE_TEST_SUITE_P(
    StRD, NistAccuracy,
    ::testing::Values(Case{"Norris", 1, false, 36}, Case{"Pontius", 2, false, 40},
                      Case{"Filip", 10, false, 82}, Case{"Wampler1", 5, false, 21},
                      Case{"Wampler2", 5, false, 21}, Case{"Wampler3", 5, false, 21},
                      Case{"Wampler4", 5, false, 21}, Case{"Wampler5", 5, false, 21},
                      Case{"NoInt1", 1, true, 11}, Case{"NoInt2", 1, true, 3}),
    [](const ::testing::TestParamInfo<Case>& param) { return std::string(param.param.name); });

// Without refinement the same solver is an ordinary scaled double-precision
// QR; it must fall short on Wampler5, or the refinement test above proves
// nothing about the refinement.
TEST(NistAccuracy, RefinementIsWhatReachesTheTargetOnWampler5) {
  const NistProblem p = LoadNist("Wampler5", 5, false);
  PolynomialFitOptions options;
  options.degree = 5;
  options.cv_folds = 0;
  options.max_refinement_iterations = 0;
  const PolynomialFit plain = FitPolynomial(p.x, p.y, {}, options);
  double min_plain = 15;
  for (int k = 0; k <= 5; ++k) min_plain = std::min(min_plain, Lre(plain.coefficients[k], 1.0));
  EXPECT_LT(min_plain, 11.0);
}

}  // namespace
}  // namespace qcar::fit
