#include "fit/joint_with_effects.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Dense>

#include "fit/joint_fit.h"
#include "fit/linear_terms.h"
#include "fit/plausibility.h"

namespace qcar::fit {
namespace {

constexpr int kMaxRounds = 200;
constexpr double kRelativeTolerance = 1e-9;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Text(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

// The joint monomials at every sample of `record`, row-major (n x q).
std::vector<double> MonomialRows(const model::JointLaw& law, const Record& record) {
  const std::size_t q = law.monomials.size();
  std::vector<double> rows(record.samples.size() * q);
  for (std::size_t i = 0; i < record.samples.size(); ++i) JointMonomialRow(law, record.samples[i], rows.data() + i * q);
  return rows;
}

// The law's parameters, the joint monomials' coefficients and the SSE (SI)
// on the rows fitted.
struct Combined {
  std::vector<double> parameters, cross;
  double sse = 0;
  int rounds = 0;
};

std::vector<double> PredictCombined(const ModelStructure& m, const Combined& c, const Record& record,
                                    const std::vector<double>& monomials) {
  std::vector<double> out = PredictAll(m, c.parameters, record.samples, record.Schedule());
  const std::size_t q = c.cross.size();
  for (std::size_t i = 0; i < out.size(); ++i) {
    for (std::size_t k = 0; k < q; ++k) out[i] += monomials[i * q + k] * c.cross[k];
  }
  return out;
}

// Block coordinate descent on `rows` from `start` (fit/joint_with_effects.h).
Combined FitCombined(const ModelStructure& m, const Record& record, const std::vector<double>& monomials,
                     const std::vector<int>& rows, Combined c, const JointFitOptions& options) {
  const std::size_t q = c.cross.size();
  const auto n = static_cast<Eigen::Index>(rows.size());
  Record shifted = record;  // y less the joint term
  double previous = std::numeric_limits<double>::infinity();
  for (c.rounds = 1;; ++c.rounds) {
    for (std::size_t i = 0; i < record.samples.size(); ++i) {
      double term = 0;
      for (std::size_t k = 0; k < q; ++k) term += monomials[i * q + k] * c.cross[k];
      shifted.y[i] = record.y[i] - term;
    }
    c.parameters = FitJointly(m, shifted, rows, c.parameters, options).parameters;
    const std::vector<double> law = PredictAll(m, c.parameters, record.samples, record.Schedule());
    Eigen::MatrixXd a(n, static_cast<Eigen::Index>(q));
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto r = static_cast<std::size_t>(rows[static_cast<std::size_t>(i)]);
      for (std::size_t k = 0; k < q; ++k) a(i, static_cast<Eigen::Index>(k)) = monomials[r * q + k];
      b(i) = record.y[r] - law[r];
    }
    const Eigen::VectorXd solved = a.colPivHouseholderQr().solve(b);
    c.cross.assign(solved.data(), solved.data() + q);
    c.sse = (b - a * solved).squaredNorm();
    const bool converged = std::isfinite(previous) && !(previous - c.sse > kRelativeTolerance * previous);
    if (converged || c.rounds == kMaxRounds) break;
    previous = c.sse;
  }
  return c;
}

// Whether effect `e` is a monomial of the joint law: position_dependence
// (k d) with the displacement a regressor, rate_dependence (c times the
// input's rate) with that rate one. Held twice, the law would have a
// direction the data cannot determine.
bool IsJointMonomial(const EffectInstance& e, const model::JointLaw& law, const Record& record) {
  const bool velocity_input = record.traits.input == model::Dimension::kVelocity;
  const std::string held = e.type() == model::effects::PositionDependence::kType ? "displacement"
                           : e.type() == model::effects::RateDependence::kType
                               ? (velocity_input ? "acceleration" : "velocity")
                               : "";
  for (std::size_t k = 1; k < law.regressors.size() && !held.empty(); ++k) {
    if (law.regressors[k].role == held) return true;
  }
  return false;
}

// Why the combination is not tried for the loop's final law, or "".
std::string WhyNot(const ModelStructure& law) {
  if (law.effects.empty()) return "the loop's law has no effect besides the joint law's monomials";
  if (law.scheduled || law.schedule_lag) {
    return "the loop's law is scheduled (no model file version holds a joint law and a schedule)";
  }
  for (const EffectInstance& e : law.effects) {
    if (e.scheduled) return e.type() + " is scheduled (no model file version holds a joint law and a schedule)";
    if (e.stage() != model::effects::Stage::kAdditive) {
      return e.type() + " is not an additive term (the fit holds the joint term on the output's side, which is the "
                        "same law only for additive effects)";
    }
  }
  return "";
}

}  // namespace

JointWithEffects FitJointLawWithEffects(const Record& record, const Record* test_record, const IdentifySummary& loop,
                                        const JointLawFit& joint, const IdentifyOptions& options) {
  JointWithEffects out;
  // The loop's law without the effects the joint law holds as monomials.
  ModelStructure final_law = loop.final_structure;
  std::vector<double> final_parameters = loop.final_parameters;
  for (int i = static_cast<int>(final_law.effects.size()) - 1; i >= 0; --i) {
    if (!IsJointMonomial(final_law.effects[static_cast<std::size_t>(i)], joint.law, record)) continue;
    out.held_by_joint.insert(out.held_by_joint.begin(), final_law.effects[static_cast<std::size_t>(i)].type());
    const int offset = final_law.EffectOffset(i);
    final_parameters.erase(final_parameters.begin() + offset,
                           final_parameters.begin() + offset +
                               static_cast<long>(final_law.effects[static_cast<std::size_t>(i)].parameters.size()));
    final_law.effects.erase(final_law.effects.begin() + i);
  }
  out.why_not = WhyNot(final_law);
  if (!out.why_not.empty()) {
    out.reason = "not tried: " + out.why_not;
    return out;
  }
  out.tried = true;
  ModelStructure& m = out.structure;
  m.degree = joint.law.total_degree;
  m.scaling = {joint.law.regressors[0].center, joint.law.regressors[0].scale};
  m.effects = final_law.effects;
  Combined start;
  start.parameters = joint.polynomial;
  start.parameters.insert(start.parameters.end(), final_parameters.begin() + final_law.EffectOffset(0),
                          final_parameters.end());
  start.cross = joint.law.scaled_coefficients;
  JointFitOptions fold_options = options.joint;
  fold_options.function_tolerance = std::max(fold_options.function_tolerance, options.selection_function_tolerance);
  const std::vector<double> monomials = MonomialRows(joint.law, record);
  const std::vector<int> rows = record.ModelRows();
  const Combined c = FitCombined(m, record, monomials, rows, start, options.joint);
  out.parameters = c.parameters;
  out.rounds = c.rounds;
  out.law = joint.law;
  out.law.scaled_coefficients = c.cross;

  // Every parameter's uncertainty in one Jacobian, the monomials as linear terms.
  LinearTerms terms;
  const int d = m.degree;
  for (std::size_t k = static_cast<std::size_t>(d) + 1; k < joint.uncertainty.parameters.size(); ++k) {
    terms.names.push_back(joint.uncertainty.parameters[k].name);
    terms.units.push_back(joint.uncertainty.parameters[k].unit);
  }
  terms.values = c.cross;
  terms.columns = monomials;
  UncertaintyOptions uncertainty = options.uncertainty;
  const auto& top_flags = joint.uncertainty.parameters[static_cast<std::size_t>(d)].flags;
  uncertainty.degree_at_maximum =
      std::find(top_flags.begin(), top_flags.end(), "degree_at_maximum") != top_flags.end();
  out.uncertainty = EstimateUncertaintyWithLinearTerms(m, c.parameters, record, rows, uncertainty, terms);
  const std::size_t first_joint = out.uncertainty.parameters.size() - c.cross.size();
  out.law.stderr_scaled.clear();  // (the joint law alone's)
  out.law.ci95.clear();
  for (std::size_t k = 0; k < c.cross.size(); ++k) {
    const ParameterEstimate& p = out.uncertainty.parameters[first_joint + k];
    out.law.stderr_scaled.push_back(p.stderr_si);
    out.law.ci95.push_back(p.interval);
  }
  out.parameter_count = m.ParameterCount() + static_cast<int>(c.cross.size());
  const double u = record.output_to_si;
  out.sse = c.sse;
  out.bic = Bic(c.sse / (u * u), static_cast<int>(rows.size()), out.parameter_count);
  out.predicted = PredictCombined(m, c, record, monomials);

  // The select score: each fold's law (started at the model-row one) on the rows it holds out.
  double held_sse = 0;
  std::size_t held_n = 0;
  for (const Record::Fold& fold : record.Folds()) {
    if (fold.held_out.empty() || fold.fit.empty()) continue;
    const std::vector<double> predicted =
        PredictCombined(m, FitCombined(m, record, monomials, fold.fit, c, fold_options), record, monomials);
    for (int r : fold.held_out) held_sse += (record.y[r] - predicted[r]) * (record.y[r] - predicted[r]);
    held_n += fold.held_out.size();
  }
  out.select_rmse = held_n > 0 ? std::sqrt(held_sse / (u * u) / static_cast<double>(held_n)) : kNaN;
  out.fit_score = ScoreRows(out.predicted, record, record.FitRows());
  out.select_score = ScoreRows(out.predicted, record, record.SelectRows());
  out.test_score = test_record ? ScoreRows(PredictCombined(m, c, *test_record, MonomialRows(joint.law, *test_record)),
                                           *test_record, test_record->AllRows())
                               : ScoreRows(out.predicted, record, record.TestRows());

  // The addition rule against each of the two laws it combines, and the effects' plausibility.
  out.delta_bic_loop = loop.final.fit_bic - out.bic;
  out.delta_bic_joint = joint.bic - out.bic;
  const auto beats = [&](double delta_bic, double select_rmse) {
    return delta_bic > options.min_delta_bic && out.select_rmse < (1 - options.min_relative_improvement) * select_rmse;
  };
  const bool over_loop = beats(out.delta_bic_loop, loop.final.select_rmse);
  const bool over_joint = beats(out.delta_bic_joint, joint.select_rmse);
  std::string implausible;
  for (std::size_t i = 0; i < m.effects.size() && implausible.empty(); ++i) {
    implausible = Implausibility(m.effects[i], c.parameters.data() + m.EffectOffset(static_cast<int>(i)), record.traits);
  }
  out.chosen = over_loop && over_joint && implausible.empty();
  const auto side = [&](const char* name, double delta_bic, double select_rmse, bool better) {
    return std::string("over ") + name + ": delta BIC " + Text(delta_bic) + ", select RMSE " + Text(out.select_rmse) +
           " vs " + Text(select_rmse) + (better ? " (better by the rule)" : " (not better by the rule)");
  };
  out.reason = std::string(out.chosen ? "chosen" : "not chosen") + "; " +
               side("the loop's law", out.delta_bic_loop, loop.final.select_rmse, over_loop) + "; " +
               side("the joint law alone", out.delta_bic_joint, joint.select_rmse, over_joint) +
               (implausible.empty() ? "" : "; implausible: " + implausible);
  return out;
}

}  // namespace qcar::fit
