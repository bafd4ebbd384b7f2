// The zero-phase low-pass and the decimation of fit/lowpass.h against their
// stated design (the Butterworth magnitude formula), and BuildRecord's use of
// them: the same filter on the output and on every signal the model sees.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "fit/differentiate.h"
#include "fit/identify.h"
#include "fit/lowpass.h"
#include "fit/record.h"

namespace qcar {
namespace {

constexpr double kPi = std::numbers::pi;

double DesignGain(int order, double cutoff, double f) {
  const double r = std::tan(kPi * f) / std::tan(kPi * cutoff);
  return 1 / std::sqrt(1 + std::pow(r, 2 * order));
}

// Least-squares amplitude of sin and cos at frequency f over [from, to).
void Project(const std::vector<double>& v, double f, int from, int to, double* sine, double* cosine) {
  double ss = 0, cc = 0, sc = 0, ys = 0, yc = 0;
  for (int i = from; i < to; ++i) {
    const double s = std::sin(2 * kPi * f * i), c = std::cos(2 * kPi * f * i);
    ss += s * s;
    cc += c * c;
    sc += s * c;
    ys += v[i] * s;
    yc += v[i] * c;
  }
  const double det = ss * cc - sc * sc;
  *sine = (ys * cc - yc * sc) / det;
  *cosine = (yc * ss - ys * sc) / det;
}

TEST(LowPass, ButterworthGainMatchesTheDesignFormula) {
  for (int order : {1, 2, 4, 5, 8}) {
    for (double cutoff : {0.004, 0.04, 0.1, 0.3}) {
      const fit::LowPassFilter filter = fit::ButterworthLowPass(order, cutoff);
      EXPECT_EQ(static_cast<int>(filter.sections.size()), (order + 1) / 2);
      EXPECT_NEAR(fit::Gain(filter, 0), 1, 1e-10);
      EXPECT_NEAR(fit::Gain(filter, cutoff), 1 / std::sqrt(2.0), 1e-9) << order << " " << cutoff;
      for (double ratio : {0.1, 0.5, 0.9, 1.5, 2.0}) {
        const double f = ratio * cutoff;
        if (f >= 0.5) continue;
        EXPECT_NEAR(fit::Gain(filter, f), DesignGain(order, cutoff, f), 1e-9) << order << " " << cutoff << " " << f;
      }
    }
  }
  EXPECT_THROW(fit::ButterworthLowPass(0, 0.1), std::invalid_argument);
  EXPECT_THROW(fit::ButterworthLowPass(4, 0.5), std::invalid_argument);
}

TEST(LowPass, FiltFiltHasTheSquaredGainAndNoPhase) {
  const int n = 20000, order = 4;
  const double cutoff = 0.05;
  const fit::LowPassFilter filter = fit::ButterworthLowPass(order, cutoff);
  for (double ratio : {0.25, 0.8, 1.0, 1.3, 2.0}) {
    const double f = ratio * cutoff;
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i) v[i] = std::sin(2 * kPi * f * i);
    const std::vector<double> out = fit::FiltFilt(filter, v);
    double sine = 0, cosine = 0;
    Project(out, f, n / 4, 3 * n / 4, &sine, &cosine);
    const double g = DesignGain(order, cutoff, f);
    EXPECT_NEAR(sine, g * g, 1e-4) << f;
    EXPECT_NEAR(cosine, 0, 1e-4) << f;  // zero phase
  }
}

TEST(LowPass, FiltFiltPassesConstantsAndRampsToTheEnds) {
  const fit::LowPassFilter filter = fit::ButterworthLowPass(8, 0.02);
  std::vector<double> c(3000, -1.75), v(3000);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = 2.5 - 0.01 * static_cast<double>(i);
  const std::vector<double> out_c = fit::FiltFilt(filter, c), out = fit::FiltFilt(filter, v);
  // A ramp is extended by odd reflection, but each pass starts from the
  // steady state of a constant, so a transient of less than 5e-3 of the ramp
  // step per sample is left at the ends.
  for (std::size_t i = 0; i < v.size(); ++i) {
    EXPECT_NEAR(out_c[i], c[i], 1e-12) << i;
    EXPECT_NEAR(out[i], v[i], 5e-5) << i;
  }
}

TEST(LowPass, DecimationFilterIsAsStated) {
  const fit::LowPassFilter filter = fit::DecimationFilter(10);
  EXPECT_EQ(filter.order, 8);
  EXPECT_DOUBLE_EQ(filter.cutoff, 0.04);  // 0.8 x the new Nyquist frequency 0.05
  const int n = 40000, k = 10;
  for (double f : {0.005, 0.02, 0.06, 0.08}) {
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i) v[i] = std::sin(2 * kPi * f * i);
    const std::vector<double> d = fit::Decimate(v, k);
    ASSERT_EQ(static_cast<int>(d.size()), n / k);
    // Decimated sample j is the filtered sample j k: project on the aliased
    // sinusoid at the original times.
    double ss = 0, ys = 0, cc = 0, yc = 0;
    for (int j = static_cast<int>(d.size()) / 4; j < 3 * static_cast<int>(d.size()) / 4; ++j) {
      const double s = std::sin(2 * kPi * f * j * k), c = std::cos(2 * kPi * f * j * k);
      ss += s * s;
      ys += d[j] * s;
      cc += c * c;
      yc += d[j] * c;
    }
    const double g = DesignGain(8, 0.04, f);
    EXPECT_NEAR(ys / ss, g * g, 2e-3) << f;
    EXPECT_NEAR(yc / cc, 0, 2e-3) << f;
  }
  EXPECT_EQ(fit::Decimate({1, 2, 3}, 1), (std::vector<double>{1, 2, 3}));
}

