#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "model/error.h"
#include "model/table.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::Contains;
using testing::ExpectErrorAt;
using testing::ScratchDir;

using Rows = std::vector<std::vector<std::string>>;

const std::optional<std::string> kNoOverride;

NumericColumn Select(const std::string& text, const std::string& spec,
                     std::optional<Dimension> expected = std::nullopt,
                     const std::optional<std::string>& unit_override = kNoOverride) {
  return SelectColumn(ParseTable(text, "data.csv"), spec, unit_override, expected);
}

InputError SelectError(const std::string& text, const std::string& spec,
                       std::optional<Dimension> expected = std::nullopt,
                       const std::optional<std::string>& unit_override = kNoOverride) {
  return CatchInputError([&] { Select(text, spec, expected, unit_override); });
}

// ------------------------------------------------------------ format

TEST(Table, CommaSeparatedWithHeaderAndUnits) {
  const Table table = ParseTable("x [mm],force (kN),note\n1,2,a\n3,4,b\n", "data.csv");
  EXPECT_EQ(table.path, "data.csv");
  EXPECT_TRUE(table.has_header);
  EXPECT_EQ(table.header_line, 1);
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "force", "note"}));
  EXPECT_EQ(table.units, (std::vector<std::string>{"mm", "kN", ""}));
  EXPECT_EQ(table.cells, (Rows{{"1", "2", "a"}, {"3", "4", "b"}}));
  EXPECT_EQ(table.line_numbers, (std::vector<int>{2, 3}));
  EXPECT_EQ(table.ColumnCount(), 3);
  EXPECT_EQ(table.RowCount(), 2);
}

