// The one-sweep evaluation of the identification (issue 15): the joint
// fit's residual Jacobian, carried forward with the effects' states
// (fit/joint_fit.h, ForEachResidualRow and ResidualJacobian), against central
// differences of the plain double prediction; the streamed uncertainty
// (fit/uncertainty.h: R factor by blocked QR, Newey-West meat by window
// sums) against the dense computation written out here (finite-difference
// Jacobian, SVD of J, the lag-by-lag sandwich); the joint fit's minimizer
// (a linear optimum, a stationary point, a bound) and the initializer's
// cached terms; the thinned record; and the identification giving the same
// report at 1 and 2 threads.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <map>
#include <random>

#include "fit/effect_model.h"
#include "fit/fold_refit.h"
#include "fit/identify.h"
#include "fit/identify_benchmark.h"
#include "fit/joint_fit.h"
#include "fit/record.h"
#include "fit/synthetic.h"
#include "fit/uncertainty.h"
#include "model/effects/registry.h"
#include "tests/fit/difference_test_util.h"

namespace qcar {
namespace {

constexpr double kPi = std::numbers::pi;

// A damper record: three sine segments at 200 Hz with a scheduling input
// (a voltage ramp) and noise, so that a law has something to be wrong about.
fit::Record Dyno(int per_segment, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 4);
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  double t0 = 0;
  const double frequencies[] = {0.7, 1.6, 3.1}, amplitudes[] = {0.03, 0.02, 0.012};
  for (int seg = 0; seg < 3; ++seg) {
    const double w = 2 * kPi * frequencies[seg];
    for (int i = 0; i < per_segment; ++i) {
      const double t = i / 200.0;
      const double v = amplitudes[seg] * w * std::cos(w * t + 0.3);
      in.t.push_back(t0 + t);
      in.x.push_back(v);
      in.displacement.push_back(amplitudes[seg] * std::sin(w * t + 0.3));
      in.y.push_back(900 * v + 120 * v * v * v + 60 * std::tanh(v / 0.02) + noise(rng));
      in.schedule.push_back(1 + 0.5 * seg + 0.1 * std::sin(0.9 * (t0 + t)));
    }
    t0 += per_segment / 200.0 + 0.7;
  }
  in.schedule_input = "voltage";
  in.schedule_unit = std::string("V");  // (assigning the literal trips GCC 12's -Wrestrict false positive)
  return fit::BuildRecord(in, fit::RecordOptions{});
}

int Kind(const char* type) { return *model::effects::FindEffectType(type); }

// A law with the named effects, the polynomial of `degree`, parameters
// strictly inside every box (log-centred for wide positive boxes).
struct Law {
  fit::ModelStructure structure;
  std::vector<double> parameters;
};
Law MakeLaw(const fit::Record& record, int degree, const std::vector<std::pair<const char*, bool>>& effects) {
  Law law;
  law.structure.degree = degree;
  law.structure.scaling = {0, 0.4};
  law.parameters = {3, 350, 20, 15};
  law.parameters.resize(static_cast<std::size_t>(degree) + 1, 2.0);
  for (const auto& [type, scheduled] : effects) {
    fit::ModelStructure plain = law.structure;
    plain.effects.push_back(fit::MakeEffectInstance(Kind(type), record.traits));
    const auto& specs = plain.effects.back().parameters;
    for (std::size_t j = 0; j < specs.size(); ++j) {
      const auto& s = specs[j];
      const bool logarithmic = s.lower > 0 && s.upper > 100 * s.lower;
      const double fraction = 0.31 + 0.07 * static_cast<double>(j);
      law.parameters.push_back(logarithmic ? std::sqrt(s.lower * s.upper) : s.lower + fraction * (s.upper - s.lower));
    }
    if (std::string(type) == "bouc_wen") law.parameters.back() = 1.3;  // nu away from 1
    law.structure = plain;
    if (scheduled) {
      const int position = static_cast<int>(plain.effects.size()) - 1;
      law.parameters = fit::ScheduleEffect(plain, law.parameters, position, record.schedule_min,
                                           record.schedule_max, "voltage", "V", &law.structure);
      // Different values at the two ends.
      const int offset = law.structure.EffectOffset(position);
      const int count = law.structure.effects.back().EffectParameterCount();
      for (int j = 0; j < count; ++j) law.parameters[offset + count + j] *= 1.17;
    }
  }
  return law;
}

// Every 3rd sample, so that the rows skip samples.
std::vector<int> SomeRows(const fit::Record& record) {
  std::vector<int> rows;
  for (int i = 0; i < record.size(); i += 3) rows.push_back(i);
  return rows;
}

// The law's force at every sample with parameter j moved by +h and -h.
std::pair<std::vector<double>, std::vector<double>> Perturbed(const Law& law, const fit::Record& record, int j,
                                                              double h) {
  std::vector<double> plus = law.parameters, minus = law.parameters;
  plus[j] += h;
  minus[j] -= h;
  return {fit::PredictAll(law.structure, plus, record.samples, record.Schedule()),
          fit::PredictAll(law.structure, minus, record.samples, record.Schedule())};
}

// d(y - F)/dp by central differences of the double prediction, relative
// step 1e-6 or 1e-5 (tests/fit/difference_test_util.h); the worst error over rows against the scale of each column.
void ExpectJacobianMatchesDifferences(const Law& law, const fit::Record& record) {
  const std::vector<int> rows = SomeRows(record);
  const int k = law.structure.ParameterCount();
  std::vector<std::vector<double>> streamed(rows.size());
  std::vector<double> streamed_residual(rows.size());
  int visited = 0, last = -1;
  fit::ForEachResidualRow(law.structure, law.parameters, record, rows, [&](int i, double e, const double* g) {
    EXPECT_GT(i, last);
    last = i;
    ++visited;
    streamed_residual[static_cast<std::size_t>(i)] = e;
    streamed[static_cast<std::size_t>(i)].assign(g, g + k);
  });
  ASSERT_EQ(visited, static_cast<int>(rows.size()));
  std::vector<double> residuals, jacobian;
  ASSERT_TRUE(fit::ResidualJacobian(law.structure, law.parameters, record, rows, &residuals, &jacobian));
  const std::vector<double> predicted = fit::PredictAll(law.structure, law.parameters, record.samples, record.Schedule());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    // The Jets' values are the doubles' up to the order of rounding.
    EXPECT_NEAR(residuals[i], record.y[rows[i]] - predicted[rows[i]], 1e-9 * std::abs(record.y[rows[i]]) + 1e-9);
    EXPECT_EQ(streamed_residual[i], residuals[i]);
  }
  for (int j = 0; j < k; ++j) {
    double scale = 0;
    const auto check = testing_differences::AtTheBetterStep(law.parameters[j], [&](double h) {
      const auto [fp, fm] = Perturbed(law, record, j, h);
      double worst = 0, force = 0;
      scale = 0;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        force = std::max(force, std::abs(predicted[rows[i]]));
        const double numeric = -(fp[rows[i]] - fm[rows[i]]) / (2 * h);
        const double analytic = jacobian[i * static_cast<std::size_t>(k) + static_cast<std::size_t>(j)];
        EXPECT_EQ(streamed[i][static_cast<std::size_t>(j)], analytic);
        worst = std::max(worst, std::abs(numeric - analytic));
        scale = std::max(scale, std::abs(numeric));
      }
      // Truncation 1e-5 relative, plus the differences' rounding, about
      // 10 eps |F| / h (a high polynomial coefficient moves F by less).
      return testing_differences::DifferenceCheck{worst, 1e-5 * scale + 2e-15 * force / h + 1e-9};
    });
    EXPECT_GT(scale, 0) << "the force does not depend on parameter " << j;
    EXPECT_LE(check.worst, check.bound) << "parameter " << j;
  }
}