// Two segments (a gap in time), 1 kHz.
fit::RecordInput TwoSegmentInput(bool position) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kGeneric;
  in.input = position ? model::Dimension::kLength : model::Dimension::kLength;
  in.x_is_position = position;
  const double dt = 1e-3;
  for (int i = 0; i < 2003; ++i) {
    const double t = i < 1000 ? i * dt : 5 + (i - 1000) * dt;
    in.t.push_back(t);
    const double x = 0.01 * std::sin(2 * kPi * 1.7 * t) + 0.002 * std::sin(2 * kPi * 140 * t);
    in.x.push_back(x);
    in.y.push_back(50 * std::cos(2 * kPi * 0.9 * t) + 5 * std::sin(2 * kPi * 90 * t) + ((i * 7919) % 13) * 0.3);
  }
  return in;
}

std::vector<double> Slice(const std::vector<double>& v, int b, int e) { return {v.begin() + b, v.begin() + e}; }

TEST(LowPass, RecordDecimationFiltersOutputAndRegressorsIdentically) {
  fit::RecordInput in = TwoSegmentInput(false);
  in.y = in.x;  // the output is the input: after the same filter they stay equal
  for (double& y : in.y) y *= 3;
  fit::RecordOptions options;
  options.decimate = 4;
  const fit::Record r = fit::BuildRecord(in, options);
  ASSERT_EQ(r.size(), 250 + 251);  // ceil(1000 / 4) + ceil(1003 / 4)
  EXPECT_EQ(r.segment_starts, (std::vector<int>{0, 250}));
  for (int i = 0; i < r.size(); ++i) {
    EXPECT_NEAR(r.y[i], 3 * r.samples[i].x, 1e-12) << i;
    EXPECT_NEAR(r.samples[i].displacement, r.samples[i].x, 1e-15) << i;
  }
  EXPECT_NEAR(r.samples[1].t - r.samples[0].t, 4e-3, 1e-12);
  EXPECT_NEAR(r.samples[250].t, 5.0, 1e-12);
  EXPECT_TRUE(r.samples[250].segment_start);
  EXPECT_NEAR(r.traits.dt_median, 4e-3, 1e-12);
  // The rate is the Savitzky-Golay derivative at the original rate, then the
  // same decimation.
  const std::vector<double> rate =
      fit::Decimate(fit::SavitzkyGolay(Slice(in.x, 1000, 2003), 1e-3, 1, options.differentiator), 4);
  for (int j = 0; j < 251; ++j) EXPECT_NEAR(r.samples[250 + j].rate, rate[j], 1e-9) << j;
  const std::vector<double> y0 = fit::Decimate(Slice(in.y, 0, 1000), 4);
  for (int j = 0; j < 250; ++j) EXPECT_DOUBLE_EQ(r.y[j], y0[j]);
  // The held-out blocks are those of the decimated segments.
  EXPECT_EQ(r.role.size(), static_cast<std::size_t>(r.size()));
}

