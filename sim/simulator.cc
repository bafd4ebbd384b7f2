#include "sim/simulator.h"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "model/error.h"
#include "model/format_number.h"
#include "sim/default_step.h"
#include "sim/iso2631.h"
#include "sim/schedule_check.h"

namespace qcar::sim {

void CheckScheduleDomain(const model::ComponentLaws& c, const ScheduleSignal& signal) {
  const auto [low, high] = std::minmax_element(signal.value.begin(), signal.value.end());
  const auto [from, to] = c.schedule->domain;
  if (*low >= from && *high <= to) return;
  throw model::InputError(c.source, 0, "schedule.domain",
                          "the " + c.role + " law's " + c.schedule->role + " schedule was fitted over [" +
                              model::FormatNumber(from) + ", " + model::FormatNumber(to) + "] " + c.schedule->unit +
                              "; the run's " +
                              (signal.time.empty() ? "value " + model::FormatNumber(*low)
                                                   : "values reach [" + model::FormatNumber(*low) + ", " +
                                                         model::FormatNumber(*high) + "]") +
                              " " + c.schedule->unit);
}

namespace {

using Method = ClassicRk4;
constexpr int kStages = Method::kStages;
constexpr std::int64_t kBlock = 1024;  // steps per road tabulation

const model::ForceLaw& Pick(const model::ComponentLaws& component, ModelKind kind) {
  if (kind != ModelKind::kLinearFit) return component.law;
  if (!component.has_linear_fit) {
    throw model::InputError("", 0, component.role + ".linear_fit",
                            "--model linear-fit needs a linear fit for the " + component.role +
                                " (give linear_fit in the vehicle file)");
  }
  return component.linear_fit;
}

// The signal of the scheduling input of law `c` among `schedules`, checked
// to stay inside the domain the law's schedule was fitted on; null for a
// law without a schedule or without a signal (LawEffects::Build then
// refuses its scheduled effects).
std::shared_ptr<const ScheduleSignal> SignalFor(const model::ComponentLaws& c,
                                                const std::vector<ScheduleSignal>& schedules) {
  if (!c.schedule) return nullptr;
  for (const ScheduleSignal& signal : schedules) {
    if (signal.role != c.schedule->role) continue;
    CheckScheduleDomain(c, signal);
    return std::make_shared<const ScheduleSignal>(signal);
  }
  return nullptr;
}

// A damper's acceleration term (model/law_effects.h) with inertance b: the
// mass matrix [[m_s + b, -b], [-b, m_u + b]] must stay positive definite,
// 1 + b / mu > 0 with mu = m_s m_u / (m_s + m_u) (else no explicit motion
// exists, and a lag after the term would grow instead of decay), at every
// scheduling input the law may see (below).
// Sets the lag's speed-up 1 + b / mu for ShortestLag.
void CheckDamperInertance(const model::Vehicle& vehicle, EffectLaws& e) {
  using Acceleration = model::LawEffects::Acceleration;
  if (e.damper.acceleration() == Acceleration::kNone) return;
  const model::ComponentLaws& c = vehicle.damper;
  const double mu = vehicle.sprung_mass * vehicle.unsprung_mass / (vehicle.sprung_mass + vehicle.unsprung_mass);
  std::vector<double> inputs = {0.0};
  if (c.schedule) {
    // b(s) is affine in s, or with a scheduled drift after it quadratic (a
    // product of two affine factors): its ends and the parabola's vertex.
    const double lo = c.schedule->domain[0], hi = c.schedule->domain[1];
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    inputs = {lo, hi};
    const double at_lo = e.damper.Inertance(lo), at_mid = e.damper.Inertance(mid), at_hi = e.damper.Inertance(hi);
    const double curvature = 0.5 * (at_lo + at_hi) - at_mid, slope = 0.5 * (at_hi - at_lo);  // in u = (s - mid) / half
    if (curvature != 0 && std::abs(slope) < 2 * std::abs(curvature)) inputs.push_back(mid - half * slope / (2 * curvature));
  }
  double speedup = 0;
  for (double s : inputs) {
    const double b = e.damper.Inertance(s);
    if (!(1 + b / mu > 0)) {
      throw model::InputError(c.source, 0, e.damper.acceleration_field() + ".parameters.coefficient",
                              "the damper's inertance b = " + model::FormatNumber(b) + " kg" +
                                  (c.schedule ? " (at " + c.schedule->role + " " + model::FormatNumber(s) + " " +
                                                    c.schedule->unit + ")"
                                              : std::string()) +
                                  " is at or below -m_s m_u / (m_s + m_u) = " + model::FormatNumber(-mu) +
                                  " kg: the car's mass matrix is not positive definite, so its motion is undefined");
    }
    speedup = std::max(speedup, 1 + b / mu);
  }
  if (e.damper.acceleration() == Acceleration::kLagged) e.damper_lag_speedup = speedup;
}

// The effect chains of the vehicle's laws (model/law_effects.h), with a
// scheduled polynomial's dF/ds under the run's extrapolation policy.
EffectLaws BuildEffectLaws(const model::Vehicle& vehicle, const std::vector<ScheduleSignal>& schedules,
                           model::Extrapolation extrapolation) {
  EffectLaws e;
  auto build = [&](const model::ComponentLaws& c, bool velocity_input, bool rate_known, ScheduledInput& input) {
    const double sign = c.rig_sense == model::Sense::kExtension ? -1.0 : 1.0;
    const std::shared_ptr<const ScheduleSignal> signal = SignalFor(c, schedules);
    input.signal = signal;
    input.lag = signal && c.schedule->lag ? c.schedule->lag->time_constant : 0.0;
    std::optional<model::ForceLaw> slope = c.law_slope;
    if (slope) slope->set_extrapolation(extrapolation);
    model::LawEffects chain =
        model::LawEffects::Build(c.effects, c.source, velocity_input, rate_known, sign, c.scale.force, c.scale.input,
                                 signal ? std::optional<double>(signal->At(0.0)) : std::nullopt, slope);
    if (c.joint) chain.SetJoint(*c.joint, c.source, extrapolation);
    return chain;
  };
  e.spring = build(vehicle.spring, false, true, e.spring_schedule);
  e.damper = build(vehicle.damper, true, true, e.damper_schedule);
  e.tire = build(vehicle.tire, false, true, e.tire_schedule);  // its rate from the road's slope
  CheckDamperInertance(vehicle, e);
  if (!e.Place()) {
    throw model::InputError(vehicle.source, 0, "effects",
                            "the laws' effects have " + std::to_string(e.state_count()) +
                                " states together; qcar sim runs at most " + std::to_string(kMaxEffectStates));
  }
  return e;
}

}  // namespace

JointDomains JointDomainsOf(const EffectLaws& effects) {
  JointDomains out;
  // file value = k vehicle value (model/law_effects.h), so the vehicle range
  // is the file's divided by k, reversed for an extension-positive file.
  auto to_vehicle = [](const model::LawEffects& law, const char* role, double* lower, double* upper) {
    if (!law.has_joint() || !law.joint().Domain(role, lower, upper)) return false;
    const double k = law.input_to_file();
    const double a = *lower / k, b = *upper / k;
    *lower = std::min(a, b);
    *upper = std::max(a, b);
    return true;
  };
  out.damper_stroke = to_vehicle(effects.damper, "displacement", &out.damper_stroke_lower, &out.damper_stroke_upper);
  out.spring_rate = to_vehicle(effects.spring, "velocity", &out.spring_rate_lower, &out.spring_rate_upper);
  for (const model::LawEffects* law : {&effects.damper, &effects.spring}) {
    out.stop = out.stop || (law->has_joint() && law->joint().policy() == model::Extrapolation::kError);
  }
  return out;
}

namespace {

// The tangent of a law with effects at q0, on the polynomial's domain.
model::ForceLaw Tangent(const StaticLaw& law, const model::ForceLaw& polynomial, double q0) {
  const double slope = law.Slope(q0);
  const double c[2] = {law(q0) - slope * q0, slope};
  model::ForceLaw out(c, polynomial.lower(), polynomial.upper(), "tangent");
  out.set_extrapolation(polynomial.extrapolation());
  return out;
}

// The 4-state path and the path with effect states share one driver; these
// overloads are all that differs (for State they are the identity, so the
// 4-state path runs the same arithmetic as before effects existed).
inline const State& Mechanical(const State& y) { return y; }
inline State Mechanical(const EffectState& y) { return {y[0], y[1], y[2], y[3]}; }
inline bool DivergedState(const State& y, double limit) { return Diverged(y, limit); }
inline bool DivergedState(const EffectState& y, double limit) {
  bool diverged = false;
  DivergedLanes<1, std::tuple_size_v<EffectState>>(y.data(), &limit, &diverged);
  return diverged;
}

double RoundDownNice(double value) {
  const double decade = std::pow(10.0, std::floor(std::log10(value)));
  for (double mantissa : {5.0, 2.0, 1.0}) {
    if (mantissa * decade <= value * (1 + 1e-12)) return mantissa * decade;
  }
  return decade;
}

}  // namespace

const char* ToString(ModelKind kind) {
  switch (kind) {
    case ModelKind::kNonlinear: return "nonlinear";
    case ModelKind::kLinearFit: return "linear-fit";
    case ModelKind::kTangentLinear: return "tangent-linear";
  }
  return "?";
}

ModelKind ParseModelKind(const std::string& text, const std::string& context) {
  if (text == "nonlinear") return ModelKind::kNonlinear;
  if (text == "linear-fit") return ModelKind::kLinearFit;
  if (text == "tangent-linear") return ModelKind::kTangentLinear;
  throw model::InputError("", 0, context,
                          "unknown model '" + text + "' (use nonlinear, linear-fit or tangent-linear)");
}

QuarterCarSetup BuildQuarterCar(const model::Vehicle& vehicle, ModelKind kind,
                                model::Extrapolation extrapolation, const std::vector<ScheduleSignal>& schedules) {
  QuarterCarSetup setup;
  setup.kind = kind;
  for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
    setup.warnings.insert(setup.warnings.end(), c->notes.begin(), c->notes.end());
  }
  QuarterCarParameters& p = setup.parameters;
  p.sprung_mass = vehicle.sprung_mass;
  p.unsprung_mass = vehicle.unsprung_mass;
  p.gravity = vehicle.gravity;
  const ModelKind source = kind == ModelKind::kTangentLinear ? ModelKind::kNonlinear : kind;
  p.spring = Pick(vehicle.spring, source);
  p.damper = Pick(vehicle.damper, source);
  p.tire = Pick(vehicle.tire, source);
  // A scheduled polynomial starts at s(0); its effect chain moves it with s(t).
  for (auto [c, law] : {std::pair{&vehicle.spring, &p.spring}, std::pair{&vehicle.damper, &p.damper},
                        std::pair{&vehicle.tire, &p.tire}}) {
    if (!c->law_slope || source == ModelKind::kLinearFit) continue;
    const std::shared_ptr<const ScheduleSignal> signal = SignalFor(*c, schedules);
    if (!signal) {
      throw model::InputError(c->source, 0, "coefficient_schedule",
                              "the " + c->role + " law's polynomial is scheduled by the " + c->schedule->role +
                                  " (its coefficients depend on it), and this run has no schedule for it "
                                  "(qcar sim --schedule)");
    }
    *law = c->LawAt(signal->At(0.0));
  }
  for (model::ForceLaw* law : {&p.spring, &p.damper, &p.tire}) law->set_extrapolation(extrapolation);

