// The simulator running laws with effects (sim/quarter_car_effects.h,
// model/law_effects.h): the 4-state path is unchanged, a lag converges to
// the plain law as tau -> 0, a Dahl damper dissipates and its state matches
// an independent integration, RK4 keeps its order with an effect state, and
// what cannot be simulated is rejected naming the file and the field.

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/quarter_car_effects.h"
#include "sim/runge_kutta.h"
#include "sim/simulator.h"
#include "tests/sim/test_util.h"

namespace qcar::sim {
namespace {

using testing::Dahl;
using testing::Lag;

model::Vehicle Car() { return testing::LinearVehicle(300, 40, 18000, 1200, 180000); }

// (1) A model without effects runs bit for bit as before effects existed:
// the metrics of the light preset equal those the pre-effects build printed
// (qcar sim --vehicle light --road sine:amplitude=0.01,frequency=2 --t-end 1
// --dt 0.001), and the final state equals the untouched 4-state engine's.
// A REGRESSION check (a change detector: the numbers are an earlier build's
// output, not a truth); NoEffectsMetricsMatchAnIndependentIntegration below
// checks the same run against a reference that is not.
TEST(SimEffects, RegressionNoEffectsIsBitIdenticalToBefore) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  ASSERT_FALSE(setup.effects.any());
  SimulationOptions options;
  options.t_end = 1;
  options.dt = 0.001;
  const Road road = Road::Parse("sine:amplitude=0.01,frequency=2", 1.0);
  const SimulationSummary run = Simulate(setup, road, options);
  EXPECT_EQ(run.metrics.sprung_acceleration_rms, 0.8191929100437587);
  EXPECT_EQ(run.metrics.sprung_acceleration_wk_rms, 0.4596508708828774);
  EXPECT_EQ(run.metrics.sprung_displacement_rms, 0.006413492776680493);
  EXPECT_EQ(run.metrics.suspension_travel_peak_to_peak, 0.03198972620752594);
  EXPECT_EQ(run.metrics.dynamic_tire_load_rms_ratio, 0.0733429968934367);

