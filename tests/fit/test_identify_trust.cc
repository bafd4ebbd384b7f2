// Identification you can trust (issue 12), on generated records with a known
// truth (fit/synthetic.h, or a generator written here): the test rows never
// reach a choice; intervals cover the truth at their stated rate; at-bound
// and unidentifiable parameters are flagged.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "fit/bandwidth.h"
#include "fit/joint_fit.h"
#include "fit/uncertainty.h"
#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

using fit::SyntheticSpec;
using model::ComponentKind;
using testing_identify::AddedTypes;
using testing_identify::Dyno;
using testing_identify::CsvUnits;
using testing_identify::RecordFromCsv;
using testing_identify::ToCsv;

SyntheticSpec FrictionDyno(unsigned seed) {
  SyntheticSpec s;
  s.component = ComponentKind::kDamper;
  s.polynomial = {0, 1500, 0, 600};
  s.frequencies = {0.5, 1.2, 2.5};
  s.amplitudes = {0.04, 0.04, 0.025};
  s.cycles = 4;
  s.sample_rate = 200;
  s.noise_sigma = 5;
  s.seed = seed;
  s.effects = {{"coulomb_friction", {50, 0.02}}};
  return s;
}

CsvUnits DamperUnits() {
  CsvUnits u;
  u.x = "m/s";
  return u;
}

// The test rows are scored, never used: replacing their force by anything
// changes the test score and nothing that was chosen or fitted.
TEST(IdentifyProtocol, TestRowsReachNoChoice) {
  const SyntheticSpec spec = FrictionDyno(41);
  const fit::Record record =
      RecordFromCsv(ToCsv(fit::GenerateRecord(spec), DamperUnits()), spec.component, DamperUnits());
  ASSERT_FALSE(record.TestRows().empty());
  fit::Record corrupted = record;
  std::mt19937 rng(3);
  std::normal_distribution<double> big(0, 500);
  for (int r : record.TestRows()) {
    corrupted.y[r] += 2000 + big(rng);
    corrupted.samples[r].y = corrupted.y[r];
  }
  const fit::IdentifySummary a = fit::Identify(record, fit::IdentifyOptions{});
  const fit::IdentifySummary b = fit::Identify(corrupted, fit::IdentifyOptions{});
  EXPECT_EQ(AddedTypes(a), AddedTypes(b));
  EXPECT_EQ(AddedTypes(a), std::vector<std::string>{"coulomb_friction"});
  EXPECT_EQ(a.final_structure.degree, b.final_structure.degree);
  ASSERT_EQ(a.final_parameters.size(), b.final_parameters.size());
  for (std::size_t j = 0; j < a.final_parameters.size(); ++j) {
    EXPECT_EQ(a.final_parameters[j], b.final_parameters[j]) << j;
  }
  EXPECT_EQ(a.final.select.rmse, b.final.select.rmse);
  EXPECT_EQ(a.final.fit.rmse, b.final.fit.rmse);
  // The test score sees the corruption, and on clean data it is near the noise.
  EXPECT_GT(b.final.test.rmse, 1000);
  EXPECT_LT(a.final.test.rmse, 1.3 * spec.noise_sigma);
  EXPECT_EQ(a.final.test.n, static_cast<int>(record.TestRows().size()));
}

// The select score is cross-validated (fit/identify.h): every model row is
// held out by one fold and predicted by a law fitted without it, so the
// pooled held-out error exceeds the final law's in-sample error on the same
// rows (for least squares by about k / n, here about 0.5 %). A fold law that
// had seen its held-out rows would give the in-sample error.
TEST(IdentifyProtocol, SelectScoresAreHeldOutByEveryFold) {
  const SyntheticSpec spec = FrictionDyno(41);
  const fit::Record record =
      RecordFromCsv(ToCsv(fit::GenerateRecord(spec), DamperUnits()), spec.component, DamperUnits());
  ASSERT_EQ(record.Folds().size(), 4u);
  const fit::IdentifySummary s = fit::Identify(record, fit::IdentifyOptions{});
  EXPECT_EQ(s.final.select.n, static_cast<int>(record.ModelRows().size()));
  EXPECT_EQ(s.final.fit.n, s.final.select.n);
  EXPECT_GT(s.final.select.rmse, 1.0001 * s.final.fit.rmse);
  EXPECT_LT(s.final.select.rmse, 1.3 * spec.noise_sigma);
  EXPECT_NEAR(s.final.select_rmse, s.final.select.rmse, 1e-12 * s.final.select.rmse);  // the same errors
}

