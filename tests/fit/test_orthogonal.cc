// The all-degrees pass (fit/orthogonal.h) against the QR path
// (FitPolynomial), which computes the same least-squares problems by a
// different method (Householder QR of the design, double-double refinement,
// CV from merged fold factors), and against generated data whose truth is
// known. The NIST StRD problems check that SelectDegree, which refines the
// chosen degree from this pass's factor, keeps FitPolynomial's accuracy.

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fit/orthogonal.h"
#include "fit/polyfit.h"
#include "fit/select.h"
#include "tests/fit/nist_test_util.h"

namespace qcar::fit {
namespace {

using testing::LoadNist;
using testing::Lre;
using testing::NistProblem;

struct Record {
  std::vector<double> x, y, w;
};

// A spring-like stroke with a cubic force law and Gaussian noise, x not
// centred at 0 and irregularly spaced.
Record NoisyCubic(int n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  std::normal_distribution<double> e(0, noise);
  Record r;
  for (int i = 0; i < n; ++i) {
    const double x = 20 + 0.37 * (i + jitter(rng));
    r.x.push_back(x);
    r.y.push_back(12 - 0.8 * x + 0.021 * x * x - 1.3e-4 * x * x * x + e(rng));
    r.w.push_back(0.5 + (i % 7) * 0.25);
  }
  return r;
}

// The CV RMSE from its definition: each contiguous fold predicted by the
// refined FitPolynomial of the points outside it (w = 0 points are not in
// any fold).
double CvOracle(const Record& r, const std::vector<double>& w, PolynomialFitOptions options) {
  std::vector<int> used;
  for (int i = 0; i < static_cast<int>(r.x.size()); ++i) {
    if (w.empty() || w[i] > 0) used.push_back(i);
  }
  const int n = static_cast<int>(used.size()), folds = options.cv_folds;
  options.cv_folds = 0;
  double sse = 0, weight = 0;
  for (int f = 0; f < folds; ++f) {
    const int begin = static_cast<int>(static_cast<long long>(n) * f / folds);
    const int end = static_cast<int>(static_cast<long long>(n) * (f + 1) / folds);
    std::vector<double> tx, ty, tw;
    for (int k = 0; k < n; ++k) {
      if (k >= begin && k < end) continue;
      tx.push_back(r.x[used[k]]);
      ty.push_back(r.y[used[k]]);
      tw.push_back(w.empty() ? 1.0 : w[used[k]]);
    }
    const PolynomialFit training = FitPolynomial(tx, ty, tw, options);
    for (int k = begin; k < end; ++k) {
      const double wi = w.empty() ? 1.0 : w[used[k]];
      const double e = r.y[used[k]] - training(r.x[used[k]]);
      sse += wi * e * e;
      weight += wi;
    }
  }
  return std::sqrt(sse / weight);
}

double RelativeDifference(double a, double b) { return std::fabs(a - b) / std::max(std::fabs(b), 1e-300); }

// cv_tolerance: the pass's held-out residuals carry its training fits'
// double-precision errors to first order (the SSE only to second), so on a
// record whose noise is 1e-7 of its signal they keep about 5 digits at degree
// 10, where the end folds extrapolate, and about 7 at a rig's 1e-4 (the QR
// path keeps more there; CV only has to rank degrees).
void ExpectSameFits(const std::vector<PolynomialFit>& fast, const Record& r, const std::vector<double>& w,
                    const PolynomialFitOptions& base, int min_degree, double cv_tolerance = 1e-7) {
  for (const PolynomialFit& f : fast) {
    SCOPED_TRACE("degree " + std::to_string(f.degree));
    PolynomialFitOptions options = base;
    options.degree = f.degree;
    const PolynomialFit exact = FitPolynomial(r.x, r.y, w, options);
    EXPECT_GE(f.degree, min_degree);
    EXPECT_EQ(f.method, "orthogonal");
    EXPECT_EQ(exact.method, "qr-refined");
    EXPECT_EQ(f.stats.n, exact.stats.n);
    EXPECT_EQ(f.stats.rank, exact.stats.rank);
    EXPECT_EQ(f.scaling.center, exact.scaling.center);
    EXPECT_EQ(f.scaling.scale, exact.scaling.scale);
    // Double precision: about 16 - log10(cond) digits in the coefficients,
    // 16 - log10(sum w y^2 / SSE) in the SSE.
    const double digits = std::pow(10.0, -15.0) * exact.stats.cond;
    double size = 0;
    for (double a : exact.scaled_coefficients) size = std::max(size, std::fabs(a));
    for (int k = 0; k <= f.degree; ++k) {
      EXPECT_LE(std::fabs(f.scaled_coefficients[k] - exact.scaled_coefficients[k]), 10 * digits * size) << "z^" << k;
      EXPECT_GE(f.conversion_error[k], 0.0);
      EXPECT_LE(f.conversion_error[k], 1e3 * digits * size);
    }
    EXPECT_LT(RelativeDifference(f.stats.sse, exact.stats.sse), 1e-9);
    EXPECT_LT(std::fabs(f.stats.r2 - exact.stats.r2), 1e-12);
    EXPECT_LT(std::fabs(f.stats.aic - exact.stats.aic), 1e-7);
    EXPECT_LT(std::fabs(f.stats.bic - exact.stats.bic), 1e-7);
    if (base.cv_folds > 0) {
      const double oracle = CvOracle(r, w, options);
      EXPECT_LT(RelativeDifference(f.stats.cv_rmse, oracle), cv_tolerance);
    } else {
      EXPECT_TRUE(std::isnan(f.stats.cv_rmse));
    }
    EXPECT_LT(RelativeDifference(f.stats.cond, exact.stats.cond), 1e-6);
    ASSERT_TRUE(f.uncertainty && exact.uncertainty);
    for (int k = 0; k <= f.degree; ++k) {
      EXPECT_LT(RelativeDifference(f.stats.stderr_raw[k], exact.stats.stderr_raw[k]), 1e-8) << "x^" << k;
    }
  }
}

TEST(FitAllDegrees, AgreesWithTheQrFitAtEveryDegree) {
  // Noise 2.5e-4 of the signal's range (a good rig), then 2.5e-7.
  PolynomialFitOptions options;
  options.cv_folds = 5;
  const Record r = NoisyCubic(3000, 50, 7);
  const auto fast = FitAllDegrees(r.x, r.y, {}, options, 0, 10);
  ASSERT_EQ(fast.size(), 11u);
  ExpectSameFits(fast, r, {}, options, 0);
  const Record precise = NoisyCubic(3000, 0.05, 8);
  ExpectSameFits(FitAllDegrees(precise.x, precise.y, {}, options, 0, 10), precise, {}, options, 0, 1e-4);
}

TEST(FitAllDegrees, WeightsZeroWeightsThroughOriginAndFixedIntercept) {
  Record r = NoisyCubic(2000, 50, 11);
  for (int i = 0; i < 2000; i += 13) r.w[i] = 0;  // left out, and out of the folds
  PolynomialFitOptions options;
  options.cv_folds = 4;
  ExpectSameFits(FitAllDegrees(r.x, r.y, r.w, options, 1, 9), r, r.w, options, 1);
  options.through_origin = true;
  ExpectSameFits(FitAllDegrees(r.x, r.y, r.w, options, 0, 8), r, r.w, options, 1);
  options.through_origin = false;
  options.fixed_intercept = 3.5;
  options.cv_folds = 0;
  ExpectSameFits(FitAllDegrees(r.x, r.y, r.w, options, 1, 8), r, r.w, options, 1);
}

TEST(FitAllDegrees, RecoversAnExactPolynomialAndStopsAtTheDistinctPoints) {
  // y is an exact quintic on 9 distinct x, each repeated: every degree from
  // 5 to 8 reproduces it, degree 9 needs a tenth distinct x.
  std::vector<double> x, y;
  for (int rep = 0; rep < 50; ++rep) {
    for (int i = 0; i < 9; ++i) {
      const double v = -3 + 0.75 * i;
      x.push_back(v);
      y.push_back(1 + v * (2 + v * (-1 + v * (0.5 + v * (0.25 + v * 0.125)))));
    }
  }
  PolynomialFitOptions options;
  options.cv_folds = 0;
  const auto fits = FitAllDegrees(x, y, {}, options, 1, 10);
  ASSERT_EQ(fits.size(), 8u);  // degrees 1..8
  const std::vector<double> truth{1, 2, -1, 0.5, 0.25, 0.125};
  for (const auto& f : fits) {
    if (f.degree < 5) {
      EXPECT_GT(f.stats.sse, 1.0);
      continue;
    }
    for (int k = 0; k <= f.degree; ++k) {
      EXPECT_NEAR(f.coefficients[k], k < 6 ? truth[k] : 0.0, 1e-9) << "degree " << f.degree << " x^" << k;
    }
    EXPECT_LT(f.stats.sse, 1e-18 * 450 * 1e4);
  }
}

TEST(FitAllDegrees, NearlyCoincidentPointsFallBackToTheQrFit) {
  // Two clusters 1e-10 apart look like one to double-precision moments: the
  // pass hands such a degree to FitPolynomial.
  std::vector<double> x, y;
  for (int i = 0; i < 40; ++i) {
    x.push_back(i < 20 ? 1.0 + 1e-10 * i : 2.0 + 1e-10 * i);
    y.push_back(std::sin(x.back()) + 1e-3 * (i % 3));
  }
  PolynomialFitOptions options;
  options.cv_folds = 0;
  const auto fits = FitAllDegrees(x, y, {}, options, 1, 4);
  ASSERT_EQ(fits.size(), 4u);
  EXPECT_EQ(fits[0].method, "orthogonal");
  EXPECT_EQ(fits[3].method, "qr-refined");
}

TEST(FitAllDegrees, RejectsWhatFitPolynomialRejects) {
  PolynomialFitOptions options;
  EXPECT_THROW(FitAllDegrees({1, 2}, {1}, {}, options, 1, 2), std::invalid_argument);
  EXPECT_THROW(FitAllDegrees({1, NAN}, {1, 2}, {}, options, 1, 2), std::invalid_argument);
  EXPECT_THROW(FitAllDegrees({1, 2}, {1, 2}, {0, 0}, options, 1, 2), std::invalid_argument);
  EXPECT_THROW(FitAllDegrees({1, 2}, {1, 2}, {}, options, 3, 2), std::invalid_argument);
}

struct Case {
  const char* name;
  int degree;
  bool through_origin;
};

class NistThroughSelection : public ::testing::TestWithParam<Case> {};

// SelectDegree at the certified degree: the pass, then FitPolynomialFrom.
// Its LREs must be those of FitPolynomial (within 0.1) and meet the
// targets of test_nist.cc. The unrefined pass's own LRE is printed: it is a
// double-precision method and does not hold the NIST targets alone.
TEST_P(NistThroughSelection, KeepsTheQrPathsAccuracy) {
  const Case c = GetParam();
  const NistProblem p = LoadNist(c.name, c.degree, c.through_origin);
  DegreeSelectionOptions options;
  options.min_degree = options.max_degree = c.degree;
  options.fit.through_origin = c.through_origin;
  options.fit.cv_folds = 0;
  const DegreeSelection selection = SelectDegree(p.x, p.y, {}, options);
  const PolynomialFit& chosen = selection.Chosen();
  PolynomialFitOptions fit_options = options.fit;
  fit_options.degree = c.degree;
  const PolynomialFit qr = FitPolynomial(p.x, p.y, {}, fit_options);
  const auto pass = FitAllDegrees(p.x, p.y, {}, fit_options, c.degree, c.degree);
  ASSERT_EQ(pass.size(), 1u);
  EXPECT_EQ(chosen.method, "qr-refined");
  EXPECT_TRUE(chosen.refinement_converged);
  const int offset = c.through_origin ? 1 : 0;
  double min_selected = 15, min_qr = 15, min_pass = 15;
  for (std::size_t k = 0; k < p.coefficients.size(); ++k) {
    min_selected = std::min(min_selected, Lre(chosen.coefficients[k + offset], p.coefficients[k]));
    min_qr = std::min(min_qr, Lre(qr.coefficients[k + offset], p.coefficients[k]));
    min_pass = std::min(min_pass, Lre(pass[0].coefficients[k + offset], p.coefficients[k]));
  }
  EXPECT_GE(min_selected, 11.0);
  EXPECT_GE(min_selected, min_qr - 0.1);
  if (p.residual_sd > 0) {
    EXPECT_GE(Lre(chosen.stats.rmse, p.residual_sd), 12.0);
  }
  EXPECT_GE(Lre(chosen.stats.r2, p.r2), 12.0);
  std::printf("LRE %-9s degree %2d: selection %.1f (sweeps %d), FitPolynomial %.1f, pass alone %.1f\n", c.name,
              c.degree, min_selected, chosen.refinement_iterations, min_qr, min_pass);
}

INSTANTIATE_TEST_SUITE_P(
    StRD, NistThroughSelection,
    ::testing::Values(Case{"Norris", 1, false}, Case{"Pontius", 2, false}, Case{"Filip", 10, false},
                      Case{"Wampler1", 5, false}, Case{"Wampler2", 5, false}, Case{"Wampler3", 5, false},
                      Case{"Wampler4", 5, false}, Case{"Wampler5", 5, false}, Case{"NoInt1", 1, true},
                      Case{"NoInt2", 1, true}),
    [](const ::testing::TestParamInfo<Case>& param) { return std::string(param.param.name); });

}  // namespace
}  // namespace qcar::fit
