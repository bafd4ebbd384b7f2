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
// Integration. There is no closed-form update per sample for general nu, but
// the rate is homogeneous of degree one in v: dz/dt = |v| g(sign v, z) with
// g(sigma, z) the rate at v = sigma (DistanceRate, BoucWenDirectionRate). In the distance
// travelled s the state obeys dz/ds = g(sigma, z), autonomous while v keeps
// its sign. kIntegrated tells the component identification (fit/
// effect_model.h, IntegrateOverSample) to integrate that form over each
// sample with the velocity linear over it, split at its zero as Dahl's exact
// update is, by RK4 (sim/runge_kutta.h) with steps set from the local
// linearization g ~ g'(z) (z - z*) (DistanceRateSlopeFromRate at z; at a
// step's end and at z* DistanceRateSlope, a power, where SlopeChangeBounds
// cannot decide): long where z has settled on the loop's branch, short
// after a reversal. The simulators
// integrate z in time as a state with the mechanical ones (SimDerivative).
// z = 0 at rest.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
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

  // Identification form (see above): dz/ds with sigma = sign(v) = +-1, its
  // slope dg/dz (on doubles at z = 0: the side z leaves 0 towards; infinite
  // there for nu < 1, zero for nu > 1), and the scale of z the integration's
  // tolerance is relative to (z_ref).
  template <typename T>
  static T DistanceRate(const double* settings, const T* p, double sigma, const T& z) {
    return BoucWenDirectionRate(p[0], p[1], p[2], p[3], settings[0], sigma, z);
  }
  template <typename T>
  static T DistanceRateSlope(const double* settings, const T* p, double sigma, const T& z) {
    const double side = z != T(0) ? (z < T(0) ? -1.0 : 1.0) : (sigma * p[0] < T(0) ? -1.0 : 1.0);
    const T c = p[1] + p[2] * (sigma * side);  // g = sigma alpha - c |z/z_ref|^nu z_ref side
    if constexpr (std::is_same_v<T, double>) {
      if (p[3] == 1.0 || c == 0.0) return -c;
      if (z == 0.0) return p[3] < 1.0 ? -c * std::numeric_limits<double>::infinity() : 0.0;
      return -p[3] * c * std::pow(std::abs(z / settings[0]), p[3] - 1.0);
    } else {
      // A differentiated nu takes the power even at nu = 1 (its derivative
      // there, -c ln|z/z_ref|, is not zero); 0 at z = 0.
      return -p[3] * c * AbsPower(T(z / settings[0]), T(p[3] - 1.0));
    }
  }
  // The slope at z from the rate g already taken there, with no power:
  // g = sigma alpha - c side |z/z_ref|^nu z_ref gives
  // g'(z) = -nu c |z/z_ref|^(nu-1) = -nu (sigma alpha - g) / z, on Jets with
  // its derivatives (the identity holds in the parameters and z alike).
  // Where sigma alpha - g cancels to within 2^-16 of alpha (z near 0) it
  // would lose bits, and the power is taken (DistanceRateSlope), as it is
  // at nu = 1 on doubles, where the slope is -c exactly.
  template <typename T>
  static T DistanceRateSlopeFromRate(const double* settings, const T* p, double sigma, const T& z, const T& rate) {
    using std::abs;
    if constexpr (std::is_same_v<T, double>) {
      if (p[3] == 1.0) return DistanceRateSlope(settings, p, sigma, z);
    }
    const T excess = sigma * p[0] - rate;
    if (z == T(0) || !(abs(excess) > 0x1p-16 * abs(p[0]))) return DistanceRateSlope(settings, p, sigma, z);
    return -p[3] * excess / z;
  }
  static double StateScale(const double* settings) { return settings[0]; }
  // Bounds [*lower, *upper] on |g'(w) / g'(z) - 1| for w and z nonzero on
  // the same side of 0, with no power taken. The ratio is r^a, r = |w/z|,
  // a = nu - 1; with x = a ln r, |e^x - 1| lies between |x| e^min(x,0) and
  // |x| e^max(x,0), |ln r| between |r - 1| min(1, 1/r) and |r - 1| max(1, 1/r),
  // and r^a between 1 and b^n (b = r for a >= 0, else 1/r; n the integer at
  // or above |a|), which also bounds |r^a - 1| by itself. Widened by 1e-9
  // (relative and absolute), so they also hold the ratio of two slopes as
  // the integration rounds them (DistanceRateSlope, DistanceRateSlopeFromRate).
  // The step checks decide on them where they can and take the power only
  // where they cannot (fit/effect_model.h). False where |a| > 4.
  static bool SlopeChangeBounds(const double* p, double z, double w, double* lower, double* upper) {
    constexpr double kWidening = 1e-9;
    const double exponent = p[3] - 1.0, magnitude = std::abs(exponent), r = std::abs(w / z);
    const double base = exponent >= 0.0 ? r : 1.0 / r;
    if (!(magnitude <= 4.0) || !(r > 0.0) || !std::isfinite(r) || !std::isfinite(base)) return false;
    if (magnitude == 0.0) {
      *lower = 0.0;
      *upper = kWidening;
      return true;
    }
    double power = 1.0;
    for (double k = 0.0; k < magnitude; k += 1.0) power *= base;
    const double high = std::max(1.0, power), low = std::min(1.0, power), distance = std::abs(r - 1.0);
    const double upper_bound = std::min(magnitude * distance * std::max(1.0, 1.0 / r) * high,
                                        std::max(high - 1.0, 1.0 - low));
    const double lower_bound = magnitude * distance * std::min(1.0, 1.0 / r) * low;
    *upper = upper_bound * (1 + kWidening) + kWidening;
    *lower = std::max(0.0, lower_bound * (1 - kWidening) - kWidening);
    return std::isfinite(*upper);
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