// Stateful effects in every stage, their states feeding one another (the
// lag filters the hysteresis, drift scales the lag's output): 13
// parameters, one sweep of width 16.
TEST(SweepJacobian, StatefulLawMatchesCentralDifferences) {
  const fit::Record record = Dyno(500, 1);
  const Law law = MakeLaw(record, 2,
                          {{"coulomb_friction", false}, {"hysteresis", false}, {"lag", false}, {"drift", false}});
  EXPECT_EQ(law.structure.ParameterCount(), 9);
  ExpectJacobianMatchesDifferences(law, record);
  const Law integrated = MakeLaw(record, 3, {{"bouc_wen", false}, {"lag", false}, {"coulomb_friction", false}});
  EXPECT_EQ(integrated.structure.ParameterCount(), 11);
  ExpectJacobianMatchesDifferences(integrated, record);
}

// Scheduled effects, and a law of more than 32 parameters (two sweeps).
TEST(SweepJacobian, ScheduledAndWideLawsMatchCentralDifferences) {
  const fit::Record record = Dyno(300, 2);
  const Law scheduled = MakeLaw(record, 3, {{"hysteresis", true}, {"lag", true}, {"coulomb_friction", false}});
  EXPECT_EQ(scheduled.structure.ParameterCount(), 4 + 4 + 2 + 2);
  ExpectJacobianMatchesDifferences(scheduled, record);
  const Law wide = MakeLaw(record, 10,
                           {{"bouc_wen", true}, {"hysteresis", true}, {"coulomb_friction", true}, {"lag", true},
                            {"asymmetry", true},
                            {"rate_dependence", false}, {"drift", false}});
  EXPECT_GT(wide.structure.ParameterCount(), 32);
  ExpectJacobianMatchesDifferences(wide, record);
}

