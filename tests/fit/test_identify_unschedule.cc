// Backward elimination un-schedules (issue 12, item 3): a schedule (the
// polynomial's coefficients, or an effect's parameters, affine in a
// scheduling input) is a term the loop added, so once a later term explains
// what its slopes imitated, elimination drops the slopes by the rule that
// removes an effect, and keeps a schedule that is real. Records generated
// here from the truth's formula (no code shared with the loop).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "fit/elimination.h"
#include "fit/identify.h"
#include "fit/joint_fit.h"
#include "fit/record.h"
#include "fit/unschedule.h"
#include "model/effects/registry.h"
#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

// A damper on a dyno, 200 Hz for 20 s: v = 0.1 sin(2 pi t) + 0.05 sin(2 pi
// 2.7 t + 0.3) m/s; the voltage u steps through 0, 0.5, 1, 1.5, 2 V every
// 0.8 s; the rig holds the stroke's middle at a * u (m), so the displacement
// is d = a u + the integrated velocity. The force is
//   (c1 + c1_slope u) v + c3 v^3 + (f0 + f1 u) tanh(v / 0.02) + k d + N(0, 5 N).
struct Truth {
  double c1 = 1500, c1_slope = 0, c3 = 0;
  double f0 = 0, f1 = 0;  // N, N/V
  double k = 0, a = 0;    // N/m, m/V
};

fit::RecordInput Dyno(const Truth& truth, unsigned seed) {
  fit::RecordInput in;
  in.component = model::ComponentKind::kDamper;
  in.input = model::Dimension::kVelocity;
  in.schedule_input = "voltage";
  in.schedule_unit = std::string("V");
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 5);
  const double pi = std::acos(-1.0);
  for (int i = 0; i < 4000; ++i) {
    const double t = i / 200.0;
    const double v = 0.1 * std::sin(2 * pi * t) + 0.05 * std::sin(2 * pi * 2.7 * t + 0.3);
    // The stroke: the integral of v from t = 0, in closed form.
    const double stroke = 0.1 / (2 * pi) * (1 - std::cos(2 * pi * t)) +
                          0.05 / (2 * pi * 2.7) * (std::cos(0.3) - std::cos(2 * pi * 2.7 * t + 0.3));
    const double u = 0.5 * static_cast<int>(std::fmod(t / 0.8, 5.0));
    const double d = truth.a * u + stroke;
    in.t.push_back(t);
    in.x.push_back(v);
    in.schedule.push_back(u);
    in.displacement.push_back(d);
    in.y.push_back((truth.c1 + truth.c1_slope * u) * v + truth.c3 * v * v * v +
                   (truth.f0 + truth.f1 * u) * std::tanh(v / 0.02) + truth.k * d + noise(rng));
  }
  return in;
}

std::string Removed(const fit::IdentifySummary& s) {
  std::string text;
  for (const auto& r : s.removals) text += r.removed + " (after " + r.after + ") ";
  return text;
}

std::string Law(const fit::IdentifySummary& s) {
  std::string text = "degree " + std::to_string(s.final_structure.degree) +
                     (s.final_structure.scheduled ? " (scheduled)" : "");
  for (const auto& e : s.final_structure.effects) text += " + " + e.type() + (e.scheduled ? "@voltage" : "");
  return text;
}

bool Inside(const std::array<double, 2>& interval, double truth) {
  return testing_identify::InsideSingleSeedInterval(interval, truth);
}

// A record whose voltage moves the stroke's middle (a = 5 cm/V) on a damper
// with a stiffness (k = 2000 N/m) and a friction that the voltage sets
// (10 + 80 u N): the polynomial's constant term affine in the voltage
// imitates the stiffness's share k a u, its odd terms part of the
// friction's slope.
Truth OffsetStrokeDamper(double c1_slope) {
  Truth truth;
  truth.c1_slope = c1_slope;
  truth.f0 = 10;
  truth.f1 = 80;
  truth.k = 2000;
  truth.a = 0.05;
  return truth;
}

