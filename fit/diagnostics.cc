#include "fit/diagnostics.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numeric>

#include <Eigen/Dense>
#include <boost/math/distributions/chi_squared.hpp>
#include <unsupported/Eigen/FFT>

namespace qcar::fit {

bool WhitenessOptions::IsValid(std::string* error) const {
  if (lags < 1) {
    if (error) *error = "Ljung-Box lags must be >= 1";
    return false;
  }
  if (!(level > 0 && level < 1)) {
    if (error) *error = "whiteness level must be in (0, 1)";
    return false;
  }
  return true;
}

WhitenessTest LjungBox(const std::vector<double>& residual, const std::vector<int>& segment_starts,
                       const WhitenessOptions& options) {
  WhitenessTest test;
  test.level = options.level;
  const int n = static_cast<int>(residual.size());
  std::vector<int> segment_of(n, 0);
  for (std::size_t s = 0; s < segment_starts.size(); ++s) {
    for (int i = segment_starts[s]; i < n; ++i) segment_of[i] = static_cast<int>(s);
  }
  const double mean = std::accumulate(residual.begin(), residual.end(), 0.0) / std::max(n, 1);
  double c0 = 0;
  for (double r : residual) c0 += (r - mean) * (r - mean);
  const int h = std::min(options.lags, n / 4);
  test.lags = h;
  if (h < 1 || !(c0 > 0)) return test;
  double q = 0;
  for (int k = 1; k <= h; ++k) {
    double ck = 0;
    for (int i = k; i < n; ++i) {
      if (segment_of[i] == segment_of[i - k]) ck += (residual[i] - mean) * (residual[i - k] - mean);
    }
    const double rk = ck / c0;
    q += rk * rk / (n - k);
  }
  q *= static_cast<double>(n) * (n + 2);
  test.q = q;
  const boost::math::chi_squared distribution(h);
  test.p_value = boost::math::cdf(boost::math::complement(distribution, q));
  test.white = test.p_value > options.level;
  return test;
}

DominantFrequency FindDominantFrequency(const std::vector<double>& signal, double dt) {
  DominantFrequency out;
  const int length = static_cast<int>(signal.size());
  if (length < 8 || !(dt > 0)) return out;
  std::vector<double> piece = signal;
  const double mean = std::accumulate(piece.begin(), piece.end(), 0.0) / length;
  for (double& v : piece) v -= mean;
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, piece);
  const int half = length / 2;
  std::vector<double> power(half + 1);
  double total = 0;
  for (int k = 1; k <= half; ++k) {
    power[k] = std::norm(spectrum[k]);
    total += power[k];
  }
  int peak = 1;
  for (int k = 1; k <= half; ++k) {
    if (power[k] > power[peak]) peak = k;
  }
  double near = 0;
  for (int k = std::max(1, peak - 1); k <= std::min(half, peak + 1); ++k) near += power[k];
  out.frequency_hz = peak / (length * dt);
  out.power_fraction = total > 0 ? near / total : 0;
  return out;
}

namespace {

UnexplainedStructure Locate(const Record& record, const std::vector<double>& residual) {
  UnexplainedStructure where;
  const int n = record.size();
  // Dominant frequency on the longest segment.
  where.dominant_frequency_hz = std::numeric_limits<double>::quiet_NaN();
  if (record.traits.has_time) {
    const auto [begin, length] = record.LongestSegment();
    if (length >= 8) {
      const DominantFrequency peak = FindDominantFrequency(
          std::vector<double>(residual.begin() + begin, residual.begin() + begin + length), record.traits.dt_median);
      where.dominant_frequency_hz = peak.frequency_hz;
      where.frequency_power_fraction = peak.power_fraction;
    }
  }
  // Input range with the largest residual RMS.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return record.samples[a].x < record.samples[b].x; });
  double overall = 0;
  for (double r : residual) overall += r * r;
  overall = std::sqrt(overall / std::max(n, 1));
  constexpr int kBins = 10;
  double worst = -1;
  for (int b = 0; b < kBins; ++b) {
    const int from = n * b / kBins, to = n * (b + 1) / kBins;
    if (to <= from) continue;
    double sum = 0;
    for (int i = from; i < to; ++i) sum += residual[order[i]] * residual[order[i]];
    const double rms = std::sqrt(sum / (to - from));
    if (rms > worst) {
      worst = rms;
      where.input_low = record.samples[order[from]].x;
      where.input_high = record.samples[order[to - 1]].x;
    }
  }
  where.range_rms_ratio = overall > 0 ? worst / overall : 0;
  return where;
}

}  // namespace

ResidualDiagnostics DiagnoseResidual(const Record& record, const std::vector<double>& residual,
                                     const ModelStructure& baseline,
                                     const std::vector<double>& baseline_parameters,
                                     const WhitenessOptions& options) {
  ResidualDiagnostics d;
  const int n = record.size();
  d.whiteness = LjungBox(residual, record.segment_starts, options);
  double sum = 0;
  for (double r : residual) sum += r * r;
  d.rms = std::sqrt(sum / std::max(n, 1));
  d.where = Locate(record, residual);

  // Samples with the baseline force and its rate, for the signatures.
  std::vector<model::effects::Sample> samples = record.samples;
  const std::vector<double> coefficients(baseline_parameters.begin(),
                                         baseline_parameters.begin() + baseline.degree + 1);
  const std::vector<double> slope = model::DifferentiatePolynomial(coefficients);
  for (auto& s : samples) {
    const double z = baseline.scaling.ToScaled(s.x);
    s.baseline = model::EvaluatePolynomial(coefficients, z);
    s.baseline_rate = model::EvaluatePolynomial(slope, z) / baseline.scaling.scale * s.rate;
  }
  Eigen::MatrixXd basis(n, baseline.degree + 1);
  for (int i = 0; i < n; ++i) {
    const double z = baseline.scaling.ToScaled(samples[i].x);
    double power = 1;
    for (int k = 0; k <= baseline.degree; ++k, power *= z) basis(i, k) = power;
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, baseline.degree + 1);
  Eigen::VectorXd r = Eigen::Map<const Eigen::VectorXd>(residual.data(), n);
  r -= q * (q.transpose() * r);

  for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
    model::effects::VisitEffect(kind, [&](auto effect) {
      using E = decltype(effect);
      SignatureCorrelation c;
      c.type = E::kType;
      c.signature = E::kSignatureName;
      c.applicable = E::Applicable(record.traits, nullptr);
      c.correlation = std::numeric_limits<double>::quiet_NaN();
      if (c.applicable) {
        Eigen::VectorXd g(n);
        double state[4] = {0, 0, 0, 0};
        for (int i = 0; i < n; ++i) g(i) = E::Signature(samples[i], record.traits, state);
        g -= q * (q.transpose() * g);
        const double gn = g.norm(), rn = r.norm();
        c.correlation = gn > 1e-12 * std::sqrt(n) * (g.cwiseAbs().maxCoeff() + 1e-300) && rn > 0
                            ? g.dot(r) / (gn * rn)
                            : 0.0;
      }
      d.correlations.push_back(c);
      return 0;
    });
  }
  return d;
}

}  // namespace qcar::fit
