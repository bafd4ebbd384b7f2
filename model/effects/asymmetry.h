#pragma once
// asymmetry: different rates for positive and negative input, a kink at zero
// that no polynomial has (damper rebound vs compression, direction-dependent
// viscous friction). Force term k * ramp(x), ramp = smooth max(x, 0): together
// with the polynomial's slope c1, the slope is c1 for x < 0 and c1 + k for
// x > 0. The smoothing width is 0.1 % of the input scale, far below any
// record's resolution of the kink.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct Asymmetry {
  static constexpr const char* kType = "asymmetry";
  static constexpr const char* kDescription = "different rates for positive and negative input";
  static constexpr const char* kSignatureName = "|x| (kink at zero input)";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  // The kink must lie inside the data, with some data on both sides.
  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    const bool spans = r.x_min < -0.05 * r.XRange() && r.x_max > 0.05 * r.XRange();
    if (!spans && why_not) *why_not = "the input does not take both signs";
    return spans;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double slope = 100 * r.YRange() / std::max(r.XRange(), 1e-300);
    return {{"delta_rate", r.OutputSi() + "/(" + r.InputSi() + ")", -slope, slope, 0.0}};
  }
  static std::vector<Setting> Settings(const RecordTraits& r) {
    return {{"smoothing", r.InputSi(), 1e-3 * r.XScale()}};
  }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return std::abs(s.x); }

  template <typename T, typename S>
  static T Apply(const double* settings, const T* p, const BasicSample<S>& s, T*, const T& force) {
    return force + p[0] * SmoothRamp(T(s.x), settings[0]);
  }
};

}  // namespace qcar::model::effects
