// The system model file (model/system_model.h): it reads back bit for bit,
// and the reader rejects what the format does not allow, naming the field.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "model/error.h"
#include "model/system_model.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;
using testing::CatchInputError;
using testing::Contains;

SystemModel Example() {
  SystemModel m;
  m.input = {"V1", "V", "V"};
  m.output = {"V2", "mV", "V"};
  m.oscillator.equation_unit = "V";
  m.oscillator.mass = {5.37e-6, "s^2", 1.2e-10, false};
  m.oscillator.gain = {1.0, "1", std::numeric_limits<double>::quiet_NaN(), true};
  m.oscillator.offset = {-0.0054, "V", 1e-6, false};
  m.oscillator.spring = {{0.99, "1", 2e-5, false}, {-0.035, "1/V", 2e-4, false}, {3.96, "1/V^2", 7e-4, false}};
  m.oscillator.damper = {{2.2e-4, "s", 1e-8, false}};
  EffectTerm bw;
  bw.type = "bouc_wen";
  bw.parameter_names = {"alpha", "beta_gamma", "beta_delta", "nu"};
  bw.parameters = {5e4, 800, -1100, 1.0};
  bw.parameter_units = {"N/m", "1/m", "1/m", "1"};
  bw.intervals = {{4.9e4, 5.1e4}, {790, 810}, {-1110, -1090}, {0.99, 1.01}};
  bw.setting_names = {"reference_force"};
  bw.settings = {50};
  bw.setting_units = {"N"};
  m.oscillator.effects = {bw};
  m.simulation = {"rk4", 610.3515625, 3, "cubic"};
  m.input_domain_si = {-0.25, 0.25};
  m.output_domain_si = {-0.3, 0.3};
  m.fit.training_rows = {{40650, 105712}};
  m.fit.training_rmse = 0.247;
  m.fit.select_rmse = 0.25;
  m.fit.init_samples = 50;
  m.fit.initial_states_si = {{0.01, -0.2, 3.5}};
  m.provenance.file = "SNLS80mV.csv";
  m.provenance.version = "test";
  return m;
}

TEST(SystemModel, RoundTripsExactly) {
  const SystemModel m = Example();
  const SystemModel back = SystemModelFromJson(json::parse(ToJson(m).dump()), "memory");
  EXPECT_EQ(back.output.unit, "mV");
  EXPECT_EQ(back.oscillator.mass.value, m.oscillator.mass.value);
  EXPECT_EQ(back.oscillator.spring[2].value, m.oscillator.spring[2].value);
  EXPECT_TRUE(std::isnan(back.oscillator.gain.stderr));
  EXPECT_TRUE(back.oscillator.gain.fixed);
  ASSERT_EQ(back.oscillator.effects.size(), 1u);
  EXPECT_EQ(back.oscillator.effects[0].parameters[2], -1100);
  EXPECT_EQ(back.simulation.substeps, 3);
  EXPECT_EQ(back.simulation.input_hold, "cubic");
  EXPECT_EQ(back.fit.training_rows[0][1], 105712);
  ASSERT_EQ(back.fit.initial_states_si.size(), 1u);
  EXPECT_EQ(back.fit.initial_states_si[0][2], 3.5);
  EXPECT_EQ(ToJson(back).dump(), ToJson(m).dump());
}

TEST(SystemModel, ReaderNamesWhatIsWrong) {
  const json good = ToJson(Example());
  struct Case {
    std::string path;  // JSON pointer to change
    json value;
    std::string field;
    std::string message;
  };
  const Case cases[] = {
      {"/schema", "qcar.component_model", "schema", "not a system model"},
      {"/version", 2, "version", "unsupported schema version 2"},
      {"/structure", "quarter-car", "structure", "unknown structure"},
      {"/oscillator/mass/value", -1.0, "oscillator.mass.value", "must be > 0"},
      {"/oscillator/spring", json::array(), "oscillator.spring", "linear coefficient"},
      {"/oscillator/spring/0/value", "1", "oscillator.spring[0].value", "expected a finite number"},
      {"/oscillator/effects/0/type", "warp", "oscillator.effects[0].type", "unknown effect type 'warp'"},
      {"/oscillator/effects/0/parameters/nu", nullptr, "oscillator.effects[0].parameters.nu", "finite number"},
      {"/simulation/input_hold", "spline", "simulation.input_hold", "zoh, linear or cubic"},
      {"/simulation/substeps", 0, "simulation.substeps", "1..1000"},
      {"/output/unit", "furlong", "output.unit", "unknown unit"},
      {"/output/si_unit", "m", "output.si_unit", "the SI unit of 'mV' is 'V'"},
      {"/domain_si/output", json::array({1.0, 0.0}), "domain_si.output", "min exceeds max"},
      {"/fit/training_rows/0", json::array({5, 5}), "fit.training_rows[0]", "empty range"},
      {"/fit/initial_states_si", json::array({json::array({0.0, 0.0}), json::array({0.0, 0.0})}),
       "fit.initial_states_si", "one per training range"},
  };
  for (const Case& c : cases) {
    json doc = good;
    doc[json::json_pointer(c.path)] = c.value;
    const InputError error = CatchInputError([&] { SystemModelFromJson(doc, "m.json"); });
    EXPECT_EQ(error.field(), c.field) << c.path << ": " << error.what();
    EXPECT_TRUE(Contains(error.what(), c.message)) << c.path << ": " << error.what();
    EXPECT_TRUE(Contains(error.what(), "m.json")) << error.what();
  }
  json extra = good;
  extra["oscillator"]["stiffness"] = 1;
  EXPECT_EQ(CatchInputError([&] { SystemModelFromJson(extra, "m.json"); }).field(), "oscillator.stiffness");
  json missing = good;
  missing.erase("simulation");
  EXPECT_EQ(CatchInputError([&] { SystemModelFromJson(missing, "m.json"); }).field(), "simulation");
}

TEST(SystemModel, WriterRefusesAModelItCouldNotRead) {
  SystemModel m = Example();
  m.oscillator.spring[1].value = std::numeric_limits<double>::quiet_NaN();
  const InputError error = CatchInputError([&] { WriteSystemModel("/nonexistent/never.json", m); });
  EXPECT_TRUE(Contains(error.what(), "refusing to write an invalid model")) << error.what();
}

}  // namespace
}  // namespace qcar::model
