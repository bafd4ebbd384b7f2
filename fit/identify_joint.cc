#include "fit/identify_joint.h"

#include <cmath>
#include <cstdio>

#include "fit/uncertainty_report.h"
#include "model/polynomial.h"

namespace qcar::fit {
namespace {

using json = nlohmann::json;

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Text(double v) {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

json ScoreJson(const RowScore& s, const std::string& rows) {
  return {{"n", s.n}, {"rmse", Num(s.rmse)}, {"r2", Num(s.r2)}, {"error_pct", Num(s.error_pct)}, {"rows", rows}};
}

// The joint law with the loop's effects (fit/joint_with_effects.h).
json WithEffectsJson(const JointWithEffects& w) {
  if (!w.tried) {
    return {{"tried", false}, {"why_not", w.why_not}, {"held_by_joint", w.held_by_joint}, {"chosen", false},
            {"reason", w.reason}};
  }
  json effects = json::array();
  for (std::size_t i = 0; i < w.structure.effects.size(); ++i) {
    const EffectInstance& e = w.structure.effects[i];
    json values = json::object();
    for (std::size_t j = 0; j < e.parameters.size(); ++j) {
      const ParameterEstimate& p =
          w.uncertainty.parameters[static_cast<std::size_t>(w.structure.EffectOffset(static_cast<int>(i))) + j];
      values[e.parameters[j].name] = {{"value", Num(p.value)},
                                      {"unit", e.parameters[j].unit},
                                      {"stderr", Num(p.stderr_si)},
                                      {"ci95", {Num(p.interval[0]), Num(p.interval[1])}}};
    }
    effects.push_back({{"type", e.type()}, {"parameters", std::move(values)}});
  }
  return {{"tried", true},
          {"effects", std::move(effects)},
          {"held_by_joint", w.held_by_joint},
          {"polynomial_scaled", w.parameters.size() > 0
                                    ? json(std::vector<double>(w.parameters.begin(), w.parameters.begin() + w.structure.degree + 1))
                                    : json::array()},
          {"joint_scaled_coefficients", w.law.scaled_coefficients},
          {"parameter_count", w.parameter_count},
          {"parameters", ParameterListJson(w.uncertainty)},
          {"correlation", CorrelationJson(w.uncertainty)},
          {"uncertainty", UncertaintyMethodJson(w.uncertainty, "fit and select rows (the model-row fit)")},
          {"rounds", w.rounds},
          {"fit", ScoreJson(w.fit_score, "fit rows (law fitted on the fit and select rows)")},
          {"select", ScoreJson(w.select_score, "select rows (law fitted on the fit and select rows)")},
          {"select_rmse_cv", Num(w.select_rmse)},
          {"test", ScoreJson(w.test_score, "test rows (no choice saw them)")},
          {"delta_bic_over_loop", Num(w.delta_bic_loop)},
          {"delta_bic_over_joint", Num(w.delta_bic_joint)},
          {"units", "effect parameters SI; polynomial_scaled and joint_scaled_coefficients in N, of monomials in the "
                    "scaled regressors; `parameters`: the pure part's raw SI coefficients c0..cd, the effects' "
                    "(SI), the joint monomials' scaled coefficients (N), each with stderr and 95 % interval"},
          {"chosen", w.chosen},
          {"reason", w.reason}};
}

}  // namespace

JointLawIdentification IdentifyJointLaw(const Record& record, const Record* test_record, const IdentifySummary& loop,
                                        const JointLawOptions& joint, const IdentifyOptions& options) {
  JointLawIdentification out;
  JointLawOptions joint_options = joint;
  joint_options.uncertainty = options.uncertainty;
  out.fit = FitJointLaw(record, joint_options);
  out.predicted = PredictJointLaw(out.fit, record);
  out.fit_score = ScoreRows(out.predicted, record, record.FitRows());
  out.select_score = ScoreRows(out.predicted, record, record.SelectRows());
  if (test_record) {
    out.test_score = ScoreRows(PredictJointLaw(out.fit, *test_record), *test_record, test_record->AllRows());
  } else {
    out.test_score = ScoreRows(out.predicted, record, record.TestRows());
  }
  out.delta_bic = loop.final.fit_bic - out.fit.bic;
  out.loop_select_rmse = loop.final.select_rmse;
  const bool bic_better = out.delta_bic > options.min_delta_bic;
  const bool select_better = out.fit.select_rmse < (1 - options.min_relative_improvement) * out.loop_select_rmse;
  out.chosen = bic_better && select_better;
  out.reason = std::string(out.chosen ? "chosen" : "not chosen") + ": delta BIC " + Text(out.delta_bic) +
               (bic_better ? " > " : " <= ") + Text(options.min_delta_bic) + ", select RMSE " +
               Text(out.fit.select_rmse) + " vs the loop's " + Text(out.loop_select_rmse) +
               (select_better ? " (lower by " : " (not lower by ") + Text(100 * options.min_relative_improvement) +
               " % or more)";
  out.with_effects = FitJointLawWithEffects(record, test_record, loop, out.fit, options);
  return out;
}

json JointLawReportJson(const JointLawIdentification& joint, const std::string& output_unit) {
  const JointLawFit& f = joint.fit;
  json regressors = json::array();
  for (const auto& r : f.law.regressors) {
    regressors.push_back({{"role", r.role}, {"unit", r.unit}, {"center", r.center}, {"scale", r.scale},
                          {"domain", r.domain}});
  }
  json degrees = json::array();
  for (const auto& d : f.degrees) {
    degrees.push_back({{"total_degree", d.degree}, {"parameters", d.parameters}, {"bic", Num(d.bic)},
                       {"select_rmse", Num(d.select_rmse)}});
  }
  return {{"regressors", std::move(regressors)},
          {"total_degree", f.law.total_degree},
          {"degree_selection", "lowest model-row BIC (the loop's reselection rule)"},
          {"degrees", std::move(degrees)},
          {"monomials", f.law.monomials},
          {"parameters", ParameterListJson(f.uncertainty)},
          {"correlation", CorrelationJson(f.uncertainty)},
          {"uncertainty", UncertaintyMethodJson(f.uncertainty, "fit and select rows (the model-row fit)")},
          {"units", "scores in " + output_unit + "; regressors SI; parameters: the pure part's raw SI coefficients "
                    "c0..cd, then the joint monomials' coefficients in N (of monomials in the scaled regressors)"},
          {"fit", ScoreJson(joint.fit_score, "fit rows (law fitted on the fit and select rows)")},
          {"select", ScoreJson(joint.select_score, "select rows (law fitted on the fit and select rows)")},
          {"select_rmse_cv", Num(f.select_rmse)},
          {"test", ScoreJson(joint.test_score, "test rows (no choice saw them)")},
          {"delta_bic", Num(joint.delta_bic)},
          {"loop_select_rmse_cv", Num(joint.loop_select_rmse)},
          {"chosen", joint.chosen},
          {"reason", joint.reason},
          {"with_effects", WithEffectsJson(joint.with_effects)}};
}

void ApplyJointLaw(const JointLawIdentification& joint, double input_to_si, double output_to_si,
                   model::ComponentModel* model) {
  const JointLawFit& f = joint.fit;
  const JointWithEffects& w = joint.with_effects;
  const bool with_effects = w.chosen;
  const model::JointRegressor& input = f.law.regressors[0];
  const model::Scaling scaling_si{input.center, input.scale};
  const std::vector<double> polynomial =
      with_effects ? std::vector<double>(w.parameters.begin(), w.parameters.begin() + w.structure.degree + 1)
                   : f.polynomial;
  model->degree = f.law.total_degree;
  model->scaling = {input.center / input_to_si, input.scale / input_to_si};
  model->scaled_coefficients.clear();
  for (double c : polynomial) model->scaled_coefficients.push_back(c / output_to_si);
  model->coefficients = model::ScaledToRaw(model->scaled_coefficients, model->scaling);
  model->coefficients_si = model::ScaledToRaw(polynomial, scaling_si);
  if (with_effects) {
    // The loop's effects (IdentifiedModel wrote them in the law's order) at
    // this fit's values, less those the joint law holds as monomials.
    std::vector<model::EffectTerm> kept;
    for (const model::EffectTerm& term : model->effects) {
      const int i = w.structure.Find(*model::effects::FindEffectType(term.type));
      if (i < 0) continue;
      model::EffectTerm fitted = term;
      const auto offset = static_cast<std::size_t>(w.structure.EffectOffset(i));
      fitted.intervals.clear();
      for (std::size_t j = 0; j < fitted.parameters.size(); ++j) {
        fitted.parameters[j] = w.parameters[offset + j];
        fitted.intervals.push_back(w.uncertainty.parameters[offset + j].interval);
      }
      kept.push_back(std::move(fitted));
    }
    model->effects = std::move(kept);
  } else {
    model->effects.clear();
  }
  model->schedule.reset();
  model->coefficient_schedule.reset();
  model->joint = with_effects ? w.law : f.law;
  for (model::JointRegressor& r : model->joint->regressors) {
    r.convention = "in the sense of the input (" + model->input.convention + "); velocity = d displacement / dt";
  }
  model->joint->regressors[0].name = model->input.name;
  for (std::size_t k = 1; k < model->joint->regressors.size(); ++k) {
    model->joint->regressors[k].name = model->joint->regressors[k].role;
  }
  const double u2 = output_to_si * output_to_si;
  const int p = with_effects ? w.parameter_count : static_cast<int>(f.values.size());
  const double bic = with_effects ? w.bic : f.bic;
  const double sse = (with_effects ? w.sse : f.sse) / u2;
  model->stats.n = f.n;
  model->stats.dof = f.n - p;
  model->stats.sse = sse;
  model->stats.rmse = std::sqrt(sse / std::max(1, f.n - p));
  model->stats.bic = bic;
  model->stats.aic = bic - (p + 1) * std::log(static_cast<double>(f.n)) + 2.0 * (p + 1);
  const RowScore& fit_rows = with_effects ? w.fit_score : joint.fit_score;
  model->stats.r2 = fit_rows.r2;  // on the fit rows
  model->stats.error_pct = fit_rows.error_pct;
  model->stats.adj_r2 = std::nan("");
  model->stats.sst = std::nan("");
  model->stats.rank = p;
  // The pure part's raw coefficients (c0..cd, SI, first in the
  // uncertainty) in the file's units, like `coefficients`.
  SetCoefficientIntervals(with_effects ? w.uncertainty : f.uncertainty, f.law.total_degree, input_to_si, output_to_si,
                          &model->stats);
  model->selection = "identify --joint: total degree " + std::to_string(f.law.total_degree) +
                     " by the lowest model-row BIC; " + joint.reason +
                     (with_effects ? "; with the loop's effects: " + w.reason : "");
}

std::string JointLawSummaryText(const JointLawIdentification& joint, const std::string& output_unit) {
  const JointLawFit& f = joint.fit;
  std::string roles;
  for (const auto& r : f.law.regressors) roles += (roles.empty() ? "" : " x ") + r.role;
  std::string text = "\njoint law in " + roles + ", total degree " + std::to_string(f.law.total_degree) + " (" +
                     std::to_string(f.values.size()) + " parameters)\n";
  text += "  select RMSE (cross-validated) " + Text(f.select_rmse) + " " + output_unit + " vs the loop's " +
          Text(joint.loop_select_rmse) + "; test RMSE " + Text(joint.test_score.rmse) + " " + output_unit + "\n";
  text += "  " + joint.reason + "\n";
  const std::string table_head = "(SI; joint monomials of the scaled regressors in N; ";
  if (joint.chosen) text += "  its parameters " + table_head + f.uncertainty.method + "):\n" + ParameterTableText(f.uncertainty);
  const JointWithEffects& w = joint.with_effects;
  std::string held;
  for (const std::string& type : w.held_by_joint) held += (held.empty() ? "" : ", ") + type;
  if (!held.empty()) text += "  the joint law holds the loop's " + held + " as a monomial\n";
  if (w.tried) {
    std::string effects;
    for (const EffectInstance& e : w.structure.effects) effects += (effects.empty() ? "" : " + ") + e.type();
    text += "  with the loop's effects (" + effects + ", " + std::to_string(w.parameter_count) +
            " parameters): select RMSE (cross-validated) " + Text(w.select_rmse) + " " + output_unit +
            "; test RMSE " + Text(w.test_score.rmse) + " " + output_unit + "\n  " + w.reason + "\n";
    text += "  its parameters " + table_head + w.uncertainty.method + "):\n" + ParameterTableText(w.uncertainty);
  } else {
    text += "  with the loop's effects: " + w.reason + "\n";
  }
  return text;
}

}  // namespace qcar::fit
