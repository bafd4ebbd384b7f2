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
using Lines = std::vector<int>;

const std::optional<std::string> kNoOverride;

// Every cell as text, row by row (through the column accessor).
Rows Cells(const Table& table) {
  Rows rows(static_cast<std::size_t>(table.RowCount()));
  for (int c = 0; c < table.ColumnCount(); ++c) {
    const std::vector<std::string> column = table.TextColumn(c);
    EXPECT_EQ(column.size(), rows.size());
    for (std::size_t r = 0; r < column.size() && r < rows.size(); ++r) rows[r].push_back(column[r]);
  }
  return rows;
}

Lines LinesOf(const Table& table) {
  Lines lines;
  for (int r = 0; r < table.RowCount(); ++r) lines.push_back(table.LineOfRow(r));
  return lines;
}

NumericColumn Select(const std::string& text, const std::string& spec,
                     std::optional<Dimension> expected = std::nullopt,
                     const std::optional<std::string>& unit_override = kNoOverride,
                     const CsvOptions& options = {}) {
  return SelectColumn(ParseTable(text, "data.csv", options), spec, unit_override, expected);
}

InputError SelectError(const std::string& text, const std::string& spec,
                       std::optional<Dimension> expected = std::nullopt,
                       const std::optional<std::string>& unit_override = kNoOverride,
                       const CsvOptions& options = {}) {
  return CatchInputError([&] { Select(text, spec, expected, unit_override, options); });
}

// ------------------------------------------------------------ format

TEST(Table, CommaSeparatedWithHeaderAndUnits) {
  const Table table = ParseTable("x [mm],force (kN),note\n1,2,a\n3,4,b\n", "data.csv");
  EXPECT_EQ(table.path(), "data.csv");
  EXPECT_TRUE(table.has_header());
  EXPECT_EQ(table.header_line(), 1);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "force", "note"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"mm", "kN", ""}));
  EXPECT_EQ(Cells(table), (Rows{{"1", "2", "a"}, {"3", "4", "b"}}));
  EXPECT_EQ(LinesOf(table), (Lines{2, 3}));
  EXPECT_EQ(table.ColumnCount(), 3);
  EXPECT_EQ(table.RowCount(), 2);
}

TEST(Table, SemicolonSeparated) {
  const Table table = ParseTable("x;y\n1.5;2\n", "data.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(Cells(table), (Rows{{"1.5", "2"}}));
}

TEST(Table, TabSeparatedWithCommasInsideCells) {
  const Table table = ParseTable("x\tforce, measured [N]\n1\t2\n", "data.tsv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "force, measured"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"", "N"}));
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}}));
}

TEST(Table, SingleColumnHasNoDelimiter) {
  const Table table = ParseTable("force\n1\n2\n", "data.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"force"}));
  EXPECT_EQ(Cells(table), (Rows{{"1"}, {"2"}}));
}

TEST(Table, CrlfLineEndingsAndByteOrderMark) {
  const Table table = ParseTable("\xEF\xBB\xBFx [mm],y\r\n1,2\r\n3,4\r\n", "data.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"mm", ""}));
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}, {"3", "4"}}));
  EXPECT_EQ(LinesOf(table), (Lines{2, 3}));
}

TEST(Table, ByteOrderMarkBeforeDataWithoutHeader) {
  const Table table = ParseTable(
      "\xEF\xBB\xBF"
      "1,2\n",
      "data.csv");
  EXPECT_FALSE(table.has_header());
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}}));
}

TEST(Table, CommentsAndBlankLinesAreSkippedButCounted) {
  const Table table = ParseTable(
      "# rig 4, run 2\n\n   # indented comment\nx,y\n\n1,2\n  \t \n# mid\n3,4", "data.csv");
  EXPECT_EQ(table.header_line(), 4);
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}, {"3", "4"}}));
  EXPECT_EQ(LinesOf(table), (Lines{6, 9}));
}

TEST(Table, BlanksAroundCellsAreTrimmed) {
  const Table table = ParseTable("  x [ mm ] ,  y \n 1 , 2\t\n", "data.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"mm", ""}));
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}}));
}

