#pragma once
// The quarter car whose laws carry effects (version-2 component models from
// `qcar identify`): the same mechanics as sim/quarter_car.h, plus the
// effects' internal states (the lag's force, Dahl's z) as extra simulator
// states integrated by the same RK step (sim/runge_kutta.h) together with
// the four mechanical ones.
//
// A separate type, used only when a law has effects, so that the 4-state
// path (QuarterCar, and the batched engine of sim/batch.h) is untouched and
// exactly as fast. The state size is fixed (4 + kMaxEffectStates); slots no
// effect uses have zero derivative and stay at zero. No allocation and no
// virtual call per step: the effect chains are fixed-size values and each
// effect is reached through the registry's compile-time visitor.
//
// Inputs of the effects, compression coordinates:
//   spring: q = z = z0 + x_u - x_s, rate = zdot = v_u - v_s
//   damper: q = zdot; displacement = x_u - x_s, the compression from the
//           static point (assumed to be the rig's displacement zero)
//   tire:   q = e = e0 + r - x_u, rate = edot = rdot - v_u, with the road's
//           slope rdot (sim/road.h): so this car's stage input is a
//           RoadPoint (height, slope), where the 4-state car takes the
//           height alone. Tire damping c edot, a tire's friction or
//           hysteresis, run on that rate.
// The tire contact rule (no pull, no force off the ground) applies to the
// tire's force after its effects, lift_off included.
//
// A damper's acceleration term (model/law_effects.h, LawEffects::
// Acceleration), c times the rate of its velocity: the damper's rate
// is the relative acceleration zddot = a_u - a_s, which the forces decide.
//   kLagged (a lag after it): the damper's force is the lag's state, so the
//     accelerations follow from the state; the damper's chain is then run
//     a second time with that zddot, for the derivatives of its states.
//   kInertance (additive effects and drifts after it): F_d = F0 + b zddot,
//     F0 the chain at zddot = 0 and b with the drifts' factor, so
//       (m_s + b) a_s - b a_u       = F_spring + F0 - m_s g
//       -b a_s + (m_u + b) a_u      = F_tire - F_spring - F0 - m_u g,
//     solved per stage (det = m_s m_u + b (m_s + m_u) > 0, checked when
//     the car is built, sim/simulator.cc).

#include <algorithm>
#include <array>
#include <limits>
#include <memory>

#include "model/law_effects.h"
#include "sim/quarter_car.h"
#include "sim/road.h"

namespace qcar::sim {

inline constexpr int kMaxEffectStates = 4;  // all three laws together
using EffectState = std::array<double, 4 + kMaxEffectStates>;

// The effect chains of the three laws and where their states sit in
// EffectState (after the four mechanical states).
//
// Scheduled laws. A law whose effects depend on a scheduling input s(t)
// (sim/road.h, ScheduleSignal) needs the time at every RK stage, which the
// step does not pass (its input is the road). The time is therefore
// carried as one more state, the clock, with dt/dt = 1 and t(0) = 0: RK4
// integrates it exactly (to rounding), so each stage sees s at its own time,
// in the dt and the dt/2 runs alike. The clock takes the slot after the
// effect states; a run without a schedule has none.
//
// A lagged scheduling input (version-7 files, model/component_model.h,
// ScheduleLag): the law's scheduled terms see u, tau du/dt = s(t) - u, not
// s(t). u is one more state (after the clock), integrated by the same RK
// step with s read at each stage's time, from u(0) = s(0) -- the rest the
// statics assume, and what `qcar identify` starts the lag at (u = s at a
// segment start), so the file's law is run as it was fitted.
struct ScheduledInput {
  std::shared_ptr<const ScheduleSignal> signal;  // null: the law is not scheduled
  double lag = 0;                                // tau (s) of a lagged input; 0 without a lag
  int lag_offset = -1;                           // u's slot, or -1 without a lag

