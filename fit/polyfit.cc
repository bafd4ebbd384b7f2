#include "fit/polyfit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <stdexcept>
#include <thread>

#include <Eigen/Dense>
#include "fit/bands.h"
#include "fit/polyfit_internal.h"
#include "fit/residual_kernel.h"
#include "model/double_double.h"

namespace qcar::fit {
using namespace internal;
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMaxDegree = 10;

// The points that carry weight, in the scaled variable. z is exact: center is
// a double and scale a power of two, so z = (x - center) / scale needs only
// one exact two_diff and a power-of-two multiplication, cheap enough to be
// formed wherever it is used rather than stored. The raw x, y and w are the
// caller's own arrays when every point carries weight, so a fit of 10^7
// points adds nothing to its input; copies are kept only of the points with
// w > 0 when some have w = 0.
struct ScaledPoints {
  std::span<const double> x, y;
  std::span<const double> w;  // empty: every weight is 1
  double intercept = 0;       // the fixed intercept, else 0
  double center = 0, inverse_scale = 1;
  std::vector<double> kept_x, kept_y, kept_w;

  ScaledPoints() = default;
  ScaledPoints(ScaledPoints&&) = default;  // the spans stay valid: a moved vector keeps its buffer
  ScaledPoints(const ScaledPoints&) = delete;

  int size() const { return static_cast<int>(x.size()); }
  // z_i exactly, as (hi, lo).
  void Z(int i, double& hi, double& lo) const {
    dd::TwoSum(x[static_cast<std::size_t>(i)], -center, hi, lo);
    hi *= inverse_scale;
    lo *= inverse_scale;
  }
  double ZDouble(int i) const {
    double hi, lo;
    Z(i, hi, lo);
    return hi + lo;
  }
  double Weight(int i) const { return w.empty() ? 1.0 : w[static_cast<std::size_t>(i)]; }
  // y less the fixed intercept, exact in double-double.
  dd_real Target(int i) const { return dd_real::sub(y[static_cast<std::size_t>(i)], intercept); }
};




// Refinement stops when a step changes the coefficients by less than this
// relative amount: far below double resolution, so that the expansion into
// raw powers (which can cancel) still rounds correctly.
constexpr double kConvergedStep = 1e-26;

// What one sweep over the data yields for coefficients a: the gradient
// g = A^T W r and the SSE = r^T W r, with r = target - sum_j a_j z^(first + j),
// and the response sums about `shift` (fit/residual_kernel.h), all in
// double-double.
struct ResidualPass {
  std::vector<dd_real> gradient;
  dd_real sse = 0.0;
  double shift = 0;
  dd_real weight = 0.0, shifted = 0.0, squares = 0.0;

