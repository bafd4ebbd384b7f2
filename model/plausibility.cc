#include "model/plausibility.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "model/error.h"
#include "model/format_number.h"

namespace qcar::model {
namespace {

double Largest(const std::array<double, 2>& range) { return std::max(std::abs(range[0]), std::abs(range[1])); }

}  // namespace

std::optional<PlausibleRange> PlausibleRangeOf(ComponentKind kind) {
  constexpr double kForce = 500e3;
  switch (kind) {
    case ComponentKind::kDamper: return PlausibleRange{20.0, kForce, "velocity"};
    case ComponentKind::kSpring: return PlausibleRange{1.0, kForce, "deflection"};
    case ComponentKind::kTire: return PlausibleRange{0.3, kForce, "deflection"};
    case ComponentKind::kGeneric: break;
  }
  return std::nullopt;
}

std::vector<std::string> PlausibilityWarnings(ComponentKind kind, const std::array<double, 2>& input_si,
                                              const std::array<double, 2>& output_si, const std::string& input_column,
                                              const std::string& input_unit, const std::string& output_column,
                                              const std::string& output_unit) {
  std::vector<std::string> warnings;
  const std::optional<PlausibleRange> range = PlausibleRangeOf(kind);
  if (!range) return warnings;
  const std::string component = ToString(kind);
  const double input = Largest(input_si);
  if (input > range->input_si) {
    const char* si = kind == ComponentKind::kDamper ? "m/s" : "m";
    warnings.push_back("implausible " + component + " " + range->input_quantity + ": it reaches " + FormatNumber(input, 3) +
                       " " + si + ", beyond the " + FormatNumber(range->input_si, 3) + " " + si +
                       " a road vehicle's " + component + " sees; check the unit of '" + input_column +
                       "' (read in " + input_unit + ")");
  }
  const double output = Largest(output_si);
  if (output > range->output_si) {
    warnings.push_back("implausible " + component + " force: it reaches " + FormatNumber(output, 3) + " N, beyond the " +
                       FormatNumber(range->output_si, 3) + " N a road vehicle's suspension sees; check the unit of '" +
                       output_column + "' (read in " + output_unit + ")");
  }
  return warnings;
}

}  // namespace qcar::model
