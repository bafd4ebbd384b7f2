#pragma once
// Reading measured data: delimited text as it comes from test rigs,
// spreadsheets (Excel, R's write.csv, Python's csv module, MATLAB's writetable)
// and WebPlotDigitizer.
//
// A Table holds the file's bytes once and, per row, nothing: reading checks
// the structure (quotes, cell counts) in one pass, and a command then converts
// only the columns it asks for, in a second pass straight from the bytes. A
// stray note in a column nobody uses is therefore not an error, while a bad
// number in a used one names its file, line and column; and a 10^7-row file
// costs its own size plus 8 bytes per selected value, not a string per cell.

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "model/atomic_file.h"
#include "model/matlab_file.h"
#include "model/units.h"

namespace qcar::model {

// How a table file is read: how cells are separated and how numbers are
// written (delimited text only; the defaults read what most tools write, the
// options exist for what detection cannot decide), and whether a column with
// no stated unit may be taken as SI.
struct CsvOptions {
  // ',', ';', '\t' or '|'; '\0' detects it (below).
  char delimiter = '\0';
  // Numbers are written "1,5" (German, French… Excel exports). A number
  // holding a point is then an error, since "1.234" could be a thousands
  // separator; commas are not delimiter candidates unless given.
  bool decimal_comma = false;
  // Units are never guessed: a selected column whose unit neither the header
  // nor a unit option gives is an error (ResolveColumn). With assume_si
  // (`--assume-si`) it is taken in the SI unit of the quantity expected.
  bool assume_si = false;
};

// `--delimiter` values: ",", ";", "|", "tab" (or a tab, or "\t"), and the
// names "comma", "semicolon", "pipe". Returns '\0' for anything else.
char ParseDelimiterName(std::string_view text);

// What a table was read with, to be stated in output and provenance.
struct CsvFormat {
  // "" for delimited text; "4", "5.0" or "7.3" for a MATLAB .mat file (the
  // fields below then do not apply).
  std::string matlab_version;
  // Columns held in memory (MemoryTable), not a file: the fields below do not apply.
  bool in_memory = false;
  char delimiter = ',';
  bool delimiter_detected = true;  // false: given by the user
  bool single_column = false;      // no delimiter occurs, so none was needed
  bool decimal_comma = false;
  bool trailing_delimiter = false;  // every line ended with one (dropped)

  // "delimiter ';' (detected), decimal comma"; "MATLAB 7.3 MAT-file (HDF5)".
  std::string Describe() const;
  bool IsMatlab() const { return !matlab_version.empty(); }
  // "," or "\t"; "tab" is spelled out in Describe().
  std::string DelimiterText() const;
};

// A delimited text table (RFC 4180, plus what real exports do).
// Format accepted:
//  - cells may be quoted with '"': a quoted cell may hold the delimiter, line
//    breaks, and quotes written twice (""); blanks outside the quotes are
//    ignored; text after a closing quote other than blanks is an error, as is
//    a quote that never closes (naming the line where it opened). A quote
//    inside an unquoted cell is an ordinary character. Unquoted cells are
//    trimmed of blanks (space, tab unless it delimits, CR);
//  - the delimiter: CsvOptions::delimiter, else detected from the first 64
//    rows: of ',', ';' and tab (',' left out with decimal commas) the one that
//    splits the first row into 2 or more cells and every other sampled row
//    into as many. When two do, it is an error asking for --delimiter; when
//    none does, the one that occurs in the first row (if only one does: the
//    ragged row is then reported), else the table has a single column;
//  - a last column that is empty on every line, the header included, is a
//    trailing delimiter (Silverbox's and the Dyke/NEES damper's files end each
//    line with one) and is dropped;
//  - lines starting with '#' (after optional blanks) and blank lines are
//    skipped, outside quotes; LF or CRLF line endings; a UTF-8 byte-order
//    mark is ignored;
//  - a header row is present when any cell of the first non-comment row is
//    not a number; otherwise the table has no header and columns are known
//    only by 1-based index (WebPlotDigitizer's CSV export is like that).
//    Empty cells and "nan"/"inf" count as numbers here, so that a bad first
//    data row is reported as a bad value rather than taken for a header;
//  - a header cell may carry its unit (see SplitHeaderCell below): "x [mm]",
//    "force (kN)", "x_mm", "velocity_mm_s", "x in mm", also quoted
//    ("\"deflection (mm)\""). The unit is checked only when the column is
//    selected.
// A MATLAB .mat file (model/matlab_file.h; recognised by its header text, or
// a version 4 file by its extension) is read as a table too: its numeric
// vectors (and the columns of its matrices) are the columns, named by their
// variables, with no header line and no units unless a variable's name
// carries one ("qm_m"); the CSV options do not apply.
// Numbers: an optional sign, digits with an optional decimal mark, an
// optional exponent ("-1.5", "+2", ".5", "3e-4"), quoted or not; nothing may
// follow ("1.5abc" is an error). The decimal mark is the point, or with
// CsvOptions::decimal_comma the comma. NaN, Inf/Infinity (any case) and
// values beyond the range of double are rejected; values below it round to
// zero or a subnormal, as strtod does.
class Table {
 public:
  const std::string& path() const { return path_; }  // as given by the user, for messages
  bool has_header() const { return has_header_; }
  int header_line() const { return header_line_; }  // 1-based file line; 0 without header
  const std::vector<std::string>& names() const { return names_; }  // "1", "2"... without header
  const std::vector<std::string>& units() const { return units_; }  // from the header, "" if none
  // The header cells as written, unquoted and trimmed ("x [mm]", "x_mm"); a
  // column is selected by its name or by this text. "1", "2"... without header.
  const std::vector<std::string>& headers() const { return headers_; }
  const CsvFormat& format() const { return format_; }
  bool assume_si() const { return assume_si_; }  // CsvOptions::assume_si it was read with
  int ColumnCount() const { return static_cast<int>(names_.size()); }
  // Data rows; for a .mat file the length of its longest column.
  int RowCount() const { return row_count_; }

