#pragma once
// polynomial_lag: the lag of model/effects/lag.h acting on the polynomial
// alone, tau dF/dt + F = P(x); the additive terms (friction, hysteresis, a
// bump stop) act in parallel and unlagged. A damper whose oil compressibility
// delays the hydraulic force while the seal friction acts at the rod is this
// law; `lag` instead delays the whole sum (a compliance in series with
// everything). With no additive term in the law the two are the same law, so
// the loop tries this one only in place of a `lag` it has earned, started at
// its time constant (kGeneralizes), and only when an additive term is there.
// Same discretization, parameter and simulator state as `lag`.

#include "model/effects/effect.h"
#include "model/effects/lag.h"

namespace qcar::model::effects {

struct PolynomialLag : Lag {
  static constexpr const char* kType = "polynomial_lag";
  static constexpr const char* kDescription =
      "first-order lag of the polynomial force alone (time constant tau); additive effects unlagged";
  static constexpr Stage kStage = Stage::kPreFilter;
  static constexpr const char* kGeneralizes = "lag";
};

}  // namespace qcar::model::effects
