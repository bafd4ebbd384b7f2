#pragma once
// Units of measure at the edges of qcar. Internally everything is SI; a unit is
// only a name, the physical dimension it measures and its factor to SI, so that
// files in mm or kN can be read and written without the core ever seeing them.

#include <optional>
#include <string>
#include <vector>

namespace qcar::model {

enum class Dimension {
  kDimensionless,
  kLength,        // m
  kVelocity,      // m/s
  kAcceleration,  // m/s^2
  kForce,         // N
  kTime,          // s
  kStiffness,     // N/m
  kDamping,       // N*s/m
  kMass,          // kg
  kFrequency,     // Hz
  kVoltage,       // V (an electrical signal: Silverbox measures its input and output in volts)
};

struct Unit {
  std::string symbol;   // as written by the user, e.g. "mm/s"
  Dimension dimension;  // what it measures
  double to_si;         // value_in_si = value * to_si
};

// Parses a unit symbol. Accepted (case-sensitive, as in SI): "" or "1" (none),
// m, cm, mm, um, in; m/s, mm/s, cm/s, in/s; m/s^2, mm/s^2, g (standard gravity);
// N, kN, daN, lbf; s, ms; N/m, N/mm, kN/m, kN/mm; N*s/m, N.s/m, Ns/m, N*s/mm,
// kN*s/m; kg, t; Hz; V, mV. Throws InputError naming `context` (e.g. "--x-unit") and
// listing the accepted symbols when the symbol is unknown. No blanks are
// trimmed: " mm" is unknown.
Unit ParseUnit(const std::string& symbol, const std::string& context = "");

// The same lookup without throwing, for callers that word their own message
// (a CSV header names its file and line). nullopt when unknown.
std::optional<Unit> LookupUnit(const std::string& symbol);

// The unit of a column: `symbol` when given (checked to measure `expected`
// when that is given), else the SI unit of `expected` (dimensionless without
// it). `origin` says where the symbol came from ("unit in the header",
// "unit given for the column"); errors are InputError(file, line, field,
// origin + ": ..."), e.g. "'mm/s' measures velocity, expected a unit of
// length such as 'm'". Shared by the CSV reader and the Python module.
Unit ResolveUnit(const std::optional<std::string>& symbol, std::optional<Dimension> expected, const std::string& file,
                 int line, const std::string& field, const std::string& origin);

// The SI symbol of a dimension ("m", "m/s", "N", ...; "1" for dimensionless).
// Every SI symbol is itself accepted by ParseUnit, with to_si == 1.
const char* SiSymbol(Dimension dimension);

// The dimension in words for messages: "length", "velocity", "force", ...
const char* DimensionName(Dimension dimension);

// All symbols ParseUnit accepts, for help texts and error messages.
std::vector<std::string> KnownUnitSymbols();

}  // namespace qcar::model
