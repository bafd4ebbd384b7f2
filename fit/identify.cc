#include "fit/identify.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>
#include <tuple>

#include <Eigen/Dense>

#include "fit/confound.h"
#include "fit/elimination.h"
#include "fit/generalization.h"
#include "fit/plausibility.h"
#include "fit/polyfit.h"
#include "fit/unschedule.h"
#include "sim/batch.h"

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
  const std::vector<double> predicted = PredictAll(m, p, record.samples, record.Schedule());
  std::vector<double> r(predicted.size());
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = record.y[i] - predicted[i];
  return r;
}

// The rows a law is judged on: it is fitted on the model rows (fit and
// select) and compared by its BIC there; its select RMSE is cross-validated
// over the record's selection folds (fit/record.h, Record::Folds).
struct Protocol {
  std::vector<int> model;
  std::vector<Record::Fold> folds;
};

Protocol MakeProtocol(const Record& record) { return {record.ModelRows(), record.Folds()}; }

// The screening windows (IdentifyOptions::screen_samples, fit/record.h
// ScreeningCopy) and their protocol.
struct Screen {
  Record record;
  Protocol protocol;
};

// A law fitted on the model rows, its BIC there and (once Validate has run)
// its cross-validated select RMSE.
struct SelectionFit {
  std::vector<double> parameters;  // SI, the model-row optimum
  double bic = 0;                  // on the model rows
  double select_rmse = std::numeric_limits<double>::quiet_NaN();  // output unit
  // Each held-out row's prediction by the fold law that held it out (SI);
  // NaN on the other rows.
  std::vector<double> held_out;
  double trust_radius = 1e4;
};

// At most this trust radius carried from a nearby fit (Validate below).
constexpr double kFoldTrustRadiusCap = 1e8;

SelectionFit FitModelRows(const ModelStructure& m, const std::vector<double>& start, const Record& record,
                          const Protocol& protocol, const JointFitOptions& joint) {
  const double u2 = record.output_to_si * record.output_to_si;
  SelectionFit fit;
  const JointFitSummary s = FitJointly(m, record, protocol.model, start, joint);
  fit.parameters = s.parameters;
  fit.trust_radius = s.trust_radius;
  // The fit's own sum when its last cost was swept on doubles (the same sum).
  const double sse = std::isfinite(s.sse) ? s.sse : SumOfSquares(m, fit.parameters, record, protocol.model);
  fit.bic = Bic(sse / u2, static_cast<int>(protocol.model.size()), m.ParameterCount());
  return fit;
}

// K-fold block cross-validation: per fold the law is refitted on the rows
// the fold keeps (FitFolds, fit/fold_refit.h: by default two steps, the
// first on a linearization the folds share, where they suffice), started from
// the model-row optimum (a local refinement,
// so a law with several optima stays in the basin all the rows chose) and
// at the trust radius the model-row fit ended with (at most
// kFoldTrustRadiusCap: a fold's optimum is near, so Levenberg-Marquardt need
// not grow its radius back from the default 1e4 step by step), and
// scored on the block it holds out; the select RMSE pools the held-out
// errors of every fold. Serial, so the sum's order is fixed.

void Validate(const ModelStructure& m, const Record& record, const Protocol& protocol, const JointFitOptions& model_joint,
              FoldRefit mode, SelectionFit* fit) {
  JointFitOptions joint = model_joint;
  joint.initial_trust_radius = std::min(fit->trust_radius, kFoldTrustRadiusCap);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  fit->held_out.assign(record.y.size(), nan);
  double sse = 0;
  std::size_t n = 0;
  const std::vector<FoldLaw> laws = FitFolds(m, record, protocol.folds, fit->parameters, joint, mode);
  for (std::size_t f = 0; f < laws.size(); ++f) {
    if (laws[f].parameters.empty()) continue;
    const std::vector<double>& predicted = laws[f].predicted;
    for (int r : protocol.folds[f].held_out) {
      const double e = record.y[r] - predicted[r];
      sse += e * e;
      fit->held_out[r] = predicted[r];
    }
    n += protocol.folds[f].held_out.size();
  }
  fit->select_rmse = n == 0 ? nan : std::sqrt(sse / (record.output_to_si * record.output_to_si) / static_cast<double>(n));
}

SelectionFit FitAndValidate(const ModelStructure& m, const std::vector<double>& start, const Record& record,
                            const Protocol& protocol, const JointFitOptions& joint, FoldRefit mode) {
  SelectionFit fit = FitModelRows(m, start, record, protocol, joint);
  Validate(m, record, protocol, joint, mode, &fit);
  return fit;
}

std::vector<int> HeldOutRows(const Protocol& protocol) {
  std::vector<int> rows;
  for (const Record::Fold& fold : protocol.folds) rows.insert(rows.end(), fold.held_out.begin(), fold.held_out.end());
  std::sort(rows.begin(), rows.end());
  return rows;
}

// The final law (refitted on the model rows) scored three ways; `selection`
// is the same structure as the loop judged it (its folds' held-out rows).
ModelScore ScoreModel(const ModelStructure& m, const std::vector<double>& parameters, const Record& record,
                      const SelectionFit& selection, const Protocol& protocol, const Record* test_record) {
  const double u2 = record.output_to_si * record.output_to_si;
  const std::vector<int> rows = record.ModelRows();
  ModelScore s;
  s.n = static_cast<int>(rows.size());
  s.parameters = m.ParameterCount();
  s.sse = SumOfSquares(m, parameters, record, rows) / u2;
  const double sst = SumOfSquaresAbout(record.y, rows) / u2;
  s.rmse = std::sqrt(s.sse / std::max(1, s.n - s.parameters));
  s.r2 = sst > 0 ? 1 - s.sse / sst : std::numeric_limits<double>::quiet_NaN();
  s.error_pct = 100 * (1 - s.r2);
  s.bic = Bic(s.sse, s.n, s.parameters);
  s.select_rmse = selection.select_rmse;
  s.fit_bic = selection.bic;
  const std::vector<double> predicted = PredictAll(m, parameters, record.samples, record.Schedule());
  s.fit = ScoreRows(predicted, record, rows);
  s.select = ScoreRows(selection.held_out, record, HeldOutRows(protocol));
  s.test = test_record ? ScoreRows(PredictAll(m, parameters, test_record->samples, test_record->Schedule()), *test_record,
                                   test_record->AllRows())
                       : ScoreRows(predicted, record, record.TestRows());
  return s;
}

// The fit-row law's RMS error on the test rows (or the test record): for the
// Pareto list only, never for a choice.
double TestRmse(const ModelStructure& m, const std::vector<double>& parameters, const Record& record,
                const Record* test_record) {
  const Record& source = test_record ? *test_record : record;
  return ScoreRows(PredictAll(m, parameters, source.samples, source.Schedule()), source,
                   test_record ? test_record->AllRows() : record.TestRows())
      .rmse;
}

std::string Describe(const ModelStructure& m) {
  std::string text = "degree " + std::to_string(m.degree) + (m.scheduled ? "(scheduled)" : "");
  for (const auto& e : m.effects) text += " + " + e.type() + (e.scheduled ? "(scheduled)" : "");
  if (m.schedule_lag) text += " + lagged schedule";
  return text;
}

bool HasAdditiveEffect(const ModelStructure& m) {
  return std::any_of(m.effects.begin(), m.effects.end(),
                     [](const auto& e) { return e.stage() == model::effects::Stage::kAdditive; });
}

bool HasScheduledTerm(const ModelStructure& m) {
  return m.scheduled || std::any_of(m.effects.begin(), m.effects.end(), [](const auto& e) { return e.scheduled; });
}

