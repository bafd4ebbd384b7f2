#include "sim/road.h"
#include "sim/schedule_check.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <map>
#include <numbers>
#include <random>
#include <sstream>

#include "model/error.h"
#include "model/table.h"
#include "model/units.h"

namespace qcar::sim {
namespace {

constexpr const char* kField = "--road";
constexpr double kIsoReferenceFrequency = 0.1;  // n0, cycles/m
constexpr double kIsoLowestFrequency = 0.011;   // cycles/m (wavelength 90 m)
constexpr double kIsoHighestFrequency = 2.83;   // cycles/m (wavelength 0.35 m)
constexpr double kIsoSamplesPerShortestWave = 16;

[[noreturn]] void Fail(const std::string& spec, const std::string& message) {
  throw model::InputError("", 0, kField,
                          "'" + spec + "': " + message +
                              " (forms: sine:amplitude=A,frequency=F | step:height=H[,rise=T][,start=T0] | "
                              "bump:height=H,length=L[,shape=cosine|double-cosine][,speed=V][,start=X] | "
                              "iso8608:class=A..H,speed=V[,seed=S][,length=L] | file:PATH.csv[,speed=V])");
}

double ParseNumber(const std::string& spec, const std::string& key, const std::string& text) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value)) {
    Fail(spec, "'" + key + "' must be a number, got '" + text + "'");
  }
  return value;
}

// key=value pairs; every key must be consumed.
class Parameters {
 public:
  Parameters(const std::string& spec, const std::string& body) : spec_(spec) {
    std::stringstream stream(body);
    std::string item;
    while (std::getline(stream, item, ',')) {
      const std::size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0) Fail(spec, "expected key=value, got '" + item + "'");
      const std::string key = item.substr(0, eq);
      if (values_.count(key)) Fail(spec, "'" + key + "' given twice");
      values_[key] = item.substr(eq + 1);
    }
  }

  std::optional<std::string> Text(const std::string& key) {
    auto it = values_.find(key);
    if (it == values_.end()) return std::nullopt;
    std::string value = it->second;
    values_.erase(it);
    return value;
  }

  double Required(const std::string& key) {
    auto text = Text(key);
    if (!text) Fail(spec_, "missing '" + key + "'");
    return ParseNumber(spec_, key, *text);
  }

  double Optional(const std::string& key, double fallback) {
    auto text = Text(key);
    return text ? ParseNumber(spec_, key, *text) : fallback;
  }

  void Finish() const {
    if (!values_.empty()) Fail(spec_, "unknown parameter '" + values_.begin()->first + "'");
  }

 private:
  std::string spec_;
  std::map<std::string, std::string> values_;
};

std::string ParameterText(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void RequirePositive(const std::string& spec, const std::string& key, double value) {
  if (!(value > 0)) Fail(spec, "'" + key + "' must be positive");
}

// In-place iterative radix-2 FFT with the + sign (inverse, unnormalised).
void InverseFft(std::vector<std::complex<double>>& data) {
  const std::size_t n = data.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(data[i], data[j]);
  }
  for (std::size_t length = 2; length <= n; length <<= 1) {
    const double angle = 2 * std::numbers::pi / static_cast<double>(length);
    for (std::size_t start = 0; start < n; start += length) {
      for (std::size_t k = 0; k < length / 2; ++k) {
        const std::complex<double> w = std::polar(1.0, angle * static_cast<double>(k));
        const std::complex<double> even = data[start + k];
        const std::complex<double> odd = data[start + k + length / 2] * w;
        data[start + k] = even + odd;
        data[start + k + length / 2] = even - odd;
      }
    }
  }
}

