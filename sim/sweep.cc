#include "sim/sweep.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/strict_json.h"
#include "sim/default_step.h"

namespace qcar::sim {
namespace {

using nlohmann::json;

// What SweepBuilder keeps for reuse; runs hold their own references, so a
// clear only costs a rebuild. Bounded because a sweep over a continuous
// parameter makes a new vehicle (or road) for every run.
constexpr std::size_t kCachedVehicles = 256, kCachedRoads = 64;

constexpr const char* kSchema = "qcar.sweep";
constexpr int kVersion = 1;

[[noreturn]] void Fail(const std::string& file, const std::string& field, const std::string& message) {
  throw model::InputError(file, 0, field, message);
}


bool IsRole(const std::string& s) { return s == "spring" || s == "damper" || s == "tire"; }

// "spring.rate" -> {"spring", "rate"}; "road.speed" -> {"road", "speed"}.
std::pair<std::string, std::string> Split(const std::string& path) {
  const std::size_t dot = path.find('.');
  if (dot == std::string::npos) return {path, ""};
  return {path.substr(0, dot), path.substr(dot + 1)};
}

// coefficient[k] -> k, or -1.
int CoefficientIndex(const std::string& leaf) {
  if (leaf.rfind("coefficient[", 0) != 0 || leaf.back() != ']') return -1;
  const std::string digits = leaf.substr(12, leaf.size() - 13);
  if (digits.empty() || digits.size() > 2 || !std::all_of(digits.begin(), digits.end(), ::isdigit)) return -1;
  const int k = std::stoi(digits);
  return k <= model::kMaxLawDegree ? k : -1;
}

// The road spec's kind and key=value pairs, in order.
struct RoadSpec {
  std::string kind;
  std::vector<std::pair<std::string, std::string>> pairs;
  static RoadSpec Parse(const std::string& spec) {
    RoadSpec r;
    const std::size_t colon = spec.find(':');
    r.kind = spec.substr(0, colon);
    if (colon == std::string::npos) return r;
    std::stringstream stream(spec.substr(colon + 1));
    std::string item;
    while (std::getline(stream, item, ',')) {
      const std::size_t eq = item.find('=');
      r.pairs.emplace_back(item.substr(0, eq), eq == std::string::npos ? "" : item.substr(eq + 1));
    }
    return r;
  }
  void Set(const std::string& key, const std::string& value) {
    for (auto& [k, v] : pairs) {
      if (k == key) {
        v = value;
        return;
      }
    }
    pairs.emplace_back(key, value);
  }
  std::string Text() const {
    std::string text = kind + ":";
    for (std::size_t i = 0; i < pairs.size(); ++i) text += (i ? "," : "") + pairs[i].first + "=" + pairs[i].second;
    return text;
  }
};

bool IsTextParameter(const std::string& path) { return path == "road.class" || path == "road.shape"; }

// Parameters that only make sense positive: masses, rates and scales, the
// run's length and step. Checked on the spec's values and ranges, so that a
// zero dt is an error naming its field, not a silent "choose dt".
bool MustBePositive(const std::string& path) {
  const auto [head, leaf] = Split(path);
  if (head == "sprung_mass" || head == "unsprung_mass" || head == "t_end" || head == "dt") return true;
  return IsRole(head) && (leaf == "rate" || leaf == "rate_scale" || leaf == "force_scale" || leaf == "input_scale");
}

double Number(const json& j, const std::string& file, const std::string& field) {
  if (!j.is_number()) Fail(file, field, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) Fail(file, field, "expected a finite number");
  return v;
}

void CheckFields(const json& j, const std::string& file, const std::string& prefix,
                 const std::set<std::string>& required, const std::set<std::string>& optional) {
  if (!j.is_object()) Fail(file, prefix.empty() ? "(top level)" : prefix, "expected a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (!required.count(key) && !optional.count(key)) {
      Fail(file, prefix.empty() ? key : prefix + "." + key, "unknown field");
    }
  }
  for (const std::string& key : required) {
    if (!j.contains(key)) Fail(file, prefix.empty() ? key : prefix + "." + key, "missing field");
  }
}

// Applies one parameter to the definition, the laws or the run; `stage`
// selects which of the three this call handles.
enum class Stage { kDefinition, kLaws, kRun };

Stage StageOf(const std::string& path) {
  const auto [head, leaf] = Split(path);
  if (head == "sprung_mass" || head == "unsprung_mass" || head == "gravity") return Stage::kDefinition;
  if (IsRole(head) && (leaf == "rate" || leaf == "rate_scale")) return Stage::kDefinition;
  if (IsRole(head)) return Stage::kLaws;
  return Stage::kRun;
}

model::ComponentSpec& ComponentOf(model::VehicleDefinition& d, const std::string& role) {
  return role == "spring" ? d.spring : role == "damper" ? d.damper : d.tire;
}
model::ComponentLaws& ComponentOf(model::Vehicle& v, const std::string& role) {
  return role == "spring" ? v.spring : role == "damper" ? v.damper : v.tire;
}

// Checks a path against the spec's base vehicle and road; "" when fine, else why.
std::string CheckPath(const std::string& path, const model::VehicleDefinition& vehicle, const std::string& road) {
  const auto [head, leaf] = Split(path);
  if (leaf.empty()) {
    if (head == "sprung_mass" || head == "unsprung_mass" || head == "gravity" || head == "t_end" || head == "dt") {
      return "";
    }
  } else if (IsRole(head)) {
    if (leaf == "rate" || leaf == "rate_scale") {
      const model::ComponentSpec& c = ComponentOf(const_cast<model::VehicleDefinition&>(vehicle), head);
      if (c.scaling.method != model::ScalingSpec::Method::kSimilarity) {
        return "'" + path + "' needs the " + head + " to use similarity scaling in the vehicle file";
      }
      return "";
    }
    if (leaf == "force_scale" || leaf == "input_scale" || CoefficientIndex(leaf) >= 0) return "";
  } else if (head == "road") {
    const RoadSpec r = RoadSpec::Parse(road);
    for (const auto& [k, v] : r.pairs) {
      if (k == leaf) return "";
    }
    // Optional keys the base road leaves at their defaults.
    static const std::map<std::string, std::set<std::string>> optional = {
        {"step", {"rise", "start"}},
        {"bump", {"shape", "speed", "start"}},
        {"iso8608", {"seed", "length"}},
        {"file", {"speed"}}};
    const auto it = optional.find(r.kind);
    if (it != optional.end() && it->second.count(leaf)) return "";
    return "the base road '" + road + "' has no key '" + leaf + "'";
  }
  return "unknown parameter path '" + path +
         "' (known: sprung_mass, unsprung_mass, gravity, t_end, dt, road.KEY, and for spring, damper, tire: "
         ".rate, .rate_scale, .force_scale, .input_scale, .coefficient[k])";
}

// The run count: the product of the grid axes' sizes, or the sample count,
// with every multiplication checked (4 axes of 65536 values would wrap a
// 64-bit count to 0).
std::int64_t CountRuns(const SweepSpec& spec, const std::string& path) {
  if (spec.sampling == SamplingMethod::kList) {
    const std::int64_t n = spec.axes.front().GridSize();
    for (std::size_t i = 0; i < spec.axes.size(); ++i) {
      if (spec.axes[i].GridSize() != n) {
        Fail(path, "axes[" + std::to_string(i) + "].values",
             "list sampling needs every axis to list as many values (" + std::to_string(n) + " in axes[0], " +
                 std::to_string(spec.axes[i].GridSize()) + " here)");
      }
    }
    return n;
  }
  if (spec.sampling != SamplingMethod::kGrid) return spec.samples;
  std::int64_t n = 1;
  std::string product;
  for (const SweepAxis& a : spec.axes) {
    product += (product.empty() ? "" : " x ") + std::to_string(a.GridSize());
    if (__builtin_mul_overflow(n, a.GridSize(), &n)) {
      Fail(path, "axes", "the grid has more runs than a 64-bit count holds (" + product + " ...)");
    }
  }
  return n;
}

// Counter-based random numbers: draw k of stream s on axis a is a SplitMix64
// hash of (seed, a, s, k), so any run's draws are computed without the
// runs before it. SplitMix64 (Steele, Lea and Flood 2014) is the finalizer
// java.util.SplittableRandom uses; each input bit changes every output bit.
constexpr std::uint64_t kRandomStream = 0, kJitterStream = 1, kPermutationStream = 2;

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class CounterDraws {
 public:
  CounterDraws(std::uint64_t seed, std::size_t axis)
      : key_(SplitMix64(SplitMix64(seed) ^ (0x632be59bd9b4e019ULL * (static_cast<std::uint64_t>(axis) + 1)))) {}

  std::uint64_t Bits(std::uint64_t stream, std::uint64_t k) const {
    return SplitMix64(SplitMix64(key_ ^ stream) ^ k);
  }
  // [0, 1) with 53 random bits.
  double Uniform(std::uint64_t stream, std::uint64_t k) const {
    return static_cast<double>(Bits(stream, k) >> 11) * 0x1.0p-53;
  }

  // A keyed permutation of [0, n) at i: a balanced Feistel network on the
  // smallest even number of bits covering n (a bijection of [0, 2^bits)
  // whatever the round function), walked along its cycle until it lands
  // below n, which restricts it to a bijection of [0, n). The domain is
  // under 4 n, so the walk takes under 4 rounds of the network on average.
  std::uint64_t Permute(std::uint64_t i, std::uint64_t n) const {
    if (n <= 1) return 0;
    int half = 1;
    while (half < 32 && (std::uint64_t{1} << (2 * half)) < n) ++half;
    const std::uint64_t mask = (std::uint64_t{1} << half) - 1;
    std::uint64_t x = i;
    do {
      std::uint64_t left = x >> half, right = x & mask;
      for (std::uint64_t round = 0; round < 6; ++round) {
        const std::uint64_t mixed = left ^ (Bits(kPermutationStream + round, right) & mask);
        left = right;
        right = mixed;
      }
      x = (left << half) | right;
    } while (x >= n);
    return x;
  }

 private:
  std::uint64_t key_;
};

}  // namespace

