// Version 7 of the component model file: a scheduled law whose scheduling
// input is lagged, `schedule.lag` (written by `qcar identify` when it takes
// `voltage_lag`). An older qcar refuses the version, so the lagged law is
// never run unlagged.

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

// A damper 1500 v + Coulomb friction (40 + 80 u) N, u the voltage lagged by
// tau = 7.957083123456789 ms (a value with 16 significant digits, so a
// round trip that lost one would show).
ComponentModel LaggedModel() {
  ComponentModel m;
  m.component = ComponentKind::kDamper;
  m.input = {"velocity", "m/s", "extension (rebound) positive"};
  m.output = {"force", "N", "force resisting the input positive"};
  m.degree = 1;
  m.coefficients = {0.0, 1500};
  m.coefficients_si = {0.0, 1500};
  m.scaling = {0, 1};
  m.scaled_coefficients = {0.0, 1500};
  m.domain = {-0.5, 0.5};
  m.domain_si = {-0.5, 0.5};
  m.stats.n = 4000;
  m.stats.dof = 3995;
  m.selection = "identify";
  m.provenance.version = "0.1.0";
  EffectTerm coulomb;
  coulomb.type = "coulomb_friction";
  coulomb.parameter_names = {"force", "smoothing_velocity"};
  coulomb.parameters = {40, 0.03};
  coulomb.parameter_units = {"N", "m/s"};
  coulomb.intervals = {{39.1, 40.3}, {std::nan(""), std::nan("")}};
  coulomb.slopes = {80, 0};
  coulomb.slope_units = {"N/V", "(m/s)/V"};
  coulomb.slope_intervals = {{79.8, 80.4}, {std::nan(""), std::nan("")}};
  m.effects = {coulomb};
  m.schedule = ScheduleInput{"voltage", "Y", "V", "as measured", {0.0, 2.0}, std::nullopt};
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
  ComponentModel m = LaggedModel();
  CoefficientSchedule schedule;
  schedule.slopes = {0, 250.5};
  schedule.slopes_si = {0, 250.5};
  schedule.scaled_slopes = {0, 250.5};
  schedule.slope_intervals_si = {{std::nan(""), std::nan("")}, {240.0, 261.0}};
  m.coefficient_schedule = schedule;
  m.effects[0].slopes.clear();  // the polynomial alone is scheduled
  m.effects[0].slope_units.clear();
  m.effects[0].slope_intervals.clear();
  const json document = ToJson(m);
  EXPECT_EQ(document["version"], 7);
  EXPECT_TRUE(document["coefficient_schedule"].is_object());
  const ComponentModel back = ComponentModelFromJson(document, "mr.json");
  ASSERT_TRUE(back.coefficient_schedule.has_value());
  EXPECT_EQ(back.coefficient_schedule->slopes_si, schedule.slopes_si);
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