double Uniform53(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

// The Catmull-Rom cell holding t: its four control heights and where t is
// in it (s in [0, 1)), shared by the height and its slope.
struct CatmullRomCell {
  double p0, p1, p2, p3, s, spacing;
};
CatmullRomCell CellAt(const SampledRoad& road, double t) {
  const std::size_t n = road.height.size();
  const double spacing = road.time[1] - road.time[0];
  double u = (t - road.time[0]) / spacing;
  if (road.period > 0) {
    const double cells = static_cast<double>(n);
    u = std::fmod(u, cells);
    if (u < 0) u += cells;
  }
  const double cell = std::floor(u);
  const auto at = [&](long i) {
    const long size = static_cast<long>(n);
    if (road.period > 0) return road.height[static_cast<std::size_t>(((i % size) + size) % size)];
    return road.height[static_cast<std::size_t>(std::clamp(i, 0L, size - 1))];
  };
  const long i = static_cast<long>(cell);
  return {at(i - 1), at(i), at(i + 1), at(i + 2), u - cell, spacing};
}

double CatmullRom(const SampledRoad& road, double t) {
  const auto [p0, p1, p2, p3, s, spacing] = CellAt(road, t);
  return p1 + 0.5 * s * (p2 - p0 + s * (2 * p0 - 5 * p1 + 4 * p2 - p3 + s * (3 * (p1 - p2) + p3 - p0)));
}

// d/dt of CatmullRom: the cubic's derivative in s over the spacing.
double CatmullRomSlope(const SampledRoad& road, double t) {
  const auto [p0, p1, p2, p3, s, spacing] = CellAt(road, t);
  const double a = p2 - p0, b = 2 * p0 - 5 * p1 + 4 * p2 - p3, c = 3 * (p1 - p2) + p3 - p0;
  return 0.5 * (a + s * (2 * b + s * 3 * c)) / spacing;
}

double Linear(const SampledRoad& road, double t) { return InterpolateHeld(road.time, road.height, t); }

struct Evaluate {
  double t;
  double operator()(const SineRoad& r) const {
    return r.amplitude * std::sin(2 * std::numbers::pi * r.frequency * t);
  }
  double operator()(const StepRoad& r) const {
    if (t < r.start) return 0.0;
    if (r.rise <= 0 || t >= r.start + r.rise) return r.height;
    const double s = (t - r.start) / r.rise;
    return r.height * s * s * s * (10 + s * (-15 + 6 * s));
  }
  double operator()(const BumpRoad& r) const {
    const double x = r.speed * t - r.start;
    const double total = r.double_cosine ? 2 * r.length : r.length;
    if (x <= 0 || x >= total) return 0.0;
    return 0.5 * r.height * (1 - std::cos(2 * std::numbers::pi * x / r.length));
  }
  double operator()(const SampledRoad& r) const { return r.cubic ? CatmullRom(r, t) : Linear(r, t); }
};

// dr/dt of each shape, the derivative of Evaluate's formulas.
struct EvaluateSlope {
  double t;
  double operator()(const SineRoad& r) const {
    const double w = 2 * std::numbers::pi * r.frequency;
    return r.amplitude * w * std::cos(w * t);
  }
  double operator()(const StepRoad& r) const {
    if (r.rise <= 0 || t < r.start || t >= r.start + r.rise) return 0.0;  // an ideal step: see road.h
    const double s = (t - r.start) / r.rise;
    return r.height / r.rise * 30 * s * s * (1 - s) * (1 - s);
  }
  double operator()(const BumpRoad& r) const {
    const double x = r.speed * t - r.start;
    const double total = r.double_cosine ? 2 * r.length : r.length;
    if (x <= 0 || x >= total) return 0.0;
    const double k = 2 * std::numbers::pi / r.length;
    return 0.5 * r.height * k * r.speed * std::sin(k * x);
  }
  double operator()(const SampledRoad& r) const {
    return r.cubic ? CatmullRomSlope(r, t) : InterpolateHeldSlope(r.time, r.height, t);
  }
};

}  // namespace

