// Versions 4, 5 and 7 of the component model file: effects (or coefficients) affine
// in a scheduling input, the input lagged in version 7 (written by `qcar identify --aux voltage=COL`).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;
using testing::CatchInputError;
using testing::ExpectErrorAt;
using testing::ExpectPatchesRejected;
using testing::JsonPatchCase;
using testing::ScratchDir;

ComponentModel ScheduledModel() {
  ComponentModel m;
  m.component = ComponentKind::kDamper;
  m.input = {"velocity", "m/s", "extension (rebound) positive"};
  m.output = {"force", "N", "force resisting the input positive"};
  m.degree = 1;
  m.coefficients = {0.25, 1500};
  m.coefficients_si = {0.25, 1500};
  m.scaling = {0, 0.5};
  m.scaled_coefficients = {0.25, 750};
  m.domain = {-0.5, 0.5};
  m.domain_si = {-0.5, 0.5};
  m.stats.n = 4000;
  m.stats.dof = 3994;
  m.selection = "identify";
  m.provenance.version = "0.1.0";
  EffectTerm coulomb;
  coulomb.type = "coulomb_friction";
  coulomb.parameter_names = {"force", "smoothing_velocity"};
  coulomb.parameters = {39.712345678901234, 0.020000000000000004};
  coulomb.parameter_units = {"N", "m/s"};
  coulomb.intervals = {{39.1, 40.3}, {std::nan(""), std::nan("")}};
  coulomb.slopes = {80.123456789012345, -1.25e-4};
  coulomb.slope_units = {"N/V", "(m/s)/V"};
  coulomb.slope_intervals = {{79.8, 80.4}, {-2e-4, -0.5e-4}};
  EffectTerm lag;  // a plain effect beside the scheduled one
  lag.type = "lag";
  lag.parameter_names = {"time_constant"};
  lag.parameters = {0.004};
  lag.parameter_units = {"s"};
  m.effects = {coulomb, lag};
  m.schedule = ScheduleInput{"voltage", "Y", "V", "as measured", {0.0, 2.25}};
  return m;
}

TEST(ComponentModelSchedule, ScheduledEffectsMakeVersion4AndRoundTripBitExactly) {
  const ScratchDir dir;
  const ComponentModel written = ScheduledModel();
  WriteComponentModel(dir.File("mr.json"), written);
  const json document = json::parse(ReadFile(dir.File("mr.json")));
  EXPECT_EQ(document["version"], 4);
  EXPECT_EQ(document["schedule"]["role"], "voltage");
  EXPECT_EQ(document["schedule"]["unit"], "V");
  EXPECT_EQ(document["effects"][0]["schedule"]["slope_units"]["force"], "N/V");
  EXPECT_TRUE(document["effects"][1]["schedule"].is_null());
  EXPECT_FALSE(document.contains("uncertainty"));

  const ComponentModel back = ReadComponentModel(dir.File("mr.json"));
  ASSERT_TRUE(back.schedule.has_value());
  EXPECT_EQ(back.schedule->role, "voltage");
  EXPECT_EQ(back.schedule->name, "Y");
  EXPECT_EQ(back.schedule->convention, "as measured");
  EXPECT_EQ(back.schedule->domain[0], 0.0);
  EXPECT_EQ(back.schedule->domain[1], 2.25);
  ASSERT_EQ(back.effects.size(), 2u);
  EXPECT_EQ(back.effects[0].parameters, written.effects[0].parameters);
  EXPECT_EQ(back.effects[0].slopes, written.effects[0].slopes);
  EXPECT_EQ(back.effects[0].slope_units, written.effects[0].slope_units);
  EXPECT_EQ(back.effects[0].slope_intervals[1][0], -2e-4);
  EXPECT_TRUE(std::isnan(back.effects[0].intervals[1][0]));
  EXPECT_FALSE(back.effects[1].scheduled());
  EXPECT_EQ(back.effects[1].parameters[0], 0.004);
  // And the text is a fixed point: written again, byte for byte the same.
  EXPECT_EQ(ComponentModelText(back, "again"), ComponentModelText(written, "first"));
}

