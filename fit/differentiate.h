#pragma once
// Smoothing differentiation of sampled signals: the Savitzky-Golay filter.
//
// Method. At each sample a polynomial of degree `order` is fitted by least
// squares to the `window` samples around it (window odd; near the ends of a
// segment the window is shifted inside it rather than shrunk, and the
// polynomial is evaluated off-centre), and its value, first or second
// derivative at the sample is returned. The weights depend only on the
// offset within the window, so they are computed once per offset (QR of the
// small Vandermonde matrix). Samples must be uniformly spaced (spacing dt).
//
// Accuracy (tests/fit/test_identify_parts.cc, "SavitzkyGolay*"), measured on
// sin(2 pi f t) at 100 samples per period with window 11, order 3, as a
// fraction of the derivative's amplitude: first derivative 2.5e-5 in the
// interior, 8.3e-4 within half a window of the ends; second derivative
// 8.2e-3 interior, 1.2e-2 at the ends (the tests bound these at 5e-5, 1e-3,
// 1e-2, 1.5e-2). Polynomials of degree <= order are differentiated exactly
// (to rounding). White noise of standard deviation s gives a first
// derivative noise between 1 and 3 times s sqrt(12 / W^3) / dt (the rule for
// order 1-2; the test measures it for order 3).

#include <string>
#include <vector>

namespace qcar::fit {

struct SavitzkyGolayOptions {
  int window = 11;  // odd, >= order + 1 (>= 3)
  int order = 3;    // polynomial degree, 1..6; >= 2 for a second derivative

  bool IsValid(std::string* error) const;
};

// The derivative of `values` (uniformly spaced by dt > 0) of order
// `derivative` (0, 1 or 2). A signal shorter than the window is handled with
// the largest odd window that fits (and an order lowered to window - 1); a
// signal of fewer than 3 samples has zero derivatives.
std::vector<double> SavitzkyGolay(const std::vector<double>& values, double dt, int derivative,
                                  const SavitzkyGolayOptions& options);

// Central differences, as the IDIM reference scripts differentiate: interior
// (v[i+1] - v[i-1]) / (2 dt), one-sided first differences at the two ends
// (numpy.gradient's rule). Exact for polynomials of degree <= 2 in the
// interior; a second derivative is taken by applying it twice, which is the
// stencil (v[i+2] - 2 v[i] + v[i-2]) / (4 dt^2) in the interior. Fewer than
// 2 samples give zeros.
std::vector<double> CentralDifference(const std::vector<double>& values, double dt);

}  // namespace qcar::fit
