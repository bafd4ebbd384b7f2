#pragma once
// The oscillator structure and its parameters (fit/oscillator_structure.h)
// to and from the system model file (model/system_model.h), so that `qcar
// predict` runs a model through exactly the code that fitted it.

#include <vector>

#include "fit/oscillator_structure.h"
#include "model/system_model.h"

namespace qcar::fit {

// The oscillator part of a model file from theta (standard errors in theta
// space, NaN when unknown; effect intervals are value +- 1.96 stderr).
model::OscillatorModel ToOscillatorModel(const OscillatorStructure& structure, const std::vector<double>& theta,
                                         const std::vector<double>& stderr_theta);

// The structure a model file describes and its theta. Scales are derived
// from the model (any positive scales give the same law; theta = SI / scale).
OscillatorStructure FromOscillatorModel(const model::OscillatorModel& model, const model::SystemModel& file,
                                        std::vector<double>* theta);

}  // namespace qcar::fit
