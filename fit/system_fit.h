#pragma once
// Fitting a system model to a record by simulation error, and running it
// free on a record.
//
// Simulation error. The model is simulated under the measured input and
// sum_k (y_sim,k - y_k)^2 is minimized over theta (fit/oscillator_structure.h)
// and the initial state of every simulated segment. The simulation is RK4
// (sim/runge_kutta.h, the project's one integrator) with `substeps` steps
// per sample and the input reconstructed between samples by `hold`
// (sim/sampled_input.h). The problem is solved by Ceres' Levenberg-Marquardt
// with exact derivatives: the residuals are computed with forward-mode
// automatic differentiation (ceres::Jet) through the integrator itself
// (fit/jet_cost.h), so the Jacobian is the derivative of the discrete
// simulation that is being fitted, to rounding (tests/fit/
// test_system_fit.cc checks it against central differences).
//
// Multiple shooting. A long or lightly damped record makes the simulation
// error a rugged function of the parameters (a small error in the resonance
// frequency puts the free response out of phase after a few hundred
// periods). With shooting.segment_samples > 0 every range is cut into
// segments of about that length, each simulated from its own free initial
// state, and continuity residuals w (x_end,s - x_start,s+1) (normalized
// states, w = continuity_weight sqrt(segment length)) tie consecutive
// segments together, so the start of the search sees only short free runs;
// the result is then refined by single shooting (one segment per range).
// Sparse normal Cholesky handles the block structure.
//
// Divergence. A candidate model whose simulation leaves the record's scale
// (|y| beyond divergence_factor times the largest |y| plus its standard
// deviation) or stops being finite is a failed evaluation: during the search
// Ceres rejects the step; at the start the fit is reported unusable, never
// thrown.

#include <string>
#include <vector>

#include "fit/differentiate.h"
#include "fit/oscillator_structure.h"
#include "fit/system_record.h"
#include "sim/sampled_input.h"

namespace qcar::fit {

struct ShootingOptions {
  int segment_samples = 0;        // > 0: multiple shooting; 0: one segment per range
  double continuity_weight = 1;   // times sqrt(segment samples)
};

struct SimulationFitOptions {
  int substeps = 1;
  sim::InputHold hold = sim::InputHold::kCubic;
  int max_iterations = 50;
  double function_tolerance = 1e-10;  // Ceres': relative change of the cost
  double parameter_tolerance = 1e-10;
  ShootingOptions shooting;
  double divergence_factor = 100;
  int threads = 1;

