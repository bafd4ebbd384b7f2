#pragma once
// Running a quarter car over a road: building the model of the kind asked
// for, integrating it by classic fixed-step RK4 from static equilibrium, and
// reducing the response to the metrics.
//
// The per-step path (sim/quarter_car.h + sim/runge_kutta.h) does no allocation
// and no virtual dispatch: the road is tabulated at the stage times once per
// block of steps, outside it, and the observers (metrics, time series, domain
// monitors) are plain inline code in the loop.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/force_law.h"
#include "model/vehicle.h"
#include "sim/equilibrium.h"
#include "sim/quarter_car.h"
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
};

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

// The whole response, in SI, displacements from static equilibrium.
struct TimeSeries {
  std::vector<double> t, road, x_s, v_s, a_s, x_u, v_u, a_u, susp_travel, tire_force;
  std::size_t size() const { return t.size(); }
};

// The time series as CSV with units in the header (the `qcar sim --out`
// format): t, road, x_s, v_s, a_s, x_u, v_u, a_u, susp_travel, tire_force.
std::string TimeSeriesCsv(const TimeSeries& series);

// Time spent outside a law's fitted domain (vehicle scale, SI).
struct DomainExcursion {
  std::string component;   // "spring", "damper", "tire"
  std::string quantity;    // "compression [m]" or "shortening rate [m/s]"
  double lower = 0.0, upper = 0.0;  // the domain
  bool static_point_outside = false;
  double time_outside = 0.0;        // s
  double max_beyond = 0.0;          // how far past the nearer bound, SI
  double first_time = -1.0;         // s, -1 if never
  double min_value = 0.0, max_value = 0.0;  // range the input covered
};

struct Metrics {
  double sprung_displacement_peak = 0, sprung_displacement_rms = 0;    // m
  double sprung_acceleration_peak = 0, sprung_acceleration_rms = 0;    // m/s^2
  double sprung_acceleration_wk_rms = 0;                               // m/s^2, ISO 2631-1 Wk
  double unsprung_displacement_peak = 0, unsprung_displacement_rms = 0;  // m
  double suspension_travel_peak_to_peak = 0;                           // m
  double dynamic_tire_load_rms_ratio = 0;  // RMS(F_t - F_static) / F_static
  double lift_off_time = 0;                // s with zero contact force
  int lift_off_events = 0;
  double first_lift_off = -1;              // s, -1 if none
  // Steps only.
  bool is_step = false;
  double overshoot_percent = 0;            // of x_s above the step height
  std::optional<double> settling_time;     // s after the step starts, 2 % band
};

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