  bool has_effects = false;
  for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
    has_effects = has_effects || !c->effects.empty() || c->law_slope.has_value() || c->joint.has_value();
  }
  EffectLaws effects;
  if (has_effects && kind == ModelKind::kLinearFit) {
    setup.warnings.push_back("--model linear-fit runs the linear fits, which carry none of the laws' effects, "
                             "schedules or joint terms");
  } else if (has_effects) {
    effects = BuildEffectLaws(vehicle, schedules, extrapolation);
    for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
      for (const model::EffectTerm& term : c->effects) {
        if (term.type == "drift") {
          setup.warnings.push_back(c->source + ": drift runs as at the start of its test record (t = 0); the "
                                               "simulation has no test time");
        }
      }
    }
  }

  setup.equilibrium = SolveStaticEquilibrium(p, effects);
  p.spring_static_compression = setup.equilibrium.spring_compression;
  p.tire_static_compression = setup.equilibrium.tire_compression;
  if (kind == ModelKind::kTangentLinear) {
    if (effects.any()) {
      p.spring = Tangent(StaticLaw(p.spring, effects.spring), p.spring, p.spring_static_compression);
      p.damper = Tangent(StaticLaw(p.damper, effects.damper), p.damper, 0.0);
      p.tire = Tangent(StaticLaw(p.tire, effects.tire), p.tire, p.tire_static_compression);
      setup.warnings.push_back("--model tangent-linear linearises each law with its memoryless effects at the "
                               "static point; stateful effects (lag, hysteresis) are taken at rest and their "
                               "dynamics ignored");
      if (effects.damper.acceleration() != model::LawEffects::Acceleration::kNone) {
        const double s0 = effects.damper_schedule ? effects.damper_schedule.signal->At(0.0) : 0.0;
        setup.warnings.push_back("--model tangent-linear drops the damper's acceleration term (inertance " +
                                 model::FormatNumber(effects.damper.Inertance(s0)) + " kg)");
      }
      if (effects.scheduled()) {
        setup.warnings.push_back("--model tangent-linear holds a scheduled law's input at its value at t = 0");
      }
      effects = EffectLaws{};
    } else {
      p.spring = p.spring.TangentAt(p.spring_static_compression);
      p.damper = p.damper.TangentAt(0.0);
      p.tire = p.tire.TangentAt(p.tire_static_compression);
    }
  }
  setup.effective = Linearize(p, effects);
  setup.effects = effects;

  auto check_static = [&](const std::string& role, const model::ForceLaw& law, double q, const char* what) {
    if (law.Contains(q)) return;
    const std::string message = role + ": the static " + what + " " + model::FormatNumber(q) +
                                " m lies outside the law's fitted domain [" + model::FormatNumber(law.lower()) + ", " +
                                model::FormatNumber(law.upper()) + "] m";
    if (extrapolation == model::Extrapolation::kError) {
      throw model::InputError("", 0, "--extrapolate", message + "; the policy is 'error'");
    }
    setup.warnings.push_back(message);
  };
  check_static("spring", p.spring, p.spring_static_compression, "compression");
  check_static("damper", p.damper, 0.0, "shortening rate");
  check_static("tire", p.tire, p.tire_static_compression, "compression");
  return setup;
}