  bool IsValid(std::string* error) const;
};

struct SimulationFitSummary {
  std::vector<double> theta;
  std::vector<SampleRange> segments;                // the simulated segments
  std::vector<std::vector<double>> initial_states;  // normalized, one per segment
  double sse = 0;        // output SI^2, over the scored samples
  int samples = 0;       // scored samples
  double max_gap = 0;    // largest continuity gap (normalized states); 0 for single shooting
  int iterations = 0;
  bool usable = false;   // false: the start diverged (or the solver failed)
  std::string message;   // Ceres' brief report, or why it is unusable
};

// Fits theta (and the segments' initial states) on the samples of `ranges`
// from theta0. Ranges are contiguous; they are never simulated across.
// `start_states` (normalized, one per range; may be null) start the single-
// shooting stage, e.g. from a previous fit; otherwise each range starts at its
// measured output and rate with the effects at rest.
SimulationFitSummary FitBySimulationError(const OscillatorStructure& structure, const SystemRecord& record,
                                          const std::vector<SampleRange>& ranges, const std::vector<double>& theta0,
                                          const SimulationFitOptions& options,
                                          const std::vector<std::vector<double>>* start_states = nullptr);

// Equation error (what `qcar identify` minimizes): the residual of the
// equation of motion at every sample, m a + R(y, v, z) - b u - f0, with the
// rate v and acceleration a of the measured output from a Savitzky-Golay
// differentiator (fit/differentiate.h; default window 5, order 4, which is
// the five-point stencil: exact for quartics, 0.1 % low on the second
// derivative of a sine at 10 samples per period) and the effects' states
// integrated along the measured motion. Linear in the coefficients, so it
// needs no start; it is the initializer of the simulation-error fit and the
// reference it is compared with.
struct EquationErrorOptions {
  SavitzkyGolayOptions differentiator{5, 4};
  int substeps = 1;
  int max_iterations = 50;
};
SimulationFitSummary FitByEquationError(const OscillatorStructure& structure, const SystemRecord& record,
                                        const std::vector<SampleRange>& ranges, const std::vector<double>& theta0,
                                        const EquationErrorOptions& options);

// How a free run starts.
enum class InitialState {
  kEstimate,  // least squares on the first init_samples (theta held), which are then not scored
  kRest,      // y = 0, y' = 0, the effects at rest
  kPeriodic,  // the range is one period of a periodic steady state: the input repeated until the state repeats
  kGiven,     // FreeRunOptions::x0, e.g. the state a fit estimated for the same rows (not parsed from text)
};
const char* ToString(InitialState rule);
InitialState ParseInitialState(const std::string& text);  // estimate, rest, periodic

struct FreeRunOptions {
  InitialState initial = InitialState::kEstimate;
  int init_samples = 50;  // not scored (with kEstimate they are what the state is estimated on)
  int substeps = 1;
  sim::InputHold hold = sim::InputHold::kCubic;
  double divergence_factor = 100;
  std::vector<double> x0;  // kGiven: the normalized initial state (StateCount values)
};

// A model run free over a range, and its error after the initial samples:
// rmse (output SI), nrmse = rmse / std(y), fit_pct = 100 (1 - nrmse), over
// the scored samples [begin + init_samples, end).
struct FreeRun {
  std::vector<double> y;   // simulated output, one per row of the range (NaN after a divergence)
  std::vector<double> x0;  // normalized initial state used
  bool diverged = false;
  int scored = 0;
  double rmse = 0, nrmse = 0, fit_pct = 0;
};
FreeRun RunFree(const OscillatorStructure& structure, const SystemRecord& record, SampleRange range,
                const std::vector<double>& theta, const FreeRunOptions& options);

// The same run with an input alone (qcar predict: no measured output; the
// initial state must be kRest or kPeriodic, or given as `x0`).
std::vector<double> SimulateInput(const OscillatorStructure& structure, const std::vector<double>& u,
                                  double sample_period, const std::vector<double>& theta,
                                  const std::vector<double>& x0, int substeps, sim::InputHold hold, bool* diverged);

// The periodic steady state's initial state (normalized) for one period of
// input u (see InitialState::kPeriodic): at most 200 periods, until the state
// changes by less than 1e-10 of its scale over a period.
std::vector<double> PeriodicInitialState(const OscillatorStructure& structure, const std::vector<double>& u,
                                         double sample_period, const std::vector<double>& theta, int substeps,
                                         sim::InputHold hold);

// The residuals (y_sim - y) / std(y) of the model simulated over `range`
// from the normalized initial state x0 and, when `jacobian` is not null,
// their exact derivatives (automatic differentiation through the
// integrator, the Jacobian the fit uses): row-major, one row per sample,
// columns theta then x0. False when the simulation diverges.
bool SimulationResiduals(const OscillatorStructure& structure, const SystemRecord& record, SampleRange range,
                         const std::vector<double>& theta, const std::vector<double>& x0,
                         const SimulationFitOptions& options, std::vector<double>* residuals,
                         std::vector<double>* jacobian);

// Gauss-Newton standard errors of theta at a simulation-error fit, from the
// Jacobian over its segments (initial states included, then marginalized):
// sigma^2 (J^T J)^-1 with sigma^2 = SSE / (n - k). They assume white output
// noise; a residual that is not white (model error) makes them optimistic.
// NaN for directions the data do not determine.
std::vector<double> SimulationStandardErrors(const OscillatorStructure& structure, const SystemRecord& record,
                                             const SimulationFitSummary& fit, const SimulationFitOptions& options);

}  // namespace qcar::fit
