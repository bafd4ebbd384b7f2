// The verification tests of issue 3 that run in-process (1-4, 6 and 7; 5, the
// end-to-end run of a `qcar fit` file, is in cli_test.cc).

#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "model/vehicle.h"
#include "sim/equilibrium.h"
#include "sim/road.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace qcar::sim {
namespace {

using testing::LinearVehicle;
constexpr double kPi = std::numbers::pi;
constexpr double kG = 9.80665;

// ---------------------------------------------------------------- 1. sine road

struct TransferFunctions {
  std::complex<double> sprung, unsprung;
};

// X_s/R and X_u/R of the linear quarter car, from
//   ms s^2 Xs = -(c s + k)(Xs - Xu)
//   mus s^2 Xu = kt (R - Xu) - (c s + k)(Xu - Xs).
TransferFunctions Analytic(double ms, double mus, double k, double c, double kt, double f) {
  const std::complex<double> s(0.0, 2 * kPi * f);
  const std::complex<double> suspension = c * s + k;
  const std::complex<double> body = ms * s * s + suspension;
  const std::complex<double> wheel = mus * s * s + suspension + kt;
  const std::complex<double> d = body * wheel - suspension * suspension;
  return {kt * suspension / d, kt * body / d};
}

// The complex amplitude of x over the last whole periods: testing::ProjectOnSine.
using testing::ProjectOnSine;

TEST(Verification1_SineRoad, LinearSteadyStateMatchesTransferFunction) {
  const double ms = 300, mus = 40, k = 18000, c = 1200, kt = 180000, amplitude = 1e-3;
  const model::Vehicle vehicle = LinearVehicle(ms, mus, k, c, kt);
  const QuarterCarSetup setup = BuildQuarterCar(vehicle, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const auto natural = setup.effective.natural_frequencies_hz;
  // Both resonances, and points below, between and above them.
  const double frequencies[] = {0.3, natural[0], 3.0, natural[1], 30.0};
  for (double f : frequencies) {
    const int steps_per_period = std::max(200, static_cast<int>(std::ceil(1.0 / (f * 1e-3))));
    const int settle_periods = static_cast<int>(std::ceil(12.0 * f)) + 20;  // >= 12 s: transients < 1e-10
    const int measure_periods = 10;
    SimulationOptions options;
    options.dt = 1.0 / (f * steps_per_period);
    options.t_end = (settle_periods + measure_periods) / f;
    options.estimate_error = false;
    char spec[128];
    std::snprintf(spec, sizeof spec, "sine:amplitude=%.17g,frequency=%.17g", amplitude, f);
    const Road road = Road::Parse(spec, options.t_end);
    const double f_road = f;
    const SimulationSummary run = Simulate(setup, road, options);
    const std::size_t samples = static_cast<std::size_t>(measure_periods * steps_per_period);
    const std::complex<double> hs = ProjectOnSine(run.series.t, run.series.x_s, f_road, samples) / amplitude;
    const std::complex<double> hu = ProjectOnSine(run.series.t, run.series.x_u, f_road, samples) / amplitude;
    const TransferFunctions exact = Analytic(ms, mus, k, c, kt, f_road);
    const double error_s = std::abs(hs - exact.sprung) / std::abs(exact.sprung);
    const double error_u = std::abs(hu - exact.unsprung) / std::abs(exact.unsprung);
    RecordProperty("f_" + std::to_string(f), std::to_string(error_s) + " " + std::to_string(error_u));
    std::printf("  f = %8.4f Hz: |Hs| = %.6f (err %.2e, phase err %.2e rad), |Hu| = %.6f (err %.2e, phase err %.2e rad)\n",
                f_road, std::abs(exact.sprung), error_s, std::abs(std::arg(hs) - std::arg(exact.sprung)),
                std::abs(exact.unsprung), error_u, std::abs(std::arg(hu) - std::arg(exact.unsprung)));
    EXPECT_LT(error_s, 1e-4) << "x_s at " << f_road << " Hz";
    EXPECT_LT(error_u, 1e-4) << "x_u at " << f_road << " Hz";
  }
}

// ---------------------------------------------------------------- 2. order

template <class Method>
double ObservedOrder(const QuarterCar& car, double h, double t_end, std::vector<double>* orders) {
  const auto road = [](double t) { return 0.01 * std::sin(2 * kPi * 2.0 * t); };
  const auto run = [&](double step) {
    return IntegrateFixedStep<Method>(car, road, 0.0, step, static_cast<std::int64_t>(std::llround(t_end / step)),
                                      State{0, 0, 0, 0});
  };
  const State reference = run(h / 64);
  auto error = [&](const State& y) {
    double e = 0;
    for (int i : {kSprungPosition, kUnsprungPosition}) e = std::max(e, std::abs(y[i] - reference[i]));
    return e;
  };
  double previous = error(run(h));
  double last = 0;
  for (double step = h / 2; step >= h / 8; step /= 2) {
    const double current = error(run(step));
    last = std::log2(previous / current);
    orders->push_back(last);
    previous = current;
  }
  return last;
}

TEST(Verification2_ConvergenceOrder, Rk4IsFourthOrderOnThePapersNonlinearCar) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const QuarterCar car(setup.parameters);
  // Check the run stays smooth: in contact and inside every domain.
  SimulationOptions options;
  options.t_end = 1.0;
  options.dt = 1e-3;
  const SimulationSummary run = Simulate(setup, Road::Parse("sine:amplitude=0.01,frequency=2", 1.0), options);
  ASSERT_EQ(run.metrics.lift_off_time, 0.0);
  for (const auto& d : run.domains) ASSERT_EQ(d.time_outside, 0.0) << d.component;

  std::vector<double> orders;
  ObservedOrder<ClassicRk4>(car, 1e-3, 1.0, &orders);
  for (double p : orders) {
    std::printf("  rk4 observed order %.3f\n", p);
    EXPECT_NEAR(p, 4.0, 0.3);
  }
  // The same engine with other tableaus shows their orders: it is generic.
  orders.clear();
  ObservedOrder<ThreeEighthsRk4>(car, 1e-3, 1.0, &orders);
  for (double p : orders) {
    std::printf("  rk4 3/8 rule observed order %.3f\n", p);
    EXPECT_NEAR(p, 4.0, 0.3) << "3/8 rule";
  }
  orders.clear();
  ObservedOrder<KuttaRk3>(car, 1e-3, 1.0, &orders);
  for (double p : orders) {
    std::printf("  rk3 observed order %.3f\n", p);
    EXPECT_NEAR(p, 3.0, 0.3) << "rk3";
  }
  orders.clear();
  ObservedOrder<HeunRk2>(car, 5e-4, 1.0, &orders);
  for (double p : orders) {
    std::printf("  heun observed order %.3f\n", p);
    EXPECT_NEAR(p, 2.0, 0.3) << "heun";
  }
}

// ---------------------------------------------------------------- 3. statics

TEST(Verification3_StaticEquilibrium, LinearCarMatchesHandCalculation) {
  const model::Vehicle vehicle = LinearVehicle(300, 40, 20000, 1500, 200000);
  const QuarterCarSetup setup = BuildQuarterCar(vehicle, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  EXPECT_NEAR(setup.equilibrium.spring_compression, 300 * kG / 20000, 1e-12);
  EXPECT_NEAR(setup.equilibrium.tire_compression, 340 * kG / 200000, 1e-12);
}

TEST(Verification3_StaticEquilibrium, QuadraticSpringMatchesQuadraticFormula) {
  // F = 1e4 q + 2e5 q^2 carrying 300 g: q = (-k1 + sqrt(k1^2 + 4 k2 W)) / (2 k2).
  nlohmann::json json = {
      {"schema", "qcar.vehicle"}, {"version", 1}, {"name", "quadratic"},
      {"sprung_mass", 300.0}, {"unsprung_mass", 40.0}, {"gravity", kG},
      {"spring", {{"law", {{"coefficients_si", {0.0, 1e4, 2e5}}, {"domain_si", {0.0, 0.5}}}}}},
      {"damper", {{"law", {{"coefficients_si", {0.0, 1000.0}}}}}},
      {"tire", {{"law", {{"coefficients_si", {0.0, 2e5}}}}}}};
  const model::Vehicle vehicle = model::ResolveVehicle(model::VehicleDefinitionFromJson(json, "test", ""));
  const QuarterCarSetup setup = BuildQuarterCar(vehicle, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const double w = 300 * kG;
  EXPECT_NEAR(setup.equilibrium.spring_compression, (-1e4 + std::sqrt(1e8 + 8e5 * w)) / 4e5, 1e-13);
  EXPECT_NEAR(setup.effective.ks, 1e4 + 4e5 * setup.equilibrium.spring_compression, 1e-6);
}

TEST(Verification3_StaticEquilibrium, LightPresetMatchesHandCalculationFromThePapersCoefficients) {
  // By hand, in the paper's units (mm, N): the spring at its operating point
  // 200 mm: F = 7.8e-7 200^4 - 0.00044 200^3 + 0.081 200^2 - 3.1 200 + 60 =
  // 1248 - 3520 + 3240 - 620 + 60 = 408 N, F' = 3.12e-6 200^3 - 0.00132 200^2 +
  // 0.162 200 - 3.1 = 24.96 - 52.8 + 32.4 - 3.1 = 1.46 N/mm. The damper's rate
  // at rest 1.3 N/(mm/s) = 1300 N*s/m, so its force scale is 1200/1300 and it
  // pushes out at rest with 190 * 1200/1300 N. The spring carries the rest of
  // 300 g; similarity gives z0 = (W / k) (x0 F'(x0) / F(x0)).
  const double damper_push = 190.0 * 1200.0 / 1300.0;
  const double spring_load = 300 * kG - damper_push;
  const double z0 = spring_load / 18000.0 * (200.0 * 1.46 / 408.0);
  // Tire at 2 mm: F = 3.9 4 + 83 2 - 30 = 151.6 N, F' = 7.8 2 + 83 = 98.6 N/mm.
  const double e0 = 340 * kG / 180000.0 * (2.0 * 98.6 / 151.6);

  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  EXPECT_NEAR(setup.equilibrium.spring_compression, z0, 1e-12);
  EXPECT_NEAR(setup.equilibrium.tire_compression, e0, 1e-12);
  EXPECT_NEAR(setup.equilibrium.damper_force, damper_push, 1e-9);
  EXPECT_NEAR(setup.effective.ks, 18000.0, 1e-7);
  EXPECT_NEAR(setup.effective.cs, 1200.0, 1e-9);
  EXPECT_NEAR(setup.effective.kt, 180000.0, 1e-6);
  EXPECT_TRUE(setup.equilibrium.spring_inside_domain);
  EXPECT_TRUE(setup.equilibrium.tire_inside_domain);
}

TEST(Verification3_StaticEquilibrium, TheRunStartsAtRest) {
  for (const char* preset : {"light", "heavy"}) {
    const model::Vehicle vehicle = model::ResolveVehicle(model::LoadVehicleDefinition(preset));
    for (ModelKind kind : {ModelKind::kNonlinear, ModelKind::kLinearFit, ModelKind::kTangentLinear}) {
      const QuarterCarSetup setup = BuildQuarterCar(vehicle, kind, model::Extrapolation::kPolynomial);
      SimulationOptions options;
      options.t_end = 2.0;
      const SimulationSummary run = Simulate(setup, Road::Parse("sine:amplitude=0,frequency=1", 2.0), options);
      EXPECT_LT(run.metrics.sprung_displacement_peak, 1e-12) << preset << " " << ToString(kind);
      EXPECT_LT(run.metrics.unsprung_displacement_peak, 1e-12) << preset << " " << ToString(kind);
    }
  }
}

// ---------------------------------------------------------------- 4. energy

TEST(Verification4_Energy, UndampedLinearCarLosesExactlyTheRk4ModalFactor) {
  // For an undamped linear system RK4 multiplies each mode's energy by
  // |R(i w h)|^2 = 1 - (w h)^6 / 72 + (w h)^8 / 576 per step, where
  // R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: the energy error is RK4's own and
  // nothing else. Check the total energy against that prediction.
  const double ms = 300, mus = 40, k = 18000, kt = 180000, height = 0.005, h = 2e-3, t_end = 10.0;
  const model::Vehicle vehicle = LinearVehicle(ms, mus, k, 0.0, kt);
  const QuarterCarSetup setup = BuildQuarterCar(vehicle, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  SimulationOptions options;
  options.t_end = t_end;
  options.dt = h;
  options.estimate_error = false;
  // An ideal step at t = 0: the road is at `height` from the first stage on,
  // so the car starts displaced by -height from its new equilibrium. 5 mm
  // keeps the wheel on the ground (static tire deflection 18.5 mm), so the
  // system stays linear.
  const SimulationSummary run = Simulate(setup, Road::Parse("step:height=0.005", t_end), options);
  const auto energy = [&](std::size_t i) {
    const double xs = run.series.x_s[i] - height, xu = run.series.x_u[i] - height;
    const double vs = run.series.v_s[i], vu = run.series.v_u[i];
    return 0.5 * ms * vs * vs + 0.5 * mus * vu * vu + 0.5 * k * (xs - xu) * (xs - xu) + 0.5 * kt * xu * xu;
  };
  const double e0 = energy(0);
  ASSERT_NEAR(e0, 0.5 * kt * height * height, 1e-15);

  // Modal split of the initial displacement d = (-H, -H): K phi = w^2 M phi.
  const auto freqs = NaturalFrequencies(ms, mus, k, kt);
  const double d[2] = {-height, -height};
  double predicted = 0;
  double modal_total = 0;
  for (double f : freqs) {
    const double w2 = (2 * kPi * f) * (2 * kPi * f);
    const double phi[2] = {k, k - w2 * ms};  // first row of (K - w^2 M) phi = 0
    const double projection = phi[0] * ms * d[0] + phi[1] * mus * d[1];
    const double norm = phi[0] * ms * phi[0] + phi[1] * mus * phi[1];
    const double modal_energy = 0.5 * w2 * projection * projection / norm;
    const double theta = std::sqrt(w2) * h;
    const double rho = 1 - std::pow(theta, 6) / 72 + std::pow(theta, 8) / 576;
    predicted += modal_energy * std::pow(rho, t_end / h);
    modal_total += modal_energy;
  }
  ASSERT_NEAR(modal_total, e0, 1e-12 * e0);
  const double e_end = energy(run.series.size() - 1);
  std::printf("  energy: E(10 s)/E(0) = %.12f, predicted %.12f, loss %.3e\n", e_end / e0, predicted / e0,
              1 - e_end / e0);
  EXPECT_EQ(run.metrics.lift_off_time, 0.0);
  EXPECT_LT(e_end, e0);  // RK4 is dissipative on oscillators, never gaining energy
  EXPECT_NEAR(e_end / e0, predicted / e0, 1e-10);
}

// The tangent-linear reference has the nonlinear model's small-signal
// behaviour: their responses agree as the input shrinks, and part as it grows.
TEST(TangentLinear, AgreesWithTheNonlinearModelForSmallSignalsOnly) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup nonlinear = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const QuarterCarSetup tangent = BuildQuarterCar(light, ModelKind::kTangentLinear, model::Extrapolation::kPolynomial);
  SimulationOptions options;
  options.t_end = 3.0;
  options.estimate_error = false;
  double previous = 0;
  for (double amplitude : {1e-5, 1e-4, 1e-3, 1e-2}) {
    char spec[96];
    std::snprintf(spec, sizeof spec, "sine:amplitude=%g,frequency=1.5", amplitude);
    const Road road = Road::Parse(spec, options.t_end);
    const double a = Simulate(nonlinear, road, options).metrics.sprung_displacement_rms;
    const double b = Simulate(tangent, road, options).metrics.sprung_displacement_rms;
    const double difference = std::abs(a - b) / b;
    std::printf("  amplitude %g m: nonlinear vs tangent-linear x_s RMS differ by %.3e\n", amplitude, difference);
    if (amplitude == 1e-5) {
      EXPECT_LT(difference, 1e-3);
    }
    // The nonlinear terms are of higher order than the linear ones: the
    // difference grows at least in proportion to the amplitude.
    if (previous > 0) {
      EXPECT_GT(difference, 3 * previous);
    }
    previous = difference;
  }
}

// ---------------------------------------------------------------- 6. ISO 8608

// ISO 8608:2016, Table 1 (its definition, written here rather than taken
// from sim/road.cc): displacement PSD Gd(n) = Gd(n0) (n / n0)^-2 with
// n0 = 0.1 cycles/m, and per class the geometric mean Gd(n0) and the class
// bounds, in 1e-6 m^3. Each class is 4x the one before; bounds are the
// geometric means of neighbouring classes.
struct IsoClass {
  char name;
  double lower, mean, upper;  // Gd(n0), 1e-6 m^3 (lower of A and upper of H open)
};
constexpr IsoClass kIsoClasses[] = {
    {'A', 0, 16, 32},          {'B', 32, 64, 128},        {'C', 128, 256, 512},
    {'D', 512, 1024, 2048},    {'E', 2048, 4096, 8192},   {'F', 8192, 16384, 32768},
    {'G', 32768, 65536, 131072}, {'H', 131072, 262144, 1e300},
};
constexpr double kIsoN0 = 0.1;  // cycles/m

double IsoReferencePsd(char road_class, double n) {
  for (const IsoClass& c : kIsoClasses) {
    if (c.name == road_class) return c.mean * 1e-6 * (kIsoN0 / n) * (kIsoN0 / n);
  }
  ADD_FAILURE() << "no class " << road_class;
  return 0;
}

TEST(Verification6_Iso8608, ClassPsdMatchesTheStandardsTable) {
  for (const IsoClass& c : kIsoClasses) {
    for (double n : {0.011, 0.1, 1.0, 2.83}) {
      EXPECT_NEAR(Road::Iso8608Psd(c.name, n) / IsoReferencePsd(c.name, n), 1.0, 1e-12) << c.name << " n " << n;
    }
  }
}

// Periodogram of the road as the simulator sees it (r(t) sampled in time),
// checked against the class's reference PSD (the standard's constants above,
// not the generator's function).
TEST(Verification6_Iso8608, ProfileSpectrumLiesOnItsClass) {
  const double speed = 20.0, length = 200.0;
  for (char road_class : {'A', 'C', 'E'}) {
    const std::string spec = std::string("iso8608:class=") + road_class + ",speed=20,seed=7,length=200";
    const Road road = Road::Parse(spec, 10.0);
    // Sample one period of the (periodic) profile on a grid other than the
    // generator's, through the time-domain interface.
    const std::size_t n = 8192;
    const double dx = length / static_cast<double>(n);
    std::vector<double> r(n);
    for (std::size_t j = 0; j < n; ++j) r[j] = road(static_cast<double>(j) * dx / speed);
    // Direct DFT at the harmonics i / L; G(n_i) = 2 |X_i|^2 / (N^2 dn).
    const double dn = 1.0 / length;
    std::vector<double> log_n, log_g;
    double variance_estimate = 0;
    for (std::size_t i = 3; i <= 566; ++i) {  // 0.015 .. 2.83 cycles/m
      std::complex<double> x = 0;
      for (std::size_t j = 0; j < n; ++j) {
        x += r[j] * std::polar(1.0, -2 * kPi * static_cast<double>(i * j % n) / static_cast<double>(n));
      }
      const double g = 2 * std::norm(x) / (static_cast<double>(n) * static_cast<double>(n) * dn);
      variance_estimate += g * dn;
      log_n.push_back(std::log(static_cast<double>(i) * dn / kIsoN0));
      log_g.push_back(std::log(g));
    }
    // Least squares log G = log G0 + slope log(n / n0).
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = static_cast<double>(log_n.size());
    for (std::size_t i = 0; i < log_n.size(); ++i) {
      sx += log_n[i]; sy += log_g[i]; sxx += log_n[i] * log_n[i]; sxy += log_n[i] * log_g[i];
    }
    const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    const double g0 = std::exp((sy - slope * sx) / m);
    const double reference = IsoReferencePsd(road_class, kIsoN0);
    double variance_reference = 0;
    for (std::size_t i = 3; i <= 566; ++i) variance_reference += IsoReferencePsd(road_class, static_cast<double>(i) * dn) * dn;
    std::printf("  class %c: Gd(n0) = %.4e m^3 (reference %.4e), slope %.4f, variance ratio %.5f\n", road_class, g0,
                reference, slope, variance_estimate / variance_reference);
    EXPECT_NEAR(slope, -2.0, 0.02) << road_class;
    EXPECT_NEAR(g0 / reference, 1.0, 0.02) << road_class;
    // Inside the class's band, by the table's bounds.
    for (const IsoClass& c : kIsoClasses) {
      if (c.name != road_class) continue;
      EXPECT_GT(g0, c.lower * 1e-6) << road_class;
      EXPECT_LT(g0, c.upper * 1e-6) << road_class;
    }
    EXPECT_NEAR(variance_estimate / variance_reference, 1.0, 0.02) << road_class;
  }
}

TEST(Verification6_Iso8608, SeedsAreReproducibleAndDistinct) {
  const Road a = Road::Parse("iso8608:class=C,speed=10,seed=3", 5.0);
  const Road b = Road::Parse("iso8608:class=C,speed=10,seed=3", 5.0);
  const Road c = Road::Parse("iso8608:class=C,speed=10,seed=4", 5.0);
  double same = 0, different = 0;
  for (double t = 0; t < 5; t += 0.01) {
    same = std::max(same, std::abs(a(t) - b(t)));
    different = std::max(different, std::abs(a(t) - c(t)));
  }
  EXPECT_EQ(same, 0.0);
  EXPECT_GT(different, 1e-3);
  EXPECT_EQ(a(0.0), 0.0);  // starts on the level the car stands on
}

// ---------------------------------------------------------------- 7. lift-off

TEST(Verification7_LiftOff, LargeFastBumpLiftsTheWheelAndIsReported) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  for (ModelKind kind : {ModelKind::kNonlinear, ModelKind::kLinearFit, ModelKind::kTangentLinear}) {
    const QuarterCarSetup setup = BuildQuarterCar(light, kind, model::Extrapolation::kLinear);
    SimulationOptions options;
    options.t_end = 2.0;
    const SimulationSummary fast = Simulate(setup, Road::Parse("bump:height=0.1,length=0.5,speed=20", 2.0), options);
    EXPECT_GT(fast.metrics.lift_off_time, 0.0) << ToString(kind);
    EXPECT_GE(fast.metrics.lift_off_events, 1) << ToString(kind);
    EXPECT_GT(fast.metrics.first_lift_off, 0.0) << ToString(kind);
    double minimum = 1e300;
    for (double f : fast.series.tire_force) minimum = std::min(minimum, f);
    EXPECT_EQ(minimum, 0.0) << "the contact force reaches zero and never goes below";
    bool reported = false;
    for (const auto& w : fast.warnings) reported |= w.find("lifted off") != std::string::npos;
    EXPECT_TRUE(reported);
    std::printf("  %s: lift-off %.3f s in %d event(s)\n", ToString(kind), fast.metrics.lift_off_time,
                fast.metrics.lift_off_events);

    // The same bump, small and slow, keeps the wheel on the ground.
    const SimulationSummary slow = Simulate(setup, Road::Parse("bump:height=0.01,length=2,speed=5", 2.0), options);
    EXPECT_EQ(slow.metrics.lift_off_time, 0.0) << ToString(kind);
    EXPECT_EQ(slow.metrics.lift_off_events, 0) << ToString(kind);
  }
}

}  // namespace
}  // namespace qcar::sim