// The streamed uncertainty equals the dense one written out here: J by
// central differences, (J^T J)^+ by the SVD of the column-scaled J, the
// Newey-West meat lag by lag, within 1e-6 relative (the differences' error).
TEST(StreamedUncertainty, EqualsTheDenseSandwich) {
  const fit::Record record = Dyno(400, 3);
  // Not fitted: the residual keeps structure, so the bandwidth is large.
  const Law law = MakeLaw(record, 3, {{"coulomb_friction", false}, {"hysteresis", false}});
  // Blocks of rows with gaps of 3 and 40 samples between them (shorter and
  // longer than the bandwidth).
  std::vector<int> rows;
  for (int i = 0; i < record.size(); ++i) {
    if (i % 100 >= 97 || (i % 300 >= 150 && i % 300 < 190)) continue;
    rows.push_back(i);
  }
  const int k = law.structure.ParameterCount(), n = static_cast<int>(rows.size());
  // Dense J of the residuals and e.
  Eigen::MatrixXd jacobian(n, k);
  Eigen::VectorXd e(n);
  const auto predicted = fit::PredictAll(law.structure, law.parameters, record.samples, record.Schedule());
  for (int i = 0; i < n; ++i) e(i) = record.y[rows[i]] - predicted[rows[i]];
  for (int j = 0; j < k; ++j) {
    const double h = 1e-6 * std::max(std::abs(law.parameters[j]), 1e-3);
    const auto [fp, fm] = Perturbed(law, record, j, h);
    for (int i = 0; i < n; ++i) jacobian(i, j) = -(fp[rows[i]] - fm[rows[i]]) / (2 * h);
  }
  for (bool autocorrelation : {true, false}) {
    SCOPED_TRACE(autocorrelation);
    fit::UncertaintyOptions options;
    options.autocorrelation = autocorrelation;
    const fit::ParameterUncertainty u = fit::EstimateUncertainty(law.structure, law.parameters, record, rows, options);
    for (const auto& p : u.parameters) ASSERT_TRUE(p.flags.empty() || p.flags[0] != "at_bound") << p.name;
    Eigen::VectorXd scale(k);
    for (int j = 0; j < k; ++j) scale(j) = 1 / jacobian.col(j).norm();
    const Eigen::MatrixXd scaled = jacobian * scale.asDiagonal();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(scaled, Eigen::ComputeThinV);
    const Eigen::VectorXd s = svd.singularValues();
    ASSERT_GT(s(k - 1) / s(0), 1e-6);  // well conditioned: nothing dropped
    const Eigen::MatrixXd bread = svd.matrixV() * s.cwiseAbs2().cwiseInverse().asDiagonal() * svd.matrixV().transpose();
    Eigen::MatrixXd covariance;
    const int lags = u.bandwidth;
    if (autocorrelation) {
      EXPECT_GT(lags, 0);
      Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(k, k);
      for (int i = 0; i < n; ++i) {
        for (int p = 0; p < n; ++p) {
          const int lag = rows[i] - rows[p];
          if (lag < 0 || lag > lags) continue;
          bool same_segment = true;
          for (int r = rows[p] + 1; r <= rows[i]; ++r) same_segment = same_segment && !record.samples[r].segment_start;
          if (!same_segment) continue;
          const double w = 1 - lag / (lags + 1.0);
          const Eigen::MatrixXd term = e(i) * e(p) * scaled.row(i).transpose() * scaled.row(p);
          meat += lag == 0 ? term : w * (term + term.transpose());
        }
      }
      covariance = static_cast<double>(n) / (n - k) * bread * meat * bread;
    } else {
      EXPECT_EQ(lags, 0);
      covariance = e.squaredNorm() / (n - k) * bread;
    }
    covariance = scale.asDiagonal() * covariance * scale.asDiagonal();
    // Effect parameters are reported as they are; compare their standard errors.
    for (int j = law.structure.degree + 1; j < k; ++j) {
      const double expected = std::sqrt(covariance(j, j));
      EXPECT_NEAR(u.parameters[j].stderr_si, expected, 1e-6 * expected) << u.parameters[j].name;
    }
  }
}

