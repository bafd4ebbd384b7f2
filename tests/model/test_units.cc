#include <gtest/gtest.h>

#include <algorithm>

#include "model/error.h"
#include "model/units.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::Contains;

constexpr Dimension kAllDimensions[] = {
    Dimension::kDimensionless, Dimension::kLength,  Dimension::kVelocity,
    Dimension::kAcceleration,  Dimension::kForce,   Dimension::kTime,
    Dimension::kStiffness,     Dimension::kDamping, Dimension::kMass,
    Dimension::kFrequency, Dimension::kVoltage, Dimension::kCurrent, Dimension::kTemperature,
};

TEST(Units, EveryDocumentedSymbolParses) {
  const std::vector<std::string> documented = {
      "",      "1",     "m",    "cm",     "mm",     "um",   "in",   "m/s",
      "mm/s",  "cm/s",  "in/s", "m/s^2",  "mm/s^2", "g",    "N",    "kN",
      "daN",   "lbf",   "s",    "ms",     "N/m",    "N/mm", "kN/m", "kN/mm",
      "N*s/m", "N.s/m", "Ns/m", "N*s/mm", "kN*s/m", "kg",   "t",    "Hz",
      "V",     "mV",    "A",    "mA",     "K",      "degC"};
  EXPECT_EQ(KnownUnitSymbols(), documented);
  for (const std::string& symbol : documented) {
    const Unit unit = ParseUnit(symbol);
    EXPECT_EQ(unit.symbol, symbol);
    EXPECT_GT(unit.to_si, 0.0) << symbol;
  }
}

struct UnitCase {
  const char* symbol;
  Dimension dimension;
  double to_si;
};

TEST(Units, FactorsAndDimensions) {
  const UnitCase cases[] = {
      {"", Dimension::kDimensionless, 1.0},
      {"1", Dimension::kDimensionless, 1.0},
      {"m", Dimension::kLength, 1.0},
      {"cm", Dimension::kLength, 0.01},
      {"mm", Dimension::kLength, 0.001},
      {"um", Dimension::kLength, 1e-6},
      {"in", Dimension::kLength, 0.0254},
      {"m/s", Dimension::kVelocity, 1.0},
      {"mm/s", Dimension::kVelocity, 0.001},
      {"cm/s", Dimension::kVelocity, 0.01},
      {"in/s", Dimension::kVelocity, 0.0254},
      {"m/s^2", Dimension::kAcceleration, 1.0},
      {"mm/s^2", Dimension::kAcceleration, 0.001},
      {"g", Dimension::kAcceleration, 9.80665},
      {"N", Dimension::kForce, 1.0},
      {"kN", Dimension::kForce, 1000.0},
      {"daN", Dimension::kForce, 10.0},
      {"lbf", Dimension::kForce, 4.4482216152605},
      {"s", Dimension::kTime, 1.0},
      {"ms", Dimension::kTime, 0.001},
      {"N/m", Dimension::kStiffness, 1.0},
      {"N/mm", Dimension::kStiffness, 1000.0},
      {"kN/m", Dimension::kStiffness, 1000.0},
      {"kN/mm", Dimension::kStiffness, 1e6},
      {"N*s/m", Dimension::kDamping, 1.0},
      {"N.s/m", Dimension::kDamping, 1.0},
      {"Ns/m", Dimension::kDamping, 1.0},
      {"N*s/mm", Dimension::kDamping, 1000.0},
      {"kN*s/m", Dimension::kDamping, 1000.0},
      {"kg", Dimension::kMass, 1.0},
      {"t", Dimension::kMass, 1000.0},
      {"Hz", Dimension::kFrequency, 1.0},
      {"V", Dimension::kVoltage, 1.0},
      {"mV", Dimension::kVoltage, 0.001},
      {"A", Dimension::kCurrent, 1.0},
      {"mA", Dimension::kCurrent, 0.001},
      {"K", Dimension::kTemperature, 1.0},
      {"degC", Dimension::kTemperature, 1.0},
  };
  for (const UnitCase& c : cases) {
    const Unit unit = ParseUnit(c.symbol);
    EXPECT_EQ(unit.dimension, c.dimension) << c.symbol;
    EXPECT_EQ(unit.to_si, c.to_si) << c.symbol;
  }
}

TEST(Units, CelsiusIsOffsetAndTakenOnlyForATemperature) {
  // ITS-90: 0 degC = 273.15 K; 20 degC = 293.15 K; a difference converts by the factor alone.
  EXPECT_DOUBLE_EQ(ParseUnit("degC").ToSi(20.0), 293.15);
  EXPECT_EQ(ParseUnit("degC").ToSi(-273.15), 0.0);
  EXPECT_EQ(ParseUnit("K").ToSi(20.0), 20.0);
  EXPECT_EQ(ParseUnit("mA").ToSi(250.0), 0.25);
  EXPECT_EQ(ResolveUnit(std::string("degC"), Dimension::kTemperature, "f.csv", 1, "temp", "header", false).offset_si,
            273.15);
  // A column of no stated dimension is converted by a factor: degC is refused there.
  try {
    ResolveUnit(std::string("degC"), std::nullopt, "f.csv", 1, "temp", "header", false);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'degC' is offset from SI (K = degC + 273.15)"), std::string::npos) << e.what();
  }
}

TEST(Units, SiSymbolOfEveryDimensionIsItsOwnUnit) {
  for (Dimension dimension : kAllDimensions) {
    const Unit unit = ParseUnit(SiSymbol(dimension));
    EXPECT_EQ(unit.dimension, dimension) << SiSymbol(dimension);
    EXPECT_EQ(unit.to_si, 1.0) << SiSymbol(dimension);
  }
  EXPECT_STREQ(SiSymbol(Dimension::kLength), "m");
  EXPECT_STREQ(SiSymbol(Dimension::kDamping), "N*s/m");
  EXPECT_STREQ(SiSymbol(Dimension::kDimensionless), "1");
}

TEST(Units, DimensionNamesAreDistinctWords) {
  std::vector<std::string> names;
  for (Dimension dimension : kAllDimensions) names.emplace_back(DimensionName(dimension));
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::adjacent_find(names.begin(), names.end()), names.end());
  EXPECT_STREQ(DimensionName(Dimension::kVelocity), "velocity");
}

TEST(Units, UnknownSymbolNamesContextAndListsAcceptedOnes) {
  for (const char* symbol : {"MM", "furlong", " mm", "mm ", "kn", "N s/m"}) {
    const InputError error = CatchInputError([&] { ParseUnit(symbol, "--x-unit"); });
    const std::string what = error.what();
    EXPECT_EQ(error.field(), "--x-unit");
    EXPECT_TRUE(Contains(what, "'--x-unit'")) << what;
    EXPECT_TRUE(Contains(what, std::string("unknown unit '") + symbol + "'")) << what;
    EXPECT_TRUE(Contains(what, "'kN*s/m'")) << what;  // the list of accepted symbols
  }
}

TEST(Units, LookupDoesNotThrow) {
  EXPECT_FALSE(LookupUnit("furlong").has_value());
  ASSERT_TRUE(LookupUnit("kN").has_value());
  EXPECT_EQ(LookupUnit("kN")->to_si, 1000.0);
}

}  // namespace
}  // namespace qcar::model
