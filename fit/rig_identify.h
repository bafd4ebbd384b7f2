#pragma once
// The quarter car on a single-post rig, identified by simulation error
// (`qcar identify-system --structure quarter-car`): which component of a
// vehicle lacks which effect, judged by how the whole corner responds to the
// measured post motion.
//
// Model. A candidate is the vehicle as given (its component models) with
//   - a force factor on each law's polynomial (spring, damper, tire; fitted
//     in every model, baseline scale correction included, unless disabled),
//   - optionally factors on the two masses (--fit-masses),
//   - effects from the library added to named components, their parameters
//     in the coordinates of that component's law file (SI, the file's sense),
//     exactly as a version-2 component file holds them.
// It is simulated by the project's simulator (sim/simulator.h: static
// equilibrium, classic RK4 with the effects' states, the tire's lift-off) on
// the measured road, reconstructed between samples by Catmull-Rom splines,
// from static equilibrium at t = 0; fit/ writes no quarter-car equations.
//
// Criterion. Every measured signal's simulation error divided by its noise
// level sigma_s, estimated from the record alone (the MAD of third
// differences / sqrt(20), which a smooth response sampled well above its
// bandwidth does not reach), summed over signals and rows: weighted least
// squares. Ceres' Levenberg-Marquardt with numerical derivatives (forward
// differences while screening, central for the fits kept) of
// the whole simulation (the simulator runs on doubles); bounds from the
// effects' headers (model/effects/*.h), factors within [0.5, 2].
//
// Steps. RK4 steps per sample from the wheel hop (omega h <= 0.25), then
// checked by step doubling on the reference and on every model the loop
// takes: while twice the steps move some signal by more than 0.1 of its
// noise (RMS), the steps are doubled (up to 64) and the model refitted, so
// an effect with fast dynamics (a friction's switch) is not judged on
// integration error.
//
// Offsets. A measured displacement's zero is the mean of its rest samples,
// which carries their noise (sigma / sqrt(rest samples)); every model's
// simulated displacements are shifted by the constant that matches them
// best over the fitted rows (a validation record: over its own rows), a
// nuisance parameter alike for all models, so that no effect is named for
// the rest level's noise. Accelerations and the tire force are absolute.
//
// Rows. The last test_fraction of the record is a test range no choice sees.
// The rest is cut into holdout_blocks blocks, one held out (fit/
// system_record.h, SplitForHoldout). The simulation always runs through the
// whole record from rest (the rig's road determines the state), so held-out
// and test rows are simply rows whose error is not fitted.
//
// Loop. The reference is the vehicle with its factors fitted. Each step tries
// every (component, effect) pair the library and the simulator allow, fitted
// by simulation error together with the factors (started from 1, the laws
// as given: the reference's factors stand in for what is missing and trap
// the effect's fit; screened on the first screen_samples rows, scored on
// all training rows), and takes the best by
// held-out error among those that pass the system loop's rule (fit/
// loop_rules.h: training Delta BIC, held-out improvement) AND explain the
// record: a held-out misfit (mean square error in noise units) of at most
// max_misfit after it (4: errors within about twice the noise). An effect
// outside the library that one of the library's terms only partly mimics
// is therefore not named for it (the record is reported as unexplained,
// its residual not white); the cost is that two effects missing at once,
// neither explaining the record alone, are not named either. The one taken is refitted on all training rows and
// confirmed. Generalizations (bouc_wen of hysteresis) follow
// fit/generalization.h. Effects driven by the suspension's relative
// velocity alone (coulomb_friction, hysteresis, bouc_wen) are the same force
// on the spring or the damper: a rig cannot tell them apart, so each is tried
// once, on the damper, and the spring is reported as equivalent.

#include <array>
#include <string>
#include <vector>

#include "fit/diagnostics.h"
#include "fit/loop_rules.h"
#include "fit/rig_record.h"
#include "fit/system_record.h"
#include "model/component_model.h"
#include "model/force_law.h"
#include "model/vehicle.h"

