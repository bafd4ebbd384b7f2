#include "fit/record_io.h"

#include <optional>

#include "model/error.h"

namespace qcar::fit {
namespace {

std::optional<std::string> Optional(const std::string& s) {
  return s.empty() ? std::nullopt : std::optional<std::string>(s);
}

std::optional<model::Dimension> ExpectedInput(const RecordColumns& c) {
  if (c.x_is_position) return model::Dimension::kLength;
  switch (c.component) {
    case model::ComponentKind::kSpring:
    case model::ComponentKind::kTire: return model::Dimension::kLength;
    case model::ComponentKind::kDamper: return model::Dimension::kVelocity;
    case model::ComponentKind::kGeneric: break;
  }
  return std::nullopt;
}

std::optional<model::Dimension> ExpectedOutput(const RecordColumns& c) {
  if (c.component == model::ComponentKind::kGeneric) return std::nullopt;
  return model::Dimension::kForce;
}

}  // namespace

RecordUnits ReadRecordUnits(const model::Table& table, const RecordColumns& c) {
  const model::ColumnChoice x = model::ResolveColumn(table, {c.x, Optional(c.x_unit), ExpectedInput(c)});
  const model::ColumnChoice y = model::ResolveColumn(table, {c.y, Optional(c.y_unit), ExpectedOutput(c)});
  return {x.unit, y.unit, x.name, y.name};
}

RecordInput ReadRecordInput(const model::Table& table, const RecordColumns& c) {
  if (c.x_is_position && c.t.empty()) {
    throw model::InputError(table.path(), 0, "--t", "a position input (--x-is-position) needs a time column");
  }
  if (c.aux_units.size() > c.aux.size() || (!c.aux_units.empty() && c.aux_units.size() != c.aux.size())) {
    throw model::InputError(table.path(), 0, "--aux-unit", "give one unit per --aux column");
  }
  // One pass over the rows for every column: x, y, then t and the auxiliary
  // columns if given. The first auxiliary column is the displacement; others
  // are read (so that bad cells are reported) but not used by any effect yet.
  std::vector<model::ColumnRequest> requests = {{c.x, Optional(c.x_unit), ExpectedInput(c)},
                                                {c.y, Optional(c.y_unit), ExpectedOutput(c)}};
  if (!c.t.empty()) requests.push_back({c.t, Optional(c.t_unit), model::Dimension::kTime});
  for (std::size_t i = 0; i < c.aux.size(); ++i) {
    requests.push_back({c.aux[i], Optional(c.aux_units.empty() ? "" : c.aux_units[i]),
                        i == 0 ? std::optional<model::Dimension>(model::Dimension::kLength) : std::nullopt});
  }
  std::vector<model::NumericColumn> columns = model::SelectColumns(table, requests);
  const int last_line = table.LineOfRow(table.RowCount() - 1);

  RecordInput in;
  in.component = c.component;
  in.input = columns[0].unit.dimension;
  in.output_to_si = columns[1].unit.to_si;
  in.x_is_position = c.x_is_position;
  const std::string x_name = columns[0].name;
  in.x = std::move(columns[0]).ToSi();
  in.y = std::move(columns[1]).ToSi();
  if (!c.t.empty()) {
    const std::string t_name = columns[2].name;
    in.t = std::move(columns[2]).ToSi();
    int increasing = 0;
    for (std::size_t i = 1; i < in.t.size() && increasing < 2; ++i) increasing += in.t[i] > in.t[i - 1] ? 1 : 0;
    if (increasing < 2) {
      throw model::InputError(table.path(), last_line, t_name,
                              "time never increases: at least 2 increasing steps are needed");
    }
  }
  if (!c.aux.empty()) in.displacement = std::move(columns[c.t.empty() ? 2 : 3]).ToSi();
  if (in.x.size() < 8) {
    throw model::InputError(table.path(), last_line, x_name,
                            "only " + std::to_string(in.x.size()) + " rows; identify needs at least 8");
  }
  return in;
}

}  // namespace qcar::fit
