#include "model/table.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string_view>
#include <system_error>

#include "model/atomic_file.h"
#include "model/error.h"

namespace qcar::model {
namespace {

constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";
constexpr std::string_view kBlanks = " \t\f\v";

std::string_view Trim(std::string_view text) {
  const std::size_t first = text.find_first_not_of(kBlanks);
  if (first == std::string_view::npos) return {};
  const std::size_t last = text.find_last_not_of(kBlanks);
  return text.substr(first, last - first + 1);
}

// A line that holds a header or data row, with its 1-based number in the file.
struct ContentLine {
  std::string_view text;
  int number;
};

// Splits into lines (LF or CRLF) and drops blank and '#' comment lines.
std::vector<ContentLine> ContentLines(std::string_view text) {
  if (text.substr(0, kUtf8Bom.size()) == kUtf8Bom) text.remove_prefix(kUtf8Bom.size());
  std::vector<ContentLine> lines;
  int number = 0;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    ++number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string_view content = Trim(line);
    if (content.empty() || content.front() == '#') continue;
    lines.push_back({line, number});
  }
  return lines;
}

// Tab, then semicolon, then comma: a semicolon file may use decimal commas and
// a tab file may hold either inside its cells.
char DetectDelimiter(std::string_view line) {
  for (char candidate : {'\t', ';', ','}) {
    if (line.find(candidate) != std::string_view::npos) return candidate;
  }
  return ',';
}

std::vector<std::string> SplitCells(std::string_view line, char delimiter) {
  std::vector<std::string> cells;
  for (;;) {
    const std::size_t end = line.find(delimiter);
    cells.emplace_back(Trim(line.substr(0, end)));
    if (end == std::string_view::npos) return cells;
    line.remove_prefix(end + 1);
  }
}

enum class NumberStatus { kOk, kEmpty, kNotANumber, kNaN, kInfinite, kOverflow };

struct ParsedNumber {
  NumberStatus status;
  double value = 0;
};

// Strict conversion: the whole cell must be the number.
ParsedNumber ParseNumber(std::string_view cell) {
  if (cell.empty()) return {NumberStatus::kEmpty};
  std::string_view digits = cell;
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

std::string NumberErrorMessage(NumberStatus status, const std::string& cell) {
  switch (status) {
    case NumberStatus::kOk: break;
    case NumberStatus::kEmpty: return "empty cell";
    case NumberStatus::kNotANumber: {
      std::string message = "'" + cell + "' is not a number";
      std::string with_point = cell;
      std::replace(with_point.begin(), with_point.end(), ',', '.');
      if (with_point != cell && ParseNumber(with_point).status == NumberStatus::kOk) {
        message += " (decimal commas are not supported; write '" + with_point + "')";
      }
      return message;
    }
    case NumberStatus::kNaN: return "'" + cell + "' is NaN; only finite numbers are accepted";
    case NumberStatus::kInfinite:
      return "'" + cell + "' is infinite; only finite numbers are accepted";
    case NumberStatus::kOverflow: return "'" + cell + "' is beyond the range of a double";
  }
  return "";
}

struct HeaderCell {
  std::string name;
  std::string unit;
};

// "x [mm]" and "force (kN)" carry their unit; anything else is only a name.
HeaderCell SplitHeaderCell(const std::string& cell) {
  if (cell.empty()) return {};
  const char close = cell.back();
  const char open = close == ']' ? '[' : close == ')' ? '(' : '\0';
  if (open == '\0') return {cell, ""};
  const std::size_t start = cell.rfind(open);
  if (start == std::string::npos) return {cell, ""};
  const std::string_view text = cell;
  return {std::string(Trim(text.substr(0, start))),
          std::string(Trim(text.substr(start + 1, text.size() - start - 2)))};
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

std::string AvailableColumns(const Table& table) {
  std::string list;
  for (int i = 0; i < table.ColumnCount(); ++i) {
    if (!list.empty()) list += ", ";
    list += std::to_string(i + 1);
    if (table.has_header) list += " '" + table.names[i] + "'";
  }
  return list;
}

std::string IndexList(const std::vector<int>& indices) {
  std::string list;
  for (int index : indices) list += (list.empty() ? "" : ", ") + std::to_string(index + 1);
  return list;
}

// The line a column-level message points at: the header, or the first row.
int ColumnLine(const Table& table) {
  if (table.has_header) return table.header_line;
  return table.line_numbers.empty() ? 0 : table.line_numbers.front();
}

template <typename Matches>
std::vector<int> MatchingColumns(const Table& table, Matches matches) {
  std::vector<int> found;
  for (int i = 0; i < table.ColumnCount(); ++i) {
    if (matches(table.names[i])) found.push_back(i);
  }
  return found;
}

std::string CellCount(int count) {
  return std::to_string(count) + (count == 1 ? " cell" : " cells");
}

void AppendRow(Table& table, const ContentLine& line, std::vector<std::string> cells) {
  const int count = static_cast<int>(cells.size());
  const int expected = table.ColumnCount();
  if (count != expected) {
    const std::string reference =
        table.has_header
            ? "the header (line " + std::to_string(table.header_line) + ")"
            : "the first row (line " + std::to_string(table.line_numbers.front()) + ")";
    const std::string counts = "the row has " + CellCount(count) + " but " + reference + " has " +
                               std::to_string(expected);
    if (count < expected) {
      throw InputError(table.path, line.number, table.ColumnLabel(count),
                       "missing cell: " + counts);
    }
    throw InputError(table.path, line.number, "column " + std::to_string(expected + 1),
                     "extra cell: " + counts);
  }
  table.cells.push_back(std::move(cells));
  table.line_numbers.push_back(line.number);
}

// The unit of a selected column, checked against the dimension asked for.
Unit ResolveUnit(const Table& table, int index, const std::optional<std::string>& unit_override,
                 std::optional<Dimension> expected) {
  const std::string label = table.ColumnLabel(index);
  const bool from_header = !unit_override && !table.units[index].empty();
  const int line = from_header ? table.header_line : 0;
  const std::string origin = unit_override ? "unit given for the column" : "unit in the header";

  const std::optional<std::string> symbol =
      unit_override ? unit_override : from_header ? std::optional<std::string>(table.units[index]) : std::nullopt;
  return model::ResolveUnit(symbol, expected, table.path, line, label, origin);
}

}  // namespace

std::string Table::ColumnLabel(int index) const {
  if (has_header && !names[index].empty()) return names[index];
  return "column " + std::to_string(index + 1);
}

int Table::FindColumn(const std::string& spec) const {
  const auto unique = [&](const std::vector<int>& found) {
    if (found.size() > 1) {
      throw InputError(path, ColumnLine(*this), spec,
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
  if (index) {
    problem = "no column " + spec + ": the table has " + std::to_string(ColumnCount()) + " columns";
  } else if (has_header) {
    problem = "no column of that name";
  } else {
    problem = "no column of that name: the table has no header, select by index";
  }
  throw InputError(path, ColumnLine(*this), spec,
                   problem + " (available: " + AvailableColumns(*this) + ")");
}

Table ParseTable(const std::string& text, const std::string& name) {
  const std::vector<ContentLine> lines = ContentLines(text);
  if (lines.empty()) {
    throw InputError(name, 0, "", "no data rows: the file is empty or has only comment lines");
  }

  Table table;
  table.path = name;
  const char delimiter = DetectDelimiter(lines.front().text);
  std::vector<std::string> first = SplitCells(lines.front().text, delimiter);
  table.has_header = std::any_of(first.begin(), first.end(), [](const std::string& cell) {
    return ParseNumber(cell).status == NumberStatus::kNotANumber;
  });

  if (table.has_header) {
    table.header_line = lines.front().number;
    for (const std::string& cell : first) {
      HeaderCell header = SplitHeaderCell(cell);
      table.names.push_back(std::move(header.name));
      table.units.push_back(std::move(header.unit));
    }
  } else {
    for (std::size_t i = 0; i < first.size(); ++i) table.names.push_back(std::to_string(i + 1));
    table.units.assign(first.size(), "");
    AppendRow(table, lines.front(), std::move(first));
  }

  for (std::size_t i = 1; i < lines.size(); ++i) {
    AppendRow(table, lines[i], SplitCells(lines[i].text, delimiter));
  }
  if (table.cells.empty()) {
    throw InputError(name, table.header_line, "", "no data rows after the header");
  }
  return table;
}

Table ReadTable(const std::string& path) { return ParseTable(ReadFile(path), path); }

std::vector<double> NumericColumn::ToSi() const {
  std::vector<double> si(values.size());
  std::transform(values.begin(), values.end(), si.begin(),
                 [this](double value) { return value * unit.to_si; });
  return si;
}

NumericColumn SelectColumn(const Table& table, const std::string& spec,
                           const std::optional<std::string>& unit_override,
                           std::optional<Dimension> expected) {
  const int index = table.FindColumn(spec);
  NumericColumn column;
  column.name = table.names[index];
  column.unit = ResolveUnit(table, index, unit_override, expected);
  column.values.reserve(table.cells.size());
  for (int row = 0; row < table.RowCount(); ++row) {
    const std::string& cell = table.cells[row][index];
    const ParsedNumber number = ParseNumber(cell);
    if (number.status != NumberStatus::kOk) {
      throw InputError(table.path, table.line_numbers[row], table.ColumnLabel(index),
                       NumberErrorMessage(number.status, cell));
    }
    column.values.push_back(number.value);
  }
  column.line_numbers = table.line_numbers;
  return column;
}

}  // namespace qcar::model
