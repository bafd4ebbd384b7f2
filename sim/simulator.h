#pragma once
// Running a quarter car over a road: building the model of the kind asked
// for, integrating it by classic fixed-step RK4 from static equilibrium, and
// reducing the response to the metrics.
//
// The per-step path (sim/quarter_car.h + sim/runge_kutta.h) does no allocation
// and no virtual dispatch: the road is tabulated at the stage times once per
// block of steps, outside it, and the observers (metrics, time series, domain
// monitors) are plain inline code in the loop. Laws with effects run on a
// separate system with extra states (sim/quarter_car_effects.h) through the
// same loop; without effects the 4-state QuarterCar runs exactly as before.

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/force_law.h"
#include "model/vehicle.h"
#include "sim/equilibrium.h"
#include "sim/metrics.h"
#include "sim/quarter_car.h"
#include "sim/quarter_car_effects.h"
#include "sim/road.h"
#include "sim/runge_kutta.h"

namespace qcar::sim {

// Which laws run (qcar sim --model).
enum class ModelKind {
  kNonlinear,      // the full laws
  kLinearFit,      // the linear laws fitted to the same data (the paper's comparison)
  kTangentLinear,  // the full laws linearised at static equilibrium
};
const char* ToString(ModelKind kind);
ModelKind ParseModelKind(const std::string& text, const std::string& context);

// A quarter car ready to run: its laws, its static point and what it looks
// like for small signals there.
struct QuarterCarSetup {
  ModelKind kind = ModelKind::kNonlinear;
  QuarterCarParameters parameters;  // static compressions filled in
  StaticEquilibrium equilibrium;
  EffectiveParameters effective;
  std::vector<std::string> warnings;
  // The laws' effects (version-2 component models), only for kNonlinear.
  // When any() the run uses QuarterCarWithEffects (sim/quarter_car_effects.h);
  // otherwise the 4-state QuarterCar, as before effects existed.
  EffectLaws effects;
};

// With effects: kNonlinear runs them (stateful ones as extra states);
// kLinearFit runs the linear fits, which have none (a warning says so);
// kTangentLinear linearises each law with its memoryless effects at the
// static point, stateful effects taken at rest and their dynamics ignored
// (a warning says so). A law with a `drift` effect runs with the drift at
// the start of its test record (t = 0), with a warning.
// Throws InputError when the kind needs a linear fit the vehicle lacks, or
// there is no static equilibrium (or it lies outside a law's domain under
// Extrapolation::kError).
//
// Scheduled laws (version-4 and -5 component models) need a ScheduleSignal
// of their role in `schedules`: the effects and a scheduled polynomial run
// with their parameters at s(t) (kNonlinear), the statics and the
// tangent-linear model at s(0). Throws InputError for a scheduled law
// without a signal (naming its effects[i].schedule or coefficient_schedule)
// and for a signal that leaves the law's schedule
// domain (naming its schedule.domain). Signals no law uses are ignored here
// (the command line refuses them).
QuarterCarSetup BuildQuarterCar(const model::Vehicle& vehicle, ModelKind kind,
                                model::Extrapolation extrapolation,
                                const std::vector<ScheduleSignal>& schedules = {});

// The domains of the joint laws' other regressors (model/joint_law.h) in
// vehicle coordinates, for the domain monitor (sim/metrics.h): the damper's
// displacement and the spring's velocity regressor, where the laws have them.
JointDomains JointDomainsOf(const EffectLaws& effects);

// Work limits, checked before anything is allocated or integrated, so that a
// typo in --t-end or --dt is a clear error instead of hours of work or an
// out-of-memory crash. Both can be raised (qcar sim --max-steps, --max-rows;
// qcar sweep --max-steps). 10^8 steps is 28 h of simulated time at 1 ms and
// takes about 33 s of CPU here with the error estimate (3.3 s per 10^7 steps,
// light preset); 5 * 10^6 time-series rows take about 1.2 GB (80 bytes each
// in memory, about 150 more as CSV text).
inline constexpr std::int64_t kDefaultMaxSteps = 100'000'000;
inline constexpr std::int64_t kDefaultMaxSeriesRows = 5'000'000;

// The relative error above which Simulate warns (on a metric or a force).
inline constexpr double kErrorWarningLevel = 1e-3;

struct SimulationOptions {
  double t_end = 0.0;             // s
  double dt = 0.0;                // s; 0 chooses DefaultTimeStep
  int every = 1;                  // keep every K-th step in the time series
  bool keep_series = true;        // false: metrics only
  bool estimate_error = true;     // run the step-doubling comparison
  double divergence_limit = 10.0; // m: a displacement beyond this is divergence
  std::int64_t max_steps = kDefaultMaxSteps;            // RK4 steps of the run
  std::int64_t max_series_rows = kDefaultMaxSeriesRows; // kept time-series rows

