#pragma once
// Runs the identification loop on a synthetic record as the command line
// would: the generator's SI record is written as CSV text in the units a
// test chooses, read back by name with those units (fit/record_io.h), and
// identified. Nothing about the effect inside is passed on.

#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "fit/identify.h"
#include "fit/record.h"
#include "fit/record_io.h"
#include "fit/synthetic.h"
#include "model/table.h"
#include "model/units.h"

namespace qcar::testing_identify {

struct CsvUnits {
  std::string x = "m", y = "N", t = "s", displacement = "m";
  bool units_in_header = true;  // else passed as overrides
  bool with_time = true;
  bool with_displacement = false;
};

inline std::string FormatNumber(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

inline std::string ToCsv(const fit::SyntheticRecord& r, const CsvUnits& u) {
  const double fx = model::ParseUnit(u.x).to_si, fy = model::ParseUnit(u.y).to_si;
  const double ft = model::ParseUnit(u.t).to_si, fd = model::ParseUnit(u.displacement).to_si;
  const auto head = [&](const std::string& name, const std::string& unit) {
    return u.units_in_header ? name + " [" + unit + "]" : name;
  };
  std::string csv;
  if (u.with_time) csv += head("time", u.t) + ",";
  csv += head("input", u.x) + "," + head("force", u.y);
  if (u.with_displacement) csv += "," + head("travel", u.displacement);
  csv += "\n";
  for (std::size_t i = 0; i < r.x.size(); ++i) {
    if (u.with_time) csv += FormatNumber(r.t[i] / ft) + ",";
    csv += FormatNumber(r.x[i] / fx) + "," + FormatNumber(r.y[i] / fy);
    if (u.with_displacement) csv += "," + FormatNumber(r.displacement[i] / fd);
    csv += "\n";
  }
  return csv;
}

inline fit::Record RecordFromCsv(const std::string& csv, model::ComponentKind kind, const CsvUnits& u) {
  const model::Table table = model::ParseTable(csv, "synthetic.csv");
  fit::RecordColumns columns;
  columns.x = "input";
  columns.y = "force";
  if (u.with_time) columns.t = "time";
  if (u.with_displacement) columns.aux = {"travel"};
  if (!u.units_in_header) {
    columns.x_unit = u.x;
    columns.y_unit = u.y;
    columns.t_unit = u.t;
    if (u.with_displacement) columns.aux_units = {u.displacement};
  }
  columns.component = kind;
  return fit::BuildRecord(fit::ReadRecordInput(table, columns), fit::RecordOptions{});
}

inline fit::IdentifySummary IdentifySynthetic(const fit::SyntheticSpec& spec, const CsvUnits& units,
                                              fit::IdentifyOptions options = {}) {
  const fit::Record record = RecordFromCsv(ToCsv(fit::GenerateRecord(spec), units), spec.component, units);
  return fit::Identify(record, options);
}

// Damper dyno: three frequencies, velocity input.
inline fit::SyntheticSpec Dyno(std::vector<double> polynomial, double amplitude, double sigma, unsigned seed) {
  fit::SyntheticSpec s;
  s.component = model::ComponentKind::kDamper;
  s.polynomial = std::move(polynomial);
  s.frequencies = {0.5, 1.2, 2.5};
  s.amplitudes = {amplitude, amplitude, 0.6 * amplitude};
  s.cycles = 4;
  s.sample_rate = 200;
  s.noise_sigma = sigma;
  s.seed = seed;
  return s;
}

inline std::vector<std::string> AddedTypes(const fit::IdentifySummary& s) {
  std::vector<std::string> types;
  for (const auto& e : s.effects_added) types.push_back(e.type);
  return types;
}

// A single seed's check of "the truth lies inside the reported 95 %
// interval" fails 5 % of the time when the intervals are right; over the
// ~16 parameters the identify tests check that way, some check would fail
// half the time. So single-seed checks widen each 95 % interval about its
// centre to 99.9 % (normal quantiles 3.2905 / 1.9600; Bonferroni over 16
// checks: a 1.6 % family-wise false alarm rate). The 95 % rate itself is
// checked over 20 seeds (IdentifyCoverage in test_identify_oracle.cc).
inline constexpr double kSingleSeedWidening = 3.2905 / 1.9600;

inline bool InsideSingleSeedInterval(const std::array<double, 2>& interval95, double truth) {
  const double centre = 0.5 * (interval95[0] + interval95[1]);
  const double half = 0.5 * (interval95[1] - interval95[0]) * kSingleSeedWidening;
  return centre - half <= truth && truth <= centre + half;
}

// The loop's trials, step by step, for failure messages.
inline std::string Describe(const fit::IdentifySummary& s) {
  std::string text = "baseline rmse " + std::to_string(s.baseline.rmse) + " select " +
                     std::to_string(s.baseline.select_rmse) + ", final rmse " +
                     std::to_string(s.final.rmse) + " select " + std::to_string(s.final.select_rmse) +
                     ", degree " + std::to_string(s.baseline_structure.degree) + "\n";
  for (std::size_t step = 0; step < s.steps.size(); ++step) {
    for (const auto& t : s.steps[step]) {
      if (!t.applicable) continue;
      text += "  step " + std::to_string(step) + " " + t.type + ": select " + std::to_string(t.select_rmse) +
              " dBIC " + std::to_string(t.delta_bic) + (t.added ? " ADDED" : "") +
              (t.screened_out ? " (screened out)" : "") + " [";
      for (double p : t.parameters) text += std::to_string(p) + " ";
      text += "]\n";
    }
  }
  return text;
}

// Whether the loop tried a candidate of this type at some step.
inline bool Tried(const fit::IdentifySummary& s, const std::string& type) {
  for (const auto& step : s.steps) {
    for (const auto& trial : step) {
      if (trial.type == type) return true;
    }
  }
  return false;
}

}  // namespace qcar::testing_identify
