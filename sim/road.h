#pragma once
// Road inputs: the height r(t) under the tire, in metres, upward positive,
// measured from the road's level at t = 0 (so that the run starts from the
// static equilibrium on level road), and its slope dr/dt (m/s), which a
// rate-dependent tire effect (tire damping c de/dt, de/dt = dr/dt - v_u)
// needs at every RK stage.
//
// Slopes are those of the height as it is evaluated, so the two stay
// consistent: the exact derivative of a sine, a smooth step and a bump; for
// a sampled road the derivative of its interpolant (the cell's chord for
// linear interpolation, 0 where end values are held; the Catmull-Rom
// cubic's derivative for ISO 8608). An ideal step (rise 0) has slope 0:
// its jump's derivative is a Dirac impulse, which the simulator does not
// apply (a damped tire would take the impulse c H on the wheel); the
// drivers integrate across the jump in two pieces, each on a level road.
// Give the step a rise (the quintic, whose slope is exact) to run a damped
// tire over it.
//
// Specs (`qcar sim --road SPEC`; numbers in SI, key=value pairs separated by
// commas, in any order):
//   sine:amplitude=A,frequency=F          r = A sin(2 pi F t)
//   step:height=H[,rise=T][,start=T0]     ideal step at T0 (default 0) or, with
//                                         rise T > 0, the quintic smooth step
//                                         H (10 s^3 - 15 s^4 + 6 s^5), s = (t - T0)/T,
//                                         continuous in slope and curvature
//   bump:height=H,length=L[,shape=cosine|double-cosine][,speed=V][,start=X]
//                                         a raised-cosine bump H (1 - cos(2 pi x / L)) / 2
//                                         over 0 <= x <= L, or two of them back to
//                                         back (double-cosine, 2 L long), where
//                                         x = V t - X is the distance past the bump's
//                                         start X (default 0 m); V defaults to 10 m/s
//   iso8608:class=A..H,speed=V[,seed=S][,length=L]
//                                         random road of ISO 8608 class A..H driven at
//                                         V m/s, seed S (default 1), periodic with
//                                         period L m (default max(200 m, V t_end))
//   file:PATH.csv[,speed=V]               profile from a CSV file: the first column is
//                                         time (t [s]) or distance (x [m], needs
//                                         speed=V); the height is the column named
//                                         road, z, r, height or profile, else the
//                                         second; units from the header ("z [mm]"),
//                                         SI without one; linear interpolation,
//                                         end values held
//
// ISO 8608 spectral convention. Gd(n) is the one-sided displacement PSD in
// spatial frequency n (cycles/m), so that the variance is the integral of Gd
// over 0 < n < inf; each class has Gd(n) = Gd(n0) (n / n0)^-2, n0 = 0.1
// cycles/m, with Gd(n0) = 16e-6 m^3 for class A and 4x more per class (the
// geometric mean of the class band; B 64e-6, C 256e-6, ... H 262144e-6). A
// profile is realised by harmonic superposition,
//   r(x) = sum_i sqrt(2 Gd(n_i) dn) cos(2 pi n_i x + phi_i),
// n_i = i dn with dn = 1/L over ISO 8608's band 0.011..2.83 cycles/m, phases
// phi_i independent and uniform on [0, 2 pi) from std::mt19937_64(seed)
// (53-bit fractions, so the same seed gives the same road on every platform).
// It is tabulated every 1/(16 * 2.83) m and interpolated by cubic Hermite
// (Catmull-Rom) splines.

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "model/table.h"
#include "sim/road_point.h"

namespace qcar::sim {

struct SineRoad {
  double amplitude = 0.0, frequency = 0.0;
};
struct StepRoad {
  double height = 0.0, rise = 0.0, start = 0.0;
};
struct BumpRoad {
  double height = 0.0, length = 0.0, speed = 10.0, start = 0.0;
  bool double_cosine = false;
};
// Samples at uniform or non-uniform abscissae (time, s).
struct SampledRoad {
  std::vector<double> time;    // strictly increasing
  std::vector<double> height;  // m
  bool cubic = false;          // uniform spacing, Catmull-Rom (else linear)
  double period = 0.0;         // > 0: r(t + period) = r(t)
};

// Linear interpolation of samples (x strictly increasing) at `at`, the end
// values held outside them: a file road's rule, and a schedule's.
double InterpolateHeld(const std::vector<double>& x, const std::vector<double>& y, double at);
// Its derivative: the slope of the cell holding `at` (the cell starting at
// `at` on a sample), 0 outside the samples where the end values are held.
double InterpolateHeldSlope(const std::vector<double>& x, const std::vector<double>& y, double at);

// A scheduling input over the run's time (qcar sim --schedule): the value a
// scheduled law's parameters depend on (model/component_model.h,
// ScheduleInput), constant or sampled on the road's time base and
// interpolated linearly, end values held (InterpolateHeld).
struct ScheduleSignal {
  std::string role;           // "voltage"
  std::vector<double> time;   // s, strictly increasing; empty for a constant
  std::vector<double> value;  // SI; one value for a constant
  double At(double t) const { return time.empty() ? value.front() : InterpolateHeld(time, value, t); }
};

class Road {
 public:
  // Parses a spec; `t_end` sizes the default ISO 8608 length; `csv` is the
  // dialect of a `file:` profile (default: detected). Throws InputError
  // (field "--road") naming the problem and the accepted forms.
  static Road Parse(const std::string& spec, double t_end, const model::CsvOptions& csv = {});

  // r(t), m.
  double operator()(double t) const;
  // dr/dt at t, m/s (see the note above for ideal steps and sampled roads).
  double Slope(double t) const;
  RoadPoint PointAt(double t) const { return {(*this)(t), Slope(t)}; }

  const std::string& spec() const { return spec_; }
  // The CSV dialect a `file:` profile was read in (to be stated); none for
  // other roads.
  const std::optional<model::CsvFormat>& file_format() const { return file_format_; }
  // The highest frequency (Hz) the road puts in, for choosing dt; 0 if none
  // can be resolved (an ideal step).
  double highest_frequency() const { return highest_frequency_; }
  // For steps: the final height and when the step starts and ends rising.
  std::optional<StepRoad> step() const;
  // When the road jumps (an ideal step, rise 0, starting at t > 0), else
  // nullopt. The drivers integrate across it in two pieces (sim/simulator.h,
  // StepAcrossJump): RK4 is fourth order only where its input is smooth.
  std::optional<double> jump_time() const;
  // r(t-), the limit from the left: r(t) everywhere but at the jump, where it
  // is the height before it.
  double LeftLimit(double t) const;
  // Bytes the road's tables hold (sampled roads), for memory budgets.
  std::size_t memory_bytes() const;

  // The ISO 8608 reference: Gd(n) of a class letter (throws for others).
  static double Iso8608Psd(char road_class, double n);
  // The realised profile of an ISO 8608 road as a function of distance, for
  // tests; empty for other roads.
  const std::vector<double>& iso_distance_samples() const { return iso_samples_; }
  double iso_sample_spacing() const { return iso_spacing_; }

 private:
  std::string spec_;
  std::optional<model::CsvFormat> file_format_;
  std::variant<SineRoad, StepRoad, BumpRoad, SampledRoad> shape_;
  double offset_ = 0.0;  // subtracted so that r(0) = 0
  double highest_frequency_ = 0.0;
  std::vector<double> iso_samples_;
  double iso_spacing_ = 0.0;
};

}  // namespace qcar::sim
