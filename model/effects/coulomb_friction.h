#pragma once
// coulomb_friction: a constant-magnitude force opposing the direction of
// motion, Fc * tanh(v / v_s), with v the component's velocity (the input
// itself for a damper, the rate of deflection for a spring or tire). The
// smoothed sign keeps the force law differentiable; v_s is fitted within
// [1e-4, 0.3] of the record's peak velocity. In spring data this is the
// loading/unloading gap (leaf-spring inter-leaf friction), 2 Fc wide.
// Sign convention: with the component conventions of the README (force
// resisting extension / compression positive) friction has Fc >= 0.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct CoulombFriction {
  static constexpr const char* kType = "coulomb_friction";
  static constexpr const char* kDescription = "constant force opposing the motion (smoothed sign)";
  static constexpr const char* kSignatureName = "sign of the velocity";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (!r.has_motion && why_not) *why_not = "the velocity is unknown (give a time column)";
    return r.has_motion && r.motion_scale > 0;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double f = r.YRange();
    return {{"force", r.OutputSi(), r.SignedConventions() ? 0.0 : -f, f, 0.0},
            {"smoothing_velocity", r.MotionSi(), 1e-4 * r.motion_scale, 0.3 * r.motion_scale,
             0.02 * r.motion_scale}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return Sign(s.motion); }

  template <typename T, typename S>
  static T Apply(const double*, const T* p, const BasicSample<S>& s, T*, const T& force) {
    using std::tanh;
    return force + p[0] * tanh(T(s.motion) / p[1]);
  }
};

}  // namespace qcar::model::effects
