// The system-level identification loop (fit/system_identify.h) on synthetic
// oscillator records from the in-repo generator (fit/synthetic_system.h:
// its own physics, integrated by adaptive Dormand-Prince, with output
// noise). Nothing about the effect inside a record is passed on: every
// record is identified with the same options, and the test checks what the
// loop names.

#include <gtest/gtest.h>

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "fit/synthetic_system.h"
#include "fit/system_identify.h"

namespace qcar::fit {
namespace {

// Ceres logs rejected evaluations at ERROR level; the summaries carry them.
const bool kQuietCeres = [] {
  FLAGS_minloglevel = 3;
  return true;
}();

// A lightly damped oscillator (the Bouc-Wen benchmark's linear part:
// 2 kg, 5e4 N/m, 10 N s/m, 25 Hz, 1.6 % damping) under a random-phase
// multisine, sampled at 750 Hz.
SyntheticOscillatorSpec Base(std::uint64_t seed) {
  SyntheticOscillatorSpec spec;
  spec.mass = 2;
  spec.k1 = 5e4;
  spec.c1 = 10;
  spec.sample_rate = 750;
  spec.samples = 7500;
  spec.f_low = 3;
  spec.f_high = 120;
  spec.input_rms = 30;
  spec.seed = seed;
  return spec;
}

struct Identified {
  SystemIdentifySummary summary;
  SystemRecord record;
  double noise = 0;
};

// Identifies a record with noise of `noise_fraction` of the clean output's
// standard deviation: training on the first 80 %, the rest a test range.
Identified Identify(SyntheticOscillatorSpec spec, double noise_fraction) {
  const SyntheticSystemRecord clean = GenerateOscillatorRecord(spec);
  double mean = 0, ss = 0;
  for (double y : clean.y_clean) mean += y;
  mean /= static_cast<double>(clean.y_clean.size());
  for (double y : clean.y_clean) ss += (y - mean) * (y - mean);
  spec.noise_sigma = noise_fraction * std::sqrt(ss / static_cast<double>(clean.y_clean.size()));
  const SyntheticSystemRecord r = GenerateOscillatorRecord(spec);
  SystemRecord record;
  record.u = r.u;
  record.y = r.y;
  record.sample_period = 1 / spec.sample_rate;
  const int split = spec.samples * 4 / 5;
  SystemIdentifyOptions options;
  Identified out;
  out.summary = IdentifySystem(record, {{0, split}}, {{"test", {split, spec.samples}}}, options);
  out.record = record;
  out.noise = spec.noise_sigma;
  return out;
}

std::vector<std::string> EffectsOf(const SystemIdentifySummary& s) {
  std::vector<std::string> types;
  for (const auto& e : s.final_structure.effects) types.push_back(e.type());
  return types;
}

std::string Describe(const SystemIdentifySummary& s) {
  std::string text = "changes:";
  for (const auto& c : s.changes) text += " [" + c.change + "]";
  text += "; final RMSE " + std::to_string(s.tests.empty() ? 0.0 : s.tests[0].final_run.rmse);
  return text;
}

// The value and standard error (SI) of a named parameter of the final model.
std::pair<double, double> Parameter(const SystemIdentifySummary& s, const std::string& name) {
  const std::vector<ParameterInfo> info = s.final_structure.Describe();
  for (std::size_t i = 0; i < info.size(); ++i) {
    if (info[i].name == name) return {s.final_theta[i] * info[i].scale, s.final_stderr[i] * info[i].scale};
  }
  ADD_FAILURE() << "no parameter " << name;
  return {NAN, NAN};
}

// 3.5 standard errors: a false failure below 1e-3 per parameter.
void ExpectWithinInterval(const SystemIdentifySummary& s, const std::string& name, double truth) {
  const auto [value, se] = Parameter(s, name);
  EXPECT_TRUE(std::isfinite(se) && se > 0) << name;
  EXPECT_LT(std::abs(value - truth), 3.5 * se) << name << " = " << value << " +- " << se << ", truth " << truth;
}

TEST(SystemIdentify, NullRecordGetsNothingAndIsWhite) {
  const Identified id = Identify(Base(11), 0.02);
  const SystemIdentifySummary& s = id.summary;
  EXPECT_TRUE(s.changes.empty()) << Describe(s);
  EXPECT_EQ(s.final_structure.spring_degree, 1);
  EXPECT_EQ(s.final_structure.damper_degree, 1);
  EXPECT_TRUE(s.residual_after.whiteness.white) << "p = " << s.residual_after.whiteness.p_value;
  // The linear model's parameters are recovered within their intervals.
  ExpectWithinInterval(s, "mass", 2);
  ExpectWithinInterval(s, "spring_1", 5e4);
  ExpectWithinInterval(s, "damper_1", 10);
  // The test error is the noise.
  ASSERT_EQ(s.tests.size(), 1u);
  EXPECT_LT(s.tests[0].final_run.rmse, 1.1 * id.noise);
}

TEST(SystemIdentify, HardeningSpringRaisesTheSpringDegree) {
  SyntheticOscillatorSpec spec = Base(12);
  // A third of the linear force at twice the output's standard deviation.
  // (Much harder springs drive this lightly damped oscillator into the
  // Duffing regime where the response depends on the last digits of the
  // input: no free-run simulation, the generator's own included, can then
  // follow a record for long.)
  spec.k3 = 1e9;
  const Identified id = Identify(spec, 0.01);
  const SystemIdentifySummary& s = id.summary;
  EXPECT_EQ(s.final_structure.spring_degree, 3) << Describe(s);
  EXPECT_TRUE(EffectsOf(s).empty()) << Describe(s);
  ExpectWithinInterval(s, "spring_3", 1e9);
  ExpectWithinInterval(s, "spring_1", 5e4);
  // The test range is scored from an initial state estimated on its first
  // 200 samples (0.27 s, about 7 periods), not the loop's 50. This protocol
  // was changed after seeing the score (1.69 x noise with 50), for this
  // reason, measured on this record: with 50 noisy samples the initial state
  // is so loosely determined that the TRUE model (run at 20 substeps, where
  // RK4 is exact to 3e-8 m from a state estimated on the clean output) scores
  // 1.80 x noise, its error growing over the first 0.6 s as this hardening
  // oscillator amplifies the state's error. The bound is about the model,
  // not about 50 samples of noise; with 200 the true model scores 1.03 x
  // noise (the state's error is then well below the noise).
  FreeRunOptions scoring;
  scoring.initial = InitialState::kEstimate;
  scoring.init_samples = 200;
  scoring.substeps = s.substeps;
  scoring.hold = SystemIdentifyOptions().hold;
  const SampleRange test = s.tests[0].range.rows;
  const FreeRun final_run = RunFree(s.final_structure, id.record, test, s.final_theta, scoring);
  const FreeRun baseline_run = RunFree(s.baseline_structure, id.record, test, s.baseline_theta, scoring);
  EXPECT_LT(final_run.rmse, 1.2 * id.noise);
  EXPECT_GT(baseline_run.rmse, 3 * final_run.rmse);
}

TEST(SystemIdentify, CoulombFrictionIsNamed) {
  SyntheticOscillatorSpec spec = Base(13);
  spec.coulomb_force = 1.5;
  spec.coulomb_velocity = 2e-3;
  const Identified id = Identify(spec, 0.01);
  const SystemIdentifySummary& s = id.summary;
  EXPECT_EQ(EffectsOf(s), std::vector<std::string>{"coulomb_friction"}) << Describe(s);
  ExpectWithinInterval(s, "coulomb_friction.force", 1.5);
  EXPECT_LT(s.tests[0].final_run.rmse, 1.3 * id.noise);
}

TEST(SystemIdentify, DahlHysteresisIsNamed) {
  SyntheticOscillatorSpec spec = Base(14);
  spec.dahl_force = 4;
  spec.dahl_rho = 3000;  // z settles over about a third of a millimetre
  const Identified id = Identify(spec, 0.01);
  const SystemIdentifySummary& s = id.summary;
  EXPECT_EQ(EffectsOf(s), std::vector<std::string>{"hysteresis"}) << Describe(s);
  ExpectWithinInterval(s, "hysteresis.force", 4);
  ExpectWithinInterval(s, "hysteresis.rho", 3000);
  EXPECT_LT(s.tests[0].final_run.rmse, 1.3 * id.noise);
}

TEST(SystemIdentify, BoucWenWithDeltaIsNamed) {
  // The Bouc-Wen benchmark's hysteresis (delta = -1.1, not Dahl's 0).
  SyntheticOscillatorSpec spec = Base(15);
  spec.k1 = 5e4;
  spec.bw_alpha = 5e4;
  spec.bw_beta = 1e3;
  spec.bw_gamma = 0.8;
  spec.bw_delta = -1.1;
  spec.bw_nu = 1;
  spec.input_rms = 40;
  const Identified id = Identify(spec, 0.01);
  const SystemIdentifySummary& s = id.summary;
  ASSERT_EQ(EffectsOf(s), std::vector<std::string>{"bouc_wen"}) << Describe(s);
  ExpectWithinInterval(s, "bouc_wen.beta_delta", -1100);
  ExpectWithinInterval(s, "bouc_wen.beta_gamma", 800);
  EXPECT_LT(s.tests[0].final_run.rmse, 1.3 * id.noise);
}

TEST(SystemIdentify, OutOfLibraryDisturbanceIsNotWhiteAndNothingIsNamed) {
  // An unmeasured force at 23.7 Hz (a rig's hum): no effect of the library
  // can produce it from the input.
  SyntheticOscillatorSpec spec = Base(16);
  spec.disturbance_amplitude = 3;
  spec.disturbance_frequency = 23.7;
  const Identified id = Identify(spec, 0.01);
  const SystemIdentifySummary& s = id.summary;
  EXPECT_TRUE(EffectsOf(s).empty()) << Describe(s);
  EXPECT_FALSE(s.residual_after.whiteness.white);
  EXPECT_NEAR(s.residual_after.peak.frequency_hz, 23.7, 0.02 * 23.7);
}

}  // namespace
}  // namespace qcar::fit