// A separate test record: the data record fits and selects with all its rows,
// and the test score is over all the other record's rows.
TEST(IdentifyProtocol, TestRecordIsScoredWholly) {
  const CsvUnits units = DamperUnits();
  const SyntheticSpec spec = FrictionDyno(42);
  fit::RecordOptions options;
  options.test_blocks = false;
  const model::Table table = model::ParseTable(ToCsv(fit::GenerateRecord(spec), units), "a.csv");
  SyntheticSpec other_spec = spec;
  other_spec.seed = 43;
  const model::Table other_table = model::ParseTable(ToCsv(fit::GenerateRecord(other_spec), units), "b.csv");
  fit::RecordColumns columns;
  columns.x = "input";
  columns.y = "force";
  columns.t = "time";
  columns.component = spec.component;
  const fit::Record record = fit::BuildRecord(fit::ReadRecordInput(table, columns), options);
  const fit::Record other = fit::BuildRecord(fit::ReadRecordInput(other_table, columns), options);
  EXPECT_TRUE(record.TestRows().empty());
  const fit::IdentifySummary s = fit::Identify(record, fit::IdentifyOptions{}, &other);
  EXPECT_EQ(s.final.test.n, other.size());
  EXPECT_EQ(s.final.fit.n, record.size());
  EXPECT_LT(s.final.test.rmse, 1.3 * spec.noise_sigma);
  EXPECT_LT(s.final.test.rmse, s.baseline.test.rmse);
  // A record with test rows of its own cannot take a test record too.
  const fit::Record with_test = RecordFromCsv(ToCsv(fit::GenerateRecord(spec), units), spec.component, units);
  EXPECT_THROW(fit::Identify(with_test, fit::IdentifyOptions{}, &other), std::invalid_argument);
}

// ------------------------------------------------------------ uncertainty

// A damper dyno written here: three sine segments at 200 Hz,
// F = c1 v + Fc tanh(v / vs) + AR(1) noise of lag-1 correlation rho and
// marginal standard deviation sigma. Each segment has a whole number of
// samples per half period; with `mid_sample_crossings` the velocity crosses
// zero halfway between two samples, so the smallest sampled |v| is
// v_max sin(pi f dt) (1e-3 m/s in the slowest segment).
fit::Record Ar1Dyno(unsigned seed, double rho, double sigma, double friction, double smoothing,
                    bool mid_sample_crossings = false) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> innovation(0, sigma * std::sqrt(1 - rho * rho));
  fit::RecordInput in;
  in.component = ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  double t0 = 0, noise = 0;
  const double frequencies[] = {0.5, 1.25, 2.5}, amplitudes[] = {0.04, 0.04, 0.025};
  for (int seg = 0; seg < 3; ++seg) {
    const double f = frequencies[seg];
    const double phase = mid_sample_crossings ? M_PI / 2 - M_PI * f / 200 : 0.3;
    const int samples = static_cast<int>(4 / f * 200);
    for (int i = 0; i < samples; ++i) {
      const double t = i / 200.0;
      const double v = amplitudes[seg] * 2 * M_PI * f * std::cos(2 * M_PI * f * t + phase);
      noise = rho * noise + innovation(rng);
      in.t.push_back(t0 + t);
      in.x.push_back(v);
      in.y.push_back(1500 * v + friction * std::tanh(v / smoothing) + noise);
    }
    t0 += samples / 200.0 + 1;
  }
  return fit::BuildRecord(in, fit::RecordOptions{});
}

