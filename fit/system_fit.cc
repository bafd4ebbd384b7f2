#include "fit/system_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include <ceres/ceres.h>

#include "fit/bounded_solver.h"
#include "fit/covariance.h"
#include "fit/jet_cost.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Rk4 = sim::ClassicRk4;

// The stage inputs of one contiguous range, tabulated once (they depend on
// the record only).
struct RangeInputs {
  SampleRange range;
  std::vector<double> table;
  int substeps = 1;
  // The table entry where sample `row` (inside the range) starts.
  const double* At(int row) const {
    return table.data() + static_cast<std::size_t>(row - range.begin) * static_cast<std::size_t>(substeps) *
                              Rk4::kStages;
  }
};

RangeInputs Tabulate(const SystemRecord& record, SampleRange range, int substeps, sim::InputHold hold) {
  RangeInputs inputs;
  inputs.range = range;
  inputs.substeps = substeps;
  inputs.table = sim::TabulateStageInputs<Rk4>(record.u, static_cast<std::size_t>(range.begin),
                                               static_cast<std::size_t>(range.size()), substeps, hold);
  return inputs;
}

// The scale of the record's output, for weights and the divergence limit.
struct OutputScale {
  double weight = 1;  // 1 / std(y)
  double limit = 0;   // |y_sim| beyond this is divergence
};

OutputScale ScaleOf(const SystemRecord& record, const std::vector<SampleRange>& ranges, double factor) {
  const Moments m = RangeMoments(record.y, ranges);
  double largest = 0;
  for (const SampleRange& r : ranges) {
    for (int i = r.begin; i < r.end; ++i) largest = std::max(largest, std::abs(record.y[static_cast<std::size_t>(i)]));
  }
  OutputScale s;
  const double spread = m.std > 0 ? m.std : std::max(largest, 1e-300);
  s.weight = 1 / spread;
  s.limit = factor * (largest + spread);
  return s;
}

// One simulated segment: samples [begin, begin + scored) are scored; with
// `continues` the run goes one sample further and its end state is compared
// with the next segment's start (the third parameter block).
struct SegmentFunctor {
  const OscillatorStructure* structure;
  const double* y;  // measured output at the segment's first sample
  const double* inputs;
  int scored;
  bool continues;
  int substeps;
  double sample_period;
  double weight;
  double continuity;
  double limit;
  int states;

  template <typename T>
  bool operator()(T const* const* blocks, T* residuals) const {
    std::vector<T> x_end(static_cast<std::size_t>(states));
    const int count = scored + (continues ? 1 : 0);
    const bool ok = structure->Simulate(
        blocks[0], blocks[1], inputs, count, substeps, sample_period,
        [&](int k, const T& simulated) {
          if (!(std::abs(ScalarValue(simulated)) <= limit)) return false;
          if (k < scored) residuals[k] = (simulated - y[k]) * weight;
          return true;
        },
        x_end.data());
    if (!ok) return false;
    if (continues) {
      for (int j = 0; j < states; ++j) residuals[scored + j] = (x_end[static_cast<std::size_t>(j)] - blocks[2][j]) * continuity;
    }
    return true;
  }
};

using SegmentCost = internal::JetCostFunction<SegmentFunctor>;

struct Segment {
  SampleRange rows;
  bool continues = false;
  const RangeInputs* inputs = nullptr;
};

std::vector<Segment> CutSegments(const std::vector<RangeInputs>& ranges, int segment_samples) {
  std::vector<Segment> segments;
  for (const RangeInputs& r : ranges) {
    const int n = r.range.size();
    const int pieces = segment_samples > 0 ? std::max(1, n / segment_samples) : 1;
    for (int p = 0; p < pieces; ++p) {
      Segment s;
      s.rows = {r.range.begin + static_cast<int>(static_cast<long long>(n) * p / pieces),
                r.range.begin + static_cast<int>(static_cast<long long>(n) * (p + 1) / pieces)};
      s.continues = p + 1 < pieces;
      s.inputs = &r;
      segments.push_back(s);
    }
  }
  return segments;
}

// The output's rate at `row` by central differences within [begin, end).
double RateAt(const std::vector<double>& y, int row, SampleRange range, double dt) {
  const int lo = std::max(range.begin, row - 1), hi = std::min(range.end - 1, row + 1);
  if (hi <= lo) return 0;
  return (y[static_cast<std::size_t>(hi)] - y[static_cast<std::size_t>(lo)]) / ((hi - lo) * dt);
}