fit::IdentifySummary IdentifyOffsetStroke(const fit::Record& record, int threads = 0, int screen_samples = 0) {
  fit::IdentifyOptions options;
  options.allowed = {"coulomb_friction", "position_dependence"};
  options.baseline.max_degree = 5;
  options.threads = threads;
  options.screen_samples = screen_samples;
  return fit::Identify(record, options);
}

// Whether the loop's first step added `type`.
bool AddedFirst(const fit::IdentifySummary& s, const std::string& type) {
  if (s.steps.empty()) return false;
  for (const auto& trial : s.steps[0]) {
    if (trial.type == type && trial.added) return true;
  }
  return false;
}

// The slopes of the scheduled polynomial, taken first because they imitate
// two effects at once, are redundant once both effects are in: elimination
// drops them, recorded as a removal, and the law is the truth's (a plain
// line, the stiffness, the scheduled friction).
TEST(IdentifyUnschedule, APolynomialScheduleLaterEffectsExplainIsDropped) {
  const fit::Record record = fit::BuildRecord(Dyno(OffsetStrokeDamper(0), 1), {});
  const fit::IdentifySummary s = IdentifyOffsetStroke(record, 1);
  // The premise: the loop took the scheduled polynomial before the effects.
  ASSERT_TRUE(AddedFirst(s, "polynomial@voltage")) << "the scheduled polynomial was not the first addition; law "
                                                   << Law(s);
  // Elimination took its slopes out, by the rule (not worse by 1 % without).
  ASSERT_EQ(s.removals.size(), 1u) << Removed(s);
  EXPECT_EQ(s.removals[0].removed, "polynomial@voltage");
  EXPECT_EQ(s.removals[0].after, "coulomb_friction@voltage");
  EXPECT_LT(s.removals[0].select_rmse_without, s.removals[0].select_rmse_with / 0.99);
  EXPECT_FALSE(s.final_structure.scheduled) << Law(s);
  EXPECT_TRUE(s.polynomial_schedule.input.empty());
  EXPECT_EQ(s.polynomial_scheduled_at_step, 0);
  // Not proposed again after its removal.
  for (std::size_t step = 1; step < s.steps.size(); ++step) {
    for (const auto& trial : s.steps[step]) {
      EXPECT_FALSE(trial.type == "polynomial@voltage" && trial.added) << "step " << step + 1;
    }
  }
  // The law is the truth's, its parameters inside their intervals.
  EXPECT_EQ(s.final_structure.degree, 1) << Law(s);
  ASSERT_EQ(s.effects_added.size(), 2u) << Law(s);
  const auto find = [&](const std::string& type) -> const fit::AddedEffect& {
    for (const auto& e : s.effects_added) {
      if (e.type == type) return e;
    }
    ADD_FAILURE() << type << " not added: " << Law(s);
    return s.effects_added[0];
  };
  const fit::AddedEffect& stiffness = find("position_dependence");
  EXPECT_TRUE(stiffness.schedule.input.empty());
  EXPECT_TRUE(Inside(stiffness.intervals[0], 2000)) << stiffness.values[0];
  const fit::AddedEffect& friction = find("coulomb_friction");
  ASSERT_EQ(friction.schedule.input, "voltage");
  EXPECT_TRUE(Inside(friction.schedule.slope_intervals[0], 80)) << friction.schedule.slopes[0];
  EXPECT_EQ(s.final.parameters, 2 + 1 + 4);
  EXPECT_LT(s.final.test.rmse, 6.0);  // noise 5 N

  // Bit-identical at two threads: the reductions are fitted in parallel and
  // compared in order.
  const fit::IdentifySummary two = IdentifyOffsetStroke(record, 2);
  ASSERT_EQ(two.removals.size(), s.removals.size());
  EXPECT_EQ(two.removals[0].removed, s.removals[0].removed);
  EXPECT_EQ(two.removals[0].select_rmse_with, s.removals[0].select_rmse_with);
  EXPECT_EQ(two.removals[0].select_rmse_without, s.removals[0].select_rmse_without);
  EXPECT_EQ(two.final_parameters, s.final_parameters);
}

