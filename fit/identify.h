#pragma once
// The identification loop: from the polynomial `qcar fit` selects, find the
// effects the record holds that the polynomial lacks, add them one at a time,
// and report the error before and after on data no choice has seen.
//
// Three-way protocol (fit/record.h, RowRole). Laws are fitted on the model
// rows (fit and select); every choice (the baseline degree, which effect is
// added, the degree after an addition, each removal) is made by their BIC
// there and by a select RMSE cross-validated over the selection folds
// (Record::Folds: K-fold by blocks, each non-test block of each segment
// held out once, the law refitted on the other model rows); the test rows
// (or a separate test record) are scored once, at the end, with the final
// law. So the select scores are optimistic (they chose the model) and the
// test scores are not. Why K folds and not the one select block: a small
// effect's gain (0.1-1 % of the RMSE) is below what one block in five can
// resolve; pooling every block's held-out error uses all the model rows,
// and so does the BIC, which would otherwise see only the fit rows. The
// price: each judged law costs one fit per fold more (warm-started).
//
// 1. Baseline: the polynomial degree chosen by fit::SelectDegree (same
//    options and policy as `qcar fit`) on the model rows, refitted there.
// 2. Each step tries every applicable effect not yet in the law: the
//    initializer (fit/joint_fit.h) starts it, Ceres refits the whole law
//    jointly on the model rows, and its BIC and cross-validated select RMSE
//    are computed. (The initializer's global search runs on a thinned copy of
//    the record, `initializer_samples`; the candidates are fitted in
//    parallel, `threads`, and compared in their fixed order. With
//    `screen_samples` set, on a record of more model rows a candidate is
//    first judged on screening windows and in full only if it passes there;
//    so is each reduction of the backward elimination.) A candidate qualifies when its BIC is lower by more than
//    min_delta_bic AND its select RMSE is lower than (1 -
//    min_relative_improvement) times the current one AND its parameters are
//    physically plausible for the component (fit/plausibility.h); the
//    qualifying candidate with the lowest select RMSE is added. One that
//    would have qualified but for plausibility (or whose gain is a function
//    of the input alone, fit/refusal.h) is refused. A refusal is structure
//    left unexplained only if it still matters against the final law: the
//    same move, tried against it, passes the addition rule and is refused
//    again (the loop's last step tries every move against the final law when
//    it stops because none qualifies; when it stops at max_effects, each
//    refused move is tried once more). Then it is reported with the values
//    it would have needed. A refusal a later addition made moot is not.
//    After each addition the polynomial degree is chosen again (lowest
//    model-row BIC over min_degree..max_degree, the law refitted jointly),
//    since an effect can take over what extra degrees did, or expose what the
//    noise hid. Then backward elimination (BackwardEliminate): every earlier
//    effect, and every schedule (the polynomial's or an effect's slopes, the
//    term kept constant; the lag), is tried out of the law; one the addition
//    rule would no longer accept is removed (and not tried again).
//    An effect is not tried beside an effect in the law that generalizes it
//    (hysteresis beside bouc_wen, fit/generalization.h, GeneralizedBy): the
//    general term already reaches it.
//    With a scheduling input (fit/record.h) the moves also include the
//    scheduled form of each effect (its parameters affine in the input) and
//    the scheduled baseline, "polynomial@voltage": every polynomial
//    coefficient affine in the input (fit/effect_model.h), started with both
//    ends at the current coefficients and judged by the same rule (BIC,
//    select RMSE; it has no plausibility rules). Backward elimination may
//    un-schedule it again.
// 3. Repeat until none qualifies (or max_effects are in). Every model
//    scored is kept for the Pareto list (parameters, select RMSE, test
//    RMSE): the models no other beats with as few parameters, so a user can
//    pick the smallest adequate one. Its test RMSEs are reported only; no
//    choice uses them.
// 4. The final law is refitted on the fit and select rows (the test rows
//    stay unseen) and scored on the test rows; every parameter gets a
//    standard error and interval with the residual-autocorrelation
//    correction of fit/uncertainty.h; its residual is diagnosed
//    (fit/diagnostics.h). If it is not white, or a refusal still matters
//    against it (step 2): "structure left unexplained", with where it is.
//
// Statistics. On the fit and select rows of the final refit: rmse =
// sqrt(SSE / (n - k)); r2 = 1 - SSE / SST; error_pct = 100 (1 - r2); bic =
// n ln(2 pi SSE / n) + n + k ln n with k = parameters + 1 (the variance), the
// Gaussian log-likelihood at the ML variance as in fit/polyfit.h. RowScore
// (the fit, select and test figures): rmse = sqrt(SSE / n), r2 and error_pct
// as above with SST about the rows' own mean, relative_error_pct =
// 100 ||y - F|| / ||y|| (the EMPS benchmark's figure). Errors are in the
// output's given unit (Record::output_to_si).