struct FittedLaw {
  fit::ModelStructure structure;
  std::vector<double> parameters;
};

// Degree 1 plus Coulomb friction, fitted on all rows from a perturbed truth.
FittedLaw FitFriction(const fit::Record& record, double friction, double smoothing) {
  FittedLaw law;
  law.structure.degree = 1;
  law.structure.scaling = {0, 0.25};
  law.structure.effects = {fit::MakeEffectInstance(*model::effects::FindEffectType("coulomb_friction"), record.traits)};
  const std::vector<double> start = {0, 1.1 * 1500 * 0.25, std::max(1.1 * friction, 1.0), 1.1 * smoothing};
  law.parameters = fit::FitJointly(law.structure, record, record.AllRows(), start, fit::JointFitOptions{}).parameters;
  return law;
}

// Across seeds, the 95 % intervals cover the truth about 95 % of the time
// with AR(1) residuals (rho 0.7) thanks to the Newey-West correction, and
// far less often without it; with white residuals the corrected intervals
// cover at their rate too.
TEST(IdentifyUncertainty, IntervalsCoverTheTruthAtTheirStatedRate) {
  const double truth[] = {0.0, 1500, 50, 0.02};  // c0, c1, force, smoothing velocity
  for (double rho : {0.7, 0.0}) {
    int trials = 0;
    std::vector<int> covered(4, 0), covered_classical(4, 0);
    for (unsigned seed = 1; seed <= 120; ++seed) {
      const fit::Record record = Ar1Dyno(seed, rho, 5, 50, 0.02);
      const FittedLaw law = FitFriction(record, 50, 0.02);
      fit::UncertaintyOptions corrected, classical;
      classical.autocorrelation = false;
      const auto a = fit::EstimateUncertainty(law.structure, law.parameters, record, record.AllRows(), corrected);
      const auto b = fit::EstimateUncertainty(law.structure, law.parameters, record, record.AllRows(), classical);
      ASSERT_EQ(a.parameters.size(), 4u);
      ++trials;
      for (int j = 0; j < 4; ++j) {
        covered[j] += a.parameters[j].interval[0] <= truth[j] && truth[j] <= a.parameters[j].interval[1];
        covered_classical[j] += b.parameters[j].interval[0] <= truth[j] && truth[j] <= b.parameters[j].interval[1];
      }
    }
    for (int j = 0; j < 4; ++j) {
      const double rate = static_cast<double>(covered[j]) / trials;
      const double classical_rate = static_cast<double>(covered_classical[j]) / trials;
      std::cout << "rho " << rho << " parameter " << j << ": coverage " << rate << " (classical " << classical_rate
                << ")\n";
      // 120 trials: the binomial standard deviation at 0.95 is 0.02.
      EXPECT_GE(rate, 0.89) << "rho " << rho << " parameter " << j;
      EXPECT_LE(rate, 0.995) << "rho " << rho << " parameter " << j;
      if (rho > 0) {
        EXPECT_LT(classical_rate, 0.85) << "parameter " << j;
      } else {
        EXPECT_GE(classical_rate, 0.89) << "parameter " << j;
      }
    }
  }
}

