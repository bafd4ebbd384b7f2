// A Bouc-Wen hysteresis affine in a control voltage (issue 12, item 4: the
// Spencer-Dyke-Sain-Carlson MR damper, whose hysteretic stiffness grows with
// the coil voltage). The loop finds a Dahl term first; scheduled Dahl
// (`hysteresis@voltage`) must then open `bouc_wen@voltage` in its place,
// the schedule carried over (fit/effect_model.h, GeneralizeEffect).
//
// The record is generated here from the truth's ODE, integrated by its own
// RK4 (20 steps a sample, the velocity's formula between samples), sharing
// no code with the loop.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/identify.h"
#include "fit/record.h"
#include "model/effects/registry.h"
#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

// The truth, in the Bouc-Wen benchmark's form with z a force (N):
//   F = c v + z,  dz/dt = alpha(u) v - (bg |v| |z|^(nu-1) z + bd v |z|^nu),
//   alpha(u) = alpha0 + alpha1 u.
// nu = 2, so a Dahl term (nu = 1) cannot reach it; bd != 0 too.
struct Truth {
  double c = 800;                       // N s/m
  double alpha0 = 4e4, alpha1 = 4e4;    // N/m, N/(m V)
  double bg = 3, bd = 1;                // 1/(N m): beta gamma, beta delta at nu = 2
  double nu = 2;
};

double Velocity(double t) {
  const double pi = std::acos(-1.0);
  return 0.1 * std::sin(2 * pi * t) + 0.05 * std::sin(2 * pi * 2.7 * t + 0.3);
}

double Rate(const Truth& k, double alpha, double v, double z) {
  const double a = std::abs(z);
  return alpha * v - (k.bg * std::abs(v) * std::pow(a, k.nu - 1) * z + k.bd * v * std::pow(a, k.nu));
}

// 200 Hz for 20 s; the voltage steps through 0, 1, 2 V every 0.8 s (each
// sample's value held over the interval that ends at it); N(0, 5 N) noise.
fit::RecordInput SpencerDamper(const Truth& k, unsigned seed) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  in.schedule_input = "voltage";
  in.schedule_unit = std::string("V");
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 5);
  const double dt = 1 / 200.0;
  constexpr int kSteps = 20;
  double z = 0;
  for (int i = 0; i < 4000; ++i) {
    const double t = i * dt;
    const double u = 1.0 * static_cast<int>(std::fmod(t / 0.8, 3.0));
    if (i > 0) {
      const double alpha = k.alpha0 + k.alpha1 * u, h = dt / kSteps;
      for (int j = 0; j < kSteps; ++j) {
        const double t0 = t - dt + j * h;
        const double k1 = Rate(k, alpha, Velocity(t0), z);
        const double k2 = Rate(k, alpha, Velocity(t0 + h / 2), z + h / 2 * k1);
        const double k3 = Rate(k, alpha, Velocity(t0 + h / 2), z + h / 2 * k2);
        const double k4 = Rate(k, alpha, Velocity(t0 + h), z + h * k3);
        z += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      }
    }
    const double v = Velocity(t);
    in.t.push_back(t);
    in.x.push_back(v);
    in.schedule.push_back(u);
    in.y.push_back(k.c * v + z + noise(rng));
  }
  return in;
}

fit::IdentifySummary IdentifyHysteresis(const fit::Record& record, int threads) {
  fit::IdentifyOptions options;
  options.allowed = {"hysteresis", "bouc_wen"};
  options.schedule_polynomial = false;  // the truth's polynomial is plain; fewer moves to try
  options.schedule_lag = false;         // and it has no lag
  options.threads = threads;
  return fit::Identify(record, options);
}

// The Dahl law {k_w, rho} mapped at each end of its schedule: alpha = rho
// k_w, beta_gamma = rho, beta_delta = 0, nu = 1 at s_low and at s_high
// (by hand), the parameters named by their end, the rest of the law kept.
TEST(IdentifyScheduleBoucWen, AScheduledDahlGeneralizesEndByEnd) {
  fit::ModelStructure m;
  m.degree = 1;
  m.scaling = {0, 1};
  fit::EffectInstance dahl;
  dahl.kind = *model::effects::FindEffectType("hysteresis");
  dahl.scheduled = true;
  dahl.schedule_low = 0;
  dahl.schedule_high = 2;
  for (const char* end : {"@voltage=0 V", "@voltage=2 V"}) {
    dahl.parameters.push_back({std::string("force") + end, "N", 0, 1e3, 0});
    dahl.parameters.push_back({std::string("rho") + end, "1/m", 1, 1e4, 1});
  }
  m.effects = {dahl};
  const std::vector<double> p = {1, 800, 100, 300, 250, 500};  // c0, c1, then k_w, rho at 0 V and at 2 V
  fit::EffectInstance general;
  general.kind = *model::effects::FindEffectType("bouc_wen");
  for (const char* name : {"alpha", "beta_gamma", "beta_delta", "nu"}) general.parameters.push_back({name, "", -1e9, 1e9, 0});
  fit::ModelStructure out;
  const std::vector<double> q = fit::GeneralizeEffect(m, p, 0, general, &out);
  EXPECT_EQ(q, (std::vector<double>{1, 800, 100 * 300, 300, 0, 1, 250 * 500, 500, 0, 1}));
  ASSERT_EQ(out.effects.size(), 1u);
  const fit::EffectInstance& e = out.effects[0];
  EXPECT_EQ(e.type(), "bouc_wen");
  EXPECT_TRUE(e.scheduled);
  EXPECT_EQ(e.schedule_low, 0);
  EXPECT_EQ(e.schedule_high, 2);
  ASSERT_EQ(e.parameters.size(), 8u);
  EXPECT_EQ(e.parameters[0].name, "alpha@voltage=0 V");
  EXPECT_EQ(e.parameters[7].name, "nu@voltage=2 V");
  EXPECT_EQ(e.EffectParameterCount(), 4);
}

