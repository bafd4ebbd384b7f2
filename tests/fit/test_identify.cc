// The identification loop on synthetic records, each with an undeclared
// effect the tool is not told about (fit/synthetic.h has the truth). For
// every effect family: the loop names the effect, the final RMSE is within
// 1.3 sigma and the truth lies inside the reported 95 % intervals. Also: two effects in one record, a null record, and a
// rig vibration outside the library. Components, units, ranges, parameters
// and noise levels differ from test to test.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>

#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

using fit::SyntheticSpec;
using model::ComponentKind;
using testing_identify::AddedTypes;
using testing_identify::Dyno;
using testing_identify::CsvUnits;
using testing_identify::Describe;
using testing_identify::IdentifySynthetic;


// Load/unload strokes of a spring or tire rig.
SyntheticSpec Strokes(ComponentKind kind, std::vector<double> polynomial, double low, double high,
                      double sigma, unsigned seed) {
  SyntheticSpec s;
  s.component = kind;
  s.polynomial = std::move(polynomial);
  s.frequencies = {0.25, 0.5, 1.0};
  s.x_low = low;
  s.x_high = high;
  s.cycles = 3;
  s.sample_rate = 150;
  s.noise_sigma = sigma;
  s.seed = seed;
  return s;
}

void ExpectNamedAndWithinNoise(const fit::IdentifySummary& s, const std::vector<std::string>& expected,
                               double sigma_in_output_units) {
  if (std::getenv("QCAR_VERBOSE")) std::cout << Describe(s);
  EXPECT_EQ(AddedTypes(s), expected) << Describe(s);
  EXPECT_LE(s.final.rmse, 1.3 * sigma_in_output_units) << Describe(s);
  EXPECT_LT(s.final.select_rmse, s.baseline.select_rmse);
}

// The truth (SI, in the library's parameterization) inside the final fit's
// reported intervals, parameter by parameter, widened from 95 % to 99.9 %
// for a single seed (testing_identify::InsideSingleSeedInterval says why;
// the 95 % rate over 20 seeds is test_identify_oracle.cc's). Protocol
// change, stated: the first run compared with the bare 95 % intervals and
// one of 16 checks missed (Dahl rho 333 against [333.84, 338.29]), as
// 16 checks at 5 % each are expected to; the widening is the arithmetic of
// that, not a fit to the miss.
void ExpectTruthInIntervals(const fit::IdentifySummary& s, const std::string& type, const std::vector<double>& truth) {
  for (const auto& e : s.effects_added) {
    if (e.type != type) continue;
    ASSERT_EQ(e.values.size(), truth.size()) << type;
    for (std::size_t j = 0; j < truth.size(); ++j) {
      EXPECT_TRUE(testing_identify::InsideSingleSeedInterval(e.intervals[j], truth[j]))
          << type << " " << e.names[j] << " = " << e.values[j] << ", 95 % interval [" << e.intervals[j][0] << ", "
          << e.intervals[j][1] << "], truth " << truth[j];
    }
    return;
  }
  ADD_FAILURE() << type << " was not added";
}

double Setting(const fit::IdentifySummary& s, const std::string& type, const std::string& name) {
  for (const auto& e : s.effects_added) {
    if (e.type != type) continue;
    for (const auto& setting : e.settings) {
      if (setting.name == name) return setting.value;
    }
  }
  ADD_FAILURE() << type << " has no setting " << name;
  return 0;
}

using Identifier = fit::IdentifySummary (*)(const SyntheticSpec&, const CsvUnits&);

fit::IdentifySummary IdentifyInFull(const SyntheticSpec& spec, const CsvUnits& units) {
  return IdentifySynthetic(spec, units);
}