std::vector<double> GuessState(const OscillatorStructure& structure, const SystemRecord& record,
                               const std::vector<double>& theta, SampleRange rows, SampleRange range) {
  return structure.InitialStateGuess(theta, record.y[static_cast<std::size_t>(rows.begin)],
                                     RateAt(record.y, rows.begin, range, record.sample_period));
}

// The parameters' bounds on the problem (theta is in units of each
// parameter's scale), theta moved inside them. A lower bound of 0 (the mass,
// an effect's force) is kept strictly positive.
void BoundTheta(const OscillatorStructure& structure, ceres::Problem* problem, std::vector<double>* theta) {
  const std::vector<ParameterInfo> info = structure.Describe();
  for (std::size_t i = 0; i < info.size(); ++i) {
    const ParameterInfo& p = info[i];
    double lower = -HUGE_VAL, upper = HUGE_VAL;
    if (std::isfinite(p.lower)) {
      lower = p.lower == 0 ? 1e-9 : p.lower / p.scale;
      problem->SetParameterLowerBound(theta->data(), static_cast<int>(i), lower);
    }
    if (std::isfinite(p.upper)) {
      upper = p.upper / p.scale;
      problem->SetParameterUpperBound(theta->data(), static_cast<int>(i), upper);
    }
    (*theta)[i] = std::clamp((*theta)[i], lower, upper);
  }
}

struct Solved {
  std::vector<double> theta;
  std::vector<std::vector<double>> states;
  int iterations = 0;
  bool usable = false;
  std::string message;
};

// Builds and solves the shooting problem over `segments` from theta and the
// segments' initial states; theta is held when `hold_theta`.
Solved Solve(const OscillatorStructure& structure, const SystemRecord& record, const std::vector<Segment>& segments,
             std::vector<double> theta, std::vector<std::vector<double>> states, const OutputScale& scale,
             const SimulationFitOptions& options, bool hold_theta) {
  const int P = structure.ParameterCount();
  const int S = structure.StateCount();
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  problem.AddParameterBlock(theta.data(), P);
  for (auto& x : states) problem.AddParameterBlock(x.data(), S);
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const Segment& seg = segments[s];
    SegmentFunctor f{&structure,
                     record.y.data() + seg.rows.begin,
                     seg.inputs->At(seg.rows.begin),
                     seg.rows.size(),
                     seg.continues,
                     seg.inputs->substeps,
                     record.sample_period,
                     scale.weight,
                     options.shooting.continuity_weight * std::sqrt(static_cast<double>(seg.rows.size())),
                     scale.limit,
                     S};
    std::vector<int> sizes = {P, S};
    if (seg.continues) sizes.push_back(S);
    const int residuals = seg.rows.size() + (seg.continues ? S : 0);
    std::vector<double*> blocks = {theta.data(), states[s].data()};
    if (seg.continues) blocks.push_back(states[s + 1].data());
    problem.AddResidualBlock(new SegmentCost(f, sizes, residuals), nullptr, blocks);
  }
  if (hold_theta) {
    problem.SetParameterBlockConstant(theta.data());
  } else {
    BoundTheta(structure, &problem, &theta);
  }
  ceres::Solver::Options solver = internal::BoundedSolverOptions();
  solver.linear_solver_type = segments.size() > 2 ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  solver.gradient_tolerance = 1e-14;
  solver.num_threads = std::max(1, options.threads);
  const internal::BoundedSolveSummary bounded = internal::SolveBounded(solver, &problem, theta.data());
  const ceres::Solver::Summary& result = bounded.last;
  Solved out;
  out.iterations = bounded.iterations;
  out.usable = result.IsSolutionUsable() && result.termination_type != ceres::FAILURE;
  out.message = result.BriefReport();
  out.theta = std::move(theta);
  out.states = std::move(states);
  return out;
}

// Simulated output minus measured, over a segment (doubles); false on divergence.
bool SegmentError(const OscillatorStructure& structure, const SystemRecord& record, const Segment& seg,
                  const std::vector<double>& theta, const std::vector<double>& x0, double limit, double* sse,
                  std::vector<double>* x_end) {
  const double* y = record.y.data() + seg.rows.begin;
  x_end->assign(static_cast<std::size_t>(structure.StateCount()), 0.0);
  double sum = 0;
  const bool ok = structure.Simulate(
      theta.data(), x0.data(), seg.inputs->At(seg.rows.begin), seg.rows.size() + (seg.continues ? 1 : 0),
      seg.inputs->substeps, record.sample_period,
      [&](int k, double simulated) {
        if (!(std::abs(simulated) <= limit)) return false;
        if (k < seg.rows.size()) sum += (simulated - y[k]) * (simulated - y[k]);
        return true;
      },
      x_end->data());
  *sse = sum;
  return ok;
}