// The law with its scheduling input lagged, started at the time constant of
// a geometric grid (factor 2, over the `lag` effect's box: 0.2 steps to 5 %
// of the record) with the lowest model-row error, the rest held: the error
// is not convex in tau_s, so the joint fit starts in the right basin.
std::vector<double> StartScheduleLag(const ModelStructure& current, const std::vector<double>& parameters,
                                     const Record& record, const std::vector<int>& rows, ModelStructure* out) {
  const model::effects::ParameterSpec box = model::effects::Lag::Parameters(record.traits).at(0);
  double best_tau = box.initial, best_sse = std::numeric_limits<double>::infinity();
  for (double tau = box.lower; tau <= box.upper; tau *= 2) {
    ModelStructure lagged;
    const std::vector<double> p = LagSchedule(current, parameters, tau, box.lower, box.upper, &lagged);
    const double sse = SumOfSquares(lagged, p, record, rows);
    if (sse < best_sse) {
      best_sse = sse;
      best_tau = tau;
    }
  }
  return LagSchedule(current, parameters, best_tau, box.lower, box.upper, out);
}

// The intercepts and slopes of k scheduled parameters (fit/identify.h,
// EffectSchedule) from their values at the two ends [low, high] of the
// scheduling input (the k at `low` from `offset` in the law, then the k at
// `high`), and their covariance: an effect's parameters, or the polynomial's
// raw coefficients (as the uncertainty reports them).
EffectSchedule ScheduleOf(double schedule_low, double schedule_high, int k, int offset,
                          const ParameterUncertainty& u, const Record& record) {
  EffectSchedule out;
  out.input = record.schedule_input;
  out.unit = record.schedule_unit;
  out.range = {schedule_low, schedule_high};
  const double span = schedule_high - schedule_low;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int j = 0; j < k; ++j) {
    const auto a = static_cast<std::size_t>(offset + j), b = static_cast<std::size_t>(offset + k + j);
    const double low = u.parameters[a].value, high = u.parameters[b].value;
    const double slope = (high - low) / span, intercept = low - slope * schedule_low;
    out.slopes.push_back(slope);
    out.intercepts.push_back(intercept);
    const ParameterEstimate& pa = u.parameters[a];
    const ParameterEstimate& pb = u.parameters[b];
    // The quantile the intervals were drawn with: half-width over stderr of
    // a parameter with a two-sided interval.
    const double sa = pa.stderr_si, sb = pb.stderr_si, rho = u.correlation[a][b];
    const double t = std::isfinite(sa) && sa > 0 ? (pa.interval[1] - pa.value) / sa : nan;
    // slope = (high - low) / span; intercept = low (1 + s0 / span) - high s0 / span.
    const double c = schedule_low / span;
    const double var_slope = (sa * sa + sb * sb - 2 * rho * sa * sb) / (span * span);
    const double var_intercept = (1 + c) * (1 + c) * sa * sa + c * c * sb * sb - 2 * (1 + c) * c * rho * sa * sb;
    const bool ok = std::isfinite(t) && std::isfinite(sb) && std::isfinite(rho);
    const double hs = ok ? t * std::sqrt(std::max(0.0, var_slope)) : nan;
    const double hi = ok ? t * std::sqrt(std::max(0.0, var_intercept)) : nan;
    out.slope_intervals.push_back({slope - hs, slope + hs});
    out.intercept_intervals.push_back({intercept - hi, intercept + hi});
  }
  return out;
}

// The law without effect `index`, its parameters cut out of `parameters`.
std::pair<ModelStructure, std::vector<double>> Without(const ModelStructure& m, const std::vector<double>& parameters,
                                                       int index) {
  ModelStructure out = m;
  out.effects.erase(out.effects.begin() + index);
  std::vector<double> p = parameters;
  const int offset = m.EffectOffset(index);
  p.erase(p.begin() + offset, p.begin() + offset + static_cast<int>(m.effects[index].parameters.size()));
  return {out, p};
}

bool WithinBudget(const ModelStructure& m, const IdentifyOptions& options) {
  return options.max_parameters == 0 || m.ParameterCount() <= options.max_parameters;
}

// The addition rule: does `with` earn its place over `without`?
bool Improves(const SelectionFit& with, const SelectionFit& without, const IdentifyOptions& options) {
  return without.bic - with.bic > options.min_delta_bic &&
         with.select_rmse < (1 - options.min_relative_improvement) * without.select_rmse;
}

// The law with its polynomial of another degree, refitted jointly on the
// model rows from the current effects and a padded or truncated
// polynomial; returns the degree whose model-row BIC is lowest (the policy
// `fit` uses, applied with the effects in place), cross-validated.
struct DegreeChoice {
  ModelStructure structure;
  SelectionFit fit;
};

// The start of a lower degree: the polynomial of `degree` closest (least
// squares over the model rows' inputs) to the current polynomial, so the
// force the effects see hardly changes and the effects start near their
// optimum; truncating the top terms instead moves the force by up to their
// size (the refits then started at 10-100 times the optimum's cost). A
// higher degree is padded with zeros (exact), and a scheduled polynomial is
// truncated (WithDegree).
std::vector<double> StartAtDegree(const ModelStructure& current, const std::vector<double>& parameters, int degree,
                                  const Record& record, const std::vector<int>& rows, ModelStructure* out) {
  std::vector<double> start = WithDegree(current, parameters, degree, out);
  if (degree >= current.degree || current.scheduled || rows.empty()) return start;
  const auto n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd basis(n, degree + 1);
  Eigen::VectorXd target(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double z = current.scaling.ToScaled(record.samples[static_cast<std::size_t>(rows[static_cast<std::size_t>(i)])].x);
    double force = parameters[static_cast<std::size_t>(current.degree)];
    for (int j = current.degree - 1; j >= 0; --j) force = force * z + parameters[static_cast<std::size_t>(j)];
    target(i) = force;
    double power = 1;
    for (int j = 0; j <= degree; ++j, power *= z) basis(i, j) = power;
  }
  const Eigen::VectorXd c = basis.colPivHouseholderQr().solve(target);
  if (!c.allFinite()) return start;
  for (int j = 0; j <= degree; ++j) start[static_cast<std::size_t>(j)] = c(j);
  return start;
}

// `current` refitted with its polynomial at `degree` (StartAtDegree, the
// effects started at their fit); not cross-validated.
DegreeChoice RefitAtDegree(const ModelStructure& current, const SelectionFit& current_fit, int degree,
                           const Record& record, const Protocol& protocol, const IdentifyOptions& options) {
  ModelStructure candidate;
  const std::vector<double> start = StartAtDegree(current, current_fit.parameters, degree, record,
                                                   protocol.model, &candidate);
  return {candidate, FitModelRows(candidate, start, record, protocol, options.joint)};
}