  explicit operator bool() const { return signal != nullptr; }
  bool lagged() const { return signal && lag > 0; }
  // The value the law's scheduled terms see at state y and time t; a lagged
  // input also writes du/dt to `derivative`.
  template <class State>
  double At(const State& y, double t, State& derivative) const {
    if (!signal) return 0.0;
    const double s = signal->At(t);
    if (lag_offset < 0) return s;
    const double u = y[static_cast<std::size_t>(lag_offset)];
    derivative[static_cast<std::size_t>(lag_offset)] = (s - u) / lag;
    return u;
  }
};

struct EffectLaws {
  model::LawEffects spring, damper, tire;
  int spring_offset = 4, damper_offset = 4, tire_offset = 4;
  // The scheduling inputs of the scheduled laws (null signals for the others).
  ScheduledInput spring_schedule, damper_schedule, tire_schedule;
  int clock_offset = -1;  // the clock's slot, or -1 without a schedule
  // 1 + b / mu (mu = m_s m_u / (m_s + m_u)) at its largest over the damper's
  // schedule, for a damper whose acceleration term a lag follows: the lag
  // then relaxes that much faster (tau / (1 + b / mu)), which ShortestLag
  // counts. 1 otherwise.
  double damper_lag_speedup = 1;

  bool any() const { return !spring.empty() || !damper.empty() || !tire.empty(); }
  bool scheduled() const { return spring_schedule || damper_schedule || tire_schedule; }
  int lagged_inputs() const {
    return int{spring_schedule.lagged()} + int{damper_schedule.lagged()} + int{tire_schedule.lagged()};
  }
  int state_count() const {
    return spring.state_count() + damper.state_count() + tire.state_count() + (scheduled() ? 1 : 0) +
           lagged_inputs();
  }
  // The shortest lag time constant of the three laws (lag or polynomial_lag)
  // and their scheduling inputs (infinity without one): an explicit step
  // must stay well below it.
  double ShortestLag() const {
    double tau = std::numeric_limits<double>::infinity();
    for (const model::LawEffects* law : {&spring, &damper, &tire}) {
      const double speedup = law == &damper ? damper_lag_speedup : 1.0;
      for (int i = 0; i < law->count(); ++i) {
        if (model::effects::IsLagEffect(law->effect(i).type)) {
          tau = std::min(tau, law->effect(i).parameters[0] / speedup);
        }
      }
    }
    for (const ScheduledInput* input : {&spring_schedule, &damper_schedule, &tire_schedule}) {
      if (input->lagged()) tau = std::min(tau, input->lag);
    }
    return tau;
  }
  // Places the state blocks; false when they do not fit in kMaxEffectStates.
  bool Place() {
    spring_offset = 4;
    damper_offset = spring_offset + spring.state_count();
    tire_offset = damper_offset + damper.state_count();
    clock_offset = scheduled() ? tire_offset + tire.state_count() : -1;
    int next = clock_offset + 1;
    for (ScheduledInput* input : {&spring_schedule, &damper_schedule, &tire_schedule}) {
      input->lag_offset = input->lagged() ? next++ : -1;
    }
    return state_count() <= kMaxEffectStates;
  }
};

// A law with its effects at rest: F(q) = chain at rate 0, states at rest.
// What static equilibrium and the tangent-linear model use. The slope is a
// central difference (the effects have no analytic derivative here); the
// domain is the polynomial's.
class StaticLaw {
 public:
  StaticLaw(const model::ForceLaw& law, const model::LawEffects& effects) : law_(law), effects_(effects) {}
  double operator()(double q) const { return effects_.StaticForce(law_(q), q); }
  double Slope(double q) const {
    if (effects_.empty()) return law_.Slope(q);
    const double h = 1e-6 * (law_.bounded() ? std::max(law_.upper() - law_.lower(), 1e-6) : 1.0);
    return ((*this)(q + h) - (*this)(q - h)) / (2 * h);
  }
  bool bounded() const { return law_.bounded(); }
  double lower() const { return law_.lower(); }
  double upper() const { return law_.upper(); }