double Road::Iso8608Psd(char road_class, double n) {
  if (road_class < 'A' || road_class > 'H') {
    throw model::InputError("", 0, kField, std::string("ISO 8608 class must be A..H, got '") + road_class + "'");
  }
  const double gd0 = 16e-6 * std::pow(4.0, road_class - 'A');
  const double ratio = n / kIsoReferenceFrequency;
  return gd0 / (ratio * ratio);
}

Road Road::Parse(const std::string& spec, double t_end, const model::CsvOptions& csv) {
  Road road;
  road.spec_ = spec;
  const std::size_t colon = spec.find(':');
  if (colon == std::string::npos) Fail(spec, "expected KIND:PARAMETERS");
  const std::string kind = spec.substr(0, colon);
  std::string body = spec.substr(colon + 1);

  if (kind == "file") {
    // A path may hold commas; only a trailing ",speed=V" is a parameter.
    std::optional<double> speed;
    const std::size_t at = body.rfind(",speed=");
    if (at != std::string::npos) {
      speed = ParseNumber(spec, "speed", body.substr(at + 7));
      RequirePositive(spec, "speed", *speed);
      body = body.substr(0, at);
    }
    if (body.empty()) Fail(spec, "missing the file path");
    const model::Table table = model::ReadTable(body, csv);
    road.file_format_ = table.format();
    if (table.ColumnCount() < 2) {
      throw model::InputError(body, 0, kField, "a road file needs an abscissa column and a height column");
    }
    // The abscissa: time or distance, from its unit, else its name.
    std::string name = table.names()[0];
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    bool by_time;
    if (!table.units()[0].empty()) {
      const model::Unit unit = model::ParseUnit(table.units()[0], body + ": column '" + table.names()[0] + "'");
      if (unit.dimension != model::Dimension::kTime && unit.dimension != model::Dimension::kLength) {
        throw model::InputError(body, table.header_line(), table.names()[0],
                                "the first column must be a time (s) or a distance (m)");
      }
      by_time = unit.dimension == model::Dimension::kTime;
    } else if (name == "t" || name == "time") {
      by_time = true;
    } else if (name == "x" || name == "s" || name == "distance" || name == "position") {
      by_time = false;
    } else if (!table.has_header()) {
      by_time = !speed.has_value();
    } else {
      throw model::InputError(body, table.header_line(), table.names()[0],
                              "cannot tell time from distance: name the first column t [s] or x [m]");
    }
    if (!by_time && !speed) Fail(spec, "a profile by distance needs ',speed=V' (m/s)");
    std::string height_column = "2";
    for (int c = 1; c < table.ColumnCount(); ++c) {
      std::string n = table.names()[static_cast<std::size_t>(c)];
      for (char& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (n == "road" || n == "z" || n == "r" || n == "height" || n == "profile") {
        height_column = std::to_string(c + 1);
        break;
      }
    }
    std::vector<model::NumericColumn> columns = model::SelectColumns(
        table, {{"1", std::nullopt, by_time ? model::Dimension::kTime : model::Dimension::kLength},
                {height_column, std::nullopt, model::Dimension::kLength}});
    SampledRoad sampled;
    sampled.time = std::move(columns[0]).ToSi();
    if (!by_time) {
      for (double& x : sampled.time) x /= *speed;
    }
    sampled.height = std::move(columns[1]).ToSi();
    if (sampled.time.size() < 2) throw model::InputError(body, 0, kField, "a road file needs at least 2 rows");
    for (std::size_t i = 1; i < sampled.time.size(); ++i) {
      if (!(sampled.time[i] > sampled.time[i - 1])) {
        throw model::InputError(body, table.LineOfRow(static_cast<int>(i)), table.names()[0],
                                "the abscissa must increase strictly");
      }
    }
    const double mean_spacing =
        (sampled.time.back() - sampled.time.front()) / static_cast<double>(sampled.time.size() - 1);
    road.highest_frequency_ = 0.5 / mean_spacing;
    road.shape_ = std::move(sampled);
  } else {
    Parameters parameters(spec, body);
    if (kind == "sine") {
      SineRoad sine;
      sine.amplitude = parameters.Required("amplitude");
      sine.frequency = parameters.Required("frequency");
      RequirePositive(spec, "frequency", sine.frequency);
      road.highest_frequency_ = sine.frequency;
      road.shape_ = sine;
    } else if (kind == "step") {
      StepRoad step;
      step.height = parameters.Required("height");
      step.rise = parameters.Optional("rise", 0.0);
      step.start = parameters.Optional("start", 0.0);
      if (step.rise < 0) Fail(spec, "'rise' must not be negative");
      if (step.start < 0) Fail(spec, "'start' must not be negative");
      if (step.height == 0) Fail(spec, "'height' must not be zero");
      road.highest_frequency_ = step.rise > 0 ? 1.0 / step.rise : 0.0;
      road.shape_ = step;
    } else if (kind == "bump") {
      BumpRoad bump;
      bump.height = parameters.Required("height");
      bump.length = parameters.Required("length");
      bump.speed = parameters.Optional("speed", 10.0);
      bump.start = parameters.Optional("start", 0.0);
      RequirePositive(spec, "length", bump.length);
      RequirePositive(spec, "speed", bump.speed);
      if (auto shape = parameters.Text("shape")) {
        if (*shape == "double-cosine") bump.double_cosine = true;
        else if (*shape != "cosine") Fail(spec, "shape must be cosine or double-cosine, got '" + *shape + "'");
      }
      road.highest_frequency_ = bump.speed / bump.length;
      road.shape_ = bump;
    } else if (kind == "iso8608") {
      const auto road_class = parameters.Text("class");
      if (!road_class || road_class->size() != 1 || (*road_class)[0] < 'A' || (*road_class)[0] > 'H') {
        Fail(spec, "'class' must be one letter A..H");
      }
      const double speed = parameters.Required("speed");
      RequirePositive(spec, "speed", speed);
      const double seed_value = parameters.Optional("seed", 1.0);
      if (seed_value < 0 || seed_value != std::floor(seed_value) || seed_value > 9.0e15) {
        Fail(spec, "'seed' must be a non-negative integer");
      }
      const std::optional<std::string> length_text = parameters.Text("length");
      const double length =
          length_text ? ParseNumber(spec, "length", *length_text) : std::max(200.0, speed * t_end);
      RequirePositive(spec, "length", length);
      constexpr double kMaxSamples = double(1 << 22);
      const double max_length = kMaxSamples / (kIsoHighestFrequency * kIsoSamplesPerShortestWave);
      if (length * kIsoHighestFrequency * kIsoSamplesPerShortestWave > kMaxSamples) {
        if (length_text) Fail(spec, "'length' is too long (at most " + std::to_string(std::lround(max_length)) + " m)");
        // The length was defaulted to the distance driven: blame what set it.
        Fail(spec, "'speed' " + ParameterText(speed) + " m/s over t_end " + ParameterText(t_end) +
                       " s drives more road than one profile holds (at most " +
                       std::to_string(std::lround(max_length)) +
                       " m); lower 'speed' or t_end, or give a shorter 'length' (the profile repeats)");
      }
      std::size_t samples = 1;
      while (static_cast<double>(samples) < length * kIsoHighestFrequency * kIsoSamplesPerShortestWave) samples <<= 1;
      const double dn = 1.0 / length;
      std::vector<std::complex<double>> spectrum(samples);
      std::mt19937_64 engine(static_cast<std::uint64_t>(seed_value));
      const auto first = static_cast<std::size_t>(std::ceil(kIsoLowestFrequency / dn));
      const auto last = static_cast<std::size_t>(std::floor(kIsoHighestFrequency / dn));
      for (std::size_t i = std::max<std::size_t>(first, 1); i <= last; ++i) {
        const double n = static_cast<double>(i) * dn;
        const double amplitude = std::sqrt(2 * Iso8608Psd((*road_class)[0], n) * dn);
        const double phase = 2 * std::numbers::pi * Uniform53(engine);
        spectrum[i] = std::polar(amplitude, phase);
      }
      InverseFft(spectrum);
      SampledRoad sampled;
      const double spacing = length / static_cast<double>(samples);
      sampled.cubic = true;
      sampled.period = length / speed;
      sampled.time.resize(samples);
      sampled.height.resize(samples);
      road.iso_samples_.resize(samples);
      for (std::size_t j = 0; j < samples; ++j) {
        sampled.time[j] = static_cast<double>(j) * spacing / speed;
        sampled.height[j] = spectrum[j].real();
        road.iso_samples_[j] = spectrum[j].real();
      }
      road.iso_spacing_ = spacing;
      road.highest_frequency_ = speed * kIsoHighestFrequency;
      road.shape_ = std::move(sampled);
    } else {
      Fail(spec, "unknown road kind '" + kind + "'");
    }
    parameters.Finish();
  }
  road.offset_ = std::visit(Evaluate{0.0}, road.shape_);
  // Steps and bumps start at zero by construction; keep them exact.
  if (std::holds_alternative<StepRoad>(road.shape_)) road.offset_ = 0.0;
  return road;
}

double InterpolateHeld(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const auto upper = std::upper_bound(x.begin(), x.end(), at);
  const std::size_t i = static_cast<std::size_t>(upper - x.begin());
  const double w = (at - x[i - 1]) / (x[i] - x[i - 1]);
  return y[i - 1] + w * (y[i] - y[i - 1]);
}

double InterpolateHeldSlope(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at < x.front() || at >= x.back()) return 0.0;
  const auto upper = std::upper_bound(x.begin(), x.end(), at);
  const std::size_t i = static_cast<std::size_t>(upper - x.begin());
  return (y[i] - y[i - 1]) / (x[i] - x[i - 1]);
}