SimulationFitSummary Summarize(const OscillatorStructure& structure, const SystemRecord& record,
                               const std::vector<Segment>& segments, Solved solved, const OutputScale& scale) {
  SimulationFitSummary summary;
  summary.iterations = solved.iterations;
  summary.usable = solved.usable;
  summary.message = solved.message;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    double sse = 0;
    std::vector<double> x_end;
    if (!SegmentError(structure, record, segments[s], solved.theta, solved.states[s], scale.limit, &sse, &x_end)) {
      summary.usable = false;
      summary.message = "the simulation diverges at the solution";
    }
    summary.sse += sse;
    summary.samples += segments[s].rows.size();
    summary.segments.push_back(segments[s].rows);
    if (segments[s].continues) {
      for (std::size_t j = 0; j < x_end.size(); ++j) {
        summary.max_gap = std::max(summary.max_gap, std::abs(x_end[j] - solved.states[s + 1][j]));
      }
    }
  }
  summary.theta = std::move(solved.theta);
  summary.initial_states = std::move(solved.states);
  return summary;
}

// Whether the model can be simulated over every segment from its start.
bool StartIsFinite(const OscillatorStructure& structure, const SystemRecord& record,
                   const std::vector<Segment>& segments, const std::vector<double>& theta,
                   const std::vector<std::vector<double>>& states, double limit) {
  for (std::size_t s = 0; s < segments.size(); ++s) {
    double sse = 0;
    std::vector<double> x_end;
    if (!SegmentError(structure, record, segments[s], theta, states[s], limit, &sse, &x_end)) return false;
  }
  return true;
}

void CheckRanges(const SystemRecord& record, const std::vector<SampleRange>& ranges) {
  for (const SampleRange& r : ranges) {
    if (r.begin < 0 || r.end > record.size() || r.size() < 2) {
      throw std::invalid_argument("a fit range is empty or outside the record");
    }
  }
}

}  // namespace

bool SimulationFitOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (substeps < 1 || substeps > 1000) return fail("substeps must be 1..1000");
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (shooting.segment_samples < 0) return fail("shooting segment length must be >= 0");
  if (!(shooting.continuity_weight > 0)) return fail("continuity weight must be > 0");
  if (!(divergence_factor > 1)) return fail("divergence factor must be > 1");
  if (threads < 1) return fail("threads must be >= 1");
  return true;
}

SimulationFitSummary FitBySimulationError(const OscillatorStructure& structure, const SystemRecord& record,
                                          const std::vector<SampleRange>& ranges, const std::vector<double>& theta0,
                                          const SimulationFitOptions& options,
                                          const std::vector<std::vector<double>>* start_states) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  if (static_cast<int>(theta0.size()) != structure.ParameterCount()) {
    throw std::invalid_argument("FitBySimulationError: wrong number of parameters");
  }
  CheckRanges(record, ranges);
  std::vector<RangeInputs> inputs;
  for (const SampleRange& r : ranges) inputs.push_back(Tabulate(record, r, options.substeps, options.hold));
  const OutputScale scale = ScaleOf(record, ranges, options.divergence_factor);

  std::vector<double> theta = theta0;
  // Multiple shooting first, when asked for.
  std::vector<std::vector<double>> first_states;
  if (options.shooting.segment_samples > 0) {
    const std::vector<Segment> segments = CutSegments(inputs, options.shooting.segment_samples);
    std::vector<std::vector<double>> states;
    for (const Segment& s : segments) {
      states.push_back(GuessState(structure, record, theta, s.rows, s.inputs->range));
    }
    if (StartIsFinite(structure, record, segments, theta, states, scale.limit)) {
      Solved shot = Solve(structure, record, segments, theta, states, scale, options, false);
      if (shot.usable) {
        theta = shot.theta;
        for (std::size_t s = 0; s < segments.size(); ++s) {
          if (s == 0 || !segments[s - 1].continues) first_states.push_back(shot.states[s]);
        }
      }
    }
  }
  // Single shooting: one segment per range.
  const std::vector<Segment> segments = CutSegments(inputs, 0);
  std::vector<std::vector<double>> states = first_states;
  if (states.empty() && start_states && start_states->size() == segments.size()) states = *start_states;
  if (states.size() != segments.size()) {
    states.clear();
    for (const Segment& s : segments) states.push_back(GuessState(structure, record, theta, s.rows, s.inputs->range));
  }
  if (!StartIsFinite(structure, record, segments, theta, states, scale.limit)) {
    SimulationFitSummary failed;
    failed.theta = theta;
    failed.message = "the simulation diverges at the starting point";
    for (const Segment& s : segments) failed.segments.push_back(s.rows);
    failed.initial_states = states;
    failed.sse = HUGE_VAL;
    return failed;
  }
  return Summarize(structure, record, segments, Solve(structure, record, segments, theta, states, scale, options, false),
                   scale);
}

