#include "fit/orthogonal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include <Eigen/Core>

#include "fit/orthogonal_kernel.h"
#include "fit/polyfit_internal.h"

namespace qcar::fit {
namespace {

using namespace internal;

constexpr int kMaxDegree = 10;
constexpr int kTerms = kOrthogonalTerms;
constexpr int kMoments = kOrthogonalMoments;
static_assert(kTerms == kMaxDegree + 1 && kMoments == 2 * kMaxDegree + 1);
constexpr int kBlockPoints = 16384;           // fixed blocks: sums independent of threads
constexpr int kParallelFrom = 50000;
// A new direction smaller than this times its parent z q_k is not separated
// from the earlier ones by double-precision moments (whose rounding leaves
// directions of about sqrt(eps cond) ~ 1e-7 even for exactly dependent ones).
constexpr double kSeparation = 1e-6;
constexpr double kUnitRoundoff = std::numeric_limits<double>::epsilon() / 2;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Coefficients = std::array<double, kTerms>;  // in T_0(u)..T_10(u)

struct ChebyshevSums {
  std::array<double, kMoments> m{};  // sum w T_k(u)
  std::array<double, kTerms> my{};   // sum w t T_k(u)

  void Add(const ChebyshevSums& o) {
    for (int k = 0; k < kMoments; ++k) m[k] += o.m[k];
    for (int k = 0; k < kTerms; ++k) my[k] += o.my[k];
  }
};

struct Data {
  const double* x;
  const double* y;
  const double* w;  // null: every weight is 1
  double intercept;
  double mid, inverse_half;  // u = (x - mid) * inverse_half
};

// The sums over points [begin, end) (fit/orthogonal_kernel.h).
ChebyshevSums SumRange(const Data& d, int begin, int end) {
  const MomentSums sums = SumMoments({d.x, d.y, d.w, d.intercept}, d.mid, d.inverse_half, begin, end);
  ChebyshevSums out;
  std::copy(std::begin(sums.m), std::end(sums.m), out.m.begin());
  std::copy(std::begin(sums.my), std::end(sums.my), out.my.begin());
  return out;
}

// Polynomials as Chebyshev coefficients in u, with z = (u - beta) / alpha.
struct Basis {
  double alpha = 1, beta = 0;  // u = alpha z + beta

  Coefficients TimesZ(const Coefficients& f) const {
    Coefficients uf{};
    uf[1] += f[0];
    for (int j = 1; j < kTerms; ++j) {
      if (f[j] == 0) continue;
      if (j + 1 < kTerms) uf[j + 1] += 0.5 * f[j];  // callers keep deg f < 10
      uf[j - 1] += 0.5 * f[j];
    }
    Coefficients out;
    for (int j = 0; j < kTerms; ++j) out[j] = (uf[j] - beta * f[j]) / alpha;
    return out;
  }
};

double Inner(const ChebyshevSums& s, const Coefficients& f, const Coefficients& g) {
  double sum = 0;
  for (int j = 0; j < kTerms; ++j) {
    if (f[j] == 0) continue;
    double row = 0;
    for (int l = 0; l < kTerms; ++l) row += g[l] * (s.m[j + l] + s.m[j > l ? j - l : l - j]);
    sum += f[j] * row;
  }
  return 0.5 * sum;
}

double Project(const ChebyshevSums& s, const Coefficients& f) {
  double sum = 0;
  for (int j = 0; j < kTerms; ++j) sum += f[j] * s.my[j];
  return sum;
}

// The orthonormal polynomials q_0..q_{count-1} of the sums' weights (fewer
// when a direction is not separated), by the Stieltjes recurrence, and the
// projections c_k = <t, q_k>.
struct Orthonormal {
  std::vector<Coefficients> q;
  std::vector<double> c;
  // The recurrence itself, for evaluating q_k at points:
  // b[k + 1] q_{k+1} = (z - a[k]) q_k - b[k] q_{k-1}, q_0 = q0 (times z when first = 1).
  double q0 = 0;
  std::vector<double> a, b;
};

Orthonormal Orthonormalize(const ChebyshevSums& s, const Basis& basis, int first, int count) {
  Orthonormal out;
  Coefficients start{};
  start[0] = 1;
  if (first == 1) start = basis.TimesZ(start);
  const double start_norm = std::sqrt(Inner(s, start, start));
  if (!(start_norm > 0) || !std::isfinite(start_norm)) return out;
  for (double& v : start) v /= start_norm;
  out.q.push_back(start);
  out.q0 = 1 / start_norm;
  out.b.push_back(0);
  for (int k = 0;; ++k) {
    out.c.push_back(Project(s, out.q[k]));
    if (k + 1 == count) break;
    Coefficients v = basis.TimesZ(out.q[k]);
    const double parent = std::sqrt(Inner(s, v, v));
    const double a_k = Inner(s, v, out.q[k]);
    for (int j = 0; j < kTerms; ++j) v[j] -= a_k * out.q[k][j] + (k > 0 ? out.b[k] * out.q[k - 1][j] : 0.0);
    for (int i = 0; i <= k; ++i) {
      const double overlap = Inner(s, v, out.q[i]);
      for (int j = 0; j < kTerms; ++j) v[j] -= overlap * out.q[i][j];
    }
    const double norm = std::sqrt(Inner(s, v, v));
    if (!(norm > kSeparation * parent) || !std::isfinite(norm)) break;
    for (double& value : v) value /= norm;
    out.q.push_back(v);
    out.a.push_back(a_k);
    out.b.push_back(norm);
  }
  return out;
}

// What the residual pass accumulates over one block: per number of terms
// p (index p - 1) the SSE of the full fit and the held-out SSE of the
// training fit of the block's fold, and the sum w (t - mean)^2.
struct BlockResiduals {
  std::array<double, kTerms> sse{}, held_out{};
  double sst = 0;

