// Tire damping: rate_dependence on the tire, c_t de/dt with the tire's
// deflection rate de/dt = dr/dt - v_u (the road's slope at every RK stage),
// in every engine (Simulate, the batched engine, the sampled-record loop),
// against the linear 2-DOF frequency response written out here:
//   ms s^2 Xs = -(c s + k)(Xs - Xu)
//   mus s^2 Xu = (ct s + kt)(R - Xu) - (c s + k)(Xu - Xs),
// and the dynamic contact force (ct s + kt)(R - Xu). Also the sampled
// reconstruction's slope (sim/sampled_input.h) against inputs it must
// reproduce exactly.
//
// Protocol, fixed before the first run: the linear car 300/40 kg, k 18 kN/m,
// c 1200 N*s/m, kt 180 kN/m, ct 600 N*s/m; a 1 mm sine (no lift-off: the
// dynamic tire load stays below the static 3.3 kN); 12 s or more to settle
// (the body mode decays as exp(-1.95 t)), then 10 whole periods projected
// on sin and cos. Pass: relative error < 1e-4 (the tolerance of
// Verification1_SineRoad for the undamped tire), and the oracle must
// distinguish ct from 0 by more than 10 x that tolerance at every frequency
// tested (so the comparison can fail). (First written as 5 %, which the
// 2 Hz tire force, 0.7 % apart, does not reach: at low frequency the
// contact force is set by the masses' acceleration, not the tire's law;
// changed after that first run, the simulation's pass rule untouched.)

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "model/vehicle.h"
#include "sim/batch.h"
#include "sim/road.h"
#include "sim/sampled_input.h"
#include "sim/sampled_quarter_car.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace qcar::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kMs = 300, kMus = 40, kK = 18000, kC = 1200, kKt = 180000, kCt = 600, kAmplitude = 1e-3;

struct Response {
  std::complex<double> sprung, unsprung, tire;  // Xs/R, Xu/R, dynamic contact force / R (N/m)
};

Response Exact(double ct, double f) {
  const std::complex<double> s(0.0, 2 * kPi * f);
  const std::complex<double> suspension = kC * s + kK;
  const std::complex<double> tire = ct * s + kKt;
  const std::complex<double> body = kMs * s * s + suspension;
  const std::complex<double> wheel = kMus * s * s + suspension + tire;
  const std::complex<double> d = body * wheel - suspension * suspension;
  const std::complex<double> xu = tire * body / d;
  return {tire * suspension / d, xu, tire * (1.0 - xu)};
}

using testing::ProjectOnSine;

double Relative(std::complex<double> a, std::complex<double> b) { return std::abs(a - b) / std::abs(b); }

model::Vehicle DampedTireCar() {
  model::Vehicle v = testing::LinearVehicle(kMs, kMus, kK, kC, kKt);
  v.tire.effects = {testing::RateDependence(kCt)};
  v.tire.source = "tire.json";
  return v;
}

std::string SineSpec(double f) {
  char spec[128];
  std::snprintf(spec, sizeof spec, "sine:amplitude=%.17g,frequency=%.17g", kAmplitude, f);
  return spec;
}

TEST(TireDamping, OracleSeesTheDamping) {
  for (double f : {2.0, 10.0, 11.0, 25.0}) {
    EXPECT_GT(Relative(Exact(0, f).tire, Exact(kCt, f).tire), 1e-3) << f;
    EXPECT_GT(Relative(Exact(0, f).unsprung, Exact(kCt, f).unsprung), 1e-3) << f;
  }
}