  // sum w (y - mean)^2 with mean = shift + shifted / weight (0 when not
  // centred, where shift is 0): about a shift within rounding of the mean,
  // the correction shifted^2 / weight is tiny and cancels nothing.
  dd_real ResponseSquares(bool centred) const { return centred ? squares - shifted * shifted / weight : squares; }
};

// The sweep over rows [begin, end) (fit/residual_kernel.h).
ResidualPass PassOverRows(const ScaledPoints& points, const std::vector<dd_real>& a, int first, double shift,
                          int begin, int end) {
  const int p = static_cast<int>(a.size());
  double a_hi[kMaxDegree + 1], a_lo[kMaxDegree + 1];
  for (int j = 0; j < p; ++j) {
    a_hi[j] = a[j].x[0];
    a_lo[j] = a[j].x[1];
  }
  const ResidualKernelInput input{points.x.data(), points.y.data(), points.w.empty() ? nullptr : points.w.data(),
                                  points.center,   points.inverse_scale, points.intercept,
                                  a_hi,            a_lo,            p,
                                  first,           shift};
  const ResidualKernelSums sums = ResidualKernel(input, begin, end);
  ResidualPass pass;
  pass.sse = dd_real(sums.sse[0], sums.sse[1]);
  for (int j = 0; j < p; ++j) pass.gradient.push_back(dd_real(sums.gradient[2 * j], sums.gradient[2 * j + 1]));
  pass.shift = shift;
  pass.weight = dd_real(sums.weight[0], sums.weight[1]);
  pass.shifted = dd_real(sums.shifted[0], sums.shifted[1]);
  pass.squares = dd_real(sums.squares[0], sums.squares[1]);
  return pass;
}

// The sweep in fixed blocks, run on up to hardware_concurrency threads and
// summed in block order, so the result does not depend on the thread count.
ResidualPass ComputeResidualPass(const ScaledPoints& points, const std::vector<dd_real>& a,
                                 int first, double shift) {
  const int n = points.size();
  constexpr int kBlocks = 64;
  constexpr int kParallelFrom = 20000;  // below this, threads cost more than they save
  std::vector<ResidualPass> blocks(kBlocks);
  auto run_blocks = [&](int from, int stride) {
    for (int b = from; b < kBlocks; b += stride) {
      blocks[b] = PassOverRows(points, a, first, shift, FoldBegin(n, kBlocks, b), FoldBegin(n, kBlocks, b + 1));
    }
  };
  const int threads = n < kParallelFrom ? 1 : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(run_blocks, t, threads);
  run_blocks(0, threads);
  for (auto& worker : workers) worker.join();
  ResidualPass total = blocks[0];
  for (int b = 1; b < kBlocks; ++b) {
    total.sse += blocks[b].sse;
    total.weight += blocks[b].weight;
    total.shifted += blocks[b].shifted;
    total.squares += blocks[b].squares;
    for (std::size_t j = 0; j < total.gradient.size(); ++j) total.gradient[j] += blocks[b].gradient[j];
  }
  return total;
}


ScaledPoints ScalePoints(std::span<const double> x, std::span<const double> y,
                         std::span<const double> w, const PolynomialFitOptions& options,
                         model::Scaling* scaling, std::array<double, 2>* domain) {
  ScaledPoints points;
  if (std::find(w.begin(), w.end(), 0.0) == w.end()) {
    points.x = x;
    points.y = y;
    points.w = w;
  } else {
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (w[i] == 0) continue;
      points.kept_x.push_back(x[i]);
      points.kept_y.push_back(y[i]);
      points.kept_w.push_back(w[i]);
    }
    points.x = points.kept_x;
    points.y = points.kept_y;
    points.w = points.kept_w;
  }
  if (points.x.empty()) throw std::invalid_argument("no point carries weight");
  const auto [lo, hi] = std::minmax_element(points.x.begin(), points.x.end());
  *domain = {*lo, *hi};
  *scaling = options.scaling ? *options.scaling : ChooseScaling(*lo, *hi, FirstPower(options) == 0);
  points.inverse_scale = 1.0 / scaling->scale;  // exact: scale is a power of two
  points.center = scaling->center;
  points.intercept = options.fixed_intercept.value_or(0.0);
  return points;
}

// The weighted mean of y in double precision: the shift of the residual
// passes' response sums, which only has to be near the mean.
double ApproximateMean(const ScaledPoints& points) {
  constexpr int kLanes = 8;
  double wy[kLanes] = {}, ws[kLanes] = {};
  const int n = points.size();
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) {
      const double wt = points.Weight(i + l);
      wy[l] += wt * points.y[static_cast<std::size_t>(i + l)];
      ws[l] += wt;
    }
  }
  for (; i < n; ++i) {
    wy[0] += points.Weight(i) * points.y[static_cast<std::size_t>(i)];
    ws[0] += points.Weight(i);
  }
  double sum_wy = 0, sum_w = 0;
  for (int l = 0; l < kLanes; ++l) sum_wy += wy[l], sum_w += ws[l];
  return sum_wy / sum_w;
}

