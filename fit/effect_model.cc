#include "fit/effect_model.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace qcar::fit {

model::effects::Stage EffectInstance::stage() const {
  return model::effects::EffectStage(kind);
}

int EffectInstance::state_size() const {
  return model::effects::VisitEffect(kind, [](auto e) { return decltype(e)::kStateSize; });
}

int EffectInstance::workspace_size() const {
  return model::effects::VisitEffect(kind, [](auto e) { return decltype(e)::kWorkspaceSize; });
}

std::vector<double> EffectInstance::SettingValues() const {
  std::vector<double> values;
  for (const auto& s : settings) values.push_back(s.value);
  return values;
}

EffectInstance MakeEffectInstance(int kind, const model::effects::RecordTraits& traits) {
  EffectInstance instance;
  instance.kind = kind;
  model::effects::VisitEffect(kind, [&](auto e) {
    using E = decltype(e);
    instance.settings = E::Settings(traits);
    instance.parameters = E::Parameters(traits);
    return 0;
  });
  return instance;
}

int ModelStructure::ParameterCount() const {
  int count = PolynomialParameterCount() + (schedule_lag ? 1 : 0);
  for (const auto& e : effects) count += static_cast<int>(e.parameters.size());
  return count;
}

int ModelStructure::EffectOffset(int effect) const {
  int offset = PolynomialParameterCount() + (schedule_lag ? 1 : 0);
  for (int i = 0; i < effect; ++i) offset += static_cast<int>(effects[i].parameters.size());
  return offset;
}

bool ModelStructure::Has(int kind) const { return Find(kind) >= 0; }

int ModelStructure::Find(int kind) const {
  for (std::size_t i = 0; i < effects.size(); ++i) {
    if (effects[i].kind == kind) return static_cast<int>(i);
  }
  return -1;
}

// A scheduled effect's schedule is carried over: each end's values are
// mapped on their own (Dahl to Bouc-Wen: alpha = rho k_w, beta_gamma = rho,
// beta_delta = 0, nu = 1 at s_low and at s_high, so the new parameters are
// scheduled too, equal at both ends). That is the special law at each end's
// constant input, not everywhere: between the ends alpha is affine where
// rho k_w is quadratic, and when s changes Bouc-Wen's force z follows at
// rate alpha v where Dahl's k_w z_D jumps. The start is near the special
// law, and the joint fit goes on from there.
std::vector<double> GeneralizeEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                     int position, const EffectInstance& general, ModelStructure* out) {
  const EffectInstance& special_instance = structure.effects[static_cast<std::size_t>(position)];
  const int offset = structure.EffectOffset(position);
  const int k = special_instance.EffectParameterCount();
  const int ends = special_instance.scheduled ? 2 : 1;
  EffectInstance replacement = general;
  if (special_instance.scheduled) {
    // Each end's values mapped on their own; the general form's parameters
    // named as the special's ends are ("alpha@voltage=0 V", ScheduleEffect).
    replacement.scheduled = true;
    replacement.schedule_low = special_instance.schedule_low;
    replacement.schedule_high = special_instance.schedule_high;
    replacement.parameters.clear();
    for (int end = 0; end < ends; ++end) {
      const std::string& named = special_instance.parameters[static_cast<std::size_t>(end * k)].name;
      const std::size_t at = named.find('@');
      for (auto spec : general.parameters) {
        spec.name += at == std::string::npos ? std::string() : named.substr(at);
        replacement.parameters.push_back(spec);
      }
    }
  }
  std::vector<double> result(parameters.begin(), parameters.begin() + offset);
  for (int end = 0; end < ends; ++end) {
    const auto first = parameters.begin() + offset + end * k;
    const std::vector<double> mapped =
        model::effects::GeneralizeParameters(general.kind, std::vector<double>(first, first + k));
    result.insert(result.end(), mapped.begin(), mapped.end());
  }
  result.insert(result.end(), parameters.begin() + offset + ends * k, parameters.end());
  *out = structure;
  out->effects[static_cast<std::size_t>(position)] = replacement;
  return result;
}