TEST(ComponentModelSchedule, OtherVersionsCannotCarryASchedule) {
  json v2 = ToJson(ScheduledModel());
  v2["version"] = 2;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v2, "mr.json"); }), "mr.json", 0, "schedule",
                "unknown field");
  json v2_effect = ToJson(ScheduledModel());
  v2_effect["version"] = 2;
  v2_effect.erase("schedule");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v2_effect, "mr.json"); }), "mr.json", 0,
                "effects[0].schedule", "unknown field");
  json v5 = ToJson(ScheduledModel());
  v5["version"] = 5;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v5, "mr.json"); }), "mr.json", 0,
                "coefficient_schedule", "missing required field");
  // Version 6 (a joint law) has no schedule; version 7 needs the schedule's
  // lag and coefficient_schedule; version 8 is not known.
  json v6 = ToJson(ScheduledModel());
  v6["version"] = 6;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v6, "mr.json"); }), "mr.json", 0, "schedule",
                "unknown field");
  json v7 = ToJson(ScheduledModel());
  v7["version"] = 7;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v7, "mr.json"); }), "mr.json", 0,
                "coefficient_schedule", "missing required field");
  v7["coefficient_schedule"] = nullptr;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v7, "mr.json"); }), "mr.json", 0, "schedule.lag",
                "missing required field");
  json v8 = ToJson(ScheduledModel());
  v8["version"] = 8;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v8, "mr.json"); }), "mr.json", 0, "version",
                "unsupported schema version 8 (this qcar reads versions 1 to 7)");
  // Scheduled coefficients are version 5 only.
  json v4 = ToJson(ScheduledModel());
  v4["coefficient_schedule"] = {{"slopes", {0.0, 1.0}}, {"slopes_si", {0.0, 1.0}}, {"scaled_slopes", {0.0, 0.5}},
                                {"slope_intervals_si", {{nullptr, nullptr}, {nullptr, nullptr}}}};
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v4, "mr.json"); }), "mr.json", 0,
                "coefficient_schedule", "unknown field");
  // A scheduled effect cannot be written without the model's schedule.
  ComponentModel orphan = ScheduledModel();
  orphan.schedule.reset();
  ExpectErrorAt(CatchInputError([&] { ComponentModelText(orphan, "out.json"); }), "out.json", 0,
                "effects[0].schedule", "needs the model's schedule");
}

TEST(ComponentModelSchedule, ReaderRejectsBadSchedulesNamingTheField) {
  const json good = ToJson(ScheduledModel());
  const std::vector<JsonPatchCase> cases = {
      {"/schedule/role", json("pressure"), "schedule.role", "unknown scheduling role 'pressure'"},
      {"/schedule/unit", json("mV"), "schedule.unit", "written in SI, 'V', found 'mV'"},
      {"/schedule/domain", json::array({2.0, 1.0}), "schedule.domain", "greater than max"},
      {"/schedule/domain", json::array({0.0}), "schedule.domain", "[min, max]"},
      {"/schedule/extra", json(1), "schedule.extra", "unknown field"},
      {"/effects/0/schedule/slopes/force", json("80"), "effects[0].schedule.slopes.force",
       "expected a finite number"},
      {"/effects/0/schedule/slopes/extra", json(1.0), "effects[0].schedule.slopes.extra", "unknown field"},
      {"/effects/0/schedule/slope_units/force", json(1), "effects[0].schedule.slope_units.force",
       "expected a string"},
      {"/effects/0/schedule/slope_intervals/force", json::array({1.0}), "effects[0].schedule.slope_intervals.force",
       "[low, high]"},
      {"/effects/0/schedule/offsets", json::object(), "effects[0].schedule.offsets", "unknown field"},
  };
  ExpectPatchesRejected(good, cases, "mr.json", [](const json& document, const std::string& file) {
    ComponentModelFromJson(document, file);
  });
  json missing = good;
  missing["effects"][0]["schedule"]["slopes"].erase("smoothing_velocity");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(missing, "mr.json"); }), "mr.json", 0,
                "effects[0].schedule.slopes.smoothing_velocity", "missing required field");
  json no_effect_field = good;
  no_effect_field["effects"][1].erase("schedule");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(no_effect_field, "mr.json"); }), "mr.json", 0,
                "effects[1].schedule", "missing required field");
  json unused = good;
  unused["effects"][0]["schedule"] = nullptr;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(unused, "mr.json"); }), "mr.json", 0, "schedule",
                "no effect is scheduled");
}