TEST(LowPass, RecordLowPassIsAppliedToPositionAndOutputAlike) {
  const fit::RecordInput in = TwoSegmentInput(true);
  fit::RecordOptions options;
  options.lowpass_hz = 100;
  options.lowpass_order = 4;
  options.differentiator = {3, 2};
  const fit::Record r = fit::BuildRecord(in, options);
  ASSERT_EQ(r.size(), 2003);
  const fit::LowPassFilter filter = fit::ButterworthLowPass(4, 0.1);
  for (int seg = 0; seg < 2; ++seg) {
    const int b = seg == 0 ? 0 : 1000, e = seg == 0 ? 1000 : 2003;
    const std::vector<double> q = fit::FiltFilt(filter, Slice(in.x, b, e));
    const std::vector<double> v = fit::SavitzkyGolay(q, 1e-3, 1, options.differentiator);
    const std::vector<double> y = fit::FiltFilt(filter, Slice(in.y, b, e));
    for (int i = b; i < e; ++i) {
      // (the second segment's step is its median, 1e-3 up to rounding)
      EXPECT_NEAR(r.samples[i].x, v[i - b], 1e-9) << i;
      EXPECT_NEAR(r.y[i], y[i - b], 1e-9) << i;
    }
  }
  // The 140 Hz ripple of the position is attenuated as designed (velocity
  // amplitude 2 pi 140 x 0.002 = 1.76 m/s before, |H|^2 = 0.0148 after).
  double peak = 0;
  for (int i = 200; i < 800; ++i) {
    const double smooth = 0.01 * 2 * kPi * 1.7 * std::cos(2 * kPi * 1.7 * i * 1e-3);
    peak = std::max(peak, std::abs(r.samples[i].x - smooth));
  }
  const double g = DesignGain(4, 0.1, 0.14);
  EXPECT_LT(peak, 1.2 * g * g * 2 * kPi * 140 * 0.002);
  EXPECT_GT(peak, 0.8 * g * g * 2 * kPi * 140 * 0.002);
}

TEST(LowPass, RecordRejectsACutoffAtOrAboveNyquistAndFilteringWithoutTime) {
  fit::RecordInput in = TwoSegmentInput(false);
  fit::RecordOptions options;
  options.lowpass_hz = 500;  // = half of 1 kHz
  EXPECT_THROW(fit::BuildRecord(in, options), std::invalid_argument);
  options.lowpass_hz = 0;
  options.decimate = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  options.decimate = 2;
  in.t.clear();
  EXPECT_THROW(fit::BuildRecord(in, options), std::invalid_argument);
}

TEST(LowPass, CentralDifferencesAreExactForQuadraticsInside) {
  std::vector<double> v;
  const double dt = 0.01;
  for (int i = 0; i < 50; ++i) v.push_back(1 + 2 * i * dt - 3 * (i * dt) * (i * dt));
  const std::vector<double> d1 = fit::CentralDifference(v, dt), d2 = fit::CentralDifference(d1, dt);
  for (int i = 1; i < 49; ++i) EXPECT_NEAR(d1[i], 2 - 6 * i * dt, 1e-10) << i;
  for (int i = 2; i < 48; ++i) EXPECT_NEAR(d2[i], -6, 1e-7) << i;
  EXPECT_NEAR(d1[0], (v[1] - v[0]) / dt, 1e-12);  // one-sided at the ends
  EXPECT_NEAR(d1[49], (v[49] - v[48]) / dt, 1e-12);
  EXPECT_EQ(fit::CentralDifference({4}, dt), (std::vector<double>{0}));
}

TEST(LowPass, RecordTrimsEveryEdgeBeforeDecimation) {
  fit::RecordInput in = TwoSegmentInput(true);
  fit::RecordOptions options;
  options.central_differences = true;
  options.trim_edges = 7;
  options.decimate = 3;
  const fit::Record r = fit::BuildRecord(in, options);
  ASSERT_EQ(r.size(), 329 + 330);  // ceil((1000 - 14) / 3) + ceil((1003 - 14) / 3)
  EXPECT_EQ(r.segment_starts, (std::vector<int>{0, 329}));
  EXPECT_NEAR(r.samples[0].t, 7e-3, 1e-12);
  EXPECT_NEAR(r.samples[329].t, 5 + 7e-3, 1e-9);
  const std::vector<double> v = fit::CentralDifference(Slice(in.x, 0, 1000), 1e-3);
  const std::vector<double> a = fit::CentralDifference(v, 1e-3);
  const std::vector<double> vd = fit::Decimate(Slice(v, 7, 993), 3), ad = fit::Decimate(Slice(a, 7, 993), 3);
  const std::vector<double> yd = fit::Decimate(Slice(in.y, 7, 993), 3);
  for (int j = 0; j < 329; ++j) {
    EXPECT_NEAR(r.samples[j].x, vd[j], 1e-12) << j;
    EXPECT_NEAR(r.samples[j].rate, ad[j], 1e-9) << j;
    EXPECT_DOUBLE_EQ(r.y[j], yd[j]) << j;
  }
  options.trim_edges = 500;  // the first segment (1000 samples) would be empty
  EXPECT_THROW(fit::BuildRecord(in, options), std::invalid_argument);
}

