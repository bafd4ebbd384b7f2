#pragma once
// The oscillator (sim/oscillator.h) as a fit sees it: which terms it has, and
// how one flat, normalized parameter vector theta maps onto them.
//
// Scale-free parametrization. The fit never sees a coefficient in volts or
// metres: with Y the output's scale (its standard deviation on the training
// rows), U the equation's force scale (the input's) and T a time scale (the
// linear model's 1 / omega_0), each coefficient is theta times its natural
// unit,
//   m = theta_m U T^2 / Y,  f0 = theta_0 U,  s_k = theta U / Y^k,
//   d_k = theta U / (Y / T)^k,
// so every theta is of order one whatever the units of the data (the
// Silverbox in volts, a rig in newtons and metres, or millimetres). Effect
// parameters are SI, kept inside the boxes their headers give; the initial
// states are normalized by Y, Y / T and U (Dahl's z is already of order one).
//
// Mass and gain. m, b and the polynomials can be scaled together without
// changing the output, so one is fixed: by default b = 1 (the equation is in
// the input's unit and m is the mass when u is a force); with `fixed_mass`
// (kg, the output a length) m is held and b fitted (a force sensor's gain).
//
// The Structure interface (what the simulation-error engine,
// fit/simulation_error.h, needs of any structure; the quarter car on a rig is
// the next one): ParameterCount, StateCount, Describe, StateScales,
// InitialStateGuess, Simulate and EquationResiduals, all on theta.

#include <cmath>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/system_record.h"
#include "sim/oscillator.h"
#include "sim/sampled_input.h"

namespace qcar::fit {

struct OscillatorScales {
  double output = 1;  // Y, output SI
  double input = 1;   // the input's scale, input SI
  double force = 1;   // U, equation unit SI (= input when b = 1; m Y / T^2 with a fixed mass)
  double time = 1;    // T, s
};

// One entry of theta: its name, its unit (SI), what it is multiplied by to
// give the SI value, and the box the fit keeps it in (theta space).
struct ParameterInfo {
  std::string name;
  std::string unit;
  double scale = 1;
  double lower = -HUGE_VAL, upper = HUGE_VAL;
};

// The oscillator's effects: the library's additive and filter-stage effects,
// except those a polynomial term already is (rate_dependence is F_d's linear
// term) and those that need a velocity input (position_dependence).
bool OscillatorAllowsEffect(int kind);

struct OscillatorStructure {
  int spring_degree = 1;
  int damper_degree = 1;
  std::vector<EffectInstance> effects;  // in stage order (AddEffect keeps it), the order of theta and states
  double fixed_mass = 0;                // > 0: m held at this (kg), b fitted
  OscillatorScales scales;
  std::string output_unit = "m";        // SI symbols, for Describe
  std::string force_unit = "N";
  std::string input_unit = "N";

  bool mass_fitted() const { return !(fixed_mass > 0); }
  // Inserts an effect after the last one of the same or an earlier stage and
  // returns its position (so theta, states and the law agree on the order).
  int AddEffect(const EffectInstance& effect);
  int Find(int kind) const;  // position in effects, or -1
  int ParameterCount() const;
  int EffectOffset(int effect) const;  // first theta of effects[effect]
  int EffectStateCount() const;        // states the effects add
  int StateCount() const { return 2 + EffectStateCount(); }
  std::vector<ParameterInfo> Describe() const;
  // theta <-> SI values (Describe's scales).
  std::vector<double> ToSi(const std::vector<double>& theta) const;
  std::vector<double> FromSi(const std::vector<double>& si) const;
  // SI per unit of initial-state parameter: Y, Y / T, then per effect state.
  std::vector<double> StateScales() const;
  std::string StructureName() const { return "oscillator"; }

  // The law for theta (values of any scalar).
  template <typename T>
  sim::OscillatorLaw<T> Law(const T* theta) const;

  // The compact initial state (normalized, StateCount values) of a segment
  // starting at y0 with rate v0: the effects at rest there.
  std::vector<double> InitialStateGuess(const std::vector<double>& theta, double y0, double v0) const;

  // Simulates `count` samples from the normalized initial state x0, the
  // inputs tabulated for RK4 (sim/sampled_input.h). out(k, y_k) receives the
  // simulated output at each sample and returns false to stop; x_end (if
  // not null) receives the normalized state at the last sample. Returns
  // false when stopped or when a state is not finite.
  template <typename T, typename Out>
  bool Simulate(const T* theta, const T* x0, const double* stage_inputs, int count, int substeps,
                double sample_period, Out&& out, T* x_end) const;

