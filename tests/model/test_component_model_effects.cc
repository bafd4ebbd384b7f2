// Version 2 of the component model file: a polynomial plus `effects`
// (written by `qcar identify`). Version 1 stays what `qcar fit` writes.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/law_effects.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;
using testing::CatchInputError;
using testing::ExpectErrorAt;
using testing::ExpectPatchesRejected;
using testing::JsonPatchCase;
using testing::ScratchDir;

ComponentModel PolynomialModel() {
  ComponentModel m;
  m.component = ComponentKind::kDamper;
  m.input = {"velocity", "mm/s", "extension positive"};
  m.output = {"force", "N", "force resisting extension positive"};
  m.degree = 1;
  m.coefficients = {0.5, 1.5};
  m.coefficients_si = {0.5, 1500};
  m.scaling = {0, 512};
  m.scaled_coefficients = {0.5, 768};
  m.domain = {-400, 400};
  m.domain_si = {-0.4, 0.4};
  m.stats.n = 100;
  m.stats.dof = 96;
  m.stats.rmse = 2.5;
  m.stats.cv_rmse = std::numeric_limits<double>::quiet_NaN();
  m.selection = "identify";
  m.provenance.version = "0.1.0";
  return m;
}

ComponentModel ModelWithEffects() {
  ComponentModel m = PolynomialModel();
  EffectTerm coulomb;
  coulomb.type = "coulomb_friction";
  coulomb.parameter_names = {"force", "smoothing_velocity"};
  coulomb.parameters = {79.359629501302903, 0.029173942705278981};
  coulomb.parameter_units = {"N", "m/s"};
  coulomb.intervals = {{78.3, 80.4}, {std::nan(""), std::nan("")}};
  EffectTerm bump;
  bump.type = "bump_stop";
  bump.parameter_names = {"force", "threshold", "power"};
  bump.parameters = {1.5e4, 0.08, 2.25};
  bump.parameter_units = {"N", "m", "1"};
  bump.intervals = {{1e4, 2e4}, {0.07, 0.09}, {2, 2.5}};
  bump.setting_names = {"side", "smoothing", "reference_length"};
  bump.settings = {-1, 1e-4, 0.05};
  bump.setting_units = {"1", "m", "m"};
  m.effects = {coulomb, bump};
  return m;
}

TEST(ComponentModelEffects, WithoutEffectsTheFileIsVersion3) {
  const json document = ToJson(PolynomialModel());
  EXPECT_EQ(document["version"], 3);
  EXPECT_FALSE(document.contains("effects"));
  EXPECT_TRUE(document["uncertainty"].is_null());
}

TEST(ComponentModelEffects, EffectsMakeVersion2AndRoundTripBitExactly) {
  const ScratchDir dir;
  const ComponentModel written = ModelWithEffects();
  WriteComponentModel(dir.File("m.json"), written);
  const json document = json::parse(ReadFile(dir.File("m.json")));
  EXPECT_EQ(document["version"], 2);
  EXPECT_EQ(document["effects"][1]["stage"], "additive");
  EXPECT_EQ(document["effects"][0]["state_size"], 0);
  EXPECT_TRUE(document["effects"][0]["intervals"]["smoothing_velocity"][0].is_null());
  const ComponentModel back = ReadComponentModel(dir.File("m.json"));
  ASSERT_EQ(back.effects.size(), 2u);
  for (std::size_t e = 0; e < 2; ++e) {
    EXPECT_EQ(back.effects[e].type, written.effects[e].type);
    EXPECT_EQ(back.effects[e].parameter_names, written.effects[e].parameter_names);
    EXPECT_EQ(back.effects[e].parameters, written.effects[e].parameters);
    EXPECT_EQ(back.effects[e].parameter_units, written.effects[e].parameter_units);
    EXPECT_EQ(back.effects[e].settings, written.effects[e].settings);
    EXPECT_EQ(back.effects[e].setting_names, written.effects[e].setting_names);
  }
  EXPECT_TRUE(std::isnan(back.effects[0].intervals[1][0]));
  EXPECT_EQ(back.effects[1].intervals[2][1], 2.5);
}