// The same loop on screening windows of 1200 of the 3200 model rows
// (IdentifyOptions::screen_samples): the candidates and the reductions are
// judged on the windows first, in full only where they pass there. The same
// schedule is taken first and dropped by the same rule, and the law is the
// truth's.
TEST(IdentifyUnschedule, OnScreeningWindowsThePolynomialScheduleIsStillDropped) {
  const fit::Record record = fit::BuildRecord(Dyno(OffsetStrokeDamper(0), 1), {});
  const fit::IdentifySummary s = IdentifyOffsetStroke(record, 0, 1200);
  EXPECT_EQ(s.screen_rows, 1200);  // 300 of each block of 800
  EXPECT_TRUE(AddedFirst(s, "polynomial@voltage")) << "the scheduled polynomial was not the first addition; law "
                                                   << Law(s);
  ASSERT_EQ(s.removals.size(), 1u) << Removed(s);
  EXPECT_EQ(s.removals[0].removed, "polynomial@voltage");
  EXPECT_FALSE(s.final_structure.scheduled) << Law(s);
  EXPECT_EQ(s.final_structure.degree, 1) << Law(s);
  std::set<std::string> effects;
  for (const auto& e : s.final_structure.effects) effects.insert(e.type() + (e.scheduled ? "@voltage" : ""));
  EXPECT_EQ(effects, (std::set<std::string>{"position_dependence", "coulomb_friction@voltage"})) << Law(s);
  EXPECT_LT(s.final.test.rmse, 6.0);  // noise 5 N
  for (const auto& step : s.steps) {
    for (const auto& trial : step) {
      if (!trial.screened_out) continue;
      EXPECT_FALSE(trial.added || trial.qualifies) << trial.type;
      EXPECT_TRUE(std::isfinite(trial.delta_bic)) << trial.type;
    }
  }
  // The parts' processor times: disjoint intervals of the same clock, so
  // they add up to at most the whole.
  const auto& p = s.processor;
  for (double part : {p.baseline, p.candidates, p.reselection, p.elimination}) EXPECT_GE(part, 0);
  EXPECT_GT(p.candidates, 0);
  EXPECT_LE(p.baseline + p.candidates + p.reselection + p.elimination, p.total);
}

// The same record with a damping that does depend on the voltage, 1500 +
// 600 u N s/m: the schedule is real, elimination keeps it.
TEST(IdentifyUnschedule, ARealPolynomialScheduleIsKept) {
  const fit::IdentifySummary s = IdentifyOffsetStroke(fit::BuildRecord(Dyno(OffsetStrokeDamper(600), 1), {}));
  for (const auto& r : s.removals) EXPECT_NE(r.removed, "polynomial@voltage");
  ASSERT_TRUE(s.final_structure.scheduled) << Law(s) << "; removed " << Removed(s);
  ASSERT_EQ(s.polynomial_schedule.input, "voltage");
  ASSERT_GE(s.polynomial_schedule.slopes.size(), 2u);
  EXPECT_TRUE(Inside(s.polynomial_schedule.slope_intervals[1], 600)) << s.polynomial_schedule.slopes[1];
  EXPECT_GE(s.polynomial_scheduled_at_step, 1);
}

// ------------------------------------------------ BackwardEliminate, directly

// A law built by hand on a record: a straight line, then a friction
// (initialized, refitted), scheduled over the record's voltage, then
// optionally the voltage lagged; each step refitted on the model rows.
struct HandLaw {
  fit::ModelStructure structure;
  std::vector<double> parameters;
};

