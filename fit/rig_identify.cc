#include "fit/rig_identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <ceres/ceres.h>

#include "fit/bounded_solver.h"
#include "fit/effect_model.h"
#include "fit/generalization.h"
#include "fit/identify.h"
#include "model/effects/registry.h"
#include "model/error.h"
#include "sim/sampled_input.h"
#include "sim/sampled_quarter_car.h"
#include "sim/simulator.h"

namespace qcar::fit {

const char* ToString(RigComponent component) {
  switch (component) {
    case RigComponent::kSpring: return "spring";
    case RigComponent::kDamper: return "damper";
    case RigComponent::kTire: return "tire";
  }
  return "spring";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr RigComponent kComponents[] = {RigComponent::kSpring, RigComponent::kDamper, RigComponent::kTire};

model::ComponentLaws& Laws(model::Vehicle& v, RigComponent c) {
  return c == RigComponent::kSpring ? v.spring : (c == RigComponent::kDamper ? v.damper : v.tire);
}
const model::ComponentLaws& Laws(const model::Vehicle& v, RigComponent c) {
  return c == RigComponent::kSpring ? v.spring : (c == RigComponent::kDamper ? v.damper : v.tire);
}

// Effects driven by the suspension's relative velocity alone: on the spring
// or on the damper they are the same force in the equations of motion.
bool SuspensionVelocityEffect(const std::string& type) {
  return type == "coulomb_friction" || type == "hysteresis" || type == "bouc_wen";
}

// The simulator's run of `model` over the first `rows` rows of the record
// (stage inputs tabulated for them): the signals at every sample, or false
// with the reason.
bool RunRows(const RigModel& model, const RigRecord& record, const sim::SampledRoadInputs& road, int rows,
             int substeps, model::Extrapolation extrapolation, std::vector<std::vector<double>>* signals,
             std::string* message) {
  sim::QuarterCarSetup setup;
  try {
    setup = sim::BuildQuarterCar(model.Build(), sim::ModelKind::kNonlinear, extrapolation);
  } catch (const std::exception& e) {
    *message = e.what();
    return false;
  }
  signals->assign(record.signals.size(), std::vector<double>(static_cast<std::size_t>(rows)));
  const bool ok = sim::RunQuarterCarSampled(
      setup, road.stages.data(), road.samples.data(), static_cast<std::size_t>(rows), substeps, record.sample_period,
      1.0, [&](std::size_t k, const auto& y, const auto& dydt, const sim::QuarterCarForces& f) {
        for (std::size_t j = 0; j < record.signals.size(); ++j) {
          double v = 0;
          switch (record.signals[j].kind) {
            case RigSignalKind::kBodyAcceleration: v = dydt[sim::kSprungVelocity]; break;
            case RigSignalKind::kWheelAcceleration: v = dydt[sim::kUnsprungVelocity]; break;
            case RigSignalKind::kBodyDisplacement: v = y[sim::kSprungPosition]; break;
            case RigSignalKind::kWheelDisplacement: v = y[sim::kUnsprungPosition]; break;
            case RigSignalKind::kSuspensionTravel: v = y[sim::kSprungPosition] - y[sim::kUnsprungPosition]; break;
            case RigSignalKind::kSuspensionCompression: v = y[sim::kUnsprungPosition] - y[sim::kSprungPosition]; break;
            case RigSignalKind::kTireForce: v = f.tire_force; break;
          }
          (*signals)[j][k] = v;
        }
      });
  if (!ok) *message = "the simulation diverged (a displacement beyond 1 m or not finite)";
  return ok;
}

// The post motion of the first `rows` rows, height and slope (the tire's
// rate), as the simulator takes it.
sim::SampledRoadInputs StageInputs(const RigRecord& record, int rows, int substeps) {
  return sim::TabulateRoadInputs(record.road, 0, static_cast<std::size_t>(rows), substeps, sim::InputHold::kCubic,
                                  record.sample_period);
}

// The zero of a measured displacement is the mean of its rest samples,
// which carries their noise (sigma / sqrt(N)): each simulated displacement
// is shifted by the constant that best matches it over `rows`, a nuisance
// parameter of every model alike. Accelerations and the tire force have an
// absolute zero and are left alone.
void RemoveOffsets(std::vector<std::vector<double>>& sim, const RigRecord& record,
                   const std::vector<SampleRange>& rows) {
  for (std::size_t j = 0; j < record.signals.size(); ++j) {
    if (!IsDisplacement(record.signals[j].kind)) continue;
    double sum = 0;
    int n = 0;
    for (const SampleRange& r : rows) {
      for (int k = r.begin; k < r.end; ++k) {
        sum += sim[j][static_cast<std::size_t>(k)] - record.signals[j].values[static_cast<std::size_t>(k)];
        ++n;
      }
    }
    if (n == 0) continue;
    const double offset = sum / n;
    for (double& v : sim[j]) v -= offset;
  }
}

// The states along the model's run over the whole record, for the
// effects' traits (Traits below).
struct Motion {
  sim::QuarterCarSetup setup;
  std::vector<double> x_s, v_s, x_u, v_u, road;
};
Motion RunMotion(const RigModel& model, const RigRecord& record, const sim::SampledRoadInputs& road,
                 int substeps, model::Extrapolation extrapolation) {
  Motion m;
  m.setup = sim::BuildQuarterCar(model.Build(), sim::ModelKind::kNonlinear, extrapolation);
  const auto n = static_cast<std::size_t>(record.size());
  for (auto* v : {&m.x_s, &m.v_s, &m.x_u, &m.v_u}) v->resize(n);
  m.road = record.road;
  const bool ok = sim::RunQuarterCarSampled(
      m.setup, road.stages.data(), road.samples.data(), n, substeps, record.sample_period, 1.0,
      [&](std::size_t k, const auto& y, const auto&, const sim::QuarterCarForces&) {
        m.x_s[k] = y[sim::kSprungPosition];
        m.v_s[k] = y[sim::kSprungVelocity];
        m.x_u[k] = y[sim::kUnsprungPosition];
        m.v_u[k] = y[sim::kUnsprungVelocity];
      });
  if (!ok) throw model::InputError(record.path, 0, "--vehicle", "the simulation diverged on this record");
  return m;
}

}  // namespace

model::Vehicle RigModel::Build() const {
  model::Vehicle v = vehicle;
  v.sprung_mass *= mass_factor[0];
  v.unsprung_mass *= mass_factor[1];
  for (RigComponent c : kComponents) {
    const double factor = law_factor[static_cast<std::size_t>(c)];
    if (factor != 1.0) Laws(v, c).law = Laws(v, c).law.Scaled(factor, 1.0);
  }
  for (const RigEffect& e : effects) Laws(v, e.component).effects.push_back(e.term);
  return v;
}

RigSimulation SimulateRig(const RigModel& model, const RigRecord& record, int rows, int substeps,
                          model::Extrapolation extrapolation) {
  RigSimulation out;
  const int n = rows > 0 ? std::min(rows, record.size()) : record.size();
  out.ok = RunRows(model, record, StageInputs(record, n, substeps), n, substeps, extrapolation, &out.signals,
                   &out.message);
  return out;
}

double NoiseLevel(const std::vector<double>& v) {
  if (v.size() < 8) return 0;
  std::vector<double> d(v.size() - 3);
  for (std::size_t k = 0; k + 3 < v.size(); ++k) d[k] = std::abs(v[k + 3] - 3 * v[k + 2] + 3 * v[k + 1] - v[k]);
  const auto mid = d.begin() + static_cast<long>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return 1.4826 * *mid / std::sqrt(20.0);
}

bool RigIdentifyOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(test_fraction >= 0 && test_fraction < 0.9)) return fail("test fraction must be in [0, 0.9)");
  if (holdout_blocks < 2) return fail("holdout blocks must be >= 2");
  if (!(rule.min_delta_bic >= 0)) return fail("min delta BIC must be >= 0");
  if (!(rule.min_improvement >= 0 && rule.min_improvement < 1)) return fail("min improvement must be in [0, 1)");
  if (!(max_misfit >= 1)) return fail("max misfit must be >= 1");
  if (substeps < 0 || substeps > 1000) return fail("substeps must be in [0, 1000]");
  if (max_iterations < 1 || candidate_iterations < 1) return fail("iterations must be >= 1");
  if (max_changes < 0) return fail("max changes must be >= 0");
  if (!all_effects) {
    for (const std::string& e : effects) {
      if (!model::effects::FindEffectType(e)) return fail("unknown effect type '" + e + "'");
    }
  }
  return whiteness.IsValid(error);
}

