// The pieces of the identification loop, each against an independent truth:
// every effect's autodiff Jacobian against central differences, the effects'
// discrete recursions against closed-form solutions, the Savitzky-Golay
// differentiator on analytic signals, the Ljung-Box test's size and power,
// segment detection, the joint fit recovering known parameters, and the
// input-shape null that a drift must survive.

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <random>

#include "fit/confound.h"
#include "fit/differentiate.h"
#include "fit/diagnostics.h"
#include "fit/effect_model.h"
#include "fit/joint_fit.h"
#include "fit/record.h"
#include "model/effects/registry.h"
#include "tests/fit/difference_test_util.h"

namespace qcar {
namespace {

using model::effects::Sample;
constexpr double kPi = std::numbers::pi;

// A damper-like sequence of samples: v = A w cos(w t), with gaps.
std::vector<Sample> DamperSamples(int n, double dt) {
  std::vector<Sample> samples(n);
  for (int i = 0; i < n; ++i) {
    const double t = i * dt, w = 2 * kPi * 1.3;
    Sample& s = samples[i];
    s.t = t;
    s.segment_start = i == 0 || i == n / 2;
    s.dt = s.segment_start ? 0 : dt;
    s.x = 0.05 * w * std::cos(w * t) + 0.01;
    s.rate = -0.05 * w * w * std::sin(w * t);
    s.motion = s.x;
    s.motion_previous = i == 0 || s.segment_start ? s.x : samples[i - 1].x;
    s.displacement = 0.05 * std::sin(w * t);
  }
  return samples;
}

model::effects::RecordTraits DamperTraits() {
  model::effects::RecordTraits r;
  r.component = model::ComponentKind::kDamper;
  r.input = model::Dimension::kVelocity;
  r.has_time = r.has_motion = r.has_displacement = true;
  r.x_min = -0.4;
  r.x_max = 0.42;
  r.motion_scale = 0.42;
  r.rate_scale = 3.3;
  r.displacement_scale = 0.05;
  r.y_min = -900;
  r.y_max = 1000;
  r.t_min = 0;
  r.t_max = 2;
  r.dt_median = 0.005;
  return r;
}

// Parameters strictly inside each effect's box, away from kinks.
std::vector<double> InteriorParameters(const fit::EffectInstance& e) {
  std::vector<double> p;
  for (const auto& spec : e.parameters) {
    const bool logarithmic = spec.lower > 0 && spec.upper > 100 * spec.lower;
    p.push_back(logarithmic ? std::sqrt(spec.lower * spec.upper) : spec.lower + 0.37 * (spec.upper - spec.lower));
  }
  return p;
}

// Predict's derivative of every force in each parameter, on a Jet of N
// seeded 0..k-1, against central differences of the double-valued
// prediction with a relative step of 1e-6 or 1e-5 (tests/fit/
// difference_test_util.h); the force must depend on each
// parameter from `first_dependent` on.
template <int N>
void ExpectJetMatchesCentralDifferences(const fit::ModelStructure& m, const std::vector<double>& q,
                                        const std::vector<Sample>& samples, const double* schedule,
                                        int first_dependent) {
  const int k = static_cast<int>(q.size());
  using Jet = ceres::Jet<double, N>;
  ASSERT_LE(k, N);
  std::vector<Jet> jq(k);
  for (int j = 0; j < k; ++j) jq[j] = Jet(q[j], j);
  std::vector<Jet> out(samples.size());
  fit::Predict(m, jq.data(), samples, out.data(), schedule);
  for (int j = 0; j < k; ++j) {
    double scale = 0;
    const auto check = testing_differences::AtTheBetterStep(q[j], [&](double h) {
      std::vector<double> plus = q, minus = q;
      plus[j] += h;
      minus[j] -= h;
      const auto fp = fit::PredictAll(m, plus, samples, schedule), fm = fit::PredictAll(m, minus, samples, schedule);
      double worst = 0;
      scale = 0;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        const double numeric = (fp[i] - fm[i]) / (2 * h);
        worst = std::max(worst, std::abs(numeric - out[i].v[j]));
        scale = std::max(scale, std::abs(numeric));
      }
      return testing_differences::DifferenceCheck{worst, 1e-5 * scale + 1e-9};
    });
    EXPECT_LE(check.worst, check.bound) << "parameter " << j;
    if (j >= first_dependent) {
      EXPECT_GT(scale, 0) << "the force does not depend on parameter " << j;
    }
  }
}

// For each effect, the autodiff derivative of every predicted force with
// respect to every parameter (polynomial and effect) matches central
// differences with a relative step of 1e-6 or 1e-5.
TEST(EffectJacobians, AutodiffMatchesCentralDifferences) {
  const auto samples = DamperSamples(400, 0.005);
  model::effects::RecordTraits traits = DamperTraits();
  // Let the length-only effects run on these samples too.
  traits.input = model::Dimension::kLength;
  for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
    SCOPED_TRACE(model::effects::EffectTypeName(kind));
    fit::ModelStructure m;
    m.degree = 2;
    m.scaling = {0.0, 0.5};
    m.effects = {fit::MakeEffectInstance(kind, traits)};
    std::vector<double> p = {30, 1200, 150};
    const std::vector<double> effect = InteriorParameters(m.effects[0]);
    p.insert(p.end(), effect.begin(), effect.end());
    if (m.effects[0].type() == "lift_off") {
      p.back() = -200;  // the floor cuts the law
    }
    if (m.effects[0].type() == "bump_stop") {
      p[4] = 0.1;  // threshold inside the data
    }

    ExpectJetMatchesCentralDifferences<12>(m, p, samples, nullptr, 3);  // the effect's parameters from 3 on
  }
}