std::string ParameterUnit(const std::string& path) {
  const auto [head, leaf] = Split(path);
  if (head == "sprung_mass" || head == "unsprung_mass") return "kg";
  if (head == "gravity") return "m/s^2";
  if (head == "t_end" || head == "dt") return "s";
  if (IsRole(head)) {
    if (leaf == "rate") return head == "damper" ? "N*s/m" : "N/m";
    if (const int k = CoefficientIndex(leaf); k >= 0) {
      const std::string input = head == "damper" ? "(m/s)" : "m";
      return k == 0 ? "N" : "N/" + input + (k == 1 ? "" : "^" + std::to_string(k));
    }
    return "1";
  }
  if (head == "road") {
    if (leaf == "amplitude" || leaf == "height" || leaf == "length") return "m";
    if (leaf == "frequency") return "Hz";
    if (leaf == "speed") return "m/s";
    if (leaf == "rise") return "s";
    if (leaf == "start") return "s or m";
    if (leaf == "class" || leaf == "shape") return "-";
    return "1";
  }
  return "1";
}

std::int64_t SweepAxis::GridSize() const {
  return has_range ? count : static_cast<std::int64_t>(values.size());
}

SweepValue SweepAxis::GridValue(std::int64_t k) const {
  if (!has_range) return values[static_cast<std::size_t>(k)];
  const double f = count == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(count - 1);
  return log_spacing ? lower * std::pow(upper / lower, f) : lower + f * (upper - lower);
}