bool HasFlag(const fit::ParameterEstimate& p, const std::string& prefix) {
  for (const auto& f : p.flags) {
    if (f.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

// A damper whose "friction" pushes the wrong way (-20 N) fits with the
// friction force at its bound 0: flagged, held there, one-sided interval.
TEST(IdentifyUncertainty, ParameterAtItsBoundIsFlaggedWithAOneSidedInterval) {
  const fit::Record record = Ar1Dyno(5, 0, 2, -20, 0.02);
  const FittedLaw law = FitFriction(record, 0, 0.02);
  const auto u = fit::EstimateUncertainty(law.structure, law.parameters, record, record.AllRows(), {});
  const auto& force = u.parameters[2];
  EXPECT_EQ(force.name, "coulomb_friction.force");
  EXPECT_EQ(force.value, 0);
  EXPECT_TRUE(HasFlag(force, "at_bound"));
  EXPECT_TRUE(std::isnan(force.stderr_si));
  EXPECT_EQ(force.interval[0], 0);
  EXPECT_GT(force.interval[1], 0);
  // The polynomial is still estimated, with no flag on the slope.
  EXPECT_FALSE(u.parameters[1].flags.size() > 0) << u.parameters[1].flags[0];
  EXPECT_GT(u.parameters[1].stderr_si, 0);
}

// Friction with a smoothing velocity far below every sampled |v|: tanh is
// +-1 at every sample, so the data say nothing about v_s (flagged), while
// the force stays well determined.
TEST(IdentifyUncertainty, UnidentifiableParameterIsFlagged) {
  const fit::Record record = Ar1Dyno(6, 0, 2, 40, 5e-5, true);
  FittedLaw law = FitFriction(record, 40, 5e-5);
  // The fit drifts along the flat valley, here to the lower bound (flagged
  // at_bound); every v_s in it is an optimum, so take the truth's.
  EXPECT_TRUE(law.parameters[3] < 2e-4);
  law.parameters[3] = 5e-5;
  const auto u = fit::EstimateUncertainty(law.structure, law.parameters, record, record.AllRows(), {});
  const auto& smoothing = u.parameters[3];
  EXPECT_TRUE(HasFlag(smoothing, "unidentifiable") || HasFlag(smoothing, "rel_stderr_gt_1"))
      << smoothing.value << " +- " << smoothing.stderr_si;
  EXPECT_TRUE(u.parameters[2].flags.empty());
  EXPECT_LT(u.parameters[2].stderr_si, 1);
}

// A spring stroked over 10..11 cm: the raw intercept and slope of a line are
// almost perfectly (negatively) correlated there, and both are flagged.
TEST(IdentifyUncertainty, StronglyCorrelatedPairIsFlagged) {
  fit::RecordInput in;
  in.component = ComponentKind::kSpring;
  in.input = model::Dimension::kLength;
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0, 3);
  for (int i = 0; i < 400; ++i) {
    const double x = 0.10 + 0.01 * i / 399.0;
    in.x.push_back(x);
    in.y.push_back(20000 * x + noise(rng));
  }
  const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
  fit::ModelStructure m;
  m.degree = 1;
  m.scaling = {0.105, 0.005};
  const auto fitted = fit::FitJointly(m, record, record.AllRows(), {0, 0}, fit::JointFitOptions{});
  const auto u = fit::EstimateUncertainty(m, fitted.parameters, record, record.AllRows(), {});
  EXPECT_LT(u.correlation[0][1], -0.99);
  EXPECT_NEAR(u.correlation[0][1], u.correlation[1][0], 1e-12);
  EXPECT_TRUE(HasFlag(u.parameters[0], "corr>0.99:c1"));
  EXPECT_TRUE(HasFlag(u.parameters[1], "corr>0.99:c0"));
  // The slope's interval covers the truth (one record: a 95 % event).
  EXPECT_LT(u.parameters[1].interval[0], 20000);
  EXPECT_GT(u.parameters[1].interval[1], 20000);
}

// The loop flags a degree chosen at the largest tried, in the parameters and
// the warnings.
TEST(IdentifyUncertainty, DegreeAtTheMaximumIsFlagged) {
  SyntheticSpec spec;
  spec.component = ComponentKind::kSpring;
  spec.polynomial = {0, 20000, 0, 4e6};
  spec.frequencies = {0.25, 0.5};
  spec.x_low = -0.05;
  spec.x_high = 0.08;
  spec.noise_sigma = 2;
  spec.seed = 9;
  fit::IdentifyOptions options;
  options.baseline.max_degree = 2;
  options.max_effects = 0;
  const auto s = testing_identify::IdentifySynthetic(spec, CsvUnits{}, options);
  ASSERT_EQ(s.final_structure.degree, 2);
  EXPECT_TRUE(HasFlag(s.uncertainty.parameters[2], "degree_at_maximum"));
  bool warned = false;
  for (const auto& w : s.warnings) warned = warned || w.find("largest tried") != std::string::npos;
  EXPECT_TRUE(warned);
  // Every parameter of the final law is listed, c0..c2.
  ASSERT_EQ(s.uncertainty.parameters.size(), 3u);
  EXPECT_EQ(s.uncertainty.parameters[0].unit, "N");
  EXPECT_EQ(s.uncertainty.parameters[2].unit, "N/m^2");
}

// ------------------------------------------------------------ parsimony

// A Dahl hysteresis record fitted with Coulomb friction first and the
// hysteresis after: the friction (a proxy for the hysteresis) no longer earns
// its place and backward elimination removes it; the hysteresis stays.
TEST(IdentifyParsimony, BackwardEliminationRemovesATermMadeRedundant) {
  SyntheticSpec spec = Dyno({0, 800, 0, 150}, 0.02, 4, 51);
  spec.amplitudes = {0.02, 0.012, 0.008};
  spec.effects = {{"hysteresis", {200, 333}}};
  const fit::Record record =
      RecordFromCsv(ToCsv(fit::GenerateRecord(spec), DamperUnits()), spec.component, DamperUnits());
  const std::vector<int> rows = record.FitRows();
  fit::ModelStructure m;
  m.degree = 3;
  m.scaling = {0, record.traits.XScale()};
  const fit::JointFitOptions joint;
  std::vector<double> p = fit::FitJointly(m, record, rows, {0, 0, 0, 0}, joint).parameters;
  for (const char* type : {"coulomb_friction", "hysteresis"}) {
    const auto start = fit::InitializeEffect(*model::effects::FindEffectType(type), m, p, record, rows, joint);
    m.effects.push_back(start.instance);
    p = fit::FitJointly(m, record, rows, start.parameters, joint).parameters;
  }
  const fit::Elimination e = fit::BackwardEliminate(m, p, record, fit::IdentifyOptions{});
  ASSERT_EQ(e.removals.size(), 1u);
  EXPECT_EQ(e.removals[0].removed, "coulomb_friction");
  ASSERT_EQ(e.structure.effects.size(), 1u);
  EXPECT_EQ(e.structure.effects[0].type(), "hysteresis");
  EXPECT_EQ(e.parameters.size(), 4u + 2u);
  // Not worse by the rule's margin without it.
  EXPECT_LT(e.removals[0].select_rmse_without, 1.01 * e.removals[0].select_rmse_with);
  // The hysteresis is recovered once alone (truth 200 N).
  EXPECT_NEAR(e.parameters[4], 200, 20);

  // Both effects genuinely present: neither is removed.
  SyntheticSpec both = spec;
  both.effects = {{"coulomb_friction", {60, 0.004}}, {"hysteresis", {200, 333}}};
  const fit::Record record2 =
      RecordFromCsv(ToCsv(fit::GenerateRecord(both), DamperUnits()), spec.component, DamperUnits());
  fit::ModelStructure m2 = m;
  m2.effects.clear();
  std::vector<double> p2 = fit::FitJointly(m2, record2, record2.FitRows(), {0, 0, 0, 0}, joint).parameters;
  for (const char* type : {"coulomb_friction", "hysteresis"}) {
    const auto start =
        fit::InitializeEffect(*model::effects::FindEffectType(type), m2, p2, record2, record2.FitRows(), joint);
    m2.effects.push_back(start.instance);
    p2 = fit::FitJointly(m2, record2, record2.FitRows(), start.parameters, joint).parameters;
  }
  EXPECT_TRUE(fit::BackwardEliminate(m2, p2, record2, fit::IdentifyOptions{}).removals.empty());
}

// A damper whose force falls with its displacement (a negative stiffness,
// -4000 N/m, which no damper has): position_dependence would fit it, but only
// with that value, so it is refused and reported as unexplained structure.
TEST(IdentifyParsimony, ImplausibleCandidateIsRefused) {
  SyntheticSpec spec = Dyno({0, 1800, 0, 300}, 0.04, 6, 52);
  spec.effects = {{"position_dependence", {-4000}}};
  CsvUnits units = DamperUnits();
  units.with_displacement = true;
  const auto s = testing_identify::IdentifySynthetic(spec, units);
  for (const auto& type : AddedTypes(s)) EXPECT_NE(type, "position_dependence");
  const fit::RefusedCandidate* refused = nullptr;
  for (const auto& r : s.refused) {
    if (r.type == "position_dependence") refused = &r;
  }
  ASSERT_NE(refused, nullptr);
  EXPECT_NE(refused->needed.find("negative stiffness"), std::string::npos) << refused->needed;
  // The value it needed is about the truth, -4000 N/m (the text printed "-4..." until the
  // selection was cross-validated over every block and the same fit gave -3997).
  const std::size_t equals = refused->needed.find("= ");
  ASSERT_NE(equals, std::string::npos) << refused->needed;
  EXPECT_NEAR(std::stod(refused->needed.substr(equals + 2)), -4000, 400) << refused->needed;
  EXPECT_TRUE(s.structure_left_unexplained);
  EXPECT_NE(s.unexplained_text.find("refused as implausible"), std::string::npos) << s.unexplained_text;
  EXPECT_NE(s.unexplained_text.find("position_dependence (step 1)"), std::string::npos) << s.unexplained_text;
  // The same record with a positive stiffness (a gas charge) takes it, near the truth.
  SyntheticSpec gas = spec;
  gas.effects = {{"position_dependence", {4000}}};
  const auto g = testing_identify::IdentifySynthetic(gas, units);
  ASSERT_EQ(AddedTypes(g), std::vector<std::string>{"position_dependence"});
  EXPECT_NEAR(g.effects_added[0].values[0], 4000, 400);
}

// A damper with seal friction (the README example's law, generated here) and
// a small fluid inertia (5 kg, inside the damper's rule). Before both are in
// the law, a negative stiffness imitates the inertia (refused: implausible),
// and a Dahl hysteresis or a drift imitates the friction (refused: its gain is
// a function of the input alone); once friction and the inertia are added,
// those moves no longer pass the addition rule. Such refusals are moot, not
// structure left unexplained, whether the loop stops because nothing qualifies
// (its last step tried every move against the final law) or at max_effects
// (the refused moves are then re-tried once against it).
SyntheticSpec SealFrictionDyno(unsigned seed) {
  SyntheticSpec s = FrictionDyno(seed);  // a damper, 4 cycles per segment
  s.polynomial = {0, 1500, 600, 900};
  s.frequencies = {0.5, 1, 2, 4};
  s.amplitudes = {0.025, 0.025, 0.025, 0.025};
  s.sample_rate = 250;
  s.noise_sigma = 10;
  s.effects = {{"coulomb_friction", {80, 0.03}}};
  return s;
}

TEST(IdentifyParsimony, RefusalsALaterAdditionMadeMootAreNotUnexplained) {
  SyntheticSpec spec = SealFrictionDyno(64);
  spec.effects.push_back({"rate_dependence", {5}});
  for (int max_effects : {6, 2}) {
    fit::IdentifyOptions options;
    options.max_effects = max_effects;
    const auto s = testing_identify::IdentifySynthetic(spec, DamperUnits(), options);
    std::vector<std::string> added = AddedTypes(s);
    std::sort(added.begin(), added.end());
    ASSERT_EQ(added, (std::vector<std::string>{"coulomb_friction", "rate_dependence"})) << testing_identify::Describe(s);
    // The premise: refusals of both kinds at step 1, before both were in.
    bool implausible = false, input_shape = false;
    for (const auto& r : s.refused) {
      if (r.step != 1) continue;
      if (r.refusal == fit::Refusal::kImplausible) {
        implausible = true;
        ASSERT_EQ(r.type, "position_dependence");
        ASSERT_EQ(r.needed_values.size(), 1u);
        EXPECT_EQ(r.needed_values[0].name, "position_dependence.stiffness");
        EXPECT_LT(r.needed_values[0].value, 0);
        EXPECT_EQ(r.needed_values[0].plausible[0], 0);
        EXPECT_TRUE(std::isinf(r.needed_values[0].plausible[1]));
      }
      if (r.refusal == fit::Refusal::kInputShape) {
        input_shape = true;
        EXPECT_TRUE(r.needed_values.empty());
      }
    }
    ASSERT_TRUE(implausible && input_shape) << testing_identify::Describe(s);
    for (const auto& r : s.refused) {
      EXPECT_FALSE(r.still_better) << r.type << " (step " << r.step << "): " << r.needed;
      EXPECT_NE(r.step, s.final_law_step) << r.type << ": refused again against the final law";
    }
    // Which step tried the moves against the final law: the last (nothing
    // qualified there), or the re-try after the two effects allowed.
    EXPECT_EQ(s.steps.size(), max_effects == 2 ? 2u : 3u);
    EXPECT_EQ(s.final_law_step, 3) << max_effects;
    EXPECT_TRUE(s.residual_after.whiteness.white);
    EXPECT_FALSE(s.structure_left_unexplained) << s.unexplained_text;
  }
  // The re-try after max_effects is the same at one and two threads.
  fit::IdentifyOptions one, two;
  one.max_effects = two.max_effects = 2;
  one.threads = 1;
  two.threads = 2;
  const auto a = testing_identify::IdentifySynthetic(spec, DamperUnits(), one);
  const auto b = testing_identify::IdentifySynthetic(spec, DamperUnits(), two);
  EXPECT_EQ(a.final_parameters, b.final_parameters);
  ASSERT_EQ(a.refused.size(), b.refused.size());
  for (std::size_t i = 0; i < a.refused.size(); ++i) {
    EXPECT_EQ(a.refused[i].type, b.refused[i].type);
    EXPECT_EQ(a.refused[i].step, b.refused[i].step);
    EXPECT_EQ(a.refused[i].select_rmse, b.refused[i].select_rmse);
    EXPECT_EQ(a.refused[i].still_better, b.refused[i].still_better);
  }
}

// A damper with an inerter (force 60 kg times the acceleration, physics the
// damper component lacks: its rule holds a fluid inertia to 10 % of the force
// range at the peak rate) and seal friction. Friction is added;
// rate_dependence would fit the inerter, but only with an implausible
// inertia, and it still would against the final law: structure left
// unexplained, with the value it needed.
TEST(IdentifyParsimony, AnImplausibleCandidateStillBetterAgainstTheFinalLawIsUnexplained) {
  SyntheticSpec spec = SealFrictionDyno(62);
  spec.effects = {{"coulomb_friction", {80, 0.03}}, {"rate_dependence", {60}}};
  const fit::Record record =
      RecordFromCsv(ToCsv(fit::GenerateRecord(spec), DamperUnits()), spec.component, DamperUnits());
  const auto s = fit::Identify(record, fit::IdentifyOptions{});
  for (const auto& type : AddedTypes(s)) EXPECT_NE(type, "rate_dependence");
  const fit::RefusedCandidate* last = nullptr;
  for (const auto& r : s.refused) {
    if (r.type == "rate_dependence" && r.step == s.final_law_step) last = &r;
  }
  ASSERT_NE(last, nullptr) << testing_identify::Describe(s);
  EXPECT_TRUE(last->still_better);
  EXPECT_EQ(last->refusal, fit::Refusal::kImplausible);
  ASSERT_EQ(last->needed_values.size(), 1u);
  const fit::NeededValue& needed = last->needed_values[0];
  EXPECT_EQ(needed.name, "rate_dependence.coefficient");
  EXPECT_EQ(needed.unit, "kg");
  // The rule's range, computed here from its statement: [0, 0.1 x force
  // range / peak acceleration]; the value needed is about the truth, 60 kg.
  double y_low = record.y[0], y_high = record.y[0], peak_rate = 0;
  for (std::size_t i = 0; i < record.y.size(); ++i) {
    y_low = std::min(y_low, record.y[i]);
    y_high = std::max(y_high, record.y[i]);
    peak_rate = std::max(peak_rate, std::abs(record.samples[i].rate));
  }
  EXPECT_EQ(needed.plausible[0], 0);
  EXPECT_NEAR(needed.plausible[1], 0.1 * (y_high - y_low) / peak_rate, 1e-6 * needed.plausible[1]);
  EXPECT_GT(needed.value, needed.plausible[1]);
  EXPECT_NEAR(needed.value, 60, 6);
  EXPECT_TRUE(s.structure_left_unexplained);
  EXPECT_NE(s.unexplained_text.find("refused as implausible: rate_dependence (step " +
                                    std::to_string(s.final_law_step) + ")"),
            std::string::npos)
      << s.unexplained_text;
}

// The Pareto list runs from the baseline's size up, each entry better on
// select than every smaller one, and holds the final model.
TEST(IdentifyParsimony, ParetoListIsOrderedAndHoldsTheFinalModel) {
  const SyntheticSpec spec = FrictionDyno(53);
  const auto s = testing_identify::IdentifySynthetic(spec, DamperUnits());
  ASSERT_GE(s.pareto.size(), 1u);
  int finals = 0;
  for (std::size_t i = 0; i < s.pareto.size(); ++i) {
    finals += s.pareto[i].final;
    EXPECT_TRUE(std::isfinite(s.pareto[i].test_rmse));
    if (i > 0) {
      EXPECT_GT(s.pareto[i].parameters, s.pareto[i - 1].parameters);
      EXPECT_LT(s.pareto[i].select_rmse, s.pareto[i - 1].select_rmse);
    }
  }
  EXPECT_EQ(finals, 1);
}

// ------------------------------------------------------------ bandwidth

// The measured gain error of central differences is the analytic one,
// |sin(w)/w - 1| for a first derivative and |(sin(w)/w)^2 - 1| for the
// second (w = 2 pi f dt); Savitzky-Golay (11, 3) is near-perfect at 100
// samples per period and inadequate at 11 (its window spans a period).
TEST(IdentifyBandwidth, GainErrorsMatchTheAnalyticResponse) {
  const fit::SavitzkyGolayOptions sg;
  for (double f : {0.01, 0.05, 0.09, 0.2, 0.3}) {
    const double w = 2 * M_PI * f, sinc = std::sin(w) / w;
    EXPECT_NEAR(fit::DifferentiatorGainError(true, sg, f, 1), std::abs(sinc - 1), 1e-6) << f;
    EXPECT_NEAR(fit::DifferentiatorGainError(true, sg, f, 2), std::abs(sinc * sinc - 1), 1e-6) << f;
  }
  EXPECT_LT(fit::DifferentiatorGainError(false, sg, 0.01, 1), 1e-4);
  EXPECT_LT(fit::DifferentiatorGainError(false, sg, 0.01, 2), 1e-2);
  EXPECT_GT(fit::DifferentiatorGainError(false, sg, 1.0 / 11, 1), 0.1);
}

// The dominant frequency is found, and the adequacy follows the errors.
TEST(IdentifyBandwidth, CheckFindsTheDominantFrequency) {
  for (double samples_per_period : {100.0, 11.0, 5.0}) {
    fit::RecordInput in;
    in.input = model::Dimension::kLength;
    const double f = 2.0, fs = f * samples_per_period;
    for (int i = 0; i < static_cast<int>(40 * samples_per_period); ++i) {
      in.t.push_back(i / fs);
      in.x.push_back(0.01 * std::sin(2 * M_PI * f * i / fs));
      in.y.push_back(in.x.back() * 1000);
    }
    const fit::Record record = fit::BuildRecord(in, fit::RecordOptions{});
    const auto c = fit::CheckDifferentiators(record, false, {}, 1, {});
    EXPECT_NEAR(c.dominant_hz, f, 0.03 * f) << samples_per_period;
    EXPECT_EQ(c.savitzky_golay_adequate, samples_per_period > 50) << samples_per_period;
    EXPECT_EQ(c.central_adequate, samples_per_period > 10) << samples_per_period;
  }
}

}  // namespace
}  // namespace qcar
