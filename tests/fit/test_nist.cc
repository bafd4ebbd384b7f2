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
#include "tests/fit/nist_test_util.h"

namespace qcar::fit {
namespace {

using testing::LoadNist;
using testing::Lre;
using testing::NistProblem;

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
