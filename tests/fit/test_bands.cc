// Confidence bands and prediction intervals (fit/bands.h) against references
// computed independently here: closed forms from the NIST StRD certified
// values (tests/data/nist/), a plain Householder QR of the raw design, the
// certified standard deviation of B0 (the band at x = 0 is that SD), and
// published t and F tables; then coverage on generated data of known truth.

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "fit/bands.h"
#include "fit/polyfit.h"
#include "tests/fit/nist_test_util.h"

namespace qcar::fit {
namespace {

using testing::LoadNist;
using testing::Lre;
using testing::NistProblem;

PolynomialFit Fit(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w,
                  int degree, bool through_origin = false, std::optional<double> fixed_intercept = {}) {
  PolynomialFitOptions options;
  options.degree = degree;
  options.through_origin = through_origin;
  options.fixed_intercept = fixed_intercept;
  options.cv_folds = 0;
  return FitPolynomial(x, y, w, options);
}

IntervalOptions Options(IntervalKind kind, bool simultaneous = false, double new_weight = 1.0) {
  IntervalOptions options;
  options.kind = kind;
  options.simultaneous = simultaneous;
  options.new_weight = new_weight;
  return options;
}

// The standard error behind the interval at x: half width / critical value.
double StandardError(const PolynomialFit& fit, double x, const IntervalOptions& options) {
  const Interval interval = EvaluateIntervals(fit.scaled_coefficients, fit.scaling, *fit.uncertainty, {x}, options)[0];
  EXPECT_NEAR(interval.fitted, fit(x), 1e-12 * std::fabs(fit(x)) + 1e-300);
  EXPECT_NEAR(interval.high - interval.fitted, interval.fitted - interval.low,
              1e-12 * (interval.high - interval.low));
  return 0.5 * (interval.high - interval.low) /
         CriticalValue(options, fit.uncertainty->parameters, fit.uncertainty->dof);
}

double RelativeError(double value, double reference) { return std::fabs(value - reference) / std::fabs(reference); }

// NIST/SEMATECH e-Handbook of Statistical Methods, tables 1.3.6.7.2 (upper
// critical values of Student's t) and 1.3.6.7.3 (upper 5 % critical values of
// F), printed to 3 decimals.
TEST(CriticalValue, MatchesPublishedTables) {
  IntervalOptions options = Options(IntervalKind::kConfidence);
  EXPECT_NEAR(CriticalValue(options, 2, 10), 2.228, 5e-4);
  EXPECT_NEAR(CriticalValue(options, 2, 30), 2.042, 5e-4);
  options.level = 0.99;
  EXPECT_NEAR(CriticalValue(options, 2, 20), 2.845, 5e-4);
  // Simultaneous: sqrt(p F(p, dof)) for the curve, sqrt((p+1) F(p+1, dof)) for a new point.
  options.level = 0.95;
  options.simultaneous = true;
  EXPECT_NEAR(CriticalValue(options, 2, 30), std::sqrt(2 * 3.316), 2 * 5e-4);
  EXPECT_NEAR(CriticalValue(options, 3, 20), std::sqrt(3 * 3.098), 3 * 5e-4);
  EXPECT_NEAR(CriticalValue(options, 5, 10), std::sqrt(5 * 3.326), 5 * 5e-4);
  options.kind = IntervalKind::kPrediction;
  EXPECT_NEAR(CriticalValue(options, 2, 20), std::sqrt(3 * 3.098), 3 * 5e-4);
  EXPECT_NEAR(CriticalValue(options, 4, 10), std::sqrt(5 * 3.326), 5 * 5e-4);
}

// Norris (linear): Var(yhat(x)) = s^2 (1/n + (x - xbar)^2 / Sxx), with the
// certified residual SD s and xbar, Sxx summed here in long double.
TEST(BandsNist, NorrisMatchesTheClosedForm) {
  const NistProblem p = LoadNist("Norris", 1, false);
  const PolynomialFit fit = Fit(p.x, p.y, {}, 1);
  ASSERT_TRUE(fit.uncertainty);
  const auto n = static_cast<long double>(p.x.size());
  long double mean = 0, sxx = 0;
  for (double x : p.x) mean += x;
  mean /= n;
  for (double x : p.x) sxx += (x - mean) * (x - mean);
  const double s = p.residual_sd;
  for (double x : {0.0, static_cast<double>(mean), 0.2, 938.8, 2000.0}) {
    const double se_f = s * static_cast<double>(std::sqrt(1 / n + (x - mean) * (x - mean) / sxx));
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence)), se_f), 1e-10) << x;
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kPrediction)),
                            std::sqrt(se_f * se_f + s * s)), 1e-10) << x;
    // Simultaneous bands differ only in the critical value.
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence, true)), se_f), 1e-10);
  }
}

