#include "model/vehicle.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "model/atomic_file.h"
#include "model/builtin_files.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model/format_number.h"
#include "model/strict_json.h"
#include "model/suggest.h"
#include "model/units.h"

namespace qcar::model {
namespace {

constexpr const char* kBuiltinPrefix = "builtin:";

using nlohmann::json;

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// Reads one JSON object strictly: every key must be asked for, and Finish()
// reports any key nobody asked for. `path` is the object's field path.
class ObjectReader {
 public:
  ObjectReader(const json& object, std::string file, std::string path)
      : object_(object), file_(std::move(file)), path_(std::move(path)) {
    if (!object_.is_object()) Fail(path_, "must be a JSON object");
  }

  const json* Optional(const std::string& key) {
    known_.insert(key);
    auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }

  const json& Required(const std::string& key) {
    const json* value = Optional(key);
    if (value == nullptr) Fail(Field(key), "missing required field");
    return *value;
  }

  double Number(const std::string& key) { return AsNumber(Required(key), key); }

  std::optional<double> OptionalNumber(const std::string& key) {
    const json* value = Optional(key);
    if (value == nullptr) return std::nullopt;
    return AsNumber(*value, key);
  }

  std::string String(const std::string& key) { return AsString(Required(key), key); }

  double AsNumber(const json& value, const std::string& key) const {
    if (!value.is_number()) Fail(Field(key), "must be a number");
    const double number = value.get<double>();
    if (!std::isfinite(number)) Fail(Field(key), "must be finite");
    return number;
  }

  std::string AsString(const json& value, const std::string& key) const {
    if (!value.is_string()) Fail(Field(key), "must be a string");
    return value.get<std::string>();
  }

  void Finish() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (!known_.count(it.key())) {
        std::vector<std::string> allowed(known_.begin(), known_.end());
        Fail(Field(it.key()), "unknown field (allowed here: " + Join(allowed) + ")");
      }
    }
  }

  std::string Field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  [[noreturn]] void Fail(const std::string& field, const std::string& message) const {
    throw InputError(file_, 0, field, message);
  }

  const std::string& file() const { return file_; }

 private:
  const json& object_;
  std::string file_;
  std::string path_;
  std::set<std::string> known_;
};

bool IsBuiltin(const std::string& name) { return name.rfind(kBuiltinPrefix, 0) == 0; }

LawReference ParseLaw(const json& value, const std::string& file, const std::string& field,
                      const std::string& base_dir) {
  LawReference law;
  if (value.is_string()) {
    const std::string name = value.get<std::string>();
    if (name.empty()) throw InputError(file, 0, field, "empty file name");
    if (IsBuiltin(name)) {
      BuiltinFile(name.substr(std::char_traits<char>::length(kBuiltinPrefix)));  // validates
      law.file = name;
    } else if (IsBuiltin(base_dir)) {
      BuiltinFile(name);
      law.file = kBuiltinPrefix + name;
    } else {
      const std::filesystem::path path(name);
      law.file = path.is_absolute() || base_dir.empty()
                     ? path.string()
                     : (std::filesystem::path(base_dir) / path).string();
    }
    return law;
  }
  if (value.is_object() && value.contains("schema")) {  // a whole component model, inlined
    law.label = file + ": " + field;
    law.model = std::make_shared<const ComponentModel>(ComponentModelFromJson(value, law.label));
    return law;
  }
  ObjectReader reader(value, file, field);
  const json& coefficients = reader.Required("coefficients_si");
  if (!coefficients.is_array() || coefficients.empty()) {
    reader.Fail(reader.Field("coefficients_si"), "must be a non-empty array of numbers");
  }
  for (const json& c : coefficients) law.coefficients_si.push_back(reader.AsNumber(c, "coefficients_si"));
  if (law.coefficients_si.size() > static_cast<std::size_t>(kMaxLawDegree + 1)) {
    reader.Fail(reader.Field("coefficients_si"),
                "at most " + std::to_string(kMaxLawDegree + 1) + " coefficients");
  }
  if (const json* domain = reader.Optional("domain_si")) {
    if (!domain->is_array() || domain->size() != 2) {
      reader.Fail(reader.Field("domain_si"), "must be [lower, upper]");
    }
    law.lower = reader.AsNumber((*domain)[0], "domain_si");
    law.upper = reader.AsNumber((*domain)[1], "domain_si");
    if (law.lower > law.upper) reader.Fail(reader.Field("domain_si"), "lower bound exceeds upper bound");
  }
  if (const json* sense = reader.Optional("sense")) {
    const std::string text = reader.AsString(*sense, "sense");
    if (text == "compression") law.sense = Sense::kCompression;
    else if (text == "extension") law.sense = Sense::kExtension;
    else reader.Fail(reader.Field("sense"), "must be \"compression\" or \"extension\"");
  }
  reader.Finish();
  return law;
}

