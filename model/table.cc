#include "model/table.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <system_error>

#include "model/atomic_file.h"
#include "model/error.h"

namespace qcar::model {
namespace {

constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";
constexpr int kDetectionRows = 64;
constexpr std::size_t kShownCellLength = 80;

std::string ColumnNumber(int column) { return "column " + std::to_string(column + 1); }

// Blanks around cells: space, CR (of CRLF), form feed, vertical tab, and tab
// unless tab is the delimiter.
struct Blanks {
  char delimiter;
  bool operator()(char c) const {
    return c == ' ' || c == '\r' || c == '\f' || c == '\v' || (c == '\t' && delimiter != '\t');
  }
};

// One cell as it stands in the bytes: inside the quotes, or trimmed.
struct RawCell {
  std::string_view text;
  bool quoted = false;
  bool escaped_quotes = false;  // text holds "" for each quote
  int line = 0;                 // 1-based line where the cell starts
};

std::string Unquote(const RawCell& cell) {
  std::string text(cell.text);
  if (!cell.escaped_quotes) return text;
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '"') ++i;  // the second of a pair
  }
  return out;
}

// A cell as messages show it: unquoted, and cut short if long (an unclosed
// quote can make a cell of the whole file).
std::string Shown(const RawCell& cell) {
  std::string text = Unquote(cell);
  if (text.size() > kShownCellLength) text = text.substr(0, kShownCellLength) + "...";
  return text;
}

// The first byte in [p, end) equal to `a` or `b` (else end), eight bytes at
// a time: a byte equals `a` where (word ^ a...a) has a zero byte, and the
// lowest byte flagged by the classic has-zero test is always a true one
// (x86 is little-endian).
inline const char* FindEither(const char* p, const char* end, char a, char b) {
  constexpr std::uint64_t kOnes = 0x0101010101010101ull;
  constexpr std::uint64_t kHighs = 0x8080808080808080ull;
  const std::uint64_t pattern_a = kOnes * static_cast<unsigned char>(a);
  const std::uint64_t pattern_b = kOnes * static_cast<unsigned char>(b);
  while (end - p >= 8) {
    std::uint64_t word;
    std::memcpy(&word, p, sizeof word);
    const std::uint64_t xa = word ^ pattern_a;
    const std::uint64_t xb = word ^ pattern_b;
    const std::uint64_t found = (((xa - kOnes) & ~xa) | ((xb - kOnes) & ~xb)) & kHighs;
    if (found != 0) return p + (__builtin_ctzll(found) >> 3);
    p += 8;
  }
  while (p < end && *p != a && *p != b) ++p;
  return p;
}

struct ScanStop {
  std::size_t offset;  // where the next row's line starts
  int line;            // its 1-based number
};

[[noreturn]] void ThrowTooManyLines(const std::string& path) {
  throw InputError(path, 0, "", "more than " + std::to_string(INT_MAX) + " lines");
}

// The one tokenizer behind detection, structure checks and conversion. It
// walks rows from `begin` (a line start numbered `line`), skipping blank and
// comment lines, and calls visitor.Cell(column, cell) for every cell and
// visitor.EndRow(first_line, cell_count) after every row; EndRow returns
// false to stop. Quotes are RFC 4180's. Structural errors (an unclosed
// quote, text after a closing quote) throw InputError naming the line.
template <typename Visitor>
ScanStop ScanRows(std::string_view text, std::size_t begin, int line, char delimiter,
                  const std::string& path, Visitor& visitor) {
  const char* const data = text.data();
  const char* const end = data + text.size();
  const char* p = data + begin;
  const Blanks blank{delimiter};
  const auto next_lines = [&](std::ptrdiff_t count) {
    if (count > INT_MAX - line) ThrowTooManyLines(path);
    line += static_cast<int>(count);
  };
  while (p < end) {
    const char* q = p;
    while (q < end && blank(*q)) ++q;
    if (q == end) return {text.size(), line};
    if (*q == '\n' || *q == '#') {  // blank or comment line
      const void* newline = *q == '\n' ? q : std::memchr(q, '\n', static_cast<std::size_t>(end - q));
      if (newline == nullptr) return {text.size(), line};
      p = static_cast<const char*>(newline) + 1;
      next_lines(1);
      continue;
    }
    const int row_line = line;
    int column = 0;
    for (;;) {
      while (q < end && blank(*q)) ++q;
      RawCell cell;
      cell.line = line;
      if (q < end && *q == '"') {
        const char* from = q + 1;
        for (;;) {
          const auto* quote =
              static_cast<const char*>(std::memchr(from, '"', static_cast<std::size_t>(end - from)));
          if (quote == nullptr) {
            throw InputError(path, cell.line, ColumnNumber(column),
                             "the quote opened here is never closed");
          }
          next_lines(std::count(from, quote, '\n'));
          if (quote + 1 < end && quote[1] == '"') {
            cell.escaped_quotes = true;
            from = quote + 2;
            continue;
          }
          cell.text = std::string_view(q + 1, static_cast<std::size_t>(quote - q - 1));
          cell.quoted = true;
          q = quote + 1;
          break;
        }
        while (q < end && blank(*q)) ++q;
        if (q < end && *q != delimiter && *q != '\n') {
          throw InputError(path, line, ColumnNumber(column),
                           std::string("unexpected '") + *q +
                               "' after a closing quote (a quote inside a quoted cell is written \"\")");
        }
      } else {
        const char* start = q;
        q = FindEither(q, end, delimiter, '\n');
        const char* stop = q;
        while (stop > start && blank(stop[-1])) --stop;
        cell.text = std::string_view(start, static_cast<std::size_t>(stop - start));
      }
      visitor.Cell(column, cell);
      ++column;
      if (q < end && *q == delimiter) {
        ++q;
        continue;
      }
      break;
    }
    const bool go_on = visitor.EndRow(row_line, column);
    if (q < end) {  // at the '\n'
      ++q;
      next_lines(1);
    }
    p = q;
    if (!go_on) break;
  }
  return {static_cast<std::size_t>(p - data), line};
}