  // The 1-based file line where data row `row` (0-based) starts: exact under
  // comments, blank lines and quoted line breaks.
  int LineOfRow(int row) const;

  // The file's bytes as read (for its hash in provenance records).
  std::string_view text() const { return bytes_.view(); }

  // Index of a column chosen by name or by its header text (exact, then
  // case-insensitive: "x" and "x_mm" both select "x_mm") or, when `spec` is a
  // positive integer and no column has that name, by 1-based index.
  // Throws InputError naming the file and listing the available columns, also
  // when a name matches several columns (select those by index).
  int FindColumn(const std::string& spec) const;

  // How messages name column `index`: its header name, or "column N" (1-based)
  // in a table without header.
  std::string ColumnLabel(int index) const;

  // The cells of one column as text, unquoted, one string each: for text
  // columns and tests. Numbers go through SelectColumns instead.
  std::vector<std::string> TextColumn(int index) const;

 private:
  friend struct TableAccess;  // the parser and the converters in table.cc

  std::string path_;
  InputBytes bytes_;  // mapped from the file, or owned
  std::size_t body_begin_ = 0;  // offset of the first data row's line
  int body_first_line_ = 1;     // its 1-based line number
  CsvFormat format_;
  bool has_header_ = false;
  bool assume_si_ = false;
  int header_line_ = 0;
  std::vector<std::string> names_, units_, headers_;
  std::vector<bool> unit_from_suffix_;  // the unit came from a name suffix ("x_mm")
  // A .mat file: the columns it offers (parallel to names_) and the other
  // variables, for messages.
  std::vector<MatlabColumn> matlab_columns_;
  std::vector<MatlabOther> matlab_others_;
  // A MemoryTable: the caller's values, parallel to names_.
  std::vector<std::span<const double>> memory_columns_;
  int field_count_ = 0;  // cells per line as written: ColumnCount() + 1 with a trailing delimiter
  int row_count_ = 0;
  // (row, line) wherever a row does not start on the line after the previous
  // row's start; LineOfRow interpolates between them. Empty for the common
  // file without comments or quoted line breaks after its header, so the
  // line of every row costs nothing to keep.
  std::vector<std::pair<int, int>> line_jumps_;
};

// Reads a file (model::MapFile: regular files under the data cap, mapped
// rather than copied): a .mat file (IsMatlabFile) through libmatio, anything
// else as delimited text. Throws
// InputError when the file cannot be read, is empty (no data rows), is
// malformed (an unclosed quote, text after a closing quote, an ambiguous
// delimiter), or has a row whose number of cells differs from the header's
// (naming the line and the first missing or extra column).
Table ReadTable(const std::string& path, const CsvOptions& options = {});

// Parses text held in memory, as ReadTable would the file `name`.
Table ParseTable(std::string text, std::string name, const CsvOptions& options = {});

// A column held in memory (the Python module's dict of arrays): `header` is
// read as a header cell ("a_s", "x [mm]": SplitHeaderCell), the values are
// the caller's and must outlive the Table.
struct MemoryColumn {
  std::string header;
  std::span<const double> values;
};
// A table over columns in memory, selected and converted as a file's columns
// are (the same column specs, unit rules and assume_si), so that arrays give
// the same record as a file holding the same numbers. It has no lines:
// messages name `name` (what the caller calls the data), the column and, for
// a bad value, its 0-based row. Throws InputError for no columns, two with
// the same header, or columns of unequal length.
Table MemoryTable(std::vector<MemoryColumn> columns, std::string name, bool assume_si);


// Splits a header cell into its name and unit. Recognised spellings, the
// unit always at the end:
//   "x [mm]", "x (mm)"   brackets or parentheses (any text: checked when used);
//   "x in mm"            " in " and a known unit symbol (model/units.h);
//   "x_mm"               "_" and a known unit symbol; a symbol holding "/"
//                        is written with "_" ("velocity_mm_s" is mm/s,
//                        "stiffness_N_mm" N/mm, "a_m_s2" m/s^2). Not for
//                        the symbols that read as words in names: "in"
//                        ("force_in" is an input), "in/s", "t" and "1".
// Anything else is a name with no unit. `from_suffix` tells the "_" form.
struct HeaderCell {
  std::string name;
  std::string unit;
  bool from_suffix = false;
};
HeaderCell SplitHeaderCell(std::string_view cell);

// One numeric column, converted to SI or left in its units.
struct NumericColumn {
  std::string name;            // the column's name in the table
  int index = 0;               // 0-based column index
  Unit unit;                   // the unit its values are in (see SelectColumns)
  UnitSource unit_source = UnitSource::kHeader;
  std::vector<double> values;  // one per data row, in `unit` (not converted)