ScalingSpec ParseScaling(const json& value, const std::string& file, const std::string& field,
                         bool is_damper) {
  ObjectReader reader(value, file, field);
  ScalingSpec spec;
  const std::string method = reader.String("method");
  auto positive = [&](const std::string& key, double number) {
    if (!(number > 0)) reader.Fail(reader.Field(key), "must be positive");
    return number;
  };
  if (method == "none") {
    spec.method = ScalingSpec::Method::kNone;
  } else if (method == "factors") {
    spec.method = ScalingSpec::Method::kFactors;
    spec.force_scale = positive("force_scale", reader.Number("force_scale"));
    spec.input_scale = positive("input_scale", reader.Number("input_scale"));
  } else if (method == "similarity") {
    spec.method = ScalingSpec::Method::kSimilarity;
    spec.rate = positive("rate", reader.Number("rate"));
    spec.operating_point = reader.OptionalNumber("operating_point");
    if (is_damper) {
      if (auto b = reader.OptionalNumber("input_scale")) spec.input_scale = positive("input_scale", *b);
    } else {
      spec.load = reader.OptionalNumber("load");
      if (spec.load) positive("load", *spec.load);
    }
  } else {
    reader.Fail(reader.Field("method"),
                "unknown scaling method '" + method + "' (use none, factors or similarity)");
  }
  reader.Finish();
  return spec;
}

ComponentSpec ParseComponent(const json& value, const std::string& file, const std::string& role,
                             const std::string& base_dir) {
  ObjectReader reader(value, file, role);
  ComponentSpec component;
  component.law = ParseLaw(reader.Required("law"), file, role + ".law", base_dir);
  if (const json* linear = reader.Optional("linear_fit")) {
    component.linear_fit = ParseLaw(*linear, file, role + ".linear_fit", base_dir);
  }
  if (const json* scaling = reader.Optional("scaling")) {
    component.scaling = ParseScaling(*scaling, file, role + ".scaling", role == "damper");
  }
  if (const json* sense = reader.Optional("law_sense")) {
    const std::string text = reader.AsString(*sense, "law_sense");
    if (text == "compression") component.law_sense = Sense::kCompression;
    else if (text == "extension") component.law_sense = Sense::kExtension;
    else reader.Fail(reader.Field("law_sense"), "must be \"compression\" or \"extension\"");
  }
  reader.Finish();
  return component;
}

// A law as read, before scaling, in compression coordinates and SI.
struct RigLaw {
  ForceLaw law;
  std::string note;
  std::string source;
  Sense sense = Sense::kCompression;
  std::string sense_from = "file";  // ComponentLaws::rig_sense_from
  std::string input_unit;
  double input_to_si = 1.0;
  std::vector<EffectTerm> effects;
  std::optional<ScheduleInput> schedule;
  std::optional<ForceLaw> law_slope;  // a version-5 law's dF/ds (ComponentLaws)
  double schedule_reference = 0;
  std::optional<JointLaw> joint;      // a version-6 law's joint term (ComponentLaws)
};

