// A damper's acceleration term (model/law_effects.h, LawEffects::
// Acceleration): rate_dependence on the damper's velocity, c times the
// relative acceleration, in the quarter car (sim/quarter_car_effects.h).
// Two oracles, neither sharing code with the simulator:
//  - an inerter b between the masses of a linear car: the analytic
//    steady-state response to a sine road, the 2x2 complex system written
//    here (the inerter adds -w^2 b to the mass terms), also with a drift
//    after it (c and b both scaled);
//  - a lag after the term (the Dyke MR-damper law's structure): the car's
//    five equations (x_s, v_s, x_u, v_u and the lag's force F) with
//    dF/dt = (c zdot + b zddot - F) / tau, zddot from the state, integrated
//    by classical RK4 written in the tests (testing::ReferenceRk4) at a
//    quarter of the simulator's step.

#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/simulator.h"
#include "tests/sim/test_util.h"

namespace qcar::sim {
namespace {

constexpr double kMs = 300, kMus = 40, kK = 18000, kC = 1200, kKt = 180000, kG = 9.80665;

model::EffectTerm Inertance(double b) {
  return testing::OneParameterTerm("rate_dependence", "coefficient", b, "kg");
}

// The linear car with `effects` on its damper, in the file sense `sense`
// (the inline laws are odd, so they read the same in either sense).
model::Vehicle Car(std::vector<model::EffectTerm> effects, model::Sense sense = model::Sense::kCompression) {
  model::Vehicle v = testing::LinearVehicle(kMs, kMus, kK, kC, kKt, kG);
  v.damper.effects = std::move(effects);
  v.damper.rig_sense = sense;
  return v;
}

std::string Sci(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", x);
  return text;
}

// X_s / R of the linear car with an inerter b at road frequency f:
//   [k + iwc - w^2 (m_s + b)      -(k + iwc - w^2 b)          ] [X_s]   [0   ]
//   [-(k + iwc - w^2 b)           k + kt + iwc - w^2 (m_u + b)] [X_u] = [kt R]
std::complex<double> SprungResponse(double b, double f, double c = kC) {
  const double w = 2 * std::numbers::pi * f;
  const std::complex<double> i(0, 1);
  const std::complex<double> link = kK + i * w * c - w * w * b;
  const std::complex<double> a11 = kK + i * w * c - w * w * (kMs + b);
  const std::complex<double> a22 = kK + kKt + i * w * c - w * w * (kMus + b);
  const std::complex<double> det = a11 * a22 - link * link;
  return link * kKt / det;  // Cramer: X_s = -A12 kt R / det, A12 = -link
}

TEST(SimInertance, AnInerterBetweenTheMassesMatchesTheAnalyticFrequencyResponse) {
  const double b = 15, amplitude = 0.002, t_end = 12, dt = 1e-4;
  for (double f : {2.0, 8.0}) {
    for (model::Sense sense : {model::Sense::kCompression, model::Sense::kExtension}) {
      const Road road = Road::Parse("sine:amplitude=" + std::to_string(amplitude) + ",frequency=" + std::to_string(f),
                                    t_end);
      const QuarterCarSetup setup = BuildQuarterCar(Car({Inertance(b)}, sense), ModelKind::kNonlinear, {});
      ASSERT_EQ(setup.effects.damper.acceleration(), model::LawEffects::Acceleration::kInertance);
      const SimulationSummary run = Simulate(setup, road, testing::FixedStepOptions(t_end, dt));
      // The last 4 s, whole periods (8 or 32 of them): the body mode's
      // transient has decayed by e^-20 by then.
      const auto samples = static_cast<std::size_t>(std::lround(4.0 / dt));
      const std::complex<double> measured = testing::ProjectOnSine(run.series.t, run.series.x_s, f, samples) / amplitude;
      const std::complex<double> expected = SprungResponse(b, f), without = SprungResponse(0, f);
      const double error = std::abs(measured - expected) / std::abs(expected);
      RecordProperty("relative_error_at_" + std::to_string(static_cast<int>(f)) + "_Hz", Sci(error));
      EXPECT_LT(error, 1e-5) << "f " << f << " Hz, sense " << model::ToString(sense) << ": measured " << measured
                             << ", expected " << expected;
      // The inerter must matter far more than the tolerance.
      EXPECT_GT(std::abs(without - expected) / std::abs(expected), 1e-2) << f;
    }
  }
}

// A drift after the term (the Dyke study's lag20 law: inertance, then drift,
// no lag) scales the whole damper force, F = g (c zdot + b zddot), with g =
// 1 + r (0 - t_ref) as qcar sim runs a drift (at t = 0): the analytic
// response of the car with c and b both times g.
TEST(SimInertance, ADriftAfterTheAccelerationTermScalesItWithTheWholeForce) {
  const double b = 15, rate = 0.02, reference_time = 10, amplitude = 0.002, t_end = 12, dt = 1e-4;
  const double g = 1 + rate * (0 - reference_time);  // 0.8
  model::EffectTerm drift = testing::OneParameterTerm("drift", "rate", rate, "1/s");
  drift.setting_names = {"reference_time"};
  drift.settings = {reference_time};
  drift.setting_units = {"s"};
  for (double f : {2.0, 8.0}) {
    const Road road = Road::Parse("sine:amplitude=" + std::to_string(amplitude) + ",frequency=" + std::to_string(f),
                                  t_end);
    const QuarterCarSetup setup = BuildQuarterCar(Car({drift, Inertance(b)}), ModelKind::kNonlinear, {});
    ASSERT_EQ(setup.effects.damper.acceleration(), model::LawEffects::Acceleration::kInertance);
    EXPECT_DOUBLE_EQ(setup.effects.damper.Inertance(0), g * b);
    const SimulationSummary run = Simulate(setup, road, testing::FixedStepOptions(t_end, dt));
    const auto samples = static_cast<std::size_t>(std::lround(4.0 / dt));
    const std::complex<double> measured = testing::ProjectOnSine(run.series.t, run.series.x_s, f, samples) / amplitude;
    const std::complex<double> expected = SprungResponse(g * b, f, g * kC);
    const double error = std::abs(measured - expected) / std::abs(expected);
    RecordProperty("relative_error_at_" + std::to_string(static_cast<int>(f)) + "_Hz", Sci(error));
    EXPECT_LT(error, 1e-5) << "f " << f << " Hz: measured " << measured << ", expected " << expected;
    // The drift's factor must matter far more than the tolerance.
    EXPECT_GT(std::abs(SprungResponse(b, f) - expected) / std::abs(expected), 1e-2) << f;
  }
}

TEST(SimInertance, TheReportedDamperForceHoldsTheInertialTerm) {
  // At a state away from rest, the force the car reports for the damper
  // (what the metrics and the error estimate see) is c zdot + b (a_u - a_s)
  // with the accelerations it moves the masses by: Newton's law holds for
  // each mass with the reported forces.
  const QuarterCarSetup setup = BuildQuarterCar(Car({Inertance(15)}), ModelKind::kNonlinear, {});
  const QuarterCarWithEffects car(setup.parameters, setup.effects);
  EffectState y = car.InitialState();
  y[kSprungVelocity] = 0.1;
  y[kUnsprungPosition] = 0.004;
  EffectState dydt;
  const QuarterCarForces f = car.Derivative(y, RoadPoint{0.001, 0}, dydt);
  // Newton for each mass with the reported forces.
  EXPECT_NEAR(kMs * dydt[kSprungVelocity], f.spring_force + f.damper_force - kMs * kG, 1e-9);
  EXPECT_NEAR(kMus * dydt[kUnsprungVelocity], f.tire_force - f.spring_force - f.damper_force - kMus * kG, 1e-9);
  const double viscous = kC * (y[kUnsprungVelocity] - y[kSprungVelocity]);
  EXPECT_NEAR(f.damper_force - viscous, 15 * (dydt[kUnsprungVelocity] - dydt[kSprungVelocity]), 1e-9);
  EXPECT_GT(std::abs(f.damper_force - viscous), 1.0);  // the term is not negligible here
  // The observers' view (ForcesOf) is the same force.
  EXPECT_EQ(ForcesOf(car, y, RoadPoint{0.001, 0}).damper_force, f.damper_force);
}

// The Dyke law's structure: the polynomial c zdot, an acceleration term b,
// then a lag tau (listed lag first: the chain runs it after the additive
// term whatever the file's order).
TEST(SimInertance, ALagAfterTheAccelerationTermMatchesAHandWrittenRk4) {
  const double b = 12, tau = 0.004, amplitude = 0.01, frequency = 3, t_end = 1.5, dt = 1e-4;
  using Y = std::array<double, 5>;  // x_s, v_s, x_u, v_u, F
  const double z0 = kMs * kG / kK, e0 = (kMs + kMus) * kG / kKt;
  const auto reference = [&](double inertance) {
    const auto derivative = [&](const Y& y, double t) {
      const double road = amplitude * std::sin(2 * std::numbers::pi * frequency * t);
      const double spring = kK * (z0 + y[2] - y[0]);
      const double e = e0 + road - y[2];
      const double tire = e > 0 ? kKt * e : 0.0;
      const double a_s = (spring + y[4]) / kMs - kG;
      const double a_u = (tire - spring - y[4]) / kMus - kG;
      const double input = kC * (y[3] - y[1]) + inertance * (a_u - a_s);
      return Y{y[1], a_s, y[3], a_u, (input - y[4]) / tau};
    };
    return testing::ReferenceRk4(derivative, Y{}, t_end, dt);  // from rest: F = F_in = 0
  };
  const std::vector<Y> expected = reference(b), without = reference(0);
  const Road road = Road::Parse("sine:amplitude=0.01,frequency=3", t_end);
  for (model::Sense sense : {model::Sense::kCompression, model::Sense::kExtension}) {
    const QuarterCarSetup setup =
        BuildQuarterCar(Car({testing::Lag(tau), Inertance(b)}, sense), ModelKind::kNonlinear, {});
    ASSERT_EQ(setup.effects.damper.acceleration(), model::LawEffects::Acceleration::kLagged);
    EXPECT_EQ(setup.effects.damper.acceleration_field(), "effects[1]");
    const SimulationSummary run = Simulate(setup, road, testing::FixedStepOptions(t_end, dt));
    ASSERT_EQ(run.series.size(), expected.size());
    double error_x = 0, error_v = 0, error_a = 0, peak_x = 0, peak_v = 0, peak_a = 0, effect = 0;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      error_x = std::max(error_x, std::abs(run.series.x_s[i] - expected[i][0]));
      error_v = std::max(error_v, std::abs(run.series.v_u[i] - expected[i][3]));
      peak_x = std::max(peak_x, std::abs(expected[i][0]));
      peak_v = std::max(peak_v, std::abs(expected[i][3]));
      effect = std::max(effect, std::abs(without[i][3] - expected[i][3]));
      if (i + 1 < expected.size()) {  // the series' a_s is the derivative at the row's state
        const double a_s = (kK * (z0 + expected[i][2] - expected[i][0]) + expected[i][4]) / kMs - kG;
        error_a = std::max(error_a, std::abs(run.series.a_s[i] - a_s));
        peak_a = std::max(peak_a, std::abs(a_s));
      }
    }
    RecordProperty(std::string("max_x_s_error_m_") + model::ToString(sense), Sci(error_x));
    RecordProperty(std::string("max_v_u_error_m_per_s_") + model::ToString(sense), Sci(error_v));
    RecordProperty("acceleration_term_effect_on_v_u_m_per_s", Sci(effect));
    EXPECT_LT(error_x, 1e-6 * peak_x) << model::ToString(sense);
    EXPECT_LT(error_v, 1e-6 * peak_v) << model::ToString(sense);
    EXPECT_LT(error_a, 1e-6 * peak_a) << model::ToString(sense);
    EXPECT_GT(effect, 1e3 * error_v) << "the acceleration term does not change the response enough to be tested";
  }
  // The lag relaxes 1 + b / mu faster (mu = m_s m_u / (m_s + m_u)): the
  // step warning counts it.
  const QuarterCarSetup setup = BuildQuarterCar(Car({testing::Lag(tau), Inertance(b)}), ModelKind::kNonlinear, {});
  const double mu = kMs * kMus / (kMs + kMus);
  EXPECT_NEAR(setup.effects.ShortestLag(), tau / (1 + b / mu), 1e-15);
}

TEST(SimInertance, WhatCannotBeRunExplicitlyIsRefusedNamingTheField) {
  const auto field_of = [](const model::Vehicle& v) -> std::string {
    try {
      (void)BuildQuarterCar(v, ModelKind::kNonlinear, {});
    } catch (const model::InputError& e) {
      return e.field() + " | " + e.what();
    }
    return "(accepted)";
  };
  // An acceleration term feeding lift_off (a bound) with no lag between.
  model::EffectTerm lift_off = testing::OneParameterTerm("lift_off", "floor", -5000, "N");
  lift_off.setting_names = {"smoothing"};
  lift_off.settings = {10};
  lift_off.setting_units = {"N"};
  const std::string bound = field_of(Car({lift_off, Inertance(5)}));
  EXPECT_EQ(bound.substr(0, bound.find(" | ")), "effects[1].type") << bound;
  EXPECT_NE(bound.find("effects[0] (lift_off)"), std::string::npos) << bound;
  // With a lag between them it runs.
  EXPECT_EQ(field_of(Car({lift_off, Inertance(5), testing::Lag(0.01)})), "(accepted)");
  // An inertance at or below -m_s m_u / (m_s + m_u) (-35.3 kg): no motion.
  const std::string negative = field_of(Car({Inertance(-40)}));
  EXPECT_EQ(negative.substr(0, negative.find(" | ")), "effects[0].parameters.coefficient") << negative;
  EXPECT_EQ(field_of(Car({Inertance(-30)})), "(accepted)");  // non-passive, but the motion exists
  const std::string lagged = field_of(Car({testing::Lag(0.01), Inertance(-40)}));
  EXPECT_EQ(lagged.substr(0, lagged.find(" | ")), "effects[1].parameters.coefficient") << lagged;
}

// Both scheduled on a voltage s in [0, 2] V: b(s) = 40 s kg and a drift
// with g(s) = 1 - t_ref r(s) = s - 2 (t_ref = 1 s, r(s) = 3 - s), so the
// effective inertance b g = 40 s (s - 2) is 0 at both ends of the domain but
// -40 kg at 1 V, below -m_s m_u / (m_s + m_u) = -35.3 kg: refused, with the
// voltage where it fails; at half the inertance (-20 kg at 1 V) it runs.
TEST(SimInertance, AScheduledDriftAfterTheTermIsCheckedInsideTheDomain) {
  const auto field_of = [](double scale) -> std::string {
    model::Vehicle v = Car({});
    model::EffectTerm drift = testing::OneParameterTerm("drift", "rate", 3.0, "1/s");
    drift.setting_names = {"reference_time"};
    drift.settings = {1.0};
    drift.setting_units = {"s"};
    drift.slopes = {-1.0};
    drift.slope_units = {"(1/s)/V"};
    model::EffectTerm inertance = Inertance(0.0);
    inertance.slopes = {40.0 * scale};
    inertance.slope_units = {"kg/V"};
    v.damper.effects = {inertance, drift};
    v.damper.schedule = model::ScheduleInput{"voltage", "u", "V", "as measured", {0.0, 2.0}, std::nullopt};
    try {
      (void)BuildQuarterCar(v, ModelKind::kNonlinear, {}, {ScheduleSignal{"voltage", {}, {1.0}}});
    } catch (const model::InputError& e) {
      return e.field() + " | " + e.what();
    }
    return "(accepted)";
  };
  const std::string refused = field_of(1.0);
  EXPECT_EQ(refused.substr(0, refused.find(" | ")), "effects[0].parameters.coefficient") << refused;
  EXPECT_NE(refused.find("at voltage 1 V"), std::string::npos) << refused;
  EXPECT_EQ(field_of(0.5), "(accepted)");
}

}  // namespace
}  // namespace qcar::sim