// `known`: a refit of `current` at a lower degree already made (the one
// DescendDegree refused: the same start, so the same fit), not made again.
DegreeChoice ReselectDegree(const ModelStructure& current, const SelectionFit& current_fit,
                            const Record& record, const Protocol& protocol, const IdentifyOptions& options,
                            const std::optional<DegreeChoice>& known) {
  DegreeChoice best{current, current_fit};
  const int distinct = CountDistinct(record.X(), {}, kDistinctCountCap);
  std::vector<int> degrees;
  for (int degree = options.baseline.min_degree; degree <= options.baseline.max_degree; ++degree) {
    const int blocks = current.scheduled ? 2 : 1;
    const bool affordable = options.max_parameters == 0 ||
                            current.ParameterCount() + (degree - current.degree) * blocks <= options.max_parameters;
    if (degree != current.degree && degree + 1 < distinct && affordable) degrees.push_back(degree);
  }
  // The lower degrees and the highest first, each on its own thread. A
  // degree between the current and the highest nests in the highest (its
  // top coefficients at zero), so its SSE is at least the highest's and its
  // BIC at least the highest's less ln n per parameter it has fewer: one
  // whose bound cannot beat the best BIC so far is not refitted (it could
  // not be chosen). The rest are refitted, then all compared in ascending
  // order.
  std::vector<DegreeChoice> tried(degrees.size());
  std::vector<char> fitted(degrees.size(), 0);
  const auto refit = [&](const std::vector<std::size_t>& which) {
    sim::ParallelFor(which.size(), options.threads, [&](std::size_t i) {
      tried[which[i]] = RefitAtDegree(current, current_fit, degrees[which[i]], record, protocol, options);
      fitted[which[i]] = 1;
    });
  };
  std::vector<std::size_t> first, between;
  for (std::size_t i = 0; i < degrees.size(); ++i) {
    const bool highest = i + 1 == degrees.size() && degrees[i] > current.degree;
    if (known && degrees[i] == known->structure.degree && degrees[i] < current.degree) {
      tried[i] = *known;
      fitted[i] = 1;
    } else {
      (degrees[i] < current.degree || highest ? first : between).push_back(i);
    }
  }
  refit(first);
  if (!between.empty()) {
    const DegreeChoice& highest = tried.back();
    double best_bic = best.fit.bic;
    for (std::size_t i = 0; i < tried.size(); ++i) {
      if (fitted[i]) best_bic = std::min(best_bic, tried[i].fit.bic);
    }
    const double log_n = std::log(static_cast<double>(protocol.model.size()));
    const int per_degree = current.scheduled ? 2 : 1;
    std::vector<std::size_t> needed;
    for (std::size_t i : between) {
      const int fewer = (degrees.back() - degrees[i]) * per_degree;
      if (highest.fit.bic - fewer * log_n < best_bic) needed.push_back(i);
    }
    refit(needed);
  }
  bool changed = false;
  for (std::size_t i = 0; i < tried.size(); ++i) {
    if (!fitted[i]) continue;
    DegreeChoice& choice = tried[i];
    if (choice.fit.bic < best.fit.bic) {
      best = std::move(choice);
      changed = true;
    }
  }
  if (changed) Validate(best.structure, record, protocol, options.joint, options.fold_refit, &best.fit);
  return best;
}

// A candidate judged at the degree it needs: an effect can make the
// polynomial's top terms redundant (even powers imitating the kink of an
// asymmetry), and judged at the current degree it would pay for terms it
// has replaced. Walks down from the current degree while the model-row BIC
// falls, so a candidate that needs every term costs one extra fit; the
// degree it stops at is cross-validated, unless its BIC does not beat
// `bic_to_beat` (the current law's) by more than min_delta_bic: then the
// addition rule rejects it whatever its select RMSE, which is left NaN
// (IdentifyOptions::cross_validate_rejected). Over the parameter budget it
// walks down until the law fits the budget. `refused` gets the lower degree's
// fit that stopped the walk, if one did (ReselectDegree's `known`).
DegreeChoice DescendDegree(const ModelStructure& candidate, const SelectionFit& candidate_fit, double bic_to_beat,
                           const Record& record, const Protocol& protocol, const IdentifyOptions& options,
                           std::optional<DegreeChoice>* refused) {
  DegreeChoice best{candidate, candidate_fit};
  // Each degree less removes at most ln n from the BIC (its SSE cannot fall:
  // the lower polynomial nests in the higher). A candidate that could not
  // beat bic_to_beat by min_delta_bic even at min_degree is rejected whatever
  // the descent finds, so it is not descended (unless over the budget).
  const double log_n = std::log(static_cast<double>(protocol.model.size()));
  const int per_degree = candidate.scheduled ? 2 : 1;
  const double best_reachable =
      candidate_fit.bic - (candidate.degree - options.baseline.min_degree) * per_degree * log_n;
  const bool hopeless = WithinBudget(candidate, options) &&
                        !(bic_to_beat - best_reachable > options.min_delta_bic);
  for (int degree = candidate.degree - 1; degree >= options.baseline.min_degree && !hopeless; --degree) {
    DegreeChoice lower = RefitAtDegree(best.structure, best.fit, degree, record, protocol, options);
    if (!(lower.fit.bic < best.fit.bic) && WithinBudget(best.structure, options)) {
      *refused = std::move(lower);
      break;
    }
    best = std::move(lower);
  }
  if (options.cross_validate_rejected || bic_to_beat - best.fit.bic > options.min_delta_bic) {
    Validate(best.structure, record, protocol, options.joint, options.fold_refit, &best.fit);
  }
  return best;
}

std::string Format(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, a, b, c, d);
  return buffer;
}

// Empty when a candidate's gain direction `regressor` still earns its BIC
// once every function of the input alone is projected out of it and of the
// current residual (fit/confound.h); else why not: the gain was a shape the
// polynomial lacks, not the `claim` the effect makes.
std::string GainIsInputShape(const std::string& claim, const std::vector<double>& residual,
                             const std::vector<double>& regressor, const Record& record, const std::vector<int>& rows,
                             double min_delta_bic) {
  const InputShapeNull null = GainBeyondInputShape(record.X(), residual, regressor, rows);
  if (null.delta_bic > min_delta_bic) return "";
  return Format(("its gain is a function of the input alone (dBIC %.3g once %.0f input bins are fitted, "
                 "threshold %.3g): a shape the polynomial lacks, not " + claim).c_str(),
                null.delta_bic, null.bins, min_delta_bic);
}

// A drift's regressor: (t - t_ref) times the current force.
std::string DriftIsInputShape(const ModelStructure& current, const std::vector<double>& parameters,
                              const Record& record, const std::vector<int>& model_rows, double min_delta_bic) {
  const std::vector<double> predicted = PredictAll(current, parameters, record.samples, record.Schedule());
  const double t_ref = 0.5 * (record.traits.t_min + record.traits.t_max);
  std::vector<double> residual(predicted.size()), regressor(predicted.size());
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    residual[i] = record.y[i] - predicted[i];
    regressor[i] = (record.samples[i].t - t_ref) * predicted[i];
  }
  return GainIsInputShape("a change over time", residual, regressor, record, model_rows, min_delta_bic);
}

// What an effect claims beyond the model input, for the same null: a memory
// of the motion (a simulator state), the rate, the displacement; "" for the
// effects that are functions of the input (friction, asymmetry, bump stop,
// lift-off) and for drift (its own regressor above).
std::string ClaimBeyondTheInput(int kind) {
  const std::string type = model::effects::EffectTypeName(kind);
  if (model::effects::VisitEffect(kind, [](auto e) { return decltype(e)::kStateSize > 0; })) {
    return "a memory of the motion";
  }
  if (type == model::effects::RateDependence::kType) return "a dependence on the rate";
  if (type == model::effects::PositionDependence::kType) return "a dependence on the displacement";
  return "";
}

// The candidate's gain direction: what it changes in the current law's
// prediction (a change of the polynomial alone is projected out with the
// rest of the input's functions).
std::string CandidateIsInputShape(const std::string& claim, const ModelStructure& current,
                                  const std::vector<double>& current_parameters, const ModelStructure& candidate,
                                  const std::vector<double>& candidate_parameters, const Record& record,
                                  const std::vector<int>& model_rows, double min_delta_bic) {
  const std::vector<double> before = PredictAll(current, current_parameters, record.samples, record.Schedule());
  const std::vector<double> after = PredictAll(candidate, candidate_parameters, record.samples, record.Schedule());
  std::vector<double> residual(before.size()), regressor(before.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    residual[i] = record.y[i] - before[i];
    regressor[i] = after[i] - before[i];
  }
  return GainIsInputShape(claim, residual, regressor, record, model_rows, min_delta_bic);
}

}  // namespace