// Pontius (quadratic): the oracle factors the raw design [1 x x^2] with
// Eigen's plain Householder QR (no scaling, pivoting or refinement) and takes
// Var(yhat(x)) = s^2 |R^-T a(x)|^2.
TEST(BandsNist, PontiusMatchesAPlainQrOfTheRawDesign) {
  const NistProblem p = LoadNist("Pontius", 2, false);
  const PolynomialFit fit = Fit(p.x, p.y, {}, 2);
  ASSERT_TRUE(fit.uncertainty);
  Eigen::MatrixXd design(p.x.size(), 3);
  for (std::size_t i = 0; i < p.x.size(); ++i) design.row(i) << 1.0, p.x[i], p.x[i] * p.x[i];
  const Eigen::MatrixXd r = Eigen::HouseholderQR<Eigen::MatrixXd>(design).matrixQR().topRows(3).triangularView<Eigen::Upper>();
  for (double x : {0.0, 150000.0, 1.5e6, 3.0e6, 4.5e6}) {
    Eigen::Vector3d a(1.0, x, x * x);
    r.transpose().triangularView<Eigen::Lower>().solveInPlace(a);
    const double se_f = p.residual_sd * a.norm();
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence)), se_f), 1e-8) << x;
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kPrediction)),
                            std::hypot(se_f, p.residual_sd)), 1e-8) << x;
  }
}

// yhat(0) = B0, so the confidence band at x = 0 is t times the certified
// standard deviation of B0: a check on every set, Filip's degree 10 too.
TEST(BandsNist, TheBandAtZeroIsTheCertifiedSdOfTheIntercept) {
  for (const auto& [name, degree] : std::vector<std::pair<std::string, int>>{
           {"Norris", 1}, {"Pontius", 2}, {"Filip", 10}, {"Wampler3", 5}, {"Wampler4", 5}, {"Wampler5", 5}}) {
    const NistProblem p = LoadNist(name, degree, false);
    const PolynomialFit fit = Fit(p.x, p.y, {}, degree);
    ASSERT_TRUE(fit.uncertainty) << name;
    const double lre = Lre(StandardError(fit, 0.0, Options(IntervalKind::kConfidence)), p.stddevs[0]);
    EXPECT_GE(lre, 9.0) << name;
    std::printf("band at x = 0, %-8s degree %2d: LRE %.1f against the certified SD of B0\n", name.c_str(),
                degree, lre);
  }
}

// Through the origin (NoInt1, NoInt2): Var(yhat(x)) = s^2 x^2 / sum x^2, zero at 0.
TEST(BandsNist, ThroughTheOriginMatchesTheClosedForm) {
  for (const char* name : {"NoInt1", "NoInt2"}) {
    const NistProblem p = LoadNist(name, 1, true);
    const PolynomialFit fit = Fit(p.x, p.y, {}, 1, true);
    ASSERT_TRUE(fit.uncertainty);
    EXPECT_EQ(fit.uncertainty->parameters, 1);
    long double sum = 0;
    for (double x : p.x) sum += static_cast<long double>(x) * x;
    for (double x : {-3.0, 5.0, 60.0, 200.0}) {
      const double se_f = p.residual_sd * std::fabs(x) / static_cast<double>(std::sqrt(sum));
      EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence)), se_f), 1e-10) << name;
      EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kPrediction)),
                              std::hypot(se_f, p.residual_sd)), 1e-10) << name;
    }
    const Interval at_zero =
        EvaluateIntervals(fit.scaled_coefficients, fit.scaling, *fit.uncertainty, {0.0}, Options(IntervalKind::kConfidence))[0];
    EXPECT_EQ(at_zero.low, 0.0);
    EXPECT_EQ(at_zero.high, 0.0);
  }
}

