#pragma once
// Does the differentiator pass the record's motion? The rates a law sees
// (velocity from a position, acceleration) come from a smoothing
// differentiator (fit/differentiate.h), which attenuates what is fast for its
// window: a Savitzky-Golay window spanning a period of the input returns a
// small fraction of the true rate, and the fit then finds nonsense (a
// negative mass) with no other sign of trouble.
//
// Method. The dominant input frequency f0 is the periodogram peak
// (fit/diagnostics.h, FindDominantFrequency) of the signal that is
// differentiated (the position column for --x-is-position, else the input)
// on the longest segment. Each differentiator's gain at f0 is measured by
// running it on a sampled sine at f0 and the record's step (the interior,
// away from the window's reach of the ends), for every derivative order the
// record takes: |gain - 1| is its error; 0 is a perfect differentiator.
// (Central differences have the known gain sin(w dt)/(w dt) for a first
// derivative, and its square for the second; the tests check the
// measurement against it.) A differentiator is adequate when its error is at
// most `max_gain_error` (0.1) at f0.
//
// Choice. Unless the user chose one, Savitzky-Golay (its window and order)
// is kept when adequate, since it also smooths the noise; else central
// differences when they are adequate; else the one with the smaller error,
// with a warning that none is adequate (the record is undersampled for its
// rates: filter, or sample faster).

#include <string>
#include <vector>

#include "fit/differentiate.h"
#include "fit/record.h"

namespace qcar::fit {

struct BandwidthOptions {
  double max_gain_error = 0.1;
  bool IsValid(std::string* error) const;
};

// |gain - 1| of a differentiator (central differences, else Savitzky-Golay
// with `sg`) for derivative order 1 or 2 at f_over_fs = f dt (< 0.5).
double DifferentiatorGainError(bool central_differences, const SavitzkyGolayOptions& sg, double f_over_fs,
                               int derivative);

struct DifferentiatorCheck {
  double dominant_hz = 0;           // NaN without time or enough samples
  double samples_per_period = 0;    // 1 / (f0 dt)
  double savitzky_golay_error = 0;  // worst over the derivative orders taken
  double central_error = 0;
  bool savitzky_golay_adequate = false, central_adequate = false;
};

// `record` is built (its samples carry the signal differentiated: the
// displacement for a position input, else x). `x_is_position` means two
// derivative orders are taken; `decimate` is the record's decimation factor
// (the rates were taken at the step before it).
DifferentiatorCheck CheckDifferentiators(const Record& record, bool x_is_position, const SavitzkyGolayOptions& sg,
                                         int decimate, const BandwidthOptions& options);

}  // namespace qcar::fit
