#pragma once
// bouc_wen: the general Bouc-Wen hysteresis, in the form of the Bouc-Wen
// benchmark (Noel and Schoukens 2016):
//   F += z,   dz/dt = alpha v - beta (gamma |v| |z|^(nu-1) z + delta v |z|^nu),
// with v the component's velocity and z a force (the output's unit).
//
// Parametrization. beta enters only through the products beta gamma and
// beta delta (beta -> c beta with gamma, delta -> gamma / c, delta / c is the
// same law), so the five symbols hold four identifiable numbers and the effect
// fits those:
//   alpha       [N/m]  the initial stiffness of the hysteretic element
//   beta_gamma  [1/m]  beta gamma z_ref^(nu-1)
//   beta_delta  [1/m]  beta delta z_ref^(nu-1)
//   nu          [1]    the smoothness of the transition
// with |z|^(nu-1) written |z / z_ref|^(nu-1) against a fixed reference force
// z_ref (a setting, half the record's output range), so that the units of
// beta_gamma and beta_delta do not change with nu. At nu = 1 (the benchmark's
// value) z_ref drops out and beta_gamma, beta_delta are the benchmark's
// beta gamma and beta delta directly.
//
// Dahl (`hysteresis`, F += k_w z_D, dz_D/dt = rho (v - |v| z_D)) is the
// special case nu = 1, beta_delta = 0: with z = k_w z_D, alpha = rho k_w and
// beta_gamma = rho. Hysteresis's simulator form calls BoucWenRate (model/
// effects/bouc_wen_rate.h) with those values, and the
// identification loops try bouc_wen only as the generalization of a Dahl
// term already in the law, started exactly at that Dahl law (Generalize), so
// that the extra parameters must earn their place by the loop's criteria.
//
// Integration. There is no closed-form update per sample for general nu:
// kIntegrated tells the component identification (fit/effect_model.h) to
// integrate SimDerivative over each sample with the project's RK engine
// (sim/runge_kutta.h), with the velocity linear over the sample, in
// Substeps() RK4 steps: enough that the relaxation over one step, the
// distance travelled times (|beta_gamma| + |beta_delta|) |z / z_ref|^(nu-1),
// stays below 0.25 (where RK4's relative error per step on a relaxation is
// below 1e-5), at most 64. The simulators integrate z as a state with the
// mechanical ones. z = 0 at rest.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "model/effects/bouc_wen_rate.h"
#include "model/effects/effect.h"
#include "model/effects/hysteresis.h"

namespace qcar::model::effects {

struct BoucWen {
  static constexpr const char* kType = "bouc_wen";
  static constexpr const char* kDescription =
      "Bouc-Wen hysteresis, state z, dz/dt = alpha v - beta (gamma |v| |z|^(nu-1) z + delta v |z|^nu)";
  static constexpr const char* kSignatureName = "Dahl state at rho = 5 / displacement scale";
  static constexpr Stage kStage = Stage::kAdditive;
  static constexpr int kStateSize = 1;
  static constexpr int kWorkspaceSize = 1;
  static constexpr bool kIntegrated = true;
  static constexpr int kParameterCount = 4;
  // The effect this one generalizes: tried only when that one is in the law.
  static constexpr const char* kGeneralizes = "hysteresis";

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    const bool ok = r.has_time && r.has_motion && r.displacement_scale > 0;
    if (!ok && why_not) *why_not = "needs a time column and a known velocity";
    return ok;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    const double d = std::max(r.displacement_scale, 1e-300);
    const double relax = 1000 / d;               // as Dahl's rho
    const double stiffness = relax * r.YRange();  // as Dahl's rho k_w
    const std::string per_length = "1/" + r.DisplacementSi();
    return {{"alpha", r.OutputSi() + "/" + r.DisplacementSi(), r.SignedConventions() ? 0.0 : -stiffness,
             stiffness, 0.0},
            {"beta_gamma", per_length, r.SignedConventions() ? 0.0 : -relax, relax, 5 / d},
            {"beta_delta", per_length, -relax, relax, 0.0},
            {"nu", "1", 0.5, 4.0, 1.0}};
  }
  // settings: z_ref, the reference force of the nu exponent.
  static std::vector<Setting> Settings(const RecordTraits& r) {
    return {{"reference_force", r.OutputSi(), std::max(0.5 * r.YRange(), 1e-300)}};
  }
  // Tried only from a Dahl law, so its signature is Dahl's.
  static double Signature(const Sample& s, const RecordTraits& r, double* z) {
    return Hysteresis::Signature(s, r, z);
  }

  // Bouc-Wen parameters equal to a Dahl law {k_w, rho}.
  static std::vector<double> Generalize(const std::vector<double>& dahl) {
    return {dahl.at(1) * dahl.at(0), dahl.at(1), 0.0, 1.0};
  }

  // RK4 steps for one sample of a measured record (see above).
  static int Substeps(const double* settings, const double* p, const Sample& s, double z) {
    const double distance = 0.5 * (std::abs(s.motion_previous) + std::abs(s.motion)) * s.dt;
    double relax = std::abs(p[1]) + std::abs(p[2]);
    if (p[3] != 1.0 && z != 0.0) relax *= std::pow(std::abs(z / settings[0]), p[3] - 1);
    const double steps = std::ceil(4 * relax * distance);
    return static_cast<int>(std::clamp(std::isfinite(steps) ? steps : 64.0, 1.0, 64.0));
  }

  template <typename T>
  static T Combine(const T& z, const T& force) {
    return force + z;
  }

  // Simulator form (model/law_effects.h, sim/oscillator.h): the state z is
  // integrated by the caller's RK step.
  template <typename T, typename S>
  static T SimForce(const double*, const T*, const T* state, const BasicSample<S>&, const T& force) {
    return Combine(state[0], force);
  }
  template <typename T, typename S>
  static void SimDerivative(const double* settings, const T* p, const T* state, const BasicSample<S>& s,
                            const T&, T* derivative) {
    derivative[0] = BoucWenRate(p[0], p[1], p[2], p[3], settings[0], s.motion, state[0]);
  }
  template <typename T>
  static void SimRest(const double*, const T*, const T&, T* state) {
    state[0] = T(0.0);
  }
};

}  // namespace qcar::model::effects