// ------------------------------------------------------------ numbers

enum class NumberStatus { kOk, kEmpty, kNotANumber, kNaN, kInfinite, kOverflow, kPointWithDecimalComma };

struct ParsedNumber {
  NumberStatus status;
  double value = 0;
};

// Strict conversion: the whole text must be the number, with a point.
ParsedNumber ParsePointNumber(std::string_view digits) {
  if (digits.empty()) return {NumberStatus::kEmpty};
  // from_chars takes no '+', which some rigs write.
  if (digits.front() == '+') {
    digits.remove_prefix(1);
    if (digits.empty() || digits.front() == '+' || digits.front() == '-') {
      return {NumberStatus::kNotANumber};
    }
  }
  double value = 0;
  const char* end = digits.data() + digits.size();
  const auto [stop, error] = std::from_chars(digits.data(), end, value);
  if (error == std::errc::invalid_argument || stop != end) return {NumberStatus::kNotANumber};
  if (error == std::errc::result_out_of_range) {
    // Overflow is an error; underflow rounds towards zero as strtod does.
    value = std::strtod(std::string(digits).c_str(), nullptr);
    if (std::isinf(value)) return {NumberStatus::kOverflow};
  }
  if (std::isnan(value)) return {NumberStatus::kNaN};
  if (std::isinf(value)) return {NumberStatus::kInfinite};
  return {NumberStatus::kOk, value};
}

// A cell's number, with the file's decimal mark. A decimal comma is turned
// into a point in a small buffer (no allocation for ordinary cells).
ParsedNumber ParseNumber(const RawCell& cell, bool decimal_comma) {
  if (cell.escaped_quotes) return {NumberStatus::kNotANumber};
  const std::string_view text = cell.text;
  if (!decimal_comma) return ParsePointNumber(text);
  char buffer[96];
  std::string long_text;
  char* copy = buffer;
  if (text.size() > sizeof buffer) {
    long_text.resize(text.size());
    copy = long_text.data();
  }
  bool point = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    point = point || text[i] == '.';
    copy[i] = text[i] == ',' ? '.' : text[i];
  }
  if (point) {
    return {ParsePointNumber(text).status == NumberStatus::kOk ? NumberStatus::kPointWithDecimalComma
                                                               : NumberStatus::kNotANumber};
  }
  return ParsePointNumber(std::string_view(copy, text.size()));
}

std::string NumberErrorMessage(NumberStatus status, const RawCell& cell, bool decimal_comma) {
  const std::string shown = "'" + Shown(cell) + "'";
  switch (status) {
    case NumberStatus::kOk: break;
    case NumberStatus::kEmpty: return "empty cell";
    case NumberStatus::kNotANumber: {
      std::string message = shown + " is not a number";
      if (!decimal_comma && cell.text.find(',') != std::string_view::npos &&
          ParseNumber(cell, true).status == NumberStatus::kOk) {
        message += " (if the comma is a decimal mark, give --decimal-comma)";
      }
      return message;
    }
    case NumberStatus::kNaN: return shown + " is NaN; only finite numbers are accepted";
    case NumberStatus::kInfinite: return shown + " is infinite; only finite numbers are accepted";
    case NumberStatus::kOverflow: return shown + " is beyond the range of a double";
    case NumberStatus::kPointWithDecimalComma:
      return shown + " has a decimal point, but --decimal-comma says the comma is the decimal mark" +
             " (thousands separators are not supported)";
  }
  return "";
}

// ------------------------------------------------------------ header

std::string_view TrimBlanks(std::string_view text) {
  constexpr std::string_view kBlanks = " \t\r\f\v";
  const std::size_t first = text.find_first_not_of(kBlanks);
  if (first == std::string_view::npos) return {};
  return text.substr(first, text.find_last_not_of(kBlanks) - first + 1);
}

// A unit symbol a header may end in: known, and not dimensionless.
bool IsHeaderUnit(const std::string& symbol) {
  const std::optional<Unit> unit = LookupUnit(symbol);
  return unit && unit->dimension != Dimension::kDimensionless;
}

// The "_" spelling leaves out symbols that read as words in column names.
bool IsSuffixUnit(const std::string& symbol) {
  return IsHeaderUnit(symbol) && symbol != "in" && symbol != "in/s" && symbol != "t";
}

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
    const auto lower = [](char c) {
      return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
    };
    return lower(x) == lower(y);
  });
}

