// Properties of the polynomial fit, the paper's printed points, and degree
// selection. Synthetic data come from generators with a known truth (fixed
// seeds), so every expectation below is a property the fit must have.

#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "fit/polyfit.h"
#include "fit/select.h"

namespace qcar::fit {
namespace {

std::vector<double> Linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = a + (b - a) * i / (n - 1);
  return v;
}

std::vector<double> Evaluate(const std::vector<double>& coefficients, const std::vector<double>& x) {
  std::vector<double> y;
  for (double xi : x) {
    double sum = 0;
    for (auto it = coefficients.rbegin(); it != coefficients.rend(); ++it) sum = sum * xi + *it;
    y.push_back(sum);
  }
  return y;
}

PolynomialFitOptions Degree(int degree, int cv_folds = 0) {
  PolynomialFitOptions options;
  options.degree = degree;
  options.cv_folds = cv_folds;
  return options;
}

// ---------------------------------------------------------------------------
// The paper's printed points (Abebe et al., Tables 1-6). Forces are printed to
// 0.1 N or 1 N, so a refit must reproduce each within the print resolution.

struct PrintedTable {
  const char* name;
  int degree;
  std::vector<double> x;
  std::vector<double> force;
};

class PaperTables : public ::testing::TestWithParam<PrintedTable> {};

TEST_P(PaperTables, RefitReproducesEveryPrintedForce) {
  const PrintedTable& table = GetParam();
  const PolynomialFit fit = FitPolynomial(table.x, table.force, {}, Degree(table.degree));
  for (std::size_t i = 0; i < table.x.size(); ++i) {
    EXPECT_NEAR(fit(table.x[i]), table.force[i], 0.06) << table.name << " at x = " << table.x[i];
  }
}

INSTANTIATE_TEST_SUITE_P(
    Abebe, PaperTables,
    ::testing::Values(
        PrintedTable{"Table1_linear_spring", 1, {50, 100, 150, 200, 250, 300, 350},
                     {-35, 150, 335, 520, 705, 890, 1075}},
        PrintedTable{"Table2_nonlinear_spring", 4, {50, 100, 150, 200, 250, 300, 350},
                     {57.4, 198, 327.4, 408, 519.4, 858, 1737.4}},
        PrintedTable{"Table3_linear_damper_positive", 1, {200, 400, 600}, {590, 1010, 1430}},
        PrintedTable{"Table5_linear_tire", 1, {-3, -2, -1, 1, 2, 3}, {-273, -188, -103, 67, 152, 237}},
        PrintedTable{"Table6_nonlinear_tire", 2, {-3, -2, -1, 1, 2, 3},
                     {-243.9, -180.4, -109, 56.9, 151.6, 254.1}}),
    [](const ::testing::TestParamInfo<PrintedTable>& param) { return std::string(param.param.name); });

TEST(PaperTables, Table2RefitRecoversThePublishedQuartic) {
  // y = 7.8e-7 x^4 - 0.00044 x^3 + 0.081 x^2 - 3.1 x + 60 (x in mm, N).
  const PolynomialFit fit = FitPolynomial({50, 100, 150, 200, 250, 300, 350},
                                          {57.4, 198, 327.4, 408, 519.4, 858, 1737.4}, {}, Degree(4));
  const std::vector<double> published = {60, -3.1, 0.081, -0.00044, 7.8e-7};
  for (int k = 0; k <= 4; ++k) {
    EXPECT_NEAR(fit.coefficients[k], published[k], 0.02 * std::fabs(published[k])) << "x^" << k;
  }
}

TEST(PaperTables, Table4EntryAt200IsATypoOfTheEquation) {
  // The nonlinear damper law y = 2.7e-6 v^3 + 0.0026 v^2 + 1.3 v - 190 gives
  // Table 4's entries at 400 and 600 mm/s but 195.6 N, not 19.65 N, at 200.
  const std::vector<double> law = {-190, 1.3, 0.0026, 2.7e-6};
  const auto at = Evaluate(law, {200, 400, 600});
  EXPECT_NEAR(at[1], 918.8, 0.05);
  EXPECT_NEAR(at[2], 2109.2, 0.05);
  EXPECT_NEAR(at[0], 195.6, 0.05);
  EXPECT_GT(std::fabs(at[0] - 19.65), 100.0);
}

// ---------------------------------------------------------------------------
// Properties.

TEST(PolynomialFit, RecoversExactPolynomialsOfEveryDegree) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> coefficient(-2, 2);
  std::uniform_int_distribution<int> small_integer(-3, 3);
  for (int degree = 0; degree <= 10; ++degree) {
    // Values: real coefficients on a range away from zero, where raw-basis
    // fits lose digits first.
    const auto x = Linspace(40, 360, 60);
    std::vector<double> truth(degree + 1);
    for (int k = 0; k <= degree; ++k) truth[k] = coefficient(rng) * std::pow(200.0, -k);
    const auto y = Evaluate(truth, x);
    const PolynomialFit fit = FitPolynomial(x, y, {}, Degree(degree));
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(fit(x[i]), y[i], 1e-12 * (1 + std::fabs(y[i]))) << "degree " << degree;
    }
    EXPECT_EQ(fit.stats.rank, degree + 1);