 private:
  const model::ForceLaw& law_;
  const model::LawEffects& effects_;
};

class QuarterCarWithEffects {
 public:
  QuarterCarWithEffects(const QuarterCarParameters& parameters, const EffectLaws& effects)
      : p_(parameters),
        e_(effects),
        inverse_sprung_(1.0 / parameters.sprung_mass),
        inverse_unsprung_(1.0 / parameters.unsprung_mass) {}

  // The mechanical forces; `derivative` (may be the caller's dydt) receives
  // the effect states' derivatives. A damper's acceleration term is taken at
  // zddot = 0 here (Derivative completes it); `damper_motion`, when given,
  // receives the damper's motion.
  QuarterCarForces Forces(const EffectState& y, const RoadPoint& road, EffectState& derivative,
                          model::LawMotion* damper_motion = nullptr) const {
    QuarterCarForces f;
    f.spring_compression = p_.spring_static_compression + (y[kUnsprungPosition] - y[kSprungPosition]);
    f.damper_rate = y[kUnsprungVelocity] - y[kSprungVelocity];
    f.tire_compression = p_.tire_static_compression + (road.height - y[kUnsprungPosition]);
    const double tire_rate = road.slope - y[kUnsprungVelocity];
    for (int i = 4; i < 4 + kMaxEffectStates; ++i) derivative[static_cast<std::size_t>(i)] = 0.0;
    const double* state = y.data();
    double* d = derivative.data();
    double t = 0;
    if (e_.clock_offset >= 0) {
      t = y[static_cast<std::size_t>(e_.clock_offset)];
      derivative[static_cast<std::size_t>(e_.clock_offset)] = 1.0;
    }
    model::LawMotion spring{f.spring_compression, f.damper_rate, 0.0, e_.spring_schedule.At(y, t, derivative)};
    f.spring_force = e_.spring.Force(p_.spring(f.spring_compression), spring, state + e_.spring_offset,
                                     d + e_.spring_offset);
    model::LawMotion damper{f.damper_rate, 0.0, y[kUnsprungPosition] - y[kSprungPosition],
                            e_.damper_schedule.At(y, t, derivative)};
    f.damper_force = e_.damper.Force(p_.damper(f.damper_rate), damper, state + e_.damper_offset,
                                     d + e_.damper_offset);
    if (damper_motion) *damper_motion = damper;
    model::LawMotion tire{f.tire_compression, tire_rate, 0.0, e_.tire_schedule.At(y, t, derivative)};
    const double tire_law = e_.tire.Force(p_.tire(f.tire_compression), tire, state + e_.tire_offset,
                                          d + e_.tire_offset);
    f.tire_force = QuarterCar::ContactFromLaw(f.tire_compression, tire_law);
    return f;
  }

  // dy/dt at state y on the road point `road`, and the forces there (the
  // damper's with its acceleration term).
  QuarterCarForces Derivative(const EffectState& y, const RoadPoint& road, EffectState& dydt) const {
    using Acceleration = model::LawEffects::Acceleration;
    model::LawMotion damper;
    QuarterCarForces f = Forces(y, road, dydt, &damper);
    dydt[kSprungPosition] = y[kSprungVelocity];
    dydt[kUnsprungPosition] = y[kUnsprungVelocity];
    if (e_.damper.acceleration() == Acceleration::kInertance) {
      const double b = e_.damper.Inertance(damper.schedule);
      const double ms = p_.sprung_mass, mu = p_.unsprung_mass;
      const double body = f.spring_force + f.damper_force - ms * p_.gravity;
      const double wheel = f.tire_force - f.spring_force - f.damper_force - mu * p_.gravity;
      const double det = ms * mu + b * (ms + mu);
      dydt[kSprungVelocity] = ((mu + b) * body + b * wheel) / det;
      dydt[kUnsprungVelocity] = (b * body + (ms + b) * wheel) / det;
      f.damper_force += b * (dydt[kUnsprungVelocity] - dydt[kSprungVelocity]);
      return f;
    }
    const double suspension = f.spring_force + f.damper_force;
    dydt[kSprungVelocity] = suspension * inverse_sprung_ - p_.gravity;
    dydt[kUnsprungVelocity] = (f.tire_force - suspension) * inverse_unsprung_ - p_.gravity;
    if (e_.damper.acceleration() == Acceleration::kLagged) {
      damper.rate = dydt[kUnsprungVelocity] - dydt[kSprungVelocity];
      (void)e_.damper.Force(p_.damper(damper.q), damper, y.data() + e_.damper_offset, dydt.data() + e_.damper_offset);
    }
    return f;
  }
  // dy/dt at state y on the road point `road`.
  void operator()(const EffectState& y, const RoadPoint& road, EffectState& dydt) const { Derivative(y, road, dydt); }

