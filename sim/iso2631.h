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

namespace qcar::sim {

// |Wk(j 2 pi f)| of the analog weighting.
double WkGain(double frequency_hz);
std::complex<double> WkResponse(double frequency_hz);

class WkFilter {
 public:
  explicit WkFilter(double sample_rate_hz);

  // Filters one sample (m/s^2 in, weighted m/s^2 out).
  double operator()(double x) {
    for (Biquad& section : sections_) x = section(x);
    return x;
  }

  double sample_rate() const { return sample_rate_; }

 private:
  struct Biquad {
    double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
    double s1 = 0, s2 = 0;
    double operator()(double x) {
      const double y = b0 * x + s1;
      s1 = b1 * x - a1 * y + s2;
      s2 = b2 * x - a2 * y;
      return y;
    }
  };
  // Bilinear transform of (n2 s^2 + n1 s + n0) / (d2 s^2 + d1 s + d0),
  // pre-warped at w_warp.
  static Biquad Bilinear(double n2, double n1, double n0, double d2, double d1, double d0,
                         double w_warp, double sample_rate);

  double sample_rate_;
  std::array<Biquad, 4> sections_;
};

}  // namespace qcar::sim
