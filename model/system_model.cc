#include "model/system_model.h"

#include <algorithm>
#include <cmath>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/json_fields.h"
#include "model/output_file.h"
#include "model/units.h"

namespace qcar::model {
namespace {

using nlohmann::json;

constexpr const char* kEquation = "m y'' + F_d(y') + F_s(y) + effects(y, y', z) = b u + f0";
constexpr const char* kConventions =
    "y and u positive as measured; b > 0 when a positive input pushes y positive; F_s, F_d and the effects "
    "are restoring terms on the left of the equation, positive when they act against positive y (F_s) or "
    "y' (F_d, friction, hysteresis)";

json SignalJson(const SystemSignal& s) { return {{"name", s.name}, {"unit", s.unit}, {"si_unit", s.si_unit}}; }

json ParameterJson(const SystemParameter& p) {
  return {{"value", p.value}, {"unit", p.unit}, {"stderr", NumberOrNull(p.stderr)}, {"fixed", p.fixed}};
}

json CoefficientsJson(const std::vector<SystemParameter>& list) {
  json out = json::array();
  for (const SystemParameter& p : list) out.push_back(ParameterJson(p));
  return out;
}

json OscillatorJson(const OscillatorModel& o) {
  json effects = json::array();
  for (const EffectTerm& e : o.effects) effects.push_back(EffectTermToJson(e));
  return {{"equation", kEquation},
          {"equation_unit", o.equation_unit},
          {"mass", ParameterJson(o.mass)},
          {"gain", ParameterJson(o.gain)},
          {"offset", ParameterJson(o.offset)},
          {"spring", CoefficientsJson(o.spring)},
          {"damper", CoefficientsJson(o.damper)},
          {"effects", std::move(effects)}};
}

json RowsJson(const std::vector<std::array<int, 2>>& rows) {
  json out = json::array();
  for (const auto& [a, b] : rows) out.push_back(json::array({a, b}));
  return out;
}

// ---------------------------------------------------------------- reading

SystemSignal ReadSignal(const FieldReader& reader, const json& value, const std::string& path) {
  const json& object = reader.Object(value, path, {"name", "unit", "si_unit"});
  SystemSignal s;
  s.name = reader.String(object["name"], Member(path, "name"));
  s.unit = reader.String(object["unit"], Member(path, "unit"));
  s.si_unit = reader.String(object["si_unit"], Member(path, "si_unit"));
  const std::optional<Unit> unit = LookupUnit(s.unit);
  if (!unit) reader.Fail(Member(path, "unit"), "unknown unit '" + s.unit + "'");
  if (s.si_unit != SiSymbol(unit->dimension)) {
    reader.Fail(Member(path, "si_unit"), "the SI unit of '" + s.unit + "' is '" +
                                             std::string(SiSymbol(unit->dimension)) + "', found '" + s.si_unit + "'");
  }
  return s;
}

SystemParameter ReadParameter(const FieldReader& reader, const json& value, const std::string& path) {
  const json& object = reader.Object(value, path, {"value", "unit", "stderr", "fixed"});
  SystemParameter p;
  p.value = reader.Finite(object["value"], Member(path, "value"));
  p.unit = reader.String(object["unit"], Member(path, "unit"));
  p.stderr = reader.Statistic(object["stderr"], Member(path, "stderr"));
  if (!object["fixed"].is_boolean()) reader.Fail(Member(path, "fixed"), "expected true or false, found " + Describe(object["fixed"]));
  p.fixed = object["fixed"].get<bool>();
  return p;
}

std::vector<SystemParameter> ReadCoefficients(const FieldReader& reader, const json& value, const std::string& path) {
  const json& array = reader.Array(value, path);
  if (array.empty()) reader.Fail(path, "needs at least the linear coefficient");
  std::vector<SystemParameter> out;
  for (std::size_t i = 0; i < array.size(); ++i) out.push_back(ReadParameter(reader, array[i], Element(path, i)));
  return out;
}

OscillatorModel ReadOscillator(const FieldReader& reader, const json& value, const std::string& source) {
  const std::string path = "oscillator";
  const json& object =
      reader.Object(value, path, {"equation", "equation_unit", "mass", "gain", "offset", "spring", "damper", "effects"});
  OscillatorModel o;
  if (reader.String(object["equation"], Member(path, "equation")) != kEquation) {
    reader.Fail(Member(path, "equation"), std::string("expected \"") + kEquation + "\"");
  }
  o.equation_unit = reader.String(object["equation_unit"], Member(path, "equation_unit"));
  if (!LookupUnit(o.equation_unit)) reader.Fail(Member(path, "equation_unit"), "unknown unit '" + o.equation_unit + "'");
  o.mass = ReadParameter(reader, object["mass"], Member(path, "mass"));
  o.gain = ReadParameter(reader, object["gain"], Member(path, "gain"));
  o.offset = ReadParameter(reader, object["offset"], Member(path, "offset"));
  if (!(o.mass.value > 0)) reader.Fail(Member(path, "mass.value"), "the mass must be > 0");
  o.spring = ReadCoefficients(reader, object["spring"], Member(path, "spring"));
  o.damper = ReadCoefficients(reader, object["damper"], Member(path, "damper"));
  const json& effects = reader.Array(object["effects"], Member(path, "effects"));
  for (std::size_t i = 0; i < effects.size(); ++i) {
    o.effects.push_back(EffectTermFromJson(effects[i], source, Element(Member(path, "effects"), i)));
  }
  return o;
}

SimulationSettings ReadSimulation(const FieldReader& reader, const json& value) {
  const std::string path = "simulation";
  const json& object = reader.Object(value, path, {"method", "sample_rate_hz", "substeps", "input_hold"});
  SimulationSettings s;
  s.method = reader.String(object["method"], Member(path, "method"));
  if (s.method != "rk4") reader.Fail(Member(path, "method"), "expected \"rk4\", found \"" + s.method + "\"");
  s.sample_rate_hz = reader.Finite(object["sample_rate_hz"], Member(path, "sample_rate_hz"));
  if (!(s.sample_rate_hz > 0)) reader.Fail(Member(path, "sample_rate_hz"), "must be > 0");
  s.substeps = reader.Integer(object["substeps"], Member(path, "substeps"));
  if (s.substeps < 1 || s.substeps > 1000) reader.Fail(Member(path, "substeps"), "must be 1..1000");
  s.input_hold = reader.String(object["input_hold"], Member(path, "input_hold"));
  if (s.input_hold != "zoh" && s.input_hold != "linear" && s.input_hold != "cubic") {
    reader.Fail(Member(path, "input_hold"), "expected zoh, linear or cubic, found \"" + s.input_hold + "\"");
  }
  return s;
}

std::array<double, 2> ReadDomain(const FieldReader& reader, const json& value, const std::string& path) {
  const std::vector<double> d = reader.FiniteArray(value, path);
  reader.RequireSize(d.size(), 2, path, "[min, max]");
  if (d[0] > d[1]) reader.Fail(path, "min exceeds max");
  return {d[0], d[1]};
}

SystemFitInfo ReadFit(const FieldReader& reader, const json& value) {
  const std::string path = "fit";
  const json& object =
      reader.Object(value, path, {"criterion", "training_rows", "training_rmse", "select_rmse", "init_samples",
                                           "initial_states_si"});
  SystemFitInfo f;
  f.criterion = reader.String(object["criterion"], Member(path, "criterion"));
  const json& rows = reader.Array(object["training_rows"], Member(path, "training_rows"));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string row_path = Element(Member(path, "training_rows"), i);
    const json& pair = reader.Array(rows[i], row_path);
    reader.RequireSize(pair.size(), 2, row_path, "[first, end)");
    const int a = reader.NonNegativeInteger(pair[0], Element(row_path, 0));
    const int b = reader.NonNegativeInteger(pair[1], Element(row_path, 1));
    if (b <= a) reader.Fail(row_path, "empty range");
    f.training_rows.push_back({a, b});
  }
  f.training_rmse = reader.Statistic(object["training_rmse"], Member(path, "training_rmse"));
  f.select_rmse = reader.Statistic(object["select_rmse"], Member(path, "select_rmse"));
  f.init_samples = reader.NonNegativeInteger(object["init_samples"], Member(path, "init_samples"));
  const std::string states_path = Member(path, "initial_states_si");
  const json& states = reader.Array(object["initial_states_si"], states_path);
  if (!states.empty()) reader.RequireSize(states.size(), f.training_rows.size(), states_path, "one per training range");
  for (std::size_t i = 0; i < states.size(); ++i) {
    f.initial_states_si.push_back(reader.FiniteArray(states[i], Element(states_path, i)));
    if (f.initial_states_si.back().size() < 2) reader.Fail(Element(states_path, i), "expected y, y' and the effects' states");
  }
  return f;
}

}  // namespace

