#pragma once
// A generic explicit Runge-Kutta step driven by a Butcher tableau.
//
// A method is a type holding its tableau as constexpr data (the style of
// Boost.Odeint's explicit_generic_rk): kStages, kOrder, A (strictly lower
// triangular), B and C. The step is unrolled at compile time over the stages,
// and a term whose coefficient is zero is dropped with `if constexpr`, so that
// classic RK4 compiles to the same arithmetic as a hand-written RK4 (IEEE
// arithmetic would not let the compiler drop 0 * k by itself). There is no
// allocation and no virtual call: the system is any function object
//
//     void system(const State& y, double input, State& dydt) const
//
// where `input` is the exogenous signal (the road height) at the stage time,
// supplied by the caller in `stage_inputs[0 .. kStages)`. The state and input
// types are the caller's: a batched engine (sim/batch.h) runs the same step on
// an array holding many systems' states side by side, with one input per
// system, so that RK4 is written once for both paths. Keeping the road out
// of the system lets a driver tabulate it once per block of steps, and lets a
// batched engine share one road sample across many systems.
//
// The scalar type is the caller's too: std::array<T, N> with T = double for
// simulation, or an automatic-differentiation type (ceres::Jet) when the
// system identification (fit/system_fit.h) differentiates a simulated output
// exactly with respect to the model's parameters. Differentiating the step
// itself gives the exact derivative of the discrete solution, which is what a
// least-squares fit of that solution needs.

#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>