namespace {

// Which numbers of a RigModel are free, and their scales: theta_i times
// scale_i is the value (factors, effect parameters SI).
struct FreeParameter {
  enum Kind { kLawFactor, kMassFactor, kEffect } kind;
  int index = 0;   // component, mass, or effect position
  int element = 0; // parameter of the effect
  double scale = 1, lower = -HUGE_VAL, upper = HUGE_VAL;  // value space
};

struct Structure {
  RigModel model;  // the values at the start
  std::vector<std::vector<model::effects::ParameterSpec>> specs;  // per effect of model
  std::vector<FreeParameter> free;

  void Free(const RigIdentifyOptions& o) {
    free.clear();
    if (o.law_factors) {
      for (int c = 0; c < 3; ++c) free.push_back({FreeParameter::kLawFactor, c, 0, 1.0, 0.5, 2.0});
    }
    if (o.fit_masses) {
      for (int m = 0; m < 2; ++m) free.push_back({FreeParameter::kMassFactor, m, 0, 1.0, 0.5, 2.0});
    }
    for (std::size_t e = 0; e < model.effects.size(); ++e) {
      for (std::size_t j = 0; j < specs[e].size(); ++j) {
        const auto& p = specs[e][j];
        double scale = std::max(std::abs(p.initial), 0.1 * (p.upper - p.lower));
        if (!(scale > 0) || !std::isfinite(scale)) scale = 1;
        free.push_back({FreeParameter::kEffect, static_cast<int>(e), static_cast<int>(j), scale, p.lower, p.upper});
      }
    }
  }
  double& Value(RigModel& m, const FreeParameter& f) const {
    switch (f.kind) {
      case FreeParameter::kLawFactor: return m.law_factor[static_cast<std::size_t>(f.index)];
      case FreeParameter::kMassFactor: return m.mass_factor[static_cast<std::size_t>(f.index)];
      default: return m.effects[static_cast<std::size_t>(f.index)].term.parameters[static_cast<std::size_t>(f.element)];
    }
  }
  std::vector<double> Theta() const {
    std::vector<double> theta;
    RigModel m = model;
    for (const FreeParameter& f : free) theta.push_back(Value(m, f) / f.scale);
    return theta;
  }
  RigModel At(const double* theta) const {
    RigModel m = model;
    for (std::size_t i = 0; i < free.size(); ++i) Value(m, free[i]) = theta[i] * free[i].scale;
    return m;
  }
};

struct Fitted {
  bool ok = false;
  std::string message;
  Structure structure;  // structure.model holds the fitted values
  RigScore score;
  std::vector<std::vector<double>> signals;  // whole record
};

class RigLoop {
 public:
  RigLoop(const RigRecord& record, const RigIdentifyOptions& options, int substeps, std::vector<double> noise,
          HoldoutSplit split, int train_end)
      : record_(record), options_(options), substeps_(substeps), noise_(std::move(noise)), split_(std::move(split)),
        train_end_(train_end) {
    screen_end_ = options.screen_samples > 0 ? std::min(train_end, options.screen_samples) : train_end;
    for (const SampleRange& r : split_.training) {
      const SampleRange cut{r.begin, std::min(r.end, screen_end_)};
      if (cut.size() > 0) screen_.push_back(cut);
    }
    SetSubsteps(substeps);
  }
  void SetSubsteps(int substeps) {
    substeps_ = substeps;
    full_inputs_ = StageInputs(record_, record_.size(), substeps);
    screen_inputs_ = StageInputs(record_, screen_end_, substeps);
  }
  int substeps() const { return substeps_; }