// Solves (A^T W A) d = g given A P = Q R, i.e. d = P R^-1 R^-T P^T g.
Eigen::VectorXd SolveSemiNormal(const Eigen::MatrixXd& r_factor,
                                const Eigen::PermutationMatrix<Eigen::Dynamic>& permutation,
                                const Eigen::VectorXd& g) {
  Eigen::VectorXd v = permutation.transpose() * g;
  r_factor.triangularView<Eigen::Upper>().transpose().solveInPlace(v);
  r_factor.triangularView<Eigen::Upper>().solveInPlace(v);
  return permutation * v;
}

// The upper-triangular factor R of the weighted, augmented design
// [sqrt(w) z^first .. sqrt(w) z^degree | sqrt(w) target] over rows [begin, end).
// Rows are generated chunk by chunk and folded into a running R (a TSQR
// sweep), so the n x p design is never stored and each QR stays in cache. The
// last column carries Q^T b; its last entry is the residual norm.
Eigen::MatrixXd AugmentedFactor(const ScaledPoints& points, int first, int p, int begin, int end) {
  constexpr int kChunk = 512;
  const int q = p + 1;
  Eigen::MatrixXd stack = Eigen::MatrixXd::Zero(q + kChunk, q);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr;
  for (int chunk = begin; chunk < end; chunk += kChunk) {
    const int rows = std::min(kChunk, end - chunk);
    for (int r = 0; r < rows; ++r) {
      const int i = chunk + r;
      const double sw = std::sqrt(points.Weight(i));
      const double z = points.ZDouble(i);
      double power = first == 0 ? sw : sw * z;
      for (int j = 0; j < p; ++j) {
        stack(q + r, j) = power;
        power *= z;
      }
      stack(q + r, p) = sw * to_double(points.Target(i));
    }
    qr.compute(stack.topRows(q + rows));
    stack.topRows(q) = qr.matrixQR().topRows(q).triangularView<Eigen::Upper>();
  }
  return stack.topRows(q);
}

// Folds a list of augmented factors into the factor of all their rows.
Eigen::MatrixXd MergeFactors(const std::vector<Eigen::MatrixXd>& factors, int skip) {
  const int q = static_cast<int>(factors.front().cols());
  Eigen::MatrixXd stack(q * static_cast<int>(factors.size()), q);
  int rows = 0;
  for (int f = 0; f < static_cast<int>(factors.size()); ++f) {
    if (f == skip) continue;
    stack.middleRows(rows, q) = factors[f];
    rows += q;
  }
  if (rows == q) return stack.topRows(q);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack.topRows(rows));
  return qr.matrixQR().topRows(q).triangularView<Eigen::Upper>();
}

// Held-out error on contiguous folds: each training solution comes from the
// merged factors of the other folds, so cross-validation costs one extra
// pass over the data. Double precision: CV needs a few digits, not sixteen.
double CrossValidatedRmse(const ScaledPoints& points, const std::vector<Eigen::MatrixXd>& factors,
                          int first, double rank_tolerance, std::vector<std::string>* warnings) {
  const int n = points.size();
  const int folds = static_cast<int>(factors.size());
  const int p = static_cast<int>(factors.front().cols()) - 1;
  double weighted_sse = 0, weight_sum = 0;
  for (int f = 0; f < folds; ++f) {
    const Eigen::MatrixXd train = MergeFactors(factors, f);
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(p, p);
    qr.setThreshold(rank_tolerance);
    qr.compute(train.topLeftCorner(p, p));
    if (qr.rank() < p) {
      warnings->push_back("cross-validation skipped: the training set without fold " +
                          std::to_string(f + 1) + " cannot determine all coefficients");
      return kNaN;
    }
    const Eigen::VectorXd a = qr.solve(train.col(p).head(p));
    for (int i = FoldBegin(n, folds, f); i < FoldBegin(n, folds, f + 1); ++i) {
      const double z = points.ZDouble(i);
      double predicted = 0;
      for (int j = p - 1; j >= 0; --j) predicted = predicted * z + a(j);
      if (first == 1) predicted *= z;
      const double e = to_double(points.Target(i)) - predicted;
      weighted_sse += points.Weight(i) * e * e;
      weight_sum += points.Weight(i);
    }
  }
  return std::sqrt(weighted_sse / weight_sum);
}