// `declared`: the sense the user declared for the file (ComponentSpec::
// law_sense), used when the file names none and checked against it when it
// names one.
RigLaw LoadLaw(const LawReference& reference, const std::string& role, const std::string& field,
               const std::optional<Sense>& declared = std::nullopt) {
  RigLaw rig;
  auto check_declared = [&](Sense named, const std::string& where) {
    if (declared && *declared != named) {
      throw InputError(rig.source, 0, where,
                       std::string("counts ") + ToString(named) + " positive, and law_sense (qcar sim --sense " +
                           role + "=...) declares " + ToString(*declared) +
                           "; a declared sense is for a file that names none");
    }
  };
  if (reference.file.empty() && !reference.model) {
    rig.source = "inline";
    rig.sense = reference.sense;
    rig.sense_from = "inline";
    check_declared(rig.sense, field + ".sense");
    rig.input_unit = role == "damper" ? "m/s" : "m";
    rig.law = ForceLaw(reference.coefficients_si, reference.lower, reference.upper, field);
  } else {
    ComponentModel component;
    const std::string name_of_law = reference.model ? reference.label : reference.file;
    if (reference.model) {
      component = *reference.model;
    } else if (IsBuiltin(reference.file)) {
      const std::string name = reference.file.substr(std::char_traits<char>::length(kBuiltinPrefix));
      component = ComponentModelFromJson(ParseJsonStrictly(BuiltinFile(name), reference.file), reference.file);
    } else {
      component = ReadComponentModel(reference.file);
    }
    // A version-2 model (qcar identify) adds effects to its polynomial; they
    // travel with the law and the simulator runs them (model/law_effects.h).
    rig.effects = component.effects;
    rig.schedule = component.schedule;
    rig.joint = component.joint;
    const Dimension expected = role == "damper" ? Dimension::kVelocity : Dimension::kLength;
    const Unit input = ParseUnit(component.input.unit, name_of_law + ": input.unit");
    const Unit output = ParseUnit(component.output.unit, name_of_law + ": output.unit");
    if (input.dimension != expected) {
      throw InputError(name_of_law, 0, "input.unit",
                       "a " + role + " law needs an input in " + SiSymbol(expected) +
                           " (or a unit of the same dimension), got '" + component.input.unit + "'");
    }
    if (output.dimension != Dimension::kForce) {
      throw InputError(name_of_law, 0, "output.unit",
                       "a " + role + " law needs a force output, got '" + component.output.unit + "'");
    }
    rig.source = name_of_law;
    std::optional<Sense> named;
    try {
      named = ParseSense(component.input.convention, name_of_law + ": input.convention");
    } catch (const InputError&) {
    }
    if (named) {
      check_declared(*named, "input.convention");
      rig.sense = *named;
    } else {
      if (declared) {
        rig.sense = *declared;
        rig.sense_from = "declared";
      } else if (role == "damper") {
        throw InputError(name_of_law, 0, "input.convention",
                         "'" + component.input.convention +
                             "' does not name one sense ('compression' or 'extension' positive), and a damper "
                             "law must have one: declare the sense in which the file's velocity is positive "
                             "with qcar sim --sense damper=compression or --sense damper=extension (a vehicle "
                             "file: \"law_sense\" in its damper object)");
      } else {
        rig.sense = Sense::kCompression;
        rig.sense_from = "assumed";
        rig.note = name_of_law + ": input.convention '" + component.input.convention +
                   "' names no sense; taken as compression positive (declare it with qcar sim --sense " + role +
                   "=compression|extension)";
      }
    }
    rig.input_unit = component.input.unit;
    rig.input_to_si = input.to_si;
    rig.law = ForceLaw(component.coefficients_si, component.domain_si[0], component.domain_si[1],
                       name_of_law + ": coefficients_si");
    if (component.coefficient_schedule) {
      // The file's coefficients are the intercepts at s = 0; the law is held
      // at the middle of the schedule's domain (ComponentLaws::law_slope).
      rig.law_slope = ForceLaw(component.coefficient_schedule->slopes_si, component.domain_si[0],
                               component.domain_si[1], name_of_law + ": coefficient_schedule.slopes_si");
      rig.schedule_reference = 0.5 * (component.schedule->domain[0] + component.schedule->domain[1]);
      rig.law = rig.law.Plus(*rig.law_slope, rig.schedule_reference);
    }
  }
  if (role == "tire" && rig.sense != Sense::kCompression) {
    throw InputError(rig.source, 0, field, "a tire law must count compression positive");
  }
  if (rig.sense == Sense::kExtension) {
    rig.law = rig.law.Reversed();
    if (rig.law_slope) rig.law_slope = rig.law_slope->Reversed();
  }
  return rig;
}