// Each additive effect scheduled on a voltage-like input, with and without
// the input's lag: on a Jet of 20 (where the effect's sensitivities are
// carried on a Jet of its own, fit/effect_model.h) the derivative of every
// predicted force with respect to every parameter (the polynomial, tau_s,
// both ends of the effect) matches central differences of the double-valued
// prediction with a relative step of 1e-6 or 1e-5.
TEST(EffectJacobians, ScheduledAdditiveEffectsMatchCentralDifferences) {
  const auto samples = DamperSamples(400, 0.005);
  std::vector<double> voltage(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) voltage[i] = 1.2 + 1.1 * std::sin(2 * kPi * 0.7 * samples[i].t);
  model::effects::RecordTraits traits = DamperTraits();
  traits.input = model::Dimension::kLength;
  int checked = 0;
  for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
    fit::ModelStructure plain;
    plain.degree = 2;
    plain.scaling = {0.0, 0.5};
    plain.effects = {fit::MakeEffectInstance(kind, traits)};
    if (plain.effects[0].stage() != model::effects::Stage::kAdditive || plain.effects[0].parameters.size() > 4) continue;
    std::vector<double> p = {30, 1200, 150};
    const std::vector<double> effect = InteriorParameters(plain.effects[0]);
    p.insert(p.end(), effect.begin(), effect.end());
    if (plain.effects[0].type() == "bump_stop") p[4] = 0.1;  // threshold inside the data
    fit::ModelStructure scheduled;
    p = fit::ScheduleEffect(plain, p, 0, 0.0, 2.5, "voltage", "V", &scheduled);
    // The high end away from the low one, inside the box.
    const auto& specs = scheduled.effects[0].parameters;
    const int count = scheduled.effects[0].EffectParameterCount();
    for (int j = 0; j < count; ++j) {
      const auto& spec = specs[static_cast<std::size_t>(count + j)];
      double& high = p[static_cast<std::size_t>(3 + count + j)];
      const bool logarithmic = spec.lower > 0 && spec.upper > 100 * spec.lower;
      high = logarithmic ? high * std::pow(spec.upper / spec.lower, 0.1) : high + 0.21 * (spec.upper - spec.lower);
    }
    for (bool lagged : {false, true}) {
      SCOPED_TRACE(model::effects::EffectTypeName(kind) + (lagged ? " with the input lagged" : ""));
      fit::ModelStructure m = scheduled;
      std::vector<double> q = p;
      if (lagged) q = fit::LagSchedule(scheduled, p, 0.05, 1e-3, 1.0, &m);
      ExpectJetMatchesCentralDifferences<20>(m, q, samples, voltage.data(), 0);
      ++checked;
    }
  }
  EXPECT_GE(checked, 2 * 4);  // Bouc-Wen, hysteresis, friction and rate_dependence at least, each both ways
}