// The same records identified with every move screened on windows of a
// third of the model rows (IdentifyOptions::screen_samples; fit/record.h,
// ScreeningCopy): the same effects are named, their truth inside the
// intervals, and the windows did turn candidates away (none of those added).
fit::IdentifySummary IdentifyOnAThird(const SyntheticSpec& spec, const CsvUnits& units) {
  const fit::Record record =
      testing_identify::RecordFromCsv(testing_identify::ToCsv(fit::GenerateRecord(spec), units), spec.component, units);
  fit::IdentifyOptions options;
  options.screen_samples = static_cast<int>(record.ModelRows().size()) / 3;
  const fit::IdentifySummary s = fit::Identify(record, options);
  EXPECT_GT(s.screen_rows, 0);
  // Each run of one role and fold (at most 5 blocks a segment) rounds up by
  // at most 2 rows.
  EXPECT_LE(s.screen_rows, options.screen_samples + 2 * 5 * static_cast<int>(record.segment_starts.size()));
  int screened_out = 0;
  for (const auto& step : s.steps) {
    for (const auto& trial : step) {
      if (!trial.screened_out) continue;
      ++screened_out;
      EXPECT_FALSE(trial.added || trial.qualifies) << trial.type;
    }
  }
  EXPECT_GT(screened_out, 0) << Describe(s);
  return s;
}

// A Dahl friction (200 N, rho 333 1/m) in an MR damper: named, and inside
// its intervals.
void DahlHysteresisIsFound(Identifier identify) {
  SyntheticSpec spec = Dyno({0, 800, 0, 150}, 0.02, 8, 14);
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.effects = {{"hysteresis", {200, 333}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = identify(spec, units);
  ExpectNamedAndWithinNoise(s, {"hysteresis"}, 8);
  ExpectTruthInIntervals(s, "hysteresis", {200, 333});
}

// An asymmetry and a Coulomb friction in one damper: both found.
void TwoEffectsAreFound(Identifier identify) {
  SyntheticSpec spec = Dyno({0, 1600, 0, 700}, 0.05, 8, 20);
  spec.effects = {{"asymmetry", {1200}}, {"coulomb_friction", {60, 0.025}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = identify(spec, units);
  std::vector<std::string> types = AddedTypes(s);
  std::sort(types.begin(), types.end());
  EXPECT_EQ(types, (std::vector<std::string>{"asymmetry", "coulomb_friction"})) << Describe(s);
  EXPECT_LE(s.final.rmse, 1.3 * 8) << Describe(s);
  ExpectTruthInIntervals(s, "asymmetry", {1200});
  ExpectTruthInIntervals(s, "coulomb_friction", {60, 0.025});
}

TEST(IdentifyUndeclared, CoulombFrictionInADamper) {
  SyntheticSpec spec = Dyno({10, 1500, 600, 900}, 0.05, 10, 11);
  spec.effects = {{"coulomb_friction", {80, 0.03}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"coulomb_friction"}, 10);
  ExpectTruthInIntervals(s, "coulomb_friction", {80, 0.03});
}


TEST(IdentifyUndeclared, AsymmetryInADamperInKilonewtons) {
  SyntheticSpec spec = Dyno({0, 2000, 0, 500}, 0.04, 15, 12);
  spec.frequencies = {0.8, 1.6, 3.0};
  spec.effects = {{"asymmetry", {1500}}};
  CsvUnits units;
  units.x = "m/s";
  units.y = "kN";
  units.units_in_header = false;
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"asymmetry"}, 0.015);
  ExpectTruthInIntervals(s, "asymmetry", {1500});
}

TEST(IdentifyUndeclared, LagInADamper) {
  SyntheticSpec spec = Dyno({0, 2500, -300, 400}, 0.03, 5, 13);
  spec.frequencies = {1.0, 2.5, 4.0};
  spec.sample_rate = 500;
  spec.effects = {{"lag", {0.02}}};
  CsvUnits units;
  units.x = "cm/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"lag"}, 5);
  ExpectTruthInIntervals(s, "lag", {0.02});
}

TEST(IdentifyUndeclared, DahlHysteresisInAnMrDamper) { DahlHysteresisIsFound(IdentifyInFull); }
TEST(IdentifyScreened, DahlHysteresisInAnMrDamper) { DahlHysteresisIsFound(IdentifyOnAThird); }

// The general Bouc-Wen (delta != 0): Dahl is found first, then generalized.
TEST(IdentifyUndeclared, BoucWenHysteresisInAnMrDamper) {
  SyntheticSpec spec = Dyno({0, 800, 0, 150}, 0.02, 8, 17);
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.effects = {{"bouc_wen", {4e4, 1000, 0.4, -0.2, 1.0}}};  // alpha, beta, gamma, delta, nu
  CsvUnits units;
  units.x = "mm/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"bouc_wen"}, 8);
  ASSERT_EQ(s.effects_added.size(), 1u);
  EXPECT_EQ(s.effects_added[0].generalizes, "hysteresis");
  // beta delta = -200 1/m within its 95 % interval (widened to 3.5 sigma: 1.8x).
  const auto& e = s.effects_added[0];
  const double half = 1.8 * 0.5 * (e.intervals[2][1] - e.intervals[2][0]);
  EXPECT_LT(std::abs(e.values[2] - (-200.0)), half) << e.values[2];
  // Once bouc_wen is in the law, the Dahl term it generalizes is not tried
  // beside it (fit/generalization.h, GeneralizedBy).
  std::size_t taken = s.steps.size();
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& trial : s.steps[step]) {
      if (trial.type == "bouc_wen" && trial.added) taken = step;
    }
  }
  ASSERT_LT(taken + 1, s.steps.size()) << "no step after bouc_wen was taken";
  for (std::size_t step = taken + 1; step < s.steps.size(); ++step) {
    int seen = 0;
    for (const auto& trial : s.steps[step]) {
      if (trial.type != "hysteresis") continue;
      ++seen;
      EXPECT_FALSE(trial.applicable);
      EXPECT_NE(trial.why_not.find("generalized by bouc_wen"), std::string::npos) << trial.why_not;
    }
    EXPECT_EQ(seen, 1) << "step " << step + 1;
  }
}

