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
  kCurrent,       // A (an MR damper's coil current)
  kTemperature,   // K (a damper's oil temperature)
};

// Where a selected column's unit came from, for provenance records.
enum class UnitSource {
  kHeader,         // the header cell (or a .mat variable's name)
  kOption,         // a unit option (ColumnRequest::unit_override)
  kAssumedSi,      // CsvOptions::assume_si
  kDimensionless,  // a dimensionless quantity (weights) needs none
};
// "header", "option", "assumed SI", "dimensionless".
const char* ToString(UnitSource source);

struct Unit {
  std::string symbol;   // as written by the user, e.g. "mm/s"
  Dimension dimension;  // what it measures
  double to_si;         // value_in_si = value * to_si (+ offset_si)
  // Only degC has one (K = degC + 273.15). A factor alone converts every
  // other unit, and differences of any: ResolveUnit accepts an offset unit
  // only for a temperature column, whose readers add it (ToSi).
  double offset_si = 0;
  double ToSi(double value) const { return value * to_si + offset_si; }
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
// when that is given; source kOption). Without a symbol: a dimensionless
// `expected` needs none (kDimensionless); otherwise units are never guessed,
// so it is an InputError naming `field` ("x_unit") and assume_si, unless
// `assume_si`: then the SI unit of `expected`, dimensionless without it
// (kAssumedSi). `origin` says where the symbol came from ("unit given");
// errors are InputError(file, line, field, origin + ": ..."), e.g. "'mm/s'
// measures velocity, expected a unit of length such as 'm'". Shared by the
// CSV reader (model/table.h) and the Python module's array arguments.
// A unit with an offset (degC) is refused unless `expected` is a
// temperature: a column of no stated dimension is converted by a factor.
Unit ResolveUnit(const std::optional<std::string>& symbol, std::optional<Dimension> expected, const std::string& file,
                 int line, const std::string& field, const std::string& origin, bool assume_si,
                 UnitSource* source = nullptr);

// The SI symbol of a dimension ("m", "m/s", "N", ...; "1" for dimensionless).
// Every SI symbol is itself accepted by ParseUnit, with to_si == 1.
const char* SiSymbol(Dimension dimension);

// The dimension in words for messages: "length", "velocity", "force", ...
const char* DimensionName(Dimension dimension);

// All symbols ParseUnit accepts, for help texts and error messages.
std::vector<std::string> KnownUnitSymbols();

}  // namespace qcar::model
