#pragma once
// The identification loop: from the polynomial `qcar fit` selects, find the
// effects the record holds that the polynomial lacks, add them one at a time,
// and report the error before and after, measured on held-out data.
//
// 1. Baseline: the polynomial degree chosen by fit::SelectDegree (same
//    options and policy as `qcar fit`, on all the data), refitted on the
//    training rows (fit/record.h: contiguous held-out blocks in each segment).
// 2. Each step tries every applicable effect not yet in the law: the
//    initializer (fit/joint_fit.h) starts it, Ceres refits the whole law
//    jointly on the training rows, and the held-out RMSE and the training
//    BIC are computed. A candidate qualifies when its BIC is lower by more
//    than min_delta_bic AND its held-out RMSE is lower than the current one;
//    the qualifying candidate with the lowest held-out RMSE is added.
//    After each addition the polynomial degree is chosen again (lowest
//    training BIC over min_degree..max_degree, the law refitted jointly),
//    since an effect can take over what extra degrees did, or expose what the
//    noise hid.
// 3. Repeat until none qualifies (or max_effects are in).
// 4. The final law is refitted on all rows; its residual is diagnosed
//    (fit/diagnostics.h). If it is not white: "structure left unexplained",
//    with where it is.
//
// Statistics. rmse = sqrt(SSE / (n - k)); r2 = 1 - SSE / SST; error_pct =
// 100 (1 - r2); bic = n ln(2 pi SSE / n) + n + k ln n with k = parameters + 1
// (the variance), the Gaussian log-likelihood at the ML variance as in
// fit/polyfit.h. Errors are in the output's given unit (Record::output_to_si).

#include <string>
#include <vector>

#include "fit/diagnostics.h"
#include "fit/effect_model.h"
#include "fit/joint_fit.h"
#include "fit/record.h"
#include "fit/select.h"

namespace qcar::fit {

struct IdentifyOptions {
  DegreeSelectionOptions baseline;  // as `qcar fit` (its cv_folds are ignored here)
  JointFitOptions joint;
  WhitenessOptions whiteness;
  double min_delta_bic = 10;
  int max_effects = 6;
  // Effect types the loop may try (empty: all registered).
  std::vector<std::string> allowed;

  bool IsValid(std::string* error) const;
};

struct ModelScore {
  int n = 0;               // rows the statistics are over
  int parameters = 0;      // fitted parameters
  double sse = 0;          // output unit^2
  double rmse = 0, r2 = 0, error_pct = 0, bic = 0;
  double holdout_rmse = 0;  // RMS error on the held-out rows of the training fit
  double training_bic = 0;  // BIC on the training rows (what the loop compares)
};

struct CandidateTrial {
  std::string type;
  bool applicable = true;
  std::string why_not;       // when not applicable
  double holdout_rmse = 0;   // output unit
  double delta_bic = 0;      // current BIC - candidate BIC (positive: better)
  bool qualifies = false;
  bool added = false;
  std::vector<double> parameters;  // the effect's, SI (training fit)
};

struct AddedEffect {
  std::string type;
  std::vector<std::string> names, units;      // SI units
  std::vector<double> values;                  // final fit, SI
  std::vector<std::array<double, 2>> intervals;  // 95 %, final fit
  std::vector<model::effects::Setting> settings;
  double holdout_rmse_after = 0;  // output unit
  double delta_bic = 0;
  std::string generalizes;  // the effect it replaced by generalizing it (bouc_wen of hysteresis), or ""
};

struct DegreeChange {
  std::string after;  // the effect whose addition prompted it
  int from = 0, to = 0;
};

struct IdentifySummary {
  ModelStructure baseline_structure, final_structure;
  std::vector<double> baseline_parameters;  // SI, all-data polynomial fit
  std::vector<double> final_parameters;     // SI, all-data joint fit
  ModelScore baseline, final;
  std::vector<AddedEffect> effects_added;   // in the order added
  std::vector<std::vector<CandidateTrial>> steps;  // the trials of each step
  ResidualDiagnostics residual_before, residual_after;
  DegreeSelection degree_selection;
  std::vector<double> baseline_residual, final_residual;  // SI, all rows
  std::vector<DegreeChange> degree_changes;
  std::vector<std::string> warnings;
  bool structure_left_unexplained = false;
  std::string unexplained_text;  // plain statement, empty when white
};

// Throws std::invalid_argument for invalid options or a record too short
// for the baseline degree.
IdentifySummary Identify(const Record& record, const IdentifyOptions& options);

// The BIC formula above (SSE in any unit; differences do not depend on it).
double Bic(double sse, int n, int parameters);

}  // namespace qcar::fit