  // Step doubling: whether `m` run with twice the substeps moves some
  // signal by more than a tenth of its noise (RMS over the record). An
  // effect with fast dynamics (a friction's switch, a short lag) can need
  // steps far shorter than the wheel hop does.
  bool NeedsFinerSteps(const RigModel& m) const {
    if (substeps_ >= 64) return false;
    const RigSimulation coarse = Simulate(m, 0);
    std::vector<std::vector<double>> fine;
    std::string message;
    if (!coarse.ok || !RunRows(m, record_, StageInputs(record_, record_.size(), 2 * substeps_), record_.size(),
                               2 * substeps_, options_.extrapolation, &fine, &message)) {
      return false;
    }
    for (std::size_t j = 0; j < fine.size(); ++j) {
      double sse = 0;
      for (std::size_t k = 0; k < fine[j].size(); ++k) sse += (fine[j][k] - coarse.signals[j][k]) * (fine[j][k] - coarse.signals[j][k]);
      if (std::sqrt(sse / static_cast<double>(fine[j].size())) > 0.1 * noise_[j]) return true;
    }
    return false;
  }
  int simulations() const { return simulations_; }
  const sim::SampledRoadInputs& full_inputs() const { return full_inputs_; }

  // rows: 0 (the whole record), screen_end_ or train_end_ (whose stage
  // inputs are those of the whole record: the same spline, cut).
  RigSimulation Simulate(const RigModel& m, int rows) const {
    ++simulations_;
    RigSimulation out;
    const int n = rows > 0 ? rows : record_.size();
    out.ok = RunRows(m, record_, n == screen_end_ && n < record_.size() ? screen_inputs_ : full_inputs_, n, substeps_,
                     options_.extrapolation, &out.signals, &out.message);
    return out;
  }