// lag: a step of the static force relaxes as 1 - exp(-t / tau).
TEST(EffectRecursions, LagStepResponseIsExponential) {
  fit::ModelStructure m;
  m.degree = 0;
  model::effects::RecordTraits traits = DamperTraits();
  m.effects = {fit::MakeEffectInstance(*model::effects::FindEffectType("lag"), traits)};
  // Constant static force 0 for the first sample, then 100 N: use the
  // polynomial's constant and let the input jump through a degree-1 law.
  m.degree = 1;
  m.scaling = {0, 1};
  std::vector<Sample> samples(200);
  const double dt = 0.001, tau = 0.02;
  for (int i = 0; i < 200; ++i) {
    samples[i].segment_start = i == 0;
    samples[i].dt = i == 0 ? 0 : dt;
    samples[i].x = i == 0 ? 0.0 : 1.0;
  }
  const auto f = fit::PredictAll(m, {0.0, 100.0, tau}, samples);
  // First-order hold: the input ramps from 0 to 1 over the first step, so
  // the response is that of a ramp then a constant.
  for (int i = 1; i < 200; ++i) {
    const double t = i * dt;
    const double ramp_end = 100 * (1 - tau / dt * (1 - std::exp(-dt / tau)));  // at t = dt
    const double expected = 100 + (ramp_end - 100) * std::exp(-(t - dt) / tau);
    EXPECT_NEAR(f[i], expected, 1e-9 * 100) << i;
  }
}

// hysteresis: at constant velocity z = 1 - exp(-rho x) from z = 0.
TEST(EffectRecursions, DahlStateRisesExponentiallyInDistance) {
  fit::ModelStructure m;
  m.degree = 0;
  m.effects = {fit::MakeEffectInstance(*model::effects::FindEffectType("hysteresis"), DamperTraits())};
  const double v = 0.2, dt = 0.002, rho = 60;
  std::vector<Sample> samples(300);
  for (int i = 0; i < 300; ++i) {
    samples[i].segment_start = i == 0;
    samples[i].dt = i == 0 ? 0 : dt;
    samples[i].x = samples[i].motion = samples[i].motion_previous = v;
  }
  const auto f = fit::PredictAll(m, {0.0, 50.0, rho}, samples);
  for (int i = 0; i < 300; ++i) {
    EXPECT_NEAR(f[i], 50 * (1 - std::exp(-rho * v * i * dt)), 1e-10);
  }
}

// Savitzky-Golay: the accuracy stated in fit/differentiate.h.
TEST(SavitzkyGolay, DerivativesOfASineMatchTheStatedAccuracy) {
  const int per_period = 100;
  const double f = 2.0, dt = 1.0 / (f * per_period), w = 2 * kPi * f;
  std::vector<double> y(450);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = std::sin(w * static_cast<double>(i) * dt);
  const fit::SavitzkyGolayOptions options{11, 3};
  const auto d1 = fit::SavitzkyGolay(y, dt, 1, options), d2 = fit::SavitzkyGolay(y, dt, 2, options);
  double e1 = 0, e2 = 0, end1 = 0, end2 = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double t = static_cast<double>(i) * dt;
    const double a = std::abs(d1[i] - w * std::cos(w * t)) / w;
    const double b = std::abs(d2[i] + w * w * std::sin(w * t)) / (w * w);
    const bool interior = i >= 5 && i + 5 < y.size();
    (interior ? e1 : end1) = std::max(interior ? e1 : end1, a);
    (interior ? e2 : end2) = std::max(interior ? e2 : end2, b);
  }
  if (std::getenv("QCAR_VERBOSE")) std::cout << e1 << " " << e2 << " " << end1 << " " << end2 << "\n";
  EXPECT_LT(e1, 5e-5);
  EXPECT_LT(e2, 1e-2);
  EXPECT_LT(end1, 1e-3);
  EXPECT_LT(end2, 1.5e-2);
}

