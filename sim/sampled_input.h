#pragma once
// Running a system on a sampled input: what the input is between samples,
// and the loop that steps the system from sample to sample.
//
// A measured input is known only at the samples. The RK engine
// (sim/runge_kutta.h) needs it at every stage time, so it is reconstructed
// between samples by one of three rules, stated in every model file and
// report because a fitted model absorbs the rule it was fitted with:
//   zoh     zero-order hold: u(t) = u_k on [t_k, t_k+1), the staircase a DAC
//           puts out; error O(h) for a smooth input (and half a sample of
//           delay);
//   linear  linear interpolation between samples; error up to h^2 |u''| / 8
//           (1.1 % of the amplitude for a sine at 21 samples per period);
//   cubic   the interpolating cubic B-spline through the samples (Boost.Math
//           cardinal_cubic_b_spline, end slopes by five-point one-sided
//           differences; records shorter than 5 samples fall back to
//           linear); error O(h^4), exact for polynomials up to degree 3: the
//           choice for band-limited excitation (multisines, filtered noise)
//           sampled well above its bandwidth.
// Measured on a lightly damped oscillator driven by a sine at 25 samples
// per period (tests/sim/oscillator_test.cc), the relative error of the
// response is below 2e-4 with the cubic hold, over ten times that with the
// linear one and over ten times that again with the zero-order hold.
// The reconstruction of a record depends only on the record, never on the
// model, so the stage inputs are tabulated once (TabulateStageInputs) and a
// fit evaluates thousands of candidate models against the same table.
//
// Steps. K substeps per sample (h = T / K) keep the integration error of
// fast dynamics small where the sample rate is low: RK4's phase error per
// step on an oscillation of angular frequency w is (w h)^5 / 120, 1.7e-7
// rad at w h = 0.1.

#include <cstddef>
#include <string>
#include <vector>

#include "sim/runge_kutta.h"

namespace qcar::sim {

enum class InputHold { kZeroOrder, kLinear, kCubic };
const char* ToString(InputHold hold);
// "zoh", "linear" or "cubic"; throws std::invalid_argument otherwise.
InputHold ParseInputHold(const std::string& text);

// The input at the stage times c[0..stages) of every substep between the
// samples of u[first .. first + count): entry ((k K + j) stages + i) is the
// input at t_k + (j + c[i]) T / K, for k in [0, count - 1), j in [0, K).
// The cubic rule interpolates through u[first .. first + count) only, so
// a segment's simulation never sees inputs outside it.
std::vector<double> TabulateStageInputs(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold, const double* c, int stages);

template <class Method>
std::vector<double> TabulateStageInputs(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold) {
  return TabulateStageInputs(u, first, count, substeps, hold, Method::C, Method::kStages);
}

// The time derivative of the same reconstruction (units of u per second,
// samples `sample_period` s apart), at the same stage times and in the same
// layout: what a rate-dependent tire effect needs of a measured road. It is
// the reconstruction's own derivative, so height and slope agree: zoh 0 (a
// staircase is level between its jumps, whose impulses are not applied),
// linear the cell's chord (u_k+1 - u_k) / T, cubic the spline's derivative.
std::vector<double> TabulateStageSlopes(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold, const double* c, int stages,
                                        double sample_period);
// The same derivative at the samples themselves, count values: at sample k
// the cell starting there (linear), the last sample its cell's end.
std::vector<double> SampleSlopes(const std::vector<double>& u, std::size_t first, std::size_t count,
                                 InputHold hold, double sample_period);

// Steps `system` over `count` samples of a tabulated input. observe(k, x)
// sees the state at sample k (k = 0 .. count-1, before stepping on) and
// returns false to stop (a diverging run); RunSampled returns whether it got
// through every sample. `x` ends at the last sample reached. The stage
// input is the system's: a double, or a (height, slope) pair for a quarter
// car whose tire effects need the road's slope (sim/sampled_quarter_car.h).
template <class Method, class System, class State, class Observer, class Input>
bool RunSampled(const System& system, const Input* stage_inputs, std::size_t count, int substeps,
                double sample_period, State& x, Observer&& observe) {
  const double h = sample_period / substeps;
  State derivative;
  for (std::size_t k = 0; k < count; ++k) {
    if (!observe(k, static_cast<const State&>(x))) return false;
    if (k + 1 == count) break;
    for (int j = 0; j < substeps; ++j) {
      const Input* inputs = stage_inputs + (k * static_cast<std::size_t>(substeps) + j) * Method::kStages;
      RungeKuttaStep<Method>(system, inputs, h, x, derivative);
    }
  }
  return true;
}

}  // namespace qcar::sim