    // Coefficients: integer coefficients on x = 0..30, where every y is an
    // exact double, so the true coefficients are the exact least-squares
    // solution (as in NIST's Wampler1).
    std::vector<double> integer_truth(degree + 1), xi;
    for (int k = 0; k <= degree; ++k) integer_truth[k] = small_integer(rng);
    for (int i = 0; i <= 30; ++i) xi.push_back(i);
    const PolynomialFit exact = FitPolynomial(xi, Evaluate(integer_truth, xi), {}, Degree(degree));
    for (int k = 0; k <= degree; ++k) {
      EXPECT_NEAR(exact.coefficients[k], integer_truth[k], 1e-11) << "degree " << degree << " x^" << k;
    }
  }
}

TEST(PolynomialFit, RSquaredIsInvariantToShiftingAndScalingX) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.3);
  const auto x = Linspace(-1, 2, 80);
  std::vector<double> y;
  for (double xi : x) y.push_back(std::sin(2 * xi) + noise(rng));
  for (int degree : {1, 3, 6}) {
    const PolynomialFit base = FitPolynomial(x, y, {}, Degree(degree));
    for (auto [a, b] : {std::pair{1000.0, 0.0}, std::pair{1.0, 1e4}, std::pair{-0.001, 5.0}}) {
      std::vector<double> moved;
      for (double xi : x) moved.push_back(a * xi + b);
      const PolynomialFit other = FitPolynomial(moved, y, {}, Degree(degree));
      EXPECT_NEAR(other.stats.r2, base.stats.r2, 1e-12) << "degree " << degree << " a " << a << " b " << b;
      EXPECT_NEAR(other.stats.sse, base.stats.sse, 1e-10 * base.stats.sse);
    }
  }
}

TEST(PolynomialFit, IntegerWeightEqualsRepeatingThePoint) {
  // w multiplies the squared residual (w = 1/sigma^2): weight 3 on a point is
  // the same least-squares problem as that point three times.
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1);
  const auto x = Linspace(0, 10, 25);
  std::vector<double> y, w(x.size(), 1.0);
  for (double xi : x) y.push_back(0.5 * xi * xi - xi + noise(rng));
  std::vector<double> xr = x, yr = y;
  for (int i : {2, 11, 20}) {
    w[i] = 3;
    for (int copy = 0; copy < 2; ++copy) {
      xr.push_back(x[i]);
      yr.push_back(y[i]);
    }
  }
  const PolynomialFit weighted = FitPolynomial(x, y, w, Degree(2));
  const PolynomialFit repeated = FitPolynomial(xr, yr, {}, Degree(2));
  for (int k = 0; k <= 2; ++k) {
    EXPECT_NEAR(weighted.coefficients[k], repeated.coefficients[k], 1e-12 * (1 + std::fabs(repeated.coefficients[k])));
  }
  EXPECT_NEAR(weighted.stats.sse, repeated.stats.sse, 1e-10 * repeated.stats.sse);
  EXPECT_NEAR(weighted.stats.r2, repeated.stats.r2, 1e-12);
}