// The thinned copy keeps the first sample of each segment and every
// factor-th after it, with dt and the previous motion spanning the kept ones.
TEST(ThinnedCopy, KeepsEveryFactorthSampleOfEachSegment) {
  const fit::Record record = Dyno(301, 4);
  EXPECT_EQ(fit::ThinnedCopy(record, record.size()).size(), record.size());
  const fit::Record thin = fit::ThinnedCopy(record, record.size() / 4);
  ASSERT_EQ(thin.segment_starts.size(), record.segment_starts.size());
  EXPECT_EQ(thin.size(), 3 * 61);  // samples 0, 5, ..., 300 of each segment (factor 5)
  for (int i = 0; i < thin.size(); ++i) {
    const auto& s = thin.samples[i];
    const int segment = i / 61, within = i % 61;
    const int source = record.segment_starts[segment] + 5 * within;
    EXPECT_EQ(s.t, record.samples[source].t);
    EXPECT_EQ(s.segment_start, within == 0);
    EXPECT_EQ(thin.y[i], record.y[source]);
    EXPECT_EQ(thin.role[i], record.role[source]);
    EXPECT_EQ(thin.schedule[i], record.schedule[source]);
    if (within > 0) {
      EXPECT_NEAR(s.dt, 5 / 200.0, 1e-12);
      EXPECT_EQ(s.motion_previous, thin.samples[i - 1].motion);
    }
  }
}

// The screening windows: the first quarter of every block (each block of
// 200 is one run of a role and fold), each its own segment, no test rows,
// every sample otherwise the record's own; found by time, not by index.
TEST(ScreeningCopy, KeepsTheStartOfEveryRunOfOneRoleAndFold) {
  const fit::Record record = Dyno(1000, 5);  // 3 segments of 5 blocks of 200; the last block of each tests
  ASSERT_EQ(record.ModelRows().size(), 2400u);
  EXPECT_EQ(fit::ScreeningCopy(record, 2400).size(), record.size());
  EXPECT_EQ(fit::ScreeningCopy(record, 0).size(), record.size());
  const fit::Record windows = fit::ScreeningCopy(record, 600);
  ASSERT_EQ(windows.size(), 600);
  ASSERT_EQ(windows.segment_starts.size(), 12u);
  std::map<double, int> by_time;
  for (int i = 0; i < record.size(); ++i) by_time[record.samples[i].t] = i;
  for (std::size_t w = 0; w < windows.segment_starts.size(); ++w) {
    const int first = windows.segment_starts[w];
    EXPECT_EQ(first, 50 * static_cast<int>(w));
    for (int i = first; i < first + 50; ++i) {
      const auto& s = windows.samples[i];
      ASSERT_EQ(by_time.count(s.t), 1u);
      const int source = by_time[s.t];
      // A window starts where the record's block does.
      if (i == first) {
        EXPECT_EQ(source % 200, 0) << "window " << w;
      } else {
        EXPECT_EQ(source, by_time[windows.samples[i - 1].t] + 1);
      }
      EXPECT_EQ(s.segment_start, i == first);
      EXPECT_EQ(s.dt, i == first ? 0.0 : record.samples[source].dt);
      EXPECT_EQ(s.motion_previous, i == first ? s.motion : record.samples[source].motion_previous);
      EXPECT_EQ(s.x, record.samples[source].x);
      EXPECT_EQ(windows.y[i], record.y[source]);
      EXPECT_EQ(windows.role[i], record.role[source]);
      EXPECT_NE(windows.role[i], fit::RowRole::kTest);
      EXPECT_EQ(windows.fold[i], record.fold[source]);
      EXPECT_EQ(windows.schedule[i], record.schedule[source]);
    }
  }
  // Every fold still fits and holds out, a quarter of the record's.
  const auto folds = windows.Folds(), full = record.Folds();
  ASSERT_EQ(folds.size(), full.size());
  for (std::size_t f = 0; f < folds.size(); ++f) {
    EXPECT_EQ(4 * folds[f].held_out.size(), full[f].held_out.size());
    EXPECT_EQ(4 * folds[f].fit.size(), full[f].fit.size());
  }
}

// The least-squares coefficients of the polynomial of `coefficients` terms
// in z = x / 0.4 on `rows`, by Eigen's column-pivoting QR of the
// Vandermonde matrix (the oracle of the polynomial laws below).
Eigen::VectorXd DenseLeastSquares(const fit::Record& record, const std::vector<int>& rows, int coefficients) {
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows.size()), coefficients);
  Eigen::VectorXd y(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double z = record.samples[rows[i]].x / 0.4;
    for (int j = 0; j < coefficients; ++j) a(static_cast<Eigen::Index>(i), j) = std::pow(z, j);
    y(static_cast<Eigen::Index>(i)) = record.y[rows[i]];
  }
  return a.colPivHouseholderQr().solve(y);
}