SweepValue SweepAxis::SampleValue(double u) const {
  if (!has_range) {
    const auto k = std::min(values.size() - 1, static_cast<std::size_t>(u * static_cast<double>(values.size())));
    return values[k];
  }
  return log_spacing ? lower * std::pow(upper / lower, u) : lower + u * (upper - lower);
}

SweepSpec ParseSweepSpec(const std::string& text, const std::string& path, std::int64_t max_steps) {
  SweepSpec spec;
  spec.source = path;
  spec.sha256 = model::Sha256Hex(text);
  json j = model::ParseJsonStrictly(text, path);
  CheckFields(j, path, "", {"schema", "version", "vehicle", "road", "t_end", "axes"},
              {"model", "extrapolate", "dt", "sampling", "metrics", "divergence_limit", "description", "assume_si"});
  if (j["schema"] != kSchema) Fail(path, "schema", std::string("expected \"") + kSchema + "\"");
  if (j["version"] != kVersion) Fail(path, "version", "expected 1");
  if (!j["vehicle"].is_string() && !j["vehicle"].is_object()) {
    Fail(path, "vehicle", "expected a preset name, a vehicle file path or a vehicle object");
  }
  try {
    if (j["vehicle"].is_object()) {  // inline: its law files are relative to the spec
      spec.vehicle = model::VehicleDefinitionFromJson(j["vehicle"], path + ": vehicle",
                                                      std::filesystem::path(path).parent_path().string());
    } else {
      std::string vehicle = j["vehicle"].get<std::string>();
      const auto presets = model::PresetNames();
      if (std::find(presets.begin(), presets.end(), vehicle) == presets.end() &&
          std::filesystem::path(vehicle).is_relative()) {
        vehicle = (std::filesystem::path(path).parent_path() / vehicle).string();
      }
      spec.vehicle = model::LoadVehicleDefinition(vehicle);
    }
    // Reads the component model files (their effects included) once, so a
    // broken file stops the sweep here (exit 2, naming the file and field)
    // rather than failing every run.
    // A sweep has no schedule input: a scheduled law is refused here, naming
    // its file, rather than by every run.
    const model::Vehicle vehicle = model::ResolveVehicle(spec.vehicle);
    for (const model::ComponentLaws* c : {&vehicle.spring, &vehicle.damper, &vehicle.tire}) {
      if (!c->schedule) continue;
      throw model::InputError(c->source, 0, c->law_slope ? "coefficient_schedule" : "schedule",
                              "the " + c->role + " law is scheduled by the " + c->schedule->role +
                                  ", and qcar sweep takes no schedule (run it with qcar sim --schedule)");
    }
    // Nor does the batched engine run a damper's acceleration term (an
    // inertance, model/law_effects.h): refused, never run without it.
    for (std::size_t i = 0; i < vehicle.damper.effects.size(); ++i) {
      if (vehicle.damper.effects[i].type != "rate_dependence") continue;
      throw model::InputError(vehicle.damper.source, 0, "effects[" + std::to_string(i) + "].type",
                              "rate_dependence on the damper's velocity is an inertance (a force proportional to "
                              "the relative acceleration), which qcar sweep's batched engine does not run (qcar "
                              "sim runs it)");
    }
  } catch (const model::InputError& e) {
    Fail(path, "vehicle", e.what());
  }
  try {
    if (j.contains("model")) spec.model = ParseModelKind(j["model"].get<std::string>(), "model");
    if (j.contains("extrapolate")) {
      spec.extrapolation = model::ParseExtrapolation(j["extrapolate"].get<std::string>(), "extrapolate");
    }
  } catch (const model::InputError& e) {
    Fail(path, e.field(), e.what());
  } catch (const json::exception&) {
    Fail(path, "model", "expected text");
  }
  if (!j["road"].is_string()) Fail(path, "road", "expected a road spec (qcar sim --road syntax)");
  spec.road = j["road"].get<std::string>();
  spec.t_end = Number(j["t_end"], path, "t_end");
  if (!(spec.t_end > 0)) Fail(path, "t_end", "must be positive (s)");
  if (j.contains("dt")) {
    spec.dt = Number(j["dt"], path, "dt");
    if (!(spec.dt > 0) || spec.dt > spec.t_end) Fail(path, "dt", "must be positive and at most t_end (s)");
  }
  if (spec.dt > 0) {
    try {
      (void)ChooseStepGrid(spec.t_end, spec.dt, max_steps);
    } catch (const model::InputError& e) {
      Fail(path, "t_end", e.what());
    }
  }
  if (j.contains("divergence_limit")) {
    spec.divergence_limit = Number(j["divergence_limit"], path, "divergence_limit");
    if (!(spec.divergence_limit > 0)) Fail(path, "divergence_limit", "must be positive (m)");
  }
  if (j.contains("assume_si")) {
    if (!j["assume_si"].is_boolean()) Fail(path, "assume_si", "expected true or false");
    spec.road_csv.assume_si = j["assume_si"].get<bool>();
  }
  try {
    (void)Road::Parse(spec.road, spec.t_end, spec.road_csv);
  } catch (const model::InputError& e) {
    // The spec, not the command line, says how its road file is read.
    std::string message = e.what();
    const std::string option = "--assume-si";
    if (const std::size_t at = message.find(option); at != std::string::npos) {
      message.replace(at, option.size(), "\"assume_si\": true in the spec");
    }
    Fail(path, "road", message);
  }

  if (j.contains("sampling")) {
    const json& s = j["sampling"];
    CheckFields(s, path, "sampling", {"method"}, {"samples", "seed"});
    const std::string method = s["method"].is_string() ? s["method"].get<std::string>() : "";
    if (method == "grid") {
      spec.sampling = SamplingMethod::kGrid;
      if (s.contains("samples")) Fail(path, "sampling.samples", "a grid has no sample count (give each axis's count)");
    } else if (method == "lhs" || method == "random") {
      spec.sampling = method == "lhs" ? SamplingMethod::kLatinHypercube : SamplingMethod::kRandom;
      if (!s.contains("samples") || !s["samples"].is_number_integer() || s["samples"].get<std::int64_t>() < 1) {
        Fail(path, "sampling.samples", "expected a positive integer");
      }
      spec.samples = s["samples"].get<std::int64_t>();
      if (s.contains("seed")) {
        if (!s["seed"].is_number_unsigned()) Fail(path, "sampling.seed", "expected a non-negative integer");
        spec.seed = s["seed"].get<std::uint64_t>();
      }
    } else if (method == "list") {
      spec.sampling = SamplingMethod::kList;
      if (s.contains("samples")) Fail(path, "sampling.samples", "a list has no sample count (its values are the runs)");
    } else {
      Fail(path, "sampling.method", "expected \"grid\", \"lhs\", \"random\" or \"list\"");
    }
  }

  if (!j["axes"].is_array() || j["axes"].empty()) Fail(path, "axes", "expected a non-empty array of axes");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < j["axes"].size(); ++i) {
    const json& a = j["axes"][i];
    const std::string field = "axes[" + std::to_string(i) + "]";
    CheckFields(a, path, field, {"parameter"}, {"values", "range", "count", "spacing"});
    if (!a["parameter"].is_string()) Fail(path, field + ".parameter", "expected a parameter path");
    SweepAxis axis;
    axis.parameter = a["parameter"].get<std::string>();
    if (const std::string why = CheckPath(axis.parameter, spec.vehicle, spec.road); !why.empty()) {
      Fail(path, field + ".parameter", why);
    }
    if (!seen.insert(axis.parameter).second) Fail(path, field + ".parameter", "'" + axis.parameter + "' swept twice");
    const bool is_text = IsTextParameter(axis.parameter);
    if (a.contains("values") == a.contains("range")) Fail(path, field, "give exactly one of \"values\" and \"range\"");
    if (a.contains("spacing")) {
      const std::string spacing = a["spacing"].is_string() ? a["spacing"].get<std::string>() : "";
      if (spacing != "linear" && spacing != "log") Fail(path, field + ".spacing", "expected \"linear\" or \"log\"");
      axis.log_spacing = spacing == "log";
    }
    if (a.contains("values")) {
      const json& v = a["values"];
      if (!v.is_array() || v.empty()) Fail(path, field + ".values", "empty axis: expected a non-empty array");
      if (a.contains("count")) Fail(path, field + ".count", "a count goes with a range, not with values");
      for (std::size_t k = 0; k < v.size(); ++k) {
        const std::string vf = field + ".values[" + std::to_string(k) + "]";
        if (is_text) {
          if (!v[k].is_string()) Fail(path, vf, "expected text (e.g. an ISO 8608 class letter)");
          axis.values.emplace_back(v[k].get<std::string>());
        } else {
          const double x = Number(v[k], path, vf);
          if (MustBePositive(axis.parameter) && !(x > 0)) Fail(path, vf, "'" + axis.parameter + "' must be positive");
          axis.values.emplace_back(x);
        }
      }
    } else {
      if (is_text) Fail(path, field + ".range", "'" + axis.parameter + "' takes listed values, not a range");
      const json& r = a["range"];
      if (!r.is_array() || r.size() != 2) Fail(path, field + ".range", "expected [lower, upper]");
      axis.has_range = true;
      axis.lower = Number(r[0], path, field + ".range[0]");
      axis.upper = Number(r[1], path, field + ".range[1]");
      if (!(axis.lower <= axis.upper)) Fail(path, field + ".range", "bad range: lower exceeds upper");
      if (axis.log_spacing && !(axis.lower > 0)) Fail(path, field + ".range", "bad range: log spacing needs lower > 0");
      if (MustBePositive(axis.parameter) && !(axis.lower > 0)) {
        Fail(path, field + ".range[0]", "'" + axis.parameter + "' must be positive");
      }
      if (spec.sampling == SamplingMethod::kList) {
        Fail(path, field + ".range", "list sampling takes listed values, not a range");
      } else if (spec.sampling == SamplingMethod::kGrid) {
        if (!a.contains("count") || !a["count"].is_number_integer() || a["count"].get<std::int64_t>() < 1) {
          Fail(path, field + ".count", "a grid range needs a positive integer count");
        }
        axis.count = a["count"].get<std::int64_t>();
        if (axis.count == 1 && axis.lower != axis.upper) Fail(path, field + ".count", "count 1 needs lower == upper");
      } else if (a.contains("count")) {
        Fail(path, field + ".count", "lhs/random sampling takes no count (the sampling's samples sets the runs)");
      }
    }
    spec.axes.push_back(std::move(axis));
  }

  if (j.contains("metrics")) {
    const json& m = j["metrics"];
    if (!m.is_array() || m.empty()) Fail(path, "metrics", "expected a non-empty array of metric names");
    for (std::size_t k = 0; k < m.size(); ++k) {
      const std::string mf = "metrics[" + std::to_string(k) + "]";
      const MetricDefinition* d = m[k].is_string() ? FindMetric(m[k].get<std::string>()) : nullptr;
      if (d == nullptr) {
        std::string known;
        for (const MetricDefinition& def : MetricDefinitions()) known += (known.empty() ? "" : ", ") + std::string(def.key);
        Fail(path, mf, "unknown metric (known: " + known + ")");
      }
      spec.metrics.push_back(d);
    }
  } else {
    for (const MetricDefinition& d : MetricDefinitions()) spec.metrics.push_back(&d);
  }
  spec.runs = CountRuns(spec, path);
  return spec;
}

