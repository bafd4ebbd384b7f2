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
  const model::NumericColumn x = model::SelectColumn(table, c.x, Optional(c.x_unit), ExpectedInput(c));
  const model::NumericColumn y = model::SelectColumn(table, c.y, Optional(c.y_unit), ExpectedOutput(c));
  return {x.unit, y.unit, x.name, y.name};
}

RecordInput ReadRecordInput(const model::Table& table, const RecordColumns& c) {
  const model::NumericColumn x = model::SelectColumn(table, c.x, Optional(c.x_unit), ExpectedInput(c));
  const model::NumericColumn y = model::SelectColumn(table, c.y, Optional(c.y_unit), ExpectedOutput(c));
  RecordInput in;
  in.component = c.component;
  in.input = x.unit.dimension;
  in.x = x.ToSi();
  in.y = y.ToSi();
  in.output_to_si = y.unit.to_si;
  in.x_is_position = c.x_is_position;
  if (c.x_is_position && c.t.empty()) {
    throw model::InputError(table.path, 0, "--t", "a position input (--x-is-position) needs a time column");
  }
  if (!c.t.empty()) {
    const model::NumericColumn t =
        model::SelectColumn(table, c.t, Optional(c.t_unit), model::Dimension::kTime);
    in.t = t.ToSi();
    int increasing = 0;
    for (std::size_t i = 1; i < in.t.size(); ++i) increasing += in.t[i] > in.t[i - 1] ? 1 : 0;
    if (increasing < 2) {
      throw model::InputError(table.path, t.line_numbers.back(), t.name,
                              "time never increases: at least 2 increasing steps are needed");
    }
  }
  if (c.aux_units.size() > c.aux.size() || (!c.aux_units.empty() && c.aux_units.size() != c.aux.size())) {
    throw model::InputError(table.path, 0, "--aux-unit", "give one unit per --aux column");
  }
  for (std::size_t i = 0; i < c.aux.size(); ++i) {
    const std::string unit = c.aux_units.empty() ? "" : c.aux_units[i];
    // The first auxiliary column is the displacement; others are read (so
    // that bad cells are reported) but not used by any effect yet.
    const model::NumericColumn aux = model::SelectColumn(
        table, c.aux[i], Optional(unit),
        i == 0 ? std::optional<model::Dimension>(model::Dimension::kLength) : std::nullopt);
    if (i == 0) in.displacement = aux.ToSi();
  }
  if (in.x.size() < 8) {
    throw model::InputError(table.path, x.line_numbers.empty() ? 0 : x.line_numbers.back(), x.name,
                            "only " + std::to_string(in.x.size()) + " rows; identify needs at least 8");
  }
  return in;
}

}  // namespace qcar::fit