// The joint fit's Levenberg-Marquardt (fit/joint_fit.cc, reduced system
// from the streamed QR of [J | e]). A polynomial law is linear in its
// coefficients: the fit must land on the least-squares solution computed
// here by Eigen's column-pivoting QR of the Vandermonde matrix.
TEST(JointFitMinimizer, PolynomialLawReachesTheLinearLeastSquaresSolution) {
  const fit::Record record = Dyno(400, 5);
  const std::vector<int> rows = SomeRows(record);
  fit::ModelStructure m;
  m.degree = 4;
  m.scaling = {0, 0.4};
  const auto fitted = fit::FitJointly(m, record, rows, std::vector<double>(5, 0.0), fit::JointFitOptions{});
  ASSERT_TRUE(fitted.usable) << fitted.report;
  const Eigen::VectorXd expected = DenseLeastSquares(record, rows, 5);
  for (int j = 0; j < 5; ++j) {
    EXPECT_NEAR(fitted.parameters[j], expected(j), 1e-9 * expected.cwiseAbs().maxCoeff()) << "coefficient " << j;
  }
  EXPECT_LE(fitted.iterations, 5) << fitted.report;
}

// A stateful law fitted from a start away from its optimum ends at a
// stationary point: every column of the Jacobian is orthogonal to the
// residual (cosine below 1e-5), judged on the Jacobian computed afresh;
// a parameter on a bound (the record has no hysteresis and no lag, so their
// gain and time constant go to their lower bounds) has a gradient that
// pushes it out of the box, or none.
TEST(JointFitMinimizer, StatefulLawEndsWhereTheGradientVanishes) {
  const fit::Record record = Dyno(400, 6);
  const std::vector<int> rows = SomeRows(record);
  Law law = MakeLaw(record, 3, {{"coulomb_friction", false}, {"hysteresis", false}, {"lag", false}});
  const auto fitted = fit::FitJointly(law.structure, record, rows, law.parameters, fit::JointFitOptions{});
  ASSERT_TRUE(fitted.usable) << fitted.report;
  std::vector<double> residuals, jacobian;
  ASSERT_TRUE(fit::ResidualJacobian(law.structure, fitted.parameters, record, rows, &residuals, &jacobian));
  const int k = law.structure.ParameterCount();
  const double start_sse = fit::SumOfSquares(law.structure, law.parameters, record, rows);
  double sse = 0;
  for (double e : residuals) sse += e * e;
  EXPECT_LT(sse, start_sse);
  std::vector<double> lower(static_cast<std::size_t>(k), -INFINITY), upper(static_cast<std::size_t>(k), INFINITY);
  for (std::size_t e = 0; e < law.structure.effects.size(); ++e) {
    const auto& specs = law.structure.effects[e].parameters;
    for (std::size_t j = 0; j < specs.size(); ++j) {
      lower[law.structure.EffectOffset(static_cast<int>(e)) + j] = specs[j].lower;
      upper[law.structure.EffectOffset(static_cast<int>(e)) + j] = specs[j].upper;
    }
  }
  int at_bound = 0;
  for (int j = 0; j < k; ++j) {
    double dot = 0, norm2 = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const double g = jacobian[i * static_cast<std::size_t>(k) + static_cast<std::size_t>(j)];
      dot += g * residuals[i];
      norm2 += g * g;
    }
    // d(cost)/dp_j = dot (e = y - F, the Jacobian's columns are de/dp).
    const double tolerance = 1e-5 * std::sqrt(norm2 * sse);
    if (fitted.parameters[j] == lower[j]) {
      ++at_bound;
      EXPECT_GE(dot, -tolerance) << "parameter " << j << " at its lower bound";
    } else if (fitted.parameters[j] == upper[j]) {
      ++at_bound;
      EXPECT_LE(dot, tolerance) << "parameter " << j << " at its upper bound";
    } else {
      EXPECT_LE(std::abs(dot), tolerance) << "parameter " << j << ": " << fitted.report;
    }
  }
  EXPECT_EQ(at_bound, 2);
}

// A parameter whose optimum lies outside its box stops on the bound: a
// friction force that would have to be negative (the record's friction
// is -40 N) is held at its lower bound, 0, and the rest is fitted.
TEST(JointFitMinimizer, ParameterPushedOutOfItsBoxStopsOnTheBound) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 2);
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  for (int i = 0; i < 2000; ++i) {
    const double t = i / 200.0, v = 0.1 * std::cos(2 * kPi * 1.1 * t);
    in.t.push_back(t);
    in.x.push_back(v);
    in.y.push_back(700 * v - 40 * std::tanh(v / 0.01) + noise(rng));
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  fit::ModelStructure m;
  m.degree = 1;
  m.scaling = {0, 0.1};
  m.effects.push_back(fit::MakeEffectInstance(Kind("coulomb_friction"), record.traits));
  ASSERT_EQ(m.effects[0].parameters[0].lower, 0.0);
  const auto fitted = fit::FitJointly(m, record, record.AllRows(), {0, 70, 30, 0.01}, fit::JointFitOptions{});
  ASSERT_TRUE(fitted.usable) << fitted.report;
  EXPECT_EQ(fitted.parameters[2], 0.0) << fitted.report;
  // With the friction at 0 the rest is the straight line's least squares.
  double szz = 0, szy = 0, sz = 0, sy = 0;
  const double n = record.size();
  for (int i = 0; i < record.size(); ++i) {
    const double z = record.samples[i].x / 0.1;
    szz += z * z, szy += z * record.y[i], sz += z, sy += record.y[i];
  }
  const double slope = (n * szy - sz * sy) / (n * szz - sz * sz);
  EXPECT_NEAR(fitted.parameters[1], slope, 1e-6 * std::abs(slope)) << fitted.report;
}