// A straight line, then each of `effects` in turn (initialized, the whole
// law refitted on the model rows).
HandLaw LineThen(const fit::Record& record, const std::vector<const char*>& effects) {
  const std::vector<int> rows = record.ModelRows();
  const fit::JointFitOptions joint;
  HandLaw law;
  law.structure.degree = 1;
  law.structure.scaling = {0, record.traits.XScale()};
  law.parameters = fit::FitJointly(law.structure, record, rows, {0, 0}, joint).parameters;
  for (const char* type : effects) {
    const auto start = fit::InitializeEffect(*model::effects::FindEffectType(type), law.structure, law.parameters,
                                             record, rows, joint);
    law.structure.effects.push_back(start.instance);
    law.parameters = fit::FitJointly(law.structure, record, rows, start.parameters, joint).parameters;
  }
  return law;
}

HandLaw ScheduledFriction(const fit::Record& record, bool lagged) {
  const std::vector<int> rows = record.ModelRows();
  const fit::JointFitOptions joint;
  HandLaw law = LineThen(record, {"coulomb_friction"});
  fit::ModelStructure scheduled;
  std::vector<double> p = fit::ScheduleEffect(law.structure, law.parameters, 0, record.schedule_min,
                                              record.schedule_max, "voltage", "V", &scheduled);
  if (lagged) {
    const auto box = model::effects::Lag::Parameters(record.traits).at(0);
    fit::ModelStructure with_lag;
    p = fit::LagSchedule(scheduled, p, 4 * box.lower, box.lower, box.upper, &with_lag);
    scheduled = with_lag;
  }
  law.structure = scheduled;
  law.parameters = fit::FitJointly(scheduled, record, rows, p, joint).parameters;
  return law;
}

Truth Friction(double f1) {
  Truth truth;
  truth.f0 = 60;
  truth.f1 = f1;
  return truth;
}

// A friction that does not depend on the voltage, fitted scheduled: its
// slopes go, the friction stays (constant), near its 60 N.
TEST(IdentifyUnschedule, BackwardEliminationUnschedulesARedundantEffectSchedule) {
  const fit::Record record = fit::BuildRecord(Dyno(Friction(0), 2), {});
  const HandLaw law = ScheduledFriction(record, false);
  const fit::Elimination e = fit::BackwardEliminate(law.structure, law.parameters, record, fit::IdentifyOptions{});
  ASSERT_EQ(e.removals.size(), 1u);
  EXPECT_EQ(e.removals[0].removed, "coulomb_friction@voltage");
  ASSERT_EQ(e.structure.effects.size(), 1u);
  EXPECT_FALSE(e.structure.effects[0].scheduled);
  ASSERT_EQ(e.parameters.size(), 2u + 2u);
  EXPECT_EQ(e.structure.effects[0].parameters[0].name, "force");
  EXPECT_NEAR(e.parameters[2], 60, 3);
}

// With the friction set by the voltage (60 + 80 u N) its schedule stays.
TEST(IdentifyUnschedule, BackwardEliminationKeepsARealEffectSchedule) {
  const fit::Record record = fit::BuildRecord(Dyno(Friction(80), 3), {});
  const HandLaw law = ScheduledFriction(record, false);
  const fit::Elimination e = fit::BackwardEliminate(law.structure, law.parameters, record, fit::IdentifyOptions{});
  EXPECT_TRUE(e.removals.empty()) << e.removals[0].removed;
  ASSERT_EQ(e.structure.effects.size(), 1u);
  EXPECT_TRUE(e.structure.effects[0].scheduled);
}