  // Static equilibrium: mechanical states 0, each effect at its rest state
  // (lag F = F_in, Dahl z = 0) at the static compressions, a scheduled law
  // at s(0), the clock at 0, a lagged scheduling input at u(0) = s(0).
  EffectState InitialState() const {
    EffectState y{};
    for (const ScheduledInput* input : {&e_.spring_schedule, &e_.damper_schedule, &e_.tire_schedule}) {
      if (input->lagged()) y[static_cast<std::size_t>(input->lag_offset)] = input->signal->At(0.0);
    }
    e_.spring.StaticForce(p_.spring(p_.spring_static_compression), p_.spring_static_compression,
                          y.data() + e_.spring_offset);
    e_.damper.StaticForce(p_.damper(0.0), 0.0, y.data() + e_.damper_offset);
    e_.tire.StaticForce(p_.tire(p_.tire_static_compression), p_.tire_static_compression,
                        y.data() + e_.tire_offset);
    return y;
  }

  const QuarterCarParameters& parameters() const { return p_; }
  const EffectLaws& effects() const { return e_; }

 private:
  QuarterCarParameters p_;
  EffectLaws e_;
  double inverse_sprung_;
  double inverse_unsprung_;
};

// The forces of either car at state y (an observer's view; the effect
// states' derivatives are discarded). A damper's inertance is part of its
// force, which needs the accelerations: the whole derivative is evaluated.
template <class Input>
QuarterCarForces ForcesOf(const QuarterCar& car, const State& y, const Input& road) {
  return car.Forces(y, road);
}
inline QuarterCarForces ForcesOf(const QuarterCarWithEffects& car, const EffectState& y, const RoadPoint& road) {
  EffectState scratch;
  if (car.effects().damper.acceleration() == model::LawEffects::Acceleration::kInertance) {
    return car.Derivative(y, road, scratch);
  }
  return car.Forces(y, road, scratch);
}

// What each car takes from a road at time t, for the drivers that serve
// both (sim/simulator.cc, StepAcrossJump): the height, or the height and
// its slope. The slope is evaluated only when a tire effect reads it (else
// 0, never read), so that cars whose effects do not need it pay nothing.
// LeftInputAt is the same on the road's left limit (an ideal step's level
// before its jump; its slope is 0 on either side).
inline double RoadInputAt(const QuarterCar&, const Road& road, double t) { return road(t); }
inline RoadPoint RoadInputAt(const QuarterCarWithEffects& car, const Road& road, double t) {
  return {road(t), car.effects().tire.reads_rate() ? road.Slope(t) : 0.0};
}
inline double LeftInputAt(const QuarterCar&, const Road& road, double t) { return road.LeftLimit(t); }
inline RoadPoint LeftInputAt(const QuarterCarWithEffects& car, const Road& road, double t) {
  return {road.LeftLimit(t), car.effects().tire.reads_rate() ? road.Slope(t) : 0.0};
}
inline double HeightOf(double road) { return road; }
inline double HeightOf(const RoadPoint& road) { return road.height; }

}  // namespace qcar::sim
