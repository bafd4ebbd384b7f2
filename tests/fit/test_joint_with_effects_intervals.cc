// Standard errors and 95 % intervals of the joint law with the loop's
// effects (fit/joint_with_effects.h; issue 12, item 2), on damper records
// generated with a known truth (tests/fit/joint_test_util.h):
//   F = 1500 v + 20000 d + 60000 d v + 40 tanh(v / 0.02) + N(0, 5 N).
// The truth in the reported parameters is worked out here from the formula
// and the law's scaling: with v = cv + sv zv, d = cd + sd zd,
//   pure part (no zd):  c0 = 20000 cd, c1 = 1500 + 60000 cd, c2.. = 0 (raw SI);
//   joint monomials:    zd: 20000 sd + 60000 sd cv, zv zd: 60000 sd sv, others 0;
//   coulomb_friction:   force 40 N, smoothing_velocity 0.02 m/s.
// The Jacobian check writes the combined law's force out here (PredictAll
// for the one-input law, the monomials from model/joint_law.h's formula)
// and differentiates it by central differences.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "fit/identify.h"
#include "fit/identify_joint.h"
#include "fit/joint_law_fit.h"
#include "fit/joint_with_effects.h"
#include "fit/linear_terms.h"
#include "fit/record.h"
#include "fit/uncertainty.h"
#include "tests/fit/joint_test_util.h"

