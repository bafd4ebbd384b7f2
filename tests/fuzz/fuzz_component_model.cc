// Fuzz harness: the component model reader (model/component_model.h), as
// qcar eval, sim --spring/--damper/--tire and identify read a model file:
// the strict JSON parse, the schema checks of versions 1, 2 (effects) and 3
// (uncertainty),
// evaluation, the writer's round trip, and the file as a vehicle's law.

#include <string>

#include "model/component_model.h"
#include "model/strict_json.h"
#include "model/units.h"
#include "model/vehicle.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::Require;
using qcar::fuzz::RunOneInput;
namespace model = qcar::model;
using nlohmann::json;

constexpr const char* kName = "model.json";

std::string Written(const model::ComponentModel& m) {
  // As WriteComponentModel writes it (bytes that are not UTF-8 replaced).
  return model::ToJson(m).dump(2, ' ', false, json::error_handler_t::replace);
}

void Exercise(const std::string& text) {
  const model::ComponentModel m = model::ComponentModelFromJson(model::ParseJsonStrictly(text, kName), kName);
  // The reader promises known units and consistent sizes.
  try {
    (void)model::ParseUnit(m.input.unit, "input.unit");
    (void)model::ParseUnit(m.output.unit, "output.unit");
  } catch (const model::InputError& e) {
    Require(false, std::string("a model that was read has known units: ") + e.what());
  }
  Require(m.coefficients.size() == static_cast<std::size_t>(m.degree) + 1 &&
              m.coefficients_si.size() == m.coefficients.size() &&
              m.scaled_coefficients.size() == m.coefficients.size(),
          "degree + 1 coefficients in every form");
  for (double x : {m.domain[0], 0.5 * (m.domain[0] + m.domain[1]), m.domain[1]}) {
    (void)model::EvaluatePolynomial(m.scaled_coefficients, m.scaling.ToScaled(x));
  }
  // What the writer writes, the reader reads back, to the same file.
  const std::string first = Written(m);
  model::ComponentModel again;
  try {
    again = model::ComponentModelFromJson(model::ParseJsonStrictly(first, kName), kName);
  } catch (const model::InputError& e) {
    Require(false, std::string("a model that was read is read back after writing: ") + e.what());
  }
  Require(Written(again) == first, "writing a model read back gives the same file");
  // As `qcar sim --spring/--damper/--tire FILE` uses it.
  const std::string path = qcar::fuzz::WriteScratchFile(kName, text);
  for (int role = 0; role < 3; ++role) {
    RunOneInput([&] {
      model::VehicleDefinition vehicle = model::LoadVehicleDefinition("light");
      model::ComponentSpec& component = role == 0 ? vehicle.spring : role == 1 ? vehicle.damper : vehicle.tire;
      model::OverrideComponentLaw(component, path);
      (void)model::ResolveVehicle(vehicle);
    });
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return RunOneInput([&] { Exercise(qcar::fuzz::AsText(data, size)); });
}
