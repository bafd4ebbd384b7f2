// A vehicle whose damper has a joint law (model/joint_law.h), F = 1200 v +
// J(v, d) with cross terms, against an integration written here: the laws
// spelled out by hand (not qcar's evaluator), the statics solved by hand,
// classical RK4 at a quarter of the step; likewise a spring whose
// stiffness depends on its rate. And an acceleration regressor is
// refused when the vehicle is loaded, naming the file and the field.

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/simulator.h"
#include "tests/model/joint_law_test_util.h"
#include "tests/sim/test_util.h"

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

using Y = std::array<double, 4>;  // x_s, v_s, x_u, v_u

// The run written here (testing::LinearTireCarReference) with the
// suspension force given by hand as a function of the state: the final
// state and the RMS of x_s over the samples at multiples of dt.
struct Reference {
  Y final{};
  double xs_rms = 0;
};
template <typename Suspension>
Reference Integrate(const Suspension& suspension, double e0, double amplitude, double frequency, double t_end,
                    double dt) {
  const std::vector<Y> states = testing::LinearTireCarReference(
      [&](const Y& y, double) { return suspension(y); }, kMs, kMus, kKt, kG, e0, amplitude, frequency, t_end, dt);
  double sum_xs2 = 0;
  for (const Y& y : states) sum_xs2 += y[0] * y[0];
  return {states.back(), std::sqrt(sum_xs2 / static_cast<double>(states.size()))};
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
  const Reference reference = Integrate(
      [&](const Y& y) { return kK * (z0 + y[2] - y[0]) + HandDamper(y[3] - y[1], y[2] - y[0]); }, e0, amplitude,
      frequency, t_end, dt);
  const SimulationOptions options = testing::FixedStepOptions(t_end, dt);
  const SimulationSummary run = Simulate(setup, Road::Parse("sine:amplitude=0.02,frequency=1.5", t_end), options);
  EXPECT_NEAR(run.series.x_s.back(), reference.final[0], 1e-6 * amplitude);
  EXPECT_NEAR(run.series.v_u.back(), reference.final[3], 1e-5 * amplitude * 2 * std::numbers::pi * frequency);
  EXPECT_NEAR(run.metrics.sprung_displacement_rms, reference.xs_rms, 1e-6 * reference.xs_rms);

  // The same car without the joint term is measurably different: the term
  // matters at this amplitude (else the comparison above would be empty).
  model::ComponentModel plain = testing_joint::JointDamper();
  plain.joint.reset();
  const QuarterCarSetup plain_setup =
      BuildQuarterCar(CarWith(plain), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const SimulationSummary plain_run =
      Simulate(plain_setup, Road::Parse("sine:amplitude=0.02,frequency=1.5", t_end), options);
  EXPECT_GT(std::abs(plain_run.metrics.sprung_displacement_rms - reference.xs_rms), 1e-3 * reference.xs_rms);
}

// A spring whose stiffness depends on its rate: F = 18000 q + J(q, qdot),
// J = 2000 z_q z_r + 500 z_r (q the compression, qdot its rate; z_q = (q -
// 0.1) / 0.05 m, z_r = qdot / 0.3 m/s), the damper a plain 1200 N s/m.
TEST(SimJointLaw, SpringWithARateDependentStiffnessMatchesAnIndependentIntegration) {
  model::ComponentModel spring;
  spring.component = model::ComponentKind::kSpring;
  spring.input = {"q", "m", "compression positive"};
  spring.output = {"F", "N", "force pushing the ends apart positive"};
  spring.degree = 1;
  spring.coefficients = spring.coefficients_si = spring.scaled_coefficients = {0.0, kK};
  spring.scaling = {0.0, 1.0};
  spring.domain = spring.domain_si = {0.0, 0.5};
  spring.selection = "test";
  model::JointLaw j;
  j.regressors = {{"displacement", "q", "m", "compression positive", 0.1, 0.05, {0.0, 0.5}},
                  {"velocity", "qdot", "m/s", "compression positive", 0.0, 0.3, {-2.0, 2.0}}};
  j.total_degree = 2;
  j.monomials = {{1, 1}, {0, 1}};
  j.scaled_coefficients = {2000.0, 500.0};
  j.stderr_scaled = {std::nan(""), std::nan("")};
  j.ci95 = {{std::nan(""), std::nan("")}, {std::nan(""), std::nan("")}};
  spring.joint = j;
  const nlohmann::json json = {
      {"schema", "qcar.vehicle"}, {"version", 1}, {"name", "rate-spring"}, {"sprung_mass", kMs},
      {"unsprung_mass", kMus}, {"gravity", kG},
      {"spring", {{"law", model::ToJson(spring)}}},
      {"damper", {{"law", {{"coefficients_si", {0.0, 1200.0}}}}}},
      {"tire", {{"law", {{"coefficients_si", {0.0, kKt}}}}}},
  };
  const model::Vehicle car = model::ResolveVehicle(model::VehicleDefinitionFromJson(json, "rate-spring.json", ""));
  const QuarterCarSetup setup = BuildQuarterCar(car, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  auto hand_spring = [](double q, double rate) {
    const double zq = (q - 0.1) / 0.05, zr = rate / 0.3;
    return kK * q + 2000 * zq * zr + 500 * zr;
  };
  // Statics: at rest the rate is 0 and J(q, 0) = 0, so k z0 = ms g.
  const double z0 = kMs * kG / kK, e0 = (kMs + kMus) * kG / kKt;
  EXPECT_NEAR(setup.parameters.spring_static_compression, z0, 1e-9 * z0);
  const double amplitude = 0.02, frequency = 1.5, t_end = 2, dt = 1e-3;
  const Reference reference = Integrate(
      [&](const Y& y) { return hand_spring(z0 + y[2] - y[0], y[3] - y[1]) + 1200 * (y[3] - y[1]); }, e0, amplitude,
      frequency, t_end, dt);
  const SimulationSummary run =
      Simulate(setup, Road::Parse("sine:amplitude=0.02,frequency=1.5", t_end), testing::FixedStepOptions(t_end, dt));
  EXPECT_NEAR(run.series.x_s.back(), reference.final[0], 1e-6 * amplitude);
  EXPECT_NEAR(run.metrics.sprung_displacement_rms, reference.xs_rms, 1e-6 * reference.xs_rms);
}

// Leaving the joint law's displacement domain (here +-2 mm of stroke; the
// velocity stays inside) is watched like a law's input: reported as an
// excursion under 'linear', and the run stops under 'error'.
TEST(SimJointLaw, TheOtherRegressorsDomainIsMonitored) {
  model::ComponentModel m = testing_joint::JointDamper();
  m.joint->regressors[1].domain = {-0.002, 0.002};
  const model::Vehicle car = CarWith(m);
  const Road road = Road::Parse("sine:amplitude=0.02,frequency=1.5", 1.0);
  const SimulationSummary linear =
      Simulate(BuildQuarterCar(car, ModelKind::kNonlinear, model::Extrapolation::kLinear), road, testing::FixedStepOptions(1.0, 1e-3));
  ASSERT_EQ(linear.domains.size(), 4u);  // spring, damper, tire and the damper's stroke
  EXPECT_EQ(linear.domains[1].time_outside, 0.0);  // the damper's velocity stays inside
  EXPECT_GT(linear.domains[3].time_outside, 0.0);
  EXPECT_EQ(linear.domains[3].lower, -0.002);
  EXPECT_GT(std::max(-linear.domains[3].min_value, linear.domains[3].max_value), 0.002);
  try {
    Simulate(BuildQuarterCar(car, ModelKind::kNonlinear, model::Extrapolation::kError), road, testing::FixedStepOptions(1.0, 1e-3));
    FAIL() << "the run went on outside the joint law's domain";
  } catch (const model::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("joint-law regressor"), std::string::npos) << e.what();
  }
  // Without a joint law the car has its three monitors only.
  model::ComponentModel plain = testing_joint::JointDamper();
  plain.joint.reset();
  EXPECT_EQ(Simulate(BuildQuarterCar(CarWith(plain), ModelKind::kNonlinear, model::Extrapolation::kLinear), road,
                     testing::FixedStepOptions(1.0, 1e-3)).domains.size(), 3u);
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
