#pragma once
// Reading a component test record from a table (model/table.h) by column
// names and units, as `qcar identify` does. Every problem is a
// model::InputError naming the file, the line and the column or option.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fit/record.h"
#include "model/table.h"

namespace qcar::fit {

struct RecordColumns {
  std::string x, y, t;            // t empty: no time column
  std::vector<std::string> aux;   // auxiliary columns; the first is the displacement
  std::string x_unit, y_unit, t_unit;
  std::vector<std::string> aux_units;  // one per aux column, or empty
  std::vector<std::string> aux_roles;  // one per aux column (AuxRoleError), or empty: one column, the displacement
  model::ComponentKind component = model::ComponentKind::kGeneric;
  bool x_is_position = false;     // x is a position; the input is its derivative
};

// The input to BuildRecord. Units: a --*-unit override, else the header's
// unit (model::SplitHeaderCell), else an error naming the option, unless the
// table was read with --assume-si (model::CsvOptions): then SI. Spring and tire inputs must be lengths, damper
// inputs velocities (a position with x_is_position), outputs forces; a
// generic record takes the dimensions of the units given. Time must be in a
// time unit and needs at least 2 increasing steps; the displacement column
// must be a length.
RecordInput ReadRecordInput(const model::Table& table, const RecordColumns& columns);

// The units the record's columns were read in (for reports), as read.
struct RecordUnits {
  model::Unit x, y;
  std::string x_name, y_name;
  model::UnitSource x_source = model::UnitSource::kHeader, y_source = model::UnitSource::kHeader;
};
RecordUnits ReadRecordUnits(const model::Table& table, const RecordColumns& columns);

// A record a script holds as arrays (the Python module's qcar.identify):
// the same unit rules (a symbol, else SI only with assume_si; dimensions as above) and checks as
// ReadRecordInput, with messages naming the argument ("t", "x", "aux[0]").
// The arrays are in the units given and are converted to SI.
struct RecordArrays {
  std::span<const double> x, y, t;              // t empty: no time
  std::vector<std::span<const double>> aux;     // the first is the displacement
  std::optional<std::string> x_unit, y_unit, t_unit;
  std::vector<std::optional<std::string>> aux_units;  // one per aux array, or empty
  std::vector<std::string> aux_roles;                 // one per aux array, or empty (as RecordColumns)
  std::string x_name = "x", y_name = "y";       // quantity names for reports
  model::ComponentKind component = model::ComponentKind::kGeneric;
  bool x_is_position = false;
  bool assume_si = false;  // an array without a unit is SI (else an error: units are never guessed)
};
RecordInput RecordInputFromArrays(const RecordArrays& arrays, RecordUnits* units);

// The roles an auxiliary column can have (`--aux ROLE=COL[:UNIT]`):
// "displacement" (a length: the component's position) and "voltage" (V: a
// scheduling input, fit/effect_model.h). "current" and "temperature" are
// named and refused: qcar has no units of current or temperature yet.
const std::vector<std::string>& AuxRoles();
// Empty when `roles` (one per column in `columns`, or empty) is a
// consistent use of the auxiliary columns; else what is wrong, naming the
// column: an unknown or unsupported role, a role given twice, a second
// scheduling input, or (without roles) more than one column, since only the
// first would be used.
std::string AuxRoleError(const std::vector<std::string>& columns, const std::vector<std::string>& roles);

}  // namespace qcar::fit
