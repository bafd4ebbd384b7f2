#pragma once
// The `oscillator` system structure: one degree of freedom driven by an
// input, the first system model `qcar identify-system` fits and `qcar
// predict` runs (model/system_model.h holds its file):
//
//   m y'' + F_d(y') + F_s(y) + effects(y, y', z) = b u + f0
//
// y is the output (a displacement, or any signal that behaves like one: the
// Silverbox's output voltage), u the input (a force, or a voltage). Every
// term is in the equation's unit, the input's unit times b's: with b = 1 the
// terms are forces when u is a force. F_s(y) = sum_k s_k y^k and
// F_d(v) = sum_k d_k v^k start at k = 1 (their constant terms are f0), so
// y = 0, y' = 0 is the rest point of the unforced model without offset.
// The effects are those of the library (model/effects/), applied as to a
// spring whose deflection is y and whose rate is y': the restoring force
// R = F_s + F_d goes through the chain (additive terms, then a lag, ...;
// model/law_effects.h, EffectChainForce), and stateful effects (Dahl,
// Bouc-Wen, lag) add their states after y and y'.
//
// A value type feeding the project's one RK engine (sim/runge_kutta.h), as
// the quarter car does: state {y, y', z...}, input u at the stage time,
// scalar T (double to simulate, an automatic-differentiation type to fit by
// simulation error). N, the state size, is 2 without stateful effects, 3
// with one effect state and 2 + kOscillatorMaxEffectStates with more (unused
// slots stay at zero; WithOscillatorStateSize), so the common cases pay for
// no extra state. No allocation and no virtual call
// per evaluation.

#include <algorithm>
#include <array>
#include <cstddef>
#include <utility>

#include "model/effects/registry.h"
#include "model/law_effects.h"

namespace qcar::sim {

inline constexpr int kOscillatorMaxDegree = 9;
inline constexpr int kOscillatorMaxEffectStates = 4;

// The oscillator's terms as values of T, SI (the equation unit per unit of
// y^k, v^k). Effects are kept in stage order (SortByStage).
template <typename T>
struct OscillatorLaw {
  T mass = T(1.0);   // equation unit * s^2 / output unit
  T gain = T(1.0);   // equation unit / input unit
  T offset = T(0.0);  // equation unit
  int spring_degree = 1, damper_degree = 1;
  std::array<T, kOscillatorMaxDegree> spring{};  // spring[k - 1] multiplies y^k
  std::array<T, kOscillatorMaxDegree> damper{};  // damper[k - 1] multiplies v^k
  int effect_count = 0;
  int effect_states = 0;
  std::array<int, model::kMaxLawEffects> effect_type{};
  std::array<int, model::kMaxLawEffects> state_offset{};
  std::array<std::array<double, model::kMaxEffectValues>, model::kMaxLawEffects> settings{};
  std::array<std::array<T, model::kMaxEffectValues>, model::kMaxLawEffects> parameters{};


  // Adds an effect (registry index `type`); call SortByStage once all are in.
  void AddEffect(int type, const double* effect_settings, int setting_count, const T* effect_parameters,
                 int parameter_count) {
    const auto i = static_cast<std::size_t>(effect_count++);
    effect_type[i] = type;
    std::copy(effect_settings, effect_settings + setting_count, settings[i].begin());
    std::copy(effect_parameters, effect_parameters + parameter_count, parameters[i].begin());
  }
  // Stable sort by stage (model/effects/effect.h) and placement of the states.
  void SortByStage() {
    std::array<int, model::kMaxLawEffects> order{};
    for (int i = 0; i < effect_count; ++i) order[static_cast<std::size_t>(i)] = i;
    const auto stage = [&](int i) {
      return static_cast<int>(model::effects::EffectStage(effect_type[static_cast<std::size_t>(i)]));
    };
    std::stable_sort(order.begin(), order.begin() + effect_count,
                     [&](int a, int b) { return stage(a) < stage(b); });
    OscillatorLaw sorted = *this;
    sorted.effect_states = 0;
    for (int i = 0; i < effect_count; ++i) {
      const auto from = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
      const auto to = static_cast<std::size_t>(i);
      sorted.effect_type[to] = effect_type[from];
      sorted.settings[to] = settings[from];
      sorted.parameters[to] = parameters[from];
      sorted.state_offset[to] = sorted.effect_states;
      sorted.effect_states +=
          model::effects::VisitEffect(effect_type[from], [](auto e) { return decltype(e)::kStateSize; });
    }
    *this = sorted;
  }
};

template <typename T, std::size_t N>
class Oscillator {
 public:
  using State = std::array<T, N>;
  static_assert(N >= 2, "the oscillator has at least y and y'");

