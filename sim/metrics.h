#pragma once
// The response metrics of one run, accumulated sample by sample.
//
// Both the scalar driver (sim/simulator.cc, Simulate) and the batched engine
// (sim/batch.h, one observer per batch of sweep members) feed the same
// observer, LaneMetricsObserver<W>, with the state, its derivative and the
// forces at every step, so that a metric is defined in exactly one place and
// the two paths report the same numbers: the batched engine instantiates it
// at its lane count, the scalar path at W = 1 (MetricsObserver).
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
#include "sim/lane_vector.h"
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

// Whether `test(l)` holds for some lane l < W: a branch-free OR over the
// lanes (64-bit flags, the width of the doubles tested, so it vectorizes).
template <int W, class Test>
inline bool AnyLane(const Test& test) {
  std::int64_t any = 0;
  for (int l = 0; l < W; ++l) any |= test(l) ? std::int64_t{1} : std::int64_t{0};
  return any != 0;
}

// The inputs of one sample for W lanes: each pointer addresses W values,
// lane l at [l] (the batched engine's structure of arrays; W = 1 for the
// scalar path, pointing into its State and QuarterCarForces).
struct LaneSample {
  const double* x_s;                 // sprung displacement, m
  const double* x_u;                 // unsprung displacement, m
  const double* a_s;                 // sprung acceleration, m/s^2
  const double* spring_compression;  // m
  const double* damper_rate;         // m/s
  const double* tire_compression;    // m
  const double* tire_force;          // N, the contact force
};

// Watches one law input of W lanes against each lane's domain after every
// step. A lane whose law stops outside its domain (Extrapolation::kError)
// records its first excursion; the driver asks Stopped() and ends that lane
// with StopMessage() (the scalar path throws it as InputError).
// The domains of a joint law's other regressors (model/joint_law.h) that
// the car's state gives, vehicle coordinates, SI: the damper's compression
// from static and the spring's compression rate, each watched like a law's
// input (stop: the run's policy is kError).
struct JointDomains {
  bool damper_stroke = false, spring_rate = false, stop = false;
  double damper_stroke_lower = 0, damper_stroke_upper = 0;
  double spring_rate_lower = 0, spring_rate_upper = 0;
};

// G, the lane-vector width, as in WkFilterLanes (sim/iso2631.h): a template
// parameter, so that units built for different register widths instantiate
// different classes.
template <int W, int G = kLaneGroup<W>>
class DomainMonitorLanes {
 public:
  DomainMonitorLanes(const char* component, const char* quantity) : component_(component), quantity_(quantity) {
    for (int l = 0; l < W; ++l) {
      lower_[l] = -std::numeric_limits<double>::infinity();
      upper_[l] = std::numeric_limits<double>::infinity();
      min_[l] = std::numeric_limits<double>::infinity();
      max_[l] = -std::numeric_limits<double>::infinity();
      time_outside_[l] = max_beyond_[l] = first_value_[l] = 0.0;
      first_time_[l] = -1.0;
      stop_[l] = false;
      static_outside_[l] = false;
    }
  }

  void Set(int l, const model::ForceLaw& law, double static_point) {
    lower_[l] = law.lower();
    upper_[l] = law.upper();
    stop_[l] = law.extrapolation() == model::Extrapolation::kError;
    static_outside_[l] = !law.Contains(static_point);
    any_stop_ = any_stop_ || stop_[l];
  }

  // A domain that is not a law's (JointDomains), with the point at rest.
  void SetRange(int l, double lower, double upper, bool stop, double static_point) {
    lower_[l] = lower;
    upper_[l] = upper;
    stop_[l] = stop;
    static_outside_[l] = !(static_point >= lower && static_point <= upper);
    any_stop_ = any_stop_ || stop;
  }