#include <array>
#include <string>
#include <vector>

#include "fit/diagnostics.h"
#include "fit/effect_model.h"
#include "fit/fold_refit.h"
#include "fit/joint_fit.h"
#include "fit/record.h"
#include "fit/refusal.h"
#include "fit/select.h"
#include "fit/uncertainty.h"

namespace qcar::fit {

struct IdentifyOptions {
  DegreeSelectionOptions baseline;  // as `qcar fit` (its cv_folds are ignored here)
  JointFitOptions joint;
  WhitenessOptions whiteness;
  UncertaintyOptions uncertainty;  // its degree_at_maximum is set by the loop
  double min_delta_bic = 10;
  // An addition must lower the select RMSE by at least this fraction (and a
  // term is eliminated when it no longer does).
  double min_relative_improvement = 0.01;
  int max_effects = 6;
  // The initializer's global search (fit/joint_fit.h) runs on a thinned copy
  // of the record of at most this many samples (fit/record.h, ThinnedCopy);
  // the joint refit that follows it uses every sample. 0: the whole record.
  int initializer_samples = 20000;
  // Screening (fit/record.h, ScreeningCopy): on a record of more model rows,
  // each step's candidates and each elimination's reductions are first
  // judged by the same rules on windows of about this many model rows (a
  // window at the start of every run of one role and fold), against the
  // current law refitted there; only those that pass there (a candidate the
  // addition rule accepts, a reduction it no longer rejects) are judged on
  // every model row, and the loop decides on those judgments alone. A
  // candidate that predicts the windows' held-out rows worse than the
  // current law is judged in full too: it nests that law, so its parameters
  // are merely not pinned down there. The windows cost a fraction of the
  // time a stateful law takes on all rows; the price is that a move the
  // windows reject is not judged in full, and windows shorter than the
  // record's slow dynamics can mislead (README, Speed: before that rule a lag
  // of the polynomial was turned away on windows of 0.4 s of a 0.5 Hz test).
  // So it is off by default. The system loop screens its candidates the
  // same way (fit/system_identify.h, screen_samples).
  // 0: every move judged on all model rows.
  int screen_samples = 0;
  // Threads the candidates of one step (and the degrees of a reselection)
  // are evaluated on; 0: all hardware threads. The result does not depend on
  // it: each candidate is fitted on its own, and they are compared in order.
  int threads = 0;
  // Effect types the loop may try (empty: all registered).
  std::vector<std::string> allowed;
  // With a scheduling input: whether the loop may propose the scheduled
  // baseline (every polynomial coefficient affine in the input).
  bool schedule_polynomial = true;
  // A candidate whose model-row BIC does not beat the current law's by more
  // than min_delta_bic fails the addition rule whatever its select RMSE, so
  // by default its K-fold refits are skipped and its select_rmse is NaN
  // ("-" in the report, null in JSON; it is then not in the Pareto list).
  // true: every candidate is cross-validated (the same choices, slower).
  bool cross_validate_rejected = false;
  // The loop's joint fits (every law it judges, and their K-fold refits)
  // stop when a step changes the cost by less than this fraction (or
  // joint.function_tolerance, whichever is looser); the final refit uses
  // joint.function_tolerance (1e-10). Against 1e-10, 1e-8 moved the
  // candidates' select RMSEs by at most 2e-7 relative on the `qcar bench`
  // records and 3.2e-6 on a small one (tests/fit/test_identify_sweep.cc),
  // far inside the rules' 1 % and 10 in BIC, and made no choice differ
  // (1e-7 moved one friction candidate's by 1.4e-3, so it is not the default).
  double selection_function_tolerance = 1e-8;
  // The K-fold refits (fit/fold_refit.h): by default each fold law is two
  // Levenberg-Marquardt steps from the model-row optimum, the first on a
  // linearization the folds share, kept where the second's gain ratio shows
  // the fold's optimum reached (else that fold is refitted in full); kFull
  // refits every fold.
  FoldRefit fold_refit = FoldRefit::kTwoSteps;
  // With a scheduled term in the law: whether the loop may propose the
  // scheduling input's lag (ModelStructure::schedule_lag, "voltage_lag").
  bool schedule_lag = true;
  // The parameter budget: a candidate whose law has more parameters is judged
  // at the highest lower degree that fits (fit/identify.cc, DescendDegree)
  // and does not qualify if none does; a degree reselection stays within it.
  // The baseline polynomial is not bounded. 0: no budget.
  int max_parameters = 0;