json ToJson(const SystemModel& m) {
  return {{"schema", kSystemModelSchema},
          {"version", kSystemModelVersion},
          {"structure", m.structure},
          {"conventions", kConventions},
          {"input", SignalJson(m.input)},
          {"output", SignalJson(m.output)},
          {"oscillator", OscillatorJson(m.oscillator)},
          {"simulation",
           {{"method", m.simulation.method},
            {"sample_rate_hz", m.simulation.sample_rate_hz},
            {"substeps", m.simulation.substeps},
            {"input_hold", m.simulation.input_hold}}},
          {"domain_si",
           {{"input", json::array({m.input_domain_si[0], m.input_domain_si[1]})},
            {"output", json::array({m.output_domain_si[0], m.output_domain_si[1]})}}},
          {"fit",
           {{"criterion", m.fit.criterion},
            {"training_rows", RowsJson(m.fit.training_rows)},
            {"training_rmse", NumberOrNull(m.fit.training_rmse)},
            {"select_rmse", NumberOrNull(m.fit.select_rmse)},
            {"init_samples", m.fit.init_samples},
            {"initial_states_si", m.fit.initial_states_si}}},
          {"units",
           {{"parameters", "SI, the unit beside each value; the equation's terms in oscillator.equation_unit"},
            {"spring", "spring[k-1] multiplies y^k: equation unit / output SI unit^k"},
            {"damper", "damper[k-1] multiplies y'^k: equation unit / (output SI unit / s)^k"},
            {"domain_si", "input and output SI units"},
            {"fit", "training_rmse, select_rmse in the output's unit as given (output.unit); initial_states_si per "
                    "training range: y (output SI unit), y' (output SI unit/s), then the effects' states (SI)"}}},
          {"provenance", ProvenanceToJson(m.provenance)}};
}