std::vector<SweepValue> SweepPoint(const SweepSpec& spec, std::int64_t run) {
  std::vector<SweepValue> point(spec.axes.size());
  if (spec.sampling == SamplingMethod::kList) {
    for (std::size_t a = 0; a < spec.axes.size(); ++a) point[a] = spec.axes[a].values[static_cast<std::size_t>(run)];
    return point;
  }
  if (spec.sampling == SamplingMethod::kGrid) {
    std::int64_t rest = run;
    for (std::size_t a = spec.axes.size(); a-- > 0;) {  // last axis varies fastest
      const std::int64_t size = spec.axes[a].GridSize();
      point[a] = spec.axes[a].GridValue(rest % size);
      rest /= size;
    }
    return point;
  }
  const auto n = static_cast<std::uint64_t>(spec.samples);
  const auto i = static_cast<std::uint64_t>(run);
  for (std::size_t a = 0; a < spec.axes.size(); ++a) {
    const CounterDraws draws(spec.seed, a);
    // u in [0, 1): stratified under lhs (stratum order permuted per axis).
    const double u = spec.sampling == SamplingMethod::kLatinHypercube
                         ? (static_cast<double>(draws.Permute(i, n)) + draws.Uniform(kJitterStream, i)) /
                               static_cast<double>(n)
                         : draws.Uniform(kRandomStream, i);
    point[a] = spec.axes[a].SampleValue(std::min(u, std::nextafter(1.0, 0.0)));
  }
  return point;
}

