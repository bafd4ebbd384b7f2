// Vehicle files: strict reading, presets, overrides.

#include <gtest/gtest.h>

#include <cmath>

#include "model/component_model.h"
#include "model/error.h"
#include "model/vehicle.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace qcar::model {
namespace {

nlohmann::json MinimalVehicle() {
  return {{"schema", "qcar.vehicle"}, {"version", 1}, {"name", "v"}, {"sprung_mass", 300.0},
          {"unsprung_mass", 40.0}, {"gravity", 9.81},
          {"spring", {{"law", {{"coefficients_si", {0.0, 18000.0}}}}}},
          {"damper", {{"law", {{"coefficients_si", {0.0, 1200.0}}}}}},
          {"tire", {{"law", {{"coefficients_si", {0.0, 180000.0}}}}}}};
}

std::string ErrorOf(const nlohmann::json& json) {
  try {
    VehicleDefinitionFromJson(json, "car.json", "");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(VehicleFile, MinimalInlineVehicleReads) {
  const VehicleDefinition d = VehicleDefinitionFromJson(MinimalVehicle(), "car.json", "");
  EXPECT_EQ(d.name, "v");
  EXPECT_EQ(d.spring.law.coefficients_si.size(), 2u);
}

TEST(VehicleFile, UnknownFieldsAreErrorsNamingFileAndField) {
  auto json = MinimalVehicle();
  json["sprung_mas"] = 1.0;
  EXPECT_NE(ErrorOf(json).find("car.json"), std::string::npos);
  EXPECT_NE(ErrorOf(json).find("sprung_mas"), std::string::npos);
  EXPECT_NE(ErrorOf(json).find("unknown field"), std::string::npos);
  json = MinimalVehicle();
  json["damper"]["scaling"] = {{"method", "similarity"}, {"rate", 1000.0}, {"load", 5.0}};
  EXPECT_NE(ErrorOf(json).find("damper.scaling.load"), std::string::npos) << ErrorOf(json);
  json = MinimalVehicle();
  json["tire"]["law"]["coeficients_si"] = {1.0};
  EXPECT_NE(ErrorOf(json).find("tire.law.coeficients_si"), std::string::npos) << ErrorOf(json);
}

TEST(VehicleFile, MissingAndMistypedFieldsAreErrors) {
  auto json = MinimalVehicle();
  json.erase("gravity");
  EXPECT_NE(ErrorOf(json).find("'gravity': missing"), std::string::npos) << ErrorOf(json);
  json = MinimalVehicle();
  json["sprung_mass"] = "300";
  EXPECT_NE(ErrorOf(json).find("sprung_mass"), std::string::npos);
  json = MinimalVehicle();
  json["unsprung_mass"] = -1.0;
  EXPECT_NE(ErrorOf(json).find("positive"), std::string::npos);
  json = MinimalVehicle();
  json["schema"] = "qcar.component_model";
  EXPECT_NE(ErrorOf(json).find("schema"), std::string::npos);
  json = MinimalVehicle();
  json["version"] = 2;
  EXPECT_NE(ErrorOf(json).find("version"), std::string::npos);
  json = MinimalVehicle();
  json["spring"]["scaling"] = {{"method", "magic"}};
  EXPECT_NE(ErrorOf(json).find("spring.scaling.method"), std::string::npos);
}

TEST(Presets, BothResolveAndCiteTheirSources) {
  for (const std::string& name : PresetNames()) {
    const VehicleDefinition d = LoadVehicleDefinition(name);
    EXPECT_GE(d.sources.size(), 2u) << name;
    const Vehicle v = ResolveVehicle(d);
    EXPECT_EQ(v.spring.scaling, "similarity");
    EXPECT_TRUE(v.spring.has_linear_fit);
    EXPECT_EQ(v.damper.rig_sense, Sense::kExtension);
    EXPECT_EQ(v.damper.rig_input_unit, "mm/s");
    EXPECT_NE(v.spring.source.find("builtin:paper_spring_nonlinear.json"), std::string::npos);
  }
}

TEST(Presets, MassesAndRatesLieInTheIssuesRanges) {
  const Vehicle light = ResolveVehicle(LoadVehicleDefinition("light"));
  const Vehicle heavy = ResolveVehicle(LoadVehicleDefinition("heavy"));
  const auto el = sim::BuildQuarterCar(light, sim::ModelKind::kNonlinear, Extrapolation::kPolynomial).effective;
  const auto eh = sim::BuildQuarterCar(heavy, sim::ModelKind::kNonlinear, Extrapolation::kPolynomial).effective;
  EXPECT_GE(el.ms, 250); EXPECT_LE(el.ms, 350); EXPECT_GE(el.mus, 35); EXPECT_LE(el.mus, 45);
  EXPECT_GE(el.ks, 16e3); EXPECT_LE(el.ks, 20e3); EXPECT_GE(el.cs, 1.0e3); EXPECT_LE(el.cs, 1.5e3);
  EXPECT_GE(el.kt, 140e3); EXPECT_LE(el.kt, 200e3);
  EXPECT_GE(eh.ms, 2e3); EXPECT_LE(eh.ms, 4e3); EXPECT_GE(eh.mus, 300); EXPECT_LE(eh.mus, 700);
  EXPECT_GE(eh.ks, 0.3e6); EXPECT_LE(eh.ks, 1e6); EXPECT_GE(eh.cs, 10e3); EXPECT_LE(eh.cs, 30e3);
  EXPECT_GE(eh.kt, 1e6); EXPECT_LE(eh.kt, 2e6);
}

TEST(Presets, PaperLawFilesReadAsComponentModels) {
  int count = 0;
  for (const std::string& name : BuiltinFileNames()) {
    if (name.rfind("paper_", 0) != 0) continue;
    ++count;
    const ComponentModel m = ComponentModelFromJson(nlohmann::json::parse(BuiltinFile(name)), name);
    ASSERT_EQ(m.coefficients.size(), m.coefficients_si.size()) << name;
    for (std::size_t k = 0; k < m.coefficients.size(); ++k) {
      EXPECT_NEAR(m.coefficients_si[k], m.coefficients[k] * std::pow(1000.0, static_cast<double>(k)),
                  1e-12 * std::abs(m.coefficients_si[k]))
          << name << " k=" << k;
    }
    EXPECT_TRUE(std::isnan(m.stats.rmse)) << "unpublished statistics read as unknown";
  }
  EXPECT_EQ(count, 6);
}

TEST(Override, ReplacesTheLawAndFallsBackToItsLeastSquaresLine) {
  VehicleDefinition d = LoadVehicleDefinition("light");
  ComponentSpec& spring = d.spring;
  OverrideComponentLaw(spring, "builtin:paper_spring_nonlinear.json");
  const Vehicle v = ResolveVehicle(d);
  EXPECT_TRUE(v.spring.has_linear_fit);
  EXPECT_NE(v.spring.linear_fit_source.find("least-squares"), std::string::npos);
  OverrideComponentLaw(spring, "/nonexistent/law.json");
  EXPECT_THROW(ResolveVehicle(d), InputError);
}

}  // namespace
}  // namespace qcar::model
