#pragma once
// coulomb_sign: Coulomb friction with the sharp sign, Fc * sign(v), v the
// component's velocity -- the regressor of inverse-dynamics identification
// (IDIM) -- for a record that is low-passed and decimated (--decimate).
// Why a second Coulomb effect: IDIM filters and decimates every column of
// its observation matrix in parallel with the force, sign(v) included, so
// the column is the full-rate sign after the anti-alias filter, a smooth
// step whose width in v scales with the acceleration at the crossing. No
// function of the decimated velocity is that (coulomb_friction's tanh(v /
// v_s) only runs its v_s to its lower bound), and on the EMPS benchmark the
// difference is 0.2 points of relative error (experiments/identify). So
// the record carries that column (Sample::motion_sign, fit/record.h) and
// this effect uses it; in the simulator and on a record without it the
// sign is of v itself. Applicable only to a decimated record: elsewhere
// the sharp sign is coulomb_friction's v_s -> 0, which that effect covers.
// Sign convention as coulomb_friction: Fc >= 0 for a passive component
// (the force opposes the motion). With the polynomial's constant c0 the
// law is c0 + Fc (v > 0) and c0 - Fc (v < 0): separate levels for the two
// directions, the benchmark's Fc+ = c0 + Fc and Fc- = Fc - c0.

#include <cmath>
#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct CoulombSign {
  static constexpr const char* kType = "coulomb_sign";
  static constexpr const char* kDescription =
      "Coulomb friction, sharp sign (on a decimated record: the full-rate sign decimated in parallel)";
  static constexpr const char* kSignatureName = "sign of the velocity (decimated in parallel)";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 0;
  static constexpr int kWorkspaceSize = 0;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (!r.has_motion || !(r.motion_scale > 0)) {
      if (why_not) *why_not = "the velocity is unknown (give a time column)";
      return false;
    }
    if (r.decimate <= 1) {
      if (why_not) *why_not = "only on a decimated record (--decimate); elsewhere coulomb_friction covers it";
      return false;
    }
    return true;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double f = r.YRange();
    return {{"force", r.OutputSi(), r.SignedConventions() ? 0.0 : -f, f, 0.0}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return SignOf(s); }

  template <typename T, typename S>
  static T Apply(const double*, const T* p, const BasicSample<S>& s, T*, const T& force) {
    return force + p[0] * SignOf(s);
  }

  // The record's parallel-decimated sign where it has one, else sign(v).
  template <typename S>
  static double SignOf(const BasicSample<S>& s) {
    if (!std::isnan(s.motion_sign)) return s.motion_sign;
    return s.motion > S(0) ? 1.0 : (s.motion < S(0) ? -1.0 : 0.0);
  }
};

}  // namespace qcar::model::effects