  RigScore Score(const std::vector<std::vector<double>>& sim, int parameters) const {
    RigScore s;
    const std::size_t signals = record_.signals.size();
    double weighted = 0, holdout_weighted = 0;
    int n = 0, holdout_n = 0;
    for (std::size_t j = 0; j < signals; ++j) {
      const std::vector<double>& y = record_.signals[j].values;
      double sse = 0, hsse = 0;
      int count = 0, hcount = 0;
      for (const SampleRange& r : split_.training) {
        for (int k = r.begin; k < r.end; ++k) {
          const double e = sim[j][static_cast<std::size_t>(k)] - y[static_cast<std::size_t>(k)];
          sse += e * e;
          ++count;
        }
      }
      for (const SampleRange& r : split_.select) {
        for (int k = r.begin; k < r.end; ++k) {
          const double e = sim[j][static_cast<std::size_t>(k)] - y[static_cast<std::size_t>(k)];
          hsse += e * e;
          ++hcount;
        }
      }
      s.training_rmse.push_back(std::sqrt(sse / std::max(1, count)));
      s.holdout_rmse.push_back(hcount > 0 ? std::sqrt(hsse / hcount) : kNaN);
      const double w = 1 / (noise_[j] * noise_[j]);
      weighted += sse * w;
      holdout_weighted += hsse * w;
      n += count;
      holdout_n += hcount;
    }
    s.n = n;
    s.parameters = parameters;
    s.training_bic = Bic(weighted, n, parameters);
    s.holdout_misfit = holdout_n > 0 ? holdout_weighted / holdout_n : kNaN;
    return s;
  }

  // Fits the free parameters on the screening rows (screen) or all training
  // rows, then scores the result on the whole record.
  Fitted Fit(const Structure& structure, bool screen, int iterations) const {
    Fitted out;
    out.structure = structure;
    const std::vector<SampleRange>& pieces = screen ? screen_ : split_.training;
    const int rows = screen ? screen_end_ : train_end_;
    std::vector<double> theta = structure.Theta();
    if (!theta.empty()) {
      int residuals = 0;
      for (const SampleRange& r : pieces) residuals += r.size();
      residuals *= static_cast<int>(record_.signals.size());
      struct Cost {
        const RigLoop* loop;
        const Structure* structure;
        const std::vector<SampleRange>* pieces;
        int rows;
        bool operator()(double const* const* p, double* r) const {
          RigSimulation s = loop->Simulate(structure->At(p[0]), rows);
          if (!s.ok) return false;
          RemoveOffsets(s.signals, loop->record_, *pieces);
          int i = 0;
          for (std::size_t j = 0; j < s.signals.size(); ++j) {
            const double w = 1 / loop->noise_[j];
            const std::vector<double>& y = loop->record_.signals[j].values;
            for (const SampleRange& range : *pieces) {
              for (int k = range.begin; k < range.end; ++k) {
                r[i++] = (s.signals[j][static_cast<std::size_t>(k)] - y[static_cast<std::size_t>(k)]) * w;
              }
            }
          }
          return true;
        }
      };
      // Screening takes forward differences (half the simulations); the
      // fits that are kept take central ones (a converged optimum).
      ceres::DynamicCostFunction* cost;
      if (screen) {
        cost = new ceres::DynamicNumericDiffCostFunction<Cost, ceres::FORWARD>(new Cost{this, &structure, &pieces, rows});
      } else {
        cost = new ceres::DynamicNumericDiffCostFunction<Cost, ceres::CENTRAL>(new Cost{this, &structure, &pieces, rows});
      }
      cost->AddParameterBlock(static_cast<int>(theta.size()));
      cost->SetNumResiduals(residuals);
      {
        // The start must simulate: a candidate that cannot is a failed one.
        const RigSimulation start = Simulate(structure.At(theta.data()), rows);
        if (!start.ok) {
          delete cost;
          out.message = start.message;
          return out;
        }
      }
      ceres::Problem problem;
      problem.AddResidualBlock(cost, nullptr, theta.data());
      for (std::size_t i = 0; i < theta.size(); ++i) {
        const FreeParameter& f = structure.free[i];
        if (std::isfinite(f.lower)) problem.SetParameterLowerBound(theta.data(), static_cast<int>(i), f.lower / f.scale);
        if (std::isfinite(f.upper)) problem.SetParameterUpperBound(theta.data(), static_cast<int>(i), f.upper / f.scale);
      }
      ceres::Solver::Options o = internal::BoundedSolverOptions();
      o.linear_solver_type = ceres::DENSE_QR;
      o.max_num_iterations = iterations;
      o.function_tolerance = 1e-8;
      o.parameter_tolerance = 1e-8;
      const ceres::Solver::Summary summary = internal::SolveBounded(o, &problem, theta.data()).last;
      if (!summary.IsSolutionUsable()) {
        out.message = summary.BriefReport();
        return out;
      }
      out.structure.model = structure.At(theta.data());
    }
    RigSimulation whole = Simulate(out.structure.model, 0);
    if (!whole.ok) {
      out.message = whole.message;
      return out;
    }
    RemoveOffsets(whole.signals, record_, split_.training);
    out.signals = whole.signals;
    out.score = Score(whole.signals, static_cast<int>(theta.size()));
    out.ok = true;
    return out;
  }

