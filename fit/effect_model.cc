#include "fit/effect_model.h"

namespace qcar::fit {

model::effects::Stage EffectInstance::stage() const {
  return model::effects::VisitEffect(kind, [](auto e) { return decltype(e)::kStage; });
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
  int count = degree + 1;
  for (const auto& e : effects) count += static_cast<int>(e.parameters.size());
  return count;
}

int ModelStructure::EffectOffset(int effect) const {
  int offset = degree + 1;
  for (int i = 0; i < effect; ++i) offset += static_cast<int>(effects[i].parameters.size());
  return offset;
}

bool ModelStructure::Has(int kind) const {
  for (const auto& e : effects) {
    if (e.kind == kind) return true;
  }
  return false;
}

std::vector<double> PredictAll(const ModelStructure& m, const std::vector<double>& parameters,
                               const std::vector<model::effects::Sample>& samples) {
  std::vector<double> out(samples.size());
  Predict(m, parameters.data(), samples, out.data());
  return out;
}

}  // namespace qcar::fit