std::vector<double> PredictAll(const ModelStructure& m, const std::vector<double>& parameters,
                               const std::vector<model::effects::Sample>& samples, const double* schedule) {
  std::vector<double> out(samples.size());
  Predict(m, parameters.data(), samples, out.data(), schedule);
  return out;
}

int EffectInstance::EffectParameterCount() const {
  const int count = static_cast<int>(parameters.size());
  return scheduled ? count / 2 : count;
}

std::vector<double> ScheduleEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                   int position, double low, double high, const std::string& input,
                                   const std::string& unit, ModelStructure* out) {
  const EffectInstance& plain = structure.effects[static_cast<std::size_t>(position)];
  if (plain.scheduled || !(high > low)) throw std::invalid_argument("ScheduleEffect: already scheduled or empty range");
  const int offset = structure.EffectOffset(position);
  const auto count = static_cast<long>(plain.parameters.size());
  EffectInstance scheduled = plain;
  scheduled.scheduled = true;
  scheduled.schedule_low = low;
  scheduled.schedule_high = high;
  scheduled.parameters.clear();
  const auto at = [&](double value) {
    char text[64];
    std::snprintf(text, sizeof text, "@%s=%.6g %s", input.c_str(), value, unit.c_str());
    return std::string(text);
  };
  for (double end : {low, high}) {
    for (auto spec : plain.parameters) {
      spec.name += at(end);
      scheduled.parameters.push_back(spec);
    }
  }
  std::vector<double> result(parameters.begin(), parameters.begin() + offset + count);
  result.insert(result.end(), parameters.begin() + offset, parameters.begin() + offset + count);
  result.insert(result.end(), parameters.begin() + offset + count, parameters.end());
  *out = structure;
  out->effects[static_cast<std::size_t>(position)] = scheduled;
  return result;
}

std::vector<double> SchedulePolynomial(const ModelStructure& structure, const std::vector<double>& parameters,
                                       double low, double high, ModelStructure* out) {
  if (structure.scheduled || !(high > low)) {
    throw std::invalid_argument("SchedulePolynomial: already scheduled or empty range");
  }
  const long n = structure.degree + 1;
  std::vector<double> result(parameters.begin(), parameters.begin() + n);
  result.insert(result.end(), parameters.begin(), parameters.end());
  *out = structure;
  out->scheduled = true;
  out->schedule_low = low;
  out->schedule_high = high;
  return result;
}

std::vector<double> LagSchedule(const ModelStructure& structure, const std::vector<double>& parameters, double tau,
                                double lower, double upper, ModelStructure* out) {
  if (structure.schedule_lag || !(lower > 0 && lower <= tau && tau <= upper)) {
    throw std::invalid_argument("LagSchedule: already lagged, or tau outside (0, upper]");
  }
  std::vector<double> result = parameters;
  result.insert(result.begin() + structure.ScheduleLagOffset(), tau);
  *out = structure;
  out->schedule_lag = true;
  out->schedule_lag_lower = lower;
  out->schedule_lag_upper = upper;
  return result;
}

std::vector<double> WithDegree(const ModelStructure& structure, const std::vector<double>& parameters, int degree,
                               ModelStructure* out) {
  const int blocks = structure.scheduled ? 2 : 1;
  const long old_size = structure.degree + 1;
  const long kept = std::min(degree, structure.degree) + 1;
  std::vector<double> result;
  for (int b = 0; b < blocks; ++b) {
    const auto first = parameters.begin() + b * old_size;
    result.insert(result.end(), first, first + kept);
    result.resize(static_cast<std::size_t>((b + 1) * (degree + 1)), 0.0);
  }
  result.insert(result.end(), parameters.begin() + blocks * old_size, parameters.end());
  *out = structure;
  out->degree = degree;
  return result;
}

}  // namespace qcar::fit