// The initializer's held search sweeps only the new effect and the law's
// later stages on top of the cached polynomial and additive terms: its
// start's sum of squares is the whole law's, to the last bit.
TEST(JointFitInitializer, HeldSearchScoresTheWholeLaw) {
  const fit::Record record = Dyno(400, 8);
  const Law law = MakeLaw(record, 3, {{"bouc_wen", false}, {"lag", false}});
  for (const char* type : {"coulomb_friction", "drift"}) {
    const fit::EffectStart start =
        fit::InitializeEffect(Kind(type), law.structure, law.parameters, record, record.AllRows(), fit::JointFitOptions{});
    fit::ModelStructure with = law.structure;
    with.effects.push_back(start.instance);
    EXPECT_EQ(start.sse, fit::SumOfSquares(with, start.parameters, record, record.AllRows())) << type;
    EXPECT_LT(start.sse, fit::SumOfSquares(law.structure, law.parameters, record, record.AllRows()) * (1 + 1e-12)) << type;
  }
}

// One candidate per thread or all on one: the same report, byte for byte.
TEST(IdentifyThreads, ReportIsTheSameAtOneAndTwoThreads) {
  // The bench's stateful damper record at 4 cycles a segment (2 587 samples), another seed.
  fit::SyntheticSpec spec = fit::bench::DamperSpec(2600, true);
  spec.seed = 21;
  const fit::Record record = fit::bench::DamperRecordOf(fit::GenerateRecord(spec));
  fit::IdentifySummary summaries[2];
  for (int threads : {1, 2}) {
    fit::IdentifyOptions options;
    options.threads = threads;
    summaries[threads - 1] = fit::Identify(record, options);
  }
  const fit::IdentifySummary &a = summaries[0], &b = summaries[1];
  EXPECT_GE(a.effects_added.size(), 1u);
  EXPECT_EQ(a.final_parameters, b.final_parameters);
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (std::size_t step = 0; step < a.steps.size(); ++step) {
    ASSERT_EQ(a.steps[step].size(), b.steps[step].size());
    for (std::size_t i = 0; i < a.steps[step].size(); ++i) {
      EXPECT_EQ(a.steps[step][i].type, b.steps[step][i].type);
      // NaN: not cross-validated (its BIC already rejected it), at both thread counts.
      const double sa = a.steps[step][i].select_rmse, sb = b.steps[step][i].select_rmse;
      EXPECT_TRUE(sa == sb || (std::isnan(sa) && std::isnan(sb))) << sa << " " << sb;
      EXPECT_EQ(a.steps[step][i].parameters, b.steps[step][i].parameters);
    }
  }
  for (std::size_t j = 0; j < a.uncertainty.parameters.size(); ++j) {
    const double sa = a.uncertainty.parameters[j].stderr_si, sb = b.uncertainty.parameters[j].stderr_si;
    EXPECT_TRUE(sa == sb || (std::isnan(sa) && std::isnan(sb))) << sa << " " << sb;
  }
}

// The bench's stateful damper record at 4 cycles a segment (2 587 samples,
// truth: lag + Dahl hysteresis), seed 21, as above.
fit::Record SmallStatefulRecord() {
  fit::SyntheticSpec spec = fit::bench::DamperSpec(2600, true);
  spec.seed = 21;
  return fit::bench::DamperRecordOf(fit::GenerateRecord(spec));
}

std::vector<std::string> AddedTypesOf(const fit::IdentifySummary& s) {
  std::vector<std::string> types;
  for (const auto& e : s.effects_added) types.push_back(e.type);
  return types;
}

