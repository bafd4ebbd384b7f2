#include "fit/record_io.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "model/error.h"

namespace qcar::fit {
namespace {

// The dimension of an auxiliary column's role (AuxRoles).
std::optional<model::Dimension> AuxDimension(const std::string& role) {
  if (const auto schedule = model::ScheduleRoleDimension(role)) return schedule;  // voltage, current, temperature
  return model::Dimension::kLength;  // displacement
}

// Puts an auxiliary column (SI) where its role says.
void SetAux(const std::string& role, std::vector<double> values, RecordInput* in) {
  if (role == "displacement") {
    in->displacement = std::move(values);
  } else {
    in->schedule = std::move(values);
    in->schedule_input = role;
    in->schedule_unit = model::SiSymbol(*AuxDimension(role));
  }
}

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

// The checks every record gets, wherever its columns came from: time that
// increases, enough rows. `last_line` is the file line of the last row (0
// without a file).
void CheckRecordInput(const RecordInput& in, const std::string& file, int last_line, const std::string& x_name,
                      const std::string& t_name) {
  if (!in.t.empty()) {
    int increasing = 0;
    for (std::size_t i = 1; i < in.t.size() && increasing < 2; ++i) increasing += in.t[i] > in.t[i - 1] ? 1 : 0;
    if (increasing < 2) {
      throw model::InputError(file, last_line, t_name, "time never increases: at least 2 increasing steps are needed");
    }
  }
  if (in.x.size() < 8) {
    throw model::InputError(file, last_line, x_name,
                            "only " + std::to_string(in.x.size()) + " rows; identify needs at least 8");
  }
}

std::vector<double> ToSi(std::span<const double> values, const model::Unit& unit) {
  std::vector<double> si(values.begin(), values.end());
  for (double& v : si) v = unit.ToSi(v);
  return si;
}

}  // namespace

const std::vector<std::string>& AuxRoles() {
  static const std::vector<std::string> roles = {"displacement", "voltage", "current", "temperature"};
  return roles;
}

std::string AuxRoleError(const std::vector<std::string>& columns, const std::vector<std::string>& roles) {
  if (roles.empty()) {
    if (columns.size() > 1) {
      return "column '" + columns[1] + "' is named but nothing uses it: an --aux column without a role is the "
             "displacement, and only one is; give each column a role (ROLE=COL[:UNIT], roles: displacement, "
             "voltage, current, temperature)";
    }
    return "";
  }
  if (roles.size() != columns.size()) return "give one role per auxiliary column";
  std::string schedule;
  for (std::size_t i = 0; i < roles.size(); ++i) {
    const std::string& role = roles[i];
    if (std::find(AuxRoles().begin(), AuxRoles().end(), role) == AuxRoles().end()) {
      return "column '" + columns[i] + "': unknown role '" + role + "' (roles: displacement, voltage, current, "
             "temperature)";
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (roles[j] == role) {
        return "column '" + columns[i] + "' is named but nothing uses it: '" + columns[j] + "' is already the " +
               role;
      }
    }
    if (role != "displacement") {
      if (!schedule.empty()) {
        return "column '" + columns[i] + "' is named but nothing uses it: '" + schedule +
               "' is already the scheduling input, and a law takes one";
      }
      schedule = columns[i];
    }
  }
  return "";
}

RecordInput RecordInputFromArrays(const RecordArrays& a, RecordUnits* units) {
  RecordColumns c;
  c.component = a.component;
  c.x_is_position = a.x_is_position;
  const std::string given = "unit given";
  model::UnitSource x_source = model::UnitSource::kOption, y_source = model::UnitSource::kOption;
  const model::Unit x_unit =
      model::ResolveUnit(a.x_unit, ExpectedInput(c), "", 0, "x_unit", given, a.assume_si, &x_source);
  const model::Unit y_unit =
      model::ResolveUnit(a.y_unit, ExpectedOutput(c), "", 0, "y_unit", given, a.assume_si, &y_source);
  if (units) *units = {x_unit, y_unit, a.x_name, a.y_name, x_source, y_source};
  const auto check_length = [&](std::span<const double> values, const std::string& name) {
    if (values.size() != a.x.size()) {
      throw model::InputError("", 0, name,
                              std::to_string(values.size()) + " values, but x has " + std::to_string(a.x.size()));
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) {
        throw model::InputError("", 0, name + "[" + std::to_string(i) + "]", "not a finite number");
      }
    }
  };
  check_length(a.x, "x");
  check_length(a.y, "y");
  if (a.x_is_position && a.t.empty()) {
    throw model::InputError("", 0, "t", "a position input (x_is_position) needs a time array");
  }
  if (!a.aux_units.empty() && a.aux_units.size() != a.aux.size()) {
    throw model::InputError("", 0, "aux_units", "give one unit per aux array");
  }
  if (!a.aux_roles.empty() && a.aux_roles.size() != a.aux.size()) {
    throw model::InputError("", 0, "aux", "give one role per aux array");
  }
  {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < a.aux.size(); ++i) {
      names.push_back(a.aux_roles.empty() ? "aux[" + std::to_string(i) + "]" : a.aux_roles[i]);
    }
    if (const std::string error = AuxRoleError(names, a.aux_roles); !error.empty()) {
      throw model::InputError("", 0, "aux", error);
    }
  }
  RecordInput in;
  in.component = a.component;
  in.input = x_unit.dimension;
  in.x = ToSi(a.x, x_unit);
  in.y = ToSi(a.y, y_unit);
  in.output_to_si = y_unit.to_si;
  in.x_is_position = a.x_is_position;
  if (!a.t.empty()) {
    check_length(a.t, "t");
    in.t = ToSi(a.t, model::ResolveUnit(a.t_unit, model::Dimension::kTime, "", 0, "t_unit", given, a.assume_si));
  }
  for (std::size_t i = 0; i < a.aux.size(); ++i) {
    const std::string role = a.aux_roles.empty() ? "displacement" : a.aux_roles[i];
    const std::string name = a.aux_roles.empty() ? "aux[" + std::to_string(i) + "]" : "aux['" + role + "']";
    check_length(a.aux[i], name);
    const model::Unit unit = model::ResolveUnit(a.aux_units.empty() ? std::nullopt : a.aux_units[i],
                                                AuxDimension(role), "", 0,
                                                a.aux_roles.empty() ? "aux_units[" + std::to_string(i) + "]"
                                                                    : "aux_units['" + role + "']",
                                                given, a.assume_si);
    SetAux(role, ToSi(a.aux[i], unit), &in);
  }
  CheckRecordInput(in, "", 0, "x", "t");
  return in;
}