TEST(TireDamping, SimulateMatchesTheFrequencyResponse) {
  const QuarterCarSetup setup = BuildQuarterCar(DampedTireCar(), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  ASSERT_TRUE(setup.effects.any());
  for (double f : {2.0, 11.0, 25.0}) {
    const int steps_per_period = 200, settle = static_cast<int>(std::ceil(12.0 * f)) + 20, measure = 10;
    SimulationOptions options;
    options.dt = 1.0 / (f * steps_per_period);
    options.t_end = (settle + measure) / f;
    options.estimate_error = false;
    const Road road = Road::Parse(SineSpec(f), options.t_end);
    const SimulationSummary run = Simulate(setup, road, options);
    const std::size_t samples = static_cast<std::size_t>(measure * steps_per_period);
    std::vector<double> dynamic(run.series.tire_force);
    for (double& x : dynamic) x -= setup.equilibrium.tire_force;
    const Response exact = Exact(kCt, f);
    const double error_s = Relative(ProjectOnSine(run.series.t, run.series.x_s, f, samples) / kAmplitude, exact.sprung);
    const double error_u = Relative(ProjectOnSine(run.series.t, run.series.x_u, f, samples) / kAmplitude, exact.unsprung);
    const double error_f = Relative(ProjectOnSine(run.series.t, dynamic, f, samples) / kAmplitude, exact.tire);
    std::printf("  f = %5.1f Hz: errors x_s %.2e, x_u %.2e, tire force %.2e\n", f, error_s, error_u, error_f);
    EXPECT_LT(error_s, 1e-4) << f;
    EXPECT_LT(error_u, 1e-4) << f;
    EXPECT_LT(error_f, 1e-4) << f;
  }
}

// The batched engine (its effects kernel, lane-wise): the final state at
// t_end against the steady state there, Im(H R e^{i w t}) and its rate.
TEST(TireDamping, BatchedEngineEndsOnTheFrequencyResponse) {
  const QuarterCarSetup setup = BuildQuarterCar(DampedTireCar(), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const double f = 11.0, t_end = (std::ceil(12.0 * f) + 20 + 0.37) / f;  // ends mid-period
  const Road road = Road::Parse(SineSpec(f), t_end);
  const StepGrid grid = ChooseStepGrid(t_end, 1.0 / (f * 200));
  BatchRun run;
  run.parameters = &setup.parameters;
  run.static_tire_force = setup.equilibrium.tire_force;
  run.road = &road;
  run.h = grid.h;
  run.steps = grid.steps;
  run.t_end = t_end;
  run.effects = &setup.effects;
  BatchResult result;
  RunBatches(std::span<const BatchRun>(&run, 1), std::span<BatchResult>(&result, 1), 1);
  ASSERT_TRUE(result.ok) << result.error;
  const double w = 2 * kPi * f;
  const std::complex<double> phasor = kAmplitude * std::exp(std::complex<double>(0, w * t_end));
  const Response exact = Exact(kCt, f);
  const double xs = std::imag(exact.sprung * phasor), vs = std::imag(std::complex<double>(0, w) * exact.sprung * phasor);
  const double xu = std::imag(exact.unsprung * phasor),
               vu = std::imag(std::complex<double>(0, w) * exact.unsprung * phasor);
  const double ds = std::abs(exact.sprung) * kAmplitude, du = std::abs(exact.unsprung) * kAmplitude;
  EXPECT_NEAR(result.final_state[kSprungPosition], xs, 1e-4 * ds);
  EXPECT_NEAR(result.final_state[kSprungVelocity], vs, 1e-4 * w * ds);
  EXPECT_NEAR(result.final_state[kUnsprungPosition], xu, 1e-4 * du);
  EXPECT_NEAR(result.final_state[kUnsprungVelocity], vu, 1e-4 * w * du);
  // And the damping matters there: the undamped tire's steady state is elsewhere.
  const double undamped = std::imag(Exact(0, f).unsprung * phasor);
  EXPECT_GT(std::abs(undamped - xu), 1e-2 * du);
}

// The sampled-record loop (what the rig identification simulates): a sine
// post motion sampled at 1 kHz, the cubic hold and its slope.
TEST(TireDamping, SampledRecordMatchesTheFrequencyResponse) {
  const QuarterCarSetup setup = BuildQuarterCar(DampedTireCar(), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const double f = 10.0, period = 1e-3;  // 100 samples per period
  const std::size_t n = static_cast<std::size_t>((std::ceil(12.0 * f) + 20 + 10) / f / period) + 1;
  std::vector<double> t(n), u(n);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = static_cast<double>(k) * period;
    u[k] = kAmplitude * std::sin(2 * kPi * f * t[k]);
  }
  const int substeps = 2;
  const SampledRoadInputs road = TabulateRoadInputs(u, 0, n, substeps, InputHold::kCubic, period);
  std::vector<double> x_u(n), tire(n);
  const bool ok = RunQuarterCarSampled(setup, road.stages.data(), road.samples.data(), n, substeps, period, 1.0,
                                       [&](std::size_t k, const auto& y, const auto&, const QuarterCarForces& forces) {
                                         x_u[k] = y[kUnsprungPosition];
                                         tire[k] = forces.tire_force - setup.equilibrium.tire_force;
                                       });
  ASSERT_TRUE(ok);
  const Response exact = Exact(kCt, f);
  const std::size_t samples = 10 * 100;
  const double error_u = Relative(ProjectOnSine(t, x_u, f, samples) / kAmplitude, exact.unsprung);
  const double error_f = Relative(ProjectOnSine(t, tire, f, samples) / kAmplitude, exact.tire);
  std::printf("  sampled at 1 kHz, cubic: errors x_u %.2e, tire force %.2e\n", error_u, error_f);
  EXPECT_LT(error_u, 1e-4);
  EXPECT_LT(error_f, 1e-4);
}

// The reconstruction's slope: exact for inputs the reconstruction
// reproduces exactly (a cubic under the cubic hold, whose five-point end
// slopes are exact for it; a ramp under the linear one, whose slope is each
// cell's chord), 0 under the zero-order hold, at every stage time and sample.
TEST(TireDamping, SampledSlopesAreTheReconstructionsDerivative) {
  const double period = 0.01;
  const std::size_t n = 40;
  const auto cubic = [](double t) { return 0.3 - 0.2 * t + 0.5 * t * t - 0.4 * t * t * t; };
  const auto cubic_rate = [](double t) { return -0.2 + 1.0 * t - 1.2 * t * t; };
  std::vector<double> u(n), kinked(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * period;
    u[k] = cubic(t);
    kinked[k] = k % 2 == 0 ? 0.0 : 0.01;  // a zigzag: its chords alternate +-1 m/s
  }
  const int substeps = 3;
  const auto& c = ClassicRk4::C;
  const std::vector<double> slopes = TabulateStageSlopes(u, 0, n, substeps, InputHold::kCubic, c, 4, period);
  const std::vector<double> chords = TabulateStageSlopes(kinked, 0, n, substeps, InputHold::kLinear, c, 4, period);
  const std::vector<double> level = TabulateStageSlopes(u, 0, n, substeps, InputHold::kZeroOrder, c, 4, period);
  ASSERT_EQ(slopes.size(), (n - 1) * substeps * 4);
  double worst = 0;
  std::size_t index = 0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    for (int j = 0; j < substeps; ++j) {
      for (int i = 0; i < 4; ++i, ++index) {
        const double t = (static_cast<double>(k) + (j + c[i]) / substeps) * period;
        worst = std::max(worst, std::abs(slopes[index] - cubic_rate(t)));
        EXPECT_NEAR(chords[index], k % 2 == 0 ? 1.0 : -1.0, 1e-12) << index;
        EXPECT_EQ(level[index], 0.0);
      }
    }
  }
  EXPECT_LT(worst, 1e-10);
  const std::vector<double> at_samples = SampleSlopes(u, 0, n, InputHold::kCubic, period);
  for (std::size_t k = 0; k < n; ++k) EXPECT_NEAR(at_samples[k], cubic_rate(static_cast<double>(k) * period), 1e-10) << k;
  const std::vector<double> chord_samples = SampleSlopes(kinked, 0, n, InputHold::kLinear, period);
  EXPECT_NEAR(chord_samples[0], 1.0, 1e-12);       // the cell starting there
  EXPECT_NEAR(chord_samples[n - 1], 1.0, 1e-12);   // the last cell's (n - 2 = 38, even: up)
}

}  // namespace
}  // namespace qcar::sim
