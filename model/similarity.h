#pragma once
// Similarity scaling: mapping a component tested on a rig onto a vehicle.
//
// The paper's laws come from one spring, one damper and one tire, none of them
// sized for the vehicles it simulates (its spring carries 408 N at mid-stroke;
// a passenger car corner needs about 2.9 kN). Using such a law as it stands
// puts the vehicle's static point far outside the tested range. Instead the law
// is mapped onto the vehicle by a force scale a and an input scale b,
//
//     F_vehicle(q) = a * F_rig(q / b),
//
// which keeps the *shape* of the law (its nonlinearity relative to its own
// rate and load) and moves its tested domain [lo, hi] to [b lo, b hi].
//
// Springs and tires: pick an operating point x0 inside the tested domain and
// ask that, at the vehicle deflection q0 = b x0, the component carries the
// vehicle's static load W and has the vehicle's nominal rate k:
//     a F(x0) = W            ->  a = W / F(x0)
//     a F'(x0) / b = k       ->  b = a F'(x0) / k = W F'(x0) / (k F(x0))
// Both need F(x0) > 0 and F'(x0) > 0. The vehicle's static deflection is then
// q0 = (W / k) * x0 F'(x0) / F(x0): the linear W/k times the law's own
// "elasticity" at x0 (1 for a law through the origin, any other value for an
// offset law like the paper's).
//
// Dampers: the input is a velocity, which the vehicle does not rescale, so
// b = 1 unless given, and a is chosen for the nominal damping c at the
// operating velocity v0 (by default 0):  a F'(v0) / b = c  ->  a = b c / F'(v0).
//
// The linear law fitted to the same rig data is mapped with the same a and b,
// so that the linear-fit reference is the paper's comparison moved onto the
// same vehicle. All quantities here are SI.

#include <string>

#include "model/force_law.h"

namespace qcar::model {

struct ScaleFactors {
  double force = 1.0;  // a
  double input = 1.0;  // b
};

// a and b for a spring or tire (see above). `rig` is the law as tested (SI,
// compression coordinates), x0 the operating point in the rig's input (SI).
// Throws InputError naming `context` when F(x0) <= 0, F'(x0) <= 0, W <= 0 or
// k <= 0.
ScaleFactors SimilarityForLoadAndRate(const ForceLaw& rig, double x0, double load, double rate,
                                      const std::string& context);

// a (and the given b) for a damper (see above). Throws InputError naming
// `context` when F'(v0) <= 0, c <= 0 or b <= 0.
ScaleFactors SimilarityForRate(const ForceLaw& rig, double v0, double rate, double input_scale,
                               const std::string& context);

}  // namespace qcar::model