// A lag on a record without one: the lag goes first (the last scheduled
// term is un-scheduled only once the lag is out), then, for a friction that
// does not depend on the voltage, its schedule; a real schedule stays.
TEST(IdentifyUnschedule, BackwardEliminationRemovesARedundantLagBeforeTheLastSchedule) {
  const fit::Record constant = fit::BuildRecord(Dyno(Friction(0), 4), {});
  HandLaw law = ScheduledFriction(constant, true);
  fit::Elimination e = fit::BackwardEliminate(law.structure, law.parameters, constant, fit::IdentifyOptions{});
  ASSERT_EQ(e.removals.size(), 2u);
  EXPECT_EQ(e.removals[0].removed, "voltage_lag");
  EXPECT_EQ(e.removals[1].removed, "coulomb_friction@voltage");
  EXPECT_FALSE(e.structure.schedule_lag);
  EXPECT_FALSE(e.structure.effects[0].scheduled);
  EXPECT_EQ(e.parameters.size(), 2u + 2u);

  const fit::Record real = fit::BuildRecord(Dyno(Friction(80), 5), {});
  law = ScheduledFriction(real, true);
  e = fit::BackwardEliminate(law.structure, law.parameters, real, fit::IdentifyOptions{});
  ASSERT_EQ(e.removals.size(), 1u);
  EXPECT_EQ(e.removals[0].removed, "voltage_lag");
  EXPECT_TRUE(e.structure.effects[0].scheduled);
  EXPECT_EQ(e.parameters.size(), 2u + 4u);
}

// ------------------------------------------ what the step added, and only it

// A law built by hand: a straight line, `first` then `second` (LineThen),
// then the polynomial scheduled (schedule_effect < 0) or the effect at
// schedule_effect scheduled, refitted.
HandLaw TwoEffectsThenSchedule(const fit::Record& record, const char* first, const char* second, int schedule_effect) {
  const std::vector<int> rows = record.ModelRows();
  const fit::JointFitOptions joint;
  HandLaw law = LineThen(record, {first, second});
  fit::ModelStructure scheduled;
  const std::vector<double> p =
      schedule_effect < 0
          ? fit::SchedulePolynomial(law.structure, law.parameters, record.schedule_min, record.schedule_max,
                                    &scheduled)
          : fit::ScheduleEffect(law.structure, law.parameters, schedule_effect, record.schedule_min,
                                record.schedule_max, "voltage", "V", &scheduled);
  law.structure = scheduled;
  law.parameters = fit::FitJointly(scheduled, record, rows, p, joint).parameters;
  return law;
}

std::string Removals(const fit::Elimination& e) {
  std::string text;
  for (const auto& r : e.removals) text += r.removed + " ";
  return text;
}

// The step's move schedules the polynomial (the damping is 1500 + 600 u N
// s/m, there is no stiffness and no friction): the friction and the
// stiffness added before it are redundant now, and the last of them too
// must be tried and removed (elimination used to skip the last effect
// whatever the move was). The schedule the step added stays.
TEST(IdentifyElimination, AfterAPolynomialScheduleEveryEffectIsTried) {
  Truth truth;
  truth.c1_slope = 600;
  const fit::Record record = fit::BuildRecord(Dyno(truth, 6), {});
  const HandLaw law = TwoEffectsThenSchedule(record, "coulomb_friction", "position_dependence", -1);
  fit::AddedTerm added;
  added.polynomial_schedule = true;
  const fit::Elimination e = fit::BackwardEliminateAfter(law.structure, law.parameters, record, {}, added);
  EXPECT_TRUE(e.structure.scheduled);
  EXPECT_TRUE(e.structure.effects.empty()) << Removals(e);
  ASSERT_EQ(e.removals.size(), 2u) << Removals(e);
  EXPECT_EQ(e.structure.ParameterCount(), 4);
  // The premise: with the last effect kept (BackwardEliminate, the rule for
  // a step that added it) the stiffness stays, so the test tells the two apart.
  const fit::Elimination last_kept = fit::BackwardEliminate(law.structure, law.parameters, record, {});
  ASSERT_EQ(last_kept.structure.effects.size(), 1u) << Removals(last_kept);
  EXPECT_EQ(last_kept.structure.effects[0].type(), "position_dependence");
}

