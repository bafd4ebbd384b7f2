#pragma once
// The vehicle definition: one corner of a vehicle (a quarter car) with its
// masses and its spring, damper and tire laws. Schema "qcar.vehicle",
// version 1, read strictly like the component model file: an unknown or a
// missing field is an error that names the file and the field.
//
//   {
//     "schema": "qcar.vehicle", "version": 1,
//     "name": "light", "description": "...", "sources": ["...", ...],
//     "sprung_mass": 300,        kg, the corner's share of the body
//     "unsprung_mass": 40,       kg, wheel, hub, brake, part of the links
//     "gravity": 9.80665,        m/s^2
//     "spring": COMPONENT, "damper": COMPONENT, "tire": COMPONENT
//   }
//   COMPONENT = {
//     "law": LAW,                the law the simulator runs ("nonlinear")
//     "linear_fit": LAW,         optional: the linear law fitted to the same
//                                data (the paper's comparison, --model linear-fit)
//     "scaling": SCALING,        optional: rig-to-vehicle map (model/similarity.h)
//     "law_sense": "compression"|"extension"   optional: the sense of a law
//                                file whose input.convention names none ("as
//                                measured"), declared by the user (qcar sim
//                                --sense ROLE=SENSE); a file that names its
//                                own sense must agree with it
//   }
//   LAW = "FILE.json"            a component model file (qcar fit's output),
//                                relative to the vehicle file's folder
//       | "builtin:NAME.json"    one of the component models built into qcar
//       | {"coefficients_si": [c0, c1, ...],   ascending powers, SI, N
//          "domain_si": [lo, hi],              optional (default unbounded)
//          "sense": "compression"|"extension"} optional (default compression)
//       | {"schema": "qcar.component_model", ...}   a whole component model
//                                inlined (what qcar fit --json writes), read
//                                and checked like a model file
//   SCALING = {"method": "none"}
//           | {"method": "factors", "force_scale": a, "input_scale": b}
//           | {"method": "similarity",
//              "operating_point": x0,  in the law file's input unit (SI for an
//                                      inline law); default: domain midpoint
//                                      (0 for a damper when inside its domain)
//              "rate": k,              SI: N/m, or N*s/m for a damper
//              "load": W,              N, springs and tires only; default: the
//                                      static load (sprung weight less the
//                                      damper's force at rest for the spring,
//                                      total corner weight for the tire)
//              "input_scale": b}       dampers only, default 1
//
// The presets "light" and "heavy" are JSON files in model/presets/, compiled
// into the binary so that an installed qcar needs no source tree.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/component_model.h"
#include "model/force_law.h"
#include "model/similarity.h"