// Skipping the K-fold refits of candidates whose BIC gain is at most
// min_delta_bic changes no choice: the same effects and final law, bit for
// bit, and the same select RMSE for every candidate that was
// cross-validated; the skipped ones are NaN (and finite when every
// candidate is cross-validated).
TEST(IdentifySelection, BicRejectedCandidatesAreNotCrossValidatedAndChangeNoChoice) {
  const fit::Record record = SmallStatefulRecord();
  fit::IdentifyOptions fast;
  fast.threads = 1;
  fit::IdentifyOptions all = fast;
  all.cross_validate_rejected = true;
  const fit::IdentifySummary a = fit::Identify(record, fast), b = fit::Identify(record, all);
  EXPECT_GE(a.effects_added.size(), 1u);
  EXPECT_EQ(AddedTypesOf(a), AddedTypesOf(b));
  EXPECT_EQ(a.final_parameters, b.final_parameters);
  ASSERT_EQ(a.steps.size(), b.steps.size());
  int skipped = 0, validated = 0;
  for (std::size_t step = 0; step < a.steps.size(); ++step) {
    ASSERT_EQ(a.steps[step].size(), b.steps[step].size());
    for (std::size_t i = 0; i < a.steps[step].size(); ++i) {
      const fit::CandidateTrial &ta = a.steps[step][i], &tb = b.steps[step][i];
      ASSERT_EQ(ta.type, tb.type);
      if (!ta.applicable) continue;
      EXPECT_EQ(ta.delta_bic, tb.delta_bic) << ta.type;
      EXPECT_EQ(ta.qualifies, tb.qualifies) << ta.type;
      EXPECT_TRUE(std::isfinite(tb.select_rmse)) << ta.type;
      if (ta.delta_bic > fast.min_delta_bic) {
        EXPECT_EQ(ta.select_rmse, tb.select_rmse) << ta.type;
        ++validated;
      } else {
        EXPECT_TRUE(std::isnan(ta.select_rmse)) << ta.type << " " << ta.select_rmse;
        ++skipped;
      }
    }
  }
  EXPECT_GE(skipped, 1) << "no candidate was rejected by its BIC: the rule was not exercised";
  EXPECT_GE(validated, 1);
}

// The loop's fits at selection_function_tolerance (1e-8) against the final
// refit's 1e-10: the same effects, and each candidate's select RMSE within
// 1e-4 relative and its BIC gain within 0.1 (the rules' margins are 1 % and
// 10; at 1e-7 coulomb_friction's moved by 1.4e-3 here, so the default is
// 1e-8).
TEST(IdentifySelection, SelectionToleranceMovesTheScoresFarLessThanTheRulesMargins) {
  const fit::Record record = SmallStatefulRecord();
  fit::IdentifyOptions loose;
  loose.threads = 1;
  fit::IdentifyOptions tight = loose;
  tight.selection_function_tolerance = 1e-10;
  const fit::IdentifySummary a = fit::Identify(record, loose), b = fit::Identify(record, tight);
  EXPECT_EQ(AddedTypesOf(a), AddedTypesOf(b));
  ASSERT_EQ(a.steps.size(), b.steps.size());
  int compared = 0;
  double largest_relative = 0, largest_bic = 0;
  for (std::size_t step = 0; step < a.steps.size(); ++step) {
    ASSERT_EQ(a.steps[step].size(), b.steps[step].size());
    for (std::size_t i = 0; i < a.steps[step].size(); ++i) {
      const fit::CandidateTrial &ta = a.steps[step][i], &tb = b.steps[step][i];
      if (!ta.applicable) continue;
      EXPECT_NEAR(ta.delta_bic, tb.delta_bic, 0.1) << ta.type;
      if (std::isfinite(ta.select_rmse) && std::isfinite(tb.select_rmse)) {
        EXPECT_NEAR(ta.select_rmse, tb.select_rmse, 1e-4 * tb.select_rmse) << ta.type;
        largest_relative = std::max(largest_relative, std::abs(ta.select_rmse - tb.select_rmse) / tb.select_rmse);
        ++compared;
      }
      largest_bic = std::max(largest_bic, std::abs(ta.delta_bic - tb.delta_bic));
    }
  }
  std::printf("  largest change: select RMSE %.3g relative, dBIC %.3g (%d compared)\n", largest_relative, largest_bic,
              compared);
  EXPECT_GE(compared, 1);
}