// The step's move schedules the friction, the first effect (60 + 80 u N,
// no stiffness): the stiffness after it is redundant and goes; the friction,
// which the step touched, and its schedule stay.
TEST(IdentifyElimination, AfterAnEarlierEffectIsScheduledTheLastIsTried) {
  const fit::Record record = fit::BuildRecord(Dyno(Friction(80), 7), {});
  const HandLaw law = TwoEffectsThenSchedule(record, "coulomb_friction", "position_dependence", 0);
  fit::AddedTerm added;
  added.effect = 0;
  added.effect_schedule = true;
  const fit::Elimination e = fit::BackwardEliminateAfter(law.structure, law.parameters, record, {}, added);
  ASSERT_EQ(e.removals.size(), 1u) << Removals(e);
  EXPECT_EQ(e.removals[0].removed, "position_dependence");
  ASSERT_EQ(e.structure.effects.size(), 1u);
  EXPECT_EQ(e.structure.effects[0].type(), "coulomb_friction");
  EXPECT_TRUE(e.structure.effects[0].scheduled);
}

// The inverse moves start the constant law at the affine law's value at the
// given input (oracle: the interpolation by hand), and taking the lag out
// gives back the law it was added to.
TEST(UnscheduleMoves, StartAtTheValuesAtTheGivenInput) {
  fit::ModelStructure plain;
  plain.degree = 1;
  plain.scaling = {0, 1};
  model::effects::RecordTraits traits;
  traits.has_time = true;
  plain.effects.push_back(fit::MakeEffectInstance(*model::effects::FindEffectType("coulomb_friction"), traits));
  fit::ModelStructure friction_scheduled, m;
  fit::ScheduleEffect(plain, {1, 2, 20, 0.01}, 0, 1, 3, "voltage", "V", &friction_scheduled);
  fit::SchedulePolynomial(friction_scheduled, {1, 2, 20, 0.01, 20, 0.01}, 1, 3, &m);
  // The polynomial's ends (1, 2) at 1 V and (5, -4) at 3 V; the friction's
  // (20 N, 0.01 m/s) at 1 V and (60 N, 0.03 m/s) at 3 V.
  const std::vector<double> p = {1, 2, 5, -4, 20, 0.01, 60, 0.03};
  ASSERT_EQ(m.ParameterCount(), 8);
  fit::ModelStructure out;
  const std::vector<double> poly = fit::UnschedulePolynomial(m, p, 2.5, &out);  // w = 0.75
  EXPECT_FALSE(out.scheduled);
  ASSERT_EQ(poly.size(), 6u);
  EXPECT_DOUBLE_EQ(poly[0], 1 + 0.75 * 4);
  EXPECT_DOUBLE_EQ(poly[1], 2 - 0.75 * 6);
  EXPECT_EQ(std::vector<double>(poly.begin() + 2, poly.end()), std::vector<double>(p.begin() + 4, p.end()));
  const std::vector<double> friction = fit::UnscheduleEffect(m, p, 0, 1.5, &out);  // w = 0.25
  EXPECT_TRUE(out.scheduled);
  EXPECT_FALSE(out.effects[0].scheduled);
  ASSERT_EQ(out.effects[0].parameters.size(), 2u);
  EXPECT_EQ(out.effects[0].parameters[0].name, "force");
  EXPECT_EQ(out.effects[0].parameters[1].name, "smoothing_velocity");
  ASSERT_EQ(friction.size(), 6u);
  EXPECT_DOUBLE_EQ(friction[4], 20 + 0.25 * 40);
  EXPECT_DOUBLE_EQ(friction[5], 0.01 + 0.25 * 0.02);
  EXPECT_THROW(fit::UnscheduleEffect(out, friction, 0, 1.5, &out), std::invalid_argument);

  fit::ModelStructure lagged, back;
  const std::vector<double> with_lag = fit::LagSchedule(m, p, 0.02, 0.01, 1, &lagged);
  EXPECT_EQ(fit::UnlagSchedule(lagged, with_lag, &back), p);
  EXPECT_FALSE(back.schedule_lag);
  EXPECT_EQ(back.ParameterCount(), m.ParameterCount());
}

}  // namespace
}  // namespace qcar