TEST(PolynomialFit, ZeroWeightRemovesThePointAndUniformScalingChangesNothing) {
  const auto x = Linspace(0, 4, 15);
  std::vector<double> y;
  for (double xi : x) y.push_back(std::exp(0.3 * xi));
  y[7] += 50;  // an outlier that weight 0 must remove
  std::vector<double> w(x.size(), 1.0);
  w[7] = 0;
  std::vector<double> xs = x, ys = y;
  xs.erase(xs.begin() + 7);
  ys.erase(ys.begin() + 7);
  const PolynomialFit zero = FitPolynomial(x, y, w, Degree(3));
  const PolynomialFit removed = FitPolynomial(xs, ys, {}, Degree(3));
  EXPECT_EQ(zero.stats.n, 14);
  for (int k = 0; k <= 3; ++k) EXPECT_NEAR(zero.coefficients[k], removed.coefficients[k], 1e-12);

  std::vector<double> w10(w.size());
  for (std::size_t i = 0; i < w.size(); ++i) w10[i] = 10 * w[i];
  const PolynomialFit scaled = FitPolynomial(x, y, w10, Degree(3));
  for (int k = 0; k <= 3; ++k) {
    EXPECT_NEAR(scaled.coefficients[k], zero.coefficients[k], 1e-12);
    EXPECT_NEAR(scaled.stats.stderr_raw[k], zero.stats.stderr_raw[k], 1e-10 * zero.stats.stderr_raw[k]);
  }
}

TEST(PolynomialFit, ThroughOriginHasNoConstantAndMatchesItsOwnDesign) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.05);
  const auto x = Linspace(0.5, 3, 30);
  std::vector<double> y;
  for (double xi : x) y.push_back(2 * xi - 0.4 * xi * xi + 1.0 + noise(rng));  // true intercept 1
  PolynomialFitOptions options = Degree(2);
  options.through_origin = true;
  const PolynomialFit origin = FitPolynomial(x, y, {}, options);
  EXPECT_EQ(origin.coefficients[0], 0.0);
  EXPECT_EQ(origin.stats.dof, 28);
  EXPECT_EQ(origin(0.0), 0.0);
  // Its SSE is the minimum over b1 x + b2 x^2: perturbing either coefficient
  // must not lower it.
  auto sse = [&](double b1, double b2) {
    double s = 0;
    for (std::size_t i = 0; i < x.size(); ++i) s += std::pow(y[i] - b1 * x[i] - b2 * x[i] * x[i], 2);
    return s;
  };
  const double best = sse(origin.coefficients[1], origin.coefficients[2]);
  EXPECT_NEAR(best, origin.stats.sse, 1e-12 * best);
  for (double d : {-1e-4, 1e-4}) {
    EXPECT_GT(sse(origin.coefficients[1] + d, origin.coefficients[2]), best);
    EXPECT_GT(sse(origin.coefficients[1], origin.coefficients[2] + d), best);
  }
  // Uncentred R^2, as NIST certifies it for models without a constant.
  double syy = 0;
  for (double yi : y) syy += yi * yi;
  EXPECT_NEAR(origin.stats.r2, 1 - origin.stats.sse / syy, 1e-14);
}

TEST(PolynomialFit, FixedInterceptIsThroughOriginOnTheShiftedResponse) {
  const auto x = Linspace(1, 5, 20);
  std::vector<double> y, shifted;
  for (double xi : x) {
    y.push_back(7 + std::log(xi));
    shifted.push_back(y.back() - 6.5);
  }
  PolynomialFitOptions fixed = Degree(3);
  fixed.fixed_intercept = 6.5;
  PolynomialFitOptions origin = Degree(3);
  origin.through_origin = true;
  const PolynomialFit a = FitPolynomial(x, y, {}, fixed);
  const PolynomialFit b = FitPolynomial(x, shifted, {}, origin);
  EXPECT_EQ(a.coefficients[0], 6.5);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(a.coefficients[k], b.coefficients[k], 1e-12);
  EXPECT_NEAR(a.stats.sse, b.stats.sse, 1e-12);
}

