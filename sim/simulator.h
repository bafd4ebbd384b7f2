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
QuarterCarSetup BuildQuarterCar(const model::Vehicle& vehicle, ModelKind kind,
                                model::Extrapolation extrapolation);

struct SimulationOptions {
  double t_end = 0.0;             // s
  double dt = 0.0;                // s; 0 chooses DefaultTimeStep
  int every = 1;                  // keep every K-th step in the time series
  bool keep_series = true;        // false: metrics only
  bool estimate_error = true;     // run the step-doubling comparison
  double divergence_limit = 10.0; // m: a displacement beyond this is divergence

  // Empty when valid, else what is wrong (in the terms of the CLI options).
  std::string Validate() const;
};

// dt from the highest natural frequency (50 steps per period) and the road's
// own highest frequency (20 steps per period), rounded down to 1, 2 or 5
// times a power of ten.
double DefaultTimeStep(const EffectiveParameters& effective, const Road& road);

// The grid Simulate integrates on: the whole number of steps that reaches
// t_end exactly with h <= requested (h = t_end / steps).
struct StepGrid {
  std::int64_t steps = 0;
  double h = 0.0;  // s
};
StepGrid ChooseStepGrid(double t_end, double requested);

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
// the dt solution estimated as |y_dt - y_dt/2| 2^4 / (2^4 - 1) (Richardson).
struct ErrorEstimate {
  bool computed = false;
  double x_s = 0, v_s = 0, x_u = 0, v_u = 0;  // max over the run, SI
  double x_s_relative = 0;                    // x_s error / peak |x_s|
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

// Throws InputError for invalid options, a diverging or NaN solution, or the
// first excursion out of a law's domain under Extrapolation::kError.
SimulationSummary Simulate(const QuarterCarSetup& setup, const Road& road, const SimulationOptions& options);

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
