#pragma once
// The response metrics of one run, accumulated sample by sample.
//
// Both the scalar driver (sim/simulator.cc, Simulate) and the batched engine
// (sim/batch.h, one observer per sweep member) feed the same observer with the
// state, its derivative and the forces at every step, so that a metric is
// defined in exactly one place and the two paths report bitwise the same
// numbers. The observer is plain scalar code: it costs a few nanoseconds per
// sample, next to the integration itself.
//
// Also here: the domain monitor (time spent outside a law's fitted domain),
// the divergence test and its message, and the table of metric names and
// units that the command-line tools print and the sweep records.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "model/force_law.h"
#include "sim/iso2631.h"
#include "sim/quarter_car.h"
#include "sim/road.h"

namespace qcar::sim {

// Time spent outside a law's fitted domain (vehicle scale, SI).
struct DomainExcursion {
  std::string component;   // "spring", "damper", "tire"
  std::string quantity;    // "compression [m]" or "shortening rate [m/s]"
  double lower = 0.0, upper = 0.0;  // the domain
  bool static_point_outside = false;
  double time_outside = 0.0;        // s
  double max_beyond = 0.0;          // how far past the nearer bound, SI
  double first_time = -1.0;         // s, -1 if never
  double min_value = 0.0, max_value = 0.0;  // range the input covered
};

struct Metrics {
  double sprung_displacement_peak = 0, sprung_displacement_rms = 0;    // m
  double sprung_acceleration_peak = 0, sprung_acceleration_rms = 0;    // m/s^2
  double sprung_acceleration_wk_rms = 0;                               // m/s^2, ISO 2631-1 Wk
  double unsprung_displacement_peak = 0, unsprung_displacement_rms = 0;  // m
  double suspension_travel_peak_to_peak = 0;                           // m
  double dynamic_tire_load_rms_ratio = 0;  // RMS(F_t - F_static) / F_static
  double lift_off_time = 0;                // s with zero contact force
  int lift_off_events = 0;
  double first_lift_off = -1;              // s, -1 if none
  // Steps only.
  bool is_step = false;
  double overshoot_percent = 0;            // of x_s above the step height
  std::optional<double> settling_time;     // s after the step starts, 2 % band
};

// A metric by name, for tables and sweeps: its key (as in `qcar sim --json`),
// its unit and how to read it (nullopt when the run does not define it, e.g.
// a settling time that never came).
struct MetricDefinition {
  const char* key;
  const char* unit;
  std::optional<double> (*value)(const Metrics&);
};
// Every metric the simulator reports, in a fixed order.
const std::vector<MetricDefinition>& MetricDefinitions();
// nullptr when unknown.
const MetricDefinition* FindMetric(const std::string& key);

// Watches one law input against its domain after every step. With
// stop_outside (Extrapolation::kError) it throws InputError the first time the
// input leaves the domain.
class DomainMonitor {
 public:
  DomainMonitor(std::string component, std::string quantity, const model::ForceLaw& law, bool stop_outside);

  void Observe(double value, double t, double dt) {
    excursion_.min_value = std::min(excursion_.min_value, value);
    excursion_.max_value = std::max(excursion_.max_value, value);
    const double beyond = value < excursion_.lower ? excursion_.lower - value
                          : value > excursion_.upper ? value - excursion_.upper
                                                     : 0.0;
    if (beyond <= 0.0) return;
    Outside(value, beyond, t, dt);
  }

  const DomainExcursion& excursion() const { return excursion_; }
  DomainExcursion& excursion() { return excursion_; }

 private:
  void Outside(double value, double beyond, double t, double dt);

  DomainExcursion excursion_;
  bool stop_outside_;
};

// Accumulates the metrics and domain excursions of one run with step h.
class MetricsObserver {
 public:
  MetricsObserver(const QuarterCarParameters& parameters, double static_tire_force, const std::optional<StepRoad>& step,
                  double h);

  // The sample at time t: state y, its derivative, the road height and the
  // forces there. Throws InputError for a domain excursion under kError.
  // Compiled once (sim/metrics.cc), not inline: the scalar and batched
  // paths then run the very same instructions on the same samples, so their
  // metrics agree bitwise whatever the compiler fuses (a * b + c into FMA).
  void Observe(double t, const State& y, const State& dydt, const QuarterCarForces& f);

  // The metrics after `samples` observations ending in state y_final at
  // t_end; appends the run's warnings (lift-off, settling, domains).
  void Finish(const State& y_final, double t_end, std::int64_t samples, Metrics& metrics,
              std::vector<DomainExcursion>& domains, std::vector<std::string>& warnings) const;

 private:
  double h_;
  double static_tire_force_;
  std::optional<StepRoad> step_;
  Metrics m_;
  WkFilter wk_;
  double sum_xs2_ = 0, sum_as2_ = 0, sum_wk2_ = 0, sum_xu2_ = 0, sum_dt2_ = 0;
  double travel_min_ = std::numeric_limits<double>::infinity();
  double travel_max_ = -std::numeric_limits<double>::infinity();
  double step_peak_ = -std::numeric_limits<double>::infinity();
  double last_outside_band_ = -1;
  bool in_contact_ = true;
  std::int64_t airborne_steps_ = 0;
  DomainMonitor spring_domain_, damper_domain_, tire_domain_;
};

// A displacement beyond `limit` (m) or a non-finite state component.
inline bool Diverged(const State& y, double limit) {
  for (double v : y) {
    if (!std::isfinite(v)) return true;
  }
  return !(std::abs(y[kSprungPosition]) < limit && std::abs(y[kUnsprungPosition]) < limit);
}

// What a diverging run reports; `which` qualifies the run ("" or e.g. " (in
// the dt/2 error-estimate run)").
std::string DivergenceMessage(double t, const State& y, double limit, double h, const char* which);

}  // namespace qcar::sim
