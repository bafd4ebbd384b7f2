// The identification loop on synthetic records, each with an undeclared
// effect the tool is not told about (fit/synthetic.h has the truth). For
// every effect family: the loop names the effect and the final RMSE is
// within 1.3 sigma. Also: two effects in one record, a null record, and a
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
using testing_identify::IdentifySynthetic;

std::string Describe(const fit::IdentifySummary& s) {
  std::string text = "baseline rmse " + std::to_string(s.baseline.rmse) + " select " +
                     std::to_string(s.baseline.select_rmse) + ", final rmse " +
                     std::to_string(s.final.rmse) + " select " + std::to_string(s.final.select_rmse) +
                     ", degree " + std::to_string(s.baseline_structure.degree) + "\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      if (!t.applicable) continue;
      text += "  step " + std::to_string(step) + " " + t.type + ": select " + std::to_string(t.select_rmse) +
              " dBIC " + std::to_string(t.delta_bic) + (t.added ? " ADDED" : "") + " [";
      for (double p : t.parameters) text += std::to_string(p) + " ";
      text += "]\n";
    }
  }
  return text;
}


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

TEST(IdentifyUndeclared, CoulombFrictionInADamper) {
  SyntheticSpec spec = Dyno({10, 1500, 600, 900}, 0.05, 10, 11);
  spec.effects = {{"coulomb_friction", {80, 0.03}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"coulomb_friction"}, 10);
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
}

TEST(IdentifyUndeclared, DahlHysteresisInAnMrDamper) {
  SyntheticSpec spec = Dyno({0, 800, 0, 150}, 0.02, 8, 14);
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.effects = {{"hysteresis", {200, 333}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"hysteresis"}, 8);
}

TEST(IdentifyUndeclared, BumpStopInASpringInMillimetres) {
  SyntheticSpec spec = Strokes(ComponentKind::kSpring, {0, 20000, 50000}, 0.0, 0.1, 10, 15);
  spec.effects = {{"bump_stop", {5e6, 0.08, 2}}};
  CsvUnits units;
  units.x = "mm";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"bump_stop"}, 10);
}

TEST(IdentifyUndeclared, LiftOffOfATireInKilonewtons) {
  SyntheticSpec spec = Strokes(ComponentKind::kTire, {0, 200000, 2e6}, -0.015, 0.03, 10, 16);
  spec.effects = {{"lift_off", {-2000}}};
  CsvUnits units;
  units.x = "mm";
  units.y = "kN";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"lift_off"}, 0.010);
}

TEST(IdentifyUndeclared, RateDependenceOfASpringInCentimetres) {
  SyntheticSpec spec = Strokes(ComponentKind::kSpring, {0, 30000, 0, 1e6}, 0.0, 0.05, 5, 17);
  spec.frequencies = {0.5, 1.0, 2.0};
  spec.effects = {{"rate_dependence", {800}}};
  CsvUnits units;
  units.x = "cm";
  const auto s = IdentifySynthetic(spec, units);
  ExpectNamedAndWithinNoise(s, {"rate_dependence"}, 5);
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
}

TEST(IdentifyUndeclared, TwoEffectsAreBothFound) {
  SyntheticSpec spec = Dyno({0, 1600, 0, 700}, 0.05, 8, 20);
  spec.effects = {{"asymmetry", {1200}}, {"coulomb_friction", {60, 0.025}}};
  CsvUnits units;
  units.x = "mm/s";
  const auto s = IdentifySynthetic(spec, units);
  std::vector<std::string> types = AddedTypes(s);
  std::sort(types.begin(), types.end());
  EXPECT_EQ(types, (std::vector<std::string>{"asymmetry", "coulomb_friction"})) << Describe(s);
  EXPECT_LE(s.final.rmse, 1.3 * 8) << Describe(s);
}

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