// Operating point in compression coordinates, SI, from the spec (given in the
// law file's input unit and sense) or the default.
double OperatingPoint(const ScalingSpec& spec, const RigLaw& rig, bool is_damper) {
  if (spec.operating_point) {
    const double si = *spec.operating_point * rig.input_to_si;
    return rig.sense == Sense::kExtension ? -si : si;
  }
  if (!rig.law.bounded()) return 0.0;
  if (is_damper && rig.law.Contains(0.0)) return 0.0;
  return 0.5 * (rig.law.lower() + rig.law.upper());
}

ComponentLaws ResolveComponent(const ComponentSpec& spec, const std::string& role,
                               const VehicleDefinition& definition, double damper_force_at_rest) {
  const std::string field = role + ".scaling";
  const RigLaw rig = LoadLaw(spec.law, role, role + ".law", spec.law_sense);
  ComponentLaws out;
  out.role = role;
  out.source = rig.source;
  out.rig_sense = rig.sense;
  out.rig_sense_from = rig.sense_from;
  out.rig_input_unit = rig.input_unit;
  out.rig_input_to_si = rig.input_to_si;
  if (!rig.note.empty()) out.notes.push_back(rig.note);
  out.effects = rig.effects;
  out.schedule = rig.schedule;
  out.joint = rig.joint;
  const bool is_damper = role == "damper";

  switch (spec.scaling.method) {
    case ScalingSpec::Method::kNone:
      out.scaling = "none";
      break;
    case ScalingSpec::Method::kFactors:
      out.scaling = "factors";
      out.scale = {spec.scaling.force_scale, spec.scaling.input_scale};
      break;
    case ScalingSpec::Method::kSimilarity: {
      out.scaling = "similarity";
      const double x0 = OperatingPoint(spec.scaling, rig, is_damper);
      if (rig.law.bounded() && !rig.law.Contains(x0)) {
        throw InputError(definition.source, 0, field + ".operating_point",
                         "operating point " + FormatNumber(x0) + " (SI) lies outside the law's domain [" +
                             FormatNumber(rig.law.lower()) + ", " + FormatNumber(rig.law.upper()) + "] (SI) of " +
                             rig.source);
      }
      if (is_damper) {
        out.scale = SimilarityForRate(rig.law, x0, spec.scaling.rate, spec.scaling.input_scale,
                                      definition.source + ": " + field);
      } else {
        const double weight = role == "spring"
                                  ? definition.sprung_mass * definition.gravity - damper_force_at_rest
                                  : (definition.sprung_mass + definition.unsprung_mass) * definition.gravity;
        const double load = spec.scaling.load.value_or(weight);
        out.scale = SimilarityForLoadAndRate(rig.law, x0, load, spec.scaling.rate,
                                             definition.source + ": " + field);
      }
      break;
    }
  }
  out.law = rig.law.Scaled(out.scale.force, out.scale.input);
  if (rig.law_slope) {
    out.law_slope = rig.law_slope->Scaled(out.scale.force, out.scale.input);
    out.schedule_reference = rig.schedule_reference;
  }

  if (!out.effects.empty() && spec.scaling.method == ScalingSpec::Method::kSimilarity) {
    out.notes.push_back(rig.source + ": the similarity factors are computed from the polynomial part of the "
                        "law; its effects are scaled with the same factors");
  }
  if (spec.linear_fit) {
    const RigLaw linear = LoadLaw(*spec.linear_fit, role, role + ".linear_fit");
    if (linear.law.degree() > 1) {
      throw InputError(definition.source, 0, role + ".linear_fit",
                       linear.source + " has degree " + std::to_string(linear.law.degree()) +
                           "; a linear fit must have degree 1");
    }
    if (!linear.effects.empty() || linear.law_slope || linear.joint) {
      throw InputError(definition.source, 0, role + ".linear_fit",
                       linear.source + " has effects or scheduled coefficients; a linear fit must be a plain polynomial");
    }
    out.linear_fit = linear.law.Scaled(out.scale.force, out.scale.input);
    out.linear_fit_source = linear.source;
    out.has_linear_fit = true;
    if (!linear.note.empty()) out.notes.push_back(linear.note);
  } else if (out.law.degree() <= 1 && out.effects.empty() && !out.law_slope && !out.joint) {
    out.linear_fit = out.law;
    out.linear_fit_source = "the law itself (it is linear)";
    out.has_linear_fit = true;
  } else if (out.law.bounded()) {
    out.linear_fit = out.law.LeastSquaresLine();
    out.linear_fit_source = "least-squares line of " + out.source + " over its domain" +
                            (out.effects.empty() && !out.joint ? "" : " (its polynomial part; effects and joint term ignored)") +
                            (out.law_slope ? " at the middle of its schedule's domain" : "");
    out.has_linear_fit = true;
  }
  return out;
}

}  // namespace