std::string CheckScheduleSignal(const ScheduleSignal& signal, std::size_t* row) {
  const auto& [role, time, value] = signal;
  auto bad = [&](std::size_t i, const std::string& why) {
    if (row != nullptr) *row = i;
    return why;
  };
  if (time.empty()) {
    if (value.size() != 1) return bad(0, "a constant schedule has exactly one value");
    if (!std::isfinite(value[0])) return bad(0, "the " + role + " is not finite");
    return "";
  }
  if (time.size() < 2) return bad(0, "a schedule time series needs at least 2 rows");
  if (value.size() != time.size()) return bad(0, "a schedule time series needs as many values as times");
  for (std::size_t i = 0; i < time.size(); ++i) {
    if (!std::isfinite(time[i])) return bad(i, "the time is not finite");
    if (!std::isfinite(value[i])) return bad(i, "the " + role + " is not finite");
    if (i > 0 && !(time[i] > time[i - 1])) return bad(i, "the time must increase strictly");
  }
  return "";
}

double Road::operator()(double t) const { return std::visit(Evaluate{t}, shape_) - offset_; }

double Road::Slope(double t) const { return std::visit(EvaluateSlope{t}, shape_); }

std::optional<StepRoad> Road::step() const {
  if (const auto* s = std::get_if<StepRoad>(&shape_)) return *s;
  return std::nullopt;
}

std::optional<double> Road::jump_time() const {
  const auto* s = std::get_if<StepRoad>(&shape_);
  if (s == nullptr || s->rise > 0 || !(s->start > 0)) return std::nullopt;
  return s->start;
}

double Road::LeftLimit(double t) const {
  const std::optional<double> jump = jump_time();
  if (jump && t == *jump) return 0.0;  // the level before the step (steps start at 0)
  return (*this)(t);
}

std::size_t Road::memory_bytes() const {
  std::size_t bytes = iso_samples_.size() * sizeof(double);
  if (const auto* s = std::get_if<SampledRoad>(&shape_)) bytes += (s->time.size() + s->height.size()) * sizeof(double);
  return bytes;
}

}  // namespace qcar::sim