// Generated data for the closed-form checks below.
struct Line {
  std::vector<double> x, y, w;
};

Line NoisyLine(double intercept, double slope, int n, unsigned seed, bool weighted) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  Line line;
  for (int i = 0; i < n; ++i) {
    const double x = 1 + 0.37 * i;
    const double sigma = weighted ? 0.2 + 0.15 * x : 0.5;
    line.x.push_back(x);
    line.y.push_back(intercept + slope * x + sigma * normal(rng));
    line.w.push_back(1 / (sigma * sigma));
  }
  return line;
}

// Weighted straight line: with W = sum w, xbar = sum w x / W, Sxx = sum w (x - xbar)^2
// and s^2 = sum w r^2 / (n - 2), Var(yhat(x)) = s^2 (1/W + (x - xbar)^2 / Sxx), and a
// new observation of weight w0 adds s^2 / w0.
TEST(Bands, WeightedLineMatchesTheClosedFormWithTheNewObservationsWeight) {
  const Line line = NoisyLine(3, 0.8, 40, 11, true);
  const PolynomialFit fit = Fit(line.x, line.y, line.w, 1);
  ASSERT_TRUE(fit.uncertainty);
  long double total = 0, mean = 0;
  for (std::size_t i = 0; i < line.x.size(); ++i) {
    total += line.w[i];
    mean += line.w[i] * line.x[i];
  }
  mean /= total;
  long double sxx = 0, sxy = 0, ymean = 0;
  for (std::size_t i = 0; i < line.x.size(); ++i) ymean += line.w[i] * line.y[i];
  ymean /= total;
  for (std::size_t i = 0; i < line.x.size(); ++i) {
    sxx += line.w[i] * (line.x[i] - mean) * (line.x[i] - mean);
    sxy += line.w[i] * (line.x[i] - mean) * (line.y[i] - ymean);
  }
  const long double slope = sxy / sxx, intercept = ymean - slope * mean;
  long double sse = 0;
  for (std::size_t i = 0; i < line.x.size(); ++i) {
    sse += line.w[i] * std::pow(line.y[i] - intercept - slope * line.x[i], 2.0L);
  }
  const double s2 = static_cast<double>(sse / (line.x.size() - 2));
  for (double x : {0.0, 5.0, 15.4, 30.0}) {
    const double var_f = s2 * static_cast<double>(1 / total + (x - mean) * (x - mean) / sxx);
    const double w0 = 1 / std::pow(0.2 + 0.15 * x, 2);
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence)), std::sqrt(var_f)), 1e-10);
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kPrediction, false, w0)),
                            std::sqrt(var_f + s2 / w0)), 1e-10);
  }
}

// Weights are relative: 10 w gives the same covariance, and the same
// prediction interval for a new observation of weight 10 w0.
TEST(Bands, ScalingTheWeightsChangesNothing) {
  const Line line = NoisyLine(3, 0.8, 40, 12, true);
  std::vector<double> w10 = line.w;
  for (double& v : w10) v *= 10;
  const PolynomialFit a = Fit(line.x, line.y, line.w, 2), b = Fit(line.x, line.y, w10, 2);
  for (int j = 0; j <= 2; ++j) {
    for (int k = 0; k <= 2; ++k) {
      EXPECT_NEAR(a.uncertainty->covariance[j][k], b.uncertainty->covariance[j][k],
                  1e-12 * std::fabs(a.uncertainty->covariance[j][j]));
    }
  }
  EXPECT_LT(RelativeError(StandardError(b, 7.0, Options(IntervalKind::kPrediction, false, 30.0)),
                          StandardError(a, 7.0, Options(IntervalKind::kPrediction, false, 3.0))), 1e-12);
}