// Distinct values among x, counted up to `cap`. A small cap (what a fit
// needs) keeps a sorted list of at most cap values and stops when it is
// full, which on real records happens within the first few points; a large
// one sorts a copy.
int CountDistinctValues(std::span<const double> x, int cap) {
  if (cap > 64) {
    std::vector<double> sorted(x.begin(), x.end());
    std::sort(sorted.begin(), sorted.end());
    const int count = static_cast<int>(std::unique(sorted.begin(), sorted.end()) - sorted.begin());
    return std::min(count, cap);
  }
  std::vector<double> seen;
  seen.reserve(static_cast<std::size_t>(cap));
  for (double v : x) {
    const auto at = std::lower_bound(seen.begin(), seen.end(), v);
    if (at != seen.end() && *at == v) continue;
    seen.insert(at, v);
    if (static_cast<int>(seen.size()) >= cap) break;
  }
  return static_cast<int>(seen.size());
}


std::string FormatShort(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

}  // namespace

namespace internal {

model::Scaling ChooseScaling(double lo, double hi, bool centred) {
  model::Scaling scaling;
  scaling.center = centred ? lo + (hi - lo) / 2 : 0.0;
  const double half = std::max(std::fabs(lo - scaling.center), std::fabs(hi - scaling.center));
  if (half > 0 && std::isfinite(half)) {
    scaling.scale = std::ldexp(1.0, std::ilogb(half));
    if (scaling.scale < half) scaling.scale *= 2;
  }
  return scaling;
}

int FirstPower(const PolynomialFitOptions& options) {
  return (options.through_origin || options.fixed_intercept) ? 1 : 0;
}

int FoldBegin(int n, int folds, int f) {
  return static_cast<int>(static_cast<long long>(n) * f / folds);
}

void CheckInputs(std::span<const double> x, std::span<const double> y,
                 std::span<const double> w, const PolynomialFitOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("invalid fit options: " + error);
  if (x.size() != y.size()) throw std::invalid_argument("x and y differ in length");
  if (!w.empty() && w.size() != x.size()) throw std::invalid_argument("w and x differ in length");
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      throw std::invalid_argument("non-finite data at index " + std::to_string(i));
    }
    if (!w.empty() && (!std::isfinite(w[i]) || w[i] < 0)) {
      throw std::invalid_argument("weight at index " + std::to_string(i) + " is not finite and >= 0");
    }
  }
}

std::string FoldsExceedPointsWarning(int folds, int n) {
  return "cross-validation skipped: " + std::to_string(folds) + " folds need at least as many points, have " +
         std::to_string(n);
}