// ---------------------------------------------------------------- equation error

namespace {

struct EquationFunctor {
  const OscillatorStructure* structure;
  const double *y, *v, *a, *u;
  int count;
  int substeps;
  double sample_period;

  template <typename T>
  bool operator()(T const* const* blocks, T* residuals) const {
    return structure->EquationResiduals(blocks[0], y, v, a, u, count, substeps, sample_period, residuals);
  }
};

}  // namespace

SimulationFitSummary FitByEquationError(const OscillatorStructure& structure, const SystemRecord& record,
                                        const std::vector<SampleRange>& ranges, const std::vector<double>& theta0,
                                        const EquationErrorOptions& options) {
  CheckRanges(record, ranges);
  std::string error;
  if (!options.differentiator.IsValid(&error)) throw std::invalid_argument(error);
  const int P = structure.ParameterCount();
  std::vector<double> theta = theta0;
  // Rates per range (a range is contiguous in time).
  std::vector<std::vector<double>> rates, accelerations, outputs, inputs;
  for (const SampleRange& r : ranges) {
    std::vector<double> y(record.y.begin() + r.begin, record.y.begin() + r.end);
    rates.push_back(SavitzkyGolay(y, record.sample_period, 1, options.differentiator));
    accelerations.push_back(SavitzkyGolay(y, record.sample_period, 2, options.differentiator));
    outputs.push_back(std::move(y));
    inputs.emplace_back(record.u.begin() + r.begin, record.u.begin() + r.end);
  }
  ceres::Problem problem;
  problem.AddParameterBlock(theta.data(), P);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    EquationFunctor f{&structure,           outputs[i].data(), rates[i].data(),      accelerations[i].data(),
                      inputs[i].data(),     ranges[i].size(),  options.substeps,     record.sample_period};
    problem.AddResidualBlock(new internal::JetCostFunction<EquationFunctor>(f, {P}, ranges[i].size()), nullptr,
                             theta.data());
  }
  BoundTheta(structure, &problem, &theta);
  ceres::Solver::Options solver = internal::BoundedSolverOptions();
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  const internal::BoundedSolveSummary bounded = internal::SolveBounded(solver, &problem, theta.data());
  const ceres::Solver::Summary& result = bounded.last;
  SimulationFitSummary summary;
  summary.iterations = bounded.iterations;
  summary.usable = result.IsSolutionUsable();
  summary.message = result.BriefReport();
  summary.theta = theta;
  summary.segments = ranges;
  for (const SampleRange& r : ranges) summary.samples += r.size();
  summary.sse = 2 * result.final_cost * structure.scales.force * structure.scales.force;  // equation units^2
  return summary;
}

// ---------------------------------------------------------------- free runs

const char* ToString(InitialState rule) {
  switch (rule) {
    case InitialState::kEstimate: return "estimate";
    case InitialState::kRest: return "rest";
    case InitialState::kPeriodic: return "periodic";
    case InitialState::kGiven: return "given";
  }
  return "estimate";
}

InitialState ParseInitialState(const std::string& text) {
  if (text == "estimate") return InitialState::kEstimate;
  if (text == "rest") return InitialState::kRest;
  if (text == "periodic") return InitialState::kPeriodic;
  throw std::invalid_argument("unknown initial state '" + text + "' (expected estimate, rest or periodic)");
}

