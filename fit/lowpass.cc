#include "fit/lowpass.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>

namespace qcar::fit {

LowPassFilter ButterworthLowPass(int order, double cutoff) {
  if (order < 1 || order > 12) throw std::invalid_argument("low-pass order must be 1..12");
  if (!(cutoff > 0 && cutoff < 0.5)) {
    throw std::invalid_argument("low-pass cutoff must be between 0 and half the sampling frequency");
  }
  LowPassFilter filter;
  filter.order = order;
  filter.cutoff = cutoff;
  const double k = std::tan(std::numbers::pi * cutoff), k2 = k * k;
  for (int j = 1; j <= order / 2; ++j) {
    const double q = 2 * std::sin(std::numbers::pi * (2 * j - 1) / (2.0 * order));
    const double norm = 1 / (1 + q * k + k2);
    SecondOrderSection s;
    s.b0 = k2 * norm;
    s.b1 = 2 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2 * (k2 - 1) * norm;
    s.a2 = (1 - q * k + k2) * norm;
    filter.sections.push_back(s);
  }
  if (order % 2 == 1) {
    const double norm = 1 / (1 + k);
    SecondOrderSection s;
    s.b0 = k * norm;
    s.b1 = s.b0;
    s.a1 = (k - 1) * norm;
    filter.sections.push_back(s);
  }
  return filter;
}

double Gain(const LowPassFilter& filter, double f) {
  const std::complex<double> z1 = std::polar(1.0, -2 * std::numbers::pi * f);  // z^-1
  std::complex<double> h = 1;
  for (const auto& s : filter.sections) {
    h *= (s.b0 + s.b1 * z1 + s.b2 * z1 * z1) / (1.0 + s.a1 * z1 + s.a2 * z1 * z1);
  }
  return std::abs(h);
}

LowPassFilter DecimationFilter(int factor) {
  if (factor < 2) throw std::invalid_argument("decimation factor must be >= 2");
  return ButterworthLowPass(8, 0.4 / factor);
}

int PadLength(const LowPassFilter& filter) {
  // Six periods of the cutoff (over seven time constants of the slowest pole
  // of an order-8 Butterworth), at least 3 per order.
  return std::max(3 * (filter.order + 1), static_cast<int>(std::ceil(6.0 / filter.cutoff)));
}

namespace {

// One causal pass of the cascade, transposed direct form II, each section
// started from the steady state of a constant input equal to the first value.
void Pass(const LowPassFilter& filter, std::vector<double>& v) {
  if (v.empty()) return;
  for (const auto& s : filter.sections) {
    const double dc = (s.b0 + s.b1 + s.b2) / (1 + s.a1 + s.a2);
    const double x0 = v[0], y0 = dc * x0;
    double z2 = s.b2 * x0 - s.a2 * y0;
    double z1 = y0 - s.b0 * x0;
    for (double& x : v) {
      const double y = s.b0 * x + z1;
      z1 = s.b1 * x - s.a1 * y + z2;
      z2 = s.b2 * x - s.a2 * y;
      x = y;
    }
  }
}

}  // namespace

std::vector<double> FiltFilt(const LowPassFilter& filter, const std::vector<double>& values) {
  const int n = static_cast<int>(values.size());
  if (n < 2) return values;
  const int pad = std::min(n - 1, PadLength(filter));
  std::vector<double> v;
  v.reserve(static_cast<std::size_t>(n + 2 * pad));
  for (int i = pad; i >= 1; --i) v.push_back(2 * values[0] - values[i]);
  v.insert(v.end(), values.begin(), values.end());
  for (int i = n - 2; i >= n - 1 - pad; --i) v.push_back(2 * values[n - 1] - values[i]);
  Pass(filter, v);
  std::reverse(v.begin(), v.end());
  Pass(filter, v);
  std::reverse(v.begin(), v.end());
  return {v.begin() + pad, v.begin() + pad + n};
}

std::vector<double> Decimate(const std::vector<double>& values, int factor) {
  if (factor < 1) throw std::invalid_argument("decimation factor must be >= 1");
  if (factor == 1) return values;
  const std::vector<double> filtered = FiltFilt(DecimationFilter(factor), values);
  std::vector<double> out;
  for (std::size_t i = 0; i < filtered.size(); i += static_cast<std::size_t>(factor)) out.push_back(filtered[i]);
  return out;
}

}  // namespace qcar::fit
