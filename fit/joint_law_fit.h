#pragma once
// Least squares for a joint law (model/joint_law.h): a polynomial in the
// model input and further regressors of the record at once, every monomial
// of total degree <= d, cross terms included. Not to be confused with
// fit/joint_fit.h, which fits a one-input polynomial and effects together.
//
// The law is linear in its coefficients, so it is fitted by Householder QR
// with column pivoting on the monomial basis in scaled regressors z_k =
// (r_k - center_k) / scale_k (center the midpoint and scale the half-range
// of r_k over the model rows), where the design is well conditioned.
//
// Total degree: the one chosen again after each addition of the loop
// (fit/identify.h) -- the lowest model-row BIC over 1..max_degree; each
// degree is also scored by the cross-validated select RMSE over the
// record's selection folds, the score the loop compares laws by. The chosen
// law is refitted on the model rows (fit and select; the test rows stay
// unseen) and gets standard errors, 95 % t-intervals, correlations and flags
// for every coefficient from the loop's estimator (fit/uncertainty.h, with
// the joint monomials as linear terms: fit/linear_terms.h), so a residual's
// autocorrelation widens them by the same Newey-West sandwich as the loop's.

#include <array>
#include <string>
#include <vector>

#include "fit/record.h"
#include "fit/uncertainty.h"
#include "model/joint_law.h"

namespace qcar::fit {

struct JointLawOptions {
  // The regressors after the model input, by role ("displacement",
  // "velocity", "acceleration"): what the record must have.
  std::vector<std::string> roles;
  int max_degree = 4;  // total degree, 1..model::kMaxJointDegree
  UncertaintyOptions uncertainty;  // its degree_at_maximum is set by the fit

  bool IsValid(std::string* error) const;
};

struct JointDegreeTrial {
  int degree = 0, parameters = 0;
  double bic = 0;          // model rows, SSE in the output unit
  double select_rmse = 0;  // cross-validated over the folds, output unit
};

struct JointLawFit {
  model::JointLaw law;               // the monomials with a regressor after the input
  std::vector<double> polynomial;    // the pure part in z_0, ascending, SI output (degree = law.total_degree)
  // The design's coefficients, the pure part in z_0 first, then
  // law.monomials' (N, of scaled monomials): what the law evaluates.
  std::vector<double> values;
  // Every coefficient as reported: the pure part's raw SI coefficients
  // c0..cd, then the monomials ("joint v^1 d^1", N, = law.scaled_coefficients),
  // with stderr, 95 % interval, flags (fit/uncertainty.h: "unidentifiable",
  // "rel_stderr_gt_1", "corr>0.99:NAME", "degree_at_maximum" on c_d when
  // the total degree chosen is max_degree) and the correlation matrix.
  ParameterUncertainty uncertainty;
  std::vector<JointDegreeTrial> degrees;
  int n = 0, dof = 0;
  double sse = 0;          // SI output^2, model rows
  double bic = 0;          // model rows (fit::Bic, SSE in the output unit as the loop's)
  double select_rmse = 0;  // of the chosen degree, output unit
};

// The value of regressor `role` at sample s (SI), and whether the record
// has it: displacement and velocity are the sample's displacement and
// motion; an acceleration is the rate of a velocity input.
bool RecordHasRegressor(const Record& record, const std::string& role, std::string* why_not);
double RegressorAt(const model::effects::Sample& s, const std::string& role);

// Fits and chooses the total degree. Throws std::invalid_argument for
// invalid options, a regressor the record lacks, or too few model rows.
JointLawFit FitJointLaw(const Record& record, const JointLawOptions& options);

// The fitted law (polynomial part plus joint term) at every sample, SI.
std::vector<double> PredictJointLaw(const JointLawFit& fit, const Record& record);

// The joint monomials of `law` (law.monomials, not the pure powers) at
// sample s, in its scaled regressors: law.monomials.size() values to `row`.
void JointMonomialRow(const model::JointLaw& law, const model::effects::Sample& s, double* row);

}  // namespace qcar::fit
