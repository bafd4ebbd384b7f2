#include "fit/system_model_io.h"

#include <cmath>
#include <limits>

#include "model/error.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

model::SystemParameter Parameter(const ParameterInfo& info, double theta, double stderr_theta, bool fixed) {
  model::SystemParameter p;
  p.value = theta * info.scale;
  p.unit = info.unit;
  p.stderr = std::isfinite(stderr_theta) ? stderr_theta * info.scale : kNaN;
  p.fixed = fixed;
  return p;
}

}  // namespace

model::OscillatorModel ToOscillatorModel(const OscillatorStructure& structure, const std::vector<double>& theta,
                                         const std::vector<double>& stderr_theta) {
  const std::vector<ParameterInfo> info = structure.Describe();
  const auto se = [&](std::size_t i) { return i < stderr_theta.size() ? stderr_theta[i] : kNaN; };
  model::OscillatorModel m;
  m.equation_unit = structure.force_unit;
  if (structure.mass_fitted()) {
    m.mass = Parameter(info[0], theta[0], se(0), false);
    m.gain = {1.0, "1", kNaN, true};
  } else {
    m.mass = {structure.fixed_mass, "kg", kNaN, true};
    m.gain = Parameter(info[0], theta[0], se(0), false);
  }
  m.offset = Parameter(info[1], theta[1], se(1), false);
  std::size_t i = 2;
  for (int k = 0; k < structure.spring_degree; ++k, ++i) m.spring.push_back(Parameter(info[i], theta[i], se(i), false));
  for (int k = 0; k < structure.damper_degree; ++k, ++i) m.damper.push_back(Parameter(info[i], theta[i], se(i), false));
  for (const EffectInstance& e : structure.effects) {
    model::EffectTerm term;
    term.type = e.type();
    for (const auto& spec : e.parameters) {
      const double value = theta[i];
      const double s = se(i);
      term.parameter_names.push_back(spec.name);
      term.parameters.push_back(value);
      term.parameter_units.push_back(spec.unit);
      term.intervals.push_back({value - 1.96 * s, value + 1.96 * s});
      ++i;
    }
    for (const auto& setting : e.settings) {
      term.setting_names.push_back(setting.name);
      term.settings.push_back(setting.value);
      term.setting_units.push_back(setting.unit);
    }
    m.effects.push_back(term);
  }
  return m;
}

OscillatorStructure FromOscillatorModel(const model::OscillatorModel& model, const model::SystemModel& file,
                                        std::vector<double>* theta) {
  OscillatorStructure s;
  s.spring_degree = static_cast<int>(model.spring.size());
  s.damper_degree = static_cast<int>(model.damper.size());
  if (s.spring_degree > sim::kOscillatorMaxDegree || s.damper_degree > sim::kOscillatorMaxDegree) {
    throw model::InputError("", 0, "oscillator.spring", "at most " + std::to_string(sim::kOscillatorMaxDegree) + " coefficients");
  }
  if (model.mass.fixed == model.gain.fixed) {
    throw model::InputError("", 0, "oscillator.mass", "exactly one of mass and gain is fixed");
  }
  if (model.mass.fixed) s.fixed_mass = model.mass.value;
  if (!model.mass.fixed && model.gain.value != 1.0) {
    throw model::InputError("", 0, "oscillator.gain.value", "a fixed gain is 1 (the equation is in the input's unit)");
  }
  s.force_unit = model.equation_unit;
  s.input_unit = file.input.si_unit;
  s.output_unit = file.output.si_unit;
  const double output = std::max(0.25 * (file.output_domain_si[1] - file.output_domain_si[0]), 1e-300);
  const double input = std::max(0.25 * (file.input_domain_si[1] - file.input_domain_si[0]), 1e-300);
  const double k1 = model.spring[0].value;
  const double time = k1 > 0 ? std::sqrt(model.mass.value / k1) : 10 / file.simulation.sample_rate_hz;
  s.scales = {output, input, s.mass_fitted() ? input : model.mass.value * output / (time * time), time};
  for (std::size_t e = 0; e < model.effects.size(); ++e) {
    const model::EffectTerm& term = model.effects[e];
    const auto kind = model::effects::FindEffectType(term.type);
    if (!kind || !OscillatorAllowsEffect(*kind)) {
      throw model::InputError("", 0, "oscillator.effects[" + std::to_string(e) + "].type",
                              "the oscillator does not run effect '" + term.type + "'");
    }
    EffectInstance instance;
    instance.kind = *kind;
    for (std::size_t j = 0; j < term.settings.size(); ++j) {
      instance.settings.push_back({term.setting_names[j], term.setting_units[j], term.settings[j]});
    }
    for (std::size_t j = 0; j < term.parameters.size(); ++j) {
      instance.parameters.push_back({term.parameter_names[j], term.parameter_units[j], -HUGE_VAL, HUGE_VAL,
                                     term.parameters[j]});
    }
    s.AddEffect(instance);
  }
  if (s.EffectStateCount() > sim::kOscillatorMaxEffectStates || static_cast<int>(s.effects.size()) > model::kMaxLawEffects) {
    throw model::InputError("", 0, "oscillator.effects", "too many effects or effect states for the oscillator");
  }
  // SI values in theta order.
  std::vector<double> si = {s.mass_fitted() ? model.mass.value : model.gain.value, model.offset.value};
  for (const auto& p : model.spring) si.push_back(p.value);
  for (const auto& p : model.damper) si.push_back(p.value);
  for (const EffectInstance& instance : s.effects) {
    for (const auto& spec : instance.parameters) si.push_back(spec.initial);
  }
  *theta = s.FromSi(si);
  return s;
}

}  // namespace qcar::fit
