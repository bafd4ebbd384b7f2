#pragma once
// Reading measured data: delimited text as it comes from test rigs, spreadsheets
// and WebPlotDigitizer. The reader keeps every cell as text with its line number
// and converts only the columns a command asks for, so a stray note in a column
// nobody uses is not an error, while a bad number in a used one names its file,
// line and column.

#include <optional>
#include <string>
#include <vector>

#include "model/units.h"

namespace qcar::model {

// A delimited text table.
// Format accepted:
//  - delimiter: comma, semicolon or tab, detected from the first data or
//    header line (the one of the three that occurs; when several occur, tab
//    wins over semicolon and semicolon over comma, so "1,5;2,5" splits at the
//    semicolon); whitespace around cells is trimmed; quotes are not special;
//  - lines starting with '#' (after optional blanks) and blank lines are skipped;
//  - LF or CRLF line endings; a UTF-8 byte-order mark is ignored;
//  - a header row is present when any cell of the first non-comment row is not
//    a number; otherwise the table has no header and columns are known only by
//    1-based index (WebPlotDigitizer's CSV export is like that). Empty cells and
//    "nan"/"inf" count as numbers here, so that a bad first data row is
//    reported as a bad value rather than silently taken for a header;
//  - a header cell may carry its unit in brackets or parentheses:
//    "x [mm]", "force (kN)". The name is the text before the bracket, trimmed.
//    The unit is checked only when the column is selected.
// Numbers: an optional sign, digits with an optional decimal point, an optional
// exponent ("-1.5", "+2", ".5", "3e-4"); nothing may follow ("1.5abc" is an
// error). The decimal comma ("1,5") is NOT supported: write a point.
// NaN, Inf/Infinity (any case) and values beyond the range of double are
// rejected; values below it round to zero or a subnormal, as strtod does.
struct Table {
  std::string path;                  // as given by the user, for messages
  int header_line = 0;               // 1-based file line of the header; 0 without one
  bool has_header = false;
  std::vector<std::string> names;    // column names; "1", "2", ... without header
  std::vector<std::string> units;    // unit symbol from the header, "" if none
  std::vector<std::vector<std::string>> cells;  // [row][column], as text
  std::vector<int> line_numbers;     // 1-based file line of each row

  int ColumnCount() const { return static_cast<int>(names.size()); }
  int RowCount() const { return static_cast<int>(cells.size()); }

  // Index of a column chosen by name (exact, then case-insensitive) or, when
  // `spec` is a positive integer and no column has that name, by 1-based index.
  // Throws InputError naming the file and listing the available columns, also
  // when a name matches several columns (select those by index).
  int FindColumn(const std::string& spec) const;

  // How messages name column `index`: its header name, or "column N" (1-based)
  // in a table without header.
  std::string ColumnLabel(int index) const;
};

// Reads a file. Throws InputError when the file cannot be opened, is empty (no
// data rows), or has a row whose number of cells differs from the header's
// (naming the line and the first missing or extra column).
Table ReadTable(const std::string& path);

// Parses text held in memory, as ReadTable would the file `name`.
Table ParseTable(const std::string& text, const std::string& name);

// One numeric column, converted to SI or left in its units.
struct NumericColumn {
  std::string name;          // the column's name in the table
  Unit unit;                 // the unit its values are in (see SelectColumn)
  std::vector<double> values;  // in `unit` (not converted)
  std::vector<int> line_numbers;

  std::vector<double> ToSi() const;
};

// Picks a column and converts its cells to numbers. The unit is
// `unit_override` if given, else the header's bracketed unit, else SI for
// `expected` (or dimensionless when expected is not given). When `expected` is
// given, a unit of another dimension is an error. Every cell must be a finite
// number: an empty cell, text, NaN or Inf throws InputError with file, line and
// column name.
NumericColumn SelectColumn(const Table& table, const std::string& spec,
                           const std::optional<std::string>& unit_override,
                           std::optional<Dimension> expected);

}  // namespace qcar::model