std::string FormatSweepValue(const SweepValue& value) {
  if (const auto* text = std::get_if<std::string>(&value)) return *text;
  // The shortest text that reads back as the same double.
  char buffer[40];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, std::get<double>(value));
  return std::string(buffer, result.ptr);
}

SweepBuilder::SweepBuilder(const SweepSpec& spec, std::int64_t max_steps) : spec_(spec), max_steps_(max_steps) {}

SweepBuilder::Run SweepBuilder::Build(const std::vector<SweepValue>& values) {
  // Definition-level parameters pick (and cache) a resolved vehicle.
  model::VehicleDefinition definition = spec_.vehicle;
  std::string vehicle_key;
  double t_end = spec_.t_end, dt = spec_.dt;
  RoadSpec road = RoadSpec::Parse(spec_.road);
  for (std::size_t a = 0; a < spec_.axes.size(); ++a) {
    const std::string& path = spec_.axes[a].parameter;
    const auto [head, leaf] = Split(path);
    const SweepValue& v = values[a];
    const double x = std::holds_alternative<double>(v) ? std::get<double>(v) : 0.0;
    switch (StageOf(path)) {
      case Stage::kDefinition:
        vehicle_key += path + "=" + FormatSweepValue(v) + ";";
        if (head == "sprung_mass") definition.sprung_mass = x;
        else if (head == "unsprung_mass") definition.unsprung_mass = x;
        else if (head == "gravity") definition.gravity = x;
        else if (leaf == "rate") ComponentOf(definition, head).scaling.rate = x;
        else ComponentOf(definition, head).scaling.rate *= x;  // rate_scale
        break;
      case Stage::kLaws: break;
      case Stage::kRun:
        if (head == "t_end") t_end = x;
        else if (head == "dt") dt = x;
        else road.Set(leaf, FormatSweepValue(v));
        break;
    }
  }
  if (!(definition.sprung_mass > 0) || !(definition.unsprung_mass > 0)) {
    throw model::InputError("", 0, "", "masses must be positive");
  }
  if (vehicles_.size() >= kCachedVehicles && !vehicles_.count(vehicle_key)) vehicles_.clear();
  auto& vehicle = vehicles_[vehicle_key];
  if (!vehicle) vehicle = std::make_shared<const model::Vehicle>(model::ResolveVehicle(definition));
  model::Vehicle car = *vehicle;
  for (std::size_t a = 0; a < spec_.axes.size(); ++a) {
    const std::string& path = spec_.axes[a].parameter;
    if (StageOf(path) != Stage::kLaws) continue;
    const auto [head, leaf] = Split(path);
    const double x = std::get<double>(values[a]);
    model::ComponentLaws& c = ComponentOf(car, head);
    if (leaf == "force_scale" || leaf == "input_scale") {
      if (!(x > 0)) throw model::InputError("", 0, path, "a scale must be positive");
      const double force = leaf == "force_scale" ? x : 1.0, input = leaf == "input_scale" ? x : 1.0;
      c.law = c.law.Scaled(force, input);
      if (c.has_linear_fit) c.linear_fit = c.linear_fit.Scaled(force, input);
    } else {
      const int k = CoefficientIndex(leaf);
      std::vector<double> coefficients(c.law.coefficients().begin(),
                                       c.law.coefficients().begin() + std::max(k, c.law.degree()) + 1);
      coefficients[static_cast<std::size_t>(k)] = x;
      c.law = model::ForceLaw(coefficients, c.law.lower(), c.law.upper(), path);
    }
  }
  if (!(t_end > 0)) throw model::InputError("", 0, "t_end", "must be positive");
  Run run;
  run.setup = BuildQuarterCar(car, spec_.model, spec_.extrapolation);
  const std::string road_text = road.Text();
  const std::string road_key = road_text + "|" + FormatSweepValue(t_end);
  if (roads_.size() >= kCachedRoads && !roads_.count(road_key)) roads_.clear();
  auto& shared = roads_[road_key];
  if (!shared) shared = std::make_shared<const Road>(Road::Parse(road_text, t_end, spec_.road_csv));
  run.road = shared;
  run.t_end = t_end;
  const double requested = dt > 0 ? dt : DefaultTimeStep(run.setup, *shared);
  if (!(requested <= t_end)) throw model::InputError("", 0, "dt", "must not exceed t_end");
  run.grid = ChooseStepGrid(t_end, requested, max_steps_);
  return run;
}

}  // namespace qcar::sim
