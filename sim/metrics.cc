#include "sim/metrics.h"

#include <sstream>

#include "model/error.h"

namespace qcar::sim {
namespace {

std::string Number(double value, int precision = 6) {
  std::ostringstream out;
  out.precision(precision);
  out << value;
  return out.str();
}

}  // namespace

const std::vector<MetricDefinition>& MetricDefinitions() {
  using O = std::optional<double>;
  static const std::vector<MetricDefinition> table = {
      {"sprung_displacement_peak", "m", [](const Metrics& m) -> O { return m.sprung_displacement_peak; }},
      {"sprung_displacement_rms", "m", [](const Metrics& m) -> O { return m.sprung_displacement_rms; }},
      {"sprung_acceleration_peak", "m/s^2", [](const Metrics& m) -> O { return m.sprung_acceleration_peak; }},
      {"sprung_acceleration_rms", "m/s^2", [](const Metrics& m) -> O { return m.sprung_acceleration_rms; }},
      {"sprung_acceleration_wk_rms", "m/s^2", [](const Metrics& m) -> O { return m.sprung_acceleration_wk_rms; }},
      {"unsprung_displacement_peak", "m", [](const Metrics& m) -> O { return m.unsprung_displacement_peak; }},
      {"unsprung_displacement_rms", "m", [](const Metrics& m) -> O { return m.unsprung_displacement_rms; }},
      {"suspension_travel_peak_to_peak", "m",
       [](const Metrics& m) -> O { return m.suspension_travel_peak_to_peak; }},
      {"dynamic_tire_load_rms_ratio", "1", [](const Metrics& m) -> O { return m.dynamic_tire_load_rms_ratio; }},
      {"lift_off_time", "s", [](const Metrics& m) -> O { return m.lift_off_time; }},
      {"lift_off_events", "1", [](const Metrics& m) -> O { return static_cast<double>(m.lift_off_events); }},
      {"first_lift_off", "s",
       [](const Metrics& m) -> O { return m.first_lift_off < 0 ? O() : O(m.first_lift_off); }},
      {"overshoot_percent", "%", [](const Metrics& m) -> O { return m.is_step ? O(m.overshoot_percent) : O(); }},
      {"settling_time", "s", [](const Metrics& m) -> O { return m.is_step ? m.settling_time : O(); }},
  };
  return table;
}

const MetricDefinition* FindMetric(const std::string& key) {
  for (const MetricDefinition& d : MetricDefinitions()) {
    if (key == d.key) return &d;
  }
  return nullptr;
}

std::string DomainStopMessage(const std::string& component, const std::string& quantity, double lower, double upper,
                              double t, double value) {
  return component + " left its fitted domain [" + Number(lower) + ", " + Number(upper) + "] (" + quantity +
         ") at t = " + Number(t) + " s with " + Number(value) +
         "; the policy is 'error' (use --extrapolate linear or polynomial to go on)";
}

void MetricsObserver::Observe(double t, const State& y, const State& dydt, const QuarterCarForces& f) {
  lanes_.Observe(&t, {&y[kSprungPosition], &y[kUnsprungPosition], &dydt[kSprungVelocity], &f.spring_compression,
                     &f.damper_rate, &f.tire_compression, &f.tire_force}, 1);
  if (lanes_.any_stop()) {
    if (std::string why = lanes_.StopMessage(0); !why.empty()) throw model::InputError("", 0, "--extrapolate", why);
  }
}

void FinishMetrics(const LaneTotals& a, double x_s_final, double t_end, std::int64_t samples_taken,
                   std::vector<DomainExcursion> excursions, Metrics& m, std::vector<DomainExcursion>& domains,
                   std::vector<std::string>& warnings) {
  m = Metrics{};
  m.is_step = a.has_step;
  const double samples = static_cast<double>(samples_taken);
  m.sprung_displacement_peak = a.xs_peak;
  m.sprung_acceleration_peak = a.as_peak;
  m.unsprung_displacement_peak = a.xu_peak;
  m.sprung_displacement_rms = std::sqrt(a.sum_xs2 / samples);
  m.unsprung_displacement_rms = std::sqrt(a.sum_xu2 / samples);
  m.sprung_acceleration_rms = std::sqrt(a.sum_as2 / samples);
  m.sprung_acceleration_wk_rms = std::sqrt(a.sum_wk2 / samples);
  m.suspension_travel_peak_to_peak = a.travel_max - a.travel_min;
  m.dynamic_tire_load_rms_ratio = a.static_tire_force > 0 ? std::sqrt(a.sum_dt2 / samples) / a.static_tire_force : 0.0;
  m.lift_off_events = static_cast<int>(a.lift_off_events);
  m.first_lift_off = a.first_lift_off;
  m.lift_off_time = a.airborne_steps * a.h;
  if (a.has_step) {
    const double height = std::abs(a.step_height);
    m.overshoot_percent = std::max(0.0, 100.0 * (a.step_peak - height) / height);
    const double final_error = std::abs(x_s_final - a.step_height);
    if (final_error <= 0.02 * height) {
      m.settling_time = std::max(0.0, (a.last_outside_band < 0 ? 0.0 : a.last_outside_band + a.h) - a.step_start);
    } else {
      warnings.push_back("x_s has not settled within 2 % of the step height by t_end = " + Number(t_end) +
                         " s: no settling time");
    }
  }
  if (m.lift_off_events > 0) {
    warnings.push_back("the tire lifted off " + std::to_string(m.lift_off_events) + " time(s), " +
                       Number(m.lift_off_time) + " s in total (first at t = " + Number(m.first_lift_off) + " s)");
  }
  for (DomainExcursion& e : excursions) {
    if (e.time_outside > 0) {
      warnings.push_back(e.component + " outside its fitted domain [" + Number(e.lower) + ", " + Number(e.upper) +
                         "] (" + e.quantity + ") for " + Number(e.time_outside) + " s (" +
                         Number(100.0 * e.time_outside / t_end, 3) + " % of the run), at most " +
                         Number(e.max_beyond) + " beyond it, first at t = " + Number(e.first_time) + " s");
    }
    domains.push_back(std::move(e));
  }
}

std::string DivergenceMessage(double t, const State& y, double limit, double h, const char* which) {
  return std::string("the simulation diverged") + which + " at t = " + Number(t) + " s (x_s = " +
         Number(y[kSprungPosition]) + " m, x_u = " + Number(y[kUnsprungPosition]) + " m; limit " + Number(limit) +
         " m or NaN). Reduce --dt (now " + Number(h) + " s) or bound the laws outside their domain with --extrapolate linear";
}

}  // namespace qcar::sim
