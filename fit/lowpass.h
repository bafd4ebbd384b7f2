#pragma once
// Zero-phase low-pass filtering and decimation of sampled signals, as in the
// "parallel filtering" of inverse-dynamics identification (IDIM): the same
// filter is applied to the output and to every signal the model is evaluated
// on, so that its attenuation and lag never appear as a model error.
//
// Design. A digital Butterworth low-pass of order N (1..12) with cutoff fc
// (a fraction of the sampling frequency, 0 < fc < 0.5), by the bilinear
// transform with the cutoff prewarped: |H(f)|^2 = 1 / (1 + (tan(pi f) /
// tan(pi fc))^(2N)), realised as cascaded second-order sections (plus one
// first-order section when N is odd), DC gain exactly 1.
//
// FiltFilt runs the cascade forward and then backward (zero phase, gain
// |H(f)|^2, so -6.02 dB at fc); the signal is extended at both ends by its
// odd reflection (PadLength samples: 6 / fc, at least 3 (N + 1)) and each pass starts from the steady
// state of its first value, so that constant and linear trends pass through
// unchanged up to the ends.
//
// Decimate(values, K): FiltFilt with the anti-alias filter
// DecimationFilter(K) (Butterworth order 8 at 0.8 times the new Nyquist
// frequency, fc = 0.4 / K) and then every K-th sample, starting with the
// first. Accuracy: tests/fit/test_identify_parts.cc, "LowPass*".

#include <string>
#include <vector>

namespace qcar::fit {

struct SecondOrderSection {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;  // a0 = 1
};

struct LowPassFilter {
  int order = 0;
  double cutoff = 0;  // fraction of the sampling frequency
  std::vector<SecondOrderSection> sections;
};

// Throws std::invalid_argument outside 1 <= order <= 12, 0 < cutoff < 0.5.
LowPassFilter ButterworthLowPass(int order, double cutoff);

// |H(f)| of one pass, f a fraction of the sampling frequency.
double Gain(const LowPassFilter& filter, double f);

// The anti-alias filter Decimate uses for a factor K >= 2.
LowPassFilter DecimationFilter(int factor);

// Samples of odd-reflection padding at each end (capped at size - 1).
int PadLength(const LowPassFilter& filter);

std::vector<double> FiltFilt(const LowPassFilter& filter, const std::vector<double>& values);

// factor 1 returns the values unchanged.
std::vector<double> Decimate(const std::vector<double>& values, int factor);

}  // namespace qcar::fit
