#pragma once
// `qcar identify` as a library: its settings, the run from a record to the
// summary, and everything it reports - the JSON report (schema
// qcar.identify_report), the final model file (qcar.component_model, version 2
// with effects), the terminal summary and the residual CSV. The command line
// (tools/cmd_identify.cc) and the Python module's qcar.identify() both call
// these, so a script gets the CLI's report field for field.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/bandwidth.h"
#include "fit/identify.h"
#include "fit/identify_joint.h"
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
  // Choose between Savitzky-Golay and central differences by the bandwidth
  // check (fit/bandwidth.h); false when the user named the differentiator
  // (--central-differences, --sg-window, --sg-order).
  bool auto_differentiator = true;
  double max_rate_error = 0.1;  // the check's largest relative gain error
  int holdout_blocks = 5;
  std::vector<double> split;  // FIT,SELECT,TEST fractions of a time-ordered split; empty: blocks
  double gap_factor = 1.5;
  double min_delta_bic = 10;
  double min_improvement = 0.01;  // relative select-RMSE drop an addition needs
  int max_effects = 6;
  int threads = 0;  // candidate evaluation threads (0: all); the result does not depend on it
  int screen_samples = 0;  // IdentifyOptions::screen_samples (0: no screening)
  std::vector<std::string> effects;  // types to try; empty: all
  bool schedule_polynomial = true;   // may propose the scheduled baseline (fit/identify.h)
  bool schedule_lag = true;          // may propose the scheduling input's lag (fit/identify.h)
  int max_parameters = 0;            // the parameter budget (fit/identify.h); 0: none
  std::string loss = "squared";      // squared, huber, cauchy
  double loss_scale = 0;             // output units
  int min_degree = 1, max_degree = 10;
  std::string select = "bic";
  int lb_lags = 20;
  double lb_level = 0.01;
  // --joint: the regressors of a joint law besides the input (fit/identify_joint.h),
  // tried after the loop; empty: none. Its largest total degree.
  std::vector<std::string> joint;
  int joint_max_degree = 4;
  // How the caller named each auxiliary input, for errors: {role, label},
  // e.g. {"displacement", "--aux displacement=travel"}; unlisted: "aux ROLE".
  std::vector<std::pair<std::string, std::string>> aux_labels;

  // The record and loop options these settings ask for, for a record with
  // or without time whose output unit is output_to_si SI units, with or
  // without a separate test record (--validate). False, with the option at
  // fault in `option` (as the CLI spells it, e.g. "--lowpass-hz") and what is
  // wrong in `error`, when inconsistent.
  bool ToOptions(bool has_time, double output_to_si, bool has_test_record, RecordOptions* record,
                 IdentifyOptions* identify, std::string* option, std::string* error) const;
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

// The differentiator's bandwidth check (fit/bandwidth.h) and what came of it.
struct DifferentiatorChoice {
  DifferentiatorCheck check;
  bool checked = false;         // false without time
  bool automatic = false;       // chosen by the check, not by the user
  bool central_differences = false;  // the one used
  std::string warning;          // empty: adequate
};

struct Identification {
  Record record;
  IdentifySummary summary;
  RecordUnits units;
  InputUnit input_unit;
  DifferentiatorChoice differentiator;
  std::string test_source;  // "" for the record's own test rows, else the test record's name
  std::optional<JointLawIdentification> joint;  // with --joint
};

// The record from its input (filtering, decimation, held-out blocks), with
// BuildRecord's complaints about the data as InputErrors naming `file` and
// the option (--lowpass-hz, --decimate, --trim-edges).
Record BuildRecordOrThrow(const RecordInput& input, const RecordOptions& options, const std::string& file);

// A separate test record (--validate): its input, read like the record's,
// and its name for the report and for errors.
struct TestRecordInput {
  RecordInput input;
  std::string file;
};

// The checks and the loop: enough distinct inputs, the differentiator's
// bandwidth check (the automatic choice unless settings name one), enough
// fit, select and test rows, every auxiliary input read by some part of the
// run (fit/aux_use.h; else an InputError naming its aux_labels entry), then fit::Identify with `test` as the test
// record when given (library errors rethrown as InputError naming `file`).
// The summary's warnings end with model::PlausibilityWarnings of the
// record's range (a unit read wrong).
Identification RunIdentification(const RecordInput& input, const RecordUnits& units,
                                 const IdentifySettings& settings, const RecordOptions& record_options,
                                 const IdentifyOptions& options, const std::string& file,
                                 const TestRecordInput* test = nullptr);

// The JSON report: protocol, fit/select/test scores, parameters with
// intervals and flags, correlation, Pareto list, steps, residual.
nlohmann::json IdentifyReportJson(const Identification& identification, const IdentifySettings& settings,
                                  const IdentifySource& source);
// The final law as a component model (version 2 when effects were added,
// 4 with a scheduled effect, 5 with a scheduled polynomial).
model::ComponentModel IdentifiedModel(const Identification& identification, const IdentifySettings& settings,
                                      const IdentifySource& source);
// The terminal summary: every trial, baseline vs final, the effects with
// their intervals, the signature correlations and the whiteness test.
std::string IdentifySummaryText(const Identification& identification);
// The one-line result ("result: added coulomb_friction; test RMSE 41.2 ->
// 12.5 N, degree 3 -> 1"), what --quiet prints; without a newline.
std::string IdentifyResultLine(const Identification& identification);
// One row per sample: t (s; the sample index without time), x (the model
// input's unit), y, baseline, final (both laws), residual_before,
// residual_after (the output's unit) and role (0 fit, 1 select, 2 test).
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