// The fold laws of the K-fold selection (fit/fold_refit.h). On a polynomial
// law (linear least squares) the shared-linearization step from the
// model-row optimum is the exact leave-block-out solution, solved here
// densely on each fold's rows, and the second step stays there; the gain
// ratios are 1, so the steps are kept.
TEST(FoldRefit, TwoStepsAreTheLeaveBlockOutSolutionOfALinearLaw) {
  const fit::Record record = Dyno(400, 5);
  const std::vector<int> model_rows = record.ModelRows();
  const std::vector<fit::Record::Fold> folds = record.Folds();
  ASSERT_GE(folds.size(), 3u);
  fit::ModelStructure m;
  m.degree = 3;
  m.scaling = {0, 0.4};
  fit::JointFitOptions joint;
  const auto optimum = fit::FitJointly(m, record, model_rows, std::vector<double>(4, 0.0), joint);
  ASSERT_TRUE(optimum.usable) << optimum.report;
  joint.initial_trust_radius = 1e8;  // as the loop's fold refits start (at most)
  const std::vector<fit::FoldLaw> laws =
      fit::FitFolds(m, record, folds, optimum.parameters, joint, fit::FoldRefit::kTwoSteps);
  ASSERT_EQ(laws.size(), folds.size());
  for (std::size_t f = 0; f < folds.size(); ++f) {
    const std::vector<int>& rows = folds[f].fit;
    const Eigen::VectorXd expected = DenseLeastSquares(record, rows, 4);
    EXPECT_TRUE(laws[f].stepped) << "fold " << f;
    ASSERT_EQ(laws[f].parameters.size(), 4u);
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(laws[f].parameters[j], expected(j), 1e-7 * expected.cwiseAbs().maxCoeff()) << f << " " << j;
      EXPECT_NE(laws[f].parameters[j], optimum.parameters[j]) << "the fold law did not move";
    }
    for (int r : folds[f].held_out) {
      const double z = record.samples[r].x / 0.4;
      const double force = expected(0) + z * (expected(1) + z * (expected(2) + z * expected(3)));
      EXPECT_NEAR(laws[f].predicted[r], force, 1e-6 * (1 + std::abs(force))) << r;
    }
  }
}

// The loop with two-step fold laws against full fold refits, on the bench's
// stateful record (small) and on a memoryless one (Coulomb friction): the
// same effects, degrees and decisions, each candidate's select RMSE within
// 1e-4 relative (the rule's margin is 1e-2) and its BIC gain the same.
TEST(IdentifySelection, TwoStepFoldLawsChangeNoChoice) {
  fit::SyntheticSpec memoryless = fit::bench::DamperSpec(2600, false);
  memoryless.seed = 22;
  for (const fit::Record& record : {SmallStatefulRecord(), fit::bench::DamperRecordOf(fit::GenerateRecord(memoryless))}) {
    fit::IdentifyOptions fast;
    fast.threads = 1;
    fit::IdentifyOptions full = fast;
    full.fold_refit = fit::FoldRefit::kFull;
    const fit::IdentifySummary a = fit::Identify(record, fast), b = fit::Identify(record, full);
    EXPECT_GE(a.effects_added.size(), 1u);
    EXPECT_EQ(AddedTypesOf(a), AddedTypesOf(b));
    EXPECT_EQ(a.final_structure.degree, b.final_structure.degree);
    EXPECT_EQ(a.degree_changes.size(), b.degree_changes.size());
    EXPECT_EQ(a.removals.size(), b.removals.size());
    ASSERT_EQ(a.steps.size(), b.steps.size());
    int compared = 0;
    double largest = 0;
    for (std::size_t step = 0; step < a.steps.size(); ++step) {
      ASSERT_EQ(a.steps[step].size(), b.steps[step].size());
      for (std::size_t i = 0; i < a.steps[step].size(); ++i) {
        const fit::CandidateTrial &ta = a.steps[step][i], &tb = b.steps[step][i];
        ASSERT_EQ(ta.type, tb.type);
        if (!ta.applicable) continue;
        EXPECT_EQ(ta.delta_bic, tb.delta_bic) << ta.type;
        EXPECT_EQ(ta.qualifies, tb.qualifies) << ta.type;
        EXPECT_EQ(ta.added, tb.added) << ta.type;
        EXPECT_EQ(std::isfinite(ta.select_rmse), std::isfinite(tb.select_rmse)) << ta.type;
        if (std::isfinite(ta.select_rmse) && std::isfinite(tb.select_rmse)) {
          EXPECT_NEAR(ta.select_rmse, tb.select_rmse, 1e-4 * tb.select_rmse) << ta.type;
          largest = std::max(largest, std::abs(ta.select_rmse - tb.select_rmse) / tb.select_rmse);
          ++compared;
        }
      }
    }
    EXPECT_NEAR(a.final.select_rmse, b.final.select_rmse, 1e-4 * b.final.select_rmse);
    std::printf("  two-step fold laws vs full refits: select RMSE within %.3g relative (%d candidates)\n", largest,
                compared);
    EXPECT_GE(compared, 2);
  }
}

TEST(IdentifySelection, TolerancesOutOfRangeAreRefused) {
  fit::IdentifyOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  for (double bad : {0.0, -1e-7, 1.0, std::numeric_limits<double>::quiet_NaN()}) {
    options.selection_function_tolerance = bad;
    EXPECT_FALSE(options.IsValid(&error)) << bad;
    EXPECT_NE(error.find("selection_function_tolerance"), std::string::npos) << error;
  }
  fit::JointFitOptions joint;
  joint.initial_trust_radius = 0;
  EXPECT_FALSE(joint.IsValid(&error));
  EXPECT_NE(error.find("initial_trust_radius"), std::string::npos) << error;
}

}  // namespace
}  // namespace qcar
