// The quarter-car rig identification (fit/rig_identify.h) against records
// from an independent generator (tests/rig/rig_generator.h: its own
// equations, equilibrium, effect formulas and a Dormand-Prince integrator at
// 10 steps per output sample), with sensor noise on every channel.
//
// Protocol, fixed before any score was looked at: 16 s records at 500 Hz, a
// multisine post motion of 12 mm RMS (0.5-18 Hz), seed 100 + the case's
// index; the loop's defaults (Delta BIC 10, held-out improvement 2 %, a
// held-out misfit of at most 4 after a change, 20 % test tail). Pass:
//   - exactly the right (component, effect) is added (for friction and
//     hysteresis, which act on the suspension's relative velocity, the damper
//     or the spring reported as equivalent);
//   - on the test tail, every measured signal's final RMSE <= 1.3 x the noise
//     the generator put on it;
//   - the null record gets nothing; the top-mount record (outside the
//     library) gets nothing and a residual that is not white.
// Units, noise levels and the measured subset vary across the cases.
// Added later, each with its pass rule fixed before its first run: travel
// logged as susp_compression; --fit-masses on a vehicle file whose masses
// are off by +10 % (sprung) and -10 % (unsprung), to be recovered within 1 %
// and 5 % with nothing named; a post motion of 30 mm RMS that lifts the
// wheel off the post (the test asserts the generator counted lift-off).
// Tire damping (added with the road's slope in the simulator), its pass
// rule fixed before its first run: the truth 400 N*s/m (about 7 % of the
// wheel hop's critical damping) on the protocol's record, seed 110: exactly
// tire rate_dependence named, its coefficient within 15 % of the truth, and
// every signal's final RMSE within 1.3 x its noise. In the default suite,
// cheaper (two simulations): the vehicle with the truth's term simulated on
// that record reaches 1.3 x the noise on every signal, and without it the
// tire force misses by more than 2 x its noise. A Dahl loop in the spring
// (80 N, rho 400 1/m, seed 111), its pass rule the other cases' and fixed
// before its first run.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fit/rig_identify.h"
#include "fit/rig_record.h"
#include "model/error.h"
#include "model/strict_json.h"
#include "model/table.h"
#include "model/vehicle.h"
#include "tests/rig/rig_csv.h"
#include "tests/rig/rig_generator.h"

