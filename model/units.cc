#include "model/units.h"

#include <array>
#include <cstdio>

#include "model/error.h"

namespace qcar::model {
namespace {

struct UnitEntry {
  const char* symbol;
  Dimension dimension;
  double to_si;
  double offset_si = 0;
};

// Exact by definition: the inch is 25.4 mm, standard gravity 9.80665 m/s^2 and
// the pound-force 0.45359237 kg times standard gravity.
constexpr double kInch = 0.0254;
constexpr double kStandardGravity = 9.80665;
constexpr double kPoundForce = 4.4482216152605;

// The order is the one help texts list them in.
constexpr std::array kUnits{
    UnitEntry{"", Dimension::kDimensionless, 1.0},
    UnitEntry{"1", Dimension::kDimensionless, 1.0},
    UnitEntry{"m", Dimension::kLength, 1.0},
    UnitEntry{"cm", Dimension::kLength, 1e-2},
    UnitEntry{"mm", Dimension::kLength, 1e-3},
    UnitEntry{"um", Dimension::kLength, 1e-6},
    UnitEntry{"in", Dimension::kLength, kInch},
    UnitEntry{"m/s", Dimension::kVelocity, 1.0},
    UnitEntry{"mm/s", Dimension::kVelocity, 1e-3},
    UnitEntry{"cm/s", Dimension::kVelocity, 1e-2},
    UnitEntry{"in/s", Dimension::kVelocity, kInch},
    UnitEntry{"m/s^2", Dimension::kAcceleration, 1.0},
    UnitEntry{"mm/s^2", Dimension::kAcceleration, 1e-3},
    UnitEntry{"g", Dimension::kAcceleration, kStandardGravity},
    UnitEntry{"N", Dimension::kForce, 1.0},
    UnitEntry{"kN", Dimension::kForce, 1e3},
    UnitEntry{"daN", Dimension::kForce, 10.0},
    UnitEntry{"lbf", Dimension::kForce, kPoundForce},
    UnitEntry{"s", Dimension::kTime, 1.0},
    UnitEntry{"ms", Dimension::kTime, 1e-3},
    UnitEntry{"N/m", Dimension::kStiffness, 1.0},
    UnitEntry{"N/mm", Dimension::kStiffness, 1e3},
    UnitEntry{"kN/m", Dimension::kStiffness, 1e3},
    UnitEntry{"kN/mm", Dimension::kStiffness, 1e6},
    UnitEntry{"N*s/m", Dimension::kDamping, 1.0},
    UnitEntry{"N.s/m", Dimension::kDamping, 1.0},
    UnitEntry{"Ns/m", Dimension::kDamping, 1.0},
    UnitEntry{"N*s/mm", Dimension::kDamping, 1e3},
    UnitEntry{"kN*s/m", Dimension::kDamping, 1e3},
    UnitEntry{"kg", Dimension::kMass, 1.0},
    UnitEntry{"t", Dimension::kMass, 1e3},
    UnitEntry{"Hz", Dimension::kFrequency, 1.0},
    UnitEntry{"V", Dimension::kVoltage, 1.0},
    UnitEntry{"mV", Dimension::kVoltage, 1e-3},
    UnitEntry{"A", Dimension::kCurrent, 1.0},
    UnitEntry{"mA", Dimension::kCurrent, 1e-3},
    UnitEntry{"K", Dimension::kTemperature, 1.0},
    UnitEntry{"degC", Dimension::kTemperature, 1.0, 273.15},  // ITS-90: 0 degC = 273.15 K
};

std::string QuotedSymbolList() {
  std::string list;
  for (const UnitEntry& entry : kUnits) {
    if (!list.empty()) list += ", ";
    list += std::string("'") + entry.symbol + "'";
  }
  return list;
}

}  // namespace

std::optional<Unit> LookupUnit(const std::string& symbol) {
  for (const UnitEntry& entry : kUnits) {
    if (symbol == entry.symbol) return Unit{symbol, entry.dimension, entry.to_si, entry.offset_si};
  }
  return std::nullopt;
}

const char* ToString(UnitSource source) {
  switch (source) {
    case UnitSource::kHeader: return "header";
    case UnitSource::kOption: return "option";
    case UnitSource::kAssumedSi: return "assumed SI";
    case UnitSource::kDimensionless: return "dimensionless";
  }
  return "unknown";
}

Unit ResolveUnit(const std::optional<std::string>& symbol, std::optional<Dimension> expected, const std::string& file,
                 int line, const std::string& field, const std::string& origin, bool assume_si, UnitSource* source) {
  UnitSource from = UnitSource::kOption;
  const Unit unit = [&] {
    if (!symbol) {
      const Dimension si = expected.value_or(Dimension::kDimensionless);
      if (si == Dimension::kDimensionless && expected) {
        from = UnitSource::kDimensionless;
      } else if (assume_si) {
        from = UnitSource::kAssumedSi;
      } else {
        const std::string example = expected ? SiSymbol(*expected) : "UNIT";
        throw InputError(file, line, field,
                         "no unit given: pass " + field + "='" + example + "' (the unit the values are in), or " +
                             "assume_si=True to read them in SI" + (expected ? " (" + example + ")" : "") +
                             "; units are never guessed");
      }
      return Unit{SiSymbol(si), si, 1.0};
    }
    try {
      return ParseUnit(*symbol);
    } catch (const InputError& error) {
      throw InputError(file, line, field, origin + ": " + error.what());
    }
  }();
  if (expected && unit.dimension != *expected) {
    throw InputError(file, line, field,
                     origin + ": '" + unit.symbol + "' measures " + DimensionName(unit.dimension) +
                         ", expected a unit of " + DimensionName(*expected) + " such as '" + SiSymbol(*expected) +
                         "'");
  }
  if (unit.offset_si != 0 && !expected) {
    char offset[32];
    std::snprintf(offset, sizeof offset, "%g", unit.offset_si);
    throw InputError(file, line, field,
                     origin + ": '" + unit.symbol + "' is offset from SI (" + SiSymbol(unit.dimension) + " = " +
                         unit.symbol + " + " + offset + "); only a temperature column takes it (--aux temperature=COL:" +
                         unit.symbol + ")");
  }
  if (source) *source = from;
  return unit;
}

Unit ParseUnit(const std::string& symbol, const std::string& context) {
  if (std::optional<Unit> unit = LookupUnit(symbol)) return *unit;
  throw InputError("", 0, context,
                   "unknown unit '" + symbol + "' (accepted: " + QuotedSymbolList() + ")");
}

const char* SiSymbol(Dimension dimension) {
  switch (dimension) {
    case Dimension::kDimensionless: return "1";
    case Dimension::kLength: return "m";
    case Dimension::kVelocity: return "m/s";
    case Dimension::kAcceleration: return "m/s^2";
    case Dimension::kForce: return "N";
    case Dimension::kTime: return "s";
    case Dimension::kStiffness: return "N/m";
    case Dimension::kDamping: return "N*s/m";
    case Dimension::kMass: return "kg";
    case Dimension::kFrequency: return "Hz";
    case Dimension::kVoltage: return "V";
    case Dimension::kCurrent: return "A";
    case Dimension::kTemperature: return "K";
  }
  return "?";  // unreachable for valid enumerators
}

const char* DimensionName(Dimension dimension) {
  switch (dimension) {
    case Dimension::kDimensionless: return "dimensionless";
    case Dimension::kLength: return "length";
    case Dimension::kVelocity: return "velocity";
    case Dimension::kAcceleration: return "acceleration";
    case Dimension::kForce: return "force";
    case Dimension::kTime: return "time";
    case Dimension::kStiffness: return "stiffness";
    case Dimension::kDamping: return "damping";
    case Dimension::kMass: return "mass";
    case Dimension::kFrequency: return "frequency";
    case Dimension::kVoltage: return "voltage";
    case Dimension::kCurrent: return "current";
    case Dimension::kTemperature: return "temperature";
  }
  return "unknown dimension";  // unreachable for valid enumerators
}

std::vector<std::string> KnownUnitSymbols() {
  std::vector<std::string> symbols;
  symbols.reserve(kUnits.size());
  for (const UnitEntry& entry : kUnits) symbols.emplace_back(entry.symbol);
  return symbols;
}

}  // namespace qcar::model