namespace qcar::fit {

enum class RigComponent { kSpring = 0, kDamper = 1, kTire = 2 };
const char* ToString(RigComponent component);

struct RigEffect {
  RigComponent component = RigComponent::kSpring;
  model::EffectTerm term;  // SI, in the coordinates of the component's law file
  std::vector<std::string> equivalent;  // components where it is the same force ("spring")
};

// A candidate quarter car.
struct RigModel {
  model::Vehicle vehicle;                // as given (resolved)
  std::array<double, 3> law_factor{1, 1, 1};  // spring, damper, tire polynomial force factors
  std::array<double, 2> mass_factor{1, 1};    // sprung, unsprung
  std::vector<RigEffect> effects;

  // The vehicle with the factors applied and the effects added to its laws.
  model::Vehicle Build() const;
};

struct RigSimulation {
  bool ok = false;
  std::string message;                       // why not
  std::vector<std::vector<double>> signals;  // per record signal (record order), SI, `rows` values
};

// The model simulated over the first `rows` rows of `record` (all when 0).
RigSimulation SimulateRig(const RigModel& model, const RigRecord& record, int rows, int substeps,
                          model::Extrapolation extrapolation);

// sigma of white noise on a smooth signal: 1.4826 MAD(third differences) / sqrt(20).
double NoiseLevel(const std::vector<double>& signal);

struct RigIdentifyOptions {
  std::vector<std::string> effects;  // effect types the loop may try
  bool all_effects = true;           // true: every type the library and the simulator allow
  bool law_factors = true;
  bool fit_masses = false;
  int substeps = 0;                  // RK4 steps per sample; 0: omega_hop h <= 0.25
  double test_fraction = 0.2;
  int holdout_blocks = 5;
  ChangeRule rule;
  double max_misfit = 4;
  int max_changes = 3;
  int screen_samples = 15000;
  int max_iterations = 50;
  int candidate_iterations = 12;
  WhitenessOptions whiteness;
  model::Extrapolation extrapolation = model::Extrapolation::kPolynomial;

  bool IsValid(std::string* error) const;
};

// Per-signal RMSE, SI, in the record's signal order.
struct RigScore {
  std::vector<double> training_rmse, holdout_rmse;
  double training_bic = 0;
  double holdout_misfit = 0;  // mean square held-out error in noise units (1: at the noise)
  int parameters = 0;
  int n = 0;                  // residuals (rows x signals)
};

struct RigCandidate {
  RigComponent component = RigComponent::kSpring;
  std::string effect;
  std::string label;             // "spring bump_stop (upper end)"
  bool applicable = true;
  std::string why_not;
  bool failed = false;
  std::string message;
  double holdout_misfit = 0;
  double delta_bic = 0;
  double explained = 0;          // fraction of the held-out misfit above the noise removed
  bool qualifies = false;
  bool added = false;
};

struct RigTest {
  std::string name;              // "tail" or the validation file
  SampleRange rows;
  bool diverged = false;
  std::vector<double> baseline_rmse, final_rmse;  // SI, per signal of its record
};

struct RigIdentifySummary {
  RigModel baseline, reference, final;
  RigScore baseline_score, reference_score, final_score;
  std::vector<double> noise;     // SI per signal
  std::vector<std::vector<RigCandidate>> steps;
  std::vector<RigEffect> added;  // = final.effects
  std::vector<ResidualSummary> residual_before, residual_after;  // per signal, training rows, SI
  std::vector<std::vector<double>> baseline_signals, final_signals;  // whole record, SI
  std::vector<RigTest> tests;
  HoldoutSplit split;
  SampleRange test_rows;
  int substeps = 1;
  std::vector<std::string> warnings;
  double seconds = 0, cpu_seconds = 0;
  int simulations = 0;
};

// Throws std::invalid_argument for invalid options, and model::InputError
// when the vehicle as given cannot be simulated on the record.
RigIdentifySummary IdentifyRig(const model::Vehicle& vehicle, const RigRecord& record,
                               const std::vector<RigRecord>& validation, const RigIdentifyOptions& options);

}  // namespace qcar::fit