  void Add(const BlockResiduals& o) {
    for (int k = 0; k < kTerms; ++k) {
      sse[k] += o.sse[k];
      held_out[k] += o.held_out[k];
    }
    sst += o.sst;
  }
};

Recurrence RecurrenceOf(const Orthonormal& o) {
  return {static_cast<int>(o.c.size()), o.q0, o.a.data(), o.b.data(), o.c.data()};
}

// The residuals t - f_p(x) of every fit, evaluated point by point through
// the recurrence (Forsythe's method, fit/orthogonal_kernel.h): in double
// precision they carry no cancellation beyond eps |t|, where
// sum w t^2 - sum c_k^2 would lose log10(sum w t^2 / SSE) digits. `held` is
// the fold's training basis (null without cross-validation).
BlockResiduals ResidualRange(const Data& d, const model::Scaling& scaling, int first, const Orthonormal& full,
                             const Orthonormal* held, double mean, int begin, int end) {
  const Recurrence full_recurrence = RecurrenceOf(full);
  const Recurrence held_recurrence = held ? RecurrenceOf(*held) : Recurrence{};
  const ResidualSums sums = SumResiduals({d.x, d.y, d.w, d.intercept}, scaling.center, 1 / scaling.scale, first,
                                         mean, full_recurrence, held ? &held_recurrence : nullptr, begin, end);
  BlockResiduals out;
  std::copy(std::begin(sums.sse), std::end(sums.sse), out.sse.begin());
  std::copy(std::begin(sums.held_out), std::end(sums.held_out), out.held_out.begin());
  out.sst = sums.sst;
  return out;
}

// Fixed blocks of every fold, spread over the hardware threads and summed
// in block order: the sums do not depend on the thread count.
template <class Sums, class SumBlock>
std::vector<Sums> SumBlocksByFold(int n, int folds, const SumBlock& sum_block) {
  struct Task {
    int fold, begin, end;
  };
  std::vector<Task> tasks;
  for (int f = 0; f < folds; ++f) {
    const int begin = FoldBegin(n, folds, f), end = FoldBegin(n, folds, f + 1);
    for (int b = begin; b < end; b += kBlockPoints) tasks.push_back({f, b, std::min(end, b + kBlockPoints)});
  }
  std::vector<Sums> partial(tasks.size());
  const int count = static_cast<int>(tasks.size());
  auto run = [&](int from, int stride) {
    for (int t = from; t < count; t += stride) partial[t] = sum_block(tasks[t].fold, tasks[t].begin, tasks[t].end);
  };
  const int threads =
      n < kParallelFrom ? 1 : std::min(count, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(run, t, threads);
  run(0, threads);
  for (auto& worker : workers) worker.join();
  std::vector<Sums> sums(folds);
  for (int t = 0; t < count; ++t) sums[tasks[t].fold].Add(partial[t]);
  return sums;
}

std::vector<double> CompactedWhereWeighted(std::span<const double> v, std::span<const double> w) {
  std::vector<double> kept;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (w[i] > 0) kept.push_back(v[i]);
  }
  return kept;
}

}  // namespace

std::vector<PolynomialFit> FitAllDegrees(std::span<const double> x_in, std::span<const double> y_in,
                                         std::span<const double> w_in, const PolynomialFitOptions& options,
                                         int min_degree, int max_degree) {
  if (min_degree < 0 || max_degree > kMaxDegree || min_degree > max_degree) {
    throw std::invalid_argument("degrees must satisfy 0 <= min_degree <= max_degree <= 10");
  }
  PolynomialFitOptions probe = options;
  probe.degree = std::max(min_degree, 1);
  CheckInputs(x_in, y_in, w_in, probe);

  // The points that carry weight (folds are contiguous among them, as in FitPolynomial).
  const bool some_zero = std::find(w_in.begin(), w_in.end(), 0.0) != w_in.end();
  const std::vector<double> kept_x = some_zero ? CompactedWhereWeighted(x_in, w_in) : std::vector<double>();
  const std::vector<double> kept_y = some_zero ? CompactedWhereWeighted(y_in, w_in) : std::vector<double>();
  const std::vector<double> kept_w = some_zero ? CompactedWhereWeighted(w_in, w_in) : std::vector<double>();
  const std::span<const double> x = some_zero ? std::span<const double>(kept_x) : x_in;
  const std::span<const double> y = some_zero ? std::span<const double>(kept_y) : y_in;
  const std::span<const double> w = some_zero ? std::span<const double>(kept_w) : w_in;
  if (x.empty()) throw std::invalid_argument("no point carries weight");
  const int n = static_cast<int>(x.size());

  const int first = FirstPower(probe);
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  const std::array<double, 2> domain{*lo, *hi};
  const model::Scaling scaling = options.scaling ? *options.scaling : ChooseScaling(*lo, *hi, first == 0);
  const int distinct = CountDistinct(x, {}, kDistinctCountCap);

  Data data{x.data(), y.data(), w.empty() ? nullptr : w.data(), options.fixed_intercept.value_or(0.0), 0, 1};
  data.mid = domain[0] + (domain[1] - domain[0]) / 2;
  const double half = (domain[1] - domain[0]) / 2;
  data.inverse_half = half > 0 ? 1 / half : 1;
  Basis basis;
  basis.alpha = scaling.scale * data.inverse_half;
  basis.beta = (scaling.center - data.mid) * data.inverse_half;

  const bool cross_validate = options.cv_folds > 0 && options.cv_folds <= n;
  const int folds = cross_validate ? options.cv_folds : 1;
  const std::vector<ChebyshevSums> fold_sums = SumBlocksByFold<ChebyshevSums>(
      n, folds, [&](int, int begin, int end) { return SumRange(data, begin, end); });
  ChebyshevSums total;
  for (const auto& s : fold_sums) total.Add(s);

  const int count = max_degree + 1 - first;
  const Orthonormal all = Orthonormalize(total, basis, first, count);
  // C_kj = <q_k, z^(first + j)>, upper triangular.
  const int separated = static_cast<int>(all.q.size());
  Eigen::MatrixXd c_factor = Eigen::MatrixXd::Zero(separated, separated);
  Coefficients power{};
  power[0] = 1;
  if (first == 1) power = basis.TimesZ(power);
  for (int j = 0; j < separated; ++j) {
    for (int k = 0; k <= j; ++k) c_factor(k, j) = Inner(total, all.q[k], power);
    if (j + 1 < separated) power = basis.TimesZ(power);
  }
  // The training fits of the folds: the moments of all the other folds.
  std::vector<Orthonormal> training(cross_validate ? folds : 0);
  for (int f = 0; f < static_cast<int>(training.size()); ++f) {
    ChebyshevSums sums;
    for (int g = 0; g < folds; ++g) {
      if (g != f) sums.Add(fold_sums[g]);
    }
    training[f] = Orthonormalize(sums, basis, first, count);
  }

  // The second pass: every fit's residuals, and each fold's held-out ones.
  FitSums sums;
  sums.n = n;
  sums.centred = first == 0 || options.fixed_intercept.has_value();
  const double mean = sums.centred ? total.my[0] / total.m[0] : 0.0;
  const std::vector<BlockResiduals> residuals = SumBlocksByFold<BlockResiduals>(n, folds, [&](int f, int begin, int end) {
    return ResidualRange(data, scaling, first, all, cross_validate ? &training[f] : nullptr, mean, begin, end);
  });
  BlockResiduals residual_total;
  for (const auto& r : residuals) residual_total.Add(r);
  sums.sst = residual_total.sst;
  for (double v : y) sums.y_max = std::max(sums.y_max, std::fabs(v));
  for (double v : w) sums.log_weight_sum += std::log(v);

  std::vector<PolynomialFit> fits;
  for (int degree = min_degree; degree <= max_degree; ++degree) {
    PolynomialFitOptions degree_options = options;
    degree_options.degree = degree;
    if (!degree_options.IsValid(nullptr)) continue;
    const int p = EstimatedCoefficientCount(degree_options);
    if (p > distinct) break;
    bool folds_separated = true;
    for (const auto& t : training) folds_separated = folds_separated && p <= static_cast<int>(t.q.size());
    if (p > separated || !folds_separated) {
      fits.push_back(FitPolynomial(x_in, y_in, w_in, degree_options));
      continue;
    }
    PolynomialFit fit;
    fit.degree = degree;
    fit.method = "orthogonal";
    fit.scaling = scaling;
    fit.domain = domain;
    fit.distinct_x = distinct;
    const Eigen::MatrixXd r0 = c_factor.topLeftCorner(p, p);
    const auto upper = r0.triangularView<Eigen::Upper>();
    Eigen::VectorXd a(p);
    for (int k = 0; k < p; ++k) a(k) = all.c[k];
    upper.solveInPlace(a);
    // gamma_p |C^-1| |C| |a|: the back substitution's first-order bound.
    Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(p, p);
    upper.solveInPlace(inverse);
    const Eigen::VectorXd bound = (inverse.cwiseAbs() * (r0.cwiseAbs() * a.cwiseAbs())) *
                                  (p * kUnitRoundoff / (1 - p * kUnitRoundoff));
    fit.scaled_coefficients.assign(degree + 1, 0.0);
    fit.conversion_error.assign(degree + 1, 0.0);
    if (options.fixed_intercept) fit.scaled_coefficients[0] = *options.fixed_intercept;
    for (int j = 0; j < p; ++j) {
      fit.scaled_coefficients[first + j] = a(j);
      fit.conversion_error[first + j] = bound(j);
    }
    fit.coefficients = model::ScaledToRaw(fit.scaled_coefficients, scaling);

    FitSums degree_sums = sums;
    degree_sums.sse = residual_total.sse[p - 1];
    degree_sums.r2 = sums.sst > 0 ? 1 - degree_sums.sse / sums.sst : kNaN;
    fit.stats.rank = p;
    SetStatistics(degree_sums, degree_options, r0, true, &fit);
    fit.stats.cv_rmse = kNaN;
    if (options.cv_folds > n) {
      fit.warnings.push_back(FoldsExceedPointsWarning(options.cv_folds, n));
    } else if (cross_validate) {
      fit.stats.cv_rmse = std::sqrt(residual_total.held_out[p - 1] / total.m[0]);
    }
    fits.push_back(std::move(fit));
  }
  return fits;
}

}  // namespace qcar::fit