namespace {

// Simulates from x0 over a tabulated input; y gets the output (NaN after a divergence).
bool RunOver(const OscillatorStructure& structure, const double* table, int count, int substeps, double period,
             const std::vector<double>& theta, const std::vector<double>& x0, double limit, std::vector<double>* y,
             std::vector<double>* x_end) {
  y->assign(static_cast<std::size_t>(count), kNaN);
  x_end->assign(static_cast<std::size_t>(structure.StateCount()), 0.0);
  return structure.Simulate(
      theta.data(), x0.data(), table, count, substeps, period,
      [&](int k, double simulated) {
        if (!(std::abs(simulated) <= limit)) return false;
        (*y)[static_cast<std::size_t>(k)] = simulated;
        return true;
      },
      x_end->data());
}

}  // namespace

std::vector<double> PeriodicInitialState(const OscillatorStructure& structure, const std::vector<double>& u,
                                         double sample_period, const std::vector<double>& theta, int substeps,
                                         sim::InputHold hold) {
  std::vector<double> wrapped = u;
  wrapped.push_back(u.front());  // the step from the last sample back to the first
  const std::vector<double> table =
      sim::TabulateStageInputs<Rk4>(wrapped, 0, wrapped.size(), substeps, hold);
  std::vector<double> x = structure.InitialStateGuess(theta, 0.0, 0.0);
  std::vector<double> y, x_end;
  for (int period = 0; period < 200; ++period) {
    if (!RunOver(structure, table.data(), static_cast<int>(wrapped.size()), substeps, sample_period, theta, x,
                 HUGE_VAL, &y, &x_end)) {
      break;
    }
    double change = 0;
    for (std::size_t j = 0; j < x.size(); ++j) change = std::max(change, std::abs(x_end[j] - x[j]));
    x = x_end;
    if (change < 1e-10) break;
  }
  return x;
}

std::vector<double> SimulateInput(const OscillatorStructure& structure, const std::vector<double>& u,
                                  double sample_period, const std::vector<double>& theta,
                                  const std::vector<double>& x0, int substeps, sim::InputHold hold, bool* diverged) {
  const std::vector<double> table = sim::TabulateStageInputs<Rk4>(u, 0, u.size(), substeps, hold);
  std::vector<double> y, x_end;
  const bool ok = RunOver(structure, table.data(), static_cast<int>(u.size()), substeps, sample_period, theta, x0,
                          HUGE_VAL, &y, &x_end);
  if (diverged) *diverged = !ok;
  return y;
}

FreeRun RunFree(const OscillatorStructure& structure, const SystemRecord& record, SampleRange range,
                const std::vector<double>& theta, const FreeRunOptions& options) {
  CheckRanges(record, {range});
  FreeRun run;
  const int skip = std::clamp(options.init_samples, 0, range.size() - 1);
  const RangeInputs inputs = Tabulate(record, range, options.substeps, options.hold);
  const OutputScale scale = ScaleOf(record, {range}, options.divergence_factor);
  switch (options.initial) {
    case InitialState::kGiven:
      if (options.x0.size() != static_cast<std::size_t>(structure.StateCount())) {
        throw std::invalid_argument("RunFree: the given initial state has " + std::to_string(options.x0.size()) +
                                    " values, the structure " + std::to_string(structure.StateCount()));
      }
      run.x0 = options.x0;
      break;
    case InitialState::kRest:
      run.x0 = structure.InitialStateGuess(theta, 0.0, 0.0);
      break;
    case InitialState::kPeriodic:
      run.x0 = PeriodicInitialState(structure,
                                    std::vector<double>(record.u.begin() + range.begin, record.u.begin() + range.end),
                                    record.sample_period, theta, options.substeps, options.hold);
      break;
    case InitialState::kEstimate: {
      const SampleRange first{range.begin, range.begin + skip};
      run.x0 = GuessState(structure, record, theta, first.size() > 0 ? first : range, range);
      if (skip >= 2) {
        Segment seg{first, false, &inputs};
        SimulationFitOptions fit;
        fit.max_iterations = 30;
        fit.substeps = options.substeps;
        fit.hold = options.hold;
        fit.divergence_factor = options.divergence_factor;
        if (StartIsFinite(structure, record, {seg}, theta, {run.x0}, scale.limit)) {
          const Solved solved = Solve(structure, record, {seg}, theta, {run.x0}, scale, fit, true);
          if (solved.usable) run.x0 = solved.states[0];
        }
      }
      break;
    }
  }
  std::vector<double> x_end;
  run.diverged = !RunOver(structure, inputs.At(range.begin), range.size(), options.substeps, record.sample_period,
                          theta, run.x0, scale.limit, &run.y, &x_end);
  const SampleRange scored{range.begin + skip, range.end};
  run.scored = scored.size();
  if (run.diverged) {
    run.rmse = run.nrmse = HUGE_VAL;
    run.fit_pct = -HUGE_VAL;
    return run;
  }
  double sse = 0;
  for (int i = scored.begin; i < scored.end; ++i) {
    const double e = run.y[static_cast<std::size_t>(i - range.begin)] - record.y[static_cast<std::size_t>(i)];
    sse += e * e;
  }
  const Moments m = RangeMoments(record.y, {scored});
  run.rmse = std::sqrt(sse / std::max(1, run.scored));
  run.nrmse = m.std > 0 ? run.rmse / m.std : kNaN;
  run.fit_pct = 100 * (1 - run.nrmse);
  return run;
}

