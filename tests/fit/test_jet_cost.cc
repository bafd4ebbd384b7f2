// fit/jet_cost.h: one pass of Jets gives the Jacobian (checked against
// central differences of the values), and a repeated evaluation without
// derivatives at the same parameters returns the same residuals without
// running the functor again.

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
  // An evaluation with derivatives always runs.
  std::vector<double> ja(100), jc(50);
  double* j[2] = {ja.data(), jc.data()};
  ASSERT_TRUE(cost.Evaluate(p, changed.data(), j));
  EXPECT_EQ(runs, 3);
}

}  // namespace
}  // namespace qcar::fit::internal
