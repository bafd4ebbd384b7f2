#pragma once
// drift: the force scale drifts over the test time (temperature fade):
//   F = F_in (1 + r (t - t_ref)),
// r in 1/s, t_ref the middle of the record, so the polynomial keeps its
// meaning at mid-test. |r| is kept below a 50 % change over half the record.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct Drift {
  static constexpr const char* kType = "drift";
  static constexpr const char* kDescription = "force scale drifting over the test time";
  static constexpr const char* kSignatureName = "time x baseline force";
  static constexpr Stage kStage = Stage::kScale;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (!r.has_time && why_not) *why_not = "needs a time column";
    return r.has_time && r.t_max > r.t_min;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double limit = 0.5 / (0.5 * (r.t_max - r.t_min));
    return {{"rate", "1/s", -limit, limit, 0.0}};
  }
  static std::vector<Setting> Settings(const RecordTraits& r) {
    return {{"reference_time", "s", 0.5 * (r.t_min + r.t_max)}};
  }
  static double Signature(const Sample& s, const RecordTraits& r, double*) {
    return (s.t - 0.5 * (r.t_min + r.t_max)) * s.baseline;
  }

  template <typename T, typename S>
  static T Apply(const double* settings, const T* p, const BasicSample<S>& s, T*, const T& force) {
    return force * (1.0 + p[0] * (s.t - settings[0]));
  }
};

}  // namespace qcar::model::effects