// ------------------------------------------------------------ version 5

// ScheduledModel with its coefficients affine in the voltage too: c1(u) =
// 1500 + 250.5 u N s/m, c0(u) = 0.25 - 0.125 u N (scaled by 0.5: 750 + 125.25 u).
ComponentModel ScheduledPolynomialModel() {
  ComponentModel m = ScheduledModel();
  CoefficientSchedule schedule;
  schedule.slopes = {-0.125, 250.5};
  schedule.slopes_si = {-0.125, 250.5};
  schedule.scaled_slopes = {-0.125, 125.25};
  schedule.slope_intervals_si = {{-0.25, 1.0e-3}, {std::nan(""), std::nan("")}};
  m.coefficient_schedule = schedule;
  m.effects[0].slopes.clear();  // version 5 needs no scheduled effect
  m.effects[0].slope_units.clear();
  m.effects[0].slope_intervals.clear();
  return m;
}

TEST(ComponentModelSchedule, ScheduledCoefficientsMakeVersion5AndRoundTripBitExactly) {
  const ScratchDir dir;
  const ComponentModel written = ScheduledPolynomialModel();
  WriteComponentModel(dir.File("mr5.json"), written);
  const json document = json::parse(ReadFile(dir.File("mr5.json")));
  EXPECT_EQ(document["version"], 5);
  EXPECT_EQ(document["coefficient_schedule"]["slopes_si"][1], 250.5);
  EXPECT_TRUE(document["coefficient_schedule"]["slope_intervals_si"][1][0].is_null());
  EXPECT_TRUE(document["units"]["coefficient_schedule"].is_string());
  EXPECT_NE(document["units"]["coefficient_schedule"].get<std::string>().find("per V"), std::string::npos);

  const ComponentModel back = ReadComponentModel(dir.File("mr5.json"));
  ASSERT_TRUE(back.coefficient_schedule.has_value());
  EXPECT_EQ(back.coefficient_schedule->slopes, written.coefficient_schedule->slopes);
  EXPECT_EQ(back.coefficient_schedule->slopes_si, written.coefficient_schedule->slopes_si);
  EXPECT_EQ(back.coefficient_schedule->scaled_slopes, written.coefficient_schedule->scaled_slopes);
  EXPECT_EQ(back.coefficient_schedule->slope_intervals_si[0][1], 1.0e-3);
  EXPECT_TRUE(std::isnan(back.coefficient_schedule->slope_intervals_si[1][0]));
  EXPECT_EQ(back.coefficients, written.coefficients);
  EXPECT_FALSE(back.effects[0].scheduled());
  EXPECT_EQ(back.schedule->role, "voltage");
  EXPECT_EQ(ComponentModelText(back, "again"), ComponentModelText(written, "first"));

  // A version-4 model still reads as it did, without scheduled coefficients.
  WriteComponentModel(dir.File("mr4.json"), ScheduledModel());
  const ComponentModel v4 = ReadComponentModel(dir.File("mr4.json"));
  EXPECT_FALSE(v4.coefficient_schedule.has_value());
  EXPECT_TRUE(v4.effects[0].scheduled());
}

