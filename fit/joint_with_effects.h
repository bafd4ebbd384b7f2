#pragma once
// The joint law with the loop's effects (issue 12, item 4): `qcar identify
// --joint` fits a joint polynomial in the input and further regressors
// (fit/joint_law_fit.h), which alone would replace the loop's law and lose
// its effects. This fits the two together: the joint law's monomials (its
// total degree and scaling) plus the effects of the loop's final law,
// started at their loop fit, and judges the result by the addition rule
// against both the loop's law (do the joint terms earn their place on top of
// the effects?) and the joint law alone (do the effects earn theirs on top of
// it?). Chosen, it is the model file's law (version 6: the pure part as the
// polynomial, the rest as `joint`, the effects kept); the simulator adds the
// joint term to the polynomial before the effects run, as fitted here.
//
// An effect that is a monomial of the joint law (position_dependence, k d,
// with the displacement a regressor; rate_dependence with the input's rate
// one) is left out: the joint law holds it already.
//
// Only additive effects (model/effects/effect.h, Stage::kAdditive) that are
// not scheduled, with no schedule on the polynomial and no lag: an additive
// term commutes with the joint term, so the fit can hold the joint term on
// the output's side (below), and no model file version holds both a joint
// law and a schedule. Otherwise it is not tried, and the report says why.
//
// Fit: block coordinate descent, exact in each block. The effects and the
// polynomial are fitted jointly (fit/joint_fit.h) to y minus the current
// joint term; then the joint monomials' coefficients by least squares to y
// minus that law; until the model-row SSE falls by less than a relative
// 1e-9 (each block lowers it, so it converges), at most 200 rounds. The
// select RMSE is cross-validated over the record's folds (each fold's fit
// started at the model-row one) as the loop's. The model-row fit's effect
// block runs to the loop's final-refit tolerance (joint.function_tolerance),
// the folds' to the selection tolerance.
//
// Uncertainty: at the model-row optimum, every parameter at once -- the pure
// part, the effects and the joint monomials -- by the loop's estimator
// (fit/uncertainty.h: one Jacobian over all of them, not per block, in the
// Newey-West sandwich, the same flags), the monomials as linear terms
// (fit/linear_terms.h).

#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/identify.h"
#include "fit/joint_law_fit.h"
#include "fit/record.h"
#include "fit/uncertainty.h"
#include "model/joint_law.h"

namespace qcar::fit {

struct JointWithEffects {
  bool tried = false;
  std::string why_not;             // when not tried
  // The loop's effects left out because the joint law holds them as a
  // monomial (position_dependence with the displacement a regressor,
  // rate_dependence with the input's rate one).
  std::vector<std::string> held_by_joint;
  ModelStructure structure;        // the joint law's pure part (its degree, the input's scaling) and the effects
  std::vector<double> parameters;  // of `structure`, SI (model-row fit)
  model::JointLaw law;             // the joint monomials; scaled_coefficients, stderr_scaled, ci95 from this fit
  // Every parameter: the pure part's raw SI coefficients c0..cd, each
  // effect's (TYPE.NAME), then the joint monomials' scaled coefficients
  // ("joint v^1 d^1", N), with stderr, 95 % intervals, flags, correlation.
  ParameterUncertainty uncertainty;
  int parameter_count = 0;         // structure's and the joint monomials'
  int rounds = 0;                  // of the model-row fit
  double sse = 0;                  // model rows, SI output^2
  double bic = 0;                  // model rows (fit::Bic, output unit)
  double select_rmse = 0;          // cross-validated, output unit
  RowScore fit_score, select_score, test_score;  // the model-row law; test: no choice saw it
  double delta_bic_loop = 0, delta_bic_joint = 0;  // the loop's final / the joint law's BIC - this one's
  bool chosen = false;
  std::string reason;              // why chosen, not chosen or not tried
  std::vector<double> predicted;   // SI, every sample of the record
};

// The combined law for the loop's final law (`loop`) and the joint law
// fitted alone (`joint`, cross-validated select RMSE in joint.select_rmse).
JointWithEffects FitJointLawWithEffects(const Record& record, const Record* test_record, const IdentifySummary& loop,
                                        const JointLawFit& joint, const IdentifyOptions& options);

}  // namespace qcar::fit
