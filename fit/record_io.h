#pragma once
// Reading a component test record from a table (model/table.h) by column
// names and units, as `qcar identify` does. Every problem is a
// model::InputError naming the file, the line and the column or option.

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

}  // namespace qcar::fit