TEST(ComponentModelSchedule, ScheduledCoefficientsAreCheckedAndNotEvaluatedWithoutTheInput) {
  const json good = ToJson(ScheduledPolynomialModel());
  const std::vector<JsonPatchCase> cases = {
      {"/coefficient_schedule/slopes", json::array({1.0}), "coefficient_schedule.slopes", "degree + 1"},
      {"/coefficient_schedule/slopes_si/1", json("x"), "coefficient_schedule.slopes_si[1]", "expected a finite number"},
      {"/coefficient_schedule/scaled_slopes", json(nullptr), "coefficient_schedule.scaled_slopes", "expected an array"},
      {"/coefficient_schedule/slope_intervals_si/0", json::array({1.0}), "coefficient_schedule.slope_intervals_si[0]",
       "[low, high]"},
      {"/coefficient_schedule/offsets", json::array(), "coefficient_schedule.offsets", "unknown field"},
      {"/coefficient_schedule", json(nullptr), "coefficient_schedule", "expected an object"},
  };
  ExpectPatchesRejected(good, cases, "mr5.json", [](const json& document, const std::string& file) {
    ComponentModelFromJson(document, file);
  });
  json no_schedule = good;
  no_schedule.erase("schedule");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(no_schedule, "mr5.json"); }), "mr5.json", 0, "schedule",
                "missing required field");
  ComponentModel orphan = ScheduledPolynomialModel();
  orphan.schedule.reset();
  ExpectErrorAt(CatchInputError([&] { ComponentModelText(orphan, "out.json"); }), "out.json", 0,
                "coefficient_schedule", "need the model's schedule");
  // eval has no scheduling input: the intercepts are not passed off as the law.
  ExpectErrorAt(CatchInputError([&] { EvaluateModel(ScheduledPolynomialModel(), 0.1); }), "", 0,
                "coefficient_schedule", "depend on the voltage");
}

// ------------------------------------------------------------ version 7

// ScheduledModel with its voltage lagged by tau = 7.957083123456789 ms
// (16 significant digits, so a round trip that lost one would show): the
// scheduled terms see u, tau du/dt = s - u. An older qcar refuses the
// version, so the lagged law is never run unlagged.
ComponentModel LaggedModel() {
  ComponentModel m = ScheduledModel();
  m.schedule->lag = ScheduleLag{0.007957083123456789, {0.0077480000000000001, 0.008167}};
  return m;
}

TEST(ComponentModelScheduleLag, ALaggedScheduleMakesVersion7AndRoundTripsBitExactly) {
  const ScratchDir dir;
  const ComponentModel written = LaggedModel();
  WriteComponentModel(dir.File("mr.json"), written);
  const json document = json::parse(ReadFile(dir.File("mr.json")));
  EXPECT_EQ(document["version"], 7);
  ASSERT_TRUE(document["schedule"]["lag"].is_object());
  EXPECT_EQ(document["schedule"]["lag"]["unit"], "s");
  EXPECT_EQ(document["schedule"]["lag"]["model"], "tau du/dt = s - u, u(0) = s(0)");
  EXPECT_EQ(document["schedule"]["lag"]["time_constant"].get<double>(), 0.007957083123456789);
  EXPECT_TRUE(document["coefficient_schedule"].is_null());
  EXPECT_NE(document["units"]["schedule"].get<std::string>().find("lag"), std::string::npos);

  const ComponentModel back = ReadComponentModel(dir.File("mr.json"));
  ASSERT_TRUE(back.schedule && back.schedule->lag);
  EXPECT_EQ(back.schedule->lag->time_constant, 0.007957083123456789);
  EXPECT_EQ(back.schedule->lag->ci95[0], 0.0077480000000000001);
  EXPECT_EQ(back.schedule->lag->ci95[1], 0.008167);
  EXPECT_FALSE(back.coefficient_schedule.has_value());
  EXPECT_EQ(back.effects[0].slopes, written.effects[0].slopes);
  EXPECT_EQ(ComponentModelText(back, "again"), ComponentModelText(written, "first"));

  // Unknown interval ends are null and read back as NaN.
  ComponentModel unknown = LaggedModel();
  unknown.schedule->lag->ci95 = {std::nan(""), std::nan("")};
  const ComponentModel unknown_back = ComponentModelFromJson(ToJson(unknown), "mr.json");
  EXPECT_TRUE(std::isnan(unknown_back.schedule->lag->ci95[0]));
  EXPECT_TRUE(std::isnan(unknown_back.schedule->lag->ci95[1]));
}

TEST(ComponentModelScheduleLag, ScheduledCoefficientsWithALagAreVersion7Too) {
  ComponentModel m = ScheduledPolynomialModel();  // the polynomial alone is scheduled
  m.schedule->lag = LaggedModel().schedule->lag;
  const json document = ToJson(m);
  EXPECT_EQ(document["version"], 7);
  EXPECT_TRUE(document["coefficient_schedule"].is_object());
  const ComponentModel back = ComponentModelFromJson(document, "mr.json");
  ASSERT_TRUE(back.coefficient_schedule.has_value());
  EXPECT_EQ(back.coefficient_schedule->slopes_si, m.coefficient_schedule->slopes_si);
  EXPECT_EQ(back.schedule->lag->time_constant, m.schedule->lag->time_constant);
  EXPECT_EQ(ComponentModelText(back, "again"), ComponentModelText(m, "first"));
}