TEST(Table, WithoutHeaderColumnsAreNumbered) {
  // WebPlotDigitizer's export: numbers from the first line on.
  const Table table = ParseTable("0.5,10\n1.0,20\n", "wpd.csv");
  EXPECT_FALSE(table.has_header());
  EXPECT_EQ(table.header_line(), 0);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"1", "2"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"", ""}));
  EXPECT_EQ(LinesOf(table), (Lines{1, 2}));
  EXPECT_EQ(table.ColumnLabel(1), "column 2");

  const NumericColumn y = SelectColumn(table, "2", kNoOverride, Dimension::kForce);
  EXPECT_EQ(y.name, "2");
  EXPECT_EQ(y.values, (std::vector<double>{10, 20}));
}

TEST(Table, BadNumberInFirstRowIsReportedNotTakenForHeader) {
  const std::string text = "1,nan\n2,3\n";
  EXPECT_FALSE(ParseTable(text, "data.csv").has_header());
  ExpectErrorAt(SelectError(text, "2"), "data.csv", 1, "column 2", "NaN");
}

TEST(Table, EmptyCellInFirstRowDoesNotMakeAHeader) {
  const std::string text = "1,\n2,3\n";
  EXPECT_FALSE(ParseTable(text, "data.csv").has_header());
  ExpectErrorAt(SelectError(text, "2"), "data.csv", 1, "column 2", "empty cell");
}

TEST(Table, HeaderCellLabels) {
  const Table table = ParseTable("x,,y\n1,2,3\n", "data.csv");
  EXPECT_EQ(table.ColumnLabel(0), "x");
  EXPECT_EQ(table.ColumnLabel(1), "column 2");  // unnamed
}

// ------------------------------------------------------------ delimiters

TEST(Table, SemicolonHeaderSettlesTheDelimiterAndDecimalCommaIsExplained) {
  // The header holds no comma, so only ';' splits every row evenly.
  const std::string text = "x;y\n1,5;2,5\n";
  const Table table = ParseTable(text, "data.csv");
  EXPECT_EQ(table.format().delimiter, ';');
  EXPECT_EQ(Cells(table), (Rows{{"1,5", "2,5"}}));
  ExpectErrorAt(SelectError(text, "x"), "data.csv", 2, "x", "give --decimal-comma");
}

TEST(Table, TabWinsOverSemicolon) {
  const Table table = ParseTable("a;b\tc\n1\t2\n", "data.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"a;b", "c"}));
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
  ASSERT_TRUE(table.has_header());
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

// ------------------------------------------------------------ RFC 4180 quoting
// The cases follow RFC 4180 section 2; the expected cells are written out by
// hand here, not produced by any code of the reader.

TEST(TableRfc4180, QuotedHeaderAndCellsLikeExcelAndQuoteAll) {
  // Python's csv.QUOTE_ALL and R's write.csv quote every field, numbers too.
  const Table table = ParseTable("\"deflection (mm)\",\"force [N]\"\r\n\"1.5\",\"-2\"\r\n\"3\",\"4e1\"\r\n",
                                 "data.csv");
  EXPECT_TRUE(table.has_header());
  EXPECT_EQ(table.names(), (std::vector<std::string>{"deflection", "force"}));
  EXPECT_EQ(table.units(), (std::vector<std::string>{"mm", "N"}));
  const NumericColumn x = SelectColumn(table, "deflection", kNoOverride, Dimension::kLength);
  EXPECT_EQ(x.unit.symbol, "mm");
  EXPECT_EQ(x.values, (std::vector<double>{1.5, 3}));
  EXPECT_EQ(SelectColumn(table, "force", kNoOverride, {}).values, (std::vector<double>{-2, 40}));
}

TEST(TableRfc4180, QuotedNumbersInTheFirstRowMakeNoHeader) {
  const Table table = ParseTable("\"1\",\"2\"\n\"3\",\"4\"\n", "data.csv");
  EXPECT_FALSE(table.has_header());
  EXPECT_EQ(SelectColumn(table, "2", kNoOverride, {}).values, (std::vector<double>{2, 4}));
}

TEST(TableRfc4180, DelimiterInsideQuotesIsText) {
  const Table table = ParseTable("name,value\n\"Smith, J.\",3\n\"a,b,c\",4\n", "data.csv");
  EXPECT_EQ(table.format().delimiter, ',');
  EXPECT_EQ(Cells(table), (Rows{{"Smith, J.", "3"}, {"a,b,c", "4"}}));
}

TEST(TableRfc4180, DoubledQuotesStandForOneQuote) {
  const Table table = ParseTable("note,v\n\"say \"\"hi\"\"\",1\n\"\"\"\",2\n", "data.csv");
  EXPECT_EQ(Cells(table), (Rows{{"say \"hi\"", "1"}, {"\"", "2"}}));
  // A header cell with quotes inside still yields its name.
  EXPECT_EQ(ParseTable("\"the \"\"x\"\" [mm]\",y\n1,2\n", "d.csv").names(),
            (std::vector<std::string>{"the \"x\"", "y"}));
}

TEST(TableRfc4180, LineBreaksInsideQuotesKeepLineNumbersExact) {
  const std::string text = "note,v\n\"two\nlines\",1\n\"crlf\r\ninside\",2\nplain,oops\n";
  const Table table = ParseTable(text, "data.csv");
  EXPECT_EQ(Cells(table), (Rows{{"two\nlines", "1"}, {"crlf\r\ninside", "2"}, {"plain", "oops"}}));
  EXPECT_EQ(LinesOf(table), (Lines{2, 4, 6}));
  ExpectErrorAt(SelectError(text, "v"), "data.csv", 6, "v", "'oops' is not a number");
}

TEST(TableRfc4180, EmptyQuotedCellIsEmpty) {
  const std::string text = "x,y\n1,\"\"\n";
  EXPECT_EQ(Cells(ParseTable(text, "data.csv")), (Rows{{"1", ""}}));
  ExpectErrorAt(SelectError(text, "y"), "data.csv", 2, "y", "empty cell");
}

TEST(TableRfc4180, BlanksOutsideQuotesAreIgnoredInsideKept) {
  const Table table = ParseTable("a,b\n  \" x \"  ,\" 2\"\n", "data.csv");
  EXPECT_EQ(Cells(table), (Rows{{" x ", " 2"}}));
}

TEST(TableRfc4180, QuoteInsideAnUnquotedCellIsAnOrdinaryCharacter) {
  const Table table = ParseTable("size,v\n12\" wheel,1\n", "data.csv");
  EXPECT_EQ(Cells(table), (Rows{{"12\" wheel", "1"}}));
}

TEST(TableRfc4180, LastRowWithoutLineBreak) {
  const Table table = ParseTable("\"x\",\"y\"\r\n1,2\r\n3,\"4\"", "data.csv");
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}, {"3", "4"}}));
}

