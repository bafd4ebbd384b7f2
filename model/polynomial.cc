#include "model/polynomial.h"

#include <cmath>

#include "model/double_double.h"

namespace qcar::model {

double EvaluatePolynomial(const std::vector<double>& ascending, double x) {
  double sum = 0.0;
  for (auto it = ascending.rbegin(); it != ascending.rend(); ++it) sum = sum * x + *it;
  return sum;
}

std::vector<double> DifferentiatePolynomial(const std::vector<double>& ascending) {
  std::vector<double> derivative;
  for (std::size_t k = 1; k < ascending.size(); ++k) {
    derivative.push_back(static_cast<double>(k) * ascending[k]);
  }
  return derivative;
}

std::vector<double> ScaledToRaw(const std::vector<double>& scaled_hi,
                                const std::vector<double>& scaled_lo, const Scaling& scaling) {
  // p(x) = q(u) with u = x / s and q(u) = sum a_k (u - c/s)^k. A Taylor shift
  // of q by -c/s (repeated synthetic division) gives q in powers of u; dividing
  // the j-th coefficient by s^j gives powers of x. Everything in double-double.
  const std::size_t n = scaled_hi.size();
  std::vector<dd_real> q(n);
  for (std::size_t k = 0; k < n; ++k) {
    q[k] = dd_real(scaled_hi[k]) + (k < scaled_lo.size() ? scaled_lo[k] : 0.0);
  }
  const dd_real shift = -(dd_real(scaling.center) / scaling.scale);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    for (std::size_t k = n - 1; k > i; --k) q[k - 1] += shift * q[k];
  }
  std::vector<double> raw(n);
  dd_real scale_power = 1.0;
  for (std::size_t j = 0; j < n; ++j) {
    raw[j] = to_double(q[j] / scale_power);
    scale_power *= scaling.scale;
  }
  return raw;
}

std::vector<double> ScaledToRaw(const std::vector<double>& scaled, const Scaling& scaling) {
  return ScaledToRaw(scaled, {}, scaling);
}

std::vector<std::vector<double>> ScaledToRawMatrix(int degree, const Scaling& scaling) {
  const int n = degree + 1;
  std::vector<std::vector<double>> t(n, std::vector<double>(n, 0.0));
  for (int k = 0; k < n; ++k) {
    std::vector<double> unit(n, 0.0);
    unit[k] = 1.0;
    const std::vector<double> column = ScaledToRaw(unit, scaling);
    for (int j = 0; j < n; ++j) t[j][k] = column[j];
  }
  return t;
}

std::vector<double> ConvertPolynomialUnits(const std::vector<double>& ascending,
                                           double in_to_si, double out_to_si) {
  std::vector<double> si(ascending.size());
  double in_power = 1.0;
  for (std::size_t k = 0; k < ascending.size(); ++k) {
    si[k] = ascending[k] * out_to_si / in_power;
    in_power *= in_to_si;
  }
  return si;
}

}  // namespace qcar::model