std::string SimulationOptions::Validate() const {
  if (!(t_end > 0) || !std::isfinite(t_end)) return "--t-end must be a positive number of seconds";
  if (dt < 0 || !std::isfinite(dt)) return "--dt must be positive (or omitted)";
  if (dt > 0 && dt > t_end) return "--dt must not exceed --t-end";
  if (every < 1) return "--every must be at least 1";
  if (!(divergence_limit > 0)) return "the divergence limit must be positive";
  if (max_steps < 1) return "--max-steps must be at least 1";
  if (max_series_rows < 1) return "--max-rows must be at least 1";
  return "";
}

double DefaultTimeStep(const EffectiveParameters& effective, const Road& road) {
  double dt = 1e-3;
  const double f_max = effective.natural_frequencies_hz[1];
  if (f_max > 0) dt = std::min(dt, 1.0 / (50.0 * f_max));
  if (road.highest_frequency() > 0) dt = std::min(dt, 1.0 / (20.0 * road.highest_frequency()));
  return RoundDownNice(dt);
}

double DefaultTimeStep(const QuarterCarSetup& setup, const Road& road) {
  const double dt = DefaultTimeStep(setup.effective, road);
  const double tau = setup.effects.ShortestLag();
  return std::isfinite(tau) ? std::min(dt, RoundDownNice(tau / 4)) : dt;
}

