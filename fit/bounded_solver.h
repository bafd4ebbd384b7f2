#pragma once
// Solving the fits whose parameters have bounds (the system fits by
// simulation and equation error, the rig's) with Ceres, without two wastes
// of its bounded mode.
//
// On a problem with bounds Ceres follows every trust-region step with a
// projected Armijo line search along the step (trust_region_minimizer.cc,
// DoLineSearch), up to 20 trials.
//
// 1. Its default cubic interpolation evaluates the gradient at every trial:
//    for a simulation-error fit that is a whole differentiated simulation
//    (a Jet pass, or 2P simulations by central differences). Quadratic
//    interpolation needs the trial's cost alone, one plain simulation. The
//    step the search starts from (the trust region's) is the same; only
//    the backtracking's choice of a shorter one differs.
// 2. A parameter that starts on its bound with the cost's gradient pushing
//    it outward (a candidate effect's force starting at its lower bound, on
//    a record without that effect) makes every step partly infeasible: the
//    projection removes that part, the decrease the search asks for never
//    comes, it backtracks all its trials, the step is refused, the radius
//    shrinks, and so on until the cost stops moving. Such a parameter is on
//    the active set of the bound-constrained problem (the Karush-Kuhn-Tucker
//    sign): it is held on its bound while the others are fitted, and if at
//    their optimum its gradient points inward it is released and the fit
//    goes on with everything free, within the same iteration budget. Only
//    the start is checked; a parameter that reaches a bound later is left
//    to Ceres.
//
// Turning the line search off altogether (projected Levenberg-Marquardt)
// was faster still but lost a multiple-shooting fit from a start 20 % off
// (tests/fit/test_system_fit.cc, RecoversDuffingParametersWithinTheir-
// Intervals), so the search stays.
//
// Measured on the Silverbox identification (experiments/benchmarks, one
// thread): 14.4 s before, 10.7 s with 1, 13.5 s with 2, 7.8 s with both;
// the same final model and test scores.
//
// Internal to fit/ (it includes Ceres).

#include <algorithm>
#include <cmath>
#include <vector>

#include <ceres/ceres.h>

namespace qcar::fit::internal {

// Silent, one thread, Levenberg-Marquardt, a line search that needs values
// only; the caller sets the iterations, tolerances, linear solver, threads.
inline ceres::Solver::Options BoundedSolverOptions() {
  ceres::Solver::Options o;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.line_search_interpolation_type = ceres::QUADRATIC;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  return o;
}

struct BoundedSolveSummary {
  ceres::Solver::Summary last;  // the last Ceres solve
  int iterations = 0;           // over every solve
  int held = 0;                 // parameters held on their bound at the start (0: one plain solve)
  bool released = false;        // they were released and the fit went on
};

namespace bounded_detail {

// The cost's gradient with respect to `block` (the other blocks held), or
// empty when it cannot be evaluated there.
inline std::vector<double> BlockGradient(ceres::Problem* problem, double* block) {
  ceres::Problem::EvaluateOptions options;
  options.parameter_blocks = {block};
  double cost = 0;
  std::vector<double> gradient;
  if (!problem->Evaluate(options, &cost, nullptr, &gradient, nullptr)) return {};
  for (double g : gradient) {
    if (!std::isfinite(g)) return {};
  }
  return gradient;
}

}  // namespace bounded_detail

// Solves `problem`, holding the parameters of `block` that start on a bound
// the gradient pushes them past (see above). `block` must be in the problem;
// a constant one is solved for the other blocks as it is.
inline BoundedSolveSummary SolveBounded(const ceres::Solver::Options& options, ceres::Problem* problem,
                                        double* block) {
  BoundedSolveSummary out;
  if (problem->IsParameterBlockConstant(block)) {
    ceres::Solve(options, problem, &out.last);
    out.iterations = static_cast<int>(out.last.iterations.size());
    return out;
  }
  const int n = problem->ParameterBlockSize(block);
  const auto lower = [&](int i) { return problem->GetParameterLowerBound(block, i); };
  const auto upper = [&](int i) { return problem->GetParameterUpperBound(block, i); };
  // On a bound, or past it (Ceres projects a start that is).
  const auto on_bound = [&](int i) { return block[i] <= lower(i) || block[i] >= upper(i); };
  // Pushed out: on the lower bound with a positive gradient, on the upper with a negative one.
  const auto pushed_out = [&](int i, double g) {
    return (block[i] <= lower(i) && g > 0) || (block[i] >= upper(i) && g < 0);
  };
  std::vector<int> held;
  bool any = false;
  for (int i = 0; i < n; ++i) any = any || on_bound(i);
  if (any) {
    const std::vector<double> g = bounded_detail::BlockGradient(problem, block);
    for (int i = 0; i < static_cast<int>(g.size()); ++i) {
      if (pushed_out(i, g[static_cast<std::size_t>(i)])) held.push_back(i);
    }
  }
  out.held = static_cast<int>(held.size());
  if (held.empty()) {
    ceres::Solve(options, problem, &out.last);
    out.iterations = static_cast<int>(out.last.iterations.size());
    return out;
  }
  if (out.held == n) {
    problem->SetParameterBlockConstant(block);
  } else {
    problem->SetManifold(block, new ceres::SubsetManifold(n, held));
  }
  ceres::Solve(options, problem, &out.last);
  out.iterations = static_cast<int>(out.last.iterations.size());
  if (out.held == n) {
    problem->SetParameterBlockVariable(block);
  } else {
    problem->SetManifold(block, nullptr);
  }
  if (!out.last.IsSolutionUsable()) return out;
  // Released when a held parameter's gradient now points inward.
  const std::vector<double> g = bounded_detail::BlockGradient(problem, block);
  bool inward = false;
  for (int i : held) {
    const double gi = g.empty() ? 0.0 : g[static_cast<std::size_t>(i)];
    if (gi != 0 && !pushed_out(i, gi)) inward = true;
  }
  if (!inward) return out;
  ceres::Solver::Options rest = options;
  rest.max_num_iterations = std::max(0, options.max_num_iterations - out.iterations);
  if (rest.max_num_iterations == 0) return out;
  out.released = true;
  ceres::Solve(rest, problem, &out.last);
  out.iterations += static_cast<int>(out.last.iterations.size());
  return out;
}

}  // namespace qcar::fit::internal