  // `count` samples of every lane, sample n of lane l (at time t[n]) value[n W + l], each
  // counted for lanes where `use` is null or use[n W + l] > 0.
  void Observe(const double* value, const double* use, const double* t, int count, double dt) {
    static_assert(W % G == 0);
    using V = LaneVector<G>;
    // Every lane's range, and whether some sample is outside its lane's
    // domain; the excursion bookkeeping only then (rare: most runs stay in
    // their laws' domains).
    std::int64_t any_outside = 0;
    for (int c = 0; c < W; c += G) {
      typename V::type lo = V::Load(&min_[c]), hi = V::Load(&max_[c]);
      const typename V::type lower = V::Load(&lower_[c]), upper = V::Load(&upper_[c]);
      typename V::mask outside{};
      for (int n = 0; n < count; ++n) {
        const typename V::type v = V::Load(value + n * W + c);
        const typename V::mask counted = use ? V::Load(use + n * W + c) > 0.0 : typename V::mask{} - 1;
        lo = counted ? V::Min(lo, v) : lo;
        hi = counted ? V::Max(hi, v) : hi;
        outside |= counted & ((v < lower) | (v > upper));
      }
      V::Store(&min_[c], lo);
      V::Store(&max_[c], hi);
      for (int l = 0; l < G; ++l) any_outside |= outside[l];
    }
    if (any_outside == 0) return;
    for (int n = 0; n < count; ++n) {
      for (int l = 0; l < W; ++l) {
        const double v = value[n * W + l];
        const bool counted = !use || use[n * W + l] > 0.0;
        const double beyond = v < lower_[l] ? lower_[l] - v : v > upper_[l] ? v - upper_[l] : 0.0;
        const bool outside = counted && beyond > 0.0;
        const bool first = outside && first_time_[l] < 0;
        first_value_[l] = first ? v : first_value_[l];
        first_time_[l] = first ? t[n] : first_time_[l];
        time_outside_[l] = outside ? time_outside_[l] + dt : time_outside_[l];
        max_beyond_[l] = outside ? std::max(max_beyond_[l], beyond) : max_beyond_[l];
      }
    }
  }

  // Whether some lane stops outside its domain (the driver checks Stopped then).
  bool any_stop() const { return any_stop_; }
  // Lane l stops outside its domain and has left it.
  bool Stopped(int l) const { return stop_[l] && first_time_[l] >= 0; }
  // When lane l first left its domain (s; -1 if never).
  double first_time(int l) const { return first_time_[l]; }
  // What the run reports when lane l stops (its first excursion).
  std::string StopMessage(int l) const;

  DomainExcursion Excursion(int l) const {
    DomainExcursion e;
    e.component = component_;
    e.quantity = quantity_;
    e.lower = lower_[l];
    e.upper = upper_[l];
    e.static_point_outside = static_outside_[l];
    e.time_outside = time_outside_[l];
    e.max_beyond = max_beyond_[l];
    e.first_time = first_time_[l];
    e.min_value = min_[l];
    e.max_value = max_[l];
    return e;
  }

 private:
  const char* component_;
  const char* quantity_;
  alignas(64) double lower_[W], upper_[W], min_[W], max_[W];
  alignas(64) double time_outside_[W], max_beyond_[W], first_time_[W], first_value_[W];
  bool stop_[W], static_outside_[W];
  bool any_stop_ = false;
};

// The message of a run stopped at its first excursion out of a law's domain.
std::string DomainStopMessage(const std::string& component, const std::string& quantity, double lower, double upper,
                              double t, double value);

template <int W, int G>
std::string DomainMonitorLanes<W, G>::StopMessage(int l) const {
  return DomainStopMessage(component_, quantity_, lower_[l], upper_[l], first_time_[l], first_value_[l]);
}

// Accumulates the metrics and domain excursions of W runs side by side, all
// with step h (W sweep members of one batch; W = 1 is MetricsObserver, the
// scalar path). Every metric is defined here once: each lane runs the same
// operations in the same order whatever W is, written without branches (a
// select per lane) so that the lane loops vectorize, and a lane's metrics
// equal those of the same run observed at W = 1 (tests/sweep/batch_test.cc
// checks bitwise, or 1e-12 relative should a compiler fuse a * b + c
// differently in the two instantiations).
template <int W, int G = kLaneGroup<W>>  // G: as in DomainMonitorLanes
class LaneMetricsObserver {
 public:
  explicit LaneMetricsObserver(double h) : h_(h), wk_(1.0 / h) {
    for (int l = 0; l < W; ++l) {
      static_tire_force_[l] = 0;
      step_height_[l] = step_sign_[l] = 0;
      has_step_[l] = false;
      xs_peak_[l] = as_peak_[l] = xu_peak_[l] = 0;
      sum_xs2_[l] = sum_as2_[l] = sum_wk2_[l] = sum_xu2_[l] = sum_dt2_[l] = 0;
      travel_min_[l] = std::numeric_limits<double>::infinity();
      travel_max_[l] = -std::numeric_limits<double>::infinity();
      step_peak_[l] = -std::numeric_limits<double>::infinity();
      last_outside_band_[l] = -1;
      in_contact_[l] = 1.0;
      airborne_steps_[l] = lift_off_events_[l] = 0;
      first_lift_off_[l] = -1;
    }
  }

