#pragma once
// lift_off: the output is bounded below: a tire cannot pull, so its force
// has a floor, at -(static load) when the force is measured from the static
// load, at 0 when it is the contact force. F = f + w softplus((F_in - f) / w),
// a smooth max(F_in, f) of width w = 0.1 % of the output range; the floor f
// (N) is fitted. Applied last, to the whole law. Not for dampers.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct LiftOff {
  static constexpr const char* kType = "lift_off";
  static constexpr const char* kDescription = "output bounded below (a tire cannot pull)";
  static constexpr const char* kSignatureName = "closeness to the lowest output";
  static constexpr Stage kStage = Stage::kBound;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    const bool ok = r.component != ComponentKind::kDamper && r.input != Dimension::kVelocity;
    if (!ok && why_not) *why_not = "a damper's force is not bounded";
    return ok && r.YRange() > 0;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    return {{"floor", r.OutputSi(), r.y_min - r.YRange(), r.y_min + 0.25 * r.YRange(), r.y_min}};
  }
  static std::vector<Setting> Settings(const RecordTraits& r) {
    return {{"smoothing", r.OutputSi(), 1e-3 * r.YRange()}};
  }
  static double Signature(const Sample& s, const RecordTraits& r, double*) {
    return std::exp(-(s.y - r.y_min) / (0.05 * std::max(r.YRange(), 1e-300)));
  }

  template <typename T, typename S>
  static T Apply(const double* settings, const T* p, const BasicSample<S>&, T*, const T& force) {
    const double w = settings[0];
    return p[0] + w * Softplus((force - p[0]) / w);
  }
};

}  // namespace qcar::model::effects
