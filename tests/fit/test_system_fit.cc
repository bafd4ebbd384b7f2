// The simulation-error fit of the oscillator (fit/system_fit.h): exact
// derivatives, recovery of a known truth from a record the generator
// (fit/synthetic_system.h, adaptive Dormand-Prince) produced, multiple
// shooting, the initial-state rules and diverging candidates.

#include <gtest/gtest.h>

#include <glog/logging.h>

#include <cmath>
#include <numbers>

#include "fit/oscillator_structure.h"
#include "fit/synthetic_system.h"
#include "fit/system_fit.h"
#include "sim/oscillator.h"

namespace qcar::fit {
namespace {

// Ceres logs rejected evaluations at ERROR level; the summaries carry them.
const bool kQuietCeres = [] {
  FLAGS_minloglevel = 3;
  return true;
}();

SystemRecord ToRecord(const SyntheticSystemRecord& r, double sample_rate) {
  SystemRecord record;
  record.u = r.u;
  record.y = r.y;
  record.sample_period = 1 / sample_rate;
  return record;
}

OscillatorStructure LinearStructure(const SystemRecord& record, double omega) {
  OscillatorStructure s;
  const Moments y = RangeMoments(record.y, {{0, record.size()}});
  const Moments u = RangeMoments(record.u, {{0, record.size()}});
  s.scales = {y.std, u.std, u.std, 1 / omega};
  return s;
}

// The stiffness-mass truth used by several tests: 2 kg, 5e4 N/m, 10 N s/m
// (the Bouc-Wen benchmark's linear part), cubic stiffness 3e9 N/m^3.
SyntheticOscillatorSpec Duffing() {
  SyntheticOscillatorSpec spec;
  spec.mass = 2;
  spec.k1 = 5e4;
  spec.k3 = 3e9;
  spec.c1 = 10;
  spec.offset = 0.5;
  spec.sample_rate = 750;
  spec.samples = 3000;
  spec.f_low = 5;
  spec.f_high = 100;
  spec.input_rms = 20;
  spec.noise_sigma = 2e-6;
  spec.seed = 7;
  return spec;
}

TEST(SimulationFit, JacobianMatchesCentralDifferences) {
  SyntheticOscillatorSpec spec = Duffing();
  spec.samples = 600;
  spec.coulomb_force = 2;
  const SystemRecord record = ToRecord(GenerateOscillatorRecord(spec), spec.sample_rate);
  OscillatorStructure s = LinearStructure(record, std::sqrt(spec.k1 / spec.mass));
  s.spring_degree = 3;
  s.damper_degree = 2;
  model::effects::RecordTraits traits;
  traits.has_time = traits.has_motion = true;
  traits.motion_scale = 0.2;
  traits.displacement_scale = 1e-3;
  traits.y_min = -60;
  traits.y_max = 60;
  // Dahl hysteresis and Coulomb friction: states and smooth nonlinearities.
  s.AddEffect(MakeEffectInstance(*model::effects::FindEffectType("coulomb_friction"), traits));
  s.AddEffect(MakeEffectInstance(*model::effects::FindEffectType("hysteresis"), traits));
  std::vector<double> si = {2.1, 0.4, 4.8e4, 1e7, 2.9e9, 11, 50, 1.5, 0.02, 5, 300};
  const std::vector<double> theta = s.FromSi(si);
  ASSERT_EQ(static_cast<int>(theta.size()), s.ParameterCount());
  const std::vector<double> x0 = {0.3, -0.2, 0.1};
  ASSERT_EQ(static_cast<int>(x0.size()), s.StateCount());
  SimulationFitOptions options;
  options.substeps = 3;
  const SampleRange range{0, record.size()};
  std::vector<double> r0, jacobian;
  ASSERT_TRUE(SimulationResiduals(s, record, range, theta, x0, options, &r0, &jacobian));
  const int columns = s.ParameterCount() + s.StateCount();
  int checked = 0;
  for (int c = 0; c < columns; ++c) {
    std::vector<double> tp = theta, tm = theta, xp = x0, xm = x0;
    const bool is_theta = c < s.ParameterCount();
    double& vp = is_theta ? tp[static_cast<std::size_t>(c)] : xp[static_cast<std::size_t>(c - s.ParameterCount())];
    double& vm = is_theta ? tm[static_cast<std::size_t>(c)] : xm[static_cast<std::size_t>(c - s.ParameterCount())];
    const double h = 1e-6 * std::max(1.0, std::abs(vp));
    vp += h;
    vm -= h;
    std::vector<double> rp, rm;
    ASSERT_TRUE(SimulationResiduals(s, record, range, tp, xp, options, &rp, nullptr));
    ASSERT_TRUE(SimulationResiduals(s, record, range, tm, xm, options, &rm, nullptr));
    double worst = 0, scale = 0;
    for (int row = 0; row < range.size(); ++row) {
      const double numeric = (rp[static_cast<std::size_t>(row)] - rm[static_cast<std::size_t>(row)]) / (2 * h);
      const double exact = jacobian[static_cast<std::size_t>(row * columns + c)];
      worst = std::max(worst, std::abs(numeric - exact));
      scale = std::max(scale, std::abs(exact));
    }
    EXPECT_LT(worst, 1e-5 * scale + 1e-9) << "column " << c << " (" << (is_theta ? s.Describe()[static_cast<std::size_t>(c)].name : "x0") << ")";
    if (scale > 0) ++checked;
  }
  EXPECT_EQ(checked, columns);  // every parameter moves the output
}

TEST(SimulationFit, RecoversDuffingParametersWithinTheirIntervals) {
  const SyntheticOscillatorSpec spec = Duffing();
  const SystemRecord record = ToRecord(GenerateOscillatorRecord(spec), spec.sample_rate);
  OscillatorStructure s = LinearStructure(record, std::sqrt(spec.k1 / spec.mass));
  s.spring_degree = 3;
  // Start 20 % off on every parameter.
  const std::vector<double> start = s.FromSi({2.4, 0.0, 4.0e4, 0.0, 2.4e9, 14.0});
  SimulationFitOptions options;
  options.substeps = 3;
  options.shooting.segment_samples = 200;
  const SimulationFitSummary fit = FitBySimulationError(s, record, {{0, record.size()}}, start, options);
  ASSERT_TRUE(fit.usable) << fit.message;
  EXPECT_NEAR(std::sqrt(fit.sse / fit.samples), spec.noise_sigma, 0.1 * spec.noise_sigma);
  const std::vector<double> si = s.ToSi(fit.theta);
  const std::vector<double> se = s.ToSi(SimulationStandardErrors(s, record, fit, options));
  const double truth[] = {spec.mass, spec.offset, spec.k1, spec.k2, spec.k3, spec.c1};
  for (std::size_t i = 0; i < si.size(); ++i) {
    EXPECT_TRUE(std::isfinite(se[i]) && se[i] > 0) << s.Describe()[i].name;
    // 95 % intervals; 3.5 sigma keeps the chance of a false failure below 1e-3 per parameter.
    EXPECT_LT(std::abs(si[i] - truth[i]), 3.5 * se[i]) << s.Describe()[i].name << " = " << si[i] << " +- " << se[i];
  }
}

TEST(SimulationFit, DivergingStartIsAFailedFitNotACrash) {
  const SyntheticOscillatorSpec spec = Duffing();
  const SystemRecord record = ToRecord(GenerateOscillatorRecord(spec), spec.sample_rate);
  OscillatorStructure s = LinearStructure(record, std::sqrt(spec.k1 / spec.mass));
  // A negative stiffness: the free response grows exponentially.
  const std::vector<double> start = s.FromSi({2.0, 0.0, -4e5, -5.0});
  SimulationFitOptions options;
  options.substeps = 2;
  const SimulationFitSummary fit = FitBySimulationError(s, record, {{0, record.size()}}, start, options);
  EXPECT_FALSE(fit.usable);
  EXPECT_NE(fit.message.find("diverges"), std::string::npos) << fit.message;
}

TEST(SimulationFit, EquationErrorIsExactOnNoiseFreeLinearData) {
  SyntheticOscillatorSpec spec = Duffing();
  spec.k3 = 0;
  spec.noise_sigma = 0;
  spec.sample_rate = 3000;  // well sampled: the five-point stencil is then accurate
  spec.samples = 6000;
  const SystemRecord record = ToRecord(GenerateOscillatorRecord(spec), spec.sample_rate);
  OscillatorStructure s = LinearStructure(record, std::sqrt(spec.k1 / spec.mass));
  std::vector<double> start(4, 1.0);
  const SimulationFitSummary ee = FitByEquationError(s, record, {{0, record.size()}}, start, {});
  const std::vector<double> si = s.ToSi(ee.theta);
  EXPECT_NEAR(si[0], spec.mass, 1e-3 * spec.mass);
  EXPECT_NEAR(si[2], spec.k1, 1e-3 * spec.k1);
  EXPECT_NEAR(si[3], spec.c1, 0.02 * spec.c1);
}

TEST(FreeRun, EstimatedInitialStateMatchesTheTruthAfterTheInitialSamples) {
  SyntheticOscillatorSpec spec = Duffing();
  spec.noise_sigma = 0;
  spec.samples = 1500;
  const SyntheticSystemRecord truth = GenerateOscillatorRecord(spec);
  const SystemRecord record = ToRecord(truth, spec.sample_rate);
  OscillatorStructure s = LinearStructure(record, std::sqrt(spec.k1 / spec.mass));
  s.spring_degree = 3;
  const std::vector<double> theta = s.FromSi({spec.mass, spec.offset, spec.k1, 0.0, spec.k3, spec.c1});
  FreeRunOptions options;
  options.substeps = 8;
  options.init_samples = 50;
  // Start mid-record, where the state is far from rest.
  const FreeRun run = RunFree(s, record, {700, 1500}, theta, options);
  ASSERT_FALSE(run.diverged);
  EXPECT_EQ(run.scored, 750);
  const Moments m = RangeMoments(record.y, {{750, 1500}});
  EXPECT_LT(run.rmse, 2e-4 * m.std);  // the integration error of RK4 at 8 substeps and the cubic input
}

}  // namespace
}  // namespace qcar::fit