  bool IsValid(std::string* error) const;
};

// A law's errors on a set of rows (output unit; NaN when there are none).
struct RowScore {
  int n = 0;
  double rmse = 0, r2 = 0, error_pct = 0, relative_error_pct = 0;
};

struct ModelScore {
  int n = 0;               // fit and select rows, what the statistics are over
  int parameters = 0;      // fitted parameters
  double sse = 0;          // output unit^2
  double rmse = 0, r2 = 0, error_pct = 0, bic = 0;
  double select_rmse = 0;  // cross-validated over the selection folds: RMS of the held-out errors
  double fit_bic = 0;      // the BIC the loop compared (model rows; the final law's bic up to its refit)
  // fit: the final refit on the fit and select rows; select: the fold laws
  // on the rows they held out (these chose the model); test: the final refit
  // on the test rows or the test record (no choice saw them).
  RowScore fit, select, test;
};

struct CandidateTrial {
  std::string type;
  bool applicable = true;
  std::string why_not;       // when not applicable
  double select_rmse = 0;    // output unit; NaN when not cross-validated (IdentifyOptions::cross_validate_rejected)
  double delta_bic = 0;      // current BIC - candidate BIC (positive: better)
  bool qualifies = false;
  bool added = false;
  std::string implausible;   // non-empty: better, but refused, and why (fit/plausibility.h, fit/refusal.h)
  Refusal refusal = Refusal::kNone;
  std::vector<double> parameters;  // the effect's, SI (model-row fit; the windows' when screened_out)
  // Failed the addition rule on the screening windows (screen_samples),
  // without predicting their held-out rows worse than the current law, so
  // not judged on all model rows: select_rmse and delta_bic are the
  // windows' (against the current law refitted there).
  bool screened_out = false;
};

// A scheduled effect's parameters as affine laws of the scheduling input s
// (SI): p_j(s) = intercept_j + slope_j s, from its fitted values at the two
// ends of the record's range (fit/effect_model.h), with intervals at the
// uncertainty's level from the same covariance (a linear map of the ends).
struct EffectSchedule {
  std::string input, unit;                  // "voltage", "V"; empty when not scheduled
  std::array<double, 2> range{};            // of s over the record, SI
  std::vector<double> intercepts, slopes;   // SI; a slope in the parameter's unit per input unit
  std::vector<std::array<double, 2>> intercept_intervals, slope_intervals;  // NaN where a stderr is missing
};

struct AddedEffect {
  std::string type;
  std::vector<std::string> names, units;      // SI units
  std::vector<double> values;                  // final fit, SI
  std::vector<std::array<double, 2>> intervals;  // 95 %, final fit (fit/uncertainty.h)
  std::vector<model::effects::Setting> settings;
  double select_rmse_after = 0;  // output unit
  double delta_bic = 0;
  std::string generalizes;  // the effect it replaced by generalizing it (bouc_wen of hysteresis), or ""
  // With a scheduling input: names/values/intervals hold the parameters at
  // the two ends of its range (k at range[0], then k at range[1]).
  EffectSchedule schedule;
};

struct DegreeChange {
  std::string after;  // the effect whose addition prompted it
  int from = 0, to = 0;
};

struct Removal {
  std::string after;    // the move whose addition made it redundant ("coulomb_friction@voltage" when scheduled)
  std::string removed;  // an effect's type, a schedule ("polynomial@voltage", "TYPE@voltage") or "voltage_lag"
  double select_rmse_with = 0, select_rmse_without = 0;  // output unit
};

struct RefusedCandidate {
  int step = 0;         // 1-based; steps.size() + 1: the re-try against the final law after max_effects
  std::string type;
  Refusal refusal = Refusal::kImplausible;
  std::string needed;   // why it was refused: the values it would have needed and the rule, or the input-shape null
  std::vector<NeededValue> needed_values;  // kImplausible: each parameter outside its rule
  double select_rmse = 0, delta_bic = 0;
  // The same move, tried against the final law, passed the addition rule
  // and was refused again: structure left unexplained. false: a later
  // addition made it moot (or the move no longer applies).
  bool still_better = false;
};

struct ParetoModel {
  std::string description;  // "degree 3 + coulomb_friction"
  int parameters = 0;
  double select_rmse = 0, test_rmse = 0;  // output unit; cross-validated, and the model-row law's
  bool final = false;
};

// The candidate name of the scheduled baseline ("polynomial@voltage").
inline constexpr const char* kScheduledPolynomial = "polynomial";
// The candidate name of the scheduling input's lag is the input's role and
// this ("voltage_lag").
inline constexpr const char* kScheduleLagSuffix = "_lag";

struct IdentifySummary {
  ModelStructure baseline_structure, final_structure;
  // Model rows in the screening windows (IdentifyOptions::screen_samples);
  // 0 when the loop judged every move on all model rows.
  int screen_rows = 0;
  // Processor time of the identification's parts, s, all threads (std::clock
  // around parts that run one after another): where a long record's time
  // goes. `qcar identify` prints it; the JSON report leaves it out, so that
  // the report is the same at any thread count.
  struct ProcessorSeconds {
    double baseline = 0;     // degree selection, the baseline's fit and validation
    double candidates = 0;   // every step's candidates (with their screening)
    double reselection = 0;  // the degree reselections after the additions
    double elimination = 0;  // the backward eliminations after the additions
    double total = 0;        // Identify from start to end (the rest: the final refit and its uncertainty)
  };
  ProcessorSeconds processor;
  std::vector<double> baseline_parameters;  // SI, polynomial refitted on the fit and select rows
  std::vector<double> final_parameters;     // SI, joint refit on the fit and select rows
  ModelScore baseline, final;
  std::vector<AddedEffect> effects_added;   // in the order added
  // The scheduled baseline, when the loop took it: the step (1-based; 0:
  // not taken), its delta BIC and select RMSE after, and the raw SI
  // coefficients' affine laws c_j(s) = intercept_j + slope_j s with
  // intervals (input empty when the polynomial is not scheduled).
  int polynomial_scheduled_at_step = 0;
  double polynomial_delta_bic = 0, polynomial_select_rmse_after = 0;
  EffectSchedule polynomial_schedule;
  // The scheduling input's lag, when the loop took it: the step (1-based; 0:
  // not taken), its delta BIC and select RMSE after. Its time constant is in
  // `uncertainty` ("voltage_lag.time_constant", s).
  int schedule_lag_at_step = 0;
  double schedule_lag_delta_bic = 0, schedule_lag_select_rmse_after = 0;
  std::vector<std::vector<CandidateTrial>> steps;  // the trials of each step
  ResidualDiagnostics residual_before, residual_after;
  // Every parameter of the final law with its standard error, interval,
  // correlations and flags (fit/uncertainty.h), on the fit and select rows.
  ParameterUncertainty uncertainty;
  DegreeSelection degree_selection;
  std::vector<double> baseline_residual, final_residual;  // SI, all rows
  std::vector<DegreeChange> degree_changes;
  std::vector<Removal> removals;
  std::vector<RefusedCandidate> refused;
  // The step that tried the moves against the final law (1-based): the last
  // step when nothing qualified there, steps.size() + 1 for the re-try of the
  // refused moves after max_effects; 0 when the loop stopped at max_effects
  // with no refusal.
  int final_law_step = 0;
  std::vector<ParetoModel> pareto;  // ascending parameters, each better on select than all smaller
  std::vector<std::string> warnings;
  bool structure_left_unexplained = false;
  std::string unexplained_text;  // plain statement, empty when white
};

// With `test_record` (same columns and units, fit/record.h) the test rows
// are that record's, and `record` must have no test rows. Throws
// std::invalid_argument for invalid options, a record too short for the
// baseline degree, or test rows in both.
IdentifySummary Identify(const Record& record, const IdentifyOptions& options,
                         const Record* test_record = nullptr);

// Backward elimination on the select score: repeatedly removes the term
// whose removal the addition rule would not have rejected -- an effect (never
// the last, the one just added), a schedule (the polynomial's or an effect's
// slopes: the term made constant, fit/unschedule.h; named "polynomial@voltage",
// "TYPE@voltage") or the scheduling input's lag ("voltage_lag"; the last
// scheduled term is tried only once it is out). The law without it is refitted
// on the model rows, and the term stays only if the law with it has a select
// RMSE lower by min_relative_improvement and a model-row BIC lower by
// min_delta_bic. Of several removable terms the one whose removal leaves the
// lowest select RMSE goes first. `parameters` start the law's model-row fit.
struct Elimination {
  ModelStructure structure;
  std::vector<double> parameters;  // model-row optimum of what is left
  std::vector<Removal> removals;   // in order (`after` left empty)
};
Elimination BackwardEliminate(const ModelStructure& structure, const std::vector<double>& parameters,
                              const Record& record, const IdentifyOptions& options);

// The RowScore of `predicted` against record.y on `rows`.
RowScore ScoreRows(const std::vector<double>& predicted, const Record& record, const std::vector<int>& rows);

// The BIC formula above (SSE in any unit; differences do not depend on it).
double Bic(double sse, int n, int parameters);

}  // namespace qcar::fit