  // Lane l observes the run of `parameters` with static contact force
  // `static_tire_force` (N) over a road with that step (if any).
  // `joint`: the domains of joint-law regressors to watch besides the laws' inputs.
  void SetLane(int l, const QuarterCarParameters& p, double static_tire_force, const std::optional<StepRoad>& step,
               const JointDomains& joint = {}) {
    static_tire_force_[l] = static_tire_force;
    has_step_[l] = step.has_value();
    step_height_[l] = step ? step->height : 0.0;
    step_sign_[l] = step && step->height > 0 ? 1.0 : -1.0;
    step_start_[l] = step ? step->start : 0.0;
    any_step_ = any_step_ || has_step_[l];
    spring_.Set(l, p.spring, p.spring_static_compression);
    damper_.Set(l, p.damper, 0.0);
    tire_.Set(l, p.tire, p.tire_static_compression);
    has_stroke_[l] = joint.damper_stroke;
    has_rate_[l] = joint.spring_rate;
    any_joint_ = any_joint_ || joint.damper_stroke || joint.spring_rate;
    if (joint.damper_stroke) {
      stroke_.SetRange(l, joint.damper_stroke_lower, joint.damper_stroke_upper, joint.stop, 0.0);
    }
    if (joint.spring_rate) rate_.SetRange(l, joint.spring_rate_lower, joint.spring_rate_upper, joint.stop, 0.0);
  }

  // Up to kMaxBlock samples a call.
  static constexpr int kMaxBlock = 32;

  // `count` samples of every lane, sample n at time t[n], lane l's values at
  // [n W + l] of each of s's arrays (lanes the driver has ended are observed
  // too; their results are not read). 1 <= count <= kMaxBlock. A lane's
  // metrics are the same whether its samples come one at a time or in
  // blocks: each accumulator takes them in time order.
  void Observe(const double* t, const LaneSample& s, int count) {
    static_assert(W % G == 0);
    using V = LaneVector<G>;
    using T = typename V::type;
    alignas(64) double weighted[kMaxBlock * W], contact[kMaxBlock * W];
    wk_.Filter(s.a_s, weighted, count);
    // Peaks, sums and ranges, with the accumulators of G lanes in registers.
    for (int c = 0; c < W; c += G) {
      T xs_peak = V::Load(&xs_peak_[c]), as_peak = V::Load(&as_peak_[c]), xu_peak = V::Load(&xu_peak_[c]);
      T sum_xs2 = V::Load(&sum_xs2_[c]), sum_xu2 = V::Load(&sum_xu2_[c]), sum_as2 = V::Load(&sum_as2_[c]);
      T sum_wk2 = V::Load(&sum_wk2_[c]), sum_dt2 = V::Load(&sum_dt2_[c]);
      T travel_min = V::Load(&travel_min_[c]), travel_max = V::Load(&travel_max_[c]);
      const T static_tire_force = V::Load(&static_tire_force_[c]);
      for (int n = 0; n < count; ++n) {
        const int at = n * W + c;
        const T xs = V::Load(s.x_s + at), xu = V::Load(s.x_u + at), as = V::Load(s.a_s + at);
        const T ft = V::Load(s.tire_force + at), w = V::Load(weighted + at);
        const T travel = xs - xu;
        xs_peak = V::Max(xs_peak, V::Abs(xs));
        as_peak = V::Max(as_peak, V::Abs(as));
        xu_peak = V::Max(xu_peak, V::Abs(xu));
        sum_xs2 += xs * xs;
        sum_xu2 += xu * xu;
        sum_as2 += as * as;
        sum_wk2 += w * w;
        travel_min = V::Min(travel_min, travel);
        travel_max = V::Max(travel_max, travel);
        const T dynamic = ft - static_tire_force;
        sum_dt2 += dynamic * dynamic;
        V::Store(contact + at, ft > 0.0 ? V::Splat(1.0) : V::Splat(0.0));
      }
      V::Store(&xs_peak_[c], xs_peak);
      V::Store(&as_peak_[c], as_peak);
      V::Store(&xu_peak_[c], xu_peak);
      V::Store(&sum_xs2_[c], sum_xs2);
      V::Store(&sum_xu2_[c], sum_xu2);
      V::Store(&sum_as2_[c], sum_as2);
      V::Store(&sum_wk2_[c], sum_wk2);
      V::Store(&sum_dt2_[c], sum_dt2);
      V::Store(&travel_min_[c], travel_min);
      V::Store(&travel_max_[c], travel_max);
    }
    // Lift-off: a sample with zero contact force is airborne; an event is
    // the first airborne sample after one in contact. Nothing changes while
    // every lane stays on the ground.
    std::int64_t airborne = 0;
    for (int l = 0; l < W; ++l) airborne |= in_contact_[l] > 0.0 ? std::int64_t{0} : std::int64_t{1};
    for (int i = 0; i < count * W; ++i) airborne |= contact[i] > 0.0 ? std::int64_t{0} : std::int64_t{1};
    if (airborne != 0) {
      for (int n = 0; n < count; ++n) {
        for (int l = 0; l < W; ++l) {
          const bool in_contact = contact[n * W + l] > 0.0;
          const bool lifts = !in_contact && in_contact_[l] > 0.0;
          airborne_steps_[l] += in_contact ? 0.0 : 1.0;
          lift_off_events_[l] += lifts ? 1.0 : 0.0;
          first_lift_off_[l] = lifts && first_lift_off_[l] < 0 ? t[n] : first_lift_off_[l];
          in_contact_[l] = contact[n * W + l];
        }
      }
    }
    // Steps: the peak of x_s towards the step, the last time outside the 2 %
    // band (read only for lanes with a step).
    if (any_step_) {
      for (int n = 0; n < count; ++n) {
        for (int l = 0; l < W; ++l) {
          const double xs = s.x_s[n * W + l];
          step_peak_[l] = std::max(step_peak_[l], step_sign_[l] * xs);
          last_outside_band_[l] =
              std::abs(xs - step_height_[l]) > 0.02 * std::abs(step_height_[l]) ? t[n] : last_outside_band_[l];
        }
      }
    }
    spring_.Observe(s.spring_compression, nullptr, t, count, h_);
    damper_.Observe(s.damper_rate, nullptr, t, count, h_);
    tire_.Observe(s.tire_compression, contact, t, count, h_);
    if (any_joint_) {  // lanes without a joint law watch an unbounded domain
      alignas(64) double stroke[kMaxBlock * W];
      for (int i = 0; i < count * W; ++i) stroke[i] = s.x_u[i] - s.x_s[i];
      stroke_.Observe(stroke, nullptr, t, count, h_);
      rate_.Observe(s.damper_rate, nullptr, t, count, h_);
    }
  }

