#pragma once
// bump_stop: extra stiffness past a threshold deflection, at one end:
//   F += side * F_b * (ramp(side (x - x_t)) / L)^p,
// side = +1 for a stop at the upper end (compression, bump), -1 at the lower
// end (extension, rebound); ramp is the smooth max(u, 0) of width 0.1 % of the
// input range, L half the input range (so F_b is the stop's force L past its
// threshold, in N, whatever p is). The threshold x_t and power p (1..6) are
// fitted; the side is chosen by the initializer (both are tried). Only for
// length inputs: a stop acts on position.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct BumpStop {
  static constexpr const char* kType = "bump_stop";
  static constexpr const char* kDescription = "extra stiffness past a threshold, power law";
  static constexpr const char* kSignatureName = "input beyond its 20 % / 80 % points";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    const bool ok = r.input != Dimension::kVelocity && r.XRange() > 0;
    if (!ok && why_not) *why_not = "the input is a velocity";
    return ok;
  }
  // settings: side, smoothing, reference_length
  static std::vector<Setting> Settings(const RecordTraits& r) {
    return {{"side", "1", 1.0},
            {"smoothing", r.InputSi(), 1e-3 * r.XRange()},
            {"reference_length", r.InputSi(), 0.5 * r.XRange()}};
  }
  // Bounds for side = +1; BoundsForSide mirrors them.
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) { return ParametersForSide(r, 1); }
  static std::vector<ParameterSpec> ParametersForSide(const RecordTraits& r, double side) {
    const double range = r.XRange();
    const double lo = side > 0 ? r.x_min + 0.3 * range : r.x_min + 0.02 * range;
    const double hi = side > 0 ? r.x_max - 0.02 * range : r.x_max - 0.3 * range;
    const double start = side > 0 ? r.x_max - 0.15 * range : r.x_min + 0.15 * range;
    return {{"force", r.OutputSi(), 0.0, 100 * r.YRange(), 0.0},
            {"threshold", r.InputSi(), lo, hi, start},
            {"power", "1", 1.0, 6.0, 2.0}};
  }
  static double Signature(const Sample& s, const RecordTraits& r, double*) {
    const double x80 = r.x_min + 0.8 * r.XRange(), x20 = r.x_min + 0.2 * r.XRange();
    return std::max(0.0, s.x - x80) - std::max(0.0, x20 - s.x);
  }

  template <typename T, typename S>
  static T Apply(const double* settings, const T* p, const BasicSample<S>& s, T*, const T& force) {
    using std::pow;
    const double side = settings[0];
    const T depth = SmoothRamp(side * (T(s.x) - p[1]), settings[1]) / settings[2];
    return force + side * p[0] * pow(depth, p[2]);
  }
};

}  // namespace qcar::model::effects