TEST(TableRfc4180, UnclosedQuoteNamesTheLineWhereItOpened) {
  const InputError error =
      CatchInputError([] { ParseTable("x,y\n1,2\n3,\"4\n5,6\n7,8\n", "data.csv"); });
  ExpectErrorAt(error, "data.csv", 3, "column 2", "never closed");
}

TEST(TableRfc4180, TextAfterAClosingQuoteIsAnError) {
  const InputError error = CatchInputError(
      [] { ParseTable("x,y\n1,2\n\"3\"4,5\n", "data.csv"); });
  ExpectErrorAt(error, "data.csv", 3, "column 1", "after a closing quote");
}

// ------------------------------------------------------------ real exports
// The layouts of measured benchmark files, reproduced on a few rows.

TEST(TableRealFormats, SilverboxQuotedHeaderAndTrailingDelimiter) {
  // SNLS80mV.csv: "V1","V2", then rows such as 0.0057756,0.009397,
  const Table table = ParseTable("\"V1\",\"V2\",\n0.0057756,0.009397,\n0.0066102,0.012971,\n", "sb.csv");
  EXPECT_TRUE(table.format().trailing_delimiter);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"V1", "V2"}));
  EXPECT_EQ(table.ColumnCount(), 2);
  EXPECT_EQ(SelectColumn(table, "V2", kNoOverride, {}).values, (std::vector<double>{0.009397, 0.012971}));
}

TEST(TableRealFormats, SilverboxSchroederWithEmptyUnusedColumns) {
  // Schroeder80mV.csv: two overload flags filled only on the first row.
  const std::string text =
      "\"Ovld2\",\"Ovld1\",\"V1\",\"V2\",\n0,0,0.0058855,0.033315,\n,,0.0060811,0.040618,\n"
      ",,0.0065579,0.028894,\n";
  const Table table = ParseTable(text, "schroeder.csv");
  EXPECT_EQ(table.ColumnCount(), 4);
  const std::vector<NumericColumn> columns =
      SelectColumns(table, {{"V1", kNoOverride, {}}, {"V2", kNoOverride, {}}});
  EXPECT_EQ(columns[0].values, (std::vector<double>{0.0058855, 0.0060811, 0.0065579}));
  EXPECT_EQ(columns[1].values, (std::vector<double>{0.033315, 0.040618, 0.028894}));
  ExpectErrorAt(CatchInputError([&] { SelectColumn(table, "Ovld1", kNoOverride, {}); }), "schroeder.csv", 3,
                "Ovld1", "empty cell");
}

