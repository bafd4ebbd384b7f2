#pragma once
// A force law made of a polynomial and effects from the library, with its
// parameters in one flat vector so that Ceres can fit them jointly:
//   [scaled polynomial coefficients a_0..a_d][effect 0 parameters][effect 1]...
// The polynomial is in z = (x - center) / scale (SI input), as in
// fit/polyfit.h, so its coefficients stay well conditioned. Predict is a
// template so the same code runs on doubles and on Ceres Jets.

#include <string>
#include <vector>

#include "model/effects/registry.h"
#include "model/polynomial.h"

namespace qcar::fit {

struct EffectInstance {
  int kind = 0;  // index in model::effects::EffectTypes
  std::vector<model::effects::Setting> settings;
  std::vector<model::effects::ParameterSpec> parameters;  // names, units and bounds

  std::string type() const { return model::effects::EffectTypeName(kind); }
  model::effects::Stage stage() const;
  int state_size() const;      // simulator states
  int workspace_size() const;  // values Apply carries between samples
  std::vector<double> SettingValues() const;
};

// A fresh instance of effect `kind` for a record, with the settings and
// parameter bounds the effect's header derives from the record's traits.
EffectInstance MakeEffectInstance(int kind, const model::effects::RecordTraits& traits);

struct ModelStructure {
  int degree = 0;
  model::Scaling scaling;  // SI input
  std::vector<EffectInstance> effects;

  int ParameterCount() const;
  int EffectOffset(int effect) const;  // first parameter of effects[effect]
  bool Has(int kind) const;
};

// out[k] = the law's force at samples[k] (N). Runs through the samples in
// order, carrying the effects' states; each segment start resets them.
template <typename T>
void Predict(const ModelStructure& m, const T* p, const std::vector<model::effects::Sample>& samples,
             T* out) {
  using model::effects::Stage;
  struct Active {
    int kind, offset, state_offset;
    std::vector<double> settings;
  };
  std::vector<Active> ordered;
  int state_size = 0;
  for (Stage stage : {Stage::kAdditive, Stage::kFilter, Stage::kScale, Stage::kBound}) {
    for (std::size_t i = 0; i < m.effects.size(); ++i) {
      if (m.effects[i].stage() != stage) continue;
      ordered.push_back({m.effects[i].kind, m.EffectOffset(static_cast<int>(i)), state_size,
                         m.effects[i].SettingValues()});
      state_size += m.effects[i].workspace_size();
    }
  }
  std::vector<T> state(static_cast<std::size_t>(state_size), T(0));
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const auto& s = samples[k];
    const double z = m.scaling.ToScaled(s.x);
    T force = p[m.degree];
    for (int j = m.degree - 1; j >= 0; --j) force = force * z + p[j];
    for (const Active& a : ordered) {
      force = model::effects::VisitEffect(a.kind, [&](auto effect) -> T {
        return decltype(effect)::template Apply<T>(a.settings.data(), p + a.offset, s,
                                                   state.data() + a.state_offset, force);
      });
    }
    out[k] = force;
  }
}

std::vector<double> PredictAll(const ModelStructure& m, const std::vector<double>& parameters,
                               const std::vector<model::effects::Sample>& samples);

}  // namespace qcar::fit
