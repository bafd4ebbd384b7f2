#include "sim/simulator.h"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "model/error.h"
#include "sim/iso2631.h"

namespace qcar::sim {
namespace {

using Method = ClassicRk4;
constexpr int kStages = Method::kStages;
constexpr std::int64_t kBlock = 1024;  // steps per road tabulation

std::string Number(double value, int precision = 6) {
  std::ostringstream out;
  out.precision(precision);
  out << value;
  return out.str();
}

const model::ForceLaw& Pick(const model::ComponentLaws& component, ModelKind kind) {
  if (kind != ModelKind::kLinearFit) return component.law;
  if (!component.has_linear_fit) {
    throw model::InputError("", 0, component.role + ".linear_fit",
                            "--model linear-fit needs a linear fit for the " + component.role +
                                " (give linear_fit in the vehicle file)");
  }
  return component.linear_fit;
}

// The effect chains of the vehicle's laws (model/law_effects.h).
EffectLaws BuildEffectLaws(const model::Vehicle& vehicle) {
  auto build = [](const model::ComponentLaws& c, bool velocity_input, bool rate_known) {
    const double sign = c.rig_sense == model::Sense::kExtension ? -1.0 : 1.0;
    return model::LawEffects::Build(c.effects, c.source, velocity_input, rate_known, sign, c.scale.force,
                                    c.scale.input);
  };
  EffectLaws e;
  e.spring = build(vehicle.spring, false, true);
  e.damper = build(vehicle.damper, true, true);
  e.tire = build(vehicle.tire, false, false);
  if (!e.Place()) {
    throw model::InputError(vehicle.source, 0, "effects",
                            "the laws' effects have " + std::to_string(e.state_count()) +
                                " states together; qcar sim runs at most " + std::to_string(kMaxEffectStates));
  }
  return e;
}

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
inline QuarterCarForces ForcesOf(const QuarterCar& model, const State& y, double road) {
  return model.Forces(y, road);
}
inline QuarterCarForces ForcesOf(const QuarterCarWithEffects& model, const EffectState& y, double road) {
  EffectState scratch;
  return model.Forces(y, road, scratch);
}
inline bool DivergedState(const State& y, double limit) { return Diverged(y, limit); }
inline bool DivergedState(const EffectState& y, double limit) {
  for (double v : y) {
    if (!std::isfinite(v)) return true;
  }
  return Diverged(Mechanical(y), limit);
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
                                model::Extrapolation extrapolation) {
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
  for (model::ForceLaw* law : {&p.spring, &p.damper, &p.tire}) law->set_extrapolation(extrapolation);

  const bool has_effects =
      !vehicle.spring.effects.empty() || !vehicle.damper.effects.empty() || !vehicle.tire.effects.empty();
  EffectLaws effects;
  if (has_effects && kind == ModelKind::kLinearFit) {
    setup.warnings.push_back("--model linear-fit runs the linear fits, which carry none of the laws' effects");
  } else if (has_effects) {
    effects = BuildEffectLaws(vehicle);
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
    const std::string message = role + ": the static " + what + " " + Number(q) +
                                " m lies outside the law's fitted domain [" + Number(law.lower()) + ", " +
                                Number(law.upper()) + "] m";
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
  return "";
}

double DefaultTimeStep(const EffectiveParameters& effective, const Road& road) {
  double dt = 1e-3;
  const double f_max = effective.natural_frequencies_hz[1];
  if (f_max > 0) dt = std::min(dt, 1.0 / (50.0 * f_max));
  if (road.highest_frequency() > 0) dt = std::min(dt, 1.0 / (20.0 * road.highest_frequency()));
  return RoundDownNice(dt);
}

StepGrid ChooseStepGrid(double t_end, double requested) {
  // A whole number of steps reaches t_end exactly.
  StepGrid grid;
  grid.steps = static_cast<std::int64_t>(std::ceil(t_end / requested - 1e-9));
  grid.h = t_end / static_cast<double>(grid.steps);
  return grid;
}

namespace {

// The integration loop of Simulate for either system: QuarterCar on State,
// or QuarterCarWithEffects on EffectState.
template <class System, class StateT>
void Run(const QuarterCarSetup& setup, const System& model, const StateT& y0, const Road& road,
         const SimulationOptions& options, std::int64_t steps, double h, SimulationSummary& out) {
  const QuarterCarParameters& p = setup.parameters;
  const std::optional<StepRoad> step = road.step();
  out.metrics.is_step = step.has_value();
  MetricsObserver observer(p, setup.equilibrium.tire_force, step, h);

  TimeSeries& series = out.series;
  if (options.keep_series) {
    const auto kept = static_cast<std::size_t>(steps / options.every + 1);
    for (auto* column : {&series.t, &series.road, &series.x_s, &series.v_s, &series.a_s, &series.x_u, &series.v_u,
                         &series.a_u, &series.susp_travel, &series.tire_force}) {
      column->reserve(kept);
    }
  }

  // Observes the state at step n (time t) with its derivative.
  auto observe = [&](std::int64_t n, double t, double r, const StateT& y, const StateT& dydt) {
    const QuarterCarForces f = ForcesOf(model, y, r);
    observer.Observe(t, Mechanical(y), Mechanical(dydt), f);
    if (options.keep_series && n % options.every == 0) {
      series.t.push_back(t);
      series.road.push_back(r);
      series.x_s.push_back(y[kSprungPosition]);
      series.v_s.push_back(y[kSprungVelocity]);
      series.a_s.push_back(dydt[kSprungVelocity]);
      series.x_u.push_back(y[kUnsprungPosition]);
      series.v_u.push_back(y[kUnsprungVelocity]);
      series.a_u.push_back(dydt[kUnsprungVelocity]);
      series.susp_travel.push_back(y[kSprungPosition] - y[kUnsprungPosition]);
      series.tire_force.push_back(f.tire_force);
    }
  };

  auto diverged = [&](const StateT& y) { return DivergedState(y, options.divergence_limit); };
  auto fail_divergence = [&](double t, const StateT& y, const char* which) {
    throw model::InputError("", 0, "", DivergenceMessage(t, Mechanical(y), options.divergence_limit, h, which));
  };

  StateT y = y0;
  StateT fine = y0;
  StateT derivative, fine_derivative;
  ErrorEstimate& error = out.error;
  error.computed = options.estimate_error;
  const double richardson = 16.0 / 15.0;
  std::vector<double> coarse_inputs(static_cast<std::size_t>(kBlock * kStages));
  std::vector<double> fine_inputs(options.estimate_error ? static_cast<std::size_t>(2 * kBlock * kStages) : 0);
  std::vector<double> step_roads(static_cast<std::size_t>(kBlock));
  const double half = 0.5 * h;

  for (std::int64_t block_start = 0; block_start < steps; block_start += kBlock) {
    const std::int64_t block_end = std::min(steps, block_start + kBlock);
    // Road at every stage time of the block, outside the per-step loop.
    for (std::int64_t n = block_start; n < block_end; ++n) {
      const double t = static_cast<double>(n) * h;
      const auto i = static_cast<std::size_t>(n - block_start);
      step_roads[i] = road(t);
      for (int s = 0; s < kStages; ++s) {
        coarse_inputs[i * kStages + static_cast<std::size_t>(s)] = s == 0 ? step_roads[i] : road(t + Method::C[s] * h);
      }
      if (options.estimate_error) {
        for (int part = 0; part < 2; ++part) {
          for (int s = 0; s < kStages; ++s) {
            fine_inputs[(2 * i + static_cast<std::size_t>(part)) * kStages + static_cast<std::size_t>(s)] =
                road(t + (part + Method::C[s]) * half);
          }
        }
      }
    }
    for (std::int64_t n = block_start; n < block_end; ++n) {
      const auto i = static_cast<std::size_t>(n - block_start);
      const double t = static_cast<double>(n) * h;
      const StateT before = y;
      RungeKuttaStep<Method>(model, &coarse_inputs[i * kStages], h, y, derivative);
      observe(n, t, step_roads[i], before, derivative);
      if (diverged(y)) fail_divergence(t + h, y, "");
      if (options.estimate_error) {
        RungeKuttaStep<Method>(model, &fine_inputs[2 * i * kStages], half, fine, fine_derivative);
        RungeKuttaStep<Method>(model, &fine_inputs[(2 * i + 1) * kStages], half, fine, fine_derivative);
        if (diverged(fine)) fail_divergence(t + h, fine, " (in the dt/2 error-estimate run)");
        error.x_s = std::max(error.x_s, richardson * std::abs(y[0] - fine[0]));
        error.v_s = std::max(error.v_s, richardson * std::abs(y[1] - fine[1]));
        error.x_u = std::max(error.x_u, richardson * std::abs(y[2] - fine[2]));
        error.v_u = std::max(error.v_u, richardson * std::abs(y[3] - fine[3]));
      }
    }
  }
  {
    const double r = road(options.t_end);
    model(y, r, derivative);
    observe(steps, options.t_end, r, y, derivative);
  }

  observer.Finish(Mechanical(y), options.t_end, steps + 1, out.metrics, out.domains, out.warnings);
  if (options.estimate_error && out.metrics.sprung_displacement_peak > 0) {
    error.x_s_relative = error.x_s / out.metrics.sprung_displacement_peak;
  }
}


}  // namespace

std::string LagStepWarning(const EffectLaws& effects, double h) {
  // RK4 is stable for a lag only while h/tau stays below about 2.78.
  const double tau = effects.ShortestLag();
  if (!(h > 2.5 * tau)) return "";
  return "dt = " + Number(h) + " s exceeds 2.5 times the shortest lag time constant (" + Number(tau) +
         " s): RK4 is near or past its stability limit; use a smaller --dt";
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

  const double requested = options.dt > 0 ? options.dt : DefaultTimeStep(setup.effective, road);
  const StepGrid grid = ChooseStepGrid(options.t_end, requested);
  const std::int64_t steps = grid.steps;
  const double h = grid.h;
  out.dt = h;
  out.steps = steps;
  if (1.0 / h < 400.0) {
    out.warnings.push_back("dt = " + Number(h) + " s samples below 400 Hz: the Wk weighting (band limit "
                           "100 Hz) is approximate; use a smaller --dt for comfort metrics");
  }

  if (setup.effects.any()) {
    if (std::string why = LagStepWarning(setup.effects, h); !why.empty()) out.warnings.push_back(std::move(why));
    const QuarterCarWithEffects model(setup.parameters, setup.effects);
    Run(setup, model, model.InitialState(), road, options, steps, h, out);
  } else {
    const QuarterCar model(setup.parameters);
    Run(setup, model, State{0, 0, 0, 0}, road, options, steps, h, out);
  }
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