  explicit Oscillator(const OscillatorLaw<T>& law) : law_(law), inverse_mass_(T(1.0) / law.mass) {}

  // The restoring force R = chain(F_s(y) + F_d(v)) at (y, v) with effect
  // states z; writes the states' derivatives to dz.
  T RestoringForce(const T& y, const T& v, const T* z, T* dz) const {
    const T polynomials = Polynomials(y, v);
    if (law_.effect_count == 0) return polynomials;
    return model::EffectChainForce(law_.effect_count, Link(), EffectSample(y, v), z, dz, polynomials);
  }

  // F_s(y) + F_d(v).
  T Polynomials(const T& y, const T& v) const {
    return y * Horner(law_.spring, law_.spring_degree, y) + v * Horner(law_.damper, law_.damper_degree, v);
  }

  // dx/dt at state x = {y, y', z...} with input u.
  void operator()(const State& x, double u, State& dxdt) const {
    for (std::size_t i = 2; i < N; ++i) dxdt[i] = T(0.0);
    T* dz = N > 2 ? dxdt.data() + 2 : nullptr;
    const T restoring = RestoringForce(x[0], x[1], N > 2 ? x.data() + 2 : nullptr, dz);
    dxdt[0] = x[1];
    dxdt[1] = (law_.gain * u + law_.offset - restoring) * inverse_mass_;
  }

  // The state at rest at output y0 and rate v0: every effect state at its
  // rest value (Dahl and Bouc-Wen z = 0, a lag's force equal to its input).
  State RestState(const T& y0, const T& v0) const {
    State x{};
    x[0] = y0;
    x[1] = v0;
    if (law_.effect_count > 0 && N > 2) {
      model::EffectChainRest(law_.effect_count, Link(), EffectSample(y0, v0), x.data() + 2, Polynomials(y0, v0));
    }
    return x;
  }

  const OscillatorLaw<T>& law() const { return law_; }

 private:
  // sum_{k=1..degree} c[k-1] x^(k-1).
  static T Horner(const std::array<T, kOscillatorMaxDegree>& c, int degree, const T& x) {
    T sum = c[static_cast<std::size_t>(degree - 1)];
    for (int k = degree - 2; k >= 0; --k) sum = sum * x + c[static_cast<std::size_t>(k)];
    return sum;
  }
  // The effects see the oscillator as a spring deflected by y at rate v.
  static model::effects::BasicSample<T> EffectSample(const T& y, const T& v) {
    model::effects::BasicSample<T> s;
    s.segment_start = false;
    s.x = y;
    s.rate = v;
    s.motion = v;
    s.displacement = y;
    return s;
  }
  struct LinkAt {
    const OscillatorLaw<T>* law;
    model::EffectLink<T> operator()(int i) const {
      const auto e = static_cast<std::size_t>(i);
      return {law->effect_type[e], law->state_offset[e], law->settings[e].data(), law->parameters[e].data()};
    }
  };
  LinkAt Link() const { return {&law_}; }

  OscillatorLaw<T> law_;
  T inverse_mass_;
};

// Calls f(std::integral_constant<std::size_t, N>{}) with a state size that
// holds the law's states, so that callers instantiate Oscillator<T, N> for
// it: 2 without stateful effects, 3 with one state (the common case: one
// Dahl, Bouc-Wen or lag term), else 2 + kOscillatorMaxEffectStates. Each
// size is one more instantiation of the whole simulation, so there are few.
template <typename T, typename F>
decltype(auto) WithOscillatorStateSize(const OscillatorLaw<T>& law, F&& f) {
  if (law.effect_states == 0) return f(std::integral_constant<std::size_t, 2>{});
  if (law.effect_states == 1) return f(std::integral_constant<std::size_t, 3>{});
  return f(std::integral_constant<std::size_t, 2 + kOscillatorMaxEffectStates>{});
}

}  // namespace qcar::sim
