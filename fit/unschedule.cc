#include "fit/unschedule.h"

#include <stdexcept>

namespace qcar::fit {
namespace {

// The weight of `at` between the ends of [low, high]: p(at) = p_low + w (p_high - p_low).
double EndWeight(double low, double high, double at) { return (at - low) / (high - low); }

}  // namespace

std::vector<double> UnscheduleEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                     int position, double at, ModelStructure* out) {
  const EffectInstance& scheduled = structure.effects.at(static_cast<std::size_t>(position));
  if (!scheduled.scheduled) throw std::invalid_argument("UnscheduleEffect: " + scheduled.type() + " is not scheduled");
  const int k = scheduled.EffectParameterCount();
  const int offset = structure.EffectOffset(position);
  const double w = EndWeight(scheduled.schedule_low, scheduled.schedule_high, at);
  EffectInstance plain = scheduled;
  plain.scheduled = false;
  plain.schedule_low = plain.schedule_high = 0;
  plain.parameters.resize(static_cast<std::size_t>(k));
  for (auto& spec : plain.parameters) spec.name = spec.name.substr(0, spec.name.find('@'));
  std::vector<double> result(parameters.begin(), parameters.begin() + offset);
  for (int j = 0; j < k; ++j) {
    const double low = parameters[static_cast<std::size_t>(offset + j)];
    const double high = parameters[static_cast<std::size_t>(offset + k + j)];
    result.push_back(low + w * (high - low));
  }
  result.insert(result.end(), parameters.begin() + offset + 2 * k, parameters.end());
  *out = structure;
  out->effects[static_cast<std::size_t>(position)] = plain;
  return result;
}

std::vector<double> UnschedulePolynomial(const ModelStructure& structure, const std::vector<double>& parameters,
                                         double at, ModelStructure* out) {
  if (!structure.scheduled) throw std::invalid_argument("UnschedulePolynomial: the polynomial is not scheduled");
  const int n = structure.degree + 1;
  const double w = EndWeight(structure.schedule_low, structure.schedule_high, at);
  std::vector<double> result;
  for (int j = 0; j < n; ++j) {
    const double low = parameters[static_cast<std::size_t>(j)], high = parameters[static_cast<std::size_t>(n + j)];
    result.push_back(low + w * (high - low));
  }
  result.insert(result.end(), parameters.begin() + 2 * n, parameters.end());
  *out = structure;
  out->scheduled = false;
  out->schedule_low = out->schedule_high = 0;
  return result;
}

std::vector<double> UnlagSchedule(const ModelStructure& structure, const std::vector<double>& parameters,
                                  ModelStructure* out) {
  if (!structure.schedule_lag) throw std::invalid_argument("UnlagSchedule: the scheduling input is not lagged");
  std::vector<double> result = parameters;
  result.erase(result.begin() + structure.ScheduleLagOffset());
  *out = structure;
  out->schedule_lag = false;
  out->schedule_lag_lower = out->schedule_lag_upper = 0;
  return result;
}

}  // namespace qcar::fit
