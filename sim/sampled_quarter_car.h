#pragma once
// The quarter car driven by a sampled road (a rig's measured post motion):
// the simulator's own systems (sim/quarter_car.h, and sim/quarter_car_effects.h
// when a law has effects) stepped by the sampled-input loop of
// sim/sampled_input.h, so the road between samples follows that header's
// stated reconstruction (tabulated once per record) instead of a Road.
// What the rig identification (fit/rig_identify.h) simulates thousands of
// times: no metrics, no time-series columns, just the state at each sample.
//
// Starts at static equilibrium (the setup's, every effect at rest) with the
// road's samples measured from that level. observe(k, y, dydt, forces) sees
// sample k; a run whose displacement leaves `divergence_limit` (m) or stops
// being finite ends early and returns false.

#include <cmath>
#include <cstddef>

#include "sim/quarter_car.h"
#include "sim/quarter_car_effects.h"
#include "sim/runge_kutta.h"
#include "sim/sampled_input.h"
#include "sim/simulator.h"

namespace qcar::sim {

template <class Observer>
bool RunQuarterCarSampled(const QuarterCarSetup& setup, const double* stage_inputs, const double* road,
                          std::size_t count, int substeps, double sample_period, double divergence_limit,
                          Observer&& observe) {
  const auto run = [&](const auto& system, auto y) {
    using StateT = decltype(y);
    return RunSampled<ClassicRk4>(system, stage_inputs, count, substeps, sample_period, y,
                                  [&](std::size_t k, const StateT& x) {
                                    StateT dydt;
                                    system(x, road[k], dydt);
                                    if (!(std::abs(x[kSprungPosition]) < divergence_limit) ||
                                        !(std::abs(x[kUnsprungPosition]) < divergence_limit)) {
                                      return false;
                                    }
                                    observe(k, x, dydt, ForcesOf(system, x, road[k]));
                                    return true;
                                  });
  };
  if (setup.effects.any()) {
    const QuarterCarWithEffects system(setup.parameters, setup.effects);
    return run(system, system.InitialState());
  }
  return run(QuarterCar(setup.parameters), State{});
}

}  // namespace qcar::sim
