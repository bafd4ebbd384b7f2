#pragma once
// The effect library, registered in one place. Adding an effect means writing
// its header (see model/effects/effect.h for the interface) and adding it to
// EffectTypes below; the loop, the diagnostics, the model file and the
// reports pick it up from here. The order is the order candidates are tried
// and listed in tables.

#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "model/effects/asymmetry.h"
#include "model/effects/bouc_wen.h"
#include "model/effects/bump_stop.h"
#include "model/effects/coulomb_friction.h"
#include "model/effects/coulomb_sign.h"
#include "model/effects/drift.h"
#include "model/effects/effect.h"
#include "model/effects/hysteresis.h"
#include "model/effects/lag.h"
#include "model/effects/lift_off.h"
#include "model/effects/polynomial_lag.h"
#include "model/effects/position_dependence.h"
#include "model/effects/rate_dependence.h"

namespace qcar::model::effects {

using EffectTypes = std::tuple<Asymmetry, CoulombFriction, Lag, Hysteresis, BoucWen, BumpStop, LiftOff,
                               RateDependence, PositionDependence, Drift, CoulombSign, PolynomialLag>;

inline constexpr int kEffectCount = static_cast<int>(std::tuple_size_v<EffectTypes>);

namespace internal {
template <typename F, std::size_t... I>
decltype(auto) VisitEffectImpl(int index, F&& f, std::index_sequence<I...>) {
  using Result = decltype(f(std::tuple_element_t<0, EffectTypes>{}));
  if constexpr (std::is_void_v<Result>) {
    (void)((static_cast<int>(I) == index ? (f(std::tuple_element_t<I, EffectTypes>{}), true) : false) || ...);
  } else {
    Result result{};
    (void)((static_cast<int>(I) == index ? (result = f(std::tuple_element_t<I, EffectTypes>{}), true) : false) ||
           ...);
    return result;
  }
}
}  // namespace internal

// The registry index of effect type E.
template <typename E>
constexpr int EffectIndex() {
  return []<std::size_t... I>(std::index_sequence<I...>) {
    int index = -1;
    ((index = std::is_same_v<E, std::tuple_element_t<I, EffectTypes>> ? static_cast<int>(I) : index), ...);
    return index;
  }(std::make_index_sequence<kEffectCount>{});
}

// Calls f(Effect{}) for the effect with registry index `index` (0..kEffectCount-1)
// and returns its result; f must return the same type for every effect.
template <typename F>
decltype(auto) VisitEffect(int index, F&& f) {
  return internal::VisitEffectImpl(index, std::forward<F>(f),
                                   std::make_index_sequence<std::tuple_size_v<EffectTypes>>{});
}

inline std::string EffectTypeName(int index) {
  return VisitEffect(index, [](auto e) { return std::string(decltype(e)::kType); });
}

// The registry index of a type name, or nullopt.
inline std::optional<int> FindEffectType(std::string_view type) {
  for (int i = 0; i < kEffectCount; ++i) {
    if (EffectTypeName(i) == type) return i;
  }
  return std::nullopt;
}

// Optional parts of the interface (model/effects/effect.h).
// kIntegrated: the state has no closed-form update per sample; the
// component identification integrates its distance form instead.
template <typename E>
constexpr bool IsIntegrated() {
  if constexpr (requires { E::kIntegrated; }) {
    return E::kIntegrated;
  } else {
    return false;
  }
}
inline std::vector<std::string> EffectTypeNames() {
  std::vector<std::string> names;
  for (int i = 0; i < kEffectCount; ++i) names.push_back(EffectTypeName(i));
  return names;
}

// The stage of the effect with registry index `index` (model/effects/effect.h).
inline Stage EffectStage(int index) {
  return VisitEffect(index, [](auto e) { return decltype(e)::kStage; });
}

// Whether the effect's state and parameter are a first-order lag's
// (model/effects/lag.h: lag, and polynomial_lag at another stage).
inline bool IsLagEffect(int index) {
  return VisitEffect(index, [](auto e) { return std::is_base_of_v<Lag, decltype(e)>; });
}

// kGeneralizes: the registry index of the effect this one generalizes (it is
// tried only as a refinement of that one, started from its fit), or -1.
inline int GeneralizedEffect(int index) {
  const std::string special = VisitEffect(index, [](auto e) -> std::string {
    if constexpr (requires { decltype(e)::kGeneralizes; }) {
      return decltype(e)::kGeneralizes;
    } else {
      return "";
    }
  });
  if (special.empty()) return -1;
  return FindEffectType(special).value_or(-1);
}

// The parameters of effect `general` equal to the law of effect `special`
// with `parameters` (general must generalize special).
inline std::vector<double> GeneralizeParameters(int general, const std::vector<double>& parameters) {
  return VisitEffect(general, [&](auto e) -> std::vector<double> {
    if constexpr (requires { decltype(e)::Generalize(parameters); }) {
      return decltype(e)::Generalize(parameters);
    } else {
      return parameters;
    }
  });
}

}  // namespace qcar::model::effects