StepGrid ChooseStepGrid(double t_end, double requested, std::int64_t max_steps) {
  // A whole number of steps reaches t_end exactly. Counted in floating point
  // and checked before the conversion, which would overflow for t_end/dt
  // beyond 2^63.
  const double count = std::ceil(t_end / requested - 1e-9);
  if (!(count <= static_cast<double>(max_steps))) {
    throw model::InputError("", 0, "",
                            "the run needs " + model::FormatNumber(count, 3) + " RK4 steps (t_end " + model::FormatNumber(t_end) + " s / dt " +
                                model::FormatNumber(requested) + " s), more than the limit of " +
                                model::FormatNumber(static_cast<double>(max_steps), 3) +
                                ": shorten t_end, lengthen dt, or raise the limit with --max-steps");
  }
  StepGrid grid;
  grid.steps = std::max<std::int64_t>(1, static_cast<std::int64_t>(count));
  grid.h = t_end / static_cast<double>(grid.steps);
  return grid;
}

std::int64_t JumpStep(const Road& road, double h, std::int64_t steps) {
  const std::optional<double> jump = road.jump_time();
  if (!jump) return -1;
  // The n with n h < T <= (n + 1) h, in the drivers' own arithmetic.
  const double guess = std::floor(*jump / h);
  if (!(guess < static_cast<double>(steps) + 1)) return -1;
  auto n = static_cast<std::int64_t>(guess);
  while (n > 0 && !(static_cast<double>(n) * h < *jump)) --n;
  while (!(*jump <= static_cast<double>(n + 1) * h)) ++n;
  return n < steps ? n : -1;
}