bool SimulationResiduals(const OscillatorStructure& structure, const SystemRecord& record, SampleRange range,
                         const std::vector<double>& theta, const std::vector<double>& x0,
                         const SimulationFitOptions& options, std::vector<double>* residuals,
                         std::vector<double>* jacobian) {
  CheckRanges(record, {range});
  const int P = structure.ParameterCount();
  const int S = structure.StateCount();
  const RangeInputs inputs = Tabulate(record, range, options.substeps, options.hold);
  const OutputScale scale = ScaleOf(record, {range}, options.divergence_factor);
  SegmentFunctor f{&structure, record.y.data() + range.begin, inputs.At(range.begin), range.size(), false,
                   options.substeps, record.sample_period, scale.weight, 1.0, scale.limit, S};
  const SegmentCost cost(f, {P, S}, range.size());
  residuals->assign(static_cast<std::size_t>(range.size()), 0.0);
  // (No continuity block: the segment does not continue; the null third
  // entry keeps GCC from warning about a read the `continues` test rules out.)
  const double* blocks[] = {theta.data(), x0.data(), nullptr};
  if (!jacobian) return cost.Evaluate(blocks, residuals->data(), nullptr);
  std::vector<double> jt(static_cast<std::size_t>(range.size() * P)), jx(static_cast<std::size_t>(range.size() * S));
  double* jacobians[] = {jt.data(), jx.data()};
  if (!cost.Evaluate(blocks, residuals->data(), jacobians)) return false;
  jacobian->assign(static_cast<std::size_t>(range.size() * (P + S)), 0.0);
  for (int r = 0; r < range.size(); ++r) {
    std::copy(jt.begin() + r * P, jt.begin() + (r + 1) * P, jacobian->begin() + r * (P + S));
    std::copy(jx.begin() + r * S, jx.begin() + (r + 1) * S, jacobian->begin() + r * (P + S) + P);
  }
  return true;
}

std::vector<double> SimulationStandardErrors(const OscillatorStructure& structure, const SystemRecord& record,
                                             const SimulationFitSummary& fit, const SimulationFitOptions& options) {
  const int P = structure.ParameterCount();
  const int S = structure.StateCount();
  std::vector<double> errors(static_cast<std::size_t>(P), kNaN);
  const int k = P + S * static_cast<int>(fit.segments.size());
  if (fit.samples <= k || !fit.usable) return errors;
  // Residuals and Jacobian in output SI (SimulationResiduals weights each
  // range by 1 / std(y) on it; the weights are taken out again).
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(fit.samples, k);
  int row = 0;
  double sse = 0;
  for (std::size_t s = 0; s < fit.segments.size(); ++s) {
    const SampleRange rows = fit.segments[s];
    std::vector<double> residuals, block;
    if (!SimulationResiduals(structure, record, rows, fit.theta, fit.initial_states[s], options, &residuals, &block)) {
      return errors;
    }
    const double unweight = 1 / ScaleOf(record, {rows}, options.divergence_factor).weight;
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
        block.data(), rows.size(), P + S);
    jacobian.block(row, 0, rows.size(), P) = unweight * j.leftCols(P);
    jacobian.block(row, P + S * static_cast<int>(s), rows.size(), S) = unweight * j.rightCols(S);
    for (double r : residuals) sse += r * r * unweight * unweight;
    row += rows.size();
  }
  const double variance = sse / (fit.samples - k);
  const std::vector<double> all = GaussNewtonStandardErrors(jacobian, variance);
  std::copy(all.begin(), all.begin() + P, errors.begin());
  return errors;
}

}  // namespace qcar::fit