// Fixed intercept b0: y - b0 = b1 x through the origin, s^2 = sum (y - b0 - b1 x)^2 / (n - 1).
TEST(Bands, FixedInterceptMatchesTheClosedForm) {
  const Line line = NoisyLine(5, 2, 30, 13, false);
  const PolynomialFit fit = Fit(line.x, line.y, {}, 1, false, 5.0);
  ASSERT_TRUE(fit.uncertainty);
  long double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < line.x.size(); ++i) {
    sxx += static_cast<long double>(line.x[i]) * line.x[i];
    sxy += static_cast<long double>(line.x[i]) * (line.y[i] - 5);
  }
  const long double slope = sxy / sxx;
  long double sse = 0;
  for (std::size_t i = 0; i < line.x.size(); ++i) sse += std::pow(line.y[i] - 5 - slope * line.x[i], 2.0L);
  const double s = static_cast<double>(std::sqrt(sse / (line.x.size() - 1)));
  for (double x : {0.5, 4.0, 12.0}) {
    const double se_f = s * x / static_cast<double>(std::sqrt(sxx));
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kConfidence)), se_f), 1e-10);
    EXPECT_LT(RelativeError(StandardError(fit, x, Options(IntervalKind::kPrediction)), std::hypot(se_f, s)), 1e-10);
  }
  EXPECT_EQ(fit.uncertainty->covariance[0][0], 0.0);
  EXPECT_EQ(StandardError(fit, 0.0, Options(IntervalKind::kConfidence)), 0.0);
}

TEST(Bands, NoUncertaintyWithoutDegreesOfFreedom) {
  const PolynomialFit fit = Fit({1, 2, 3}, {1, 4, 2}, {}, 2);
  EXPECT_FALSE(fit.uncertainty);
}

TEST(Bands, OptionsAreChecked) {
  IntervalOptions options;
  options.level = 1.0;
  EXPECT_FALSE(options.IsValid(nullptr));
  options.level = 0.9;
  options.new_weight = 0;
  EXPECT_FALSE(options.IsValid(nullptr));
  EXPECT_THROW(ParseIntervalKind("functional"), std::invalid_argument);
  EXPECT_EQ(ParseIntervalKind("prediction"), IntervalKind::kPrediction);
}

// Coverage on generated data of known truth. Protocol, fixed before the
// first run: N seeds, each a fresh noisy record; a pointwise interval must
// cover at the nominal 95 % within 4 binomial standard deviations,
// 4 sqrt(0.95 * 0.05 / N) (0.0195 for N = 2000); the chance that a correct
// implementation fails one such check is about 6e-5.
constexpr int kSeeds = 2000;
const double kMargin = 4 * std::sqrt(0.95 * 0.05 / kSeeds);

double Cubic(double x) { return 2 - 1.5 * x + 0.8 * x * x - 0.1 * x * x * x; }

struct Coverage {
  int confidence = 0, prediction = 0, curve_pointwise = 0, curve_simultaneous = 0, simultaneous_prediction = 0;
};