  // Empty when valid, else what is wrong (in the terms of the CLI options).
  std::string Validate() const;
};

// dt from the highest natural frequency (50 steps per period) and the road's
// own highest frequency (20 steps per period), rounded down to 1, 2 or 5
// times a power of ten.
double DefaultTimeStep(const EffectiveParameters& effective, const Road& road);

// The grid Simulate integrates on: the whole number of steps that reaches
// t_end exactly with h <= requested (h = t_end / steps). Throws InputError
// when that is more than max_steps steps (counted in floating point first,
// so that no count overflows), naming t_end, dt and the limit.
struct StepGrid {
  std::int64_t steps = 0;
  double h = 0.0;  // s
};
StepGrid ChooseStepGrid(double t_end, double requested, std::int64_t max_steps = kDefaultMaxSteps);

// The whole response, in SI, displacements from static equilibrium.
struct TimeSeries {
  std::vector<double> t, road, x_s, v_s, a_s, x_u, v_u, a_u, susp_travel, tire_force;
  std::size_t size() const { return t.size(); }
};

// The time series as CSV with units in the header (the `qcar sim --out`
// format): t, road, x_s, v_s, a_s, x_u, v_u, a_u, susp_travel, tire_force.
std::string TimeSeriesCsv(const TimeSeries& series);

// DomainExcursion and Metrics: sim/metrics.h.

// Step doubling: the run is repeated at dt/2 in lockstep and the RK4 error of
// the dt solution estimated as |y_dt - y_dt/2| 2^4 / (2^4 - 1) (Richardson;
// valid while RK4 is fourth order, which is why a road's jump is integrated
// in two pieces, see Simulate). It covers the states, the forces they drive
// (suspension = spring + damper, and the tire's contact force; a coarse step
// can leave the displacements accurate and a stiff tire's force not), and
// every metric: the dt/2 run feeds its own MetricsObserver at the same sample
// times, so a metric's estimate is its own dt against dt/2 difference.
struct MetricError {
  const MetricDefinition* metric = nullptr;
  std::optional<double> at_dt, at_half_dt;  // the metric in the two runs
  double estimate = 0;  // |at_dt - at_half_dt| 16/15; infinite if only one run defines it
  double relative = 0;  // estimate / |at_half_dt|; 0 when both are 0
};

struct ErrorEstimate {
  bool computed = false;
  double x_s = 0, v_s = 0, x_u = 0, v_u = 0;   // max over the run, SI
  double x_s_relative = 0;                     // x_s error / peak |x_s|
  double suspension_force = 0, tire_force = 0; // N, max over the run
  double suspension_force_relative = 0;        // / the static suspension force
  double tire_force_relative = 0;              // / the static tire load
  std::vector<MetricError> metrics;            // one per defined metric
  // The largest relative error among the metrics and the two forces, and
  // the name of what has it ("" when none).
  double worst_relative = 0;
  std::string worst;
};

struct SimulationSummary {
  ModelKind kind = ModelKind::kNonlinear;
  double dt = 0.0;
  std::int64_t steps = 0;
  double t_end = 0.0;
  StaticEquilibrium equilibrium;
  EffectiveParameters effective;
  Metrics metrics;
  ErrorEstimate error;
  std::vector<DomainExcursion> domains;
  std::vector<std::string> warnings;
  TimeSeries series;
};

// The warning Simulate gives when step h is too long for the shortest lag of
// `effects` (RK4's stability limit), or "" (shared with sim/batch.cc).
std::string LagStepWarning(const EffectLaws& effects, double h);
// The warning for a tire effect that reads the tire's rate (tire damping) on
// a road that jumps (an ideal step): the jump's slope, a Dirac impulse, is
// not applied (sim/road.h), or "" (shared with sim/batch.cc).
std::string JumpSlopeWarning(const EffectLaws& effects, const Road& road);

// Throws InputError for invalid options, a run above the work limits (steps,
// time-series rows), a diverging or NaN solution, or the first excursion out
// of a law's domain under Extrapolation::kError.
//
// A road that jumps (an ideal step at t > 0) is integrated across the jump
// in two pieces (StepAcrossJump), so RK4 keeps its fourth order there and the
// Richardson factor of the error estimate stays right; the samples stay on
// the uniform grid. Warnings: a user dt above 1/(10 f_max), and any metric or
// force whose estimated relative error exceeds kErrorWarningLevel.
SimulationSummary Simulate(const QuarterCarSetup& setup, const Road& road, const SimulationOptions& options);

// The step of the grid (t_n = n h) across which `road` jumps, t_n < T <= t_n+1,
// or -1 when it does not jump inside the first `steps` steps.
std::int64_t JumpStep(const Road& road, double h, std::int64_t steps);

// One step of `Method` from t0 to t1 over a road that jumps at T, t0 < T <= t1:
// to T on the road's left limit, then on from T. Each piece sees a smooth
// input, so the step keeps the method's order; a step straight across the
// jump would make the local error O(h) (the stages sample both sides). As
// RungeKuttaStep, `derivative_at_start` returns f(y(t0)). Shared by Simulate
// and the batched engine (per lane), so both compute the same numbers.
template <class Method, class System, class StateT>
void StepAcrossJump(const System& system, const Road& road, double t0, double jump, double t1, StateT& y,
                    StateT& derivative_at_start) {
  decltype(RoadInputAt(system, road, t0)) inputs[Method::kStages];
  const double before = jump - t0;
  for (int s = 0; s < Method::kStages; ++s) {
    inputs[s] = LeftInputAt(system, road, std::min(t0 + Method::C[s] * before, jump));
  }
  RungeKuttaStep<Method>(system, inputs, before, y, derivative_at_start);
  const double after = t1 - jump;
  if (!(after > 0)) return;
  for (int s = 0; s < Method::kStages; ++s) inputs[s] = RoadInputAt(system, road, jump + Method::C[s] * after);
  StateT unused;
  RungeKuttaStep<Method>(system, inputs, after, y, unused);
}

// The plain fixed-step loop, with the road called at each stage time: what the
// benchmark and the convergence tests drive. Returns y(t0 + steps h).
template <class Method, class System, class RoadFunction>
State IntegrateFixedStep(const System& system, const RoadFunction& road, double t0, double h,
                         std::int64_t steps, State y) {
  State derivative;
  double inputs[Method::kStages];
  for (std::int64_t n = 0; n < steps; ++n) {
    const double t = t0 + static_cast<double>(n) * h;
    for (int i = 0; i < Method::kStages; ++i) inputs[i] = road(t + Method::C[i] * h);
    RungeKuttaStep<Method>(system, inputs, h, y, derivative);
  }
  return y;
}

}  // namespace qcar::sim
