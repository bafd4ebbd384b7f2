#pragma once
// A quarter-car rig record (`qcar identify-system --structure quarter-car`):
// the post (road) displacement and any subset of the responses `qcar sim`
// writes, uniformly sampled, in SI.
//
// Signals and signs, as `qcar sim` names its output columns (upward
// positive, displacements from static equilibrium):
//   a_s, a_u            body and wheel acceleration (m/s^2; `g` is accepted)
//   x_s, x_u            body and wheel displacement
//   susp_travel         x_s - x_u, extension positive
//   susp_compression    x_u - x_s, its negative
//   tire_force          the total contact force, static load included (N)
// Displacements (road, x_s, x_u, susp_travel, susp_compression) are taken
// from the static equilibrium at the record's start: the mean of each over
// the first `rest_samples` rows, which must be at rest, is subtracted.
// Accelerations and the tire force are used as measured.

#include <optional>
#include <string>
#include <vector>

#include "fit/system_record_io.h"
#include "model/table.h"
#include "model/units.h"

namespace qcar::fit {

enum class RigSignalKind { kBodyAcceleration, kWheelAcceleration, kBodyDisplacement, kWheelDisplacement,
                           kSuspensionTravel, kSuspensionCompression, kTireForce };

// The signal names above, in that order.
const std::vector<std::string>& RigSignalNames();
// The kind named `name`, or nullopt.
std::optional<RigSignalKind> ParseRigSignal(const std::string& name);
std::string RigSignalName(RigSignalKind kind);
model::Dimension RigSignalDimension(RigSignalKind kind);
bool IsDisplacement(RigSignalKind kind);

struct RigSignal {
  RigSignalKind kind = RigSignalKind::kBodyAcceleration;
  std::string column;          // the column's name in the file
  model::Unit unit;            // the column's unit (reports give errors in it)
  std::vector<double> values;  // SI, relative to the rest level for displacements
  double rest_level = 0;       // SI, what was subtracted (0 for accelerations and forces)
};

struct RigRecord {
  std::string path;
  double sample_period = 0;  // s
  std::vector<double> road;  // m, from its rest level
  model::Unit road_unit;
  std::string road_column;
  std::vector<RigSignal> signals;  // in the order given

  int size() const { return static_cast<int>(road.size()); }
  const RigSignal* Find(RigSignalKind kind) const;
};

// "SIGNAL=COL[:UNIT]" (qcar identify-system --measure).
struct RigMeasure {
  RigSignalKind kind;
  ColumnSpec column;
};
RigMeasure ParseRigMeasure(const std::string& text, const model::Table& table);

struct RigColumns {
  std::string t;      // the time column (uniformly sampled)
  ColumnSpec road;
  std::vector<RigMeasure> measures;
  int rest_samples = 50;
};

// Throws model::InputError naming the file, the line and the column: a
// column missing, of the wrong dimension, a signal given twice, no signal, a
// non-uniform time, fewer rows than rest_samples + 10.
RigRecord ReadRigRecord(const model::Table& table, const RigColumns& columns);

}  // namespace qcar::fit