TEST(TableRealFormats, DykeNeesMrDamperRecord) {
  // ranran_50_converted.csv: seven quoted names, a trailing comma, and the
  // sampling-rate column fs filled only on the first row.
  const std::string text =
      "\"t\",\"A\",\"D\",\"Y\",\"fs\",\"V\",\"F\",\n"
      "0,-32.3798,0.021147,2.2551,3004.8,7.8095,946.961,\n"
      "0.0003328,-31.0326,0.023891,2.2554,,7.5231,945.2964,\n"
      "0.0006656,-29.5357,0.026439,2.2554,,7.3596,943.2157,\n";
  const Table table = ParseTable(text, "ranran.csv");
  EXPECT_EQ(table.names(), (std::vector<std::string>{"t", "A", "D", "Y", "fs", "V", "F"}));
  EXPECT_EQ(LinesOf(table), (Lines{2, 3, 4}));
  const std::vector<NumericColumn> columns = SelectColumns(
      table, {{"t", kNoOverride, Dimension::kTime}, {"V", kNoOverride, {}}, {"F", kNoOverride, {}}});
  EXPECT_EQ(columns[0].values, (std::vector<double>{0, 0.0003328, 0.0006656}));
  EXPECT_EQ(columns[2].values, (std::vector<double>{946.961, 945.2964, 943.2157}));
}

TEST(TableRealFormats, GermanExcelExportWithDecimalComma) {
  // Excel in a German locale: BOM, ';', decimal commas, CRLF, quoted text.
  const std::string text = "\xEF\xBB\xBF\"Weg (mm)\";\"Kraft [N]\";Bemerkung\r\n1,5;-2,25;\"erste; Messung\"\r\n"
                           "10;3,125e2;\r\n";
  const CsvOptions german{'\0', true};
  const Table table = ParseTable(text, "de.csv", german);
  EXPECT_EQ(table.format().delimiter, ';');
  EXPECT_TRUE(table.format().delimiter_detected);
  EXPECT_TRUE(table.format().decimal_comma);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"Weg", "Kraft", "Bemerkung"}));
  EXPECT_EQ(table.format().Describe(), "delimiter ';' (detected), decimal comma");
  const NumericColumn weg = SelectColumn(table, "Weg", kNoOverride, Dimension::kLength);
  EXPECT_EQ(weg.unit.symbol, "mm");
  EXPECT_EQ(weg.values, (std::vector<double>{1.5, 10}));
  EXPECT_EQ(SelectColumn(table, "Kraft", kNoOverride, {}).values, (std::vector<double>{-2.25, 312.5}));
  // Without the option the first number says what to do.
  ExpectErrorAt(SelectError(text, "Weg"), "data.csv", 2, "Weg", "give --decimal-comma");
}

// ------------------------------------------------------------ decimal comma

TEST(TableDecimalComma, APointIsRefusedBecauseItCouldGroupThousands) {
  ExpectErrorAt(SelectError("x;y\n1.234;2\n", "x", std::nullopt, kNoOverride, CsvOptions{'\0', true}),
                "data.csv", 2, "x", "decimal point");
}

TEST(TableDecimalComma, QuotedCellsAllowACommaDelimiterToo) {
  const Table table = ParseTable("\"1,5\",\"-0,25\"\n\"2\",\"1e-1\"\n", "q.csv", CsvOptions{',', true});
  EXPECT_FALSE(table.has_header());
  EXPECT_EQ(SelectColumn(table, "1", kNoOverride, {}).values, (std::vector<double>{1.5, 2}));
  EXPECT_EQ(SelectColumn(table, "2", kNoOverride, {}).values, (std::vector<double>{-0.25, 0.1}));
}

TEST(TableDecimalComma, FirstRowOfDecimalCommaNumbersIsNotAHeader) {
  const Table table = ParseTable("1,5;2\n3;4,75\n", "q.csv", CsvOptions{'\0', true});
  EXPECT_FALSE(table.has_header());
  EXPECT_EQ(SelectColumn(table, "2", kNoOverride, {}).values, (std::vector<double>{2, 4.75}));
}