  // Whether any lane stops at a domain excursion (Extrapolation::kError).
  bool any_stop() const {
    return spring_.any_stop() || damper_.any_stop() || tire_.any_stop() || stroke_.any_stop() || rate_.any_stop();
  }
  // The message lane l stops with, or "" while it runs on: its earliest
  // excursion among the stopping monitors (spring, damper, tire in that order
  // at the same time, as the scalar path checks them after each sample).
  std::string StopMessage(int l) const {
    const DomainMonitorLanes<W, G>* first = nullptr;
    for (const DomainMonitorLanes<W, G>* monitor : {&spring_, &damper_, &tire_, &stroke_, &rate_}) {
      if (monitor->Stopped(l) && (!first || monitor->first_time(l) < first->first_time(l))) first = monitor;
    }
    return first ? first->StopMessage(l) : "";
  }

  // Lane l's metrics after `samples` observations ending with x_s = x_s_final
  // at t_end; appends the run's warnings (lift-off, settling, domains).
  void Finish(int l, double x_s_final, double t_end, std::int64_t samples, Metrics& metrics,
              std::vector<DomainExcursion>& domains, std::vector<std::string>& warnings) const;

 private:
  double h_;
  WkFilterLanes<W, G> wk_;
  alignas(64) double static_tire_force_[W], step_height_[W], step_sign_[W], step_start_[W];
  bool has_step_[W];
  bool any_step_ = false;
  alignas(64) double xs_peak_[W], as_peak_[W], xu_peak_[W];
  alignas(64) double sum_xs2_[W], sum_as2_[W], sum_wk2_[W], sum_xu2_[W], sum_dt2_[W];
  alignas(64) double travel_min_[W], travel_max_[W], step_peak_[W], last_outside_band_[W];
  // Counts as doubles (exact below 2^53) so the lane loop stays in one type.
  alignas(64) double in_contact_[W], airborne_steps_[W], lift_off_events_[W], first_lift_off_[W];
  DomainMonitorLanes<W, G> spring_{"spring", "compression [m]"};
  DomainMonitorLanes<W, G> damper_{"damper", "shortening rate [m/s]"};
  DomainMonitorLanes<W, G> tire_{"tire", "compression [m]"};
  DomainMonitorLanes<W, G> stroke_{"damper", "compression from static, a joint-law regressor [m]"};
  DomainMonitorLanes<W, G> rate_{"spring", "compression rate, a joint-law regressor [m/s]"};
  bool has_stroke_[W] = {}, has_rate_[W] = {};
  bool any_joint_ = false;
};

