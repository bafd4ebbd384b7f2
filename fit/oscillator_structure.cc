#include "fit/oscillator_structure.h"

#include <algorithm>
#include <string>

namespace qcar::fit {

bool OscillatorAllowsEffect(int kind) {
  const std::string type = model::effects::EffectTypeName(kind);
  if (type == model::effects::RateDependence::kType || type == model::effects::PositionDependence::kType) {
    return false;
  }
  const model::effects::Stage stage = model::effects::EffectStage(kind);
  return stage == model::effects::Stage::kAdditive || stage == model::effects::Stage::kFilter;
}

int OscillatorStructure::AddEffect(const EffectInstance& effect) {
  const auto stage = effect.stage();
  auto position = effects.begin();
  while (position != effects.end() && position->stage() <= stage) ++position;
  const int index = static_cast<int>(position - effects.begin());
  effects.insert(position, effect);
  return index;
}

int OscillatorStructure::Find(int kind) const {
  for (std::size_t i = 0; i < effects.size(); ++i) {
    if (effects[i].kind == kind) return static_cast<int>(i);
  }
  return -1;
}

int OscillatorStructure::ParameterCount() const {
  int count = 2 + spring_degree + damper_degree;
  for (const EffectInstance& e : effects) count += static_cast<int>(e.parameters.size());
  return count;
}

int OscillatorStructure::EffectOffset(int effect) const {
  int offset = 2 + spring_degree + damper_degree;
  for (int i = 0; i < effect; ++i) offset += static_cast<int>(effects[static_cast<std::size_t>(i)].parameters.size());
  return offset;
}

int OscillatorStructure::EffectStateCount() const {
  int count = 0;
  for (const EffectInstance& e : effects) count += e.state_size();
  return count;
}

namespace {

// "N/m^3", "1/V^2" when the equation and the output share a unit, ...
// (Built by appending: GCC 12 warns falsely (-Wrestrict) on "literal" + string.)
std::string PerPower(const std::string& numerator, const std::string& base, int power) {
  std::string unit;
  const std::string exponent = std::to_string(numerator == base ? power - 1 : power);
  if (numerator == base) {
    if (power == 1) return "1";
    unit.append("1/").append(base);
    if (power > 2) unit.append("^").append(exponent);
    return unit;
  }
  const bool compound = base.find_first_of("/*") != std::string::npos;
  unit.append(numerator).append("/");
  if (compound) {
    unit.append("(").append(base).append(")");
  } else {
    unit.append(base);
  }
  if (power > 1) unit.append("^").append(exponent);
  return unit;
}

}  // namespace

std::vector<ParameterInfo> OscillatorStructure::Describe() const {
  const double Y = scales.output, U = scales.force, tau = scales.time;
  std::vector<ParameterInfo> out;
  if (mass_fitted()) {
    std::string unit = "s^2";
    if (force_unit != output_unit) unit = std::string(force_unit).append("*s^2/").append(output_unit);
    out.push_back({"mass", unit, U * tau * tau / Y, 0.0, HUGE_VAL});
  } else {
    out.push_back({"gain", PerPower(force_unit, input_unit, 1), U / scales.input, -HUGE_VAL, HUGE_VAL});
  }
  out.push_back({"offset", force_unit, U, -HUGE_VAL, HUGE_VAL});
  for (int k = 1; k <= spring_degree; ++k) {
    out.push_back({"spring_" + std::to_string(k), PerPower(force_unit, output_unit, k), U / std::pow(Y, k),
                   -HUGE_VAL, HUGE_VAL});
  }
  const std::string rate_unit = output_unit + "/s";
  for (int k = 1; k <= damper_degree; ++k) {
    // (V/s)^-k V = s^k / V^(k-1) when the equation and the output share a unit.
    std::string unit = "s";
    if (force_unit != output_unit) {
      unit = PerPower(force_unit, rate_unit, k);
    } else if (k > 1) {
      unit.append("^").append(std::to_string(k)).append("/").append(output_unit);
      if (k > 2) unit.append("^").append(std::to_string(k - 1));
    }
    out.push_back({"damper_" + std::to_string(k), unit, U / std::pow(Y / tau, k), -HUGE_VAL, HUGE_VAL});
  }
  for (const EffectInstance& e : effects) {
    for (const auto& spec : e.parameters) {
      out.push_back({e.type() + "." + spec.name, spec.unit, 1.0, spec.lower, spec.upper});
    }
  }
  return out;
}

std::vector<double> OscillatorStructure::ToSi(const std::vector<double>& theta) const {
  const std::vector<ParameterInfo> info = Describe();
  std::vector<double> si(theta.size());
  for (std::size_t i = 0; i < theta.size(); ++i) si[i] = theta[i] * info[i].scale;
  return si;
}

std::vector<double> OscillatorStructure::FromSi(const std::vector<double>& si) const {
  const std::vector<ParameterInfo> info = Describe();
  std::vector<double> theta(si.size());
  for (std::size_t i = 0; i < si.size(); ++i) theta[i] = si[i] / info[i].scale;
  return theta;
}

std::vector<double> OscillatorStructure::StateScales() const {
  std::vector<double> scale = {scales.output, scales.output / scales.time};
  for (const EffectInstance& e : effects) {
    // Dahl's z is of order one; the other states (Bouc-Wen's z, a lag's
    // force) are forces.
    const double s = e.type() == model::effects::Hysteresis::kType ? 1.0 : scales.force;
    for (int i = 0; i < e.state_size(); ++i) scale.push_back(s);
  }
  return scale;
}

std::vector<double> OscillatorStructure::InitialStateGuess(const std::vector<double>& theta, double y0,
                                                           double v0) const {
  const sim::OscillatorLaw<double> law = Law(theta.data());
  const std::vector<double> scale = StateScales();
  return sim::WithOscillatorStateSize(law, [&](auto size) {
    constexpr std::size_t N = decltype(size)::value;
    const sim::Oscillator<double, N> system(law);
    const auto x = system.RestState(y0, v0);
    std::vector<double> compact(scale.size());
    for (std::size_t i = 0; i < scale.size(); ++i) compact[i] = x[i] / scale[i];
    return compact;
  });
}

}  // namespace qcar::fit