std::vector<std::string> BuiltinFileNames() {
  std::vector<std::string> names;
  for (const auto& entry : kBuiltinFiles) names.emplace_back(entry.name);
  return names;
}

const std::string& BuiltinFile(const std::string& name) {
  static const std::vector<std::pair<std::string, std::string>> files = [] {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& entry : kBuiltinFiles) out.emplace_back(entry.name, entry.text);
    return out;
  }();
  for (const auto& [file_name, text] : files) {
    if (file_name == name) return text;
  }
  throw InputError(std::string(kBuiltinPrefix) + name, 0, "",
                   "no such built-in file (built in: " + Join(BuiltinFileNames()) + ")");
}

std::vector<std::string> PresetNames() { return {"light", "heavy"}; }

VehicleDefinition VehicleDefinitionFromJson(const json& value, const std::string& source,
                                            const std::string& base_dir) {
  ObjectReader reader(value, source, "");
  VehicleDefinition definition;
  definition.source = source;
  const std::string schema = reader.String("schema");
  if (schema != kVehicleSchema) {
    reader.Fail("schema", "expected \"" + std::string(kVehicleSchema) + "\", got \"" + schema + "\"");
  }
  const json& version = reader.Required("version");
  if (!version.is_number_integer() || version.get<int>() != kVehicleVersion) {
    reader.Fail("version", "unsupported version (this qcar reads version " +
                               std::to_string(kVehicleVersion) + ")");
  }
  definition.name = reader.String("name");
  if (const json* description = reader.Optional("description")) {
    definition.description = reader.AsString(*description, "description");
  }
  if (const json* sources = reader.Optional("sources")) {
    if (!sources->is_array()) reader.Fail("sources", "must be an array of strings");
    for (const json& s : *sources) definition.sources.push_back(reader.AsString(s, "sources"));
  }
  auto positive = [&](const std::string& key) {
    const double number = reader.Number(key);
    if (!(number > 0)) reader.Fail(key, "must be positive");
    return number;
  };
  definition.sprung_mass = positive("sprung_mass");
  definition.unsprung_mass = positive("unsprung_mass");
  definition.gravity = positive("gravity");
  definition.spring = ParseComponent(reader.Required("spring"), source, "spring", base_dir);
  definition.damper = ParseComponent(reader.Required("damper"), source, "damper", base_dir);
  definition.tire = ParseComponent(reader.Required("tire"), source, "tire", base_dir);
  reader.Finish();
  return definition;
}

VehicleDefinition LoadVehicleDefinition(const std::string& preset_or_path) {
  const auto presets = PresetNames();
  if (std::find(presets.begin(), presets.end(), preset_or_path) != presets.end()) {
    const std::string name = preset_or_path + ".json";
    const std::string source = std::string(kBuiltinPrefix) + name;
    return VehicleDefinitionFromJson(ParseJsonStrictly(BuiltinFile(name), source), source, kBuiltinPrefix);
  }
  std::error_code ignored;
  if (!std::filesystem::exists(std::filesystem::symlink_status(preset_or_path, ignored))) {
    std::string list;
    for (const std::string& preset : presets) list += (list.empty() ? "" : ", ") + preset;
    const std::string message =
        "neither a preset (" + list + ") nor a vehicle file" + DidYouMean(preset_or_path, presets);
    // A bare name ("lite") is a preset misspelt: a bad option value. A path
    // ("cars/lite.json") is a file that is not there: bad input.
    if (preset_or_path.find_first_of("/.") == std::string::npos) throw OptionValueError(preset_or_path, 0, "", message);
    throw InputError(preset_or_path, 0, "", message);
  }
  const json parsed = ParseJsonStrictly(ReadFile(preset_or_path, InputKind::kDocument), preset_or_path);
  const std::string base = std::filesystem::path(preset_or_path).parent_path().string();
  return VehicleDefinitionFromJson(parsed, preset_or_path, base);
}