void SetStatistics(const FitSums& sums, const PolynomialFitOptions& options, const Eigen::MatrixXd& r0,
                   bool full_rank, PolynomialFit* fit) {
  model::FitStatistics& s = fit->stats;
  const int n = sums.n;
  s.n = n;
  s.dof = n - s.rank;
  s.sse = sums.sse;
  s.sst = sums.sst;
  if (s.sst > 0) {
    s.r2 = sums.r2;
  } else {
    s.r2 = kNaN;
    fit->warnings.push_back("the response is constant: R^2 is undefined");
  }
  s.error_pct = 100.0 * (1.0 - s.r2);
  const int centring = sums.centred ? 1 : 0;
  if (s.dof > 0) {
    s.rmse = std::sqrt(s.sse / s.dof);
    s.adj_r2 = 1.0 - (1.0 - s.r2) * (n - centring) / s.dof;
  } else {
    s.rmse = kNaN;
    s.adj_r2 = kNaN;
    fit->warnings.push_back("no degrees of freedom left: the polynomial interpolates the data");
  }

  // Gaussian log-likelihood at the ML variance, as R's logLik() for lm. The
  // SSE is floored at the data's rounding level so that an exact fit keeps a
  // finite AIC/BIC.
  const double sse_floor =
      n * std::pow(std::numeric_limits<double>::epsilon() * std::max(sums.y_max, 1e-300), 2);
  SetInformationCriteria(n, s.rank, std::max(s.sse, sse_floor), sums.log_weight_sum, &s);

  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(r0);
  const Eigen::VectorXd sigma = svd.singularValues();
  s.cond = sigma(sigma.size() - 1) > 0 ? sigma(0) / sigma(sigma.size() - 1) : kNaN;
  if (!(s.cond < options.ill_conditioning_threshold)) {
    fit->warnings.push_back("ill-conditioned: the scaled design has condition number " +
                            (std::isfinite(s.cond) ? FormatShort(s.cond) : std::string("infinite")));
  }

  // Covariance and coefficient intervals from the unpivoted factor R0
  // (R0^T R0 = A^T W A), one code path for every fit (fit/bands.h).
  const int first = FirstPower(options);
  fit->first_power = first;
  fit->r_factor = r0;
  const int m = options.degree + 1;
  s.stderr_raw.assign(m, kNaN);
  s.ci95.assign(m, {kNaN, kNaN});
  if (full_rank) {
    fit->uncertainty = UncertaintyFromFactor(r0, options.degree, first, s.rmse, s.dof, "least squares");
  }
  if (fit->uncertainty) {
    RawCoefficientIntervals(*fit->uncertainty, fit->scaling, fit->coefficients, 0.95, &s.stderr_raw, &s.ci95);
  }
}

}  // namespace internal

bool PolynomialFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (degree < 0 || degree > kMaxDegree) return fail("degree must be in 0..10");
  if (through_origin && fixed_intercept) return fail("through_origin excludes fixed_intercept");
  if ((through_origin || fixed_intercept) && degree == 0) {
    return fail("degree 0 with no free constant term estimates nothing");
  }
  if (fixed_intercept && !std::isfinite(*fixed_intercept)) return fail("fixed intercept is not finite");
  if (cv_folds == 1 || cv_folds < 0) return fail("cv_folds must be 0 (off) or at least 2");
  if (!(rank_tolerance > 0 && rank_tolerance < 1)) return fail("rank_tolerance must be in (0, 1)");
  if (max_refinement_iterations < 0) return fail("max_refinement_iterations must be >= 0");
  if (!(ill_conditioning_threshold > 1)) return fail("ill_conditioning_threshold must be > 1");
  if (scaling) {
    int exponent = 0;
    if (!std::isfinite(scaling->center) || !(scaling->scale > 0) || !std::isfinite(scaling->scale) ||
        std::frexp(scaling->scale, &exponent) != 0.5) {
      return fail("a given scaling needs a finite center and a power-of-two scale");
    }
    if (FirstPower(*this) == 1 && scaling->center != 0) {
      return fail("without a free constant term the scaling must be centred at 0");
    }
  }
  return true;
}

double GaussianMinusTwoLogLikelihood(double sse, int n, double log_weight_sum) {
  const double nn = n;
  return nn * (std::log(2 * std::numbers::pi) + 1 - std::log(nn) + std::log(sse)) - log_weight_sum;
}

double GaussianBic(double sse, int n, int parameters, double log_weight_sum) {
  return GaussianMinusTwoLogLikelihood(sse, n, log_weight_sum) + parameters * std::log(static_cast<double>(n));
}

void SetInformationCriteria(int n, int coefficients, double sse, double log_weight_sum,
                            model::FitStatistics* stats) {
  const int parameters = coefficients + 1;  // coefficients and the variance
  stats->aic = GaussianMinusTwoLogLikelihood(sse, n, log_weight_sum) + 2.0 * parameters;
  stats->bic = GaussianBic(sse, n, parameters, log_weight_sum);
}