// ------------------------------------------------------------ delimiter choice

TEST(TableDelimiter, AmbiguityIsAnErrorNamingTheOption) {
  // Commas split every row into 3, semicolons into 2: which was meant?
  const std::string text = "1,5;2,5\n3,5;4,5\n";
  const InputError error = CatchInputError([&] { ParseTable(text, "data.csv"); });
  ExpectErrorAt(error, "data.csv", 0, "--delimiter", "cannot tell the delimiter");
  EXPECT_TRUE(Contains(error.what(), "',' and ';'")) << error.what();
  EXPECT_TRUE(Contains(error.what(), "--decimal-comma")) << error.what();
  // Either option settles it.
  EXPECT_EQ(ParseTable(text, "data.csv", CsvOptions{'\0', true}).format().delimiter, ';');
  const Table by_comma = ParseTable(text, "data.csv", CsvOptions{',', false});
  EXPECT_FALSE(by_comma.format().delimiter_detected);
  EXPECT_EQ(by_comma.ColumnCount(), 3);
  // "5;2" is not a number, so the first row is then a header.
  EXPECT_EQ(by_comma.names(), (std::vector<std::string>{"1", "5;2", "5"}));
  EXPECT_EQ(Cells(by_comma), (Rows{{"3", "5;4", "5"}}));
}

TEST(TableDelimiter, GivenDelimiterIsUsedAsIs) {
  const Table table = ParseTable("a|b,c\n1|2\n", "p.csv", CsvOptions{'|', false});
  EXPECT_EQ(table.names(), (std::vector<std::string>{"a", "b,c"}));
  EXPECT_EQ(table.format().Describe(), "delimiter '|' (given), decimal point");
  EXPECT_EQ(ParseTable("a\tb\n1\t2\n", "t.tsv", CsvOptions{'\t', false}).format().Describe(),
            "delimiter tab (given), decimal point");
}

TEST(TableDelimiter, QuotedDelimitersDoNotCount) {
  // Semicolons sit only inside quotes; commas split evenly.
  const Table table = ParseTable("\"a;b\",\"c;d\"\n\"1;\",2\n", "data.csv");
  EXPECT_EQ(table.format().delimiter, ',');
  EXPECT_EQ(table.names(), (std::vector<std::string>{"a;b", "c;d"}));
}

TEST(TableDelimiter, OnlyOneOccursInTheFirstRowThenTheRaggedRowIsNamed) {
  const InputError error = CatchInputError([] { ParseTable("x;y\n1;2\n3;4;5\n", "data.csv"); });
  ExpectErrorAt(error, "data.csv", 3, "column 3", "extra cell");
}

TEST(TableDelimiter, SingleColumnIsStated) {
  const Table table = ParseTable("force (N)\n1\n2\n", "data.csv");
  EXPECT_TRUE(table.format().single_column);
  EXPECT_EQ(table.format().Describe(), "one column (no delimiter), decimal point");
}

TEST(TableDelimiter, UnsupportedDelimiterIsRefused) {
  ExpectErrorAt(CatchInputError([] { ParseTable("a b\n1 2\n", "data.csv", CsvOptions{' ', false}); }), "data.csv",
                0, "--delimiter", "unsupported delimiter");
  EXPECT_EQ(ParseDelimiterName("tab"), '\t');
  EXPECT_EQ(ParseDelimiterName("\\t"), '\t');
  EXPECT_EQ(ParseDelimiterName(";"), ';');
  EXPECT_EQ(ParseDelimiterName("semicolon"), ';');
  EXPECT_EQ(ParseDelimiterName("x"), '\0');
  EXPECT_EQ(ParseDelimiterName(",,"), '\0');
}

// ------------------------------------------------------------ trailing delimiter

TEST(TableTrailingDelimiter, AnEmptyLastColumnEverywhereIsDropped) {
  const Table table = ParseTable("x,y,\r\n1,2,\r\n3,4,\r\n", "data.csv");
  EXPECT_TRUE(table.format().trailing_delimiter);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(Cells(table), (Rows{{"1", "2"}, {"3", "4"}}));
  // Without a header too.
  const Table bare = ParseTable("1;2;\n3;4;\n", "bare.csv");
  EXPECT_EQ(bare.ColumnCount(), 2);
  EXPECT_EQ(SelectColumn(bare, "2", kNoOverride, {}).values, (std::vector<double>{2, 4}));
}

