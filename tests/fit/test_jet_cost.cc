// fit/jet_cost.h: one pass of Jets gives the Jacobian (checked against
// central differences of the values), and a repeated evaluation at the same
// parameters (without derivatives, or with them) returns what the first
// gave without running the functor again.

#include "fit/jet_cost.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace qcar::fit::internal {
namespace {

// r_k = a exp(-b t_k) + c sin(t_k) - y_k over 50 samples; counts its runs.
struct Decay {
  int* runs;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    ++*runs;
    using std::exp;
    using std::sin;
    for (int k = 0; k < 50; ++k) {
      const double t = 0.1 * k;
      r[k] = p[0][0] * exp(-p[0][1] * t) + p[1][0] * sin(T(t)) - T(1.0 / (1 + t));
    }
    return true;
  }
};

TEST(JetCostFunction, JacobianMatchesCentralDifferences) {
  int runs = 0;
  const JetCostFunction<Decay> cost(Decay{&runs}, {2, 1}, 50);
  const double a[2] = {1.3, 0.7}, c[1] = {0.4};
  const double* p[2] = {a, c};
  std::vector<double> r(50), ja(100), jc(50);
  double* j[2] = {ja.data(), jc.data()};
  ASSERT_TRUE(cost.Evaluate(p, r.data(), j));
  EXPECT_EQ(runs, 1);  // one pass for every column
  const double h = 1e-6;
  for (int col = 0; col < 3; ++col) {
    double ap[2] = {a[0], a[1]}, cp[1] = {c[0]}, am[2] = {a[0], a[1]}, cm[1] = {c[0]};
    double* plus = col < 2 ? &ap[col] : &cp[0];
    double* minus = col < 2 ? &am[col] : &cm[0];
    *plus += h;
    *minus -= h;
    const double* pp[2] = {ap, cp};
    const double* pm[2] = {am, cm};
    std::vector<double> rp(50), rm(50);
    ASSERT_TRUE(cost.Evaluate(pp, rp.data(), nullptr));
    ASSERT_TRUE(cost.Evaluate(pm, rm.data(), nullptr));
    for (int k = 0; k < 50; ++k) {
      const double numeric = (rp[k] - rm[k]) / (2 * h);
      const double exact = col < 2 ? ja[static_cast<std::size_t>(2 * k + col)] : jc[static_cast<std::size_t>(k)];
      EXPECT_NEAR(exact, numeric, 1e-8 * (1 + std::abs(numeric))) << "column " << col << " sample " << k;
    }
  }
}

TEST(JetCostFunction, ARepeatedValueEvaluationIsNotRunAgain) {
  int runs = 0;
  const JetCostFunction<Decay> cost(Decay{&runs}, {2, 1}, 50);
  double a[2] = {1.3, 0.7}, c[1] = {0.4};
  const double* p[2] = {a, c};
  std::vector<double> first(50), again(50, -1.0);
  ASSERT_TRUE(cost.Evaluate(p, first.data(), nullptr));
  ASSERT_TRUE(cost.Evaluate(p, again.data(), nullptr));
  EXPECT_EQ(runs, 1);
  EXPECT_EQ(first, again);
  // Another value in any block is run, and gives its own residuals.
  c[0] = 0.5;
  std::vector<double> changed(50);
  ASSERT_TRUE(cost.Evaluate(p, changed.data(), nullptr));
  EXPECT_EQ(runs, 2);
  EXPECT_NE(changed, first);
  int fresh_runs = 0;
  const JetCostFunction<Decay> fresh(Decay{&fresh_runs}, {2, 1}, 50);
  std::vector<double> reference(50);
  ASSERT_TRUE(fresh.Evaluate(p, reference.data(), nullptr));
  EXPECT_EQ(changed, reference);
  // The first evaluation with derivatives there runs (a value evaluation
  // does not stand for one); a repeated one gives the same residuals and
  // Jacobian without running, also when one block's Jacobian is not asked.
  std::vector<double> ja(100), jc(50), r(50);
  double* j[2] = {ja.data(), jc.data()};
  ASSERT_TRUE(cost.Evaluate(p, r.data(), j));
  EXPECT_EQ(runs, 3);
  std::vector<double> ja2(100), jc2(50, -1.0), r2(50);
  double* only_first[2] = {ja2.data(), nullptr};
  ASSERT_TRUE(cost.Evaluate(p, r2.data(), only_first));
  EXPECT_EQ(runs, 3);
  EXPECT_EQ(r2, r);
  EXPECT_EQ(ja2, ja);
  double* both[2] = {ja2.data(), jc2.data()};
  ASSERT_TRUE(cost.Evaluate(p, r2.data(), both));
  EXPECT_EQ(jc2, jc);
  EXPECT_EQ(runs, 3);
  // And a Jet pass does not stand for a value evaluation: new parameters,
  // derivatives first, then values, runs twice.
  a[0] = 1.4;
  ASSERT_TRUE(cost.Evaluate(p, r.data(), j));
  ASSERT_TRUE(cost.Evaluate(p, r2.data(), nullptr));
  EXPECT_EQ(runs, 5);
}

// A functor that fails: the failure is kept too, and nothing is written.
struct Fails {
  int* runs;
  template <typename T>
  bool operator()(T const* const*, T*) const {
    ++*runs;
    return false;
  }
};

TEST(JetCostFunction, AFailedEvaluationIsKeptAsAFailure) {
  int runs = 0;
  const JetCostFunction<Fails> cost(Fails{&runs}, {1}, 3);
  const double x[1] = {2.0};
  const double* p[1] = {x};
  std::vector<double> r(3, 7.0), jx(3, 7.0);
  double* j[1] = {jx.data()};
  EXPECT_FALSE(cost.Evaluate(p, r.data(), nullptr));
  EXPECT_FALSE(cost.Evaluate(p, r.data(), nullptr));
  EXPECT_FALSE(cost.Evaluate(p, r.data(), j));
  EXPECT_FALSE(cost.Evaluate(p, r.data(), j));
  EXPECT_EQ(runs, 2);
  EXPECT_EQ(r, std::vector<double>(3, 7.0));
  EXPECT_EQ(jx, std::vector<double>(3, 7.0));
}

}  // namespace
}  // namespace qcar::fit::internal