// A 1-based column index as the user writes it: digits only.
std::optional<int> PositiveIndex(const std::string& spec) {
  if (spec.empty() || spec.size() > 9) return std::nullopt;
  if (!std::all_of(spec.begin(), spec.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  const int index = std::stoi(spec);
  return index > 0 ? std::optional<int>(index) : std::nullopt;
}

std::string IndexList(const std::vector<int>& indices) {
  std::string list;
  for (int index : indices) list += (list.empty() ? "" : ", ") + std::to_string(index + 1);
  return list;
}

std::string CellCount(int count) {
  return std::to_string(count) + (count == 1 ? " cell" : " cells");
}

// ------------------------------------------------------------ visitors

// Keeps the cells of the first row, unquoted.
struct FirstRow {
  std::vector<RawCell> cells;
  int line = 0;
  void Cell(int, const RawCell& cell) { cells.push_back(cell); }
  bool EndRow(int row_line, int) {
    line = row_line;
    return false;
  }
};

// The cell counts of the first rows, for delimiter detection.
struct RowShapes {
  std::vector<int> counts;
  void Cell(int, const RawCell&) {}
  bool EndRow(int, int cells) {
    counts.push_back(cells);
    return static_cast<int>(counts.size()) < kDetectionRows;
  }
};

std::string Quoted(char delimiter) {
  if (delimiter == '\t') return "tab";
  return {'\'', delimiter, '\''};
}

// See the format notes in table.h.
CsvFormat DetectFormat(std::string_view text, std::size_t begin, const CsvOptions& options,
                       const std::string& path) {
  CsvFormat format;
  format.decimal_comma = options.decimal_comma;
  if (options.delimiter != '\0') {
    format.delimiter = options.delimiter;
    format.delimiter_detected = false;
    return format;
  }
  struct Candidate {
    char delimiter;
    RowShapes shapes;
    bool fits = false;
    bool splits_first_row = false;
  };
  std::vector<Candidate> candidates;
  for (char delimiter : {',', ';', '\t'}) {
    if (delimiter == ',' && options.decimal_comma) continue;
    Candidate candidate{delimiter, {}};
    bool clean = true;
    try {
      ScanRows(text, begin, 1, delimiter, path, candidate.shapes);
    } catch (const InputError&) {
      clean = false;  // e.g. text after a closing quote: not this delimiter
    }
    const std::vector<int>& counts = candidate.shapes.counts;
    candidate.splits_first_row = !counts.empty() && counts.front() >= 2;
    candidate.fits = clean && candidate.splits_first_row &&
                     std::all_of(counts.begin(), counts.end(), [&](int n) { return n == counts.front(); });
    candidates.push_back(std::move(candidate));
  }
  const auto list = [&](auto predicate) {
    std::vector<const Candidate*> found;
    for (const Candidate& c : candidates) {
      if (predicate(c)) found.push_back(&c);
    }
    return found;
  };
  const auto names = [](const std::vector<const Candidate*>& found) {
    std::string joined;
    for (std::size_t i = 0; i < found.size(); ++i) {
      joined += (i == 0 ? "" : i + 1 == found.size() ? " and " : ", ") + Quoted(found[i]->delimiter);
    }
    return joined;
  };
  const std::string advice = std::string("give --delimiter") +
                             (options.decimal_comma ? "" : " (and --decimal-comma if commas are decimal marks)");

  const std::vector<const Candidate*> fitting = list([](const Candidate& c) { return c.fits; });
  if (fitting.size() == 1) {
    format.delimiter = fitting.front()->delimiter;
    return format;
  }
  if (fitting.size() > 1) {
    std::string counts;
    for (const Candidate* c : fitting) {
      counts += (counts.empty() ? "" : " and ") + std::to_string(c->shapes.counts.front());
    }
    throw InputError(path, 0, "--delimiter",
                     "cannot tell the delimiter: " + names(fitting) + " each split every one of the first " +
                         std::to_string(fitting.front()->shapes.counts.size()) + " rows evenly (into " + counts +
                         " cells); " + advice);
  }
  const std::vector<const Candidate*> occurring =
      list([](const Candidate& c) { return c.splits_first_row; });
  if (occurring.size() == 1) {  // the ragged row is reported by the structure check
    format.delimiter = occurring.front()->delimiter;
    return format;
  }
  if (occurring.size() > 1) {
    throw InputError(path, 0, "--delimiter",
                     "cannot tell the delimiter: " + names(occurring) +
                         " all occur in the first row, but none splits the first rows evenly; " + advice);
  }
  format.single_column = true;
  return format;
}

}  // namespace

// ------------------------------------------------------------ CsvFormat

char ParseDelimiterName(std::string_view text) {
  if (text == "," || text == "comma") return ',';
  if (text == ";" || text == "semicolon") return ';';
  if (text == "|" || text == "pipe") return '|';
  if (text == "\t" || text == "\\t" || text == "tab") return '\t';
  return '\0';
}

std::string CsvFormat::DelimiterText() const { return std::string(1, delimiter); }

std::string CsvFormat::Describe() const {
  if (IsMatlab()) return "MATLAB " + matlab_version + " MAT-file" + (matlab_version == "7.3" ? " (HDF5)" : "");
  if (in_memory) return "arrays in memory";
  std::string text = single_column ? std::string("one column (no delimiter)")
                                   : "delimiter " + Quoted(delimiter) +
                                         (delimiter_detected ? " (detected)" : " (given)");
  if (trailing_delimiter) text += ", trailing delimiter";
  text += decimal_comma ? ", decimal comma" : ", decimal point";
  return text;
}

// ------------------------------------------------------------ header cells

HeaderCell SplitHeaderCell(std::string_view raw) {
  const std::string cell(TrimBlanks(raw));
  if (cell.empty()) return {};
  const char close = cell.back();
  const char open = close == ']' ? '[' : close == ')' ? '(' : '\0';
  if (open != '\0') {
    const std::size_t start = cell.rfind(open);
    if (start != std::string::npos) {
      const std::string_view text = cell;
      return {std::string(TrimBlanks(text.substr(0, start))),
              std::string(TrimBlanks(text.substr(start + 1, text.size() - start - 2)))};
    }
    return {cell, ""};
  }
  // "force in kN"
  if (const std::size_t in = cell.rfind(" in "); in != std::string::npos) {
    const std::string unit(TrimBlanks(std::string_view(cell).substr(in + 4)));
    const std::string name(TrimBlanks(std::string_view(cell).substr(0, in)));
    if (!name.empty() && IsHeaderUnit(unit)) return {name, unit};
  }
  // "x_mm", "velocity_mm_s" (mm/s), "a_m_s2" (m/s^2), "c_N_s_m" (N*s/m).
  std::vector<std::string_view> parts;
  for (std::size_t from = 0;;) {
    const std::size_t underscore = cell.find('_', from);
    parts.push_back(std::string_view(cell).substr(from, underscore == std::string::npos ? underscore : underscore - from));
    if (underscore == std::string::npos) break;
    from = underscore + 1;
  }
  for (std::size_t k = std::min<std::size_t>(3, parts.size() - 1); k >= 1; --k) {
    std::vector<std::string> tokens(parts.end() - static_cast<std::ptrdiff_t>(k), parts.end());
    if (tokens.back() == "s2") tokens.back() = "s^2";
    const std::string symbol = k == 1   ? tokens[0]
                               : k == 2 ? tokens[0] + "/" + tokens[1]
                                        : tokens[0] + "*" + tokens[1] + "/" + tokens[2];
    const std::size_t name_size = static_cast<std::size_t>(parts[parts.size() - k].data() - cell.data()) - 1;
    if (name_size > 0 && IsSuffixUnit(symbol)) return {cell.substr(0, name_size), symbol, true};
  }
  return {cell, ""};
}

// ------------------------------------------------------------ Table

// The parts of the parser and converters that need the Table's insides.
struct TableAccess {
  // Checks every row's cell count and keeps the line of every row.
  struct Structure {
    Table& table;
    bool last_column_empty;
    int previous_line = 0;
    void Cell(int column, const RawCell& cell) {
      if (column == table.field_count_ - 1 && !cell.text.empty()) last_column_empty = false;
    }
    bool EndRow(int line, int count) {
      if (count != table.field_count_) RaggedRow(line, count);
      if (table.row_count_ == 0 || line != previous_line + 1) {
        table.line_jumps_.emplace_back(table.row_count_, line);
      }
      previous_line = line;
      if (table.row_count_ == INT_MAX) ThrowTooManyLines(table.path_);
      ++table.row_count_;
      return true;
    }
    [[noreturn]] void RaggedRow(int line, int count) const {
      const std::string reference =
          table.has_header_ ? "the header (line " + std::to_string(table.header_line_) + ")"
                            : "the first row (line " + std::to_string(table.line_jumps_.front().second) + ")";
      const std::string counts = "the row has " + CellCount(count) + " but " + reference + " has " +
                                 std::to_string(table.field_count_);
      if (count < table.field_count_) {
        const std::string label =
            count < table.ColumnCount() ? table.ColumnLabel(count) : ColumnNumber(count);
        throw InputError(table.path_, line, label, "missing cell: " + counts);
      }
      throw InputError(table.path_, line, ColumnNumber(table.field_count_), "extra cell: " + counts);
    }
  };

  // A .mat file: its columns, named by their variables (units from a name
  // suffix as in a header, "qm_m"); no data is read yet.
  static Table ParseMatlab(InputBytes bytes_in, std::string name, const CsvOptions& options) {
    Table table;
    table.path_ = std::move(name);
    table.bytes_ = std::move(bytes_in);
    table.assume_si_ = options.assume_si;
    MatlabDirectory directory = ReadMatlabDirectory(table.path_);
    table.format_.matlab_version = directory.version;
    table.format_.delimiter_detected = false;
    table.has_header_ = true;
    for (const MatlabColumn& column : directory.columns) {
      HeaderCell header = SplitHeaderCell(column.label);
      if (!header.from_suffix) header = {column.label, "", false};  // "a(:,2)" is no unit
      table.names_.push_back(std::move(header.name));
      table.units_.push_back(std::move(header.unit));
      table.unit_from_suffix_.push_back(header.from_suffix);
      table.headers_.push_back(column.label);
      if (column.length > static_cast<std::size_t>(INT_MAX)) ThrowTooManyLines(table.path_);
      table.row_count_ = std::max(table.row_count_, static_cast<int>(column.length));
    }
    table.field_count_ = static_cast<int>(table.names_.size());
    table.matlab_columns_ = std::move(directory.columns);
    table.matlab_others_ = std::move(directory.others);
    if (table.matlab_columns_.empty()) {
      std::string others;
      for (const MatlabOther& other : table.matlab_others_) {
        others += (others.empty() ? "" : ", ") + other.variable + " (" + other.what + ")";
      }
      throw InputError(table.path_, 0, "",
                       "no numeric vector or matrix in this .mat file" + (others.empty() ? "" : ": " + others));
    }
    return table;
  }

  // Columns in memory: named as a file's header cells; no bytes, no lines.
  static Table Memory(std::vector<MemoryColumn> columns, std::string name, bool assume_si) {
    Table table;
    table.path_ = std::move(name);
    table.assume_si_ = assume_si;
    table.format_.in_memory = true;
    table.format_.delimiter_detected = false;
    table.has_header_ = true;
    if (columns.empty()) throw InputError(table.path_, 0, "", "no columns");
    for (MemoryColumn& column : columns) {
      const HeaderCell header = SplitHeaderCell(column.header);
      if (std::find(table.headers_.begin(), table.headers_.end(), column.header) != table.headers_.end()) {
        throw InputError(table.path_, 0, column.header, "two columns have this name");
      }
      table.names_.push_back(header.name);
      table.units_.push_back(header.unit);
      table.unit_from_suffix_.push_back(header.from_suffix);
      table.headers_.push_back(std::move(column.header));
      if (column.values.size() > static_cast<std::size_t>(INT_MAX)) ThrowTooManyLines(table.path_);
      const std::span<const double> first = table.memory_columns_.empty() ? column.values : table.memory_columns_[0];
      if (column.values.size() != first.size()) {
        throw InputError(table.path_, 0, table.headers_.back(),
                         "has " + std::to_string(column.values.size()) + " rows but '" + table.headers_[0] +
                             "' has " + std::to_string(first.size()) + ": a record's columns must be of equal length");
      }
      table.row_count_ = static_cast<int>(column.values.size());
      table.memory_columns_.push_back(column.values);
    }
    table.field_count_ = static_cast<int>(table.names_.size());
    return table;
  }
  static bool InMemory(const Table& table) { return table.format_.in_memory; }
  static std::span<const double> MemoryValues(const Table& table, int index) {
    return table.memory_columns_[static_cast<std::size_t>(index)];
  }

  static bool IsMatlab(const Table& table) { return table.format_.IsMatlab(); }
  static const std::vector<MatlabColumn>& MatlabColumns(const Table& table) { return table.matlab_columns_; }
  static const std::vector<MatlabOther>& MatlabOthers(const Table& table) { return table.matlab_others_; }
  static bool UnitFromSuffix(const Table& table, int index) {
    return table.unit_from_suffix_[static_cast<std::size_t>(index)];
  }

  static Table Parse(InputBytes bytes_in, std::string name, const CsvOptions& options) {
    if (options.delimiter != '\0' && ParseDelimiterName(std::string_view(&options.delimiter, 1)) == '\0') {
      throw InputError(name, 0, "--delimiter",
                       "unsupported delimiter " + Quoted(options.delimiter) + " (use ',', ';', '|' or tab)");
    }
    Table table;
    table.path_ = std::move(name);
    table.bytes_ = std::move(bytes_in);
    table.assume_si_ = options.assume_si;
    const std::string_view bytes = table.bytes_.view();
    const std::size_t begin = bytes.substr(0, kUtf8Bom.size()) == kUtf8Bom ? kUtf8Bom.size() : 0;
    table.format_ = DetectFormat(bytes, begin, options, table.path_);
    const char delimiter = table.format_.delimiter;

    FirstRow first;
    const ScanStop after_first = ScanRows(bytes, begin, 1, delimiter, table.path_, first);
    if (first.cells.empty()) {
      throw InputError(table.path_, 0, "", "no data rows: the file is empty or has only comment lines");
    }
    table.field_count_ = static_cast<int>(first.cells.size());
    table.has_header_ = std::any_of(first.cells.begin(), first.cells.end(), [&](const RawCell& cell) {
      return ParseNumber(cell, options.decimal_comma).status == NumberStatus::kNotANumber;
    });
    if (table.has_header_) {
      table.header_line_ = first.line;
      for (const RawCell& cell : first.cells) {
        const std::string text = Unquote(cell);
        HeaderCell header = SplitHeaderCell(text);
        table.names_.push_back(std::move(header.name));
        table.units_.push_back(std::move(header.unit));
        table.unit_from_suffix_.push_back(header.from_suffix);
        table.headers_.emplace_back(TrimBlanks(text));
      }
      table.body_begin_ = after_first.offset;
      table.body_first_line_ = after_first.line;
    } else {
      for (int i = 0; i < table.field_count_; ++i) table.names_.push_back(std::to_string(i + 1));
      table.units_.assign(first.cells.size(), "");
      table.unit_from_suffix_.assign(first.cells.size(), false);
      table.headers_ = table.names_;
      table.body_begin_ = begin;
      table.body_first_line_ = 1;
    }

    Structure structure{table, first.cells.back().text.empty()};
    ScanRows(bytes, table.body_begin_, table.body_first_line_, delimiter, table.path_, structure);
    if (table.row_count_ == 0) {
      throw InputError(table.path_, table.header_line_, "", "no data rows after the header");
    }
    if (structure.last_column_empty && table.field_count_ >= 2) {
      table.format_.trailing_delimiter = true;
      table.names_.pop_back();
      table.units_.pop_back();
      table.unit_from_suffix_.pop_back();
      table.headers_.pop_back();
    }
    return table;
  }

  // Converts the cells of the chosen columns; `slot_of_field[c]` is the
  // output a field goes to, or -1.
  struct Converter {
    const Table& table;
    const std::vector<int>& slot_of_field;
    std::vector<std::vector<double>*> outputs;
    bool decimal_comma;
    void Cell(int column, const RawCell& cell) {
      if (column >= static_cast<int>(slot_of_field.size())) return;
      const int slot = slot_of_field[static_cast<std::size_t>(column)];
      if (slot < 0) return;
      const ParsedNumber number = ParseNumber(cell, decimal_comma);
      if (number.status != NumberStatus::kOk) {
        throw InputError(table.path_, cell.line, table.ColumnLabel(column),
                         NumberErrorMessage(number.status, cell, decimal_comma));
      }
      outputs[static_cast<std::size_t>(slot)]->push_back(number.value);
    }
    bool EndRow(int, int) { return true; }
  };

  static void Convert(const Table& table, const std::vector<int>& slot_of_field,
                      std::vector<std::vector<double>*> outputs) {
    Converter converter{table, slot_of_field, std::move(outputs), table.format_.decimal_comma};
    ScanRows(table.text(), table.body_begin_, table.body_first_line_, table.format_.delimiter, table.path_,
             converter);
  }

  struct TextCollector {
    int column;
    std::vector<std::string> cells;
    void Cell(int c, const RawCell& cell) {
      if (c == column) cells.push_back(Unquote(cell));
    }
    bool EndRow(int, int) { return true; }
  };

  static std::vector<std::string> Texts(const Table& table, int column) {
    TextCollector collector{column, {}};
    ScanRows(table.text(), table.body_begin_, table.body_first_line_, table.format_.delimiter, table.path_,
             collector);
    return std::move(collector.cells);
  }
};

namespace {

// The line a column-level message points at: the header, or the first row.
int ColumnLine(const Table& table) {
  return table.has_header() ? table.header_line() : table.LineOfRow(0);
}

std::string AvailableColumns(const Table& table) {
  std::string list;
  for (int i = 0; i < table.ColumnCount(); ++i) {
    if (!list.empty()) list += ", ";
    if (TableAccess::IsMatlab(table) || TableAccess::InMemory(table)) {
      list += "'" + table.headers()[i] + "'";
      continue;
    }
    list += std::to_string(i + 1);
    if (table.has_header()) list += " '" + table.headers()[i] + "'";
  }
  if (TableAccess::IsMatlab(table)) {
    std::string others;
    for (const MatlabOther& other : TableAccess::MatlabOthers(table)) {
      others += (others.empty() ? "" : ", ") + ("'" + other.variable + "' (" + other.what + ")");
    }
    if (!others.empty()) list += "; not numeric: " + others;
  }
  return list;
}

template <typename Matches>
std::vector<int> MatchingColumns(const Table& table, Matches matches) {
  std::vector<int> found;
  for (int i = 0; i < table.ColumnCount(); ++i) {
    if (matches(table.names()[i]) || matches(table.headers()[i])) found.push_back(i);
  }
  return found;
}

// "m/s^2" as a header suffix: "m_s2".
std::string SuffixSpelling(const std::string& symbol) {
  std::string text;
  for (std::size_t i = 0; i < symbol.size(); ++i) {
    if (symbol[i] == '/' || symbol[i] == '*') {
      text += '_';
    } else if (symbol[i] != '^') {
      text += symbol[i];
    }
  }
  return text;
}

// Why a column has no unit, and how to give one.
std::string MissingUnitMessage(const Table& table, int index, const ColumnRequest& request) {
  const std::string& option = request.unit_option;
  // Without an expected dimension (a generic column) any unit will do: the
  // example is only an example.
  const bool known = request.expected.has_value();
  const std::string unit = known ? SiSymbol(*request.expected) : "mm";
  const std::string& name = table.names()[static_cast<std::size_t>(index)];
  std::string where;
  if (TableAccess::InMemory(table)) {
    where = "the column's name gives none (" + std::string(known ? "" : "e.g. ") + "'" + name + " [" + unit + "]' or '" +
            name + "_" + SuffixSpelling(unit) + "' would)";
  } else if (TableAccess::IsMatlab(table)) {
    where = "a .mat variable carries none (unless its name ends in one, " + std::string(known ? "as" : "e.g.") +
            " '" + name + "_" + SuffixSpelling(unit) + "')";
  } else if (table.has_header()) {
    where = "the header gives none (" + std::string(known ? "" : "e.g. ") + "'" + name + " [" + unit + "]', '" +
            name + " (" + unit + ")', '" + name + "_" + SuffixSpelling(unit) + "' or '" + name + " in " + unit +
            "' would)";
  } else {
    where = "the file has no header";
  }
  const std::string what = known ? "" : " with the unit the values are in";
  std::string message = "no unit: " + where + "; ";
  if (request.unit_option.empty()) {
    message += "write one there";
  } else if (option.back() == ':') {  // "--input V1:": the unit follows the column
    message += "give " + option +
               (known ? unit : "UNIT" + what + " (any unit listed in --help, e.g. " + option + unit + ")");
  } else {
    message += "give " + option + what + " (" + (known ? "" : "any unit listed in --help, ") + "e.g. " + option + " " +
               unit + ")";
  }
  message += std::string(request.unit_option.empty() ? ", or give" : ", or") +
             (known ? " --assume-si to read it in SI (" + unit + ")"
                    : " --assume-si to take the numbers as they are (dimensionless)");
  return message + "; units are never guessed";
}

// The unit of a selected column, checked against the dimension asked for.
ColumnChoice ResolveUnit(const Table& table, int index, const ColumnRequest& request) {
  const std::string label = table.ColumnLabel(index);
  const std::string& header_unit = table.units()[static_cast<std::size_t>(index)];
  const std::optional<Dimension> expected = request.expected;
  ColumnChoice choice;
  choice.index = index;
  choice.name = table.names()[static_cast<std::size_t>(index)];

  if (request.unit_override) {
    const std::string option = request.unit_option.empty() ? "unit option" : request.unit_option;
    try {
      choice.unit = model::ResolveUnit(request.unit_override, expected, table.path(), 0, option,
                                       "for column '" + label + "'", true);
    } catch (const InputError& error) {
      throw OptionValueError(table.path(), 0, option, BareMessage(error));
    }
    choice.unit_source = UnitSource::kOption;
    return choice;
  }
  if (header_unit.empty()) {
    if (expected == Dimension::kDimensionless) {
      choice.unit = Unit{SiSymbol(Dimension::kDimensionless), Dimension::kDimensionless, 1.0};
      choice.unit_source = UnitSource::kDimensionless;
      return choice;
    }
    if (!table.assume_si()) throw InputError(table.path(), ColumnLine(table), label, MissingUnitMessage(table, index, request));
    const Dimension si = expected.value_or(Dimension::kDimensionless);
    choice.unit = Unit{SiSymbol(si), si, 1.0};
    choice.unit_source = UnitSource::kAssumedSi;
    return choice;
  }
  const int line = table.header_line();
  const bool suffix = TableAccess::UnitFromSuffix(table, index);
  const std::string origin = suffix ? "unit '" + header_unit + "' from the name '" + table.headers()[index] + "'"
                                    : std::string("unit in the header");
  const std::string option_hint =
      request.unit_option.empty() ? "" : "; give " + request.unit_option + " to state the column's unit";
  try {
    choice.unit = model::ResolveUnit(header_unit, expected, table.path(), line, label, origin, true);
  } catch (const InputError& error) {
    throw InputError(table.path(), line, label, BareMessage(error) + option_hint);
  }
  choice.unit_source = UnitSource::kHeader;
  return choice;
}

// A .mat file's selected columns: read, checked for equal length and
// finite values.
void ConvertMatlab(const Table& table, const std::vector<int>& indices, std::vector<std::vector<double>*> outputs) {
  const std::vector<MatlabColumn>& all = TableAccess::MatlabColumns(table);
  std::vector<MatlabColumn> wanted;
  for (int index : indices) wanted.push_back(all[static_cast<std::size_t>(index)]);
  for (std::size_t i = 1; i < wanted.size(); ++i) {
    if (wanted[i].length != wanted[0].length) {
      throw InputError(table.path(), 0, wanted[i].label,
                       "has " + std::to_string(wanted[i].length) + " elements but '" + wanted[0].label + "' has " +
                           std::to_string(wanted[0].length) +
                           ": the variables chosen must be vectors of equal length");
    }
  }
  std::vector<std::vector<double>> values =
      ReadMatlabColumns(table.path(), wanted, CurrentInputLimits().max_data_bytes);
  for (std::size_t c = 0; c < wanted.size(); ++c) {
    for (std::size_t i = 0; i < values[c].size(); ++i) {
      if (!std::isfinite(values[c][i])) {
        throw InputError(table.path(), 0, wanted[c].label,
                         "element " + std::to_string(i + 1) + " is " + (std::isnan(values[c][i]) ? "NaN" : "infinite") +
                             "; only finite numbers are accepted");
      }
    }
    *outputs[c] = std::move(values[c]);
  }
}

// A MemoryTable's selected columns: checked for finite values, and copied.
void ConvertMemory(const Table& table, const std::vector<int>& indices, std::vector<std::vector<double>*> outputs) {
  for (std::size_t c = 0; c < indices.size(); ++c) {
    const std::span<const double> values = TableAccess::MemoryValues(table, indices[c]);
    const std::string label = table.ColumnLabel(indices[c]);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) {
        throw InputError(table.path(), 0, label,
                         "row " + std::to_string(i) + " (0-based) is " + (std::isnan(values[i]) ? "NaN" : "infinite") +
                             "; only finite numbers are accepted");
      }
    }
    outputs[c]->assign(values.begin(), values.end());
  }
}

}  // namespace

