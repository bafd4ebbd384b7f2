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
//
// The road is given as RoadPoints, height and slope (SampledRoadInputs below): a
// tire effect that needs the tire's deflection rate (tire damping) reads the
// slope; the slope is the derivative of the same reconstruction as the
// height (sim/sampled_input.h, TabulateStageSlopes), so the two agree.

#include <cmath>
#include <cstddef>
#include <vector>

#include "sim/quarter_car.h"
#include "sim/quarter_car_effects.h"
#include "sim/runge_kutta.h"
#include "sim/sampled_input.h"
#include "sim/simulator.h"

namespace qcar::sim {

// A record's road as the quarter car takes it: (height, slope) at every stage
// time of every substep (RunSampled's layout), and at every sample (what the
// observer's forces are evaluated at: the sample itself and its slope).
struct SampledRoadInputs {
  std::vector<RoadPoint> stages, samples;
};

// Tabulates samples u[first .. first + count) of a road sampled every
// `sample_period` s, reconstructed by `hold`, for `substeps` RK4 steps per
// sample. Done once per record: every model simulated on it shares the table.
inline SampledRoadInputs TabulateRoadInputs(const std::vector<double>& u, std::size_t first, std::size_t count,
                                       int substeps, InputHold hold, double sample_period) {
  using Method = ClassicRk4;
  const std::vector<double> heights = TabulateStageInputs<Method>(u, first, count, substeps, hold);
  const std::vector<double> slopes =
      TabulateStageSlopes(u, first, count, substeps, hold, Method::C, Method::kStages, sample_period);
  const std::vector<double> sample_slopes = SampleSlopes(u, first, count, hold, sample_period);
  SampledRoadInputs out;
  out.stages.resize(heights.size());
  for (std::size_t i = 0; i < heights.size(); ++i) out.stages[i] = {heights[i], slopes[i]};
  out.samples.resize(count);
  for (std::size_t k = 0; k < count; ++k) out.samples[k] = {u[first + k], sample_slopes[k]};
  return out;
}

template <class Observer>
bool RunQuarterCarSampled(const QuarterCarSetup& setup, const RoadPoint* stage_inputs, const RoadPoint* road,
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
