// Fuzz harness: the CSV table reader (model/table.h) as qcar fit, identify and
// the road files use it - the structure pass under each dialect, then column
// selection by name and by index and the conversion of the selected cells.

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "model/table.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::Require;
using qcar::fuzz::RunOneInput;
namespace model = qcar::model;

// Detection, and each option a user can give.
const std::array<model::CsvOptions, 5> kDialects = {{
    {'\0', false},
    {'\0', true},
    {',', false},
    {';', true},
    {'\t', false},
}};

// Columns looked at per table: enough for every real layout, bounded so
// that a line of 10^4 delimiters costs no more than a long file.
constexpr int kMaxColumns = 8;

void Exercise(const model::Table& table) {
  const int columns = table.ColumnCount();
  Require(columns >= 1 && table.RowCount() >= 1, "a table that was read has a column and a row");
  Require(table.names().size() == static_cast<std::size_t>(columns) &&
              table.units().size() == static_cast<std::size_t>(columns),
          "one name and one unit per column");
  int previous_line = table.header_line();
  for (int row = 0; row < table.RowCount(); ++row) {
    const int line = table.LineOfRow(row);
    Require(line > previous_line, "rows start on increasing lines");
    previous_line = line;
  }
  for (int c = 0; c < std::min(columns, kMaxColumns); ++c) {
    (void)table.ColumnLabel(c);
    Require(table.TextColumn(c).size() == static_cast<std::size_t>(table.RowCount()), "a text cell per row");
    // By name (may be ambiguous: an InputError) and by 1-based index.
    RunOneInput([&] { (void)table.FindColumn(table.names()[static_cast<std::size_t>(c)]); });
    RunOneInput([&] {
      const model::NumericColumn column = model::SelectColumn(table, std::to_string(c + 1), std::nullopt, std::nullopt);
      Require(column.values.size() == static_cast<std::size_t>(table.RowCount()), "a value per row");
      Require(std::all_of(column.values.begin(), column.values.end(), [](double v) { return std::isfinite(v); }),
              "selected values are finite");
      (void)column.ToSi();
    });
    // As fit asks for a spring's x: a length, the header's unit checked.
    RunOneInput([&] {
      (void)model::ResolveColumn(table, {std::to_string(c + 1), std::nullopt, model::Dimension::kLength});
    });
  }
  if (columns >= 2) {
    // Two columns in one pass, as fit's x and y.
    RunOneInput([&] {
      const auto selected = model::SelectColumns(table, {{"1", std::nullopt, std::nullopt}, {"2", std::nullopt, std::nullopt}});
      Require(selected.size() == 2 && selected[0].values.size() == selected[1].values.size(), "columns of equal length");
    });
  }
  (void)table.format().Describe();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = qcar::fuzz::AsText(data, size);
  for (const model::CsvOptions& options : kDialects) {
    RunOneInput([&] { Exercise(model::ParseTable(text, "fuzz.csv", options)); });
  }
  return 0;
}
