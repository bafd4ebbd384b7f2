#pragma once
// The system model file: what `qcar identify-system --model-out` writes and
// `qcar predict` runs. Schema "qcar.system_model", version 1.
//
// A system model is a structure (today `oscillator`, sim/oscillator.h) with
// its parameters, the signals it maps (input and output, with the units the
// data were given in), and how it was simulated when it was fitted: the
// integration method, the sample rate, the RK substeps per sample and the
// input reconstruction between samples. A model fitted by simulation error
// is fitted *as simulated*, so these settings are part of the model.
//
// Units and signs. Every number is SI (the `unit` beside it says which SI
// unit); the equation's terms are in `equation_unit` (the input's SI unit
// when the gain is fixed at 1, N with a fixed mass). Signs: y and u are
// positive as measured; the gain b > 0 when a positive input pushes y
// positive; F_s, F_d and the effects are restoring terms on the left of the
// equation, positive when they act against positive y (F_s) or y' (F_d,
// friction, hysteresis).
//
// The reader is strict like the component model's (model/json_fields.h): a
// wrong schema or version, an unknown or missing field, a non-finite number,
// an unknown unit, effect or structure is an error naming the file and field.

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/component_model.h"

namespace qcar::model {

inline constexpr const char* kSystemModelSchema = "qcar.system_model";
inline constexpr int kSystemModelVersion = 1;
inline constexpr const char* kOscillatorStructure = "oscillator";

// A signal of the model: its name (the CSV column it was fitted on), the unit
// the data were given in, and its dimension's SI symbol.
struct SystemSignal {
  std::string name;
  std::string unit;     // as given, e.g. "mV"
  std::string si_unit;  // e.g. "V"
};

struct SystemParameter {
  double value = 0;    // SI
  std::string unit;    // SI symbol
  double stderr = std::numeric_limits<double>::quiet_NaN();  // NaN: not known
  bool fixed = false;  // held, not fitted
};

// m y'' + F_d(y') + F_s(y) + effects = b u + f0 (sim/oscillator.h).
struct OscillatorModel {
  std::string equation_unit;  // SI symbol
  SystemParameter mass, gain, offset;
  std::vector<SystemParameter> spring;  // spring[k - 1]: coefficient of y^k
  std::vector<SystemParameter> damper;  // damper[k - 1]: coefficient of y'^k
  std::vector<EffectTerm> effects;
};

struct SimulationSettings {
  std::string method = "rk4";
  double sample_rate_hz = 0;  // of the data it was fitted on
  int substeps = 1;           // RK4 steps per sample
  std::string input_hold = "cubic";  // zoh, linear or cubic (sim/sampled_input.h)
};

struct SystemFitInfo {
  std::string criterion = "simulation error";
  std::vector<std::array<int, 2>> training_rows;  // 0-based, half-open
  double training_rmse = 0;  // output unit as given
  double select_rmse = 0;   // output unit as given
  int init_samples = 0;
  // Per training range, the initial state the final fit estimated for it, SI:
  // y, y' (output unit/s), then the effects' states in their order; empty
  // when the fit did not keep one per range. `qcar predict --initial-state
  // fitted` starts from it to reproduce the fit's simulation.
  std::vector<std::vector<double>> initial_states_si;
};

struct SystemModel {
  std::string structure = kOscillatorStructure;
  SystemSignal input, output;
  OscillatorModel oscillator;
  SimulationSettings simulation;
  std::array<double, 2> input_domain_si{0, 0};   // the training data's range
  std::array<double, 2> output_domain_si{0, 0};
  SystemFitInfo fit;
  Provenance provenance;
};

nlohmann::json ToJson(const SystemModel& model);
SystemModel SystemModelFromJson(const nlohmann::json& json, const std::string& source);

// Atomic writer (model/atomic_file.h), checked by the reader first; strict reader.
void WriteSystemModel(const std::string& path, const SystemModel& model, const OutputOptions& options = {});
SystemModel ReadSystemModel(const std::string& path);

}  // namespace qcar::model
