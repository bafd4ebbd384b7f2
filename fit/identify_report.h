#pragma once
// `qcar identify` as a library: its settings, the run from a record to the
// summary, and everything it reports - the JSON report (schema
// qcar.identify_report), the final model file (qcar.component_model, version 2
// with effects), the terminal summary and the residual CSV. The command line
// (tools/cmd_identify.cc) and the Python module's qcar.identify() both call
// these, so a script gets the CLI's report field for field.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/identify.h"
#include "fit/record.h"
#include "fit/record_io.h"
#include "model/component_model.h"

namespace qcar::fit {

// The options of `qcar identify` other than its files and columns, with its
// defaults (README, "qcar identify").
struct IdentifySettings {
  model::ComponentKind component = model::ComponentKind::kGeneric;
  bool x_is_position = false;
  bool smooth_y = false;
  double lowpass_hz = 0;
  int lowpass_order = 4;
  int decimate = 1;
  bool central_differences = false;
  int trim_edges = 0;
  int sg_window = 11, sg_order = 3;
  int holdout_blocks = 5;
  double gap_factor = 1.5;
  double min_delta_bic = 10;
  int max_effects = 6;
  std::vector<std::string> effects;  // types to try; empty: all
  std::string loss = "squared";      // squared, huber, cauchy
  double loss_scale = 0;             // output units
  int min_degree = 1, max_degree = 10;
  std::string select = "bic";
  int lb_lags = 20;
  double lb_level = 0.01;

  // The record and loop options these settings ask for, for a record with
  // or without time whose output unit is output_to_si SI units. False, with
  // the option at fault in `option` (as the CLI spells it, e.g.
  // "--lowpass-hz") and what is wrong in `error`, when inconsistent.
  bool ToOptions(bool has_time, double output_to_si, RecordOptions* record, IdentifyOptions* identify,
                 std::string* option, std::string* error) const;
};

// Where the record came from, for the report and the model's provenance.
struct IdentifySource {
  std::string file;                      // "" for arrays
  std::string sha256;                    // of the file's bytes ("" for arrays)
  std::string t_column;                  // "" without time
  std::vector<std::string> aux_columns;
  nlohmann::json csv_format;             // the CSV dialect read (null for arrays)
  bool assume_si = false;                // columns without a unit read as SI (--assume-si, assume_si=True)
};

// The model input's unit as reported: the x column's, or for a position
// column its derivative (SI m/s, since not every length unit has one).
struct InputUnit {
  std::string symbol;
  double to_si = 1;
};

struct Identification {
  Record record;
  IdentifySummary summary;
  RecordUnits units;
  InputUnit input_unit;
};

// The record from its input (filtering, decimation, held-out blocks), with
// BuildRecord's complaints about the data as InputErrors naming `file` and
// the option (--lowpass-hz, --decimate, --trim-edges).
Record BuildRecordOrThrow(const RecordInput& input, const RecordOptions& options, const std::string& file);

// The checks and the loop: enough distinct inputs and rows for held-out
// validation, then fit::Identify (library errors rethrown as InputError
// naming `file`). The summary's warnings end with model::PlausibilityWarnings
// of the record's range (a unit read wrong).
Identification RunIdentification(const RecordInput& input, const RecordUnits& units,
                                 const IdentifySettings& settings, const RecordOptions& record_options,
                                 const IdentifyOptions& options, const std::string& file);

// The laws' scores on another record (--validate): {"file", "baseline", "final"}.
nlohmann::json ValidationJson(const std::string& file, const IdentifySummary& summary, const Record& other);

// The JSON report; `validation` is ValidationJson's or null.
nlohmann::json IdentifyReportJson(const Identification& identification, const IdentifySettings& settings,
                                  const IdentifySource& source, const nlohmann::json& validation);
// The final law as a component model (version 2 when effects were added).
model::ComponentModel IdentifiedModel(const Identification& identification, const IdentifySettings& settings,
                                      const IdentifySource& source);
// The terminal summary: every trial, baseline vs final, the effects with
// their intervals, the signature correlations and the whiteness test.
std::string IdentifySummaryText(const Identification& identification);
// The one-line result ("result: added coulomb_friction; holdout RMSE 41.2 ->
// 12.5 N, degree 3 -> 1"), what --quiet prints; without a newline.
std::string IdentifyResultLine(const Identification& identification);
// One row per sample: t (s; the sample index without time), x (the model
// input's unit), y, baseline, final (both laws), residual_before,
// residual_after (the output's unit) and holdout (1: held out).
struct ResidualTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // one per name
};
ResidualTable ResidualColumns(const Identification& identification);
// The same as CSV under a header with units in brackets ("t [s]" or
// "sample [1]", "x [m/s]", "y [N]", ..., "holdout [1]"), 10 significant
// digits; it starts with that header, so numpy and pandas read it as it is.
std::string ResidualCsv(const Identification& identification);

}  // namespace qcar::fit