TEST(PolynomialFit, StandardErrorsAndIntervalsHaveTheirNominalCoverage) {
  // 400 noisy replicas of a known cubic: the empirical SD of each estimate
  // must match the reported standard error, and the 95 % interval must cover
  // the truth about 95 % of the time (binomial SD of the rate: 1.1 %).
  std::mt19937 rng(2024);
  const auto x = Linspace(-2, 3, 40);
  const std::vector<double> truth = {1.5, -0.7, 0.25, 0.1};
  const auto clean = Evaluate(truth, x);
  const double sigma = 0.4;
  std::normal_distribution<double> noise(0, sigma);
  const int replicas = 400;
  std::vector<double> sum(4, 0), sum_sq(4, 0), reported(4, 0);
  std::vector<int> covered(4, 0);
  for (int r = 0; r < replicas; ++r) {
    std::vector<double> y = clean;
    for (double& yi : y) yi += noise(rng);
    const PolynomialFit fit = FitPolynomial(x, y, {}, Degree(3));
    for (int k = 0; k < 4; ++k) {
      sum[k] += fit.coefficients[k];
      sum_sq[k] += fit.coefficients[k] * fit.coefficients[k];
      reported[k] += fit.stats.stderr_raw[k] / replicas;
      covered[k] += fit.stats.ci95[k][0] <= truth[k] && truth[k] <= fit.stats.ci95[k][1];
    }
  }
  for (int k = 0; k < 4; ++k) {
    const double mean = sum[k] / replicas;
    const double sd = std::sqrt(sum_sq[k] / replicas - mean * mean);
    EXPECT_NEAR(sd / reported[k], 1.0, 0.12) << "x^" << k;
    EXPECT_NEAR(covered[k] / double(replicas), 0.95, 0.035) << "x^" << k;
  }
}

TEST(PolynomialFit, InformationCriteriaFollowTheGaussianLikelihood) {
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0, 2);
  const auto x = Linspace(0, 1, 50);
  std::vector<double> y;
  for (double xi : x) y.push_back(3 * xi + noise(rng));
  const PolynomialFit fit = FitPolynomial(x, y, {}, Degree(2));
  const double n = 50, k = 3 + 1;  // three coefficients and the variance
  const double minus_two_log_l = n * std::log(2 * M_PI * fit.stats.sse / n) + n;
  EXPECT_NEAR(fit.stats.aic, minus_two_log_l + 2 * k, 1e-9);
  EXPECT_NEAR(fit.stats.bic, minus_two_log_l + k * std::log(n), 1e-9);
  EXPECT_NEAR(fit.stats.error_pct, 100 * (1 - fit.stats.r2), 1e-12);
  EXPECT_NEAR(fit.stats.adj_r2, 1 - (1 - fit.stats.r2) * (n - 1) / (n - 3), 1e-12);
  EXPECT_NEAR(fit.stats.rmse, std::sqrt(fit.stats.sse / (n - 3)), 1e-12);
}

TEST(PolynomialFit, CrossValidationUsesContiguousFolds) {
  // Recompute 5-fold contiguous CV by hand from fits on the training blocks.
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 0.1);
  const auto x = Linspace(0, 6, 53);
  std::vector<double> y;
  for (double xi : x) y.push_back(std::cos(xi) + noise(rng));
  const PolynomialFit fit = FitPolynomial(x, y, {}, Degree(4, 5));
  double sse = 0;
  for (int f = 0; f < 5; ++f) {
    const int begin = 53 * f / 5, end = 53 * (f + 1) / 5;
    std::vector<double> tx, ty;
    for (int i = 0; i < 53; ++i) {
      if (i < begin || i >= end) {
        tx.push_back(x[i]);
        ty.push_back(y[i]);
      }
    }
    const PolynomialFit train = FitPolynomial(tx, ty, {}, Degree(4));
    for (int i = begin; i < end; ++i) sse += std::pow(y[i] - train(x[i]), 2);
  }
  EXPECT_NEAR(fit.stats.cv_rmse, std::sqrt(sse / 53), 1e-9);
  EXPECT_GT(fit.stats.cv_rmse, fit.stats.rmse);  // held-out blocks are extrapolated
}