namespace qcar::fit {
namespace {

constexpr double kSigma = 5.0, kCross = 60000, kFriction = 40, kSmoothing = 0.02;

IdentifyOptions LoopOptions() {
  IdentifyOptions o;
  o.allowed = {"coulomb_friction", "position_dependence"};
  o.threads = 1;
  return o;
}

JointWithEffects Combined(unsigned seed, Record* record_out = nullptr) {
  const Record record = testing_joint::TwoToneDamperRecord(kCross, kFriction, kSigma, seed);
  const IdentifyOptions options = LoopOptions();
  const IdentifySummary loop = Identify(record, options);
  JointLawOptions joint;
  joint.roles = {"displacement"};
  JointWithEffects w = IdentifyJointLaw(record, nullptr, loop, joint, options).with_effects;
  if (record_out) *record_out = record;
  return w;
}

// The truth of every reported parameter, by name, in the law's scaling.
double TruthOf(const std::string& name, const model::JointLaw& law) {
  const model::JointRegressor& rv = law.regressors[0];
  const model::JointRegressor& rd = law.regressors[1];
  if (name == "coulomb_friction.force") return kFriction;
  if (name == "coulomb_friction.smoothing_velocity") return kSmoothing;
  if (name == "c0") return 20000 * rd.center;
  if (name == "c1") return 1500 + kCross * rd.center;
  if (name.size() >= 2 && name[0] == 'c' && std::isdigit(static_cast<unsigned char>(name[1]))) return 0;  // c2 ..
  if (name == "joint d^1") return 20000 * rd.scale + kCross * rd.scale * rv.center;
  if (name == "joint v^1 d^1") return kCross * rd.scale * rv.scale;
  if (name.rfind("joint ", 0) == 0) return 0;
  ADD_FAILURE() << "no truth for " << name;
  return std::nan("");
}

// The monomial prod_k z_k^e_k at sample s, from model/joint_law.h's formula.
double Monomial(const model::JointLaw& law, std::size_t m, const model::effects::Sample& s) {
  double v = 1;
  for (std::size_t k = 0; k < law.regressors.size(); ++k) {
    const model::JointRegressor& r = law.regressors[k];
    const double raw = r.role == "displacement" ? s.displacement : s.motion;
    v *= std::pow((raw - r.center) / r.scale, law.monomials[m][k]);
  }
  return v;
}

// Every parameter gets a finite standard error and an interval around its
// value; the correlation is symmetric with a unit diagonal; the order is
// the pure part, the effect, the joint monomials; the joint law's
// stderr_scaled and ci95 are those entries.
TEST(JointLawWithEffectsIntervals, EveryParameterHasAStandardErrorAndTheCorrelationIsSymmetric) {
  const JointWithEffects w = Combined(7);
  ASSERT_TRUE(w.chosen) << w.reason;
  const ParameterUncertainty& u = w.uncertainty;
  const int d = w.structure.degree;
  const std::size_t q = w.law.monomials.size();
  ASSERT_EQ(static_cast<int>(u.parameters.size()), w.parameter_count);
  EXPECT_EQ(u.parameters[0].name, "c0");
  EXPECT_EQ(u.parameters[static_cast<std::size_t>(d)].name, std::string("c").append(std::to_string(d)));
  EXPECT_EQ(u.parameters[static_cast<std::size_t>(d) + 1].name, "coulomb_friction.force");
  EXPECT_EQ(u.parameters[u.parameters.size() - q].name.rfind("joint ", 0), 0u);
  for (const ParameterEstimate& p : u.parameters) {
    EXPECT_TRUE(std::isfinite(p.stderr_si) && p.stderr_si > 0) << p.name;
    EXPECT_LT(p.interval[0], p.value) << p.name;
    EXPECT_GT(p.interval[1], p.value) << p.name;
  }
  const std::size_t k = u.parameters.size();
  ASSERT_EQ(u.correlation.size(), k);
  for (std::size_t i = 0; i < k; ++i) {
    ASSERT_EQ(u.correlation[i].size(), k);
    EXPECT_DOUBLE_EQ(u.correlation[i][i], 1.0);
    for (std::size_t j = 0; j < k; ++j) {
      EXPECT_TRUE(std::abs(u.correlation[i][j]) <= 1 + 1e-12) << i << " " << j;
      EXPECT_NEAR(u.correlation[i][j], u.correlation[j][i], 1e-12) << i << " " << j;
    }
  }
  ASSERT_EQ(w.law.stderr_scaled.size(), q);
  for (std::size_t m = 0; m < q; ++m) {
    EXPECT_EQ(w.law.stderr_scaled[m], u.parameters[k - q + m].stderr_si);
    EXPECT_EQ(w.law.ci95[m], u.parameters[k - q + m].interval);
  }
  EXPECT_NE(u.method.find("Newey-West"), std::string::npos) << u.method;
}

// The combined Jacobian (the law's columns from the sweep, the monomials'
// as linear terms) against central differences of the force written out
// here: the classical covariance sigma^2 (J^T J)^-1 and the Newey-West
// sandwich with the bandwidth the estimate chose, dense, on all rows of the
// record (one segment), within 1e-5 relative (the differences' error).
TEST(JointLawWithEffectsIntervals, JacobianMatchesCentralDifferencesOfTheCombinedForce) {
  Record record;
  const JointWithEffects w = Combined(7, &record);
  ASSERT_TRUE(w.tried) << w.reason;
  const std::size_t q = w.law.monomials.size();
  const int k_law = w.structure.ParameterCount();
  const int k = k_law + static_cast<int>(q);
  std::vector<double> theta = w.parameters;
  theta.insert(theta.end(), w.law.scaled_coefficients.begin(), w.law.scaled_coefficients.end());
  const auto force = [&](const std::vector<double>& x) {
    std::vector<double> f = PredictAll(w.structure, std::vector<double>(x.begin(), x.begin() + k_law),
                                       record.samples, record.Schedule());
    for (std::size_t s = 0; s < f.size(); ++s) {
      for (std::size_t m = 0; m < q; ++m) f[s] += x[static_cast<std::size_t>(k_law) + m] * Monomial(w.law, m, record.samples[s]);
    }
    return f;
  };
  const std::vector<int> rows = record.AllRows();
  const int n = static_cast<int>(rows.size());
  const std::vector<double> f0 = force(theta);
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) e(i) = record.y[rows[i]] - f0[rows[i]];
  Eigen::MatrixXd jacobian(n, k);
  for (int j = 0; j < k; ++j) {
    const double h = 1e-6 * std::max(std::abs(theta[j]), 1e-3);
    std::vector<double> plus = theta, minus = theta;
    plus[j] += h;
    minus[j] -= h;
    const std::vector<double> fp = force(plus), fm = force(minus);
    for (int i = 0; i < n; ++i) jacobian(i, j) = -(fp[rows[i]] - fm[rows[i]]) / (2 * h);
  }
  LinearTerms terms;
  for (std::size_t m = 0; m < q; ++m) {
    terms.names.push_back(std::string("m").append(std::to_string(m)));
    terms.units.push_back("N");
  }
  terms.values = w.law.scaled_coefficients;
  for (const auto& s : record.samples) {
    for (std::size_t m = 0; m < q; ++m) terms.columns.push_back(Monomial(w.law, m, s));
  }
  Eigen::VectorXd scale(k);
  for (int j = 0; j < k; ++j) scale(j) = 1 / jacobian.col(j).norm();
  const Eigen::MatrixXd scaled = jacobian * scale.asDiagonal();
  const Eigen::MatrixXd bread = (scaled.transpose() * scaled).inverse();
  for (bool autocorrelation : {false, true}) {
    SCOPED_TRACE(autocorrelation);
    UncertaintyOptions options;
    options.autocorrelation = autocorrelation;
    const ParameterUncertainty u =
        EstimateUncertaintyWithLinearTerms(w.structure, w.parameters, record, rows, options, terms);
    ASSERT_EQ(static_cast<int>(u.parameters.size()), k);
    Eigen::MatrixXd covariance;
    if (autocorrelation) {
      const int lags = u.bandwidth;
      Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(k, k);
      for (int i = 0; i < n; ++i) {
        for (int lag = 0; lag <= lags && lag <= i; ++lag) {
          const Eigen::MatrixXd term = e(i) * e(i - lag) * scaled.row(i).transpose() * scaled.row(i - lag);
          meat += lag == 0 ? term : (1 - lag / (lags + 1.0)) * (term + term.transpose());
        }
      }
      covariance = static_cast<double>(n) / (n - k) * bread * meat * bread;
    } else {
      EXPECT_EQ(u.bandwidth, 0);
      covariance = e.squaredNorm() / (n - k) * bread;
    }
    covariance = scale.asDiagonal() * covariance * scale.asDiagonal();
    // The effect's and the monomials' standard errors are of the values fitted (the polynomial is reported raw).
    for (int j = w.structure.degree + 1; j < k; ++j) {
      const double expected = std::sqrt(covariance(j, j));
      EXPECT_NEAR(u.parameters[j].stderr_si, expected, 1e-5 * expected) << u.parameters[j].name;
    }
    // A monomial's correlation with the friction force (a cross-block entry).
    const int friction = w.structure.EffectOffset(0), last = k - 1;
    const double expected = covariance(friction, last) / std::sqrt(covariance(friction, friction) * covariance(last, last));
    EXPECT_NEAR(u.correlation[friction][last], expected, 1e-5);
  }
}

// A linear term is the same parameter as the effect that adds the same
// column: position_dependence (k d) given as the linear term d gives the
// same standard errors and correlations as the effect does, with the
// residual-autocorrelation correction on.
TEST(JointLawWithEffectsIntervals, ALinearTermEqualsTheEffectWithTheSameColumn) {
  const Record record = testing_joint::TwoToneDamperRecord(0, kFriction, kSigma, 11);
  const std::vector<int> rows = record.ModelRows();
  ModelStructure plain;
  plain.degree = 1;
  plain.scaling = {0, 0.1};
  plain.effects = {MakeEffectInstance(*model::effects::FindEffectType("coulomb_friction"), record.traits)};
  ModelStructure with_k = plain;
  with_k.effects.push_back(MakeEffectInstance(*model::effects::FindEffectType("position_dependence"), record.traits));
  const std::vector<double> start = {0, 150, 30, 0.03, 15000};
  const std::vector<double> fitted = FitJointly(with_k, record, rows, start, JointFitOptions{}).parameters;
  const ParameterUncertainty as_effect = EstimateUncertainty(with_k, fitted, record, rows, UncertaintyOptions{});
  LinearTerms terms;
  terms.names = {"k"};
  terms.units = {"N/m"};
  terms.values = {fitted.back()};
  for (const auto& s : record.samples) terms.columns.push_back(s.displacement);
  const ParameterUncertainty as_term =
      EstimateUncertaintyWithLinearTerms(plain, std::vector<double>(fitted.begin(), fitted.end() - 1), record, rows,
                                         UncertaintyOptions{}, terms);
  ASSERT_EQ(as_term.parameters.size(), as_effect.parameters.size());
  EXPECT_EQ(as_term.bandwidth, as_effect.bandwidth);
  for (std::size_t j = 0; j < as_term.parameters.size(); ++j) {
    EXPECT_NEAR(as_term.parameters[j].stderr_si, as_effect.parameters[j].stderr_si,
                1e-9 * as_effect.parameters[j].stderr_si) << j;
    for (std::size_t i = 0; i < as_term.parameters.size(); ++i) {
      EXPECT_NEAR(as_term.correlation[i][j], as_effect.correlation[i][j], 1e-9) << i << " " << j;
    }
  }
  EXPECT_EQ(as_term.parameters.back().name, "k");
}

// Coverage over seeds (noise draws only): how often each parameter's 95 %
// interval holds its truth. Every seed must give a combined law (tried).
struct Coverage {
  std::vector<std::string> names;
  std::vector<int> covered;
  std::vector<double> friction, friction_stderr;  // the force and its stderr per seed
  int seeds = 0, chosen = 0;
};

Coverage Cover(unsigned first_seed, int seeds) {
  Coverage c;
  for (int i = 0; i < seeds; ++i) {
    const JointWithEffects w = Combined(first_seed + static_cast<unsigned>(i));
    if (!w.tried) {
      ADD_FAILURE() << "seed " << first_seed + i << ": " << w.reason;
      continue;
    }
    ++c.seeds;
    c.chosen += w.chosen;
    for (const ParameterEstimate& p : w.uncertainty.parameters) {
      auto at = std::find(c.names.begin(), c.names.end(), p.name);
      if (at == c.names.end()) {
        c.names.push_back(p.name);
        c.covered.push_back(0);
        at = c.names.end() - 1;
      }
      const double truth = TruthOf(p.name, w.law);
      c.covered[static_cast<std::size_t>(at - c.names.begin())] += p.interval[0] <= truth && truth <= p.interval[1];
      if (p.name == "coulomb_friction.force") {
        c.friction.push_back(p.value);
        c.friction_stderr.push_back(p.stderr_si);
      }
    }
  }
  for (std::size_t j = 0; j < c.names.size(); ++j) {
    std::printf("  %-36s truth inside the 95 %% interval in %d of %d seeds\n", c.names[j].c_str(), c.covered[j],
                c.seeds);
  }
  std::printf("  combined law chosen in %d of %d seeds\n", c.chosen, c.seeds);
  return c;
}

// The default suite's version: 20 seeds, each parameter's truth inside its
// interval in at least 16 (rule fixed before the first run: at a true 95 %
// coverage P(fewer than 16 of 20) = 0.003). A parameter that is not in
// every seed's law (a total degree that differs) counts its misses too:
// its count is over all 20 seeds.
TEST(JointLawWithEffectsCoverage, IntervalsHoldTheTruthInAtLeast16Of20Seeds) {
  const Coverage c = Cover(101, 20);
  ASSERT_EQ(c.seeds, 20);
  ASSERT_FALSE(c.names.empty());
  for (std::size_t j = 0; j < c.names.size(); ++j) EXPECT_GE(c.covered[j], 16) << c.names[j];
}

// Label long: 200 seeds; every parameter's coverage in [0.90, 0.99] (at a
// true 95 % the binomial standard deviation is 0.015), and the friction
// force's median stderr within [0.8, 1.25] x the standard deviation of its
// estimates over the seeds (that SD's own relative error is about 5 %).
// Both rules fixed before the first run.
TEST(JointLawWithEffectsCoverageLong, IntervalsHoldTheTruthAtTheirStatedRateOver200Seeds) {
  const Coverage c = Cover(1001, 200);
  ASSERT_EQ(c.seeds, 200);
  for (std::size_t j = 0; j < c.names.size(); ++j) {
    const double rate = c.covered[j] / 200.0;
    EXPECT_GE(rate, 0.90) << c.names[j];
    EXPECT_LE(rate, 0.99) << c.names[j];
  }
  ASSERT_EQ(c.friction.size(), 200u);
  double mean = 0;
  for (double f : c.friction) mean += f / 200.0;
  double var = 0;
  for (double f : c.friction) var += (f - mean) * (f - mean) / 199.0;
  std::vector<double> se = c.friction_stderr;
  std::nth_element(se.begin(), se.begin() + 100, se.end());
  const double ratio = se[100] / std::sqrt(var);
  std::printf("  friction force: mean %.4g N, SD over seeds %.4g N, median stderr %.4g N (ratio %.3f)\n", mean,
              std::sqrt(var), se[100], ratio);
  EXPECT_GE(ratio, 0.8);
  EXPECT_LE(ratio, 1.25);
}

// The joint law alone (no friction in the truth) with AR(1) noise, rho 0.7
// (marginal SD 5 N; tests/fit/joint_test_util.h): its intervals come from the same
// Newey-West sandwich as the loop's. Over 120 seeds, each coefficient in
// the law of at least 60 of them covers its truth in [0.85, 0.995] of those
// (BIC, which takes the noise for white, gives some seeds a higher total
// degree: their extra coefficients are printed, not judged). The rule was
// fixed after a scratch run on seeds 1-100 (not these): the cross
// coefficient covered in 91 of 100 with this estimator, 51 of 100 with the
// classical sigma^2 (X^T X)^-1 it replaced.
TEST(JointLawAloneCoverage, IntervalsHoldTheTruthWithAutocorrelatedNoise) {
  constexpr int kSeeds = 120;
  std::vector<std::string> names;
  std::vector<int> covered, present;
  for (unsigned seed = 201; seed < 201 + kSeeds; ++seed) {
    JointLawOptions options;
    options.roles = {"displacement"};
    const JointLawFit fit = FitJointLaw(testing_joint::TwoToneDamperRecord(kCross, 0, kSigma, seed, 0.7), options);
    for (const ParameterEstimate& p : fit.uncertainty.parameters) {
      auto at = std::find(names.begin(), names.end(), p.name);
      if (at == names.end()) {
        names.push_back(p.name);
        covered.push_back(0);
        present.push_back(0);
        at = names.end() - 1;
      }
      const double truth = TruthOf(p.name, fit.law);
      const auto j = static_cast<std::size_t>(at - names.begin());
      covered[j] += p.interval[0] <= truth && truth <= p.interval[1];
      ++present[j];
    }
  }
  for (std::size_t j = 0; j < names.size(); ++j) {
    std::printf("  %-16s truth inside the 95 %% interval in %d of the %d seeds whose law has it\n", names[j].c_str(),
                covered[j], present[j]);
    if (present[j] < 60) continue;
    EXPECT_GE(covered[j], 0.85 * present[j]) << names[j];
    EXPECT_LE(covered[j], 0.995 * present[j]) << names[j];
  }
  EXPECT_NE(std::find(names.begin(), names.end(), "joint v^1 d^1"), names.end());
}

}  // namespace
}  // namespace qcar::fit