int Table::LineOfRow(int row) const {
  if (line_jumps_.empty()) return 0;
  auto after = std::upper_bound(line_jumps_.begin(), line_jumps_.end(), row,
                                [](int r, const std::pair<int, int>& jump) { return r < jump.first; });
  const auto& jump = *(after == line_jumps_.begin() ? after : after - 1);
  return jump.second + (row - jump.first);
}

std::string Table::ColumnLabel(int index) const {
  if ((format_.IsMatlab() || format_.in_memory) && index < ColumnCount()) return headers_[index];
  if (has_header_ && index < ColumnCount() && !names_[index].empty()) return names_[index];
  return ColumnNumber(index);
}

std::vector<std::string> Table::TextColumn(int index) const {
  if (format_.IsMatlab()) throw InputError(path_, 0, ColumnLabel(index), "a .mat file holds no text columns");
  if (format_.in_memory) throw InputError(path_, 0, ColumnLabel(index), "arrays in memory hold no text columns");
  return TableAccess::Texts(*this, index);
}

int Table::FindColumn(const std::string& spec) const {
  const auto unique = [&](const std::vector<int>& found) {
    if (found.size() > 1) {
      throw InputError(path_, ColumnLine(*this), spec,
                       "the name matches columns " + IndexList(found) + "; select one by index");
    }
    return found.front();
  };
  const std::vector<int> exact =
      MatchingColumns(*this, [&](const std::string& name) { return name == spec; });
  if (!exact.empty()) return unique(exact);
  const std::vector<int> loose = MatchingColumns(
      *this, [&](const std::string& name) { return EqualsIgnoringCase(name, spec); });
  if (!loose.empty()) return unique(loose);

  const std::optional<int> index = PositiveIndex(spec);
  if (index && *index <= ColumnCount()) return *index - 1;

  std::string problem;
  if (format_.IsMatlab()) {
    problem = "no numeric variable of that name";
    for (const MatlabOther& other : matlab_others_) {
      if (other.variable == spec) problem = "is " + other.what + ", not a numeric vector";
    }
    for (const MatlabColumn& column : matlab_columns_) {
      if (column.variable == spec && column.label != spec) {
        problem = "is a matrix: select one of its columns, e.g. '" + column.label + "'";
        break;
      }
    }
  } else if (index) {
    problem = "no column " + spec + ": the table has " + std::to_string(ColumnCount()) + " columns";
  } else if (has_header_) {
    problem = "no column of that name";
  } else {
    problem = "no column of that name: the table has no header, select by index";
  }
  throw InputError(path_, ColumnLine(*this), spec,
                   problem + " (available: " + AvailableColumns(*this) + ")");
}