void OverrideComponentLaw(ComponentSpec& component, const std::string& path) {
  component.law = LawReference{};
  component.law.file = path;
  component.linear_fit.reset();
  component.law_sense.reset();
}

void OverrideComponentLaw(ComponentSpec& component, const ComponentModel& model, const std::string& label) {
  component.law = LawReference{};
  component.law.model = std::make_shared<const ComponentModel>(model);
  component.law.label = label;
  component.linear_fit.reset();
  component.law_sense.reset();
}

namespace {

json LawJson(const LawReference& law) {
  if (law.model) return ToJson(*law.model);
  if (!law.file.empty()) {
    return IsBuiltin(law.file) ? law.file : std::filesystem::absolute(law.file).lexically_normal().string();
  }
  json inline_law = {{"coefficients_si", law.coefficients_si},
                     {"sense", law.sense == Sense::kCompression ? "compression" : "extension"}};
  if (law.lower != -ForceLaw::kUnbounded || law.upper != ForceLaw::kUnbounded) {
    inline_law["domain_si"] = {law.lower, law.upper};
  }
  return inline_law;
}

json ScalingJson(const ScalingSpec& spec, bool is_damper) {
  switch (spec.method) {
    case ScalingSpec::Method::kNone:
      return {{"method", "none"}};
    case ScalingSpec::Method::kFactors:
      return {{"method", "factors"}, {"force_scale", spec.force_scale}, {"input_scale", spec.input_scale}};
    case ScalingSpec::Method::kSimilarity:
      break;
  }
  json scaling = {{"method", "similarity"}, {"rate", spec.rate}};
  if (spec.operating_point) scaling["operating_point"] = *spec.operating_point;
  if (is_damper) scaling["input_scale"] = spec.input_scale;
  if (!is_damper && spec.load) scaling["load"] = *spec.load;
  return scaling;
}

json ComponentJson(const ComponentSpec& component, bool is_damper) {
  json out = {{"law", LawJson(component.law)}, {"scaling", ScalingJson(component.scaling, is_damper)}};
  if (component.linear_fit) out["linear_fit"] = LawJson(*component.linear_fit);
  if (component.law_sense) out["law_sense"] = ToString(*component.law_sense);
  return out;
}

}  // namespace

json VehicleDefinitionToJson(const VehicleDefinition& d) {
  return {{"schema", kVehicleSchema},
          {"version", kVehicleVersion},
          {"name", d.name},
          {"description", d.description},
          {"sources", d.sources},
          {"sprung_mass", d.sprung_mass},
          {"unsprung_mass", d.unsprung_mass},
          {"gravity", d.gravity},
          {"spring", ComponentJson(d.spring, false)},
          {"damper", ComponentJson(d.damper, true)},
          {"tire", ComponentJson(d.tire, false)}};
}

Vehicle ResolveVehicle(const VehicleDefinition& definition) {
  Vehicle vehicle;
  vehicle.source = definition.source;
  vehicle.name = definition.name;
  vehicle.description = definition.description;
  vehicle.sources = definition.sources;
  vehicle.sprung_mass = definition.sprung_mass;
  vehicle.unsprung_mass = definition.unsprung_mass;
  vehicle.gravity = definition.gravity;
  // The damper first: its force at rest (a gas-charged damper pushes out) is
  // part of what holds the body up, so the spring's static load depends on it.
  vehicle.damper = ResolveComponent(definition.damper, "damper", definition, 0.0);
  vehicle.spring = ResolveComponent(definition.spring, "spring", definition, vehicle.damper.law(0.0));
  vehicle.tire = ResolveComponent(definition.tire, "tire", definition, 0.0);
  return vehicle;
}

}  // namespace qcar::model
