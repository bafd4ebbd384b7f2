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

DomainMonitor::DomainMonitor(std::string component, std::string quantity, const model::ForceLaw& law,
                             bool stop_outside)
    : stop_outside_(stop_outside) {
  excursion_.component = std::move(component);
  excursion_.quantity = std::move(quantity);
  excursion_.lower = law.lower();
  excursion_.upper = law.upper();
  excursion_.min_value = std::numeric_limits<double>::infinity();
  excursion_.max_value = -std::numeric_limits<double>::infinity();
}

void DomainMonitor::Outside(double value, double beyond, double t, double dt) {
  if (excursion_.first_time < 0) excursion_.first_time = t;
  excursion_.time_outside += dt;
  excursion_.max_beyond = std::max(excursion_.max_beyond, beyond);
  if (stop_outside_) {
    throw model::InputError("", 0, "--extrapolate",
                            excursion_.component + " left its fitted domain [" + Number(excursion_.lower) + ", " +
                                Number(excursion_.upper) + "] (" + excursion_.quantity + ") at t = " + Number(t) +
                                " s with " + Number(value) +
                                "; the policy is 'error' (use --extrapolate linear or polynomial to go on)");
  }
}

MetricsObserver::MetricsObserver(const QuarterCarParameters& p, double static_tire_force,
                                 const std::optional<StepRoad>& step, double h)
    : h_(h),
      static_tire_force_(static_tire_force),
      step_(step),
      wk_(1.0 / h),
      spring_domain_("spring", "compression [m]", p.spring, p.spring.extrapolation() == model::Extrapolation::kError),
      damper_domain_("damper", "shortening rate [m/s]", p.damper,
                     p.spring.extrapolation() == model::Extrapolation::kError),
      tire_domain_("tire", "compression [m]", p.tire, p.spring.extrapolation() == model::Extrapolation::kError) {
  m_.is_step = step.has_value();
  spring_domain_.excursion().static_point_outside = !p.spring.Contains(p.spring_static_compression);
  damper_domain_.excursion().static_point_outside = !p.damper.Contains(0.0);
  tire_domain_.excursion().static_point_outside = !p.tire.Contains(p.tire_static_compression);
}

void MetricsObserver::Observe(double t, const State& y, const State& dydt, const QuarterCarForces& f) {
  const double a_s = dydt[kSprungVelocity];
  const double travel = y[kSprungPosition] - y[kUnsprungPosition];
  const double abs_xs = std::abs(y[kSprungPosition]);
  const double abs_as = std::abs(a_s);
  const double abs_xu = std::abs(y[kUnsprungPosition]);
  m_.sprung_displacement_peak = std::max(m_.sprung_displacement_peak, abs_xs);
  m_.sprung_acceleration_peak = std::max(m_.sprung_acceleration_peak, abs_as);
  m_.unsprung_displacement_peak = std::max(m_.unsprung_displacement_peak, abs_xu);
  sum_xs2_ += y[kSprungPosition] * y[kSprungPosition];
  sum_xu2_ += y[kUnsprungPosition] * y[kUnsprungPosition];
  sum_as2_ += a_s * a_s;
  const double weighted = wk_(a_s);
  sum_wk2_ += weighted * weighted;
  travel_min_ = std::min(travel_min_, travel);
  travel_max_ = std::max(travel_max_, travel);
  const double dynamic = f.tire_force - static_tire_force_;
  sum_dt2_ += dynamic * dynamic;
  const bool contact = f.tire_force > 0.0;
  if (!contact) {
    ++airborne_steps_;
    if (in_contact_) {
      ++m_.lift_off_events;
      if (m_.first_lift_off < 0) m_.first_lift_off = t;
    }
  }
  in_contact_ = contact;
  if (step_) {
    const double sign = step_->height > 0 ? 1.0 : -1.0;
    step_peak_ = std::max(step_peak_, sign * y[kSprungPosition]);
    if (std::abs(y[kSprungPosition] - step_->height) > 0.02 * std::abs(step_->height)) last_outside_band_ = t;
  }
  spring_domain_.Observe(f.spring_compression, t, h_);
  damper_domain_.Observe(f.damper_rate, t, h_);
  if (contact) tire_domain_.Observe(f.tire_compression, t, h_);
}


void MetricsObserver::Finish(const State& y, double t_end, std::int64_t samples_taken, Metrics& m,
                             std::vector<DomainExcursion>& domains, std::vector<std::string>& warnings) const {
  m = m_;
  const double samples = static_cast<double>(samples_taken);
  m.sprung_displacement_rms = std::sqrt(sum_xs2_ / samples);
  m.unsprung_displacement_rms = std::sqrt(sum_xu2_ / samples);
  m.sprung_acceleration_rms = std::sqrt(sum_as2_ / samples);
  m.sprung_acceleration_wk_rms = std::sqrt(sum_wk2_ / samples);
  m.suspension_travel_peak_to_peak = travel_max_ - travel_min_;
  m.dynamic_tire_load_rms_ratio = static_tire_force_ > 0 ? std::sqrt(sum_dt2_ / samples) / static_tire_force_ : 0.0;
  m.lift_off_time = static_cast<double>(airborne_steps_) * h_;
  if (step_) {
    const double height = std::abs(step_->height);
    m.overshoot_percent = std::max(0.0, 100.0 * (step_peak_ - height) / height);
    const double final_error = std::abs(y[kSprungPosition] - step_->height);
    if (final_error <= 0.02 * height) {
      m.settling_time = std::max(0.0, (last_outside_band_ < 0 ? 0.0 : last_outside_band_ + h_) - step_->start);
    } else {
      warnings.push_back("x_s has not settled within 2 % of the step height by t_end = " + Number(t_end) +
                         " s: no settling time");
    }
  }
  if (m.lift_off_events > 0) {
    warnings.push_back("the tire lifted off " + std::to_string(m.lift_off_events) + " time(s), " +
                       Number(m.lift_off_time) + " s in total (first at t = " + Number(m.first_lift_off) + " s)");
  }
  for (const DomainMonitor* monitor : {&spring_domain_, &damper_domain_, &tire_domain_}) {
    const DomainExcursion& e = monitor->excursion();
    domains.push_back(e);
    if (e.time_outside > 0) {
      warnings.push_back(e.component + " outside its fitted domain [" + Number(e.lower) + ", " + Number(e.upper) +
                         "] (" + e.quantity + ") for " + Number(e.time_outside) + " s (" +
                         Number(100.0 * e.time_outside / t_end, 3) + " % of the run), at most " +
                         Number(e.max_beyond) + " beyond it, first at t = " + Number(e.first_time) + " s");
    }
  }
}

std::string DivergenceMessage(double t, const State& y, double limit, double h, const char* which) {
  return std::string("the simulation diverged") + which + " at t = " + Number(t) + " s (x_s = " +
         Number(y[kSprungPosition]) + " m, x_u = " + Number(y[kUnsprungPosition]) + " m; limit " + Number(limit) +
         " m or NaN). Reduce --dt (now " + Number(h) + " s) or bound the laws outside their domain with --extrapolate linear";
}

}  // namespace qcar::sim