RecordUnits ReadRecordUnits(const model::Table& table, const RecordColumns& c) {
  const model::ColumnChoice x = model::ResolveColumn(table, {c.x, Optional(c.x_unit), ExpectedInput(c), "--x-unit"});
  const model::ColumnChoice y = model::ResolveColumn(table, {c.y, Optional(c.y_unit), ExpectedOutput(c), "--y-unit"});
  return {x.unit, y.unit, x.name, y.name, x.unit_source, y.unit_source};
}

RecordInput ReadRecordInput(const model::Table& table, const RecordColumns& c) {
  if (c.x_is_position && c.t.empty()) {
    throw model::InputError(table.path(), 0, "--t", "a position input (--x-is-position) needs a time column");
  }
  if (c.aux_units.size() > c.aux.size() || (!c.aux_units.empty() && c.aux_units.size() != c.aux.size())) {
    throw model::InputError(table.path(), 0, "--aux-unit", "give one unit per --aux column");
  }
  if (const std::string error = AuxRoleError(c.aux, c.aux_roles); !error.empty()) {
    throw model::InputError(table.path(), 0, "--aux", error);
  }
  // One pass over the rows for every column: x, y, then t and the auxiliary
  // columns if given, each in its role's dimension.
  std::vector<model::ColumnRequest> requests = {{c.x, Optional(c.x_unit), ExpectedInput(c), "--x-unit"},
                                                {c.y, Optional(c.y_unit), ExpectedOutput(c), "--y-unit"}};
  if (!c.t.empty()) requests.push_back({c.t, Optional(c.t_unit), model::Dimension::kTime, "--t-unit"});
  for (std::size_t i = 0; i < c.aux.size(); ++i) {
    requests.push_back({c.aux[i], Optional(c.aux_units.empty() ? "" : c.aux_units[i]),
                        AuxDimension(c.aux_roles.empty() ? "displacement" : c.aux_roles[i]),
                        c.aux_roles.empty() ? "--aux-unit" : "--aux"});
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
  std::string t_name;
  if (!c.t.empty()) {
    t_name = columns[2].name;
    in.t = std::move(columns[2]).ToSi();
  }
  for (std::size_t i = 0; i < c.aux.size(); ++i) {
    SetAux(c.aux_roles.empty() ? "displacement" : c.aux_roles[i], std::move(columns[(c.t.empty() ? 2 : 3) + i]).ToSi(),
           &in);
  }
  CheckRecordInput(in, table.path(), last_line, x_name, t_name);
  return in;
}

}  // namespace qcar::fit
