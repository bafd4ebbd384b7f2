#pragma once
// hysteresis: rate-independent hysteresis with an internal state, the Dahl
// model (as the Labcontrol MR-damper authors use):
//   F += k_w z,   dz/dt = rho (v - |v| z),   |z| <= 1,
// with v the component's velocity. z moves towards sign(v) exponentially in
// the distance travelled, over about 1/rho metres after each reversal, so the
// loop it draws depends on displacement, not on speed (unlike the tanh of
// coulomb_friction). In terms of the distance travelled, dz/ds = rho (sign(v)
// - z), so the update is exact for a velocity linear over each step:
//   z_k = s + (z_{k-1} - s) exp(-rho * distance),  s = sign(v),
// with the distance |v_{k-1} + v_k| dt / 2, and the step split at the zero
// crossing when v changes sign within it. z = 0 at each segment start.
// Simulator state: z (dimensionless).
// This is the special case nu = 1, delta = 0 of the general Bouc-Wen
// hysteresis (model/effects/bouc_wen.h): with z_BW = k_w z, alpha = rho k_w
// and beta gamma = rho. Its rate is that formula (model/effects/
// bouc_wen_rate.h); bouc_wen is tried as its generalization once a Dahl term
// is in a law, because its extra parameters are rarely identifiable alone.

#include <string>
#include <vector>

#include "model/effects/bouc_wen_rate.h"
#include "model/effects/effect.h"

namespace qcar::model::effects {

struct Hysteresis {
  static constexpr const char* kType = "hysteresis";
  static constexpr const char* kDescription = "Dahl hysteresis, state z, dz/dt = rho (v - |v| z)";
  static constexpr const char* kSignatureName = "Dahl state at rho = 5 / displacement scale";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 1;
  static constexpr int kWorkspaceSize = 1;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    const bool ok = r.has_time && r.has_motion && r.displacement_scale > 0;
    if (!ok && why_not) *why_not = "needs a time column and a known velocity";
    return ok;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double f = r.YRange();
    const double d = std::max(r.displacement_scale, 1e-300);
    return {{"force", r.OutputSi(), r.SignedConventions() ? 0.0 : -f, f, 0.0},
            {"rho", "1/m", 0.3 / d, 1000 / d, 5 / d}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }

  template <typename T>
  static T State(const T& rho, const Sample& s, T* z) {
    using std::exp;
    if (s.segment_start) {
      z[0] = T(0);
      return z[0];
    }
    ForEachStretch(s, [&](double target, double distance) {
      if (target != 0 && distance > 0) z[0] = target + (z[0] - target) * exp(-rho * distance);
    });
    return z[0];
  }
  static double Signature(const Sample& s, const RecordTraits& r, double* z) {
    return State(5 / std::max(r.displacement_scale, 1e-300), s, z);
  }

  // The force term given the state: one definition for the fit and the simulator.
  template <typename T>
  static T Combine(const T& k_w, const T& z, const T& force) {
    return force + k_w * z;
  }

  template <typename T>
  static T Apply(const double*, const T* p, const Sample& s, T* state, const T& force) {
    return Combine(p[0], State(p[1], s, state), force);
  }

  // Simulator form (sim/quarter_car_effects.h): dz/dt = rho (v - |v| z), the
  // ODE State() solves exactly per sample, integrated with the mechanical
  // states by the same RK step; v = s.motion. z = 0 at rest (assumed: a real
  // damper left at rest after a stroke may hold z != 0).
  template <typename T, typename S>
  static T SimForce(const double*, const T* p, const T* state, const BasicSample<S>&, const T& force) {
    return Combine(p[0], state[0], force);
  }
  template <typename T, typename S>
  static void SimDerivative(const double*, const T* p, const T* state, const BasicSample<S>& s, const T&,
                            T* derivative) {
    derivative[0] = BoucWenRateAtUnitNu(p[1], p[1], T(0.0), s.motion, state[0]);
  }
  template <typename T>
  static void SimRest(const double*, const T*, const T&, T* state) {
    state[0] = T(0.0);
  }
};

}  // namespace qcar::model::effects