RowScore ScoreRows(const std::vector<double>& predicted, const Record& record, const std::vector<int>& rows) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  RowScore s;
  s.n = static_cast<int>(rows.size());
  if (rows.empty()) {
    s.rmse = s.r2 = s.error_pct = s.relative_error_pct = kNaN;
    return s;
  }
  const double u = record.output_to_si;
  double sse = 0, yy = 0;
  for (int r : rows) {
    const double e = record.y[r] - predicted[r];
    sse += e * e;
    yy += record.y[r] * record.y[r];
  }
  const double sst = SumOfSquaresAbout(record.y, rows);
  s.rmse = std::sqrt(sse / static_cast<double>(rows.size())) / u;
  s.r2 = sst > 0 ? 1 - sse / sst : kNaN;
  s.error_pct = 100 * (1 - s.r2);
  s.relative_error_pct = yy > 0 ? 100 * std::sqrt(sse / yy) : kNaN;
  return s;
}

double Bic(double sse, int n, int parameters) {
  // The variance is estimated too; a perfect fit keeps a finite criterion.
  return GaussianBic(std::max(sse, std::numeric_limits<double>::min()), n, parameters + 1);
}

bool IdentifyOptions::IsValid(std::string* error) const {
  if (!baseline.IsValid(error) || !joint.IsValid(error) || !whiteness.IsValid(error)) return false;
  if (baseline.fit.through_origin || baseline.fit.fixed_intercept) {
    if (error) *error = "identify fits the constant term (no through-origin or fixed intercept)";
    return false;
  }
  if (!(selection_function_tolerance > 0 && selection_function_tolerance < 1)) {
    if (error) *error = "selection_function_tolerance must be in (0, 1)";
    return false;
  }
  if (initializer_samples < 0 || screen_samples < 0 || threads < 0 || max_parameters < 0) {
    if (error) *error = "initializer_samples, screen_samples, threads and max_parameters must be >= 0";
    return false;
  }
  if (!(min_delta_bic >= 0)) {
    if (error) *error = "min_delta_bic must be >= 0";
    return false;
  }
  if (!(min_relative_improvement >= 0 && min_relative_improvement < 1)) {
    if (error) *error = "min_relative_improvement must be in [0, 1)";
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

namespace {

// One removal of an elimination and what it took out: an effect, or a
// schedule (the term stays, constant in the scheduling input), or the lag.
struct RemovedTerm {
  enum What { kEffect, kPolynomialSchedule, kEffectSchedule, kScheduleLag } what = kEffect;
  int kind = 0;  // the effect's, for kEffect and kEffectSchedule
};

struct EliminationSteps {
  Elimination elimination;
  std::vector<RemovedTerm> terms;  // one per elimination.removals
};

// The mean of the scheduling input over `rows`: where an un-scheduled term
// starts (the constant closest to the affine law on those rows).
double MeanSchedule(const Record& record, const std::vector<int>& rows) {
  double sum = 0;
  for (int r : rows) sum += record.schedule[static_cast<std::size_t>(r)];
  return rows.empty() ? 0.5 * (record.schedule_min + record.schedule_max) : sum / static_cast<double>(rows.size());
}

// BackwardEliminate from a law already judged (`with`, cross-validated);
// `with` ends as the judged fit of what is left. The terms tried out: every
// effect, every schedule (the polynomial's, each effect's: its slopes
// dropped, the term kept constant) and the lag, except the term the step
// added (`kept`, fit/elimination.h); the last scheduled term is un-scheduled
// only once the lag is out (the lag acts on the scheduled terms only).
EliminationSteps Eliminate(const ModelStructure& structure, const Record& record, const Protocol& protocol,
                           const IdentifyOptions& options, SelectionFit* judged, AddedTerm kept,
                           const Screen* screen = nullptr) {
  SelectionFit& with = *judged;
  EliminationSteps out{{structure, with.parameters, {}}, {}};
  ModelStructure& law = out.elimination.structure;
  std::vector<double>& parameters = out.elimination.parameters;
  const double at = record.schedule.empty() ? 0 : MeanSchedule(record, protocol.model);
  for (;;) {
    struct Trial {
      RemovedTerm term;
      int position = -1;  // the effect removed or un-scheduled
      std::string name;
      ModelStructure reduced;
      std::vector<double> start;
      SelectionFit fit;
    };
    std::vector<Trial> tried;
    const auto add = [&](RemovedTerm::What what, int kind, int position, std::string name) -> Trial& {
      Trial& t = tried.emplace_back();
      t.term = {what, kind};
      t.position = position;
      t.name = std::move(name);
      return t;
    };
    const int last = static_cast<int>(law.effects.size()) - 1;
    for (int i = 0; i <= last; ++i) {
      if (i == kept.effect) continue;  // just added, generalized or scheduled: the step is not undone
      Trial& t = add(RemovedTerm::kEffect, law.effects[static_cast<std::size_t>(i)].kind, i, law.effects[i].type());
      std::tie(t.reduced, t.start) = Without(law, parameters, i);
    }
    int scheduled_terms = law.scheduled ? 1 : 0;
    for (const EffectInstance& e : law.effects) scheduled_terms += e.scheduled ? 1 : 0;
    const bool may_unschedule = !law.schedule_lag || scheduled_terms > 1;
    if (law.scheduled && !kept.polynomial_schedule && may_unschedule) {
      Trial& t = add(RemovedTerm::kPolynomialSchedule, 0, -1, std::string(kScheduledPolynomial) + "@" + record.schedule_input);
      t.start = UnschedulePolynomial(law, parameters, at, &t.reduced);
    }
    for (int i = 0; i <= last; ++i) {
      const EffectInstance& e = law.effects[static_cast<std::size_t>(i)];
      if (!e.scheduled || (kept.effect_schedule && i == kept.effect) || !may_unschedule) continue;
      Trial& t = add(RemovedTerm::kEffectSchedule, e.kind, i, e.type() + "@" + record.schedule_input);
      t.start = UnscheduleEffect(law, parameters, i, at, &t.reduced);
    }
    if (law.schedule_lag && !kept.lag) {
      Trial& t = add(RemovedTerm::kScheduleLag, 0, -1, record.schedule_input + kScheduleLagSuffix);
      t.start = UnlagSchedule(law, parameters, &t.reduced);
    }
    // Each reduction refitted on its own thread, then compared in order.
    // With screening windows a reduction is judged there first (against the
    // law refitted there); one the rule still rejects there stays unjudged
    // (its term stays), the others are judged on all model rows from the
    // windows' optimum.
    SelectionFit with_screen;
    if (screen && !tried.empty()) {
      with_screen = FitAndValidate(law, parameters, screen->record, screen->protocol, options.joint, options.fold_refit);
    }
    std::vector<char> judged_in_full(tried.size(), 1);
    sim::ParallelFor(tried.size(), options.threads, [&](std::size_t i) {
      std::vector<double> start = tried[i].start;
      if (screen) {
        const SelectionFit windows = FitAndValidate(tried[i].reduced, start, screen->record, screen->protocol,
                                                    options.joint, options.fold_refit);
        if (Improves(with_screen, windows, options)) {
          judged_in_full[i] = 0;
          return;
        }
        start = windows.parameters;
      }
      tried[i].fit = FitAndValidate(tried[i].reduced, start, record, protocol, options.joint, options.fold_refit);
    });
    int remove = -1;
    for (int i = 0; i < static_cast<int>(tried.size()); ++i) {
      if (!judged_in_full[static_cast<std::size_t>(i)]) continue;
      const SelectionFit& without = tried[static_cast<std::size_t>(i)].fit;
      if (Improves(with, without, options)) continue;
      if (remove < 0 || without.select_rmse < tried[static_cast<std::size_t>(remove)].fit.select_rmse) remove = i;
    }
    if (remove < 0) return out;
    Trial& best = tried[static_cast<std::size_t>(remove)];
    out.elimination.removals.push_back({"", best.name, with.select_rmse, best.fit.select_rmse});
    out.terms.push_back(best.term);
    if (best.term.what == RemovedTerm::kEffect && best.position < kept.effect) --kept.effect;
    law = std::move(best.reduced);
    parameters = best.fit.parameters;
    with = std::move(best.fit);
  }
}

// The options of the loop's fits: the joint fit's function tolerance
// loosened to selection_function_tolerance (the final refit keeps it).
IdentifyOptions ForSelection(const IdentifyOptions& given) {
  IdentifyOptions options = given;
  options.joint.function_tolerance = std::max(given.joint.function_tolerance, given.selection_function_tolerance);
  return options;
}

}  // namespace

Elimination BackwardEliminateAfter(const ModelStructure& structure, const std::vector<double>& parameters,
                                   const Record& record, const IdentifyOptions& given, const AddedTerm& added) {
  if (std::string error; !given.IsValid(&error)) throw std::invalid_argument(error);
  const IdentifyOptions options = ForSelection(given);
  const Protocol protocol = MakeProtocol(record);
  SelectionFit with = FitAndValidate(structure, parameters, record, protocol, options.joint, options.fold_refit);
  return Eliminate(structure, record, protocol, options, &with, added).elimination;
}

Elimination BackwardEliminate(const ModelStructure& structure, const std::vector<double>& parameters,
                              const Record& record, const IdentifyOptions& given) {
  AddedTerm last;
  last.effect = static_cast<int>(structure.effects.size()) - 1;
  return BackwardEliminateAfter(structure, parameters, record, given, last);
}

IdentifySummary Identify(const Record& record, const IdentifyOptions& given, const Record* test_record) {
  if (std::string error; !given.IsValid(&error)) throw std::invalid_argument(error);
  const auto processor_now = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  const double started = processor_now();
  const IdentifyOptions options = ForSelection(given);
  IdentifySummary summary;
  const Protocol protocol = MakeProtocol(record);
  const std::vector<int>& model_rows = protocol.model;
  if (test_record && !record.TestRows().empty()) {
    throw std::invalid_argument("Identify: test rows in the record and a test record");
  }
  if (record.SelectRows().empty()) throw std::invalid_argument("Identify: no select rows");

  // Baseline: the degree `fit` selects, on the model rows.
  std::vector<double> fit_x, fit_y;
  for (int r : model_rows) {
    fit_x.push_back(record.samples[r].x);
    fit_y.push_back(record.y[r]);
  }
  summary.degree_selection = SelectDegree(fit_x, fit_y, {}, options.baseline);
  const PolynomialFit& chosen = summary.degree_selection.Chosen();
  ModelStructure current;
  current.degree = chosen.degree;
  current.scaling = chosen.scaling;
  summary.baseline_structure = current;

  JointFitOptions joint = options.joint;
  SelectionFit fit = FitAndValidate(current, chosen.scaled_coefficients, record, protocol, joint, options.fold_refit);
  summary.baseline_parameters = fit.parameters;
  summary.baseline = ScoreModel(current, summary.baseline_parameters, record, fit, protocol, test_record);
  summary.processor.baseline = processor_now() - started;
  std::vector<ParetoModel> scored_models = {
      {Describe(current), current.ParameterCount(), fit.select_rmse,
       TestRmse(current, fit.parameters, record, test_record), false}};
  std::set<int> eliminated;  // not tried again
  // Schedules backward elimination took out, not proposed again: effects'
  // kinds, the polynomial's, the lag.
  std::set<int> unscheduled;
  bool polynomial_unscheduled = false, lag_removed = false;
  // The entries of effects_added an effect's scheduling replaced, given back
  // if elimination un-schedules it.
  std::map<std::string, AddedEffect> before_scheduling;
  const Record coarse = ThinnedCopy(record, options.initializer_samples);
  const std::vector<int> coarse_train = coarse.ModelRows();
  std::optional<Screen> screen;
  if (options.screen_samples > 0 && static_cast<int>(model_rows.size()) > options.screen_samples) {
    Record windows = ScreeningCopy(record, options.screen_samples);
    Protocol windows_protocol = MakeProtocol(windows);
    screen = Screen{std::move(windows), std::move(windows_protocol)};
    summary.screen_rows = static_cast<int>(screen->protocol.model.size());
  }

  // One step more than max_effects, only when the loop stops there with
  // refusals: each refused move tried once against the final law (nothing is
  // added). A loop that stops because nothing qualifies has already tried
  // every move against the final law in its last step.
  std::set<std::string> refused_moves;
  for (int step = 0; step <= options.max_effects; ++step) {
    const bool retry = step == options.max_effects;
    if (retry && refused_moves.empty()) break;
    const double step_started = processor_now();
    std::vector<CandidateTrial> trials;
    int best = -1;
    SelectionFit best_fit;
    ModelStructure best_structure;
    int best_replaces = -1;
    bool best_polynomial = false, best_lag = false, best_generalization = false;
    std::optional<DegreeChoice> best_refused_degree;
    // The moves: every effect type not in the law; with a scheduling input
    // also the scheduled form of every effect in the law (started at its
    // fit) and of every new effect (started at its plain initial fit).
    const int kinds = model::effects::kEffectCount;
    const int existing = static_cast<int>(current.effects.size());
    const int moves = record.schedule.empty() ? kinds : 2 * kinds + existing;
    // The moves are listed first (which are tried, and why not), then every
    // applicable one is started and refitted on its own thread (each reads
    // only the current law and the record), then the results are taken in
    // the order of the moves, so the outcome does not depend on the threads.
    struct Move {
      CandidateTrial trial;
      int kind = 0, schedules = -1, replaces = -1;
      bool fresh_scheduled = false;
      bool polynomial = false;  // the scheduled baseline (position -1)
      bool lag = false;         // the scheduling input's lag (position -1)
      // Results of the evaluation.
      ModelStructure candidate;
      SelectionFit scored;  // on all model rows; the windows' when screened_out
      bool screened_out = false;
      std::optional<DegreeChoice> refused_degree;  // DescendDegree's
      int position = 0;
      double test_rmse = 0;
    };
    std::vector<Move> listed;
    for (int move = 0; move < moves; ++move) {
      const int schedules = move >= kinds && move < kinds + existing ? move - kinds : -1;
      const bool fresh_scheduled = move >= kinds + existing;
      const int kind = schedules >= 0   ? current.effects[static_cast<std::size_t>(schedules)].kind
                       : fresh_scheduled ? move - kinds - existing
                                         : move;
      const std::string base_type = model::effects::EffectTypeName(kind);
      if (schedules >= 0 ? current.effects[static_cast<std::size_t>(schedules)].scheduled || unscheduled.count(kind) > 0
                         : current.Has(kind) || eliminated.count(kind) > 0) {
        continue;
      }
      if (!options.allowed.empty() &&
          std::find(options.allowed.begin(), options.allowed.end(), base_type) == options.allowed.end()) {
        continue;
      }
      CandidateTrial trial;
      trial.type = schedules >= 0 || fresh_scheduled ? base_type + "@" + record.schedule_input : base_type;
      int replaces = schedules;
      if (schedules >= 0) {
        trial.applicable = record.schedule_max > record.schedule_min;
        if (!trial.applicable) trial.why_not = "the " + record.schedule_input + " does not vary";
      } else if (fresh_scheduled && !(record.schedule_max > record.schedule_min)) {
        trial.applicable = false;
        trial.why_not = "the " + record.schedule_input + " does not vary";
      } else {
        trial.applicable = model::effects::VisitEffect(kind, [&](auto e) {
          return decltype(e)::Applicable(record.traits, &trial.why_not);
        });
        // Not beside its own generalization (fit/generalization.h, GeneralizedBy).
        if (const int general = GeneralizedBy(kind, [&](int k) { return current.Find(k); });
            trial.applicable && general >= 0) {
          trial.applicable = false;
          trial.why_not = "generalized by " + current.effects[static_cast<std::size_t>(general)].type() +
                          ", which is in the law";
        }
        // A generalization (bouc_wen of Dahl's hysteresis) replaces the effect
        // it generalizes, started exactly at that effect's fit.
        replaces = GeneralizationTarget(
            kind, [&](int k) { return current.Find(k); }, "law", &trial.applicable, &trial.why_not);
        RequireAdditiveForPrefilter(kind, HasAdditiveEffect(current), &trial.applicable, &trial.why_not);
        // In place of a scheduled effect it carries that schedule
        // (GeneralizeEffect: each end mapped), so it is named scheduled; its
        // fresh scheduled form is then the same move.
        const bool carries_schedule =
            replaces >= 0 && current.effects[static_cast<std::size_t>(replaces)].scheduled;
        if (carries_schedule && !fresh_scheduled) trial.type = base_type + "@" + record.schedule_input;
        if (trial.applicable && replaces >= 0 && fresh_scheduled) {
          trial.applicable = false;
          trial.why_not = carries_schedule ? "tried as the generalization of the scheduled " +
                                                 current.effects[static_cast<std::size_t>(replaces)].type() +
                                                 ", with its schedule"
                                           : "a generalization is scheduled after it is taken";
        }
      }
      Move m;
      m.trial = std::move(trial);
      m.kind = kind;
      m.schedules = schedules;
      m.replaces = replaces;
      m.fresh_scheduled = fresh_scheduled;
      listed.push_back(std::move(m));
    }
    // The scheduled baseline: the polynomial's coefficients affine in the
    // scheduling input, judged by the same rule as an effect.
    if (!record.schedule.empty() && !current.scheduled && options.schedule_polynomial && !polynomial_unscheduled) {
      Move m;
      m.trial.type = std::string(kScheduledPolynomial) + "@" + record.schedule_input;
      m.polynomial = true;
      if (!(record.schedule_max > record.schedule_min)) {
        m.trial.applicable = false;
        m.trial.why_not = "the " + record.schedule_input + " does not vary";
      }
      listed.push_back(std::move(m));
    }
    // The scheduling input's lag, once the law has a term it acts on.
    if (!record.schedule.empty() && !current.schedule_lag && options.schedule_lag && !lag_removed &&
        HasScheduledTerm(current)) {
      Move m;
      m.trial.type = record.schedule_input + kScheduleLagSuffix;
      m.lag = true;
      listed.push_back(std::move(m));
    }
    if (retry) {
      std::erase_if(listed, [&](const Move& m) { return refused_moves.count(m.trial.type) == 0; });
    }
    std::vector<std::size_t> applicable;
    for (std::size_t i = 0; i < listed.size(); ++i) {
      if (listed[i].trial.applicable) applicable.push_back(i);
    }
    // The current law refitted on the screening windows: what a candidate
    // is screened against.
    SelectionFit screen_reference;
    if (screen && !applicable.empty()) {
      screen_reference =
          FitAndValidate(current, fit.parameters, screen->record, screen->protocol, joint, options.fold_refit);
    }
    sim::ParallelFor(applicable.size(), options.threads, [&](std::size_t task) {
      Move& m = listed[applicable[task]];
      ModelStructure& candidate = m.candidate;
      candidate = current;
      std::vector<double> start_parameters;
      if (m.polynomial) {
        start_parameters = SchedulePolynomial(current, fit.parameters, record.schedule_min, record.schedule_max,
                                              &candidate);
        m.position = -1;
      } else if (m.lag) {
        start_parameters = StartScheduleLag(current, fit.parameters, record, protocol.model, &candidate);
        m.position = -1;
      } else if (m.schedules >= 0) {
        start_parameters = ScheduleEffect(current, fit.parameters, m.schedules, record.schedule_min,
                                          record.schedule_max, record.schedule_input, record.schedule_unit,
                                          &candidate);
        m.position = m.schedules;
      } else if (m.replaces >= 0) {
        start_parameters = GeneralizeEffect(current, fit.parameters, m.replaces,
                                            MakeEffectInstance(m.kind, record.traits), &candidate);
        m.position = m.replaces;
      } else {
        const EffectStart start = InitializeEffect(m.kind, current, fit.parameters, coarse, coarse_train, joint);
        candidate.effects.push_back(start.instance);
        start_parameters = start.parameters;
        m.position = static_cast<int>(current.effects.size());
        if (m.fresh_scheduled) {
          const ModelStructure plain = candidate;
          start_parameters = ScheduleEffect(plain, start_parameters, m.position, record.schedule_min,
                                            record.schedule_max, record.schedule_input, record.schedule_unit,
                                            &candidate);
        }
      }
      // Screened on the windows by the same rule; one that passes there is
      // judged on all model rows from the windows' optimum (at the
      // candidate's degree: a lower one the windows' descent took is padded
      // with zeros, exactly).
      if (screen) {
        std::optional<DegreeChoice> unused;
        DegreeChoice windows = DescendDegree(
            candidate, FitModelRows(candidate, start_parameters, screen->record, screen->protocol, joint),
            screen_reference.bic, screen->record, screen->protocol, options, &unused);
        // Turned away only where the windows speak against it. A candidate
        // nests the current law (its effect at rest is that law), so on
        // enough rows it predicts held-out rows no worse; one that predicts
        // the windows' held-out rows worse than the current law has
        // parameters the windows do not pin down, and is judged in full.
        const bool undetermined = windows.fit.select_rmse > screen_reference.select_rmse;
        if (!Improves(windows.fit, screen_reference, options) && !undetermined) {
          m.screened_out = true;
          candidate = std::move(windows.structure);
          m.scored = std::move(windows.fit);
          return;
        }
        ModelStructure padded;
        start_parameters = WithDegree(windows.structure, windows.fit.parameters, candidate.degree, &padded);
        candidate = std::move(padded);
      }
      DegreeChoice judged = DescendDegree(candidate, FitModelRows(candidate, start_parameters, record, protocol, joint),
                                          fit.bic, record, protocol, options, &m.refused_degree);
      candidate = std::move(judged.structure);
      m.scored = std::move(judged.fit);
      m.test_rmse = TestRmse(candidate, m.scored.parameters, record, test_record);
    });
    for (Move& m : listed) {
      CandidateTrial& trial = m.trial;
      if (!trial.applicable) {
        trials.push_back(trial);
        continue;
      }
      const ModelStructure& candidate = m.candidate;
      const SelectionFit& scored = m.scored;
      const int position = m.position;
      trial.select_rmse = scored.select_rmse;
      trial.delta_bic = fit.bic - scored.bic;
      if (m.polynomial) {
        trial.parameters.assign(scored.parameters.begin(),
                                scored.parameters.begin() + candidate.PolynomialParameterCount());
      } else if (m.lag) {
        trial.parameters = {scored.parameters[static_cast<std::size_t>(candidate.ScheduleLagOffset())]};
      } else {
        const auto first = scored.parameters.begin() + candidate.EffectOffset(position);
        trial.parameters.assign(first, first + static_cast<long>(candidate.effects[position].parameters.size()));
      }
      if (m.screened_out) {  // neither judged in full nor scored for the Pareto list
        trial.screened_out = true;
        trial.delta_bic = screen_reference.bic - scored.bic;  // the windows
        trials.push_back(trial);
        continue;
      }
      const bool improves = Improves(scored, fit, options);
      // A scheduled polynomial has no plausibility rules (fit/plausibility.h
      // holds effects' signs and ranges).
      std::vector<NeededValue> needed_values;
      if (improves && !m.polynomial && !m.lag) {
        const EffectInstance& effect = candidate.effects[position];
        trial.implausible = Implausibility(effect, trial.parameters.data(), record.traits);
        needed_values = ImplausibleValues(effect, trial.parameters.data(), record.traits);
        if (!trial.implausible.empty()) trial.refusal = Refusal::kImplausible;
        if (trial.implausible.empty() && model::effects::EffectTypeName(m.kind) == model::effects::Drift::kType &&
            m.schedules < 0) {
          trial.implausible = DriftIsInputShape(current, fit.parameters, record, model_rows, options.min_delta_bic);
        }
        if (const std::string claim = ClaimBeyondTheInput(m.kind);
            trial.implausible.empty() && !claim.empty() && m.schedules < 0) {
          trial.implausible = CandidateIsInputShape(claim, current, fit.parameters, candidate,
                                                    scored.parameters, record, model_rows, options.min_delta_bic);
        }
        if (!trial.implausible.empty() && trial.refusal == Refusal::kNone) trial.refusal = Refusal::kInputShape;
      }
      if (improves && trial.implausible.empty()) {
        const int own = m.polynomial || m.lag ? -1 : position;
        if (std::string why = LawImplausibility(candidate, scored.parameters, own, record.traits, &needed_values);
            !why.empty()) {
          trial.implausible = why + " (an effect already in the law, at this candidate's fit)";
          trial.refusal = Refusal::kImplausible;
        }
      }
      trial.qualifies = !retry && improves && trial.implausible.empty() && WithinBudget(candidate, options);
      if (!trial.implausible.empty()) {
        summary.refused.push_back({step + 1, trial.type, trial.refusal, trial.implausible, std::move(needed_values),
                                   scored.select_rmse, trial.delta_bic});
        refused_moves.insert(trial.type);
      }
      if (retry) continue;
      scored_models.push_back({Describe(candidate), candidate.ParameterCount(), scored.select_rmse, m.test_rmse, false});
      if (trial.qualifies && (best < 0 || scored.select_rmse < best_fit.select_rmse)) {
        best = static_cast<int>(trials.size());
        best_fit = scored;
        best_structure = candidate;
        best_replaces = m.replaces;
        best_generalization = m.replaces >= 0 && m.schedules < 0;
        best_polynomial = m.polynomial;
        best_lag = m.lag;
        best_refused_degree = m.refused_degree;
      }
      trials.push_back(trial);
    }
    summary.processor.candidates += processor_now() - step_started;
    // The step that tried the refused moves against the final law: this one
    // when nothing is added (or it is the re-try).
    if (best < 0) summary.final_law_step = step + 1;
    if (retry) break;
    if (best >= 0) trials[best].added = true;
    summary.steps.push_back(trials);
    if (best < 0) break;
    AddedEffect added;
    added.type = trials[best].type;
    added.select_rmse_after = best_fit.select_rmse;
    added.delta_bic = trials[best].delta_bic;
    // select_rmse_after of the addition, where it is kept.
    const auto record_after = [&](double select_rmse) {
      if (best_polynomial) {
        summary.polynomial_select_rmse_after = select_rmse;
      } else if (best_lag) {
        summary.schedule_lag_select_rmse_after = select_rmse;
      } else {
        summary.effects_added[best_replaces >= 0 ? static_cast<std::size_t>(best_replaces)
                                                 : summary.effects_added.size() - 1]
            .select_rmse_after = select_rmse;
      }
    };
    if (best_polynomial) {
      summary.polynomial_scheduled_at_step = step + 1;
      summary.polynomial_delta_bic = added.delta_bic;
      summary.polynomial_select_rmse_after = added.select_rmse_after;
    } else if (best_lag) {
      summary.schedule_lag_at_step = step + 1;
      summary.schedule_lag_delta_bic = added.delta_bic;
      summary.schedule_lag_select_rmse_after = added.select_rmse_after;
    } else if (best_generalization) {
      // effects_added follows the law's effects: the generalization takes the
      // place of what it generalizes (with its schedule, "bouc_wen@voltage").
      added.type = added.type.substr(0, added.type.find('@'));
      added.generalizes = summary.effects_added[best_replaces].type;
      summary.effects_added[best_replaces] = added;
    } else if (const std::size_t at = added.type.find('@'); at != std::string::npos && best_replaces >= 0) {
      // Scheduling an effect keeps its place (and what it generalized).
      added.type = added.type.substr(0, at);
      added.generalizes = summary.effects_added[best_replaces].generalizes;
      before_scheduling[added.type] = summary.effects_added[best_replaces];
      summary.effects_added[best_replaces] = added;
    } else if (at != std::string::npos) {
      added.type = added.type.substr(0, at);  // a new effect, taken in its scheduled form
      summary.effects_added.push_back(added);
    } else {
      summary.effects_added.push_back(added);
    }
    if (best_structure.degree != current.degree) {  // judged at a lower degree (DescendDegree)
      summary.degree_changes.push_back({added.type, current.degree, best_structure.degree});
    }
    current = best_structure;
    fit = best_fit;
    // An effect can take over what a higher (or need a lower) degree did.
    const double reselection_started = processor_now();
    const DegreeChoice choice = ReselectDegree(current, fit, record, protocol, options, best_refused_degree);
    summary.processor.reselection += processor_now() - reselection_started;
    if (choice.structure.degree != current.degree) {
      summary.degree_changes.push_back({added.type, current.degree, choice.structure.degree});
      current = choice.structure;
      fit = choice.fit;
      record_after(fit.select_rmse);
    }
    scored_models.push_back({Describe(current), current.ParameterCount(), fit.select_rmse,
                             TestRmse(current, fit.parameters, record, test_record), false});
    // A later term can make an earlier one redundant, an effect or a schedule.
    // What the step added stays: a new effect is last, a generalization or
    // a schedule sits where the effect it replaces was; after a polynomial
    // schedule or the lag every effect is tried.
    AddedTerm kept;
    kept.polynomial_schedule = best_polynomial;
    kept.lag = best_lag;
    if (!best_polynomial && !best_lag) {
      kept.effect = best_replaces >= 0 ? best_replaces : static_cast<int>(current.effects.size()) - 1;
      kept.effect_schedule = trials[best].type.find('@') != std::string::npos;
    }
    const double elimination_started = processor_now();
    const EliminationSteps elimination =
        Eliminate(current, record, protocol, options, &fit, kept, screen ? &*screen : nullptr);
    summary.processor.elimination += processor_now() - elimination_started;
    for (std::size_t r = 0; r < elimination.terms.size(); ++r) {
      Removal removal = elimination.elimination.removals[r];
      removal.after = trials[best].type;  // the move, "coulomb_friction@voltage" for a scheduled one
      const RemovedTerm& term = elimination.terms[r];
      const auto entry = [&](const std::string& type) {
        return std::find_if(summary.effects_added.begin(), summary.effects_added.end(),
                            [&](const AddedEffect& e) { return e.type == type; });
      };
      const std::string type = model::effects::EffectTypeName(term.kind);
      switch (term.what) {
        case RemovedTerm::kEffect:
          eliminated.insert(term.kind);
          summary.effects_added.erase(entry(type));
          break;
        case RemovedTerm::kEffectSchedule:
          // The effect stays, constant in the input: its entry before it was
          // scheduled, or (taken scheduled) the entry of that addition.
          unscheduled.insert(term.kind);
          if (const auto was = before_scheduling.find(type); was != before_scheduling.end()) {
            *entry(type) = was->second;
            before_scheduling.erase(was);
          }
          break;
        case RemovedTerm::kPolynomialSchedule:
          polynomial_unscheduled = true;
          summary.polynomial_scheduled_at_step = 0;
          summary.polynomial_delta_bic = summary.polynomial_select_rmse_after = 0;
          break;
        case RemovedTerm::kScheduleLag:
          lag_removed = true;
          summary.schedule_lag_at_step = 0;
          summary.schedule_lag_delta_bic = summary.schedule_lag_select_rmse_after = 0;
          break;
      }
      summary.removals.push_back(removal);
    }
    if (!elimination.terms.empty()) {
      current = elimination.elimination.structure;
      if (best_polynomial) {
        summary.polynomial_select_rmse_after = fit.select_rmse;
      } else if (best_lag) {
        summary.schedule_lag_select_rmse_after = fit.select_rmse;
      } else if (const auto e = std::find_if(summary.effects_added.begin(), summary.effects_added.end(),
                                             [&](const AddedEffect& a) { return a.type == added.type; });
                 e != summary.effects_added.end()) {
        e->select_rmse_after = fit.select_rmse;
      }
      scored_models.push_back({Describe(current), current.ParameterCount(), fit.select_rmse,
                               TestRmse(current, fit.parameters, record, test_record), false});
    }
  }

  // The Pareto list: ascending parameters, each with a lower select RMSE than
  // every model with fewer or as many parameters.
  std::stable_sort(scored_models.begin(), scored_models.end(), [](const ParetoModel& a, const ParetoModel& b) {
    return a.parameters != b.parameters ? a.parameters < b.parameters : a.select_rmse < b.select_rmse;
  });
  for (const ParetoModel& m : scored_models) {
    if (!std::isfinite(m.select_rmse)) continue;
    if (!summary.pareto.empty() && m.select_rmse >= summary.pareto.back().select_rmse) continue;
    if (!summary.pareto.empty() && m.parameters == summary.pareto.back().parameters) continue;
    summary.pareto.push_back(m);
  }
  for (ParetoModel& m : summary.pareto) m.final = m.description == Describe(current);

  // Final law on the fit and select rows.
  summary.final_structure = current;
  const JointFitSummary final_fit = FitJointly(current, record, model_rows, fit.parameters, given.joint);
  summary.final_parameters = final_fit.parameters;
  summary.final = ScoreModel(current, summary.final_parameters, record, fit, protocol, test_record);
  UncertaintyOptions uncertainty = options.uncertainty;
  uncertainty.degree_at_maximum =
      current.degree == options.baseline.max_degree && options.baseline.max_degree > options.baseline.min_degree;
  summary.uncertainty = EstimateUncertainty(current, summary.final_parameters, record, model_rows, uncertainty);
  for (std::size_t e = 0; e < current.effects.size(); ++e) {
    AddedEffect& added = summary.effects_added[e];
    const EffectInstance& instance = current.effects[e];
    const int offset = current.EffectOffset(static_cast<int>(e));
    for (std::size_t j = 0; j < instance.parameters.size(); ++j) {
      added.names.push_back(instance.parameters[j].name);
      added.units.push_back(instance.parameters[j].unit);
      added.values.push_back(summary.final_parameters[offset + j]);
      added.intervals.push_back(summary.uncertainty.parameters[offset + j].interval);
    }
    added.settings = instance.settings;
    if (instance.scheduled) {
      added.schedule = ScheduleOf(instance.schedule_low, instance.schedule_high, instance.EffectParameterCount(),
                                  offset, summary.uncertainty, record);
    }
  }
  if (current.scheduled) {
    summary.polynomial_schedule =
        ScheduleOf(current.schedule_low, current.schedule_high, current.degree + 1, 0, summary.uncertainty, record);
  }

  summary.baseline_residual = Residual(summary.baseline_structure, summary.baseline_parameters, record);
  summary.final_residual = Residual(current, summary.final_parameters, record);
  summary.residual_before = DiagnoseResidual(record, summary.baseline_residual, summary.baseline_structure,
                                             summary.baseline_parameters, options.whiteness);
  summary.residual_after = DiagnoseResidual(record, summary.final_residual, summary.baseline_structure,
                                            summary.baseline_parameters, options.whiteness);
  const auto& w = summary.residual_after.whiteness;
  // A refusal counts only if it still matters against the final law: its
  // move was refused again at final_law_step (fit/identify.h, step 2).
  std::set<std::string> still_refused;
  for (const RefusedCandidate& r : summary.refused) {
    if (r.step == summary.final_law_step) still_refused.insert(r.type);
  }
  std::string implausible_text, input_shape_text;
  for (RefusedCandidate& r : summary.refused) {
    r.still_better = still_refused.count(r.type) > 0;
    if (r.step != summary.final_law_step) continue;
    std::string& text = r.refusal == Refusal::kImplausible ? implausible_text : input_shape_text;
    text += (text.empty() ? "" : "; ") + r.type + " (step " + std::to_string(r.step) +
            (r.step > static_cast<int>(summary.steps.size()) ? ", re-tried against the final law" : "") +
            ") would have lowered the select RMSE to " + Format("%.4g", r.select_rmse) +
            (r.refusal == Refusal::kImplausible ? " but needed " : ", but ") + r.needed;
  }
  const bool refused_text = !implausible_text.empty() || !input_shape_text.empty();
  if (!w.white || refused_text) {
    summary.structure_left_unexplained = true;
    const auto& where = summary.residual_after.where;
    std::string text = w.white ? std::string("structure left unexplained: the residual is white (Ljung-Box p = ") +
                                     Format("%.3g", w.p_value) + ")"
                               : Format("structure left unexplained: the residual is not white (Ljung-Box Q = %.4g "
                                        "over %.0f lags, p = %.3g < %.3g)",
                                        w.q, w.lags, w.p_value, w.level);
    if (std::isfinite(where.dominant_frequency_hz)) {
      text += Format("; dominant frequency %.4g Hz (%.0f %% of the residual power)",
                     where.dominant_frequency_hz, 100 * where.frequency_power_fraction);
    }
    text += Format("; largest residual RMS for input in [%.4g, %.4g] (SI), %.2f x the overall RMS",
                   where.input_low, where.input_high, where.range_rms_ratio);
    if (!implausible_text.empty()) text += "; refused as implausible: " + implausible_text;
    if (!input_shape_text.empty()) text += "; refused as an input shape: " + input_shape_text;
    summary.unexplained_text = text;
  }
  summary.warnings = summary.degree_selection.warnings;
  if (uncertainty.degree_at_maximum) {
    summary.warnings.push_back("the polynomial degree is the largest tried (" + std::to_string(current.degree) +
                               "): the law may want more, or the polynomial is absorbing an effect");
  }
  if (!final_fit.usable) summary.warnings.push_back("final joint fit not usable: " + final_fit.report);
  // Every move was judged with the whole law plausible; a later degree
  // reselection or elimination refit can still move a value past its rule.
  if (const std::string why = LawImplausibility(current, summary.final_parameters, -1, record.traits); !why.empty()) {
    summary.warnings.push_back("the final law breaks its component's rules after its last refit: " + why);
  }
  summary.processor.total = processor_now() - started;
  return summary;
}

}  // namespace qcar::fit