namespace {

// StepAcrossJump from `y`, out of line and by value: it runs once per run,
// and the step loop's state need not have its address taken for it.
template <class System, class StateT>
[[gnu::noinline]] StateT StepAcrossJumpFrom(const System& system, const Road& road, double t0, double jump, double t1,
                                            StateT y) {
  StateT derivative;  // f(y(t0)): the same as the regular step's first stage
  StepAcrossJump<Method>(system, road, t0, jump, t1, y, derivative);
  return y;
}

// Step doubling for a method of order 4: the dt run's error is C dt^4, the
// dt/2 run's C dt^4 / 16, so the dt run's error is 16/15 of their difference.
constexpr double kRichardson = 16.0 / 15.0;

// The step-doubling comparison of two runs' metrics (ErrorEstimate).
std::vector<MetricError> CompareMetrics(const Metrics& at_dt, const Metrics& at_half_dt) {
  std::vector<MetricError> out;
  for (const MetricDefinition& d : MetricDefinitions()) {
    MetricError e;
    e.metric = &d;
    e.at_dt = d.value(at_dt);
    e.at_half_dt = d.value(at_half_dt);
    if (!e.at_dt && !e.at_half_dt) continue;
    if (e.at_dt.has_value() != e.at_half_dt.has_value()) {
      e.estimate = e.relative = std::numeric_limits<double>::infinity();
    } else {
      e.estimate = kRichardson * std::abs(*e.at_dt - *e.at_half_dt);
      const double scale = std::abs(*e.at_half_dt);
      e.relative = e.estimate == 0 ? 0.0 : scale > 0 ? e.estimate / scale : std::numeric_limits<double>::infinity();
    }
    out.push_back(e);
  }
  return out;
}

// The integration loop of Simulate for either system: QuarterCar on State,
// or QuarterCarWithEffects on EffectState.
// Compiled once with the step-doubling estimate and once without
// (kEstimate == options.estimate_error), so that neither loop carries the
// other's code: one loop for both ran the plain path about 10 % slower, or,
// with the estimate out of line, the estimate about 25 % slower (bench_sim
// Driver; qcar sim).
template <bool kEstimate, class System, class StateT>
void Run(const QuarterCarSetup& setup, const System& model, const StateT& y0, const Road& road,
         const SimulationOptions& options, std::int64_t steps, double h, SimulationSummary& out) {
  const QuarterCarParameters& p = setup.parameters;
  const std::optional<StepRoad> step = road.step();
  out.metrics.is_step = step.has_value();
  const JointDomains joint = JointDomainsOf(setup.effects);
  MetricsObserver observer(p, setup.equilibrium.tire_force, step, h, joint);
  // The dt/2 run's own metrics, sampled at the same times (ErrorEstimate).
  std::optional<MetricsObserver> fine_observer;
  if (options.estimate_error) fine_observer.emplace(p, setup.equilibrium.tire_force, step, h, joint);

  TimeSeries& series = out.series;
  if (options.keep_series) {
    const auto kept = static_cast<std::size_t>(steps / options.every + 1);
    for (auto* column : {&series.t, &series.road, &series.x_s, &series.v_s, &series.a_s, &series.x_u, &series.v_u,
                         &series.a_u, &series.susp_travel, &series.tire_force}) {
      column->reserve(kept);
    }
  }

  // What the model takes of the road: its height, or its height and slope.
  using Input = decltype(RoadInputAt(model, road, 0.0));
  auto input_at = [&](double t) { return RoadInputAt(model, road, t); };

  // Observes the state at step n (time t) with its derivative.
  auto observe = [&](std::int64_t n, double t, const Input& r, const StateT& y, const StateT& dydt) {
    const QuarterCarForces f = ForcesOf(model, y, r);
    observer.Observe(t, Mechanical(y), Mechanical(dydt), f);
    if (options.keep_series && n % options.every == 0) {
      series.t.push_back(t);
      series.road.push_back(HeightOf(r));
      series.x_s.push_back(y[kSprungPosition]);
      series.v_s.push_back(y[kSprungVelocity]);
      series.a_s.push_back(dydt[kSprungVelocity]);
      series.x_u.push_back(y[kUnsprungPosition]);
      series.v_u.push_back(y[kUnsprungVelocity]);
      series.a_u.push_back(dydt[kUnsprungVelocity]);
      series.susp_travel.push_back(y[kSprungPosition] - y[kUnsprungPosition]);
      series.tire_force.push_back(f.tire_force);
    }
    return f;
  };

  ErrorEstimate& error = out.error;
  error.computed = options.estimate_error;
  // The dt/2 run at the sample time t: its metrics, and the errors of the
  // dt run's states and forces there.
  auto compare = [&](double t, const Input& r, const StateT& coarse, const QuarterCarForces& f, const StateT& fine,
                     const StateT& fine_derivative) {
    const QuarterCarForces g = ForcesOf(model, fine, r);
    try {
      fine_observer->Observe(t, Mechanical(fine), Mechanical(fine_derivative), g);
    } catch (const model::InputError& e) {
      throw model::InputError("", 0, "", std::string(e.what()) + " (in the dt/2 error-estimate run)");
    }
    error.x_s = std::max(error.x_s, kRichardson * std::abs(coarse[0] - fine[0]));
    error.v_s = std::max(error.v_s, kRichardson * std::abs(coarse[1] - fine[1]));
    error.x_u = std::max(error.x_u, kRichardson * std::abs(coarse[2] - fine[2]));
    error.v_u = std::max(error.v_u, kRichardson * std::abs(coarse[3] - fine[3]));
    error.suspension_force = std::max(
        error.suspension_force, kRichardson * std::abs((f.spring_force + f.damper_force) - (g.spring_force + g.damper_force)));
    error.tire_force = std::max(error.tire_force, kRichardson * std::abs(f.tire_force - g.tire_force));
  };

  auto diverged = [&](const StateT& y) { return DivergedState(y, options.divergence_limit); };
  auto fail_divergence = [&](double t, const StateT& y, const char* which) {
    throw model::InputError("", 0, "", DivergenceMessage(t, Mechanical(y), options.divergence_limit, h, which));
  };

  StateT y = y0;
  StateT fine = y0;
  StateT derivative, fine_derivative, unused;
  std::vector<Input> coarse_inputs(static_cast<std::size_t>(kBlock * kStages));
  std::vector<Input> fine_inputs(options.estimate_error ? static_cast<std::size_t>(2 * kBlock * kStages) : 0);
  std::vector<Input> step_roads(static_cast<std::size_t>(kBlock));
  const double half = 0.5 * h;
  // The step across which the road jumps, integrated in two pieces.
  const std::int64_t jump_step = JumpStep(road, h, steps);
  const double jump = jump_step >= 0 ? *road.jump_time() : 0.0;

  // The dt/2 run over step n and its comparison with the dt run at t_n.
  auto step_fine = [&](std::int64_t n, std::size_t i, double t, const StateT& before, const QuarterCarForces& f) {
    const StateT fine_before = fine;
    RungeKuttaStep<Method>(model, &fine_inputs[2 * i * kStages], half, fine, fine_derivative);
    RungeKuttaStep<Method>(model, &fine_inputs[(2 * i + 1) * kStages], half, fine, unused);
    if (n == jump_step) [[unlikely]] {
      // Again, with the half step that holds the jump in two pieces.
      fine = fine_before;
      for (int part = 0; part < 2; ++part) {
        const double start = t + part * half, end = part == 0 ? t + half : t + h;
        if (start < jump && jump <= end) {
          fine = StepAcrossJumpFrom(model, road, start, jump, end, fine);
        } else {
          RungeKuttaStep<Method>(model, &fine_inputs[(2 * i + static_cast<std::size_t>(part)) * kStages], half, fine,
                                 unused);
        }
      }
    }
    compare(t, step_roads[i], before, f, fine_before, fine_derivative);
    if (diverged(fine)) fail_divergence(t + h, fine, " (in the dt/2 error-estimate run)");
  };

  for (std::int64_t block_start = 0; block_start < steps; block_start += kBlock) {
    const std::int64_t block_end = std::min(steps, block_start + kBlock);
    // Road at every stage time of the block, outside the per-step loop.
    for (std::int64_t n = block_start; n < block_end; ++n) {
      const double t = static_cast<double>(n) * h;
      const auto i = static_cast<std::size_t>(n - block_start);
      step_roads[i] = input_at(t);
      for (int s = 0; s < kStages; ++s) {
        coarse_inputs[i * kStages + static_cast<std::size_t>(s)] = s == 0 ? step_roads[i] : input_at(t + Method::C[s] * h);
      }
      if (options.estimate_error) {
        for (int part = 0; part < 2; ++part) {
          for (int s = 0; s < kStages; ++s) {
            fine_inputs[(2 * i + static_cast<std::size_t>(part)) * kStages + static_cast<std::size_t>(s)] =
                input_at(t + (part + Method::C[s]) * half);
          }
        }
      }
    }
    for (std::int64_t n = block_start; n < block_end; ++n) {
      const auto i = static_cast<std::size_t>(n - block_start);
      const double t = static_cast<double>(n) * h;
      const StateT before = y;
      RungeKuttaStep<Method>(model, &coarse_inputs[i * kStages], h, y, derivative);
      // The step across the road's jump is taken again, in two pieces (as
      // the batched engine does it), so the loop keeps one straight path.
      if (n == jump_step) [[unlikely]] {
        y = StepAcrossJumpFrom(model, road, t, jump, static_cast<double>(n + 1) * h, before);
      }
      const QuarterCarForces f = observe(n, t, step_roads[i], before, derivative);
      if (diverged(y)) fail_divergence(t + h, y, "");
      if constexpr (kEstimate) step_fine(n, i, t, before, f);
    }
  }
  {
    const Input r = input_at(options.t_end);
    model(y, r, derivative);
    const QuarterCarForces f = observe(steps, options.t_end, r, y, derivative);
    if (options.estimate_error) {
      model(fine, r, fine_derivative);
      compare(options.t_end, r, y, f, fine, fine_derivative);
    }
  }

  observer.Finish(Mechanical(y), options.t_end, steps + 1, out.metrics, out.domains, out.warnings);
  if (!options.estimate_error) return;
  if (out.metrics.sprung_displacement_peak > 0) {
    error.x_s_relative = error.x_s / out.metrics.sprung_displacement_peak;
  }
  Metrics fine_metrics;
  std::vector<DomainExcursion> fine_domains;
  std::vector<std::string> fine_warnings;
  fine_metrics.is_step = out.metrics.is_step;
  fine_observer->Finish(Mechanical(fine), options.t_end, steps + 1, fine_metrics, fine_domains, fine_warnings);
  error.metrics = CompareMetrics(out.metrics, fine_metrics);
  const double static_suspension = std::abs(setup.equilibrium.spring_force + setup.equilibrium.damper_force);
  const double static_tire = std::abs(setup.equilibrium.tire_force);
  error.suspension_force_relative = static_suspension > 0 ? error.suspension_force / static_suspension : 0.0;
  error.tire_force_relative = static_tire > 0 ? error.tire_force / static_tire : 0.0;
  auto consider = [&](double relative, const std::string& what) {
    if (relative > error.worst_relative) {
      error.worst_relative = relative;
      error.worst = what;
    }
  };
  consider(error.suspension_force_relative, "suspension force (of the static load)");
  consider(error.tire_force_relative, "tire force (of the static load)");
  for (const MetricError& e : error.metrics) consider(e.relative, e.metric->key);
}

// The warnings about the step Simulate took: a user dt coarser than a tenth
// of the fastest mode's period, and estimated errors above the warning level.
void WarnAboutStep(const SimulationOptions& options, const SimulationSummary& s, std::vector<std::string>& warnings) {
  const double f_max = s.effective.natural_frequencies_hz[1];
  const bool user_dt = options.dt > 0;
  if (user_dt && f_max > 0 && s.dt > 1.0 / (10.0 * f_max)) {
    warnings.push_back("--dt " + model::FormatNumber(s.dt) + " s exceeds 1/(10 f_max) = " + model::FormatNumber(1.0 / (10.0 * f_max)) +
                       " s (f_max = " + model::FormatNumber(f_max, 4) +
                       " Hz, the wheel-hop mode): fewer than 10 steps per period of the fastest mode");
  }
  if (!s.error.computed || !(s.error.worst_relative > kErrorWarningLevel)) return;
  std::string list;
  int listed = 0;
  auto add = [&](const std::string& what, double relative) {
    if (!(relative > kErrorWarningLevel)) return;
    if (listed++ < 4) list += (list.empty() ? "" : ", ") + what + " " + model::FormatNumber(relative, 2);
  };
  add("suspension force", s.error.suspension_force_relative);
  add("tire force", s.error.tire_force_relative);
  for (const MetricError& e : s.error.metrics) add(e.metric->key, e.relative);
  if (listed > 4) list += " and " + std::to_string(listed - 4) + " more";
  // RK4's error falls as dt^4: the step that would bring the worst to the level.
  const double suggested = s.dt * std::pow(kErrorWarningLevel / s.error.worst_relative, 0.25);
  warnings.push_back(std::string(user_dt ? "--dt " : "the default dt ") + model::FormatNumber(s.dt) +
                     " s: the step-doubling estimate puts relative errors above " + model::FormatNumber(kErrorWarningLevel) +
                     " on " + list + (std::isfinite(suggested) ? "; try --dt " + model::FormatNumber(RoundDownNice(suggested)) : "") +
                     " (errors relative to each metric's value, forces to their static load)");
}

}  // namespace