TEST(TableTrailingDelimiter, ALastColumnWithAValueIsKept) {
  const Table table = ParseTable("x,y,\n1,2,\n3,4,5\n", "data.csv");
  EXPECT_FALSE(table.format().trailing_delimiter);
  EXPECT_EQ(table.ColumnCount(), 3);
  EXPECT_EQ(table.ColumnLabel(2), "column 3");
}

TEST(TableTrailingDelimiter, ARowWithoutItIsRagged) {
  ExpectErrorAt(CatchInputError([] { ParseTable("x,y,\n1,2,\n3,4\n", "data.csv"); }), "data.csv", 3,
                "column 3", "missing cell");
}

// ------------------------------------------------------------ selecting several columns

TEST(TableSelect, OnePassReportsTheFirstBadCellInFileOrder) {
  const std::string text = "a,b,c\n1,2,3\n4,5,x\n6,y,7\n";
  const Table table = ParseTable(text, "data.csv");
  ExpectErrorAt(CatchInputError([&] {
                  SelectColumns(table, {{"a", kNoOverride, {}}, {"b", kNoOverride, {}}, {"c", kNoOverride, {}}});
                }),
                "data.csv", 3, "c", "'x' is not a number");
  // The same column twice gets the same values.
  const std::vector<NumericColumn> twice =
      SelectColumns(table, {{"a", kNoOverride, {}}, {"1", kNoOverride, {}}});
  EXPECT_EQ(twice[0].values, (std::vector<double>{1, 4, 6}));
  EXPECT_EQ(twice[1].values, twice[0].values);
  EXPECT_EQ(twice[1].index, 0);
}

TEST(TableSelect, ResolveColumnReadsNoCell) {
  const Table table = ParseTable("x [mm],F\nnot a number,1\n", "data.csv");
  const ColumnChoice choice = ResolveColumn(table, {"x", kNoOverride, Dimension::kLength});
  EXPECT_EQ(choice.index, 0);
  EXPECT_EQ(choice.unit.symbol, "mm");
}

TEST(TableSelect, ToSiInPlaceEqualsTheCopy) {
  const NumericColumn x = Select("x [mm]\n10\n-20\n", "x", Dimension::kLength);
  const std::vector<double> copy = x.ToSi();
  NumericColumn moved = x;
  EXPECT_EQ(std::move(moved).ToSi(), copy);
  EXPECT_EQ(copy, (std::vector<double>{10 * 1e-3, -20 * 1e-3}));
}

TEST(TableSelect, LongBadCellsAreCutShortInMessages) {
  const std::string junk(500, 'z');
  const InputError error = SelectError("v\n" + junk + "\n", "v");
  EXPECT_LT(std::string(error.what()).size(), 200u) << error.what();
  EXPECT_TRUE(Contains(error.what(), "zzz...")) << error.what();
}

TEST(TableSelect, CellsOfEveryLengthSplitAtTheRightByte) {
  // Cells of 1 to 40 characters, UTF-8 included, so that delimiters and line
  // ends fall at every offset of the reader's 8-byte steps.
  std::string text = "a;b\n";
  Rows expected;
  for (int length = 1; length <= 40; ++length) {
    std::string left(static_cast<std::size_t>(length), 'x');
    left[0] = '\xC3';  // the first byte of a two-byte UTF-8 letter, over 0x7F
    std::string right(static_cast<std::size_t>(41 - length), 'y');
    text += left + ";" + right + "\n";
    expected.push_back({left, right});
  }
  const Table table = ParseTable(text, "lengths.csv");
  EXPECT_EQ(table.format().delimiter, ';');
  EXPECT_EQ(Cells(table), expected);
}

// ------------------------------------------------------------ files

TEST(Table, ReadTableFromFile) {
  const ScratchDir dir;
  const std::string path = dir.File("rig.csv");
  std::ofstream(path, std::ios::binary) << "\xEF\xBB\xBF# exported\r\nx [mm];F [N]\r\n1;2\r\n";
  const Table table = ReadTable(path);
  EXPECT_EQ(table.path(), path);
  EXPECT_EQ(table.names(), (std::vector<std::string>{"x", "F"}));
  EXPECT_EQ(LinesOf(table), (Lines{3}));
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
