#pragma once
// The 2-DOF quarter car: the state equations the integrator runs.
//
// Coordinates. The state is y = {x_s, v_s, x_u, v_u}: sprung and unsprung
// displacement and velocity, upward positive, measured from static
// equilibrium. The road height r is measured from its level at t = 0.
//
// The laws are functions of their compression (model/force_law.h), so the
// state is mapped onto compressions before any law is evaluated:
//   suspension compression  z  = z0 + (x_u - x_s)     (z0: static deflection)
//   suspension shortening rate  zdot = v_u - v_s
//   tire compression        e  = e0 + (r - x_u)       (e0: static deflection)
// and each law pushes the two ends it joins apart with its force:
//   m_s a_s = F_spring(z) + F_damper(zdot) - m_s g
//   m_u a_u = F_tire(e) - F_spring(z) - F_damper(zdot) - m_u g
// At rest (y = 0, r = 0) both right-hand sides vanish by the choice of z0 and
// e0 (sim/equilibrium.h). Compare the paper's (13)-(18), which evaluate the
// laws on x1 - x2 and x2 - r, the negatives of the compressions, and about zero
// instead of about the static point.
//
// The tire cannot pull: its contact force is max(0, F_tire(e)) while e > 0 and
// zero once the wheel has left the ground (e <= 0), whatever the polynomial
// does there.
//
// The functor is a plain value (three fixed-size laws and a few doubles): it
// is copied into each integrator, evaluated without allocation or virtual
// calls, and is what a batched engine replicates per sweep member.

#include <array>
#include <type_traits>

#include "model/force_law.h"
#include "sim/road_point.h"

namespace qcar::sim {

using State = std::array<double, 4>;
enum StateIndex { kSprungPosition = 0, kSprungVelocity = 1, kUnsprungPosition = 2, kUnsprungVelocity = 3 };

struct QuarterCarParameters {
  double sprung_mass = 0.0;    // kg
  double unsprung_mass = 0.0;  // kg
  double gravity = 9.80665;    // m/s^2
  model::ForceLaw spring;      // N of compression (m)
  model::ForceLaw damper;      // N of shortening rate (m/s)
  model::ForceLaw tire;        // N of compression (m)
  double spring_static_compression = 0.0;  // z0, m
  double tire_static_compression = 0.0;    // e0, m
};

// The forces and law inputs at one state, for outputs and monitoring.
struct QuarterCarForces {
  double spring_compression;   // z, m
  double damper_rate;          // zdot, m/s (shortening positive)
  double tire_compression;     // e, m
  double spring_force;         // N, pushing body and wheel apart
  double damper_force;         // N, pushing body and wheel apart
  double tire_force;           // N, contact force, >= 0
};

class QuarterCar {
 public:
  explicit QuarterCar(const QuarterCarParameters& parameters)
      : p_(parameters),
        inverse_sprung_(1.0 / parameters.sprung_mass),
        inverse_unsprung_(1.0 / parameters.unsprung_mass) {}

  static double ContactForce(const model::ForceLaw& tire, double compression) {
    if (!(compression > 0.0)) return 0.0;
    return ContactFromLaw(compression, tire(compression));
  }
  // The contact rule given the law's value `force` at `compression`, as one
  // select: the branch-free form the batched engine (sim/batch.h) runs per
  // lane. Zero when the wheel is off the ground or the law would pull.
  // T: double, or a vector of lanes (sim/lane_vector.h) with Where.
  template <typename T>
  static T ContactFromLaw(const T& compression, const T& force) {
    if constexpr (std::is_same_v<T, double>) {
      return (compression > 0.0 && force > 0.0) ? force : 0.0;
    } else {
      return Where((compression > T(0.0)) & (force > T(0.0)), force, T(0.0));
    }
  }

  QuarterCarForces Forces(const State& y, double road) const {
    QuarterCarForces f;
    f.spring_compression = p_.spring_static_compression + (y[kUnsprungPosition] - y[kSprungPosition]);
    f.damper_rate = y[kUnsprungVelocity] - y[kSprungVelocity];
    f.tire_compression = p_.tire_static_compression + (road - y[kUnsprungPosition]);
    f.spring_force = p_.spring(f.spring_compression);
    f.damper_force = p_.damper(f.damper_rate);
    f.tire_force = ContactForce(p_.tire, f.tire_compression);
    return f;
  }

  // dy/dt at state y with road height `road`.
  void operator()(const State& y, double road, State& dydt) const {
    const double suspension = p_.spring(p_.spring_static_compression + (y[kUnsprungPosition] - y[kSprungPosition])) +
                              p_.damper(y[kUnsprungVelocity] - y[kSprungVelocity]);
    const double tire = ContactForce(p_.tire, p_.tire_static_compression + (road - y[kUnsprungPosition]));
    dydt[kSprungPosition] = y[kSprungVelocity];
    dydt[kSprungVelocity] = suspension * inverse_sprung_ - p_.gravity;
    dydt[kUnsprungPosition] = y[kUnsprungVelocity];
    dydt[kUnsprungVelocity] = (tire - suspension) * inverse_unsprung_ - p_.gravity;
  }

  // The same at a road point: the 4-state car needs the height alone (the
  // sampled-record driver, sim/sampled_quarter_car.h, passes both to either car).
  void operator()(const State& y, const RoadPoint& road, State& dydt) const { (*this)(y, road.height, dydt); }
  QuarterCarForces Forces(const State& y, const RoadPoint& road) const { return Forces(y, road.height); }

  const QuarterCarParameters& parameters() const { return p_; }

 private:
  QuarterCarParameters p_;
  double inverse_sprung_;
  double inverse_unsprung_;
};

}  // namespace qcar::sim