// Lane l's metrics from the accumulated sums, with the run's warnings: the
// one reduction behind LaneMetricsObserver<W>::Finish for every W.
struct LaneTotals {
  double h, static_tire_force;
  bool has_step;
  double step_height, step_start;
  double xs_peak, as_peak, xu_peak;
  double sum_xs2, sum_as2, sum_wk2, sum_xu2, sum_dt2;
  double travel_min, travel_max, step_peak, last_outside_band;
  double airborne_steps, lift_off_events, first_lift_off;
};
void FinishMetrics(const LaneTotals& totals, double x_s_final, double t_end, std::int64_t samples,
                   std::vector<DomainExcursion> excursions, Metrics& metrics, std::vector<DomainExcursion>& domains,
                   std::vector<std::string>& warnings);

template <int W, int G>
void LaneMetricsObserver<W, G>::Finish(int l, double x_s_final, double t_end, std::int64_t samples, Metrics& metrics,
                                    std::vector<DomainExcursion>& domains,
                                    std::vector<std::string>& warnings) const {
  const LaneTotals totals{h_,          static_tire_force_[l], has_step_[l],    step_height_[l],
                          step_start_[l], xs_peak_[l],        as_peak_[l],     xu_peak_[l],
                          sum_xs2_[l], sum_as2_[l],           sum_wk2_[l],     sum_xu2_[l],
                          sum_dt2_[l], travel_min_[l],        travel_max_[l],  step_peak_[l],
                          last_outside_band_[l], airborne_steps_[l], lift_off_events_[l], first_lift_off_[l]};
  std::vector<DomainExcursion> excursions = {spring_.Excursion(l), damper_.Excursion(l), tire_.Excursion(l)};
  if (has_stroke_[l]) excursions.push_back(stroke_.Excursion(l));
  if (has_rate_[l]) excursions.push_back(rate_.Excursion(l));
  FinishMetrics(totals, x_s_final, t_end, samples, std::move(excursions), metrics, domains, warnings);
}

// The scalar path's observer (Simulate): LaneMetricsObserver at W = 1.
// Its Observe is compiled once (sim/metrics.cc), not inline.
class MetricsObserver {
 public:
  MetricsObserver(const QuarterCarParameters& parameters, double static_tire_force, const std::optional<StepRoad>& step,
                  double h, const JointDomains& joint = {})
      : lanes_(h) {
    lanes_.SetLane(0, parameters, static_tire_force, step, joint);
  }

  // The sample at time t: state y, its derivative and the forces there.
  // Throws InputError for a domain excursion under kError.
  void Observe(double t, const State& y, const State& dydt, const QuarterCarForces& f);

  // The metrics after `samples` observations ending in state y_final at
  // t_end; appends the run's warnings (lift-off, settling, domains).
  void Finish(const State& y_final, double t_end, std::int64_t samples, Metrics& metrics,
              std::vector<DomainExcursion>& domains, std::vector<std::string>& warnings) const {
    lanes_.Finish(0, y_final[kSprungPosition], t_end, samples, metrics, domains, warnings);
  }

 private:
  LaneMetricsObserver<1> lanes_;
};

// Lanes whose state is not finite or whose x_s or x_u reaches `limit[l]` (m):
// diverged[l] for each of W lanes of a structure-of-arrays state with
// `Components` components (component c of lane l at [c W + l]). Returns
// whether any lane diverged (diverged[] is written only then).
template <int W, int Components>
bool DivergedLanes(const double* y, const double* limit, bool* diverged) {
  auto bad = [&](int l) {
    bool out = !(std::abs(y[kSprungPosition * W + l]) < limit[l]) | !(std::abs(y[kUnsprungPosition * W + l]) < limit[l]);
    for (int c = 0; c < Components; ++c) out = out | !(std::abs(y[c * W + l]) <= std::numeric_limits<double>::max());
    return out;
  };
  if (!AnyLane<W>(bad)) return false;
  for (int l = 0; l < W; ++l) diverged[l] = bad(l);
  return true;
}

// A displacement beyond `limit` (m) or a non-finite state component.
inline bool Diverged(const State& y, double limit) {
  bool diverged = false;
  DivergedLanes<1, 4>(y.data(), &limit, &diverged);
  return diverged;
}

// What a diverging run reports; `which` qualifies the run ("" or e.g. " (in
// the dt/2 error-estimate run)").
std::string DivergenceMessage(double t, const State& y, double limit, double h, const char* which);

}  // namespace qcar::sim
