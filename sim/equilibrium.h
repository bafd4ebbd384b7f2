#pragma once
// Static equilibrium under gravity, and the small-signal parameters there.
//
// At rest the wheel carries the whole corner and the suspension the body:
//   F_tire(e0)                 = (m_s + m_u) g
//   F_spring(z0) + F_damper(0) = m_s g
// (a damper may push at rest: the paper's does, by 190 N on the rig). The two
// equations are decoupled, so each is solved on its own by a safeguarded
// Newton iteration (Newton steps kept inside a bracket, bisection when a step
// would leave it). The bracket is the first interval, scanning the law's
// domain from its lower end, where F - load changes sign with F increasing:
// the stable static point of a stiffening law. When the domain holds no
// solution the search widens to ten domain widths on each side and the result
// is flagged as outside the domain.

#include <array>
#include <string>

#include "sim/quarter_car.h"
#include "sim/quarter_car_effects.h"

namespace qcar::sim {

struct EquilibriumOptions {
  int max_iterations = 200;
  double relative_tolerance = 1e-13;  // on the force residual, relative to the load
};

struct StaticEquilibrium {
  double spring_compression = 0.0;  // z0, m
  double tire_compression = 0.0;    // e0, m
  double spring_force = 0.0;        // N at z0
  double damper_force = 0.0;        // N at rest
  double tire_force = 0.0;          // N at e0
  int iterations = 0;               // Newton iterations, both equations
  bool spring_inside_domain = true;
  bool tire_inside_domain = true;
};

// Solves for z0 and e0 with the laws of `parameters` (their static
// compressions are ignored). Throws InputError when a law has no stable
// solution within reach (e.g. a spring that never carries the load).
StaticEquilibrium SolveStaticEquilibrium(const QuarterCarParameters& parameters,
                                         const EquilibriumOptions& options = {});

// The same with the laws' effects (sim/quarter_car_effects.h): each law's
// force at rest is its polynomial plus its effects' static contributions,
// with every rate zero and every stateful effect at rest (lag F = F_in,
// Dahl z = 0; drift as at the start of the test). Equal to the overload
// above when there are no effects.
StaticEquilibrium SolveStaticEquilibrium(const QuarterCarParameters& parameters, const EffectLaws& effects,
                                         const EquilibriumOptions& options = {});

// The linear quarter car that has the same small-signal behaviour at rest.
struct EffectiveParameters {
  double ms = 0.0, mus = 0.0;  // kg
  double ks = 0.0;             // N/m, dF_spring/dz at z0
  double cs = 0.0;             // N*s/m, dF_damper/dzdot at rest
  double kt = 0.0;             // N/m, dF_tire/de at e0
  std::array<double, 2> natural_frequencies_hz{0, 0};  // undamped, ascending
};
EffectiveParameters Linearize(const QuarterCarParameters& parameters);
// With effects: ks and kt are slopes of the static laws (StaticLaw); cs is
// the damper polynomial's slope at rest (the effects' velocity dependence,
// friction and hysteresis, has no small-signal slope worth the name).
EffectiveParameters Linearize(const QuarterCarParameters& parameters, const EffectLaws& effects);

// Undamped natural frequencies (Hz) of a linear quarter car, ascending.
std::array<double, 2> NaturalFrequencies(double ms, double mus, double ks, double kt);

}  // namespace qcar::sim