SystemModel SystemModelFromJson(const json& root, const std::string& source) {
  const FieldReader reader(source);
  if (!root.is_object()) reader.Fail("", "expected a JSON object at the top level, found " + Describe(root));
  if (!root.contains("schema")) reader.Fail("schema", std::string("missing required field (expected \"") + kSystemModelSchema + "\")");
  const std::string schema = reader.String(root["schema"], "schema");
  if (schema != kSystemModelSchema) {
    reader.Fail("schema", "not a system model: expected \"" + std::string(kSystemModelSchema) + "\", found \"" + schema + "\"");
  }
  if (!root.contains("version")) reader.Fail("version", "missing required field");
  const int version = reader.Integer(root["version"], "version");
  if (version != kSystemModelVersion) {
    reader.Fail("version", "unsupported schema version " + std::to_string(version) + " (this qcar reads version " +
                               std::to_string(kSystemModelVersion) + ")");
  }
  const json& object = reader.Object(root, "", {"schema", "version", "structure", "conventions", "input", "output",
                                                "oscillator", "simulation", "domain_si", "fit", "units", "provenance"});
  SystemModel m;
  m.structure = reader.String(object["structure"], "structure");
  if (m.structure != kOscillatorStructure) {
    reader.Fail("structure", "unknown structure \"" + m.structure + "\" (this qcar runs \"oscillator\")");
  }
  reader.String(object["conventions"], "conventions");
  m.input = ReadSignal(reader, object["input"], "input");
  m.output = ReadSignal(reader, object["output"], "output");
  m.oscillator = ReadOscillator(reader, object["oscillator"], source);
  m.simulation = ReadSimulation(reader, object["simulation"]);
  const json& domain = reader.Object(object["domain_si"], "domain_si", {"input", "output"});
  m.input_domain_si = ReadDomain(reader, domain["input"], "domain_si.input");
  m.output_domain_si = ReadDomain(reader, domain["output"], "domain_si.output");
  m.fit = ReadFit(reader, object["fit"]);
  if (!object["units"].is_object()) reader.Fail("units", "expected an object, found " + Describe(object["units"]));
  m.provenance = ProvenanceFromJson(object["provenance"], source);
  return m;
}

void WriteSystemModel(const std::string& path, const SystemModel& model, const OutputOptions& options) {
  const json document = ToJson(model);
  try {
    SystemModelFromJson(document, path);
  } catch (const InputError& error) {
    throw InputError(error.file(), 0, error.field(), "refusing to write an invalid model: " + BareMessage(error));
  }
  WriteOutputFile(path, document.dump(2, ' ', false, json::error_handler_t::replace) + "\n", options);
}

SystemModel ReadSystemModel(const std::string& path) {
  return SystemModelFromJson(ParseJsonStrictly(ReadFile(path, InputKind::kDocument), path), path);
}

}  // namespace qcar::model