  const RigRecord& record_;
  const RigIdentifyOptions& options_;
  int substeps_;
  std::vector<double> noise_;
  HoldoutSplit split_;
  int train_end_;
  int screen_end_ = 0;
  std::vector<SampleRange> screen_;
  sim::SampledRoadInputs full_inputs_, screen_inputs_;
  mutable int simulations_ = 0;
};

// What the effects' headers need to know of a component's motion on this
// record (fit/effect_model.h, MakeEffectInstance), in its law file's
// coordinates: input x = s q / b, force F_rig = s F / a (model/law_effects.h).
model::effects::RecordTraits Traits(const model::ComponentLaws& laws, RigComponent c, const Motion& ts, double dt) {
  const sim::QuarterCarSetup& setup = ts.setup;
  using model::effects::RecordTraits;
  RecordTraits r;
  const double s = laws.rig_sense == model::Sense::kExtension ? -1.0 : 1.0;
  const double a = laws.scale.force, b = laws.scale.input;
  const std::size_t n = ts.x_s.size();
  std::vector<double> x(n), motion(n), displacement(n), force(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double rel = ts.x_u[k] - ts.x_s[k];  // suspension compression from static
    const double rate = ts.v_u[k] - ts.v_s[k];
    double q = 0, q_rate = 0;
    switch (c) {
      case RigComponent::kSpring:
        q = setup.equilibrium.spring_compression + rel;
        q_rate = rate;
        displacement[k] = s * q / b;
        break;
      case RigComponent::kDamper:
        q = rate;
        displacement[k] = s * rel / b;
        break;
      case RigComponent::kTire: {
        q = setup.equilibrium.tire_compression + ts.road[k] - ts.x_u[k];
        const std::size_t k0 = k > 0 ? k - 1 : k, k1 = k + 1 < n ? k + 1 : k;
        q_rate = k1 > k0 ? (ts.road[k1] - ts.road[k0]) / (static_cast<double>(k1 - k0) * dt) - ts.v_u[k] : 0;
        displacement[k] = s * q / b;
        break;
      }
    }
    x[k] = s * q / b;
    motion[k] = c == RigComponent::kDamper ? x[k] : s * q_rate / b;
    force[k] = s * laws.law(q) / a;
  }
  const auto [x_lo, x_hi] = std::minmax_element(x.begin(), x.end());
  const auto [f_lo, f_hi] = std::minmax_element(force.begin(), force.end());
  const auto [d_lo, d_hi] = std::minmax_element(displacement.begin(), displacement.end());
  r.component = c == RigComponent::kSpring ? model::ComponentKind::kSpring
                                           : (c == RigComponent::kDamper ? model::ComponentKind::kDamper
                                                                         : model::ComponentKind::kTire);
  r.input = c == RigComponent::kDamper ? model::Dimension::kVelocity : model::Dimension::kLength;
  r.has_time = r.has_motion = r.has_displacement = true;
  r.x_min = *x_lo;
  r.x_max = *x_hi;
  r.y_min = *f_lo;
  r.y_max = *f_hi;
  for (double m : motion) r.motion_scale = std::max(r.motion_scale, std::abs(m));
  if (c == RigComponent::kDamper) {
    for (std::size_t k = 1; k < n; ++k) r.rate_scale = std::max(r.rate_scale, std::abs(x[k] - x[k - 1]) / dt);
  } else {
    r.rate_scale = r.motion_scale;
  }
  r.displacement_scale = 0.5 * (*d_hi - *d_lo);
  r.t_min = 0;
  r.t_max = n > 0 ? static_cast<double>(n - 1) * dt : 0;
  r.dt_median = dt;
  return r;
}

model::EffectTerm TermOf(const EffectInstance& instance) {
  model::EffectTerm t;
  t.type = instance.type();
  for (const auto& p : instance.parameters) {
    t.parameter_names.push_back(p.name);
    t.parameters.push_back(p.initial);
    t.parameter_units.push_back(p.unit);
  }
  for (const auto& s : instance.settings) {
    t.setting_names.push_back(s.name);
    t.settings.push_back(s.value);
    t.setting_units.push_back(s.unit);
  }
  return t;
}

int FindEffect(const RigModel& m, RigComponent c, int kind) {
  const std::string type = model::effects::EffectTypeName(kind);
  for (std::size_t i = 0; i < m.effects.size(); ++i) {
    if (m.effects[i].component == c && m.effects[i].term.type == type) return static_cast<int>(i);
  }
  return -1;
}

// A candidate change: the structure it fits.
struct Change {
  RigCandidate candidate;
  Structure structure;
};

std::vector<Change> Candidates(const Fitted& current, const model::Vehicle& vehicle, const Motion& motion,
                               const RigRecord& record,
                               const RigIdentifyOptions& options) {
  std::vector<Change> out;
  for (RigComponent c : kComponents) {
    const model::effects::RecordTraits traits = Traits(Laws(vehicle, c), c, motion, record.sample_period);
    for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
      const std::string type = model::effects::EffectTypeName(kind);
      if (!options.all_effects &&
          std::find(options.effects.begin(), options.effects.end(), type) == options.effects.end()) {
        continue;
      }
      Change change;
      RigCandidate& cand = change.candidate;
      cand.component = c;
      cand.effect = type;
      cand.label = std::string(ToString(c)) + " " + type;
      const auto not_applicable = [&](const std::string& why) {
        cand.applicable = false;
        cand.why_not = why;
        out.push_back(change);
      };
      if (type == "drift") {
        not_applicable("a drift runs on the component test's clock, which a rig record does not have");
        continue;
      }
      if (FindEffect(current.structure.model, c, kind) >= 0) {
        not_applicable("already in the model");
        continue;
      }
      if (c == RigComponent::kSpring && SuspensionVelocityEffect(type)) {
        not_applicable("the same force as damper " + type +
                       " on a rig (both act on the suspension's relative velocity); tried there");
        continue;
      }
      std::string why;
      const bool applicable =
          model::effects::VisitEffect(kind, [&](auto e) { return decltype(e)::Applicable(traits, &why); });
      if (!applicable) {
        not_applicable(why.empty() ? "not applicable to this component's motion" : why);
        continue;
      }
      bool general_ok = true;
      const int replaces = GeneralizationTarget(
          kind, [&](int special) { return FindEffect(current.structure.model, c, special); },
          std::string(ToString(c)) + "'s law", &general_ok, &why);
      bool has_additive = false;
      for (int other = 0; other < model::effects::kEffectCount; ++other) {
        has_additive = has_additive || (model::effects::EffectStage(other) == model::effects::Stage::kAdditive &&
                                        FindEffect(current.structure.model, c, other) >= 0);
      }
      RequireAdditiveForPrefilter(kind, has_additive, &general_ok, &why);
      if (!general_ok) {
        not_applicable(why);
        continue;
      }
      std::vector<double> sides = {0.0};
      if (type == "bump_stop") sides = {1.0, -1.0};
      for (double side : sides) {
        Change ch = change;
        EffectInstance instance = MakeEffectInstance(kind, traits);
        if (side != 0) {
          instance.settings[0].value = side;
          instance.parameters = model::effects::BumpStop::ParametersForSide(traits, side);
          ch.candidate.label += side > 0 ? " (upper end)" : " (lower end)";
        }
        Structure s = current.structure;
        // The fit starts from the laws and masses as given, not from the
        // current factors: those stand in for what is missing (a spring 29 %
        // stiffer in place of a bump stop, tests/rig) and hold the new effect
        // in a local minimum where it only mimics them.
        s.model.law_factor = {1, 1, 1};
        s.model.mass_factor = {1, 1};
        RigEffect effect{c, TermOf(instance), {}};
        if (c == RigComponent::kDamper && SuspensionVelocityEffect(type)) effect.equivalent = {"spring"};
        if (replaces >= 0) {
          const RigEffect& old = s.model.effects[static_cast<std::size_t>(replaces)];
          effect.term.parameters = model::effects::GeneralizeParameters(kind, old.term.parameters);
          s.model.effects[static_cast<std::size_t>(replaces)] = effect;
          s.specs[static_cast<std::size_t>(replaces)] = instance.parameters;
          ch.candidate.label += " (generalizing " + old.term.type + ")";
        } else {
          s.model.effects.push_back(effect);
          s.specs.push_back(instance.parameters);
        }
        // What the simulator cannot run is not a candidate (model/law_effects.h).
        try {
          (void)sim::BuildQuarterCar(s.model.Build(), sim::ModelKind::kNonlinear, options.extrapolation);
        } catch (const model::InputError& e) {
          ch.candidate.applicable = false;
          ch.candidate.why_not = e.what();
          out.push_back(ch);
          continue;
        } catch (const std::exception&) {
          // An equilibrium the start cannot reach: let the fit say so.
        }
        s.Free(options);
        ch.structure = s;
        out.push_back(ch);
      }
    }
  }
  return out;
}

