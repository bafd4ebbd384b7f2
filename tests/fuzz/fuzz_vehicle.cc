// Fuzz harness: the vehicle reader (model/vehicle.h), as qcar sim --vehicle
// FILE reads one: the strict JSON parse and schema checks, the law files it
// names (relative to the scratch directory, which holds the built-in files),
// the scaling, and then what the simulator does before and at its first
// steps: the quarter car of each kind with its static equilibrium, and a
// short run.

#include <string>

#include "model/strict_json.h"
#include "model/vehicle.h"
#include "sim/road.h"
#include "sim/simulator.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::RunOneInput;
namespace model = qcar::model;
namespace sim = qcar::sim;

constexpr const char* kName = "vehicle.json";
// A run of 50 ms and at most 2 x 10^4 steps: long enough to leave the static
// point, short enough that a stiff fuzzed vehicle ends in the step limit
// (an InputError) rather than in a timeout.
constexpr double kEnd = 0.05;
constexpr std::int64_t kMaxSteps = 20000;

void Exercise(const std::string& text) {
  const model::VehicleDefinition definition =
      model::VehicleDefinitionFromJson(model::ParseJsonStrictly(text, kName), kName, qcar::fuzz::ScratchDirectory());
  const model::Vehicle vehicle = model::ResolveVehicle(definition);
  static const sim::Road road = sim::Road::Parse("sine:amplitude=0.01,frequency=2", kEnd);
  for (sim::ModelKind kind : {sim::ModelKind::kNonlinear, sim::ModelKind::kLinearFit, sim::ModelKind::kTangentLinear}) {
    RunOneInput([&] {
      const sim::QuarterCarSetup setup = sim::BuildQuarterCar(vehicle, kind, model::Extrapolation::kPolynomial);
      sim::SimulationOptions options;
      options.t_end = kEnd;
      options.keep_series = false;
      options.max_steps = kMaxSteps;
      (void)sim::Simulate(setup, road, options);
    });
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return RunOneInput([&] { Exercise(qcar::fuzz::AsText(data, size)); });
}