namespace qcar {
namespace {

using testing::RigTruth;

struct Case {
  std::string name;
  std::string effect;     // make_rig_record's names (experiments/rig)
  std::string component;  // expected, "" for none
  std::string type;
  std::vector<std::string> measures;  // SIGNAL=COL[:UNIT]
  testing::RigCsvUnits units;
  double noise_scale = 1;
  int seed = 100;
  double amplitude = 0.012;  // m RMS of the post motion (the protocol's; larger for lift-off)
  // The vehicle file's masses as factors of the truth's, and --fit-masses.
  double sprung_mass_factor = 1, unsprung_mass_factor = 1;
  bool fit_masses = false;
};

double NoiseOf(const std::string& signal, const testing::RigNoise& n) {
  if (signal == "a_s") return n.a_s;
  if (signal == "a_u") return n.a_u;
  if (signal == "x_s") return n.x_s;
  if (signal == "x_u") return n.x_u;
  if (signal == "susp_travel" || signal == "susp_compression") return n.susp_travel;
  return n.tire_force;
}

struct Outcome {
  fit::RigRecord record;
  fit::RigIdentifySummary summary;
  testing::RigNoise noise;
  int lift_off_samples = 0;  // the generator's count of samples with the wheel off the post
};

// The case's record, its truth and the vehicle file's resolved vehicle.
struct Generated {
  fit::RigRecord record;
  testing::RigNoise noise;
  int lift_off_samples = 0;
  model::Vehicle vehicle;
};

Generated Generate(const Case& c) {
  RigTruth truth;
  if (!testing::RigTruthFor(c.effect, &truth)) ADD_FAILURE() << "unknown case " << c.effect;
  testing::RigRun run;
  run.duration = 16;
  run.sample_rate = 500;
  run.seed = static_cast<unsigned>(c.seed);
  run.amplitude = c.amplitude;
  testing::RigNoise noise;
  for (double* v : {&noise.road, &noise.a_s, &noise.a_u, &noise.x_s, &noise.x_u, &noise.susp_travel, &noise.tire_force}) {
    *v *= c.noise_scale;
  }
  const testing::RigColumnsOut generated = testing::GenerateRig(truth, run, noise);
  const std::string csv = testing::RigCsv(generated, c.units);
  const model::Table table = model::ParseTable(csv, c.name + ".csv");
  fit::RigColumns columns;
  columns.t = "t";
  columns.road = fit::ParseColumnSpec("road", table);
  for (const std::string& m : c.measures) columns.measures.push_back(fit::ParseRigMeasure(m, table));
  Generated out;
  out.noise = noise;
  out.lift_off_samples = generated.lift_off_samples;
  out.record = fit::ReadRigRecord(table, columns);
  RigTruth given = truth;
  given.sprung_mass *= c.sprung_mass_factor;
  given.unsprung_mass *= c.unsprung_mass_factor;
  out.vehicle = model::ResolveVehicle(model::VehicleDefinitionFromJson(
      model::ParseJsonStrictly(testing::RigVehicleJson(given), "vehicle.json"), "vehicle.json", "."));
  return out;
}

Outcome Identify(const Case& c) {
  Generated g = Generate(c);
  Outcome out;
  out.noise = g.noise;
  out.lift_off_samples = g.lift_off_samples;
  out.record = std::move(g.record);
  fit::RigIdentifyOptions options;
  options.fit_masses = c.fit_masses;
  out.summary = fit::IdentifyRig(g.vehicle, out.record, {}, options);
  return out;
}

void ExpectFinalAtNoise(const Outcome& o) {
  ASSERT_FALSE(o.summary.tests.empty());
  const fit::RigTest& tail = o.summary.tests[0];
  ASSERT_EQ(tail.final_rmse.size(), o.record.signals.size());
  for (std::size_t j = 0; j < o.record.signals.size(); ++j) {
    const std::string name = fit::RigSignalName(o.record.signals[j].kind);
    EXPECT_LE(tail.final_rmse[j], 1.3 * NoiseOf(name, o.noise)) << name;
  }
}

void ExpectNamed(const Outcome& o, const Case& c) {
  std::string added;
  for (const auto& a : o.summary.added) added += std::string(" ") + fit::ToString(a.component) + " " + a.term.type;
  ASSERT_EQ(o.summary.added.size(), 1u) << "added:" << added;
  const fit::RigEffect& e = o.summary.added[0];
  EXPECT_EQ(e.term.type, c.type);
  const bool component = fit::ToString(e.component) == c.component ||
                         std::find(e.equivalent.begin(), e.equivalent.end(), c.component) != e.equivalent.end();
  EXPECT_TRUE(component) << "named " << fit::ToString(e.component);
}

const std::vector<std::string> kFour = {"a_s=a_s", "a_u=a_u", "susp_travel=susp_travel", "tire_force=tire_force"};

TEST(RigIdentify, NullRecordGetsNothing) {
  const Case c{"null", "none", "", "", kFour, {}, 1.0, 100};
  const Outcome o = Identify(c);
  for (const auto& a : o.summary.added) ADD_FAILURE() << "added " << fit::ToString(a.component) << " " << a.term.type;
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, DamperFrictionIsNamed) {
  const Case c{"damper_friction", "damper_friction", "damper", "coulomb_friction", kFour, {}, 1.0, 101};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, SpringFrictionIsNamedWithItsEquivalent) {
  // Only body acceleration and travel measured, travel in metres, a in g.
  testing::RigCsvUnits units;
  units.x = "m";
  units.x_si = 1;
  units.a = "g";
  units.a_si = 9.80665;
  const Case c{"spring_friction", "spring_friction", "spring", "coulomb_friction", {"a_s=a_s", "susp_travel=susp_travel"},
               units, 1.0, 102};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, SpringHysteresisIsNamedWithItsEquivalent) {
  // A Dahl loop in the spring acts on the strut's relative motion, as one in
  // the damper would, so either name passes if the other is listed as its
  // equivalent. Travel logged as compression in mm, accelerations in g.
  testing::RigCsvUnits units;
  units.a = "g";
  units.a_si = 9.80665;
  const Case c{"spring_hysteresis", "spring_hysteresis", "spring", "hysteresis",
               {"a_s=a_s", "a_u=a_u", "susp_compression=susp_compression", "tire_force=tire_force"}, units, 1.0, 111};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, DamperLagIsNamed) {
  const Case c{"damper_lag", "damper_lag", "damper", "lag", kFour, {}, 0.5, 103};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, DamperHysteresisIsNamed) {
  testing::RigCsvUnits units;
  units.force = "kN";
  units.force_si = 1000;
  // Displacements of body and wheel instead of travel, force in kN.
  const Case fixed{"damper_hysteresis", "damper_hysteresis", "damper", "hysteresis",
                   {"a_s=a_s", "x_s=x_s", "x_u=x_u", "tire_force=tire_force"}, units, 1.0, 104};
  const Outcome o = Identify(fixed);
  ExpectNamed(o, fixed);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, SpringBumpStopIsNamed) {
  const Case c{"spring_bump_stop", "spring_bump_stop", "spring", "bump_stop", kFour, {}, 2.0, 105};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, DamperLagIsNamedFromSuspensionCompression) {
  // Travel logged as compression (extension negative), with body acceleration only.
  const Case c{"damper_lag_compression", "damper_lag", "damper", "lag", {"a_s=a_s", "susp_compression=susp_compression"},
               {}, 1.0, 107};
  const Outcome o = Identify(c);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, FitMassesRecoversMassErrors) {
  // The vehicle file's sprung mass 10 % heavy and unsprung mass 10 % light,
  // nothing else missing: --fit-masses must bring both back (sprung within
  // 1 %, unsprung within 5 %) and name no effect for them.
  Case c{"mass_error", "none", "", "", kFour, {}, 1.0, 108};
  c.sprung_mass_factor = 1.1;
  c.unsprung_mass_factor = 0.9;
  c.fit_masses = true;
  const Outcome o = Identify(c);
  for (const auto& a : o.summary.added) ADD_FAILURE() << "added " << fit::ToString(a.component) << " " << a.term.type;
  const RigTruth truth;
  const fit::RigModel& m = o.summary.final;
  EXPECT_NEAR(m.vehicle.sprung_mass * m.mass_factor[0], truth.sprung_mass, 0.01 * truth.sprung_mass);
  EXPECT_NEAR(m.vehicle.unsprung_mass * m.mass_factor[1], truth.unsprung_mass, 0.05 * truth.unsprung_mass);
  ExpectFinalAtNoise(o);
}

TEST(RigIdentify, DamperFrictionIsNamedThroughLiftOff) {
  // A post motion large enough that the wheel leaves the post: the record
  // must hold lift-off, and the identification must still name the friction
  // and reach the noise on every signal, the tire force's zeros included.
  Case c{"damper_friction_lift_off", "damper_friction", "damper", "coulomb_friction", kFour, {}, 1.0, 109};
  c.amplitude = 0.03;
  const Outcome o = Identify(c);
  EXPECT_GT(o.lift_off_samples, 0);
  ExpectNamed(o, c);
  ExpectFinalAtNoise(o);
}

const Case kTireDamping{"tire_damping", "tire_damping", "tire", "rate_dependence", kFour, {}, 1.0, 110};

TEST(RigIdentify, TireDampingIsNamed) {
  const Outcome o = Identify(kTireDamping);
  ExpectNamed(o, kTireDamping);
  ASSERT_FALSE(o.summary.added.empty());
  ASSERT_EQ(o.summary.added[0].term.parameters.size(), 1u);
  RigTruth truth;
  testing::RigTruthFor("tire_damping", &truth);
  const double c = o.summary.added[0].term.parameters[0];
  RecordProperty("tire_damping_identified", std::to_string(c));
  std::printf("  tire damping identified: %.6f N*s/m (truth %.0f)\n", c, truth.tire_damping);
  EXPECT_NEAR(c, truth.tire_damping, 0.15 * truth.tire_damping);
  ExpectFinalAtNoise(o);
}

// The simulator's tire damping (the road's slope from the record's cubic
// reconstruction) against the generator's (the multisine's exact slope),
// without the loop: the truth's term explains the record, its absence does not.
TEST(RigIdentify, TireDampingTruthSimulatesAtTheNoise) {
  const Generated g = Generate(kTireDamping);
  RigTruth truth;
  testing::RigTruthFor("tire_damping", &truth);
  fit::RigModel with;
  with.vehicle = g.vehicle;
  model::EffectTerm term;
  term.type = "rate_dependence";
  term.parameter_names = {"coefficient"};
  term.parameters = {truth.tire_damping};
  term.parameter_units = {"N*s/m"};
  with.effects.push_back({fit::RigComponent::kTire, term, {}});
  fit::RigModel without;
  without.vehicle = g.vehicle;
  const auto rmse = [&](const fit::RigModel& m) {
    const fit::RigSimulation s = fit::SimulateRig(m, g.record, 0, 2, model::Extrapolation::kPolynomial);
    EXPECT_TRUE(s.ok) << s.message;
    std::vector<double> out;
    for (std::size_t j = 0; j < g.record.signals.size() && s.ok; ++j) {
      double sum = 0;
      const std::vector<double>& measured = g.record.signals[j].values;
      for (std::size_t k = 0; k < measured.size(); ++k) sum += std::pow(s.signals[j][k] - measured[k], 2);
      out.push_back(std::sqrt(sum / static_cast<double>(measured.size())));
    }
    return out;
  };
  const std::vector<double> damped = rmse(with), plain = rmse(without);
  ASSERT_EQ(damped.size(), g.record.signals.size());
  ASSERT_EQ(plain.size(), g.record.signals.size());
  for (std::size_t j = 0; j < g.record.signals.size(); ++j) {
    const std::string name = fit::RigSignalName(g.record.signals[j].kind);
    EXPECT_LE(damped[j], 1.3 * NoiseOf(name, g.noise)) << name;
    if (name == "tire_force") {
      EXPECT_GT(plain[j], 2 * NoiseOf(name, g.noise)) << name;
    }
  }
}

TEST(RigIdentify, TopMountIsFlaggedWithNothingNamed) {
  const Case c{"top_mount", "top_mount", "", "", kFour, {}, 1.0, 106};
  const Outcome o = Identify(c);
  for (const auto& a : o.summary.added) ADD_FAILURE() << "added " << fit::ToString(a.component) << " " << a.term.type;
  bool white = true;
  for (const auto& r : o.summary.residual_after) white = white && r.whiteness.white;
  EXPECT_FALSE(white);
}

}  // namespace
}  // namespace qcar
