// fit/bounded_solver.h: a parameter that starts on its bound with the
// gradient pushing it out is held there, released when its gradient turns
// inward, and the solution is the bound-constrained least-squares optimum.
// The oracles are closed-form solutions of small linear least-squares
// problems (normal equations by hand), not Ceres. Ceres stops on its
// function tolerance, which leaves x within about sqrt(1e-15 cost) of the
// optimum: the tolerance 1e-7 is far inside the distance between the
// constrained and the unconstrained optima (0.5 or more).

#include "fit/bounded_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace qcar::fit::internal {
namespace {

// r = A x - b, A (rows x 2) and b fixed; the Jacobian is A.
struct Linear2 final : public ceres::SizedCostFunction<3, 2> {
  double a[3][2];
  double b[3];
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    for (int i = 0; i < 3; ++i) {
      r[i] = a[i][0] * p[0][0] + a[i][1] * p[0][1] - b[i];
      if (j && j[0]) {
        j[0][2 * i] = a[i][0];
        j[0][2 * i + 1] = a[i][1];
      }
    }
    return true;
  }
};

// The bounds of one parameter (infinite: none).
struct Box {
  double lower = -HUGE_VAL, upper = HUGE_VAL;
};

// Solves min |A x - b|^2 from x (updated) with the boxes of x0 and x1.
BoundedSolveSummary Solve(const double (&a)[3][2], const double (&b)[3], std::vector<double>& x, Box box0, Box box1) {
  auto* f = new Linear2;
  for (int i = 0; i < 3; ++i) {
    f->a[i][0] = a[i][0];
    f->a[i][1] = a[i][1];
    f->b[i] = b[i];
  }
  ceres::Problem problem;
  problem.AddResidualBlock(f, nullptr, x.data());
  const Box boxes[2] = {box0, box1};
  for (int i = 0; i < 2; ++i) {
    if (std::isfinite(boxes[i].lower)) problem.SetParameterLowerBound(x.data(), i, boxes[i].lower);
    if (std::isfinite(boxes[i].upper)) problem.SetParameterUpperBound(x.data(), i, boxes[i].upper);
  }
  ceres::Solver::Options o = BoundedSolverOptions();
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-15;
  o.parameter_tolerance = 1e-15;
  o.gradient_tolerance = 1e-15;
  const BoundedSolveSummary s = SolveBounded(o, &problem, x.data());
  EXPECT_TRUE(s.last.IsSolutionUsable()) << s.last.BriefReport();
  return s;
}

// r = (x0 + x1 - 2, x1 - 1, 0): the optimum is (1, 1).
constexpr double kCoupledA[3][2] = {{1, 1}, {0, 1}, {0, 0}};
constexpr double kCoupledB[3] = {2, 1, 0};

TEST(SolveBounded, AParameterPushedOutOfItsBoundIsHeldAndTheRestIsTheConstrainedOptimum) {
  // The unconstrained optimum is (-25/9, 14/9); with x0 >= 0 the optimum is
  // x0 = 0 and x1 minimizing sum (a_i1 x1 - b_i)^2, x1 = sum a_i1 b_i /
  // sum a_i1^2 = 1.
  const double a[3][2] = {{1, 1}, {1, 0}, {0, 2}};
  const double b[3] = {-3, -1, 4};
  std::vector<double> x = {0.0, 0.0};
  const BoundedSolveSummary s = Solve(a, b, x, {0.0}, {});
  EXPECT_EQ(s.held, 1);
  EXPECT_FALSE(s.released);
  const double x1 = (1 * -3 + 0 * -1 + 2 * 4) / (1.0 + 0.0 + 4.0);
  EXPECT_EQ(x[0], 0.0);
  EXPECT_NEAR(x[1], x1, 1e-7);
}

TEST(SolveBounded, AHeldParameterIsReleasedWhenItsGradientTurnsInward) {
  // From (0, 5) the gradient in x0 is x0 + x1 - 2 = 3 > 0 (pushed below 0:
  // held); with x0 = 0 the optimum is x1 = 1.5, where it is -0.5 (inward:
  // released); the optimum (1, 1) is inside the bound.
  std::vector<double> x = {0.0, 5.0};
  const BoundedSolveSummary s = Solve(kCoupledA, kCoupledB, x, {0.0}, {});
  EXPECT_EQ(s.held, 1);
  EXPECT_TRUE(s.released);
  EXPECT_NEAR(x[0], 1.0, 1e-7);
  EXPECT_NEAR(x[1], 1.0, 1e-7);
}

TEST(SolveBounded, AStartOnTheBoundWithTheGradientInwardHoldsNothing) {
  // From (0, 0): the gradient in x0 is -2 (inward).
  std::vector<double> x = {0.0, 0.0};
  const BoundedSolveSummary s = Solve(kCoupledA, kCoupledB, x, {0.0}, {-HUGE_VAL, 10.0});
  EXPECT_EQ(s.held, 0);
  EXPECT_NEAR(x[0], 1.0, 1e-7);
  EXPECT_NEAR(x[1], 1.0, 1e-7);
}

TEST(SolveBounded, AnUpperBoundPushedPastIsHeldToo) {
  // x1 <= 0.5 and the optimum wants x1 = 1: held at 0.5, x0 = 2 - 0.5
  // minimizes (x0 + 0.5 - 2)^2 alone.
  std::vector<double> x = {0.0, 0.5};
  const BoundedSolveSummary s = Solve(kCoupledA, kCoupledB, x, {}, {-HUGE_VAL, 0.5});
  EXPECT_EQ(s.held, 1);
  EXPECT_FALSE(s.released);
  EXPECT_EQ(x[1], 0.5);
  EXPECT_NEAR(x[0], 1.5, 1e-7);
}

}  // namespace
}  // namespace qcar::fit::internal