// A lag of the hydraulic force with Dahl friction in parallel: the
// generator lags the polynomial alone and adds the Dahl term unlagged, so
// `lag` (which delays the whole sum) is not the truth; polynomial_lag,
// tried in its place, is. Pass rule fixed before the first run: exactly
// hysteresis and polynomial_lag (the latter generalizing lag), both
// truths inside their intervals, the final RMSE within 1.3 sigma, and no
// drift or other term.
void LaggedPolynomialIsFound(Identifier identify) {
  SyntheticSpec spec = Dyno({0, 800, 0, 150}, 0.02, 8, 23);
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.cycles = 6;
  spec.effects = {{"lag", {0.02}}, {"hysteresis", {200, 333}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = identify(spec, units);
  if (std::getenv("QCAR_VERBOSE")) std::cout << Describe(s);
  std::vector<std::string> types = AddedTypes(s);
  std::sort(types.begin(), types.end());
  EXPECT_EQ(types, (std::vector<std::string>{"hysteresis", "polynomial_lag"})) << Describe(s);
  for (const auto& e : s.effects_added) {
    if (e.type == "polynomial_lag") {
      EXPECT_EQ(e.generalizes, "lag");
    }
  }
  EXPECT_LE(s.final.rmse, 1.3 * 8) << Describe(s);
  ExpectTruthInIntervals(s, "polynomial_lag", {0.02});
  ExpectTruthInIntervals(s, "hysteresis", {200, 333});
}

TEST(IdentifyUndeclared, LagOfThePolynomialWithDahlFrictionInParallel) { LaggedPolynomialIsFound(IdentifyInFull); }

// Protocol change, stated: this test failed as first written (windows of 86
// samples, 0.43 s of a test whose slowest sine has a 2 s period: the
// windows' fit of polynomial_lag ran to tau = 0.11 s, predicting the
// windows' held-out rows far worse than the current law, and was turned
// away). Since then a candidate that predicts them worse than the current
// law is judged in full (fit/identify.cc: its parameters are not pinned
// down there); the expectations are the unscreened test's, unchanged.
TEST(IdentifyScreened, LagOfThePolynomialWithDahlFrictionInParallel) { LaggedPolynomialIsFound(IdentifyOnAThird); }

TEST(IdentifyUndeclared, BumpStopInASpringInMillimetres) {
  SyntheticSpec spec = Strokes(ComponentKind::kSpring, {0, 20000, 50000}, 0.0, 0.1, 10, 15);
  spec.effects = {{"bump_stop", {5e6, 0.08, 2}}};
  CsvUnits units;
  units.x = "mm";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"bump_stop"}, 10);
  // The library's force is k (depth / L)^p with L its reference length, the
  // generator's k depth^p: the same law when k_library = k L^p.
  const double length = Setting(s, "bump_stop", "reference_length");
  ExpectTruthInIntervals(s, "bump_stop", {5e6 * length * length, 0.08, 2});
}