TEST(LowPass, RecordDecimatesTheSignOfTheFullRateMotionInParallel) {
  fit::RecordInput in = TwoSegmentInput(true);
  fit::RecordOptions options;
  options.central_differences = true;
  options.trim_edges = 7;
  const fit::Record plain = fit::BuildRecord(in, options);
  for (const auto& s : plain.samples) EXPECT_TRUE(std::isnan(s.motion_sign));  // not decimated: no column
  EXPECT_EQ(plain.traits.decimate, 1);
  options.decimate = 3;
  const fit::Record r = fit::BuildRecord(in, options);
  EXPECT_EQ(r.traits.decimate, 3);
  const std::vector<double> v = fit::CentralDifference(Slice(in.x, 0, 1000), 1e-3);
  std::vector<double> sign;
  for (double value : Slice(v, 7, 993)) sign.push_back(value > 0 ? 1.0 : (value < 0 ? -1.0 : 0.0));
  const std::vector<double> decimated = fit::Decimate(sign, 3);
  int smooth = 0;  // samples where the decimated sign is not +-1: near a crossing
  for (int j = 0; j < 329; ++j) {
    EXPECT_NEAR(r.samples[j].motion_sign, decimated[j], 1e-12) << j;
    if (std::abs(std::abs(r.samples[j].motion_sign) - 1) > 0.05) ++smooth;
  }
  EXPECT_GT(smooth, 0);
}

// A generated record with the benchmark's asymmetric law (EMPS, IDIM): force
// = M a + c1 v + k max(v, 0) + Fc sign(v) + c0 at 1 kHz, known exactly from
// an analytic position, plus white noise; decimated by 10. coulomb_sign, on
// the parallel-decimated sign, recovers the truth, and so the two Coulomb
// levels Fc+ = Fc + c0, Fc- = Fc - c0; coulomb_friction, on the decimated
// velocity, cannot follow the filtered step and fits worse.
TEST(LowPass, CoulombSignRecoversAsymmetricCoulombLevelsOnADecimatedRecord) {
  const double mass = 95, c1 = 200, k = -40, fc = 20, c0 = 1.5, sigma = 0.5, dt = 1e-3;
  fit::RecordInput in;
  in.component = model::ComponentKind::kGeneric;
  in.input = model::Dimension::kLength;
  in.x_is_position = true;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, sigma);
  for (int i = 0; i < 20000; ++i) {
    const double t = i * dt, w1 = 2 * kPi * 0.7, w2 = 2 * kPi * 2.3;
    in.t.push_back(t);
    in.x.push_back(0.02 * std::sin(w1 * t) + 0.005 * std::sin(w2 * t + 0.4));
    const double v = 0.02 * w1 * std::cos(w1 * t) + 0.005 * w2 * std::cos(w2 * t + 0.4);
    const double a = -0.02 * w1 * w1 * std::sin(w1 * t) - 0.005 * w2 * w2 * std::sin(w2 * t + 0.4);
    const double sign = v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
    in.y.push_back(mass * a + c1 * v + k * std::max(v, 0.0) + fc * sign + c0 + noise(rng));
  }
  fit::RecordOptions record_options;
  record_options.central_differences = true;
  record_options.trim_edges = 50;
  record_options.decimate = 10;
  const fit::Record record = fit::BuildRecord(in, record_options);
  const auto run = [&](const std::string& coulomb) {
    fit::IdentifyOptions options;
    options.baseline.max_degree = 1;
    options.allowed = {"rate_dependence", "asymmetry", coulomb};
    options.threads = 1;
    return fit::Identify(record, options);
  };
  const fit::IdentifySummary sharp = run("coulomb_sign");
  double fitted_fc = NAN, fitted_k = NAN, fitted_mass = NAN;
  for (const auto& e : sharp.effects_added) {
    if (e.type == "coulomb_sign") fitted_fc = e.values[0];
    if (e.type == "asymmetry") fitted_k = e.values[0];
    if (e.type == "rate_dependence") fitted_mass = e.values[0];
  }
  ASSERT_EQ(sharp.effects_added.size(), 3u);
  const double fitted_c0 = sharp.final_parameters[0];
  EXPECT_NEAR(fitted_fc + fitted_c0, fc + c0, 0.2);  // Fc+
  EXPECT_NEAR(fitted_fc - fitted_c0, fc - c0, 0.2);  // Fc-
  EXPECT_NEAR(fitted_k, k, 2.0);
  EXPECT_NEAR(fitted_mass, mass, 0.5);
  // The decimation filter passes 0.08 of the white noise's band: the residual
  // is that noise, sigma sqrt(0.08) = 0.14 N.
  EXPECT_LT(sharp.final.fit.rmse, 1.3 * sigma * std::sqrt(0.08));
  const fit::IdentifySummary smooth = run("coulomb_friction");
  EXPECT_GT(smooth.final.fit.rmse, 2 * sharp.final.fit.rmse);
}

}  // namespace
}  // namespace qcar