TEST(Table, SemicolonSeparated) {
  const Table table = ParseTable("x;y\n1.5;2\n", "data.csv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(table.cells, (Rows{{"1.5", "2"}}));
}

TEST(Table, TabSeparatedWithCommasInsideCells) {
  const Table table = ParseTable("x\tforce, measured [N]\n1\t2\n", "data.tsv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "force, measured"}));
  EXPECT_EQ(table.units, (std::vector<std::string>{"", "N"}));
  EXPECT_EQ(table.cells, (Rows{{"1", "2"}}));
}

TEST(Table, SingleColumnHasNoDelimiter) {
  const Table table = ParseTable("force\n1\n2\n", "data.csv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"force"}));
  EXPECT_EQ(table.cells, (Rows{{"1"}, {"2"}}));
}

TEST(Table, CrlfLineEndingsAndByteOrderMark) {
  const Table table = ParseTable("\xEF\xBB\xBFx [mm],y\r\n1,2\r\n3,4\r\n", "data.csv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(table.units, (std::vector<std::string>{"mm", ""}));
  EXPECT_EQ(table.cells, (Rows{{"1", "2"}, {"3", "4"}}));
  EXPECT_EQ(table.line_numbers, (std::vector<int>{2, 3}));
}

TEST(Table, ByteOrderMarkBeforeDataWithoutHeader) {
  const Table table = ParseTable(
      "\xEF\xBB\xBF"
      "1,2\n",
      "data.csv");
  EXPECT_FALSE(table.has_header);
  EXPECT_EQ(table.cells, (Rows{{"1", "2"}}));
}

TEST(Table, CommentsAndBlankLinesAreSkippedButCounted) {
  const Table table = ParseTable(
      "# rig 4, run 2\n\n   # indented comment\nx,y\n\n1,2\n  \t \n# mid\n3,4", "data.csv");
  EXPECT_EQ(table.header_line, 4);
  EXPECT_EQ(table.cells, (Rows{{"1", "2"}, {"3", "4"}}));
  EXPECT_EQ(table.line_numbers, (std::vector<int>{6, 9}));
}

TEST(Table, BlanksAroundCellsAreTrimmed) {
  const Table table = ParseTable("  x [ mm ] ,  y \n 1 , 2\t\n", "data.csv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(table.units, (std::vector<std::string>{"mm", ""}));
  EXPECT_EQ(table.cells, (Rows{{"1", "2"}}));
}

TEST(Table, WithoutHeaderColumnsAreNumbered) {
  // WebPlotDigitizer's export: numbers from the first line on.
  const Table table = ParseTable("0.5,10\n1.0,20\n", "wpd.csv");
  EXPECT_FALSE(table.has_header);
  EXPECT_EQ(table.header_line, 0);
  EXPECT_EQ(table.names, (std::vector<std::string>{"1", "2"}));
  EXPECT_EQ(table.units, (std::vector<std::string>{"", ""}));
  EXPECT_EQ(table.line_numbers, (std::vector<int>{1, 2}));
  EXPECT_EQ(table.ColumnLabel(1), "column 2");

  const NumericColumn y = SelectColumn(table, "2", kNoOverride, Dimension::kForce);
  EXPECT_EQ(y.name, "2");
  EXPECT_EQ(y.values, (std::vector<double>{10, 20}));
  EXPECT_EQ(y.line_numbers, (std::vector<int>{1, 2}));
}

TEST(Table, BadNumberInFirstRowIsReportedNotTakenForHeader) {
  const std::string text = "1,nan\n2,3\n";
  EXPECT_FALSE(ParseTable(text, "data.csv").has_header);
  ExpectErrorAt(SelectError(text, "2"), "data.csv", 1, "column 2", "NaN");
}

TEST(Table, EmptyCellInFirstRowDoesNotMakeAHeader) {
  const std::string text = "1,\n2,3\n";
  EXPECT_FALSE(ParseTable(text, "data.csv").has_header);
  ExpectErrorAt(SelectError(text, "2"), "data.csv", 1, "column 2", "empty cell");
}

TEST(Table, HeaderCellLabels) {
  const Table table = ParseTable("x,,y\n1,2,3\n", "data.csv");
  EXPECT_EQ(table.ColumnLabel(0), "x");
  EXPECT_EQ(table.ColumnLabel(1), "column 2");  // unnamed
}

// ------------------------------------------------------------ delimiters

TEST(Table, SemicolonWinsOverCommaSoDecimalCommaIsExplained) {
  const std::string text = "x;y\n1,5;2,5\n";
  const Table table = ParseTable(text, "data.csv");
  EXPECT_EQ(table.cells, (Rows{{"1,5", "2,5"}}));
  ExpectErrorAt(SelectError(text, "x"), "data.csv", 2, "x", "decimal commas are not supported");
}

TEST(Table, TabWinsOverSemicolon) {
  const Table table = ParseTable("a;b\tc\n1\t2\n", "data.csv");
  EXPECT_EQ(table.names, (std::vector<std::string>{"a;b", "c"}));
}

// ------------------------------------------------------------ columns

TEST(Table, FindColumnExactThenCaseInsensitive) {
  const Table table = ParseTable("x,X,Force\n1,2,3\n", "data.csv");
  EXPECT_EQ(table.FindColumn("x"), 0);
  EXPECT_EQ(table.FindColumn("X"), 1);
  EXPECT_EQ(table.FindColumn("force"), 2);
  EXPECT_EQ(table.FindColumn("FORCE"), 2);
  EXPECT_EQ(table.FindColumn("3"), 2);  // by index: no column is named "3"
}

TEST(Table, NameTakesPrecedenceOverIndex) {
  const Table table = ParseTable("2,a,b\n1,2,3\n", "data.csv");
  ASSERT_TRUE(table.has_header);
  EXPECT_EQ(table.FindColumn("2"), 0);
  EXPECT_EQ(table.FindColumn("3"), 2);
}

TEST(Table, MissingColumnListsAvailableOnes) {
  const Table table = ParseTable("# note\nx [mm],force\n1,2\n", "data.csv");
  const InputError error = CatchInputError([&] { table.FindColumn("speed"); });
  ExpectErrorAt(error, "data.csv", 2, "speed", "no column");
  EXPECT_TRUE(Contains(error.what(), "1 'x'")) << error.what();
  EXPECT_TRUE(Contains(error.what(), "2 'force'")) << error.what();
}

TEST(Table, MissingColumnWithoutHeaderSuggestsIndices) {
  const Table table = ParseTable("\n1,2\n", "wpd.csv");
  ExpectErrorAt(CatchInputError([&] { table.FindColumn("x"); }), "wpd.csv", 2, "x",
                "select by index");
}

TEST(Table, ColumnIndexOutOfRange) {
  const Table table = ParseTable("1,2\n", "wpd.csv");
  for (const char* spec : {"3", "0", "-1", "1.0"}) {
    ExpectErrorAt(CatchInputError([&] { table.FindColumn(spec); }), "wpd.csv", 1, spec,
                  "available: 1, 2");
  }
  ExpectErrorAt(CatchInputError([&] { table.FindColumn("3"); }), "wpd.csv", 1, "3",
                "the table has 2 columns");
}

TEST(Table, AmbiguousNamesAskForAnIndex) {
  const Table duplicate = ParseTable("x,y,x\n1,2,3\n", "data.csv");
  ExpectErrorAt(CatchInputError([&] { duplicate.FindColumn("x"); }), "data.csv", 1, "x",
                "matches columns 1, 3");
  const Table by_case = ParseTable("Force,FORCE\n1,2\n", "data.csv");
  ExpectErrorAt(CatchInputError([&] { by_case.FindColumn("force"); }), "data.csv", 1, "force",
                "select one by index");
  EXPECT_EQ(by_case.FindColumn("FORCE"), 1);  // an exact match is not ambiguous
}

// ------------------------------------------------------------ structure errors

TEST(Table, RaggedRowNamesLineAndMissingColumn) {
  const InputError error = CatchInputError([] { ParseTable("x,y,z\n1,2,3\n4,5\n", "data.csv"); });
  ExpectErrorAt(error, "data.csv", 3, "z", "missing cell");
  EXPECT_TRUE(Contains(error.what(), "has 2 cells but the header (line 1) has 3")) << error.what();
}

TEST(Table, RaggedRowWithExtraCell) {
  const InputError error =
      CatchInputError([] { ParseTable("1,2\r\n3,4\r\n5,6,7\r\n", "wpd.csv"); });
  ExpectErrorAt(error, "wpd.csv", 3, "column 3", "extra cell");
  EXPECT_TRUE(Contains(error.what(), "the first row (line 1)")) << error.what();
}

TEST(Table, EmptyFileIsAnError) {
  for (const char* text : {"", "\n\n", "\xEF\xBB\xBF", "# only a comment\n", "\r\n  \r\n"}) {
    ExpectErrorAt(CatchInputError([&] { ParseTable(text, "empty.csv"); }), "empty.csv", 0, "",
                  "no data rows");
  }
}

TEST(Table, HeaderWithoutDataIsAnError) {
  ExpectErrorAt(CatchInputError([] { ParseTable("# c\nx,y\n# nothing else\n", "data.csv"); }),
                "data.csv", 2, "", "no data rows");
}

// ------------------------------------------------------------ numbers

TEST(Table, AcceptedNumberForms) {
  const NumericColumn column = Select("v\n-1.5\n+2\n.5\n3.\n3e-4\n1E3\n-0\n1e-400\n", "v");
  ASSERT_EQ(column.values.size(), 8u);
  EXPECT_EQ(column.values[0], -1.5);
  EXPECT_EQ(column.values[1], 2.0);
  EXPECT_EQ(column.values[2], 0.5);
  EXPECT_EQ(column.values[3], 3.0);
  EXPECT_EQ(column.values[4], 3e-4);
  EXPECT_EQ(column.values[5], 1000.0);
  EXPECT_EQ(column.values[6], 0.0);
  EXPECT_TRUE(std::signbit(column.values[6]));
  EXPECT_EQ(column.values[7], 0.0);  // underflow rounds to zero
  EXPECT_EQ(column.line_numbers, (std::vector<int>{2, 3, 4, 5, 6, 7, 8, 9}));
}

struct BadCell {
  const char* cell;
  const char* explanation;
};

TEST(Table, BadCellsNameFileLineAndColumn) {
  const BadCell cases[] = {
      {"", "empty cell"},
      {"abc", "'abc' is not a number"},
      {"1.5abc", "'1.5abc' is not a number"},
      {"1.5 2", "'1.5 2' is not a number"},
      {"0x10", "not a number"},
      {"1e", "not a number"},
      {"--1", "not a number"},
      {"+-1", "not a number"},
      {"+", "not a number"},
      {"nan", "NaN"},
      {"NaN", "NaN"},
      {"-nan", "NaN"},
      {"NAN(123)", "NaN"},
      {"inf", "infinite"},
      {"-Inf", "infinite"},
      {"INFINITY", "infinite"},
      {"+infinity", "infinite"},
      {"1e400", "beyond the range"},
      {"-1e400", "beyond the range"},
  };
  for (const BadCell& c : cases) {
    SCOPED_TRACE(c.cell);
    const std::string text = std::string("# rig\nx [mm],y\n1,2\n") + "3," + c.cell + "\n5,6\n";
    ExpectErrorAt(SelectError(text, "y"), "data.csv", 4, "y", c.explanation);
    // The same cell in a column nobody asked for is not an error.
    EXPECT_EQ(Select(text, "x").values, (std::vector<double>{1, 3, 5}));
  }
}

TEST(Table, DecimalCommaInCommaFileGivesRaggedRow) {
  // "1,5" splits into two cells: a ragged row, not a silent 1.
  ExpectErrorAt(CatchInputError([] { ParseTable("x,y\n1,5,2\n", "data.csv"); }), "data.csv", 2,
                "column 3", "extra cell");
}

// ------------------------------------------------------------ units

TEST(Table, HeaderUnitIsUsedAndConvertedToSi) {
  const NumericColumn x = Select("x [mm],F (kN)\n10,1.5\n-20,2\n", "x", Dimension::kLength);
  EXPECT_EQ(x.name, "x");
  EXPECT_EQ(x.unit.symbol, "mm");
  EXPECT_EQ(x.unit.dimension, Dimension::kLength);
  EXPECT_EQ(x.values, (std::vector<double>{10, -20}));  // kept in the given unit
  EXPECT_EQ(x.ToSi(), (std::vector<double>{10 * 1e-3, -20 * 1e-3}));

  const NumericColumn force = Select("x [mm],F (kN)\n10,1.5\n-20,2\n", "f", Dimension::kForce);
  EXPECT_EQ(force.unit.symbol, "kN");
  EXPECT_EQ(force.ToSi(), (std::vector<double>{1500, 2000}));
}

TEST(Table, OverrideBeatsHeaderUnit) {
  const NumericColumn x =
      Select("x [mm]\n10\n", "x", Dimension::kLength, std::optional<std::string>("cm"));
  EXPECT_EQ(x.unit.symbol, "cm");
  EXPECT_EQ(x.ToSi(), (std::vector<double>{10 * 0.01}));
}

TEST(Table, NoUnitMeansSiForTheExpectedDimension) {
  const NumericColumn v = Select("v,F\n0.5,1\n", "v", Dimension::kVelocity);
  EXPECT_EQ(v.unit.symbol, "m/s");
  EXPECT_EQ(v.unit.dimension, Dimension::kVelocity);
  EXPECT_EQ(v.unit.to_si, 1.0);
  EXPECT_EQ(v.ToSi(), (std::vector<double>{0.5}));
}

TEST(Table, NoUnitAndNoExpectationIsDimensionless) {
  const NumericColumn v = Select("v,F\n0.5,1\n", "v");
  EXPECT_EQ(v.unit.dimension, Dimension::kDimensionless);
  EXPECT_EQ(v.unit.to_si, 1.0);
  // Without an expected dimension any known unit is accepted.
  EXPECT_EQ(Select("v [mm/s]\n3\n", "v").unit.dimension, Dimension::kVelocity);
}

TEST(Table, HeaderUnitOfWrongDimension) {
  ExpectErrorAt(SelectError("#\nx [mm/s],F\n1,2\n", "x", Dimension::kLength), "data.csv", 2, "x",
                "'mm/s' measures velocity, expected a unit of length");
}

TEST(Table, OverrideOfWrongDimension) {
  ExpectErrorAt(SelectError("x [mm],F\n1,2\n", "x", Dimension::kLength, std::string("kN")),
                "data.csv", 0, "x", "'kN' measures force");
}

TEST(Table, UnknownHeaderUnitNamesLineAndColumn) {
  const std::string text = "\nx (compression positive),F\n1,2\n";
  const InputError error = SelectError(text, "x", Dimension::kLength);
  ExpectErrorAt(error, "data.csv", 2, "x", "unknown unit 'compression positive'");
  EXPECT_TRUE(Contains(error.what(), "header")) << error.what();
  // A note in brackets is harmless while the column is not used or its unit is given.
  EXPECT_NO_THROW(Select(text, "F", Dimension::kForce));
  EXPECT_NO_THROW(Select(text, "x", Dimension::kLength, std::string("mm")));
}

TEST(Table, UnknownOverrideUnit) {
  ExpectErrorAt(SelectError("x,F\n1,2\n", "F", Dimension::kForce, std::string("kgf")), "data.csv",
                0, "F", "unknown unit 'kgf'");
}

// ------------------------------------------------------------ files

TEST(Table, ReadTableFromFile) {
  const ScratchDir dir;
  const std::string path = dir.File("rig.csv");
  std::ofstream(path, std::ios::binary) << "\xEF\xBB\xBF# exported\r\nx [mm];F [N]\r\n1;2\r\n";
  const Table table = ReadTable(path);
  EXPECT_EQ(table.path, path);
  EXPECT_EQ(table.names, (std::vector<std::string>{"x", "F"}));
  EXPECT_EQ(table.line_numbers, (std::vector<int>{3}));
  ExpectErrorAt(CatchInputError([&] { ReadTable(path + ".missing"); }), path + ".missing", 0, "",
                "cannot open");
}

TEST(Table, ErrorsFromFilesNameThePath) {
  const ScratchDir dir;
  const std::string path = dir.File("bad.csv");
  std::ofstream(path, std::ios::binary) << "x,y\n1,2\n3,oops\n";
  ExpectErrorAt(CatchInputError([&] { SelectColumn(ReadTable(path), "y", kNoOverride, {}); }), path,
                3, "y", "'oops' is not a number");
}

}  // namespace
}  // namespace qcar::model
