// A lagged scheduling input in the simulator (version-7 component models,
// sim/quarter_car_effects.h, ScheduledInput): the scheduled terms see u,
// tau du/dt = s(t) - u, u(0) = s(0), integrated as one more state.
// The oracle is written here: the quarter car's equations with the damper's
// force spelled out, c v + (F0 + F1 u(t)) tanh(v / v_s), u(t) the closed-form
// response of the lag to the schedule's ramp, and classical RK4 at a quarter
// of the simulator's step. It shares no code with the simulator.

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/default_step.h"
#include "sim/quarter_car_effects.h"
#include "sim/runge_kutta.h"
#include "sim/simulator.h"
#include "tests/sim/test_util.h"

namespace qcar::sim {
namespace {

constexpr double kMs = 300, kMus = 40, kK = 18000, kC = 1200, kKt = 180000, kG = 9.80665;
constexpr double kForce0 = 40, kForceSlope = 80, kSmoothing = 0.05;  // N, N/V, m/s
constexpr double kTau = 0.03;                                         // s
// The schedule: 0 V until t0, a ramp to 2 V reached at t1, then held.
constexpr double kT0 = 0.2, kT1 = 0.21, kHigh = 2.0;

// The closed-form lag of that ramp: u = s before t0; on the ramp (rate r)
// u = r ((t - t0) - tau (1 - e^{-(t - t0)/tau})); after it u relaxes to 2 V.
double LaggedRamp(double t) {
  const double r = kHigh / (kT1 - kT0);
  const auto on_ramp = [&](double time) { return r * ((time - kT0) - kTau * (1 - std::exp(-(time - kT0) / kTau))); };
  if (t <= kT0) return 0.0;
  if (t <= kT1) return on_ramp(t);
  return kHigh - (kHigh - on_ramp(kT1)) * std::exp(-(t - kT1) / kTau);
}

model::EffectTerm ScheduledFriction() {
  model::EffectTerm t;
  t.type = "coulomb_friction";
  t.parameter_names = {"force", "smoothing_velocity"};
  t.parameters = {kForce0, kSmoothing};
  t.parameter_units = {"N", "m/s"};
  t.slopes = {kForceSlope, 0.0};
  t.slope_units = {"N/V", "(m/s)/V"};
  return t;
}

// The linear car (laws through the origin, compression sense, no scaling)
// with the damper's friction scheduled by the voltage, lagged by `tau` (0:
// not lagged).
model::Vehicle Car(double tau) {
  model::Vehicle v = testing::LinearVehicle(kMs, kMus, kK, kC, kKt, kG);
  v.damper.effects = {ScheduledFriction()};
  v.damper.schedule = model::ScheduleInput{"voltage", "u", "V", "as measured", {0.0, 2.0}, std::nullopt};
  if (tau > 0) v.damper.schedule->lag = model::ScheduleLag{tau, {tau, tau}};
  return v;
}

std::string Sci(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", x);
  return text;
}

ScheduleSignal Ramp() { return {"voltage", {0.0, kT0, kT1, 10.0}, {0.0, 0.0, kHigh, kHigh}}; }

TEST(SimScheduleLag, ARampThroughTheLagMatchesAHandWrittenRk4WithTheClosedFormLag) {
  const double t_end = 1.0, dt = 1e-4;

  // Oracle (testing::LinearTireCarReference). Statics: no preload in any
  // law and no friction at rest, so the spring's static compression is
  // ms g / k and the tire's (ms + mus) g / kt.
  const double z0 = kMs * kG / kK, e0 = (kMs + kMus) * kG / kKt;
  const auto suspension = [&](const std::array<double, 4>& y, double t) {
    const double v = y[3] - y[1];
    return kK * (z0 + y[2] - y[0]) + kC * v + (kForce0 + kForceSlope * LaggedRamp(t)) * std::tanh(v / kSmoothing);
  };
  const std::vector<std::array<double, 4>> reference =
      testing::LinearTireCarReference(suspension, kMs, kMus, kKt, kG, e0, 0.01, 2, t_end, dt);
  std::vector<double> x_s, v_s;
  for (const auto& y : reference) {
    x_s.push_back(y[0]);
    v_s.push_back(y[1]);
  }

  const Road sine = Road::Parse("sine:amplitude=0.01,frequency=2", t_end);
  const auto run = [&](double tau) {
    const QuarterCarSetup setup = BuildQuarterCar(Car(tau), ModelKind::kNonlinear, {}, {Ramp()});
    return Simulate(setup, sine, testing::FixedStepOptions(t_end, dt));
  };
  const SimulationSummary lagged = run(kTau), unlagged = run(0);
  ASSERT_EQ(lagged.series.size(), x_s.size());
  double error_x = 0, error_v = 0, peak_x = 0, peak_v = 0, lag_effect = 0;
  for (std::size_t i = 0; i < x_s.size(); ++i) {
    error_x = std::max(error_x, std::abs(lagged.series.x_s[i] - x_s[i]));
    error_v = std::max(error_v, std::abs(lagged.series.v_s[i] - v_s[i]));
    peak_x = std::max(peak_x, std::abs(x_s[i]));
    peak_v = std::max(peak_v, std::abs(v_s[i]));
    lag_effect = std::max(lag_effect, std::abs(unlagged.series.v_s[i] - v_s[i]));
  }
  RecordProperty("max_x_s_error_m", Sci(error_x));
  RecordProperty("max_v_s_error_m_per_s", Sci(error_v));
  RecordProperty("unlagged_v_s_difference_m_per_s", Sci(lag_effect));
  // RK4 at 0.1 ms against 0.025 ms on a 2 Hz road, an 11 Hz wheel hop and a
  // 30 ms lag: the difference is the simulator's own truncation error, far
  // below the lag's effect on the response (the unlagged run).
  EXPECT_LT(error_x, 1e-6 * peak_x);
  EXPECT_LT(error_v, 1e-6 * peak_v);
  EXPECT_GT(lag_effect, 1e3 * error_v) << "the lag does not change the response enough to be tested";
}

TEST(SimScheduleLag, TheLaggedStateIsTheClosedFormResponse) {
  const QuarterCarSetup setup = BuildQuarterCar(Car(kTau), ModelKind::kNonlinear, {}, {Ramp()});
  const QuarterCarWithEffects model(setup.parameters, setup.effects);
  const int u_slot = setup.effects.damper_schedule.lag_offset;
  ASSERT_GE(u_slot, 4);
  const double h = 1e-4;
  EffectState y = model.InitialState(), derivative;
  EXPECT_EQ(y[static_cast<std::size_t>(u_slot)], 0.0);  // u(0) = s(0)
  double error = 0;
  for (int n = 0; n < 10000; ++n) {
    const double t = n * h;
    const RoadPoint flat[4] = {};
    RungeKuttaStep<ClassicRk4>(model, flat, h, y, derivative);
    error = std::max(error, std::abs(y[static_cast<std::size_t>(u_slot)] - LaggedRamp(t + h)));
  }
  RecordProperty("max_u_error_V", Sci(error));
  EXPECT_LT(error, 1e-9);  // RK4's error on a linear ODE at h / tau = 1/300
  EXPECT_NEAR(y[static_cast<std::size_t>(u_slot)], kHigh, 1e-9);  // 26 tau after the ramp
}

TEST(SimScheduleLag, AtAConstantScheduleTheLagIsANoOpBitForBit) {
  const Road sine = Road::Parse("sine:amplitude=0.01,frequency=2", 1.0);
  const ScheduleSignal constant{"voltage", {}, {1.5}};
  const auto run = [&](double tau) {
    const QuarterCarSetup setup = BuildQuarterCar(Car(tau), ModelKind::kNonlinear, {}, {constant});
    SimulationOptions options = testing::FixedStepOptions(1.0, 1e-3);
    options.estimate_error = true;
    return Simulate(setup, sine, options);
  };
  const SimulationSummary lagged = run(kTau), unlagged = run(0);
  ASSERT_EQ(lagged.series.size(), unlagged.series.size());
  for (std::size_t i = 0; i < lagged.series.size(); ++i) {
    ASSERT_EQ(lagged.series.x_s[i], unlagged.series.x_s[i]) << i;
    ASSERT_EQ(lagged.series.a_s[i], unlagged.series.a_s[i]) << i;
    ASSERT_EQ(lagged.series.tire_force[i], unlagged.series.tire_force[i]) << i;
  }
  EXPECT_EQ(lagged.error.x_s, unlagged.error.x_s);
}

TEST(SimScheduleLag, TheLagCountsAsAStateAndItsTimeConstantLimitsTheStep) {
  const QuarterCarSetup setup = BuildQuarterCar(Car(kTau), ModelKind::kNonlinear, {}, {Ramp()});
  // The clock and u beside the friction (no state of its own).
  EXPECT_EQ(setup.effects.state_count(), 2);
  EXPECT_EQ(setup.effects.ShortestLag(), kTau);
  const SimulationSummary coarse = Simulate(setup, Road::Parse("sine:amplitude=0.01,frequency=2", 0.5),
                                            testing::FixedStepOptions(0.5, 0.1));
  bool warned = false;
  for (const std::string& w : coarse.warnings) warned = warned || w.find("shortest lag time constant") != std::string::npos;
  EXPECT_TRUE(warned);
  // A lagged law in each of the three roles needs the clock and three u
  // slots beside the effects' states: a friction on each fits (4 states).
  model::Vehicle all = Car(kTau);
  all.spring.effects = {ScheduledFriction()};
  all.spring.schedule = all.damper.schedule;
  all.tire.effects = {ScheduledFriction()};
  all.tire.schedule = all.damper.schedule;
  const QuarterCarSetup three = BuildQuarterCar(all, ModelKind::kNonlinear, {}, {Ramp()});
  EXPECT_EQ(three.effects.state_count(), 4);
  // One more state (a lag on the damper's force) does not fit: refused, not run unlagged.
  all.damper.effects.push_back(testing::Lag(0.01));
  EXPECT_THROW(BuildQuarterCar(all, ModelKind::kNonlinear, {}, {Ramp()}), model::InputError);
}

TEST(SimScheduleLag, TheDefaultStepIsAtMostAQuarterOfTheShortestLag) {
  const double t_end = 0.5, fast = 2e-4;  // s; a lag far shorter than the car's periods
  const Road sine = Road::Parse("sine:amplitude=0.01,frequency=2", t_end);
  const QuarterCarSetup lagged = BuildQuarterCar(Car(fast), ModelKind::kNonlinear, {}, {Ramp()});
  const QuarterCarSetup unlagged = BuildQuarterCar(Car(0), ModelKind::kNonlinear, {}, {Ramp()});
  // Without a lag the default is the frequency rule's alone.
  EXPECT_EQ(DefaultTimeStep(unlagged, sine), DefaultTimeStep(unlagged.effective, sine));
  ASSERT_LT(fast / 4, DefaultTimeStep(lagged.effective, sine)) << "the lag would not limit the step";
  SimulationOptions defaults = testing::FixedStepOptions(t_end, 0.0);
  const SimulationSummary run = Simulate(lagged, sine, defaults);
  // tau/4 rounded down to 1, 2 or 5 x 10^n: within (tau/10, tau/4].
  EXPECT_LE(run.dt, fast / 4);
  EXPECT_GT(run.dt, fast / 10);
  for (const std::string& w : run.warnings) EXPECT_EQ(w.find("shortest lag time constant"), std::string::npos) << w;
  ASSERT_FALSE(run.series.x_s.empty());
  EXPECT_TRUE(std::isfinite(run.series.x_s.back()));
  // The premise: the frequency rule's step alone is past the lag's stability limit.
  EXPECT_GT(DefaultTimeStep(lagged.effective, sine), 2.78 * fast);
}

}  // namespace
}  // namespace qcar::sim