// `weighted`: sigma_i = 0.2 + 0.1 x_i and w = 1/sigma^2; a new observation at
// x0 has its own sigma and the interval is asked for with its weight.
Coverage MeasureCoverage(bool weighted, bool through_origin, double x0) {
  Coverage coverage;
  std::vector<double> x, grid;
  for (int i = 0; i < 30; ++i) x.push_back(10.0 * i / 29);
  for (int i = 0; i <= 200; ++i) grid.push_back(10.0 * i / 200);
  const auto truth = [&](double v) { return through_origin ? Cubic(v) - Cubic(0) : Cubic(v); };
  const auto sigma_at = [&](double v) { return weighted ? 0.2 + 0.1 * v : 0.5; };
  for (int seed = 0; seed < kSeeds; ++seed) {
    std::mt19937_64 rng(1000 + seed);
    std::normal_distribution<double> normal(0, 1);
    std::vector<double> y, w;
    for (double v : x) {
      y.push_back(truth(v) + sigma_at(v) * normal(rng));
      w.push_back(weighted ? 1 / std::pow(sigma_at(v), 2) : 1.0);
    }
    const PolynomialFit fit = Fit(x, y, weighted ? w : std::vector<double>{}, 3, through_origin);
    const double w0 = weighted ? 1 / std::pow(sigma_at(x0), 2) : 1.0;
    const auto interval = [&](const IntervalOptions& options, double at) {
      return EvaluateIntervals(fit.scaled_coefficients, fit.scaling, *fit.uncertainty, {at}, options)[0];
    };
    const Interval c = interval(Options(IntervalKind::kConfidence), x0);
    coverage.confidence += c.low <= truth(x0) && truth(x0) <= c.high;
    const double observation = truth(x0) + sigma_at(x0) * normal(rng);
    const Interval p = interval(Options(IntervalKind::kPrediction, false, w0), x0);
    coverage.prediction += p.low <= observation && observation <= p.high;
    const Interval sp = interval(Options(IntervalKind::kPrediction, true, w0), x0);
    coverage.simultaneous_prediction += sp.low <= observation && observation <= sp.high;
    bool pointwise_all = true, simultaneous_all = true;
    const auto pointwise = EvaluateIntervals(fit.scaled_coefficients, fit.scaling, *fit.uncertainty, grid,
                                             Options(IntervalKind::kConfidence));
    const auto simultaneous = EvaluateIntervals(fit.scaled_coefficients, fit.scaling, *fit.uncertainty, grid,
                                                Options(IntervalKind::kConfidence, true));
    for (std::size_t g = 0; g < grid.size(); ++g) {
      const double t = truth(grid[g]);
      pointwise_all = pointwise_all && pointwise[g].low <= t && t <= pointwise[g].high;
      simultaneous_all = simultaneous_all && simultaneous[g].low <= t && t <= simultaneous[g].high;
    }
    coverage.curve_pointwise += pointwise_all;
    coverage.curve_simultaneous += simultaneous_all;
  }
  return coverage;
}

void ExpectNominal(int covered, const std::string& what) {
  const double rate = static_cast<double>(covered) / kSeeds;
  EXPECT_NEAR(rate, 0.95, kMargin) << what;
  std::printf("coverage %-48s %.4f (95 %% +- %.4f)\n", what.c_str(), rate, kMargin);
}

TEST(BandCoverage, PointwiseIntervalsCoverAtTheStatedRate) {
  for (const auto& [weighted, through_origin] : std::vector<std::pair<bool, bool>>{{false, false}, {true, false}, {false, true}}) {
    for (double x0 : {0.0, 3.3, 10.0}) {
      const Coverage c = MeasureCoverage(weighted, through_origin, x0);
      const std::string name = std::string(weighted ? "weighted" : "unweighted") +
                               (through_origin ? ", through origin" : "") + ", x0 = " + std::to_string(x0);
      if (!(through_origin && x0 == 0)) ExpectNominal(c.confidence, "confidence, " + name);
      ExpectNominal(c.prediction, "prediction, " + name);
      // Scheffe's bound for one new observation can only be wider.
      EXPECT_GE(c.simultaneous_prediction, c.prediction);
    }
  }
}

// Working-Hotelling: the whole true curve (201 points over the domain) lies
// in the band in at least 95 % of the records, less the binomial margin; the
// pointwise band, read as a band for the whole curve, falls well short.
TEST(BandCoverage, TheSimultaneousBandCoversTheWholeCurve) {
  const Coverage c = MeasureCoverage(false, false, 5.0);
  const double simultaneous = static_cast<double>(c.curve_simultaneous) / kSeeds;
  const double pointwise = static_cast<double>(c.curve_pointwise) / kSeeds;
  EXPECT_GE(simultaneous, 0.95 - kMargin);
  EXPECT_LT(pointwise, simultaneous - 0.05);
  std::printf("whole-curve coverage: simultaneous %.4f, pointwise %.4f\n", simultaneous, pointwise);
}

}  // namespace
}  // namespace qcar::fit