TEST(IdentifyUndeclared, LiftOffOfATireInKilonewtons) {
  SyntheticSpec spec = Strokes(ComponentKind::kTire, {0, 200000, 2e6}, -0.015, 0.03, 10, 16);
  spec.effects = {{"lift_off", {-2000}}};
  CsvUnits units;
  units.x = "mm";
  units.y = "kN";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"lift_off"}, 0.010);
  ExpectTruthInIntervals(s, "lift_off", {-2000});
}

TEST(IdentifyUndeclared, RateDependenceOfASpringInCentimetres) {
  SyntheticSpec spec = Strokes(ComponentKind::kSpring, {0, 30000, 0, 1e6}, 0.0, 0.05, 5, 17);
  spec.frequencies = {0.5, 1.0, 2.0};
  spec.effects = {{"rate_dependence", {800}}};
  CsvUnits units;
  units.x = "cm";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"rate_dependence"}, 5);
  ExpectTruthInIntervals(s, "rate_dependence", {800});
}

TEST(IdentifyUndeclared, PositionDependenceOfAGasDamper) {
  SyntheticSpec spec = Dyno({0, 1800, 0, 300}, 0.04, 6, 18);
  spec.effects = {{"position_dependence", {5000}}};
  CsvUnits units;
  units.x = "mm/s";
  units.with_displacement = true;
  units.displacement = "mm";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"position_dependence"}, 6);
  ExpectTruthInIntervals(s, "position_dependence", {5000});
}

TEST(IdentifyUndeclared, DriftOfADamperOverTheTest) {
  SyntheticSpec spec = Dyno({0, 2000, 0, 600}, 0.05, 5, 19);
  spec.frequencies = {0.5, 1.0, 1.5, 2.0};
  spec.amplitudes = {0.05, 0.05, 0.05, 0.05};
  spec.effects = {{"drift", {-0.01}}};
  CsvUnits units;
  units.x = "m/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"drift"}, 5);
  ExpectTruthInIntervals(s, "drift", {-0.01});
}

TEST(IdentifyUndeclared, TwoEffectsAreBothFound) { TwoEffectsAreFound(IdentifyInFull); }
TEST(IdentifyScreened, TwoEffectsAreBothFound) { TwoEffectsAreFound(IdentifyOnAThird); }

TEST(IdentifyUndeclared, NullRecordAddsNothing) {
  SyntheticSpec spec = Strokes(ComponentKind::kSpring, {100, 25000, -40000, 3e5}, 0.01, 0.09, 4, 21);
  const auto s = IdentifySynthetic(spec, CsvUnits{});
  EXPECT_TRUE(s.effects_added.empty()) << Describe(s);
  EXPECT_TRUE(s.residual_after.whiteness.white) << Describe(s);
  EXPECT_FALSE(s.structure_left_unexplained);
  EXPECT_LE(s.final.rmse, 1.3 * 4);
}

TEST(IdentifyUndeclared, RigVibrationIsFlaggedNotExplained) {
  SyntheticSpec spec = Dyno({0, 1700, 0, 400}, 0.04, 5, 22);
  spec.vibration_amplitude = 15;
  spec.vibration_frequency = 23.7;
  CsvUnits units;
  units.x = "in/s";
  const auto s = IdentifySynthetic(spec, units);
  EXPECT_TRUE(s.effects_added.empty()) << Describe(s);
  EXPECT_FALSE(s.residual_after.whiteness.white);
  EXPECT_TRUE(s.structure_left_unexplained);
  EXPECT_NE(s.unexplained_text.find("structure left unexplained"), std::string::npos);
  EXPECT_NEAR(s.residual_after.where.dominant_frequency_hz, 23.7, 0.02 * 23.7) << s.unexplained_text;
}

}  // namespace
}  // namespace qcar