TEST(SavitzkyGolay, PolynomialsUpToTheOrderAreExact) {
  std::vector<double> y(40);
  const double dt = 0.01;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double t = static_cast<double>(i) * dt;
    y[i] = 2 - 3 * t + 4 * t * t - 5 * t * t * t;
  }
  const auto d1 = fit::SavitzkyGolay(y, dt, 1, {9, 3}), d2 = fit::SavitzkyGolay(y, dt, 2, {9, 3});
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double t = static_cast<double>(i) * dt;
    EXPECT_NEAR(d1[i], -3 + 8 * t - 15 * t * t, 1e-9);
    EXPECT_NEAR(d2[i], 8 - 30 * t, 1e-6);
  }
}

TEST(SavitzkyGolay, NoiseGainMatchesTheStatedFactor) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1);
  std::vector<double> y(20000);
  for (double& v : y) v = noise(rng);
  const int window = 11;
  const auto d1 = fit::SavitzkyGolay(y, 1.0, 1, {window, 3});
  double sum = 0;
  for (std::size_t i = window; i + window < y.size(); ++i) sum += d1[i] * d1[i];
  const double measured = std::sqrt(sum / static_cast<double>(y.size() - 2 * window));
  // The stated rule of thumb sqrt(12 / W^3) (exact for order 1 and 2); order 3 amplifies more.
  const double stated = std::sqrt(12.0 / (window * window * window));
  EXPECT_GT(measured, stated);
  EXPECT_LT(measured, 3 * stated);
}

TEST(LjungBox, WhiteNoisePassesAndAnAr1Fails) {
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 1);
  int rejected = 0;
  const int trials = 200;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<double> r(1000);
    for (double& v : r) v = noise(rng);
    rejected += fit::LjungBox(r, {0}, {20, 0.05}).white ? 0 : 1;
  }
  // Size: about 5 % at level 0.05 (binomial 99.9 % band for 200 trials: 1..22).
  EXPECT_GE(rejected, 1);
  EXPECT_LE(rejected, 22);
  std::vector<double> ar(1000);
  double previous = 0;
  for (double& v : ar) previous = v = 0.3 * previous + noise(rng);
  const auto test = fit::LjungBox(ar, {0}, {20, 0.01});
  EXPECT_FALSE(test.white);
  EXPECT_LT(test.p_value, 1e-6);
}

TEST(Record, SegmentsComeFromGapsAndRestartsInTime) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  for (int seg = 0; seg < 3; ++seg) {
    for (int i = 0; i < 50; ++i) {
      // segment 1 starts after a gap, segment 2 restarts the clock
      in.t.push_back(seg == 2 ? i * 0.01 : seg * 1.0 + i * 0.01);
      in.x.push_back(std::sin(i * 0.1));
      in.y.push_back(std::cos(i * 0.1));
    }
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  EXPECT_EQ(record.segment_starts, (std::vector<int>{0, 50, 100}));
  // One contiguous select block and one test block per segment, each a
  // fifth of it, the test block last.
  for (auto role : {fit::RowRole::kSelect, fit::RowRole::kTest}) {
    for (int seg = 0; seg < 3; ++seg) {
      int held = 0, runs = 0;
      for (int i = seg * 50; i < seg * 50 + 50; ++i) {
        held += record.role[i] == role;
        runs += record.role[i] == role && (i == seg * 50 || record.role[i - 1] != role) ? 1 : 0;
      }
      EXPECT_EQ(held, 10);
      EXPECT_EQ(runs, 1);
    }
  }
  for (int seg = 0; seg < 3; ++seg) EXPECT_EQ(record.role[seg * 50 + 49], fit::RowRole::kTest);
}

