#pragma once
// The identification loop at system level: from the linear second-order
// model to the structure the record shows, judged by simulation error on
// held-out data, with a test score no choice has seen.
//
// 1. Split. Each training range is cut into `holdout_blocks` contiguous
//    blocks; block (s + 2) mod K of range s is held out (fit/system_record.h).
//    Test ranges are not looked at until step 6.
// 2. Start. Equation error (fit/system_fit.h) on the training blocks gives
//    the linear model m, c, k, f0; its natural frequency omega_0 = sqrt(k/m)
//    sets the time scale, the number of RK4 substeps (enough that
//    omega_0 h <= 0.25 per substep, where RK4's phase error is below 8e-6
//    rad per step; unless given) and the multiple-shooting
//    segments (about 20 periods). The linear model is then fitted by
//    simulation error: multiple shooting, then single shooting. This is the
//    baseline.
// 3. Loop. Every candidate change is fitted by simulation error from the
//    current model (the new terms started at zero or at their headers'
//    starting values, shape parameters from three starts a decade apart):
//    raising F_s or F_d to any degree up to max_degree, and adding each
//    library effect the oscillator allows (fit/oscillator_structure.h) that
//    is applicable; bouc_wen is tried as the generalization of a Dahl term
//    already in the model, started at it. A candidate whose simulation
//    diverges is a failed candidate. A candidate qualifies when its training
//    BIC is lower by more than min_delta_bic AND its select RMSE is lower
//    by at least min_improvement (2 %). Candidates are screened on the first
//    screen_samples of the training pieces (against the current model
//    refitted there); the qualifying one with the lowest select RMSE is
//    refitted on all training pieces with the full iteration budget and
//    taken if it still qualifies there (else the next one). Repeat until
//    none qualifies.
//    Select RMSE: the model runs free on each held-out block from an
//    initial state estimated on its first init_samples, scored after them,
//    exactly as on a test set.
// 4. Final fit on the whole training ranges (single shooting), standard
//    errors (fit/system_fit.h), and the residual of its simulation: the
//    Ljung-Box whiteness test (fit/diagnostics.h) and the periodogram peak.
//    The BIC counts theta and the initial states: n ln(2 pi SSE / n) + n +
//    (k + 1) ln n (fit/identify.h, Bic).
// 5. The same final structure fitted by equation error, for comparison
//    (started from the simulation-error solution; it is linear in all but
//    the effects' shape parameters).
// 6. Tests: the baseline, the final model and the equation-error model run
//    free on every test range (x0 by test_initial or test_initial_by_name,
//    init_samples not scored).

#include <map>
#include <string>
#include <vector>

#include "fit/diagnostics.h"
#include "fit/loop_rules.h"
#include "fit/oscillator_structure.h"
#include "fit/system_fit.h"
#include "fit/system_record.h"

namespace qcar::fit {

struct SystemIdentifyOptions {
  int max_degree = 3;                // F_s and F_d degrees tried, 1..kOscillatorMaxDegree
  std::vector<std::string> effects;  // effect types the loop may try
  bool all_effects = true;           // true: every effect the oscillator allows (effects ignored)
  double fixed_mass = 0;             // > 0: m held (kg), b fitted
  int substeps = 0;                  // 0: from the linear model
  sim::InputHold hold = sim::InputHold::kCubic;
  // Samples at the start of every test range that are not scored (with
  // kEstimate, the initial state is estimated on them). Held-out blocks
  // always estimate their initial state, on init_samples (50 when 0).
  int init_samples = 50;
  InitialState test_initial = InitialState::kEstimate;
  // Per test range (by name), overriding test_initial: the Bouc-Wen
  // benchmark's multisine test is one steady-state period (kPeriodic), its
  // sine sweep starts from rest (kRest).
  std::map<std::string, InitialState> test_initial_by_name;
  int holdout_blocks = 5;
  double min_delta_bic = 10;
  // A change must lower the select RMSE by at least this fraction: the
  // residual of a simulation is not white, so BIC alone (which counts every
  // sample as independent evidence) would take changes worth 0.1 %.
  double min_improvement = 0.02;
  int max_changes = 8;
  // Candidates are fitted on the first screen_samples of the training
  // pieces (0: all); the change taken is refitted and confirmed on all.
  int screen_samples = 15000;
  int shooting_samples = 0;  // 0: about 20 periods of the linear model; < 0: no multiple shooting
  int max_iterations = 100;
  int candidate_iterations = 15;
  int threads = 1;
  WhitenessOptions whiteness;

  bool IsValid(std::string* error) const;
};

// A model's scores on the training data.
struct SystemScore {
  int parameters = 0;        // theta plus the initial states
  int n = 0;                 // training samples
  double training_rmse = 0;  // output SI
  double select_rmse = 0;   // output SI, over the held-out blocks after their initial samples
  double fit_bic = 0;
};

struct SystemCandidate {
  std::string change;        // "spring degree 3", "effect coulomb_friction", ...
  std::string effect;        // the effect type, "" for a degree change
  bool applicable = true;
  std::string why_not;
  bool failed = false;       // the fit diverged or failed
  std::string message;
  double select_rmse = 0;   // output SI
  double delta_bic = 0;      // current - candidate (positive: better)
  bool qualifies = false;
  bool added = false;
};

struct SystemChange {
  std::string change;
  std::string effect;        // "" for a degree change
  std::string generalizes;   // the effect it replaced (bouc_wen of hysteresis), or ""
  double select_rmse_after = 0;
  double delta_bic = 0;
};

struct TestResult {
  NamedRange range;
  FreeRun final_run, baseline_run, equation_error_run;
};

struct SystemIdentifySummary {
  OscillatorStructure baseline_structure, final_structure;
  std::vector<double> baseline_theta, final_theta, final_stderr;  // theta space (ToSi for SI)
  std::vector<double> equation_error_theta;        // final structure, by equation error
  std::vector<double> linear_equation_error_theta;  // the linear start
  SimulationFitSummary final_fit;
  SystemScore baseline, final;
  std::vector<std::vector<SystemCandidate>> steps;
  std::vector<SystemChange> changes;
  ResidualSummary residual_before, residual_after;
  std::vector<double> final_residual;  // output SI, over the longest training range (simulated - measured)
  SampleRange residual_range;          // that range
  std::vector<TestResult> tests;
  int substeps = 1;
  double omega0 = 0;           // rad/s, the linear equation-error model's
  int shooting_samples = 0;    // used for the baseline (0: none)
  HoldoutSplit split;
  std::vector<std::string> warnings;
  double seconds = 0;          // wall time of the identification
  double cpu_seconds = 0;      // its processor time (all threads)
};

// Throws std::invalid_argument for invalid options or ranges, and
// std::runtime_error when not even the linear model can be fitted.
SystemIdentifySummary IdentifySystem(const SystemRecord& record, const std::vector<SampleRange>& training,
                                     const std::vector<NamedRange>& tests, const SystemIdentifyOptions& options);

}  // namespace qcar::fit