namespace qcar::sim {

// Classic fourth-order Runge-Kutta (Kutta 1901): the method the design asks for.
struct ClassicRk4 {
  static constexpr int kStages = 4;
  static constexpr int kOrder = 4;
  static constexpr const char* kName = "rk4";
  static constexpr double A[4][4] = {
      {0, 0, 0, 0}, {0.5, 0, 0, 0}, {0, 0.5, 0, 0}, {0, 0, 1, 0}};
  static constexpr double B[4] = {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6};
  static constexpr double C[4] = {0, 0.5, 0.5, 1};
};

// Kutta's 3/8 rule, another fourth-order method (used by the tests to show the
// engine is generic).
struct ThreeEighthsRk4 {
  static constexpr int kStages = 4;
  static constexpr int kOrder = 4;
  static constexpr const char* kName = "rk4-3/8";
  static constexpr double A[4][4] = {
      {0, 0, 0, 0}, {1.0 / 3, 0, 0, 0}, {-1.0 / 3, 1, 0, 0}, {1, -1, 1, 0}};
  static constexpr double B[4] = {1.0 / 8, 3.0 / 8, 3.0 / 8, 1.0 / 8};
  static constexpr double C[4] = {0, 1.0 / 3, 2.0 / 3, 1};
};

// Kutta's third-order method.
struct KuttaRk3 {
  static constexpr int kStages = 3;
  static constexpr int kOrder = 3;
  static constexpr const char* kName = "rk3";
  static constexpr double A[3][3] = {{0, 0, 0}, {0.5, 0, 0}, {-1, 2, 0}};
  static constexpr double B[3] = {1.0 / 6, 2.0 / 3, 1.0 / 6};
  static constexpr double C[3] = {0, 0.5, 1};
};

// Heun's second-order method (explicit trapezoid).
struct HeunRk2 {
  static constexpr int kStages = 2;
  static constexpr int kOrder = 2;
  static constexpr const char* kName = "heun";
  static constexpr double A[2][2] = {{0, 0}, {1, 0}};
  static constexpr double B[2] = {0.5, 0.5};
  static constexpr double C[2] = {0, 1};
};

namespace internal {

template <class T, std::size_t N>
using Stages = std::array<T, N>;

// acc += A[I][J] k[J], compiled away when the coefficient is zero.
template <class Method, std::size_t I, std::size_t J, class T, std::size_t N, std::size_t S>
inline void AddStageTerm(const std::array<Stages<T, N>, S>& k, Stages<T, N>& acc) {
  if constexpr (Method::A[I][J] != 0.0) {
    for (std::size_t n = 0; n < N; ++n) acc[n] += Method::A[I][J] * k[J][n];
  }
}

// Evaluates stage I: k[I] = f(y + h sum_{j<I} A[I][j] k[j], input[I]).
// kFirstGiven: k[0] = f(y) is the caller's already.
template <class Method, bool kFirstGiven, std::size_t I, class T, std::size_t N, std::size_t S, class System,
          class Input, std::size_t... J>
inline void Stage(const System& system, const Input* stage_inputs, double h, const Stages<T, N>& y,
                  std::array<Stages<T, N>, S>& k, std::index_sequence<J...>) {
  if constexpr (I == 0) {
    if constexpr (!kFirstGiven) system(y, stage_inputs[0], k[0]);
  } else {
    Stages<T, N> acc{};
    (AddStageTerm<Method, I, J>(k, acc), ...);
    Stages<T, N> stage;
    for (std::size_t n = 0; n < N; ++n) stage[n] = y[n] + h * acc[n];
    system(stage, stage_inputs[I], k[I]);
  }
}

template <class Method, bool kFirstGiven, class T, std::size_t N, std::size_t S, class System, class Input,
          std::size_t... I>
inline void AllStages(const System& system, const Input* stage_inputs, double h, const Stages<T, N>& y,
                      std::array<Stages<T, N>, S>& k, std::index_sequence<I...>) {
  (Stage<Method, kFirstGiven, I>(system, stage_inputs, h, y, k, std::make_index_sequence<I>{}), ...);
}

// y += h sum_i B[i] k[i].
template <class Method, class T, std::size_t N, std::size_t S, std::size_t... I>
inline void Combine(const std::array<Stages<T, N>, S>& k, double h, Stages<T, N>& y, std::index_sequence<I...>) {
  Stages<T, N> acc{};
  auto add = [&]<std::size_t J>(std::integral_constant<std::size_t, J>) {
    if constexpr (Method::B[J] != 0.0) {
      for (std::size_t n = 0; n < N; ++n) acc[n] += Method::B[J] * k[J][n];
    }
  };
  (add(std::integral_constant<std::size_t, I>{}), ...);
  for (std::size_t n = 0; n < N; ++n) y[n] += h * acc[n];
}

}  // namespace internal

// One step of `Method` from y(t) to y(t + h), in place. stage_inputs[i] is the
// input at t + C[i] h. On return `derivative_at_start` holds f(y(t)), the first
// stage, which a driver reuses as the derivative at the step's start point.
template <class Method, class T, std::size_t N, class System, class Input>
inline void RungeKuttaStep(const System& system, const Input* stage_inputs, double h, std::array<T, N>& y,
                           std::array<T, N>& derivative_at_start) {
  constexpr std::size_t kStages = Method::kStages;
  std::array<std::array<T, N>, kStages> k;
  constexpr auto stages = std::make_index_sequence<kStages>{};
  internal::AllStages<Method, false, T, N, kStages>(system, stage_inputs, h, y, k, stages);
  internal::Combine<Method, T, N, kStages>(k, h, y, stages);
  derivative_at_start = k[0];
}

// The same step when the caller has evaluated the first stage already,
// first_stage = f(y(t), stage_inputs[0]) (a driver that observes the forces
// at each step's start computes them with that derivative, once).
template <class Method, class T, std::size_t N, class System, class Input>
inline void RungeKuttaStepFrom(const System& system, const Input* stage_inputs, double h, std::array<T, N>& y,
                               const std::array<T, N>& first_stage) {
  constexpr std::size_t kStages = Method::kStages;
  std::array<std::array<T, N>, kStages> k;
  k[0] = first_stage;
  constexpr auto stages = std::make_index_sequence<kStages>{};
  internal::AllStages<Method, true, T, N, kStages>(system, stage_inputs, h, y, k, stages);
  internal::Combine<Method, T, N, kStages>(k, h, y, stages);
}

}  // namespace qcar::sim
