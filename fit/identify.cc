#include "fit/identify.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

#include "fit/generalization.h"

namespace qcar::fit {
namespace {

double SumOfSquaresAbout(const std::vector<double>& y, const std::vector<int>& rows) {
  double mean = 0;
  for (int r : rows) mean += y[r];
  mean /= static_cast<double>(std::max<std::size_t>(rows.size(), 1));
  double sst = 0;
  for (int r : rows) sst += (y[r] - mean) * (y[r] - mean);
  return sst;
}

std::vector<double> Residual(const ModelStructure& m, const std::vector<double>& p, const Record& record) {
  const std::vector<double> predicted = PredictAll(m, p, record.samples);
  std::vector<double> r(predicted.size());
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = record.y[i] - predicted[i];
  return r;
}

// The law fitted on the training rows and scored on them and on the held-out rows.
struct TrainingFit {
  std::vector<double> parameters;
  double training_bic = 0;
  double holdout_rmse = 0;  // output unit
};

TrainingFit ScoreTraining(const ModelStructure& m, std::vector<double> parameters, const Record& record,
                          const std::vector<int>& train, const std::vector<int>& hold) {
  const double u2 = record.output_to_si * record.output_to_si;
  TrainingFit fit;
  const std::vector<double> predicted = PredictAll(m, parameters, record.samples);
  double sse_train = 0, sse_hold = 0;
  for (int r : train) sse_train += (record.y[r] - predicted[r]) * (record.y[r] - predicted[r]);
  for (int r : hold) sse_hold += (record.y[r] - predicted[r]) * (record.y[r] - predicted[r]);
  fit.parameters = std::move(parameters);
  fit.training_bic = Bic(sse_train / u2, static_cast<int>(train.size()), m.ParameterCount());
  fit.holdout_rmse = hold.empty() ? std::numeric_limits<double>::quiet_NaN()
                                  : std::sqrt(sse_hold / u2 / static_cast<double>(hold.size()));
  return fit;
}

ModelScore ScoreAll(const ModelStructure& m, const std::vector<double>& parameters, const Record& record,
                    const TrainingFit& training) {
  const double u2 = record.output_to_si * record.output_to_si;
  const std::vector<int> all = record.AllRows();
  ModelScore s;
  s.n = record.size();
  s.parameters = m.ParameterCount();
  s.sse = SumOfSquares(m, parameters, record, all) / u2;
  const double sst = SumOfSquaresAbout(record.y, all) / u2;
  s.rmse = std::sqrt(s.sse / std::max(1, s.n - s.parameters));
  s.r2 = sst > 0 ? 1 - s.sse / sst : std::numeric_limits<double>::quiet_NaN();
  s.error_pct = 100 * (1 - s.r2);
  s.bic = Bic(s.sse, s.n, s.parameters);
  s.holdout_rmse = training.holdout_rmse;
  s.training_bic = training.training_bic;
  return s;
}

// The law with its polynomial of another degree, refitted jointly on the
// training rows from the current effects and a padded or truncated
// polynomial; returns the degree whose training BIC is lowest (the policy
// `fit` uses, applied with the effects in place).
struct DegreeChoice {
  ModelStructure structure;
  TrainingFit fit;
};

DegreeChoice ReselectDegree(const ModelStructure& current, const TrainingFit& current_fit,
                            const Record& record, const std::vector<int>& train,
                            const std::vector<int>& hold, const IdentifyOptions& options) {
  DegreeChoice best{current, current_fit};
  const int distinct = CountDistinct(record.X(), {}, kDistinctCountCap);
  for (int degree = options.baseline.min_degree; degree <= options.baseline.max_degree; ++degree) {
    if (degree == current.degree || degree + 1 >= distinct) continue;
    ModelStructure candidate = current;
    candidate.degree = degree;
    std::vector<double> start(current_fit.parameters.begin(),
                              current_fit.parameters.begin() + std::min(degree, current.degree) + 1);
    start.resize(static_cast<std::size_t>(degree) + 1, 0.0);
    start.insert(start.end(), current_fit.parameters.begin() + current.degree + 1, current_fit.parameters.end());
    const JointFitSummary refit = FitJointly(candidate, record, train, start, options.joint);
    const TrainingFit scored = ScoreTraining(candidate, refit.parameters, record, train, hold);
    if (scored.training_bic < best.fit.training_bic) best = {candidate, scored};
  }
  return best;
}

std::string Format(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, a, b, c, d);
  return buffer;
}

}  // namespace

