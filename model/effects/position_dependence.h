#pragma once
// position_dependence: damper force that depends on displacement, k * d
// (a gas spring's preload and rate, position-sensitive damping). d is the
// auxiliary displacement column when given, otherwise the integrated velocity
// with each segment's mean removed. Only for velocity inputs: for a spring
// the polynomial already is a function of position.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct PositionDependence {
  static constexpr const char* kType = "position_dependence";
  static constexpr const char* kDescription = "force depending on displacement (gas spring)";
  static constexpr const char* kSignatureName = "displacement";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (r.input != Dimension::kVelocity) {
      if (why_not) *why_not = "the input is not a velocity";
      return false;
    }
    if (!r.has_displacement && why_not) *why_not = "the displacement is unknown";
    return r.has_displacement && r.displacement_scale > 0;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double k = 100 * r.YRange() / std::max(r.displacement_scale, 1e-300);
    return {{"stiffness", r.OutputSi() + "/" + r.DisplacementSi(), -k, k, 0.0}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return s.displacement; }

  template <typename T, typename S>
  static T Apply(const double*, const T* p, const BasicSample<S>& s, T*, const T& force) {
    return force + p[0] * s.displacement;
  }
};

}  // namespace qcar::model::effects
