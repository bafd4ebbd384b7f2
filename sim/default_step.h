#ifndef QCAR_SIM_DEFAULT_STEP_H_
#define QCAR_SIM_DEFAULT_STEP_H_

// The RK4 step qcar takes when the user gives none. DefaultTimeStep
// (sim/simulator.h) resolves the natural frequencies and the road; a lag
// (lag, polynomial_lag, a lagged scheduling input, or a lag whose input an
// inertance speeds up) is a state of its own that those do not see, and
// explicit RK4 on dy/dt = -y/tau loses stability at h/tau = 2.78. A quarter
// of the shortest lag keeps the step's amplification within 1e-5 of
// exp(-h/tau) (the Taylor remainder (h/tau)^5/120 at 1/4), so a law with a
// fast lag (the Dyke MR damper's 0.16 ms) runs at the default step instead of
// diverging.

#include "sim/road.h"
#include "sim/simulator.h"

namespace qcar::sim {

// DefaultTimeStep, and at most a quarter of setup.effects.ShortestLag(),
// rounded down to 1, 2 or 5 times a power of ten.
double DefaultTimeStep(const QuarterCarSetup& setup, const Road& road);

}  // namespace qcar::sim

#endif  // QCAR_SIM_DEFAULT_STEP_H_