TEST(ComponentModelScheduleLag, NoOtherVersionCarriesTheLag) {
  // A version 4 or 5 file with a lag is a field its version does not know,
  // not a law run without it.
  json v4 = ToJson(LaggedModel());
  v4["version"] = 4;
  v4.erase("coefficient_schedule");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v4, "mr.json"); }), "mr.json", 0, "schedule.lag",
                "unknown field");
  json v5 = ToJson(LaggedModel());
  v5["version"] = 5;
  v5["coefficient_schedule"] = {{"slopes", {0.0, 1.0}}, {"slopes_si", {0.0, 1.0}}, {"scaled_slopes", {0.0, 1.0}},
                                {"slope_intervals_si", {{nullptr, nullptr}, {nullptr, nullptr}}}};
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v5, "mr.json"); }), "mr.json", 0, "schedule.lag",
                "unknown field");
  // Version 7 needs the lag (an unlagged law is version 4 or 5) and a scheduled term.
  json no_lag = ToJson(LaggedModel());
  no_lag["schedule"].erase("lag");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(no_lag, "mr.json"); }), "mr.json", 0, "schedule.lag",
                "missing required field");
  json unscheduled = ToJson(LaggedModel());
  unscheduled["effects"][0]["schedule"] = nullptr;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(unscheduled, "mr.json"); }), "mr.json", 0,
                "schedule", "no effect is scheduled");
}

TEST(ComponentModelScheduleLag, ReaderRejectsBadLagsNamingFileAndField) {
  const json good = ToJson(LaggedModel());
  const std::vector<JsonPatchCase> cases = {
      {"/schedule/lag/time_constant", json(0.0), "schedule.lag.time_constant", "must be > 0"},
      {"/schedule/lag/time_constant", json(-0.008), "schedule.lag.time_constant", "must be > 0"},
      {"/schedule/lag/time_constant", json(nullptr), "schedule.lag.time_constant", "expected a finite number"},
      {"/schedule/lag/time_constant", json("0.008"), "schedule.lag.time_constant", "expected a finite number"},
      {"/schedule/lag/unit", json("ms"), "schedule.lag.unit", "written in s, found 'ms'"},
      {"/schedule/lag/unit", json(1), "schedule.lag.unit", "expected a string"},
      {"/schedule/lag/ci95", json::array({0.008}), "schedule.lag.ci95", "[low, high]"},
      {"/schedule/lag/ci95", json::array({0.009, 0.008}), "schedule.lag.ci95", "greater than high"},
      {"/schedule/lag/ci95", json::array({"a", 0.008}), "schedule.lag.ci95[0]", "expected a number or null"},
      {"/schedule/lag/model", json("tau du/dt = u - s"), "schedule.lag.model", "expected \"tau du/dt = s - u"},
      {"/schedule/lag/order", json(2), "schedule.lag.order", "unknown field"},
      {"/schedule/lag", json(nullptr), "schedule.lag", "expected an object"},
      {"/schedule/lag", json(0.008), "schedule.lag", "expected an object"},
      {"/coefficient_schedule", json(1), "coefficient_schedule", "expected an object"},
  };
  ExpectPatchesRejected(good, cases, "mr.json", [](const json& document, const std::string& file) {
    ComponentModelFromJson(document, file);
  });
  json missing = good;
  missing["schedule"]["lag"].erase("unit");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(missing, "mr.json"); }), "mr.json", 0,
                "schedule.lag.unit", "missing required field");
}

TEST(ComponentModelScheduleLag, TheWriterRefusesALagThatCouldNotBeReadBack) {
  for (double tau : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE(tau);
    ComponentModel m = LaggedModel();
    m.schedule->lag->time_constant = tau;
    ExpectErrorAt(CatchInputError([&] { ComponentModelText(m, "out.json"); }), "out.json", 0,
                  "schedule.lag.time_constant", "refusing to write an invalid model");
  }
}

}  // namespace
}  // namespace qcar::model