// The selection folds (identify's K-fold cross-validation): with the
// default 5 blocks, 4 folds; each holds out one contiguous block of every
// segment (a fifth of it), never a test row; every non-test row is held out
// by exactly one fold and fitted on by the others; fold 0 is the select rows.
TEST(Record, SelectionFoldsHoldOutEveryNonTestBlockOnce) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  for (int seg = 0; seg < 3; ++seg) {
    for (int i = 0; i < 50; ++i) {
      in.t.push_back(seg * 1.0 + i * 0.01);
      in.x.push_back(std::sin(i * 0.1));
      in.y.push_back(std::cos(i * 0.1));
    }
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  const std::vector<fit::Record::Fold> folds = record.Folds();
  ASSERT_EQ(folds.size(), 4u);
  EXPECT_EQ(folds[0].held_out, record.SelectRows());
  std::vector<int> times_held(150, 0);
  for (const auto& fold : folds) {
    EXPECT_EQ(fold.fit.size() + fold.held_out.size(), 120u);
    for (int seg = 0; seg < 3; ++seg) {
      int held = 0, runs = 0;
      for (int r : fold.held_out) {
        if (r / 50 != seg) continue;
        ++held;
        runs += (r == seg * 50 || std::find(fold.held_out.begin(), fold.held_out.end(), r - 1) == fold.held_out.end());
      }
      EXPECT_EQ(held, 10);
      EXPECT_EQ(runs, 1);
    }
    for (int r : fold.held_out) {
      EXPECT_NE(record.role[r], fit::RowRole::kTest);
      EXPECT_EQ(std::find(fold.fit.begin(), fold.fit.end(), r), fold.fit.end());
      ++times_held[r];
    }
    for (int r : fold.fit) EXPECT_NE(record.role[r], fit::RowRole::kTest);
  }
  for (int r = 0; r < 150; ++r) EXPECT_EQ(times_held[r], record.role[r] == fit::RowRole::kTest ? 0 : 1) << r;
  // A thinned copy keeps them.
  const fit::Record thin = fit::ThinnedCopy(record, 75);
  ASSERT_EQ(thin.Folds().size(), 4u);
  EXPECT_EQ(thin.Folds()[0].held_out, thin.SelectRows());
}

TEST(Record, SplitIsTimeOrderedOverTheWholeRecord) {
  fit::RecordInput in;
  in.input = model::Dimension::kVelocity;
  for (int i = 0; i < 200; ++i) {
    in.t.push_back(i < 100 ? i * 0.01 : 5 + i * 0.01);  // two segments
    in.x.push_back(std::sin(i * 0.1));
    in.y.push_back(std::cos(i * 0.1));
  }
  fit::RecordOptions options;
  options.split = {0.7, 0.15, 0.15};
  const fit::Record record = fit::BuildRecord(in, options);
  ASSERT_EQ(record.segment_starts.size(), 2u);
  EXPECT_EQ(record.FitRows().size(), 140u);
  EXPECT_EQ(record.SelectRows().size(), 30u);
  EXPECT_EQ(record.TestRows().size(), 30u);
  EXPECT_EQ(record.SelectRows().front(), 140);
  EXPECT_EQ(record.TestRows().front(), 170);
  EXPECT_EQ(record.TestRows().back(), 199);
  // One selection fold: the select rows, fitted on the fit rows.
  ASSERT_EQ(record.Folds().size(), 1u);
  EXPECT_EQ(record.Folds()[0].held_out, record.SelectRows());
  EXPECT_EQ(record.Folds()[0].fit, record.FitRows());
  // Fractions that do not sum to 1, or no select rows, are refused.
  options.split = {0.7, 0.2, 0.2};
  EXPECT_THROW(fit::BuildRecord(in, options), std::invalid_argument);
  options.split = {0.9, 0, 0.1};
  EXPECT_THROW(fit::BuildRecord(in, options), std::invalid_argument);
}

// The initializer and the joint fit together recover known parameters from
// noise-free data, starting from the polynomial alone.
TEST(JointFit, InitializerAndJointFitRecoverCoulombAndPolynomial) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  for (int i = 0; i < 600; ++i) {
    const double t = i * 0.005, v = 0.3 * std::cos(2 * kPi * t);
    in.t.push_back(t);
    in.x.push_back(v);
    in.y.push_back(5 + 1000 * v + 300 * v * v + 40 * std::tanh(v / 0.02));
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  fit::ModelStructure m;
  m.degree = 2;
  m.scaling = {0, 1};
  const auto start = fit::InitializeEffect(*model::effects::FindEffectType("coulomb_friction"), m,
                                           {0, 800, 0}, record, record.AllRows(), fit::JointFitOptions{});
  m.effects = {start.instance};
  const auto fitted = fit::FitJointly(m, record, record.AllRows(), start.parameters, fit::JointFitOptions{});
  ASSERT_TRUE(fitted.usable) << fitted.report;
  const std::vector<double> truth = {5, 1000, 300, 40, 0.02};
  for (std::size_t j = 0; j < truth.size(); ++j) EXPECT_NEAR(fitted.parameters[j], truth[j], 1e-4 * std::abs(truth[j])) << j;
}