  // Equation-error residuals, in units of U: e_k = m a_k + R(y_k, v_k, z_k)
  // - b u_k - f0 for k in [0, count), with the measured output y, its rate
  // v and acceleration a; the effects' states z are integrated along the
  // measured motion (RK4, `substeps` per sample, y and v linear in between)
  // from rest. Returns false when a state is not finite.
  template <typename T>
  bool EquationResiduals(const T* theta, const double* y, const double* v, const double* a, const double* u,
                         int count, int substeps, double sample_period, T* residuals) const;
};

// ------------------------------------------------------------ templates

template <typename T>
sim::OscillatorLaw<T> OscillatorStructure::Law(const T* theta) const {
  sim::OscillatorLaw<T> law;
  const double Y = scales.output, U = scales.force, tau = scales.time;
  if (mass_fitted()) {
    law.mass = theta[0] * (U * tau * tau / Y);
    law.gain = T(1.0);
  } else {
    law.mass = T(fixed_mass);
    law.gain = theta[0] * (U / scales.input);
  }
  law.offset = theta[1] * U;
  law.spring_degree = spring_degree;
  law.damper_degree = damper_degree;
  int i = 2;
  for (int k = 1; k <= spring_degree; ++k) law.spring[static_cast<std::size_t>(k - 1)] = theta[i++] * (U / std::pow(Y, k));
  for (int k = 1; k <= damper_degree; ++k) {
    law.damper[static_cast<std::size_t>(k - 1)] = theta[i++] * (U / std::pow(Y / tau, k));
  }
  for (const EffectInstance& e : effects) {
    const std::vector<double> settings = e.SettingValues();
    law.AddEffect(e.kind, settings.data(), static_cast<int>(settings.size()), theta + i,
                  static_cast<int>(e.parameters.size()));
    i += static_cast<int>(e.parameters.size());
  }
  law.SortByStage();
  return law;
}

namespace internal {

// The law's states (Oscillator<T, N>, padded) from the structure's compact
// normalized ones, and back. The law places effect states in stage order;
// the compact vector follows the same order.
template <typename T, std::size_t N>
std::array<T, N> PadState(const T* x0, const std::vector<double>& scales) {
  std::array<T, N> x{};
  for (std::size_t i = 0; i < scales.size(); ++i) x[i] = x0[i] * scales[i];
  return x;
}

template <typename T>
bool Finite(const T& v) {
  return std::isfinite(ScalarValue(v));
}

}  // namespace internal

template <typename T, typename Out>
bool OscillatorStructure::Simulate(const T* theta, const T* x0, const double* stage_inputs, int count, int substeps,
                                   double sample_period, Out&& out, T* x_end) const {
  const sim::OscillatorLaw<T> law = Law(theta);
  const std::vector<double> state_scales = StateScales();
  return sim::WithOscillatorStateSize(law, [&](auto size) {
    constexpr std::size_t N = decltype(size)::value;
    const sim::Oscillator<T, N> system(law);
    std::array<T, N> x = internal::PadState<T, N>(x0, state_scales);
    const bool ok = sim::RunSampled<sim::ClassicRk4>(
        system, stage_inputs, static_cast<std::size_t>(count), substeps, sample_period, x,
        [&](std::size_t k, const std::array<T, N>& state) {
          for (std::size_t j = 0; j < state_scales.size(); ++j) {
            if (!internal::Finite(state[j])) return false;
          }
          return out(static_cast<int>(k), state[0]);
        });
    if (x_end) {
      for (std::size_t j = 0; j < state_scales.size(); ++j) x_end[j] = x[j] / state_scales[j];
    }
    return ok;
  });
}

template <typename T>
bool OscillatorStructure::EquationResiduals(const T* theta, const double* y, const double* v, const double* a,
                                            const double* u, int count, int substeps, double sample_period,
                                            T* residuals) const {
  const sim::OscillatorLaw<T> law = Law(theta);
  const double U = scales.force;
  return sim::WithOscillatorStateSize(law, [&](auto size) {
    constexpr std::size_t N = decltype(size)::value;
    const sim::Oscillator<T, N> system(law);
    // The effect states driven by the measured motion: the oscillator's own
    // right-hand side with y and v taken from the record.
    struct Motion {
      double y, v;
    };
    const auto driven = [&](const std::array<T, N>& x, const Motion& m, std::array<T, N>& dxdt) {
      for (std::size_t i = 0; i < N; ++i) dxdt[i] = T(0.0);
      if constexpr (N > 2) system.RestoringForce(T(m.y), T(m.v), x.data() + 2, dxdt.data() + 2);
    };
    std::array<T, N> x = system.RestState(T(y[0]), T(v[0]));
    std::array<T, N> derivative;
    const double h = sample_period / substeps;
    for (int k = 0; k < count; ++k) {
      if (k > 0 && law.effect_states > 0) {
        for (int j = 0; j < substeps; ++j) {
          Motion stages[sim::ClassicRk4::kStages];
          for (int i = 0; i < sim::ClassicRk4::kStages; ++i) {
            const double f = (j + sim::ClassicRk4::C[i]) / substeps;
            stages[i] = {y[k - 1] + f * (y[k] - y[k - 1]), v[k - 1] + f * (v[k] - v[k - 1])};
          }
          sim::RungeKuttaStep<sim::ClassicRk4>(driven, stages, h, x, derivative);
        }
      }
      std::array<T, N> unused;
      const T restoring = system.RestoringForce(T(y[k]), T(v[k]), N > 2 ? x.data() + 2 : nullptr,
                                                N > 2 ? unused.data() + 2 : nullptr);
      residuals[k] = (law.mass * a[k] + restoring - law.gain * u[k] - law.offset) / U;
      if (!internal::Finite(residuals[k])) return false;
    }
    return true;
  });
}

}  // namespace qcar::fit
