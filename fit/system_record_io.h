#pragma once
// Reading a system record from a table (model/table.h), as `qcar
// identify-system` and `qcar predict` do: the input and output columns with
// their units, the sampling from a time column or a given rate, and the row
// ranges of the command line. Every problem is a model::InputError naming
// the file, the line and the column or option.

#include <optional>
#include <string>
#include <vector>

#include "fit/system_record.h"
#include "model/table.h"
#include "model/units.h"

namespace qcar::fit {

// "COL[:UNIT]": a column by name or 1-based index, with an optional unit
// that overrides the header's. The unit is what follows the last ':', unless
// the table has a column named by the whole text.
struct ColumnSpec {
  std::string column;
  std::string unit;  // "" : the header's unit, else SI (dimensionless)
};
ColumnSpec ParseColumnSpec(const std::string& text, const model::Table& table);

struct SystemColumns {
  ColumnSpec input;
  ColumnSpec output;         // column empty: no measured output (qcar predict)
  std::string t;             // time column, or ""
  double sample_rate = 0;    // Hz, when there is no time column
  // The dimensions a model expects (qcar predict): a column without a unit
  // is then in their SI unit, and another dimension is an error.
  std::optional<model::Dimension> input_dimension, output_dimension;
};

struct SystemSignals {
  model::Unit input_unit, output_unit;  // as read
  std::string input_name, output_name;
  bool has_output = false;
};

// The record in SI. The time column must be in a time unit and uniformly
// spaced (every step within 1 % of the median; the median is the sample
// period); without one, sample_rate must be > 0. Inputs and outputs may be
// of any dimension but time (unless the columns say which). Without an
// output column y is all zeros.
SystemRecord ReadSystemRecord(const model::Table& table, const SystemColumns& columns, SystemSignals* signals);

// "A:B" (0-based, half-open, counting data rows) or, with names allowed,
// "NAME=A:B". `option` names the flag in errors; rows is the table's row count.
NamedRange ParseRowRange(const std::string& text, int rows, bool with_name, const std::string& option);

// The rows of [0, rows) not in any of `taken`, as contiguous ranges.
std::vector<SampleRange> ComplementRanges(int rows, const std::vector<SampleRange>& taken);

}  // namespace qcar::fit