  const QuarterCar model(setup.parameters);
  const State y = IntegrateFixedStep<ClassicRk4>(model, road, 0.0, run.dt, run.steps, State{0, 0, 0, 0});
  EXPECT_EQ(run.series.x_s.back(), y[kSprungPosition]);
  EXPECT_EQ(run.series.v_u.back(), y[kUnsprungVelocity]);
}

// The same run against a reference written here: the light preset's laws
// evaluated by Horner from their coefficients (polynomial extrapolation: no
// ends), the static compressions found by bisection on the equilibrium
// equations, the car's equations spelled out, classical RK4 at a quarter of
// the step, and the metrics' definitions (sim/metrics.h) computed from the
// samples at the run's times. The RK4 error of either run is below 1e-6
// relative here (fourth order at 1 ms on an 11 Hz wheel hop).
TEST(SimEffects, NoEffectsMetricsMatchAnIndependentIntegration) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const QuarterCarParameters& p = setup.parameters;
  auto law = [](const model::ForceLaw& f) {
    const std::array<double, model::kMaxLawDegree + 1> c = f.coefficients();
    const int degree = f.degree();
    return [c, degree](double q) {
      double sum = 0;
      for (int k = degree; k >= 0; --k) sum = sum * q + c[static_cast<std::size_t>(k)];
      return sum;
    };
  };
  const auto spring = law(p.spring), damper = law(p.damper), tire = law(p.tire);
  const double ms = p.sprung_mass, mus = p.unsprung_mass, g = p.gravity;
  // Statics: spring(z0) + damper(0) = ms g, tire(e0) = (ms + mus) g, each root
  // bracketed inside the law's tested domain (where the laws are monotonic).
  auto bisect = [](auto f, double lo, double hi) {
    for (int i = 0; i < 200 && hi - lo > 0; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (mid == lo || mid == hi) break;
      (f(mid) < 0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double z0 = bisect([&](double z) { return spring(z) + damper(0) - ms * g; }, p.spring.lower(), p.spring.upper());
  const double e0 = bisect([&](double e) { return tire(e) - (ms + mus) * g; }, p.tire.lower(), p.tire.upper());
  EXPECT_NEAR(p.spring_static_compression, z0, 1e-12 * z0);
  EXPECT_NEAR(p.tire_static_compression, e0, 1e-12 * e0);

  const double amplitude = 0.01, frequency = 2, t_end = 1, dt = 1e-3;
  auto road = [&](double t) { return amplitude * std::sin(2 * std::numbers::pi * frequency * t); };
  using Y = std::array<double, 4>;
  struct Sample {
    double a_s, contact;
  };
  auto evaluate = [&](const Y& y, double t, Y* derivative) {
    const double suspension = spring(z0 + y[2] - y[0]) + damper(y[3] - y[1]);
    const double e = e0 + road(t) - y[2];
    const double contact = e > 0 ? std::max(0.0, tire(e)) : 0.0;
    *derivative = {y[1], suspension / ms - g, y[3], (contact - suspension) / mus - g};
    return Sample{(*derivative)[1], contact};
  };
  const int substeps = 4, steps = static_cast<int>(std::lround(t_end / dt));
  const double h = dt / substeps;
  Y y{}, d;
  double sum_xs2 = 0, sum_as2 = 0, sum_tire2 = 0, travel_min = 0, travel_max = 0;
  auto observe = [&](double t) {
    const Sample s = evaluate(y, t, &d);
    sum_xs2 += y[0] * y[0];
    sum_as2 += s.a_s * s.a_s;
    const double dynamic = s.contact - (ms + mus) * g;
    sum_tire2 += dynamic * dynamic;
    travel_min = std::min(travel_min, y[0] - y[2]);
    travel_max = std::max(travel_max, y[0] - y[2]);
  };
  observe(0);
  for (int n = 0; n < steps * substeps; ++n) {
    const double t = n * h;
    Y k1, k2, k3, k4, stage;
    evaluate(y, t, &k1);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h / 2 * k1[i];
    evaluate(stage, t + h / 2, &k2);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h / 2 * k2[i];
    evaluate(stage, t + h / 2, &k3);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h * k3[i];
    evaluate(stage, t + h, &k4);
    for (int i = 0; i < 4; ++i) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    if ((n + 1) % substeps == 0) observe((n + 1) * h);
  }
  const double samples = steps + 1;
  SimulationOptions options;
  options.t_end = t_end;
  options.dt = dt;
  options.estimate_error = false;
  const SimulationSummary run = Simulate(setup, Road::Parse("sine:amplitude=0.01,frequency=2", t_end), options);
  const double xs_rms = std::sqrt(sum_xs2 / samples), as_rms = std::sqrt(sum_as2 / samples);
  const double tire_ratio = std::sqrt(sum_tire2 / samples) / ((ms + mus) * g);
  std::printf("  x_s RMS %.10g (reference %.10g), a_s RMS %.10g (%.10g), travel p-p %.10g (%.10g), "
              "tire ratio %.10g (%.10g)\n",
              run.metrics.sprung_displacement_rms, xs_rms, run.metrics.sprung_acceleration_rms, as_rms,
              run.metrics.suspension_travel_peak_to_peak, travel_max - travel_min,
              run.metrics.dynamic_tire_load_rms_ratio, tire_ratio);
  EXPECT_NEAR(run.metrics.sprung_displacement_rms, xs_rms, 1e-6 * xs_rms);
  EXPECT_NEAR(run.metrics.sprung_acceleration_rms, as_rms, 1e-6 * as_rms);
  EXPECT_NEAR(run.metrics.suspension_travel_peak_to_peak, travel_max - travel_min, 1e-6 * (travel_max - travel_min));
  EXPECT_NEAR(run.metrics.dynamic_tire_load_rms_ratio, tire_ratio, 1e-6 * tire_ratio);
}

double MaxAbsDifference(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}
double MaxAbs(const std::vector<double>& a) {
  double m = 0;
  for (double v : a) m = std::max(m, std::abs(v));
  return m;
}

// (2) tau -> 0: a lag on the damper reproduces the plain law; a large tau
// changes the response.
TEST(SimEffects, LagWithTinyTauReproducesThePlainLaw) {
  const Road road = Road::Parse("sine:amplitude=0.01,frequency=2", 1.0);
  const SimulationOptions options = testing::FixedStepOptions(1.0, 2e-5);
  model::Vehicle plain = Car();
  const SimulationSummary base = Simulate(BuildQuarterCar(plain, ModelKind::kNonlinear, {}), road, options);

  model::Vehicle fast = Car();
  fast.damper.effects = {Lag(2e-5)};
  const QuarterCarSetup fast_setup = BuildQuarterCar(fast, ModelKind::kNonlinear, {});
  ASSERT_TRUE(fast_setup.effects.any());
  EXPECT_EQ(fast_setup.effects.state_count(), 1);
  const SimulationSummary lagged = Simulate(fast_setup, road, options);
  const double peak = MaxAbs(base.series.x_s);
  RecordProperty("tiny_tau_relative_x_s_difference",
                 std::to_string(MaxAbsDifference(base.series.x_s, lagged.series.x_s) / peak));
  EXPECT_LT(MaxAbsDifference(base.series.x_s, lagged.series.x_s), 1e-3 * peak);
  EXPECT_LT(MaxAbsDifference(base.series.a_s, lagged.series.a_s), 2e-3 * MaxAbs(base.series.a_s));

  // Near RK4's stability limit for the lag (h / tau = 2.56 < 2.785): it runs, with a warning.
  model::Vehicle edge = Car();
  edge.damper.effects = {Lag(3.9e-5)};
  const SimulationSummary edge_run =
      Simulate(BuildQuarterCar(edge, ModelKind::kNonlinear, {}), road, testing::FixedStepOptions(0.2, 1e-4));
  bool warned = false;
  for (const std::string& w : edge_run.warnings) warned = warned || w.find("lag time constant") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_FALSE(lagged.warnings.size() > base.warnings.size());

  model::Vehicle slow = Car();
  slow.damper.effects = {Lag(0.05)};
  const SimulationSummary slow_run = Simulate(BuildQuarterCar(slow, ModelKind::kNonlinear, {}), road, options);
  RecordProperty("large_tau_relative_x_s_difference",
                 std::to_string(MaxAbsDifference(base.series.x_s, slow_run.series.x_s) / peak));
  EXPECT_GT(MaxAbsDifference(base.series.x_s, slow_run.series.x_s), 0.05 * peak);
}

// A lag at rest passes its input: the static point is that of the plain law.
TEST(SimEffects, StaticEquilibriumTakesEffectsAtRest) {
  model::Vehicle v = Car();
  v.spring.effects = {Lag(0.01)};
  const QuarterCarSetup plain = BuildQuarterCar(Car(), ModelKind::kNonlinear, {});
  const QuarterCarSetup lagged = BuildQuarterCar(v, ModelKind::kNonlinear, {});
  EXPECT_NEAR(lagged.equilibrium.spring_compression, plain.equilibrium.spring_compression, 1e-12);
  const QuarterCarWithEffects model(lagged.parameters, lagged.effects);
  const EffectState y0 = model.InitialState();
  EXPECT_NEAR(y0[4], 300 * 9.80665, 1e-6);  // the lag's state: the spring force at rest
  EffectState d;
  model(y0, RoadPoint{}, d);
  for (double x : d) EXPECT_NEAR(x, 0.0, 1e-9);
}

// (3) A Dahl damper: the hysteretic force dissipates energy over a cycle,
// and its state follows an independent integration of dz/dt = rho (v - |v| z)
// for the same velocity history.
TEST(SimEffects, HysteresisDamperDissipatesAndMatchesDahl) {
  const double k_w = 150, rho = 400;
  model::Vehicle v = Car();
  v.damper.effects = {Dahl(k_w, rho)};
  const QuarterCarSetup setup = BuildQuarterCar(v, ModelKind::kNonlinear, {});
  const QuarterCarWithEffects model(setup.parameters, setup.effects);
  const double h = 1e-4, f = 2;
  const double w = 2 * std::numbers::pi * f;
  const auto road = [&](double t) { return RoadPoint{0.01 * std::sin(w * t), 0.01 * w * std::cos(w * t)}; };
  const int steps = 20000;  // 2 s, 4 cycles
  EffectState y = model.InitialState(), derivative;
  std::vector<double> rate, force_h, z_sim;
  for (int n = 0; n <= steps; ++n) {
    const double t = n * h;
    EffectState scratch;
    const QuarterCarForces forces = model.Forces(y, road(t), scratch);
    rate.push_back(forces.damper_rate);
    force_h.push_back(forces.damper_force - 1200 * forces.damper_rate);  // the hysteretic part
    z_sim.push_back(y[4]);
    if (n == steps) break;
    const RoadPoint inputs[4] = {road(t), road(t + 0.5 * h), road(t + 0.5 * h), road(t + h)};
    RungeKuttaStep<ClassicRk4>(model, inputs, h, y, derivative);
  }
  // Energy into the hysteresis over the last two cycles (trapezoid of F v dt).
  const int from = steps / 2;
  double energy = 0;
  for (int n = from; n < steps; ++n) {
    energy += 0.5 * h * (force_h[n] * rate[n] + force_h[n + 1] * rate[n + 1]);
  }
  RecordProperty("hysteresis_energy_two_cycles_J", std::to_string(energy));
  EXPECT_GT(energy, 0.0);
  EXPECT_NEAR(force_h[steps], k_w * z_sim[steps], 1e-9 * k_w);

  // Independent Dahl integration: forward Euler with 100 substeps per step,
  // v interpolated linearly.
  double z = 0, max_error = 0;
  const int sub = 100;
  for (int n = 0; n < steps; ++n) {
    for (int j = 0; j < sub; ++j) {
      const double vv = rate[n] + (rate[n + 1] - rate[n]) * (j + 0.5) / sub;
      z += (h / sub) * rho * (vv - std::abs(vv) * z);
    }
    max_error = std::max(max_error, std::abs(z - z_sim[n + 1]));
  }
  RecordProperty("dahl_max_state_error", std::to_string(max_error));
  EXPECT_LT(max_error, 1e-3);
  EXPECT_GT(MaxAbs(z_sim), 0.5);  // the loop is not trivial: z saturates towards +-1
}

// (3a) polynomial_lag delays the polynomial alone: with Coulomb friction on
// the same damper, the force is the lagged polynomial plus the unlagged
// friction, while `lag` delays their sum. Oracles in the test: the friction
// written out, and the lag's ODE integrated by forward Euler at 100 substeps
// with the rate interpolated linearly. The friction is listed before the lag,
// so the stage order (prefilter first) is what puts the lag on the
// polynomial.
TEST(SimEffects, PolynomialLagDelaysThePolynomialAloneAndLagTheSum) {
  const double tau = 0.01, friction = 80, smoothing = 0.02, damping = 1200;
  model::EffectTerm coulomb;
  coulomb.type = "coulomb_friction";
  coulomb.parameter_names = {"force", "smoothing_velocity"};
  coulomb.parameters = {friction, smoothing};
  coulomb.parameter_units = {"N", "m/s"};
  const double h = 1e-4, w = 2 * std::numbers::pi * 2;
  const auto road = [&](double t) { return RoadPoint{0.01 * std::sin(w * t), 0.01 * w * std::cos(w * t)}; };
  const int steps = 10000;  // 1 s
  struct Run {
    std::vector<double> rate, force, state;
  };
  const auto run = [&](const std::string& lag_type) {
    model::Vehicle v = Car();
    v.damper.effects = {coulomb, testing::OneParameterTerm(lag_type, "time_constant", tau, "s")};
    const QuarterCarSetup setup = BuildQuarterCar(v, ModelKind::kNonlinear, {});
    const QuarterCarWithEffects model(setup.parameters, setup.effects);
    EffectState y = model.InitialState(), derivative;
    Run out;
    for (int n = 0; n <= steps; ++n) {
      const double t = n * h;
      EffectState scratch;
      const QuarterCarForces forces = model.Forces(y, road(t), scratch);
      out.rate.push_back(forces.damper_rate);
      out.force.push_back(forces.damper_force);
      out.state.push_back(y[4]);
      if (n == steps) break;
      const RoadPoint inputs[4] = {road(t), road(t + 0.5 * h), road(t + 0.5 * h), road(t + h)};
      RungeKuttaStep<ClassicRk4>(model, inputs, h, y, derivative);
    }
    return out;
  };
  const auto coulomb_force = [&](double v) { return friction * std::tanh(v / smoothing); };
  // The lag's ODE, tau dF/dt = input - F, integrated independently.
  const auto integrate = [&](const Run& r, const auto& input) {
    double f = r.state[0], max_error = 0, peak = 0;
    const int sub = 100;
    for (int n = 0; n < steps; ++n) {
      for (int j = 0; j < sub; ++j) {
        const double v = r.rate[n] + (r.rate[n + 1] - r.rate[n]) * (j + 0.5) / sub;
        f += (h / sub) * (input(v) - f) / tau;
      }
      max_error = std::max(max_error, std::abs(f - r.state[n + 1]));
      peak = std::max(peak, std::abs(f));
    }
    return max_error / peak;
  };
  const Run polynomial = run("polynomial_lag");
  const Run sum = run("lag");
  double force_error = 0, peak = 0, difference = 0;
  for (int n = 0; n <= steps; ++n) {
    force_error = std::max(force_error, std::abs(polynomial.force[n] - polynomial.state[n] - coulomb_force(polynomial.rate[n])));
    EXPECT_NEAR(sum.force[n], sum.state[n], 1e-9 * (1 + std::abs(sum.state[n])));
    peak = std::max(peak, std::abs(polynomial.force[n]));
    difference = std::max(difference, std::abs(polynomial.force[n] - sum.force[n]));
  }
  EXPECT_LT(force_error, 1e-9 * peak);
  const double polynomial_error = integrate(polynomial, [&](double v) { return damping * v; });
  const double sum_error = integrate(sum, [&](double v) { return damping * v + coulomb_force(v); });
  RecordProperty("polynomial_lag_relative_state_error", std::to_string(polynomial_error));
  RecordProperty("lag_relative_state_error", std::to_string(sum_error));
  EXPECT_LT(polynomial_error, 1e-3);
  EXPECT_LT(sum_error, 1e-3);
  // Lagging the friction or not is visible: the friction's step is not delayed.
  EXPECT_GT(difference, 0.2 * friction);
}

// (3b) Bouc-Wen in the simulator: with nu = 1, beta_delta = 0, alpha =
// rho k_w and beta_gamma = rho it is Dahl's law (z_BW = k_w z_D), step for
// step; a general one (delta != 0, nu != 1) runs and dissipates.
TEST(SimEffects, BoucWenDamperIsDahlInItsSpecialCaseAndRunsInGeneral) {
  const double k_w = 150, rho = 400;
  const auto run = [&](const model::EffectTerm& effect, std::vector<double>* force) {
    model::Vehicle v = Car();
    v.damper.effects = {effect};
    const QuarterCarSetup setup = BuildQuarterCar(v, ModelKind::kNonlinear, {});
    const QuarterCarWithEffects model(setup.parameters, setup.effects);
    const double h = 1e-4;
    const double w = 2 * std::numbers::pi * 2;
    const auto road = [&](double t) { return RoadPoint{0.01 * std::sin(w * t), 0.01 * w * std::cos(w * t)}; };
    EffectState y = model.InitialState(), derivative;
    double energy = 0;
    for (int n = 0; n < 10000; ++n) {
      const double t = n * h;
      EffectState scratch;
      const QuarterCarForces f = model.Forces(y, road(t), scratch);
      force->push_back(f.damper_force);
      energy += h * (f.damper_force - 1200 * f.damper_rate) * f.damper_rate;
      const RoadPoint inputs[4] = {road(t), road(t + 0.5 * h), road(t + 0.5 * h), road(t + h)};
      RungeKuttaStep<ClassicRk4>(model, inputs, h, y, derivative);
    }
    return energy;
  };
  std::vector<double> dahl, special, general;
  run(Dahl(k_w, rho), &dahl);
  run(testing::BoucWen(rho * k_w, rho, 0.0, 1.0, 100.0), &special);
  double worst = 0;
  for (std::size_t i = 0; i < dahl.size(); ++i) worst = std::max(worst, std::abs(dahl[i] - special[i]));
  EXPECT_LT(worst, 1e-9 * MaxAbs(dahl));
  const double energy = run(testing::BoucWen(rho * k_w, 0.8 * rho, -0.3 * rho, 1.5, 100.0), &general);
  EXPECT_GT(energy, 0.0);
  double difference = 0;
  for (std::size_t i = 0; i < dahl.size(); ++i) difference = std::max(difference, std::abs(dahl[i] - general[i]));
  EXPECT_GT(difference, 0.05 * MaxAbs(dahl));
}

// (5) RK4 keeps its order with an effect state (a lag on the spring and one
// on the damper: smooth, so the order is the method's).
TEST(SimEffects, Rk4OrderWithAnEffectState) {
  model::Vehicle v = Car();
  v.spring.effects = {Lag(0.02)};
  v.damper.effects = {Lag(0.01)};
  const QuarterCarSetup setup = BuildQuarterCar(v, ModelKind::kNonlinear, {});
  ASSERT_EQ(setup.effects.state_count(), 2);
  const QuarterCarWithEffects model(setup.parameters, setup.effects);
  const double w = 2 * std::numbers::pi * 3;
  const auto road = [w](double t) { return RoadPoint{0.01 * std::sin(w * t), 0.01 * w * std::cos(w * t)}; };
  const double t_end = 0.5;
  auto run = [&](int steps) {
    const double h = t_end / steps;
    EffectState y = model.InitialState(), d;
    for (int n = 0; n < steps; ++n) {
      const double t = n * h;
      const RoadPoint inputs[4] = {road(t), road(t + 0.5 * h), road(t + 0.5 * h), road(t + h)};
      RungeKuttaStep<ClassicRk4>(model, inputs, h, y, d);
    }
    return y;
  };
  const EffectState reference = run(64 * 400);
  auto error = [&](const EffectState& y) {
    return std::abs(y[kSprungPosition] - reference[kSprungPosition]) +
           std::abs(y[4] - reference[4]) / 1e5;
  };
  const double e1 = error(run(400)), e2 = error(run(800)), e3 = error(run(1600));
  const double p1 = std::log2(e1 / e2), p2 = std::log2(e2 / e3);
  RecordProperty("observed_orders", std::to_string(p1) + " " + std::to_string(p2));
  EXPECT_NEAR(p1, 4.0, 0.3) << e1 << " " << e2;
  EXPECT_NEAR(p2, 4.0, 0.3) << e2 << " " << e3;
}

// (6) What cannot be simulated is rejected, naming the file and the field.
TEST(SimEffects, RejectsWhatItCannotSimulate) {
  model::Vehicle v = Car();
  model::EffectTerm inertia;
  inertia.type = "rate_dependence";
  inertia.parameter_names = {"coefficient"};
  inertia.parameters = {2.0};
  // An inertance (rate_dependence on the damper's velocity) feeding lift_off
  // with no lag between (tests/sim/inertance_test.cc runs the cases it can).
  model::EffectTerm floor;
  floor.type = "lift_off";
  floor.parameter_names = {"floor"};
  floor.parameters = {-5000};
  floor.setting_names = {"smoothing"};
  floor.settings = {10};
  v.damper.effects = {inertia, floor};
  v.damper.source = "damper.json";
  try {
    BuildQuarterCar(v, ModelKind::kNonlinear, {});
    FAIL() << "rate_dependence on a damper feeding lift_off must be rejected";
  } catch (const model::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("damper.json"), std::string::npos) << what;
    EXPECT_NE(what.find("effects[0].type"), std::string::npos) << what;
    EXPECT_NE(what.find("acceleration"), std::string::npos) << what;
  }
  // Tire effects that read the tire's rate run (the rate from the road's
  // slope, tests/sim/tire_damping_test.cc); they were refused before it.
  model::Vehicle t = Car();
  t.tire.effects = {Dahl(10, 100)};
  t.tire.source = "tire.json";
  EXPECT_TRUE(BuildQuarterCar(t, ModelKind::kNonlinear, {}).effects.tire.reads_rate());
  // The linear fit carries no effects: it runs on the 4-state path, with a warning.
  const QuarterCarSetup linear = BuildQuarterCar(t, ModelKind::kLinearFit, {});
  EXPECT_FALSE(linear.effects.any());
  EXPECT_FALSE(linear.warnings.empty());
}

// The extension-positive flip: a damper file counting extension positive
// runs the same physical law as the compression-positive one.
TEST(SimEffects, ExtensionSenseFlipsEffectInputsAndForce) {
  model::Vehicle compression = Car();
  compression.damper.effects = {Dahl(100, 300)};
  model::Vehicle extension = Car();
  extension.damper.effects = {Dahl(100, 300)};
  extension.damper.rig_sense = model::Sense::kExtension;  // same law counted the other way
  const QuarterCarSetup a = BuildQuarterCar(compression, ModelKind::kNonlinear, {});
  const QuarterCarSetup b = BuildQuarterCar(extension, ModelKind::kNonlinear, {});
  const QuarterCarWithEffects ma(a.parameters, a.effects), mb(b.parameters, b.effects);
  EffectState y = ma.InitialState();
  y[kUnsprungVelocity] = 0.3;  // shortening at 0.3 m/s
  y[4] = 0.5;                  // z counted in compression
  EffectState yb = y;
  yb[4] = -0.5;                // the same z counted in extension
  EffectState da, db;
  const QuarterCarForces fa = ma.Forces(y, RoadPoint{}, da), fb = mb.Forces(yb, RoadPoint{}, db);
  EXPECT_NEAR(fa.damper_force, fb.damper_force, 1e-9);
  EXPECT_NEAR(da[4], -db[4], 1e-9);
  EXPECT_GT(da[4], 0.0);
}

}  // namespace
}  // namespace qcar::sim
