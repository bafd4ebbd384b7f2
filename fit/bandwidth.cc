#include "fit/bandwidth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "fit/diagnostics.h"

namespace qcar::fit {

bool BandwidthOptions::IsValid(std::string* error) const {
  if (!(max_gain_error > 0 && max_gain_error < 1)) {
    if (error) *error = "the largest differentiator gain error must be in (0, 1)";
    return false;
  }
  return true;
}

double DifferentiatorGainError(bool central_differences, const SavitzkyGolayOptions& sg, double f_over_fs,
                               int derivative) {
  if (!(f_over_fs > 0 && f_over_fs < 0.5)) return std::numeric_limits<double>::infinity();
  const double w = 2 * std::numbers::pi * f_over_fs;  // radians per sample; dt = 1
  // Enough samples for several periods and windows; the ends are skipped.
  const int margin = 2 * std::max(sg.window, 3);
  const int n = std::max(2 * margin + static_cast<int>(std::ceil(8 / f_over_fs)), 4 * margin);
  std::vector<double> signal(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) signal[i] = std::sin(w * i + 0.4);
  std::vector<double> d;
  if (central_differences) {
    d = CentralDifference(signal, 1.0);
    if (derivative == 2) d = CentralDifference(d, 1.0);
  } else {
    d = SavitzkyGolay(signal, 1.0, derivative, sg);
  }
  // The amplitude of the interior derivative against w^derivative, by
  // least squares on sin and cos of the same phase.
  double ss = 0, cc = 0, sc = 0, sd = 0, cd = 0;
  for (int i = margin; i < n - margin; ++i) {
    const double s = std::sin(w * i + 0.4), c = std::cos(w * i + 0.4);
    ss += s * s;
    cc += c * c;
    sc += s * c;
    sd += s * d[i];
    cd += c * d[i];
  }
  const double det = ss * cc - sc * sc;
  const double a = (cc * sd - sc * cd) / det, b = (ss * cd - sc * sd) / det;
  const double gain = std::hypot(a, b) / std::pow(w, derivative);
  return std::abs(gain - 1);
}

DifferentiatorCheck CheckDifferentiators(const Record& record, bool x_is_position, const SavitzkyGolayOptions& sg,
                                         int decimate, const BandwidthOptions& options) {
  DifferentiatorCheck check;
  check.dominant_hz = std::numeric_limits<double>::quiet_NaN();
  if (!record.traits.has_time || !(record.traits.dt_median > 0)) return check;
  const auto [begin, length] = record.LongestSegment();
  std::vector<double> signal;
  for (int i = begin; i < begin + length; ++i) {
    signal.push_back(x_is_position ? record.samples[i].displacement : record.samples[i].x);
  }
  const double dt = record.traits.dt_median;
  check.dominant_hz = FindDominantFrequency(signal, dt).frequency_hz;
  if (!std::isfinite(check.dominant_hz)) return check;
  const double f = check.dominant_hz * dt / std::max(decimate, 1);
  check.samples_per_period = 1 / f;
  for (int derivative = 1; derivative <= (x_is_position ? 2 : 1); ++derivative) {
    check.savitzky_golay_error = std::max(check.savitzky_golay_error, DifferentiatorGainError(false, sg, f, derivative));
    check.central_error = std::max(check.central_error, DifferentiatorGainError(true, sg, f, derivative));
  }
  check.savitzky_golay_adequate = check.savitzky_golay_error <= options.max_gain_error;
  check.central_adequate = check.central_error <= options.max_gain_error;
  return check;
}

}  // namespace qcar::fit