std::string LagStepWarning(const EffectLaws& effects, double h) {
  // RK4 is stable for a lag only while h/tau stays below about 2.78.
  const double tau = effects.ShortestLag();
  if (!(h > 2.5 * tau)) return "";
  return "dt = " + model::FormatNumber(h) + " s exceeds 2.5 times the shortest lag time constant (" + model::FormatNumber(tau) +
         " s): RK4 is near or past its stability limit; use a smaller --dt";
}

std::string JumpSlopeWarning(const EffectLaws& effects, const Road& road) {
  if (!effects.tire.reads_rate() || !road.jump_time()) return "";
  return "the road's ideal step has no slope (its jump's impulse on a damped tire is not applied): the tire's "
         "rate-dependent effects see a level road on either side of the jump; give the step a rise to run "
         "them over it";
}

SimulationSummary Simulate(const QuarterCarSetup& setup, const Road& road, const SimulationOptions& options) {
  if (const std::string why = options.Validate(); !why.empty()) {
    throw model::InputError("", 0, "", why);
  }
  SimulationSummary out;
  out.kind = setup.kind;
  out.equilibrium = setup.equilibrium;
  out.effective = setup.effective;
  out.warnings = setup.warnings;
  out.t_end = options.t_end;

  const double requested = options.dt > 0 ? options.dt : DefaultTimeStep(setup, road);
  StepGrid grid;
  try {
    grid = ChooseStepGrid(options.t_end, requested, options.max_steps);
  } catch (const model::InputError& e) {
    throw model::InputError("", 0, "--t-end", e.what());
  }
  const std::int64_t steps = grid.steps;
  const double h = grid.h;
  out.dt = h;
  out.steps = steps;
  if (options.keep_series) {
    const std::int64_t rows = steps / options.every + 1;
    if (rows > options.max_series_rows) {
      const std::int64_t room = std::max<std::int64_t>(options.max_series_rows - 1, 1);
      const std::int64_t every = (steps + room - 1) / room;
      throw model::InputError("", 0, "--out",
                              "the time series would hold " + std::to_string(rows) + " rows (" +
                                  std::to_string(steps) + " steps, every " + std::to_string(options.every) +
                                  "), more than the limit of " + std::to_string(options.max_series_rows) +
                                  " (about 230 bytes each in memory with the CSV text): keep fewer with --every " +
                                  std::to_string(std::max<std::int64_t>(every, 2)) +
                                  " or more, or raise the limit with --max-rows");
    }
  }
  if (1.0 / h < 400.0) {
    out.warnings.push_back("dt = " + model::FormatNumber(h) + " s samples below 400 Hz: the Wk weighting (band limit "
                           "100 Hz) is approximate; use a smaller --dt for comfort metrics");
  }

  if (setup.effects.any()) {
    if (std::string why = LagStepWarning(setup.effects, h); !why.empty()) out.warnings.push_back(std::move(why));
    if (std::string why = JumpSlopeWarning(setup.effects, road); !why.empty()) out.warnings.push_back(std::move(why));
    const QuarterCarWithEffects model(setup.parameters, setup.effects);
    try {
      if (options.estimate_error) {
        Run<true>(setup, model, model.InitialState(), road, options, steps, h, out);
      } else {
        Run<false>(setup, model, model.InitialState(), road, options, steps, h, out);
      }
    } catch (const model::InputError& e) {
      // A step past a lag's stability limit is the likely cause: say so.
      const std::string lag = LagStepWarning(setup.effects, h);
      if (lag.empty()) throw;
      throw model::InputError(e.file(), e.line(), e.field(), model::BareMessage(e) + " (" + lag + ")");
    }
  } else {
    const QuarterCar model(setup.parameters);
    if (options.estimate_error) {
      Run<true>(setup, model, State{0, 0, 0, 0}, road, options, steps, h, out);
    } else {
      Run<false>(setup, model, State{0, 0, 0, 0}, road, options, steps, h, out);
    }
  }
  WarnAboutStep(options, out, out.warnings);
  return out;
}

std::string TimeSeriesCsv(const TimeSeries& series) {
  std::string text =
      "t [s],road [m],x_s [m],v_s [m/s],a_s [m/s^2],x_u [m],v_u [m/s],a_u [m/s^2],susp_travel [m],tire_force [N]\n";
  text.reserve(text.size() + series.size() * 160);
  char line[512];
  for (std::size_t i = 0; i < series.size(); ++i) {
    std::snprintf(line, sizeof line, "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n", series.t[i],
                  series.road[i], series.x_s[i], series.v_s[i], series.a_s[i], series.x_u[i], series.v_u[i],
                  series.a_u[i], series.susp_travel[i], series.tire_force[i]);
    text += line;
  }
  return text;
}

}  // namespace qcar::sim
