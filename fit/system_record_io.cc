#include "fit/system_record_io.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "model/error.h"

namespace qcar::fit {
namespace {

std::optional<std::string> Optional(const std::string& s) {
  return s.empty() ? std::nullopt : std::optional<std::string>(s);
}

bool HasColumnNamed(const model::Table& table, const std::string& name) {
  return std::find(table.names().begin(), table.names().end(), name) != table.names().end();
}

// `option` is the flag that names the column ("--input"): a missing unit's
// message says "give --input COL:UNIT".
model::NumericColumn Signal(const model::Table& table, const ColumnSpec& spec, std::optional<model::Dimension> expected,
                            const std::string& option) {
  model::NumericColumn column =
      model::SelectColumn(table, spec.column, Optional(spec.unit), expected, option + " " + spec.column + ":");
  if (column.unit.dimension == model::Dimension::kTime) {
    throw model::InputError(table.path(), 0, column.name, "is a time column; give it with --t");
  }
  return column;
}

int ParseRow(const std::string& text, const std::string& option, const std::string& whole) {
  std::size_t used = 0;
  long long value = -1;
  try {
    value = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || value < 0 || value > 2000000000) {
    throw model::InputError("", 0, option, "'" + whole + "': expected A:B with 0 <= A < B (0-based data rows)");
  }
  return static_cast<int>(value);
}

}  // namespace

ColumnSpec ParseColumnSpec(const std::string& text, const model::Table& table) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos || HasColumnNamed(table, text)) return {text, ""};
  return {text.substr(0, colon), text.substr(colon + 1)};
}

SystemRecord ReadSystemRecord(const model::Table& table, const SystemColumns& columns, SystemSignals* signals) {
  SystemRecord record;
  const model::NumericColumn u = Signal(table, columns.input, columns.input_dimension, "--input");
  record.u = u.ToSi();
  record.input = u.unit.dimension;
  SystemSignals s;
  s.input_unit = u.unit;
  s.input_unit_source = u.unit_source;
  s.input_name = u.name;
  if (!columns.output.column.empty()) {
    const model::NumericColumn y = Signal(table, columns.output, columns.output_dimension, "--output");
    record.y = y.ToSi();
    record.output = y.unit.dimension;
    s.output_unit = y.unit;
    s.output_unit_source = y.unit_source;
    s.output_name = y.name;
    s.has_output = true;
  } else {
    record.y.assign(record.u.size(), 0.0);
  }
  if (!columns.t.empty()) {
    const ColumnSpec t_spec = ParseColumnSpec(columns.t, table);
    const model::NumericColumn t = model::SelectColumn(table, t_spec.column, Optional(t_spec.unit),
                                                       model::Dimension::kTime, "--t " + t_spec.column + ":");
    const std::vector<double> time = t.ToSi();
    if (time.size() < 3) throw model::InputError(table.path(), 0, t.name, "needs at least 3 rows");
    std::vector<double> steps;
    for (std::size_t i = 1; i < time.size(); ++i) steps.push_back(time[i] - time[i - 1]);
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    if (!(median > 0)) throw model::InputError(table.path(), 0, t.name, "time does not increase");
    for (std::size_t i = 0; i < steps.size(); ++i) {
      if (std::abs(steps[i] - median) > 0.01 * median) {
        const int line = table.LineOfRow(static_cast<int>(i + 1));
        throw model::InputError(table.path(), line, t.name,
                                (line > 0 ? "" : "row " + std::to_string(i + 1) + " (0-based): ") +
                                    "time steps are not uniform (this one is " + std::to_string(steps[i]) +
                                    " s, the median " + std::to_string(median) +
                                    " s); a system is identified on uniformly sampled data");
      }
    }
    record.sample_period = median;
  } else {
    if (!(columns.sample_rate > 0) || !std::isfinite(columns.sample_rate)) {
      throw model::InputError(table.path(), 0, "--fs", "give a time column (--t) or a sample rate > 0 (--fs)");
    }
    record.sample_period = 1 / columns.sample_rate;
  }
  if (signals) *signals = s;
  return record;
}

NamedRange ParseRowRange(const std::string& text, int rows, bool with_name, const std::string& option) {
  NamedRange out;
  std::string range = text;
  if (with_name) {
    const std::size_t equals = text.find('=');
    if (equals != std::string::npos) {
      out.name = text.substr(0, equals);
      range = text.substr(equals + 1);
      if (out.name.empty()) throw model::InputError("", 0, option, "'" + text + "': empty name before '='");
    }
  }
  const std::size_t colon = range.find(':');
  if (colon == std::string::npos) {
    throw model::InputError("", 0, option, "'" + text + "': expected " + std::string(with_name ? "[NAME=]" : "") + "A:B");
  }
  out.rows.begin = ParseRow(range.substr(0, colon), option, text);
  out.rows.end = ParseRow(range.substr(colon + 1), option, text);
  if (out.rows.end <= out.rows.begin) throw model::InputError("", 0, option, "'" + text + "': the range is empty (B <= A)");
  if (out.rows.end > rows) {
    throw model::InputError("", 0, option, "'" + text + "': the file has " + std::to_string(rows) + " data rows");
  }
  return out;
}

std::vector<SampleRange> ComplementRanges(int rows, const std::vector<SampleRange>& taken) {
  std::vector<char> used(static_cast<std::size_t>(rows), 0);
  for (const SampleRange& r : taken) {
    for (int i = std::max(0, r.begin); i < std::min(rows, r.end); ++i) used[static_cast<std::size_t>(i)] = 1;
  }
  std::vector<SampleRange> out;
  for (int i = 0; i < rows;) {
    if (used[static_cast<std::size_t>(i)]) {
      ++i;
      continue;
    }
    int j = i;
    while (j < rows && !used[static_cast<std::size_t>(j)]) ++j;
    out.push_back({i, j});
    i = j;
  }
  return out;
}

}  // namespace qcar::fit
