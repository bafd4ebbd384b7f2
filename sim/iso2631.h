#pragma once
// ISO 2631-1 frequency weighting Wk (vertical whole-body vibration, seated),
// the weighting behind the comfort metric.
//
// The weighting is the product of four analog filters with the parameters of
// ISO 2631-1 (also tabulated in ISO 8041):
//   band limit, high pass  Hh(s) = s^2 / (s^2 + w1 s / Q1 + w1^2)
//   band limit, low pass   Hl(s) = w2^2 / (s^2 + w2 s / Q1 + w2^2)
//   a-v transition         Ht(s) = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)
//   upward step            Hs(s) = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)
// with w = 2 pi f, f1 = 0.4 Hz, f2 = 100 Hz, Q1 = 1/sqrt(2), f3 = f4 = 12.5 Hz,
// Q4 = 0.63, f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91, gain K = 1.
//
// In the time domain each section is discretised by the bilinear transform,
// pre-warped at the section's own characteristic frequency (f1, f2, f4, f6),
// and run as a cascade of direct-form-II-transposed biquads. The discrete
// weighting follows the analog one closely while the sample rate is well above
// the 100 Hz band limit (within 1 % up to 80 Hz at 2 kHz, see the tests);
// below 400 Hz sampling the simulator warns.

#include <array>
#include <complex>
#include <cstddef>

#include "sim/lane_vector.h"

namespace qcar::sim {

// |Wk(j 2 pi f)| of the analog weighting.
double WkGain(double frequency_hz);
std::complex<double> WkResponse(double frequency_hz);

// The discrete weighting's coefficients: four biquad sections, shared by
// every lane that samples at the same rate.
class WkSections {
 public:
  explicit WkSections(double sample_rate_hz);

  struct Biquad {
    double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  };
  const std::array<Biquad, 4>& sections() const { return sections_; }
  double sample_rate() const { return sample_rate_; }

 private:
  // Bilinear transform of (n2 s^2 + n1 s + n0) / (d2 s^2 + d1 s + d0),
  // pre-warped at w_warp.
  static Biquad Bilinear(double n2, double n1, double n0, double d2, double d1, double d0, double w_warp,
                         double sample_rate);

  double sample_rate_;
  std::array<Biquad, 4> sections_;
};

// The weighting run on W signals side by side (W sweep members sampled at
// one rate; W = 1 is the scalar filter below). Each lane runs exactly the
// direct-form-II-transposed recurrence of every section, in the same order,
// so a lane's output does not depend on W.
// G, the lane-vector width, is a template parameter (not kLaneGroup<W>
// inside) so that units compiled for different register widths (sim/batch.cc
// with AVX-512, the rest with AVX2) instantiate different classes, not one
// class with two bodies.
template <int W, int G = kLaneGroup<W>>
class WkFilterLanes {
 public:
  explicit WkFilterLanes(double sample_rate_hz) : coefficients_(sample_rate_hz) {}

  // Filters one sample of every lane in place (m/s^2 in, weighted m/s^2 out).
  void operator()(double* x) { Filter(x, x, 1); }

  // Filters `count` samples of every lane, sample n of lane l at [n W + l]
  // (in and out may be the same): the sections' states of G lanes stay in
  // registers over the block (sim/lane_vector.h).
  void Filter(const double* in, double* out, int count) {
    static_assert(W % G == 0);
    using V = LaneVector<G>;
    const auto& sections = coefficients_.sections();
    for (int c = 0; c < W; c += G) {
      typename V::type s1[4], s2[4];
      for (int k = 0; k < 4; ++k) {
        s1[k] = V::Load(&s1_[k][c]);
        s2[k] = V::Load(&s2_[k][c]);
      }
      for (int n = 0; n < count; ++n) {
        typename V::type x = V::Load(in + n * W + c);
        for (int k = 0; k < 4; ++k) {
          const WkSections::Biquad& q = sections[static_cast<std::size_t>(k)];
          const typename V::type y = q.b0 * x + s1[k];
          s1[k] = q.b1 * x - q.a1 * y + s2[k];
          s2[k] = q.b2 * x - q.a2 * y;
          x = y;
        }
        V::Store(out + n * W + c, x);
      }
      for (int k = 0; k < 4; ++k) {
        V::Store(&s1_[k][c], s1[k]);
        V::Store(&s2_[k][c], s2[k]);
      }
    }
  }

  double sample_rate() const { return coefficients_.sample_rate(); }

 private:
  WkSections coefficients_;
  alignas(64) double s1_[4][W] = {};
  alignas(64) double s2_[4][W] = {};
};

class WkFilter {
 public:
  explicit WkFilter(double sample_rate_hz) : lanes_(sample_rate_hz) {}

  // Filters one sample (m/s^2 in, weighted m/s^2 out).
  double operator()(double x) {
    lanes_(&x);
    return x;
  }

  double sample_rate() const { return lanes_.sample_rate(); }

 private:
  WkFilterLanes<1> lanes_;
};

}  // namespace qcar::sim
