#include "sim/iso2631.h"

#include <cmath>
#include <numbers>

namespace qcar::sim {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kF1 = 0.4, kF2 = 100.0, kF3 = 12.5, kF4 = 12.5, kF5 = 2.37, kF6 = 3.35;
constexpr double kQ1 = 0.70710678118654752, kQ4 = 0.63, kQ5 = 0.91, kQ6 = 0.91;

}  // namespace

std::complex<double> WkResponse(double f) {
  const std::complex<double> s(0.0, kTwoPi * f);
  const double w1 = kTwoPi * kF1, w2 = kTwoPi * kF2, w3 = kTwoPi * kF3, w4 = kTwoPi * kF4;
  const double w5 = kTwoPi * kF5, w6 = kTwoPi * kF6;
  const std::complex<double> high = s * s / (s * s + w1 * s / kQ1 + w1 * w1);
  const std::complex<double> low = w2 * w2 / (s * s + w2 * s / kQ1 + w2 * w2);
  const std::complex<double> transition = (1.0 + s / w3) / (1.0 + s / (kQ4 * w4) + s * s / (w4 * w4));
  const std::complex<double> step = (s * s + w5 * s / kQ5 + w5 * w5) / (s * s + w6 * s / kQ6 + w6 * w6);
  return high * low * transition * step;
}

double WkGain(double f) { return std::abs(WkResponse(f)); }

WkSections::Biquad WkSections::Bilinear(double n2, double n1, double n0, double d2, double d1, double d0,
                                    double w_warp, double fs) {
  // s = c (1 - z^-1) / (1 + z^-1), c chosen so that w_warp maps exactly.
  const double c = w_warp / std::tan(w_warp / (2 * fs));
  const double c2 = c * c;
  const double B0 = n2 * c2 + n1 * c + n0, B1 = 2 * (n0 - n2 * c2), B2 = n2 * c2 - n1 * c + n0;
  const double A0 = d2 * c2 + d1 * c + d0, A1 = 2 * (d0 - d2 * c2), A2 = d2 * c2 - d1 * c + d0;
  Biquad q;
  q.b0 = B0 / A0;
  q.b1 = B1 / A0;
  q.b2 = B2 / A0;
  q.a1 = A1 / A0;
  q.a2 = A2 / A0;
  return q;
}

WkSections::WkSections(double fs) : sample_rate_(fs) {
  const double w1 = kTwoPi * kF1, w2 = kTwoPi * kF2, w3 = kTwoPi * kF3, w4 = kTwoPi * kF4;
  const double w5 = kTwoPi * kF5, w6 = kTwoPi * kF6;
  // A low pass whose corner lies above Nyquist cannot be pre-warped there.
  const double w2_warp = std::min(w2, 0.9 * std::numbers::pi * fs);
  sections_[0] = Bilinear(1, 0, 0, 1, w1 / kQ1, w1 * w1, w1, fs);
  sections_[1] = Bilinear(0, 0, w2 * w2, 1, w2 / kQ1, w2 * w2, w2_warp, fs);
  sections_[2] = Bilinear(0, 1 / w3, 1, 1 / (w4 * w4), 1 / (kQ4 * w4), 1, w4, fs);
  sections_[3] = Bilinear(1, w5 / kQ5, w5 * w5, 1, w6 / kQ6, w6 * w6, w6, fs);
}

}  // namespace qcar::sim
