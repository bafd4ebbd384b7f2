// A vehicle whose damper has a joint law (model/joint_law.h), F = 1200 v +
// J(v, d) with cross terms, against an integration written here: the laws
// spelled out by hand (not qcar's evaluator), the statics solved by hand,
// classical RK4 at a quarter of the step. And an acceleration regressor is
// refused when the vehicle is loaded, naming the file and the field.

#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/simulator.h"
#include "tests/model/joint_law_test_util.h"

namespace qcar::sim {
namespace {

constexpr double kMs = 300, kMus = 40, kK = 18000, kKt = 180000, kG = 9.80665;

model::Vehicle CarWith(const model::ComponentModel& damper) {
  const nlohmann::json json = {
      {"schema", "qcar.vehicle"},
      {"version", 1},
      {"name", "joint"},
      {"sprung_mass", kMs},
      {"unsprung_mass", kMus},
      {"gravity", kG},
      {"spring", {{"law", {{"coefficients_si", {0.0, kK}}}}}},
      {"damper", {{"law", model::ToJson(damper)}}},  // the whole model file inlined
      {"tire", {{"law", {{"coefficients_si", {0.0, kKt}}}}}},
  };
  return model::ResolveVehicle(model::VehicleDefinitionFromJson(json, "joint-vehicle.json", ""));
}

// The damper by hand: v = shortening velocity, d = compression from static.
double HandDamper(double v, double d) {
  const double zv = (v - 0.1) / 0.5, zd = (d - 0.01) / 0.05;
  return 1200 * v + 300 * zv * zd + 800 * zd - 150 * zv * zv * zd;
}

TEST(SimJointLaw, DamperWithCrossTermsMatchesAnIndependentIntegration) {
  const model::Vehicle car = CarWith(testing_joint::JointDamper());
  const QuarterCarSetup setup = BuildQuarterCar(car, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  ASSERT_TRUE(setup.effects.any());
  // Statics: k z0 + F(0, 0) = ms g (the joint term is not 0 at rest here).
  const double z0 = (kMs * kG - HandDamper(0, 0)) / kK, e0 = (kMs + kMus) * kG / kKt;
  EXPECT_NEAR(setup.parameters.spring_static_compression, z0, 1e-9 * z0);
  EXPECT_NEAR(setup.parameters.tire_static_compression, e0, 1e-9 * e0);

  const double amplitude = 0.02, frequency = 1.5, t_end = 2, dt = 1e-3;
  auto road = [&](double t) { return amplitude * std::sin(2 * std::numbers::pi * frequency * t); };
  using Y = std::array<double, 4>;  // x_s, v_s, x_u, v_u
  auto derivative = [&](const Y& y, double t) {
    const double suspension = kK * (z0 + y[2] - y[0]) + HandDamper(y[3] - y[1], y[2] - y[0]);
    const double e = e0 + road(t) - y[2];
    const double contact = e > 0 ? kKt * e : 0.0;
    return Y{y[1], suspension / kMs - kG, y[3], (contact - suspension) / kMus - kG};
  };
  const int substeps = 4, steps = static_cast<int>(std::lround(t_end / dt));
  const double h = dt / substeps;
  Y y{};
  double sum_xs2 = y[0] * y[0];
  for (int n = 0; n < steps * substeps; ++n) {
    const double t = n * h;
    Y stage;
    const Y k1 = derivative(y, t);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h / 2 * k1[i];
    const Y k2 = derivative(stage, t + h / 2);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h / 2 * k2[i];
    const Y k3 = derivative(stage, t + h / 2);
    for (int i = 0; i < 4; ++i) stage[i] = y[i] + h * k3[i];
    const Y k4 = derivative(stage, t + h);
    for (int i = 0; i < 4; ++i) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    if ((n + 1) % substeps == 0) sum_xs2 += y[0] * y[0];
  }
  SimulationOptions options;
  options.t_end = t_end;
  options.dt = dt;
  options.estimate_error = false;
  const SimulationSummary run = Simulate(setup, Road::Parse("sine:amplitude=0.02,frequency=1.5", t_end), options);
  const double xs_rms = std::sqrt(sum_xs2 / (steps + 1));
  EXPECT_NEAR(run.series.x_s.back(), y[0], 1e-6 * amplitude);
  EXPECT_NEAR(run.series.v_u.back(), y[3], 1e-5 * amplitude * 2 * std::numbers::pi * frequency);
  EXPECT_NEAR(run.metrics.sprung_displacement_rms, xs_rms, 1e-6 * xs_rms);

  // The same car without the joint term is measurably different: the term
  // matters at this amplitude (else the comparison above would be empty).
  model::ComponentModel plain = testing_joint::JointDamper();
  plain.joint.reset();
  const QuarterCarSetup plain_setup =
      BuildQuarterCar(CarWith(plain), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const SimulationSummary plain_run =
      Simulate(plain_setup, Road::Parse("sine:amplitude=0.02,frequency=1.5", t_end), options);
  EXPECT_GT(std::abs(plain_run.metrics.sprung_displacement_rms - xs_rms), 1e-3 * xs_rms);
}

TEST(SimJointLaw, AnAccelerationRegressorIsRefusedAtLoad) {
  model::ComponentModel m = testing_joint::JointDamper();
  m.joint->regressors[1] = {"acceleration", "a", "m/s^2", "compression positive", 0.0, 1.0, {-5.0, 5.0}};
  const model::Vehicle car = CarWith(m);
  try {
    BuildQuarterCar(car, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
    FAIL() << "an acceleration regressor was simulated";
  } catch (const model::InputError& e) {
    EXPECT_EQ(e.field(), "joint.regressors[1].role");
    EXPECT_NE(std::string(e.what()).find("acceleration"), std::string::npos);
  }
}

}  // namespace
}  // namespace qcar::sim