TEST(PolynomialFit, WarnsAboutIllConditioningAndRejectsTooFewPoints) {
  PolynomialFitOptions options = Degree(3);
  const PolynomialFit fit = FitPolynomial({1, 1 + 1e-9, 2, 2 + 1e-9, 3}, {1, 2, 3, 4, 5}, {}, options);
  bool warned = false;
  for (const auto& w : fit.warnings) warned |= w.find("ill-conditioned") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_THROW(FitPolynomial({1, 2, 2, 3}, {1, 2, 3, 4}, {}, options), std::invalid_argument);
  EXPECT_THROW(FitPolynomial({1, 2}, {1, 2, 3}, {}, Degree(1)), std::invalid_argument);
  EXPECT_THROW(FitPolynomial({1, 2, NAN}, {1, 2, 3}, {}, Degree(1)), std::invalid_argument);
  EXPECT_THROW(FitPolynomial({1, 2, 3}, {1, 2, 3}, {1, -1, 1}, Degree(1)), std::invalid_argument);
  PolynomialFitOptions bad = Degree(11);
  EXPECT_FALSE(bad.IsValid(nullptr));
}

TEST(PolynomialFit, NearlyCoincidentPointsAreReportedRankDeficient) {
  // Six distinct x, but three pairs closer than the design can resolve at
  // degree 5: the pivoted QR must see rank 5, warn, and still fit the data.
  const std::vector<double> x = {0, 1e-7, 2e-7, 1, 1 + 1e-7, 2};
  const std::vector<double> y = {1, 2, 3, 4, 5, 6};
  const PolynomialFit fit = FitPolynomial(x, y, {}, Degree(5));
  EXPECT_EQ(fit.stats.rank, 5);
  EXPECT_EQ(fit.stats.dof, 1);
  bool warned = false;
  for (const auto& w : fit.warnings) warned |= w.find("rank deficient") != std::string::npos;
  EXPECT_TRUE(warned);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(fit(x[i]), y[i], 1.0) << i;
}

// ---------------------------------------------------------------------------
// Degree selection.

TEST(DegreeSelection, ElbowRuleGivesThePapersChoicesFromItsPrintedLists) {
  const std::vector<double> spring = {69.86, 62.6, 38.8, 27.01, 26.1, 25.9};
  const std::vector<double> damper = {59.8, 35.4, 23.4, 23.39};
  const std::vector<double> tire = {41.2, 21.4, 21.1, 21.0};
  EXPECT_EQ(ApplySelectionPolicy(SelectionPolicy::kElbow, spring, {}, 1.0) + 1, 4);
  EXPECT_EQ(ApplySelectionPolicy(SelectionPolicy::kElbow, damper, {}, 1.0) + 1, 3);
  EXPECT_EQ(ApplySelectionPolicy(SelectionPolicy::kElbow, tire, {}, 1.0) + 1, 2);
  // A stricter threshold moves the spring's choice on.
  EXPECT_EQ(ApplySelectionPolicy(SelectionPolicy::kElbow, spring, {}, 0.5) + 1, 5);
}

TEST(DegreeSelection, EveryPolicyFindsTheTrueDegreeOfANoisyCubic) {
  std::mt19937 rng(77);
  std::normal_distribution<double> noise(0, 0.05);
  const auto x = Linspace(-1, 1, 400);
  std::vector<double> y;
  for (double xi : x) y.push_back(0.3 - xi + 0.8 * xi * xi * xi + noise(rng));
  for (auto policy : {SelectionPolicy::kBic, SelectionPolicy::kAic, SelectionPolicy::kCv}) {
    DegreeSelectionOptions options;
    options.max_degree = 8;
    options.policy = policy;
    options.fit.cv_folds = 10;
    const DegreeSelection selection = SelectDegree(x, y, {}, options);
    ASSERT_EQ(selection.fits.size(), 8u);
    EXPECT_EQ(selection.Chosen().degree, 3) << ToString(policy);
  }
}

TEST(DegreeSelection, SkipsDegreesTheDataCannotSupport) {
  DegreeSelectionOptions options;
  options.max_degree = 10;
  options.fit.cv_folds = 0;
  const DegreeSelection selection = SelectDegree({1, 2, 3, 4, 5}, {1, 4, 9, 16, 25.5}, {}, options);
  EXPECT_EQ(selection.fits.back().degree, 4);
  ASSERT_FALSE(selection.warnings.empty());
  EXPECT_NE(selection.warnings[0].find("distinct"), std::string::npos);
  EXPECT_THROW(ParseSelectionPolicy("best"), std::invalid_argument);
}

}  // namespace
}  // namespace qcar::fit