double Bic(double sse, int n, int parameters) {
  const double nn = n;
  const double safe = std::max(sse, std::numeric_limits<double>::min());
  return nn * std::log(2 * std::numbers::pi * safe / nn) + nn + (parameters + 1) * std::log(nn);
}

bool IdentifyOptions::IsValid(std::string* error) const {
  if (!baseline.IsValid(error) || !joint.IsValid(error) || !whiteness.IsValid(error)) return false;
  if (baseline.fit.through_origin || baseline.fit.fixed_intercept) {
    if (error) *error = "identify fits the constant term (no through-origin or fixed intercept)";
    return false;
  }
  if (!(min_delta_bic >= 0)) {
    if (error) *error = "min_delta_bic must be >= 0";
    return false;
  }
  for (const std::string& type : allowed) {
    if (!model::effects::FindEffectType(type)) {
      if (error) *error = "unknown effect type '" + type + "'";
      return false;
    }
  }
  return true;
}

IdentifySummary Identify(const Record& record, const IdentifyOptions& options) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  IdentifySummary summary;
  const std::vector<int> train = record.TrainingRows(), hold = record.HoldoutRows();
  const std::vector<int> all = record.AllRows();

  // Baseline: the degree `fit` selects, on all data.
  summary.degree_selection = SelectDegree(record.X(), record.y, {}, options.baseline);
  const PolynomialFit& chosen = summary.degree_selection.Chosen();
  ModelStructure current;
  current.degree = chosen.degree;
  current.scaling = chosen.scaling;
  summary.baseline_structure = current;
  summary.baseline_parameters = chosen.scaled_coefficients;

  JointFitOptions joint = options.joint;
  TrainingFit fit = ScoreTraining(
      current, FitJointly(current, record, train, chosen.scaled_coefficients, joint).parameters,
      record, train, hold);
  summary.baseline = ScoreAll(current, summary.baseline_parameters, record, fit);
  std::vector<double> holdout_after;

  for (int step = 0; step < options.max_effects; ++step) {
    std::vector<CandidateTrial> trials;
    int best = -1;
    TrainingFit best_fit;
    ModelStructure best_structure;
    int best_replaces = -1;
    for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
      const std::string type = model::effects::EffectTypeName(kind);
      if (current.Has(kind)) continue;
      if (!options.allowed.empty() &&
          std::find(options.allowed.begin(), options.allowed.end(), type) == options.allowed.end()) {
        continue;
      }
      CandidateTrial trial;
      trial.type = type;
      trial.applicable = model::effects::VisitEffect(kind, [&](auto e) {
        return decltype(e)::Applicable(record.traits, &trial.why_not);
      });
      // A generalization (bouc_wen of Dahl's hysteresis) replaces the effect
      // it generalizes, started exactly at that effect's fit.
      const int replaces = GeneralizationTarget(
          kind, [&](int k) { return current.Find(k); }, "law", &trial.applicable, &trial.why_not);
      if (!trial.applicable) {
        trials.push_back(trial);
        continue;
      }
      ModelStructure candidate = current;
      std::vector<double> start_parameters;
      int position = 0;
      if (replaces >= 0) {
        start_parameters = GeneralizeEffect(current, fit.parameters, replaces,
                                            MakeEffectInstance(kind, record.traits), &candidate);
        position = replaces;
      } else {
        const EffectStart start = InitializeEffect(kind, current, fit.parameters, record, train, joint);
        candidate.effects.push_back(start.instance);
        start_parameters = start.parameters;
        position = static_cast<int>(current.effects.size());
      }
      const JointFitSummary refit = FitJointly(candidate, record, train, start_parameters, joint);
      const TrainingFit scored = ScoreTraining(candidate, refit.parameters, record, train, hold);
      trial.holdout_rmse = scored.holdout_rmse;
      trial.delta_bic = fit.training_bic - scored.training_bic;
      trial.qualifies = trial.delta_bic > options.min_delta_bic && scored.holdout_rmse < fit.holdout_rmse;
      const auto first = refit.parameters.begin() + candidate.EffectOffset(position);
      trial.parameters.assign(first, first + static_cast<long>(candidate.effects[position].parameters.size()));
      if (trial.qualifies && (best < 0 || scored.holdout_rmse < best_fit.holdout_rmse)) {
        best = static_cast<int>(trials.size());
        best_fit = scored;
        best_structure = candidate;
        best_replaces = replaces;
      }
      trials.push_back(trial);
    }
    if (best >= 0) trials[best].added = true;
    summary.steps.push_back(trials);
    if (best < 0) break;
    AddedEffect added;
    added.type = trials[best].type;
    added.holdout_rmse_after = best_fit.holdout_rmse;
    added.delta_bic = trials[best].delta_bic;
    if (best_replaces >= 0) {
      // effects_added follows the law's effects: the generalization takes the place of what it generalizes.
      added.generalizes = summary.effects_added[best_replaces].type;
      summary.effects_added[best_replaces] = added;
    } else {
      summary.effects_added.push_back(added);
    }
    current = best_structure;
    fit = best_fit;
    // An effect can take over what a higher (or need a lower) degree did.
    const DegreeChoice choice = ReselectDegree(current, fit, record, train, hold, options);
    if (choice.structure.degree != current.degree) {
      summary.degree_changes.push_back({added.type, current.degree, choice.structure.degree});
      current = choice.structure;
      fit = choice.fit;
      summary.effects_added[best_replaces >= 0 ? best_replaces : summary.effects_added.size() - 1]
          .holdout_rmse_after = fit.holdout_rmse;
    }
  }

  // Final law on all rows.
  summary.final_structure = current;
  const JointFitSummary final_fit = FitJointly(current, record, all, fit.parameters, joint);
  summary.final_parameters = final_fit.parameters;
  summary.final = ScoreAll(current, summary.final_parameters, record, fit);
  const std::vector<double> errors = StandardErrors(current, summary.final_parameters, record, all);
  const int dof = std::max(1, record.size() - current.ParameterCount());
  const double t = boost::math::quantile(boost::math::students_t(dof), 0.975);
  for (std::size_t e = 0; e < current.effects.size(); ++e) {
    AddedEffect& added = summary.effects_added[e];
    const EffectInstance& instance = current.effects[e];
    const int offset = current.EffectOffset(static_cast<int>(e));
    for (std::size_t j = 0; j < instance.parameters.size(); ++j) {
      const double value = summary.final_parameters[offset + j];
      added.names.push_back(instance.parameters[j].name);
      added.units.push_back(instance.parameters[j].unit);
      added.values.push_back(value);
      const double se = errors[offset + j];
      added.intervals.push_back({value - t * se, value + t * se});
    }
    added.settings = instance.settings;
  }

  summary.baseline_residual = Residual(summary.baseline_structure, summary.baseline_parameters, record);
  summary.final_residual = Residual(current, summary.final_parameters, record);
  summary.residual_before = DiagnoseResidual(record, summary.baseline_residual, summary.baseline_structure,
                                             summary.baseline_parameters, options.whiteness);
  summary.residual_after = DiagnoseResidual(record, summary.final_residual, summary.baseline_structure,
                                            summary.baseline_parameters, options.whiteness);
  const auto& w = summary.residual_after.whiteness;
  if (!w.white) {
    summary.structure_left_unexplained = true;
    const auto& where = summary.residual_after.where;
    std::string text = Format("structure left unexplained: the residual is not white (Ljung-Box Q = %.4g "
                              "over %.0f lags, p = %.3g < %.3g)",
                              w.q, w.lags, w.p_value, w.level);
    if (std::isfinite(where.dominant_frequency_hz)) {
      text += Format("; dominant frequency %.4g Hz (%.0f %% of the residual power)",
                     where.dominant_frequency_hz, 100 * where.frequency_power_fraction);
    }
    text += Format("; largest residual RMS for input in [%.4g, %.4g] (SI), %.2f x the overall RMS",
                   where.input_low, where.input_high, where.range_rms_ratio);
    summary.unexplained_text = text;
  }
  summary.warnings = summary.degree_selection.warnings;
  if (!final_fit.usable) summary.warnings.push_back("final joint fit not usable: " + final_fit.report);
  return summary;
}

}  // namespace qcar::fit