// Pass rule, fixed before the first run: the final law holds bouc_wen,
// scheduled in the voltage and generalizing hysteresis, taken in a step
// after the one that took hysteresis@voltage (the new move); each of the
// truth's eight end values (alpha, beta_gamma, beta_delta, nu at 0 V and
// 2 V, beta's in the effect's units at its reference force) inside its
// single-seed interval (the 95 % interval widened as
// InsideSingleSeedInterval does); the final RMSE within 1.3 x the noise.
TEST(IdentifyScheduleBoucWen, ABoucWenAffineInVoltageIsReachedFromScheduledDahl) {
  const Truth k;
  const fit::Record record = fit::BuildRecord(SpencerDamper(k, 41), {});
  const fit::IdentifySummary s = IdentifyHysteresis(record, 1);
  const std::string trace = testing_identify::Describe(s);
  ASSERT_EQ(s.effects_added.size(), 1u) << trace;
  const fit::AddedEffect& e = s.effects_added[0];
  ASSERT_EQ(e.type, "bouc_wen") << trace;
  EXPECT_EQ(e.generalizes, "hysteresis");
  ASSERT_EQ(e.schedule.input, "voltage") << trace;
  int dahl_step = -1, bouc_wen_step = -1;
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& trial : s.steps[step]) {
      if (trial.added && trial.type == "hysteresis@voltage") dahl_step = static_cast<int>(step);
      if (trial.added && trial.type == "bouc_wen@voltage") bouc_wen_step = static_cast<int>(step);
    }
  }
  EXPECT_GE(dahl_step, 0) << trace;
  EXPECT_GT(bouc_wen_step, dahl_step) << trace;
  ASSERT_EQ(e.values.size(), 8u);
  ASSERT_EQ(e.settings.size(), 1u);
  const double z_ref = e.settings[0].value;  // N: |z / z_ref|^(nu - 1) in the effect
  const double scale = std::pow(z_ref, k.nu - 1);
  for (int end = 0; end < 2; ++end) {
    const double u = e.schedule.range[static_cast<std::size_t>(end)];
    const double truth[4] = {k.alpha0 + k.alpha1 * u, k.bg * scale, k.bd * scale, k.nu};
    for (int j = 0; j < 4; ++j) {
      const std::size_t i = static_cast<std::size_t>(4 * end + j);
      std::printf("  %s = %.6g [%.6g, %.6g], truth %.6g\n", e.names[i].c_str(), e.values[i], e.intervals[i][0],
                  e.intervals[i][1], truth[j]);
      EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(e.intervals[i], truth[j]))
          << e.names[i] << " = " << e.values[i] << " [" << e.intervals[i][0] << ", " << e.intervals[i][1]
          << "], truth " << truth[j];
    }
  }
  EXPECT_LT(s.final.rmse, 1.3 * 5.0);
}

// One candidate per thread or all on one: the same law, to the bit.
TEST(IdentifyScheduleBoucWen, TheSameAtOneAndTwoThreads) {
  const fit::Record record = fit::BuildRecord(SpencerDamper(Truth{}, 41), {});
  const fit::IdentifySummary a = IdentifyHysteresis(record, 1), b = IdentifyHysteresis(record, 2);
  EXPECT_EQ(a.final_parameters, b.final_parameters);
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (std::size_t step = 0; step < a.steps.size(); ++step) {
    ASSERT_EQ(a.steps[step].size(), b.steps[step].size());
    for (std::size_t i = 0; i < a.steps[step].size(); ++i) {
      EXPECT_EQ(a.steps[step][i].type, b.steps[step][i].type);
      EXPECT_EQ(a.steps[step][i].parameters, b.steps[step][i].parameters);
    }
  }
}

}  // namespace
}  // namespace qcar