// coulomb_sign (model/effects/coulomb_sign.h) round-trips through the file
// and, as the simulator evaluates it (model/law_effects.h), adds Fc sign(v)
// with the sharp sign, 0 at rest; a decimated record's sample carries its
// parallel-decimated sign instead, which the same law then uses.
TEST(ComponentModelEffects, CoulombSignRoundTripsAndAddsTheSharpSign) {
  ComponentModel m = PolynomialModel();
  EffectTerm sign;
  sign.type = "coulomb_sign";
  sign.parameter_names = {"force"};
  sign.parameters = {20.408731516563270};
  sign.parameter_units = {"N"};
  sign.intervals = {{20.08, 20.73}};
  m.effects = {sign};
  const json document = ToJson(m);
  EXPECT_EQ(document["effects"][0]["stage"], "additive");
  const ComponentModel back = ComponentModelFromJson(document, "m.json");
  ASSERT_EQ(back.effects.size(), 1u);
  EXPECT_EQ(back.effects[0].parameters, sign.parameters);
  const int type = *effects::FindEffectType("coulomb_sign");
  const double fc = back.effects[0].parameters[0];
  const auto force = [&](const effects::Sample& s) {
    const auto link = [&](int) { return EffectLink<double>{type, 0, nullptr, &fc}; };
    return EffectChainForce<double>(1, link, s, nullptr, nullptr, 100.0);
  };
  EXPECT_EQ(force(FileSample(1, true, 1e-9, 0, 0)), 100 + fc);
  EXPECT_EQ(force(FileSample(1, true, -0.3, 0, 0)), 100 - fc);
  EXPECT_EQ(force(FileSample(1, true, 0, 0, 0)), 100.0);
  effects::Sample decimated = FileSample(1, true, 0.3, 0, 0);
  decimated.motion_sign = 0.25;
  EXPECT_EQ(force(decimated), 100 + 0.25 * fc);
}

TEST(ComponentModelEffects, StatefulEffectsDeclareTheirSimulatorStates) {
  ComponentModel m = PolynomialModel();
  EffectTerm lag;
  lag.type = "lag";
  lag.parameter_names = {"time_constant"};
  lag.parameters = {0.02};
  lag.parameter_units = {"s"};
  m.effects = {lag};
  const json document = ToJson(m);
  EXPECT_EQ(document["effects"][0]["stage"], "filter");
  EXPECT_EQ(document["effects"][0]["state_size"], 1);
  EXPECT_EQ(ComponentModelFromJson(document, "m.json").effects[0].parameters[0], 0.02);

  // polynomial_lag: the same state, its own stage, checked on reading.
  EffectTerm polynomial_lag = lag;
  polynomial_lag.type = "polynomial_lag";
  m.effects = {polynomial_lag};
  json prefilter = ToJson(m);
  EXPECT_EQ(prefilter["effects"][0]["stage"], "prefilter");
  EXPECT_EQ(prefilter["effects"][0]["state_size"], 1);
  EXPECT_EQ(ComponentModelFromJson(prefilter, "m.json").effects[0].type, "polynomial_lag");
  prefilter["effects"][0]["stage"] = "filter";
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(prefilter, "m.json"); }), "m.json", 0,
                "effects[0].stage", "has stage \"prefilter\"");
}

TEST(ComponentModelEffects, Version1MustNotCarryEffectsAndVersion2MustCarryThem) {
  json v1 = ToJson(PolynomialModel());
  v1["version"] = 1;
  v1.erase("uncertainty");
  v1.erase("robust");
  v1["effects"] = json::array();
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v1, "m.json"); }), "m.json", 0, "effects",
                "unknown field");
  json v3 = ToJson(PolynomialModel());
  v3["effects"] = json::array();
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v3, "m.json"); }), "m.json", 0, "effects",
                "unknown field");
  json v2_with_uncertainty = ToJson(ModelWithEffects());
  v2_with_uncertainty["uncertainty"] = nullptr;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v2_with_uncertainty, "m.json"); }), "m.json", 0,
                "uncertainty", "unknown field");
  json v2 = ToJson(ModelWithEffects());
  v2.erase("effects");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(v2, "m.json"); }), "m.json", 0, "effects",
                "missing required field");
}

TEST(ComponentModelEffects, ReaderRejectsBadEffectsNamingTheField) {
  const json good = ToJson(ModelWithEffects());
  const std::vector<JsonPatchCase> cases = {
      {"/effects/0/type", json("seal_friction"), "effects[0].type", "unknown effect type 'seal_friction'"},
      {"/effects/0/parameters/force", json("80"), "effects[0].parameters.force", "expected a finite number"},
      {"/effects/0/parameters/extra", json(1.0), "effects[0].parameters.extra", "unknown field"},
      {"/effects/1/settings/side", json(nullptr), "effects[1].settings.side", "expected a finite number"},
      {"/effects/1/stage", json("filter"), "effects[1].stage", "has stage \"additive\""},
      {"/effects/0/state_size", json(1), "effects[0].state_size", "has 0 states"},
      {"/effects/1/intervals/power", json::array({1.0}), "effects[1].intervals.power", "[low, high]"},
      {"/effects/0/units/force", json(3), "effects[0].units.force", "expected a string"},
  };
  ExpectPatchesRejected(good, cases, "m.json", [](const json& document, const std::string& file) {
    ComponentModelFromJson(document, file);
  });
  json missing = good;
  missing["effects"][0]["parameters"].erase("smoothing_velocity");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(missing, "m.json"); }), "m.json", 0,
                "effects[0].parameters.smoothing_velocity", "missing required field");
}

}  // namespace
}  // namespace qcar::model
