#pragma once
// rate_dependence: a force term c * dx/dt proportional to the rate of the
// input: damping of a spring or tire (x a deflection, c in N*s/m), or the
// inertia of moving parts when the input is a velocity (c a mass, kg). The
// rate comes from the Savitzky-Golay differentiator (fit/differentiate.h).
// Passive components have c >= 0 under the README's sign conventions (the
// force resists the rate); a generic record allows either sign.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct RateDependence {
  static constexpr const char* kType = "rate_dependence";
  static constexpr const char* kDescription = "force proportional to the input's rate (damping, inertia)";
  static constexpr const char* kSignatureName = "rate of the input";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (!r.has_time && why_not) *why_not = "needs a time column";
    return r.has_time && r.rate_scale > 0;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    // |c| * (peak rate) of at most 10 output ranges.
    const double c = 10 * r.YRange() / std::max(r.rate_scale, 1e-300);
    const std::string unit = r.input == Dimension::kVelocity
                                 ? std::string("kg")
                                 : r.OutputSi() + "*s/(" + r.InputSi() + ")";
    return {{"coefficient", unit, r.SignedConventions() ? 0.0 : -c, c, 0.0}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return s.rate; }

  template <typename T, typename S>
  static T Apply(const double*, const T* p, const BasicSample<S>& s, T*, const T& force) {
    return force + p[0] * s.rate;
  }
};

}  // namespace qcar::model::effects
