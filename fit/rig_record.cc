#include "fit/rig_record.h"

#include <algorithm>

#include "model/error.h"

namespace qcar::fit {

const std::vector<std::string>& RigSignalNames() {
  static const std::vector<std::string> names = {"a_s",         "a_u",
                                                 "x_s",         "x_u",
                                                 "susp_travel", "susp_compression",
                                                 "tire_force"};
  return names;
}

std::optional<RigSignalKind> ParseRigSignal(const std::string& name) {
  const auto& names = RigSignalNames();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) return std::nullopt;
  return static_cast<RigSignalKind>(it - names.begin());
}

std::string RigSignalName(RigSignalKind kind) { return RigSignalNames()[static_cast<std::size_t>(kind)]; }

model::Dimension RigSignalDimension(RigSignalKind kind) {
  switch (kind) {
    case RigSignalKind::kBodyAcceleration:
    case RigSignalKind::kWheelAcceleration: return model::Dimension::kAcceleration;
    case RigSignalKind::kTireForce: return model::Dimension::kForce;
    default: return model::Dimension::kLength;
  }
}

bool IsDisplacement(RigSignalKind kind) { return RigSignalDimension(kind) == model::Dimension::kLength; }

const RigSignal* RigRecord::Find(RigSignalKind kind) const {
  for (const RigSignal& s : signals) {
    if (s.kind == kind) return &s;
  }
  return nullptr;
}

RigMeasure ParseRigMeasure(const std::string& text, const model::Table& table) {
  const std::size_t equals = text.find('=');
  std::string names;
  for (const std::string& n : RigSignalNames()) names += (names.empty() ? "" : ", ") + n;
  if (equals == std::string::npos) {
    throw model::InputError("", 0, "--measure", "'" + text + "': expected SIGNAL=COL[:UNIT] with SIGNAL one of " + names);
  }
  const std::optional<RigSignalKind> kind = ParseRigSignal(text.substr(0, equals));
  if (!kind) {
    throw model::InputError("", 0, "--measure",
                            "'" + text + "': unknown signal '" + text.substr(0, equals) + "' (one of " + names + ")");
  }
  return {*kind, ParseColumnSpec(text.substr(equals + 1), table)};
}

namespace {

double RestLevel(const std::vector<double>& v, int rest_samples) {
  double sum = 0;
  for (int i = 0; i < rest_samples; ++i) sum += v[static_cast<std::size_t>(i)];
  return sum / rest_samples;
}

}  // namespace

RigRecord ReadRigRecord(const model::Table& table, const RigColumns& columns) {
  if (columns.measures.empty()) {
    throw model::InputError(table.path(), 0, "--measure", "give at least one measured signal (SIGNAL=COL[:UNIT])");
  }
  if (columns.t.empty()) throw model::InputError(table.path(), 0, "--t", "a rig record needs its time column");
  // The road and the time through the system-record reader: its checks of
  // the time column (a time unit, uniform steps) are the rig's too.
  SystemColumns road;
  road.input = columns.road;
  road.t = columns.t;
  road.input_dimension = model::Dimension::kLength;
  SystemSignals names;
  const SystemRecord base = ReadSystemRecord(table, road, &names);
  RigRecord out;
  out.path = table.path();
  out.sample_period = base.sample_period;
  out.road_unit = names.input_unit;
  out.road_column = names.input_name;
  const int rest = columns.rest_samples;
  if (rest < 1 || base.size() < rest + 10) {
    throw model::InputError(table.path(), 0, "--rest-samples",
                            "the record has " + std::to_string(base.size()) + " rows; it needs at least " +
                                std::to_string(std::max(rest, 1) + 10) + " (rest samples + 10)");
  }
  out.road = base.u;
  const double road_rest = RestLevel(out.road, rest);
  for (double& r : out.road) r -= road_rest;
  for (const RigMeasure& m : columns.measures) {
    if (out.Find(m.kind)) {
      throw model::InputError(table.path(), 0, "--measure", "signal '" + RigSignalName(m.kind) + "' is given twice");
    }
    const std::optional<std::string> unit = m.column.unit.empty() ? std::nullopt : std::optional(m.column.unit);
    const model::NumericColumn column = model::SelectColumn(table, m.column.column, unit, RigSignalDimension(m.kind));
    RigSignal s;
    s.kind = m.kind;
    s.column = column.name;
    s.unit = column.unit;
    s.values = column.ToSi();
    if (IsDisplacement(m.kind)) {
      s.rest_level = RestLevel(s.values, rest);
      for (double& v : s.values) v -= s.rest_level;
    }
    out.signals.push_back(std::move(s));
  }
  return out;
}

}  // namespace qcar::fit