int EstimatedCoefficientCount(const PolynomialFitOptions& options) {
  return options.degree + 1 - FirstPower(options);
}

int CountDistinct(std::span<const double> x, std::span<const double> w, int cap) {
  if (w.empty()) return CountDistinctValues(x, cap);
  std::vector<double> used;
  used.reserve(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] > 0) used.push_back(x[i]);
  }
  return CountDistinctValues(used, cap);
}

double PolynomialFit::operator()(double x) const {
  return model::EvaluatePolynomial(scaled_coefficients, scaling.ToScaled(x));
}

namespace {

// FitPolynomial and FitPolynomialFrom: with `start` the factor and the
// starting solution are given (no pass over the data to factor it, no CV).
PolynomialFit FitPolynomialImpl(std::span<const double> x, std::span<const double> y,
                                std::span<const double> w, const PolynomialFitOptions& options,
                                const FitStart* start) {
  CheckInputs(x, y, w, options);
  PolynomialFit fit;
  fit.degree = options.degree;
  const ScaledPoints points = ScalePoints(x, y, w, options, &fit.scaling, &fit.domain);
  const int n = points.size();
  const int first = FirstPower(options);
  const int p = EstimatedCoefficientCount(options);
  fit.distinct_x = CountDistinctValues(points.x, kDistinctCountCap);
  if (fit.distinct_x < p) {
    throw std::invalid_argument("fewer distinct x values (" + std::to_string(fit.distinct_x) +
                                ") than coefficients to estimate (" + std::to_string(p) + ")");
  }

  // Factor by contiguous folds (one block when CV is off), then merge: the
  // fold factors serve cross-validation too. The merged R0 is then factored
  // again with column pivoting, which reveals the rank: A P = Q R.
  const int folds = options.cv_folds > 0 && options.cv_folds <= n ? options.cv_folds : 1;
  std::vector<Eigen::MatrixXd> fold_factors;
  Eigen::MatrixXd r0;
  Eigen::VectorXd qtb;
  if (start) {
    if (start->r_factor.rows() != p || start->r_factor.cols() != p ||
        static_cast<int>(start->scaled_coefficients.size()) != options.degree + 1) {
      throw std::invalid_argument("the fit's start does not match its degree");
    }
    r0 = start->r_factor.triangularView<Eigen::Upper>();
  } else {
    for (int f = 0; f < folds; ++f) {
      fold_factors.push_back(
          AugmentedFactor(points, first, p, FoldBegin(n, folds, f), FoldBegin(n, folds, f + 1)));
    }
    const Eigen::MatrixXd augmented = MergeFactors(fold_factors, -1);
    r0 = augmented.topLeftCorner(p, p);
    qtb = augmented.col(p).head(p);
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(p, p);
  qr.setThreshold(options.rank_tolerance);
  qr.compute(r0);
  fit.stats.rank = static_cast<int>(qr.rank());
  const bool full_rank = fit.stats.rank == p;
  const Eigen::MatrixXd r_factor = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();

  std::vector<dd_real> a(p, dd_real(0.0));
  if (start && !full_rank) {
    throw std::invalid_argument("the fit's start has a rank deficient factor");
  } else if (start) {
    for (int j = 0; j < p; ++j) a[j] = start->scaled_coefficients[static_cast<std::size_t>(first + j)];
  } else if (full_rank) {
    const Eigen::VectorXd a0 = qr.solve(qtb);
    for (int j = 0; j < p; ++j) a[j] = a0(j);
  } else {
    fit.warnings.push_back("rank deficient: the scaled design has rank " +
                           std::to_string(fit.stats.rank) + " of " + std::to_string(p) +
                           "; the minimum-norm solution is returned");
    const Eigen::VectorXd a0 = r0.completeOrthogonalDecomposition().solve(qtb);
    for (int j = 0; j < p; ++j) a[j] = a0(j);
  }

  // Corrected semi-normal refinement: g = A^T W r in double-double. A step
  // at double-double resolution means converged; a step that no longer
  // shrinks is the limit of what the residuals resolve and is not applied.
  // The response sums ride along every pass, about the mean when the fit is centred.
  const bool centred = first == 0 || options.fixed_intercept.has_value();
  const double shift = centred ? ApproximateMean(points) : 0.0;
  ResidualPass pass = ComputeResidualPass(points, a, first, shift);
  double previous_step = std::numeric_limits<double>::infinity();
  for (int it = 0; full_rank && it < options.max_refinement_iterations; ++it) {
    Eigen::VectorXd g(p);
    for (int j = 0; j < p; ++j) g(j) = to_double(pass.gradient[j]);
    const Eigen::VectorXd step = SolveSemiNormal(r_factor, qr.colsPermutation(), g);
    double size = 0;
    for (int j = 0; j < p; ++j) size = std::max(size, std::fabs(to_double(a[j])));
    const double step_norm = step.lpNorm<Eigen::Infinity>();
    if (step_norm <= kConvergedStep * size) {
      fit.refinement_converged = true;
      break;
    }
    if (step_norm > 0.5 * previous_step) break;
    for (int j = 0; j < p; ++j) a[j] += step(j);
    ++fit.refinement_iterations;
    pass = ComputeResidualPass(points, a, first, shift);
    previous_step = step_norm;
  }
  if (full_rank && options.max_refinement_iterations > 0 && !fit.refinement_converged) {
    fit.warnings.push_back("iterative refinement did not converge to double-double accuracy "
                           "(the design is too ill-conditioned); coefficients may carry fewer digits");
  }

  // Coefficients in both forms (the fixed constant enters as the z^0 term,
  // exact because center = 0 then).
  std::vector<double> hi(options.degree + 1, 0.0), lo(options.degree + 1, 0.0);
  if (options.fixed_intercept) hi[0] = *options.fixed_intercept;
  for (int j = 0; j < p; ++j) {
    hi[first + j] = a[j].x[0];
    lo[first + j] = a[j].x[1];
  }
  fit.scaled_coefficients = hi;
  fit.coefficients = model::ScaledToRaw(hi, lo, fit.scaling);

  // Statistics.
  internal::FitSums sums;
  sums.n = n;
  sums.sse = to_double(pass.sse);
  for (double v : points.w) sums.log_weight_sum += std::log(v);
  sums.centred = centred;
  const dd_real sst = pass.ResponseSquares(centred);
  sums.sst = to_double(sst);
  sums.r2 = sums.sst > 0 ? to_double(1.0 - pass.sse / sst) : kNaN;
  for (double yi : points.y) sums.y_max = std::max(sums.y_max, std::fabs(yi));
  internal::SetStatistics(sums, options, r0, full_rank, &fit);

  model::FitStatistics& s = fit.stats;
  s.cv_rmse = kNaN;
  if (options.cv_folds > n) {
    fit.warnings.push_back(FoldsExceedPointsWarning(options.cv_folds, n));
  } else if (options.cv_folds > 0 && start) {
    s.cv_rmse = start->cv_rmse;
    fit.warnings.insert(fit.warnings.end(), start->cv_warnings.begin(), start->cv_warnings.end());
  } else if (options.cv_folds > 0) {
    s.cv_rmse = CrossValidatedRmse(points, fold_factors, first, options.rank_tolerance, &fit.warnings);
  }
  return fit;
}

}  // namespace

PolynomialFit FitPolynomial(std::span<const double> x, std::span<const double> y,
                            std::span<const double> w, const PolynomialFitOptions& options) {
  return FitPolynomialImpl(x, y, w, options, nullptr);
}

PolynomialFit FitPolynomialFrom(std::span<const double> x, std::span<const double> y,
                                std::span<const double> w, const PolynomialFitOptions& options,
                                const FitStart& start) {
  return FitPolynomialImpl(x, y, w, options, &start);
}

}  // namespace qcar::fit