// A robust loss keeps gross outliers from pulling the fit.
TEST(JointFit, HuberLossResistsOutliers) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kSpring;
  in.input = model::Dimension::kLength;
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, 1);
  for (int i = 0; i < 500; ++i) {
    const double x = 0.001 * i;
    in.x.push_back(x);
    in.y.push_back(20000 * x + noise(rng) + (i % 25 == 0 ? 300 : 0));
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  fit::ModelStructure m;
  m.degree = 1;
  m.scaling = {0.25, 0.25};
  fit::JointFitOptions squared, huber;
  huber.loss = fit::RobustLoss::kHuber;
  huber.loss_scale = 2;
  const auto a = fit::FitJointly(m, record, record.AllRows(), {0, 0}, squared);
  const auto b = fit::FitJointly(m, record, record.AllRows(), {0, 0}, huber);
  // Slope in N/m: the scaled slope over the scale.
  EXPECT_GT(std::abs(a.parameters[0] - 5000), 5);  // the outliers shift the level by ~12 N
  EXPECT_NEAR(b.parameters[0], 5000, 1.0);
  EXPECT_NEAR(b.parameters[1] / 0.25, 20000, 40);
}

// Four segments at rising amplitude, one after the other: a residual that is
// a function of the input alone correlates with time through the amplitude.
// The naive regression on (t - t_ref) x takes it as a trend; the input-shape
// null must not, and must keep a real trend.
TEST(InputShapeNull, ShapeConfoundedWithTimeIsRefusedAndARealTrendKept) {
  constexpr int kPerSegment = 2000;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 1.0);
  std::vector<double> x, t, shape, trend, regressor;
  std::vector<int> rows;
  for (int segment = 0; segment < 4; ++segment) {
    const double amplitude = 0.25 * (segment + 1);
    for (int i = 0; i < kPerSegment; ++i) {
      const double time = segment * 10 + 10.0 * i / kPerSegment;
      const double v = amplitude * std::sin(2 * kPi * 1.1 * time);
      rows.push_back(static_cast<int>(x.size()));
      x.push_back(v);
      t.push_back(time);
      regressor.push_back((time - 20) * v);
      shape.push_back(8 * v * std::abs(v) - 5 * v + noise(rng));  // memoryless, not linear in v
      // A real scale drift; at 0.02 /s even the naive gain was 69, too weak to test with.
      trend.push_back(0.1 * (time - 20) * v + noise(rng));
    }
  }
  // The naive one-regressor gain, written here from the definition: n ln(SSE0 / SSE1) - ln n.
  auto naive = [&](const std::vector<double>& r) {
    double rr = 0, gr = 0, gg = 0;
    for (int i : rows) rr += r[i] * r[i], gr += regressor[i] * r[i], gg += regressor[i] * regressor[i];
    const double n = static_cast<double>(rows.size());
    return n * std::log(rr / (rr - gr * gr / gg)) - std::log(n);
  };
  const double naive_shape = naive(shape);
  ASSERT_GT(naive_shape, 100) << "the generator must make the confound strong";
  const fit::InputShapeNull shape_null = fit::GainBeyondInputShape(x, shape, regressor, rows);
  EXPECT_EQ(shape_null.bins, 64);
  EXPECT_LT(shape_null.delta_bic, 10) << "naive gain " << naive_shape;
  const fit::InputShapeNull trend_null = fit::GainBeyondInputShape(x, trend, regressor, rows);
  EXPECT_GT(trend_null.delta_bic, 100) << "naive gain " << naive(trend);
  // Few rows: at least 20 per bin.
  const std::vector<int> few(rows.begin(), rows.begin() + 100);
  EXPECT_EQ(fit::GainBeyondInputShape(x, shape, regressor, few).bins, 5);
}

}  // namespace
}  // namespace qcar
