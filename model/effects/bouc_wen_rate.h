#pragma once
// The right-hand side of the Bouc-Wen hysteresis (model/effects/bouc_wen.h),
// shared with its special case, Dahl's model (model/effects/hysteresis.h), so
// that the two are one formula:
//   dz/dt = alpha v - (beta_gamma |v| sgn(z) + beta_delta v) |z|^nu z_ref^(1 - nu).
// A template over the scalar (double, or an automatic-differentiation type
// while a model is fitted) and over the velocity's type (a measured double or
// a simulated state).

#include <cmath>
#include <type_traits>

namespace qcar::model::effects {

// |z|^nu for z != 0, and 0 at z = 0 with zero derivatives there (where the
// derivative in nu, |z|^nu ln|z|, tends to 0 for nu > 0). On an automatic-
// differentiation type with a value .a and derivatives .v (ceres::Jet) the
// derivatives are written out, d|z|^nu = |z|^nu (nu dz / z + ln|z| dnu):
// one sum of two scaled vectors, where the type's abs, log, product and exp
// take five vector operations. The value is the doubles' (the same
// operations).
template <typename T>
T AbsPower(const T& z, const T& nu) {
  using std::abs;
  using std::exp;
  using std::log;
  if constexpr (requires { z.a; z.v; }) {
    const double magnitude = abs(z.a);
    if (!(magnitude > 0.0)) return T(0);
    const double logarithm = log(magnitude), power = exp(nu.a * logarithm);
    T out(power);
    out.v = (power * nu.a / z.a) * z.v + (power * logarithm) * nu.v;
    return out;
  } else {
    const T magnitude = abs(z);
    if (!(magnitude > T(0))) return T(0);
    return exp(nu * log(magnitude));
  }
}

// The rate at nu = 1 (the benchmark's value, and Dahl's), where no power is
// taken: alpha v - (beta_gamma |v| z + beta_delta v |z|).
template <typename T, typename V>
T BoucWenRateAtUnitNu(const T& alpha, const T& beta_gamma, const T& beta_delta, const V& v, const T& z) {
  using std::abs;
  const T velocity(v);
  return alpha * velocity - (beta_gamma * abs(velocity) * z + beta_delta * velocity * abs(z));
}

template <typename T, typename V>
T BoucWenRate(const T& alpha, const T& beta_gamma, const T& beta_delta, const T& nu, double z_ref, const V& v,
              const T& z) {
  using std::abs;
  // A double at nu = 1 takes the short form; a differentiated nu must not
  // (its derivative |z|^nu ln|z| is not zero there).
  if constexpr (std::is_same_v<T, double>) {
    if (nu == 1.0) return BoucWenRateAtUnitNu(alpha, beta_gamma, beta_delta, v, z);
  }
  const T velocity(v);
  const T scaled = AbsPower(T(z / z_ref), nu) * z_ref;
  const T signed_scaled = z < T(0) ? T(-scaled) : scaled;
  return alpha * velocity - (beta_gamma * abs(velocity) * signed_scaled + beta_delta * velocity * scaled);
}

// The same rate at a direction sigma = +-1 (the identification's distance
// form, model/effects/bouc_wen.h, DistanceRate), arranged for it: the
// products with sigma are scalings, and the two terms share |z|^nu. Not
// BoucWenRate at v = sigma to the last bit, so the simulators keep that one
// (their doubles and Jets must round alike) and the identification this one
// (on doubles and Jets alike).
template <typename T>
T BoucWenDirectionRate(const T& alpha, const T& beta_gamma, const T& beta_delta, const T& nu, double z_ref,
                       double sigma, const T& z) {
  if constexpr (std::is_same_v<T, double>) {
    if (nu == 1.0) return BoucWenRateAtUnitNu(alpha, beta_gamma, beta_delta, sigma, z);
  }
  const double side = z < T(0) ? -1.0 : 1.0;
  return alpha * sigma - (beta_gamma * side + beta_delta * sigma) * (AbsPower(T(z / z_ref), nu) * z_ref);
}

}  // namespace qcar::model::effects
