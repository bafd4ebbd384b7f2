#pragma once
// The joint law (model/joint_law.h, fit/joint_law_fit.h) as the last
// candidate of `qcar identify --joint ROLE[,ROLE]`: fitted on the model rows
// with its total degree chosen by the loop's reselection rule, then judged
// against the loop's final law by the loop's addition rule -- a model-row
// BIC lower by more than min_delta_bic AND a cross-validated select RMSE
// lower by min_relative_improvement. Chosen, it replaces the final law in
// the model file (version 6, no effects); either way the report's
// `joint_law` object shows it. Then the joint law with the loop's effects
// (fit/joint_with_effects.h) is fitted where it can be and judged against
// both; chosen, it is the model file's law (version 6 with the effects).

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/identify.h"
#include "fit/joint_law_fit.h"
#include "fit/joint_with_effects.h"
#include "fit/record.h"
#include "model/component_model.h"

namespace qcar::fit {

struct JointLawIdentification {
  JointLawFit fit;
  // fit and select: the model-row law on those rows; test: on the test
  // rows or the test record (no choice saw them). Output unit.
  RowScore fit_score, select_score, test_score;
  double delta_bic = 0;                 // loop final's model-row BIC - the joint law's
  double loop_select_rmse = 0;          // the loop's final, cross-validated (output unit)
  bool chosen = false;
  std::string reason;                   // why chosen or not, one sentence
  std::vector<double> predicted;        // SI, every sample of the record
  JointWithEffects with_effects;        // the joint law with the loop's effects (tried or why not)
};

JointLawIdentification IdentifyJointLaw(const Record& record, const Record* test_record,
                                        const IdentifySummary& loop, const JointLawOptions& joint,
                                        const IdentifyOptions& options);

// The report's `joint_law` object: regressors, total degree, the degree
// table, `parameters` [{name, value, unit, stderr, ci95, flags}],
// `correlation` and `uncertainty` as the loop's (JointLawFit::uncertainty),
// the fit/select/test scores, the comparison with the loop's final law.
nlohmann::json JointLawReportJson(const JointLawIdentification& joint, const std::string& output_unit);

// Makes `model` (the loop's final law as IdentifiedModel writes it) the
// joint law: its polynomial the pure part, `joint` the rest; no effects, or
// with joint.with_effects chosen, the loop's effects at that fit's values
// and intervals. The joint monomials' stderr/ci95 and the pure part's raw
// coefficients' (stats.stderr, stats.ci95) come from the chosen law's
// uncertainty; the statistics are those of the law on the model rows.
// `input_to_si`: the model input's unit; the regressors take the input's
// convention.
void ApplyJointLaw(const JointLawIdentification& joint, double input_to_si, double output_to_si,
                   model::ComponentModel* model);

// A few lines for the terminal summary.
std::string JointLawSummaryText(const JointLawIdentification& joint, const std::string& output_unit);

}  // namespace qcar::fit