  std::vector<double> ToSi() const&;
  std::vector<double> ToSi() &&;  // converts in place: no second copy
};

// A column to convert: chosen by `spec` (see Table::FindColumn). The unit is
// `unit_override` if given, else the header's unit. Units are never guessed:
// with neither, the column is an error naming the column and `unit_option`,
// unless `expected` is dimensionless (a weight needs no unit) or the table
// was read with CsvOptions::assume_si (then SI for `expected`, dimensionless
// when expected is not given). When `expected` is given, a unit of another
// dimension is an error. Problems with `unit_override` (an unknown symbol, the
// wrong dimension) are OptionValueError, naming `unit_option`: the value of a
// command-line option is wrong, not the file.
struct ColumnRequest {
  std::string spec;
  std::optional<std::string> unit_override;
  std::optional<Dimension> expected;
  std::string unit_option = "";  // the option that gives this column's unit, e.g. "--x-unit"
};

// The column and unit a request resolves to, without converting a cell.
// Throws InputError for an unknown column or a unit of the wrong dimension.
struct ColumnChoice {
  int index = 0;
  std::string name;
  Unit unit;
  UnitSource unit_source = UnitSource::kHeader;
};
ColumnChoice ResolveColumn(const Table& table, const ColumnRequest& request);

// Converts the requested columns in one pass over the rows. Every cell of
// them must be a finite number: an empty cell, text, NaN or Inf throws
// InputError with file, line and column name (the first such cell in file
// order). Cells of other columns are not looked at. From a .mat file the
// selected columns must be of equal length (else InputError naming the file
// and both variables); from a .mat file or a MemoryTable every value must be
// finite (naming the element, or the 0-based row).
std::vector<NumericColumn> SelectColumns(const Table& table, const std::vector<ColumnRequest>& requests);

// One column, as SelectColumns.
NumericColumn SelectColumn(const Table& table, const std::string& spec,
                           const std::optional<std::string>& unit_override, std::optional<Dimension> expected,
                           const std::string& unit_option = "");

}  // namespace qcar::model