namespace qcar::model {

inline constexpr const char* kVehicleSchema = "qcar.vehicle";
inline constexpr int kVehicleVersion = 1;

// Where a law comes from: a component model file, a component model held
// in memory (inlined in the vehicle file, or handed in by a script), or
// inline coefficients.
struct LawReference {
  std::string file;                     // resolved path, or "builtin:NAME.json"; "" otherwise
  std::shared_ptr<const ComponentModel> model;  // in memory; `label` names it
  std::string label;                    // how messages name an in-memory model
  std::vector<double> coefficients_si;  // inline law, ascending powers
  double lower = -ForceLaw::kUnbounded;  // inline domain (SI)
  double upper = ForceLaw::kUnbounded;
  Sense sense = Sense::kCompression;    // inline sense
};

struct ScalingSpec {
  enum class Method { kNone, kFactors, kSimilarity };
  Method method = Method::kNone;
  double force_scale = 1.0;                // kFactors
  double input_scale = 1.0;                // kFactors; kSimilarity for dampers
  std::optional<double> operating_point;   // kSimilarity, law input units
  std::optional<double> load;              // kSimilarity, N
  double rate = 0.0;                       // kSimilarity, SI
};

struct ComponentSpec {
  LawReference law;
  std::optional<LawReference> linear_fit;
  ScalingSpec scaling;
  // The sense of `law`'s file declared by the user ("law_sense"): never
  // guessed, so a damper file that names no sense needs it.
  std::optional<Sense> law_sense;
};

struct VehicleDefinition {
  std::string source;  // file or "preset NAME", for messages
  std::string name;
  std::string description;
  std::vector<std::string> sources;
  double sprung_mass = 0.0;
  double unsprung_mass = 0.0;
  double gravity = 9.80665;
  ComponentSpec spring, damper, tire;
};

// A component after its files are read and its scaling applied.
struct ComponentLaws {
  std::string role;           // "spring", "damper" or "tire"
  std::string source;         // file the law came from, or "inline"
  ForceLaw law;               // vehicle scale, SI, compression coordinates
  bool has_linear_fit = false;
  ForceLaw linear_fit;        // same coordinates and scale as `law`
  std::string linear_fit_source;
  ScaleFactors scale;         // what was applied (1, 1 without scaling)
  std::string scaling;        // "none", "factors" or "similarity"
  Sense rig_sense = Sense::kCompression;  // sense of the law's file
  // Where rig_sense comes from: "file" (its input.convention), "declared"
  // (law_sense, qcar sim --sense: the file names none), "assumed" (a spring
  // or tire file naming none, taken as compression; `notes` says so) or
  // "inline" (an inline law's "sense").
  std::string rig_sense_from = "file";
  std::string rig_input_unit;             // the file's input unit, e.g. "mm"
  double rig_input_to_si = 1.0;
  std::vector<std::string> notes;         // assumptions made while loading, for warnings
  // Effects of a version-2 file (qcar identify), in the file's coordinates
  // and scale; `law` is their polynomial part. The simulator maps them with
  // the file's sense and `scale` (model/law_effects.h).
  std::vector<EffectTerm> effects;
  // A version-4 file's scheduling input: some of `effects` are scheduled,
  // and a run must give the input over time (qcar sim --schedule).
  std::optional<ScheduleInput> schedule;
  // A version-5 file's scheduled polynomial: dF/ds, the law's change per SI
  // unit of the scheduling input (same coordinates, scale and domain as
  // `law`), and `law` is then the polynomial at s = schedule_reference, the
  // middle of the schedule's domain (so what reads `law` alone -- the
  // similarity scaling, the linear-fit reference -- sees a law the data
  // covered). Unset for a law whose coefficients are fixed.
  std::optional<ForceLaw> law_slope;
  double schedule_reference = 0;  // SI
  // A version-6 file's joint law (model/joint_law.h), in the file's
  // coordinates like `effects`; `law` is its pure part in the input.
  std::optional<JointLaw> joint;
  // The polynomial at scheduling input s (SI): `law` itself without a slope.
  ForceLaw LawAt(double s) const { return law_slope ? law.Plus(*law_slope, s - schedule_reference) : law; }
};

struct Vehicle {
  std::string source, name, description;
  std::vector<std::string> sources;
  double sprung_mass = 0.0, unsprung_mass = 0.0, gravity = 9.80665;
  ComponentLaws spring, damper, tire;
};

// Parses and validates a definition. `source` names it in messages; relative
// law files are resolved against `base_dir` (for a preset: the built-in store).
VehicleDefinition VehicleDefinitionFromJson(const nlohmann::json& json, const std::string& source,
                                            const std::string& base_dir);

// "light", "heavy" or a path to a vehicle JSON file. Neither a preset nor an
// existing file: OptionValueError for a bare name (a misspelt preset, with
// "did you mean"), InputError for a path.
VehicleDefinition LoadVehicleDefinition(const std::string& preset_or_path);

// Replaces a component's law by a component model file (qcar sim --spring J).
// Its linear-fit reference becomes the least-squares line of the new law over
// its domain (of its polynomial part when J has effects), since the data
// behind J are not at hand; the scaling is kept, a declared law_sense
// (which was about the old file) is dropped.
void OverrideComponentLaw(ComponentSpec& component, const std::string& path);

// The same with a component model in memory (a script's fit), named
// `label` in messages and in the vehicle's `source` fields.
void OverrideComponentLaw(ComponentSpec& component, const ComponentModel& model, const std::string& label);

// The definition as a vehicle file would hold it (VehicleDefinitionFromJson
// reads it back): file laws as their resolved paths, made absolute, so the
// document does not depend on where it is read; in-memory models inlined.
nlohmann::json VehicleDefinitionToJson(const VehicleDefinition& definition);

// Reads the law files and applies the scaling. A spring or tire file whose
// input.convention names no sense (e.g. written by qcar fit without one) is
// taken as compression positive, the way such rigs are run, and a note says
// so; a damper must declare its sense, in the file or by law_sense.
Vehicle ResolveVehicle(const VehicleDefinition& definition);

// Names of the presets, and of the built-in files (presets and component models).
std::vector<std::string> PresetNames();
std::vector<std::string> BuiltinFileNames();
// The text of a built-in file; throws InputError listing the names if unknown.
const std::string& BuiltinFile(const std::string& name);

}  // namespace qcar::model
