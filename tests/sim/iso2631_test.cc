// The ISO 2631-1 Wk weighting.

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/iso2631.h"

namespace qcar::sim {
namespace {

// ISO 2631-1:1997, Table 3, Wk (factors x 1000) at one-third-octave centre
// frequencies.
struct Tabulated {
  double f, wk;
};
constexpr Tabulated kTable[] = {{0.5, 418}, {1.0, 482}, {2.0, 531}, {4.0, 967}, {5.0, 1039},
                                {8.0, 1036}, {16.0, 768}, {31.5, 405}, {63.0, 186}, {100.0, 88.7}};

TEST(Wk, AnalogGainMatchesTheStandardsTable) {
  for (const Tabulated& row : kTable) {
    // The table is rounded to three digits.
    EXPECT_NEAR(1000 * WkGain(row.f), row.wk, 0.006 * row.wk) << row.f << " Hz";
  }
}

TEST(Wk, DiscreteFilterFollowsTheAnalogGain) {
  // 1 kHz is the default dt of the light preset (1 ms); 2 kHz a finer one.
  for (const double fs : {1000.0, 2000.0})
  for (const Tabulated& row : kTable) {
    if (row.f > 80) continue;
    WkFilter filter(fs);
    // Settle for 20 s (the 0.4 Hz band limit is slow), then measure RMS over
    // a whole number of periods.
    const double settle = 20.0, periods = std::ceil(10 * row.f);
    const auto n_settle = static_cast<long>(settle * fs);
    const auto n_measure = static_cast<long>(std::llround(periods / row.f * fs));
    double sum = 0;
    for (long i = 0; i < n_settle + n_measure; ++i) {
      const double y = filter(std::sin(2 * std::numbers::pi * row.f * static_cast<double>(i) / fs));
      if (i >= n_settle) sum += y * y;
    }
    const double gain = std::sqrt(2 * sum / static_cast<double>(n_measure));
    EXPECT_NEAR(gain, WkGain(row.f), 0.01 * WkGain(row.f)) << row.f << " Hz at " << fs << " Hz sampling";
  }
}

}  // namespace
}  // namespace qcar::sim