std::vector<double> Residual(const std::vector<double>& sim, const std::vector<double>& y, int end) {
  std::vector<double> r(static_cast<std::size_t>(end));
  for (int k = 0; k < end; ++k) r[static_cast<std::size_t>(k)] = sim[static_cast<std::size_t>(k)] - y[static_cast<std::size_t>(k)];
  return r;
}

std::vector<double> RangeRmse(const std::vector<std::vector<double>>& sim, const RigRecord& record, SampleRange rows) {
  std::vector<double> out;
  for (std::size_t j = 0; j < record.signals.size(); ++j) {
    double sse = 0;
    for (int k = rows.begin; k < rows.end; ++k) {
      const double e = sim[j][static_cast<std::size_t>(k)] - record.signals[j].values[static_cast<std::size_t>(k)];
      sse += e * e;
    }
    out.push_back(std::sqrt(sse / std::max(1, rows.size())));
  }
  return out;
}

}  // namespace

RigIdentifySummary IdentifyRig(const model::Vehicle& vehicle, const RigRecord& record,
                               const std::vector<RigRecord>& validation, const RigIdentifyOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  if (record.signals.empty()) throw std::invalid_argument("no measured signal");
  RigIdentifySummary summary;
  summary.baseline.vehicle = vehicle;

  // The vehicle as given: its wheel-hop frequency fixes the substeps.
  {
    int substeps = options.substeps;
    if (substeps == 0) {
      sim::QuarterCarSetup probe;
      try {
        probe = sim::BuildQuarterCar(vehicle, sim::ModelKind::kNonlinear, options.extrapolation);
      } catch (const model::InputError& e) {
        throw model::InputError(record.path, 0, "--vehicle", std::string("the vehicle as given: ") + e.what());
      }
      // omega h <= 0.25 at the wheel-hop frequency, the oscillator loop's
      // rule (fit/system_identify.h): RK4's phase error below 8e-6 rad a step.
      const double omega_hop = 2 * std::numbers::pi * probe.effective.natural_frequencies_hz[1];
      substeps = std::max(1, static_cast<int>(std::ceil(omega_hop * record.sample_period / 0.25)));
    }
    summary.substeps = substeps;
  }

  const int n = record.size();
  const int train_end = n - static_cast<int>(std::floor(options.test_fraction * n));
  summary.test_rows = {train_end, n};
  summary.split = SplitForHoldout({{0, train_end}}, options.holdout_blocks, 200);
  for (const RigSignal& s : record.signals) {
    std::vector<double> head(s.values.begin(), s.values.begin() + train_end);
    double noise = NoiseLevel(head);
    double peak = 0;
    for (double v : head) peak = std::max(peak, std::abs(v));
    if (!(noise > 1e-9 * peak)) {
      noise = std::max(1e-9 * peak, 1e-300);
      summary.warnings.push_back(RigSignalName(s.kind) + ": no noise found; its weight assumes 1e-9 of its peak");
    }
    summary.noise.push_back(noise);
  }
  RigLoop loop(record, options, summary.substeps, summary.noise, summary.split, train_end);

  // Baseline: as given, scored. Reference: its factors fitted.
  Structure base;
  base.model = summary.baseline;
  {
    RigSimulation b = loop.Simulate(base.model, 0);
    if (!b.ok) throw model::InputError(record.path, 0, "--vehicle", "the vehicle as given: " + b.message);
    RemoveOffsets(b.signals, record, summary.split.training);
    summary.baseline_signals = b.signals;
    summary.baseline_score = loop.Score(b.signals, 0);
  }
  base.Free(options);
  Fitted current = loop.Fit(base, false, options.max_iterations);
  if (!current.ok) throw model::InputError(record.path, 0, "--vehicle", "the factor fit failed: " + current.message);
  while (loop.NeedsFinerSteps(current.structure.model)) {
    loop.SetSubsteps(2 * loop.substeps());
    const Fitted again = loop.Fit(base, false, options.max_iterations);
    if (!again.ok) break;
    current = again;
  }
  summary.reference = current.structure.model;
  summary.reference_score = current.score;

  const ChangeRule& rule = options.rule;
  for (int step = 0; step < options.max_changes; ++step) {
    // The traits follow the current model's motion.
    const Motion now = RunMotion(current.structure.model, record, loop.full_inputs(), loop.substeps(),
                                 options.extrapolation);
    std::vector<Change> changes = Candidates(current, current.structure.model.Build(), now, record, options);
    std::vector<RigCandidate> trials;
    std::vector<std::pair<Fitted, int>> qualifying;
    const double excess = current.score.holdout_misfit - 1;
    for (Change& ch : changes) {
      RigCandidate cand = ch.candidate;
      if (cand.applicable) {
        const Fitted f = loop.Fit(ch.structure, true, options.candidate_iterations);
        if (!f.ok) {
          cand.failed = true;
          cand.message = f.message;
        } else {
          cand.holdout_misfit = f.score.holdout_misfit;
          cand.explained = excess > 0 ? (current.score.holdout_misfit - f.score.holdout_misfit) / excess : 0;
          cand.qualifies = rule.Qualifies(current.score.training_bic, f.score.training_bic,
                                          current.score.holdout_misfit, f.score.holdout_misfit, &cand.delta_bic) &&
                           f.score.holdout_misfit <= options.max_misfit;
          if (cand.qualifies) qualifying.emplace_back(f, static_cast<int>(trials.size()));
        }
      }
      trials.push_back(cand);
    }
    std::sort(qualifying.begin(), qualifying.end(), [](const auto& a, const auto& b) {
      return a.first.score.holdout_misfit < b.first.score.holdout_misfit;
    });
    bool taken = false;
    for (const auto& [screened, index] : qualifying) {
      const Fitted refit = loop.Fit(screened.structure, false, options.max_iterations);
      RigCandidate& chosen = trials[static_cast<std::size_t>(index)];
      double delta_bic = 0;
      const double explained = excess > 0 ? (current.score.holdout_misfit - refit.score.holdout_misfit) / excess : 0;
      if (!refit.ok ||
          !rule.Qualifies(current.score.training_bic, refit.score.training_bic, current.score.holdout_misfit,
                          refit.score.holdout_misfit, &delta_bic) ||
          refit.score.holdout_misfit > options.max_misfit) {
        chosen.message = "not confirmed on all training rows";
        continue;
      }
      chosen.added = true;
      chosen.delta_bic = delta_bic;
      chosen.explained = explained;
      chosen.holdout_misfit = refit.score.holdout_misfit;
      current = refit;
      taken = true;
      // The model taken must be integrated accurately before the next step
      // judges changes against it: refine the steps and refit while it is not.
      while (loop.NeedsFinerSteps(current.structure.model)) {
        loop.SetSubsteps(2 * loop.substeps());
        const Fitted again = loop.Fit(current.structure, false, options.max_iterations);
        if (!again.ok) break;
        current = again;
        summary.warnings.push_back("RK4 steps per sample raised to " + std::to_string(loop.substeps()) + " after " +
                                   chosen.label + " (step doubling moved a signal by more than 0.1 of its noise)");
      }
      break;
    }
    summary.steps.push_back(trials);
    if (!taken) break;
  }

  summary.substeps = loop.substeps();
  summary.final = current.structure.model;
  summary.final_score = current.score;
  summary.final_signals = current.signals;
  summary.added = summary.final.effects;
  for (std::size_t j = 0; j < record.signals.size(); ++j) {
    const std::vector<double>& y = record.signals[j].values;
    summary.residual_before.push_back(
        SummarizeResidual(Residual(summary.baseline_signals[j], y, train_end), record.sample_period, options.whiteness));
    summary.residual_after.push_back(
        SummarizeResidual(Residual(summary.final_signals[j], y, train_end), record.sample_period, options.whiteness));
  }
  if (train_end < n) {
    RigTest tail;
    tail.name = "tail";
    tail.rows = summary.test_rows;
    tail.baseline_rmse = RangeRmse(summary.baseline_signals, record, tail.rows);
    tail.final_rmse = RangeRmse(summary.final_signals, record, tail.rows);
    summary.tests.push_back(tail);
  }
  for (const RigRecord& v : validation) {
    RigTest t;
    t.name = v.path;
    t.rows = {0, v.size()};
    RigSimulation b = SimulateRig(summary.baseline, v, 0, summary.substeps, options.extrapolation);
    RigSimulation f = SimulateRig(summary.final, v, 0, summary.substeps, options.extrapolation);
    if (b.ok) RemoveOffsets(b.signals, v, {t.rows});
    if (f.ok) RemoveOffsets(f.signals, v, {t.rows});
    t.diverged = !b.ok || !f.ok;
    if (b.ok) t.baseline_rmse = RangeRmse(b.signals, v, t.rows);
    if (f.ok) t.final_rmse = RangeRmse(f.signals, v, t.rows);
    summary.tests.push_back(t);
  }
  summary.simulations = loop.simulations();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  summary.cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  return summary;
}

}  // namespace qcar::fit