Table ParseTable(std::string text, std::string name, const CsvOptions& options) {
  return TableAccess::Parse(InputBytes(std::move(text)), std::move(name), options);
}

Table MemoryTable(std::vector<MemoryColumn> columns, std::string name, bool assume_si) {
  return TableAccess::Memory(std::move(columns), std::move(name), assume_si);
}

Table ReadTable(const std::string& path, const CsvOptions& options) {
  InputBytes bytes = MapFile(path, InputKind::kData);
  if (IsMatlabFile(bytes.view(), path)) return TableAccess::ParseMatlab(std::move(bytes), path, options);
  return TableAccess::Parse(std::move(bytes), path, options);
}

std::vector<double> NumericColumn::ToSi() const& {
  std::vector<double> si(values.size());
  std::transform(values.begin(), values.end(), si.begin(), [this](double value) { return unit.ToSi(value); });
  return si;
}

std::vector<double> NumericColumn::ToSi() && {
  for (double& value : values) value = unit.ToSi(value);
  return std::move(values);
}

ColumnChoice ResolveColumn(const Table& table, const ColumnRequest& request) {
  return ResolveUnit(table, table.FindColumn(request.spec), request);
}

std::vector<NumericColumn> SelectColumns(const Table& table, const std::vector<ColumnRequest>& requests) {
  std::vector<NumericColumn> columns(requests.size());
  // Each field is converted once, into the first request that names it.
  std::vector<int> slot_of_field(static_cast<std::size_t>(table.ColumnCount()), -1);
  std::vector<std::vector<double>*> outputs;
  std::vector<int> converted;  // the field of each output
  for (std::size_t r = 0; r < requests.size(); ++r) {
    NumericColumn& column = columns[r];
    ColumnChoice choice = ResolveColumn(table, requests[r]);
    column.index = choice.index;
    column.name = std::move(choice.name);
    column.unit = choice.unit;
    column.unit_source = choice.unit_source;
    int& slot = slot_of_field[static_cast<std::size_t>(column.index)];
    if (slot < 0) {
      slot = static_cast<int>(outputs.size());
      if (!table.format().IsMatlab() && !table.format().in_memory) column.values.reserve(static_cast<std::size_t>(table.RowCount()));
      outputs.push_back(&column.values);
      converted.push_back(column.index);
    }
  }
  if (table.format().IsMatlab()) {
    ConvertMatlab(table, converted, outputs);
  } else if (table.format().in_memory) {
    ConvertMemory(table, converted, outputs);
  } else {
    TableAccess::Convert(table, slot_of_field, outputs);
  }
  for (std::size_t r = 0; r < requests.size(); ++r) {
    const int slot = slot_of_field[static_cast<std::size_t>(columns[r].index)];
    if (outputs[static_cast<std::size_t>(slot)] != &columns[r].values) {
      columns[r].values = *outputs[static_cast<std::size_t>(slot)];
    }
  }
  return columns;
}

NumericColumn SelectColumn(const Table& table, const std::string& spec,
                           const std::optional<std::string>& unit_override, std::optional<Dimension> expected,
                           const std::string& unit_option) {
  return std::move(SelectColumns(table, {{spec, unit_override, expected, unit_option}}).front());
}

}  // namespace qcar::model
