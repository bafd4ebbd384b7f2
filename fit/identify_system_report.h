#pragma once
// `qcar identify-system` as a library: its settings, the run from a record
// file to the summary, and everything it reports - the JSON report (schema
// qcar.system_report), the oscillator's model file (qcar.system_model), the
// quarter car's updated component files and vehicle, the terminal summary and
// the CSV the figures are drawn from. The command line (tools/
// cmd_identify_system.cc) and the Python module's qcar.identify_system() both
// call these, so a script gets the CLI's report field for field.
//
// Both structures: `oscillator` (fit/system_identify.h, an input and an
// output column) and `quarter-car` (fit/rig_identify.h, a rig record).

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/rig_identify.h"
#include "fit/rig_record.h"
#include "fit/system_identify.h"
#include "fit/system_record_io.h"
#include "model/output_file.h"
#include "model/system_model.h"
#include "model/table.h"

namespace qcar::fit {

// The options of `qcar identify-system` other than its outputs, with its
// defaults (README, "qcar identify-system"); option names in comments.
struct IdentifySystemSettings {
  std::string data;                      // the record file (CSV or .mat)
  std::string structure = "oscillator";  // --structure: oscillator or quarter-car
  model::CsvOptions csv;
  std::string t_column;                  // --t
  // Both structures.
  std::vector<std::string> effects;      // --effects; "none" or empty with effects_given: none
  bool effects_given = false;            // false: every effect type
  int substeps = 0;                      // --substeps (0: from the model)
  int holdout_blocks = 5;
  double min_delta_bic = 10;
  double min_improvement_pct = 2;
  // Oscillator.
  std::string input, output;             // --input, --output COL[:UNIT]
  double fs = 0;                         // --fs, without --t
  std::string rows;                      // --rows A:B
  std::vector<std::string> test_rows;    // --test-rows [NAME=]A:B
  int init_samples = 50;
  int max_degree = 3;
  std::string input_hold = "cubic";
  std::string initial_state = "estimate";
  std::vector<std::string> test_initial;  // NAME=RULE
  int shooting_samples = 0;
  double mass = 0;                       // --mass [kg]; 0: fitted
  int lb_lags = 20;
  double lb_level = 0.01;
  // Quarter car.
  std::string vehicle;                   // --vehicle: light, heavy or a file
  std::string spring, damper, tire;      // --spring/--damper/--tire: component model files
  std::string road;                      // --road COL[:UNIT]
  std::vector<std::string> measures;     // --measure SIGNAL=COL[:UNIT]
  std::vector<std::string> validate;     // --validate RIG2.csv
  bool fit_masses = false;
  bool no_law_factors = false;
  int rest_samples = 50;
  double test_fraction = 0.2;
  double max_misfit = 4;
  int max_changes = 3;
  std::string extrapolate = "polynomial";
};

// The oscillator's record, rows and options, read and checked.
struct OscillatorRun {
  model::CsvFormat format;
  SystemRecord record;
  SystemSignals signals;
  std::vector<NamedRange> tests;
  std::vector<SampleRange> training;
  SystemIdentifyOptions options;
  double to_output = 1;  // SI -> the output's unit as given
  SystemIdentifySummary summary;
};

// The quarter car's records, vehicle and options, read and checked.
struct RigRun {
  RigRecord record;
  std::vector<RigRecord> validation;
  model::VehicleDefinition definition;  // with --spring/--damper/--tire applied
  model::Vehicle vehicle;
  RigIdentifyOptions options;
  RigIdentifySummary summary;
};

struct SystemIdentification {
  IdentifySystemSettings settings;
  std::string sha256;  // of the record file's bytes; "" for a record in memory
  std::optional<OscillatorRun> oscillator;  // exactly one of the two
  std::optional<RigRun> rig;
};

// Records given in memory instead of read from files (the Python module's
// arrays, model::MemoryTable): `data` replaces the file settings.data, and
// validate[i], when set, the file settings.validate[i] (validate is empty or
// has one entry per --validate record). The settings' names then only name
// the records in messages and the report, whose sha256 is null for them.
struct SystemRecordTables {
  std::optional<model::Table> data;
  std::vector<std::optional<model::Table>> validate;
};

// Reads the record (and --validate records, the vehicle) and checks the
// settings, without identifying: the command line checks its outputs
// between this and IdentifySystemRun. A bad option value throws
// model::OptionValueError naming the option (the CLI's usage error), bad
// input model::InputError naming the file.
SystemIdentification PrepareSystemIdentification(const IdentifySystemSettings& settings,
                                                 SystemRecordTables tables = {});
// The identification itself (library errors rethrown as InputError naming
// the file); fills the run's summary.
void IdentifySystemRun(SystemIdentification& identification);

// The JSON report, schema qcar.system_report version 1.
nlohmann::json SystemReportJson(const SystemIdentification& identification);
// The summary's warnings, as the CLI prints them after "warning: ".
const std::vector<std::string>& SystemWarnings(const SystemIdentification& identification);
// The terminal summary the CLI prints without --quiet (heading included).
std::string SystemSummaryText(const SystemIdentification& identification);
// The oscillator's one-line result (--quiet), with a newline; "" for the quarter car.
std::string SystemResultLine(const SystemIdentification& identification);

// Oscillator: the final model `qcar predict` runs.
model::SystemModel IdentifiedSystemModel(const SystemIdentification& identification);
// Oscillator: the final model's simulation over the report's residual range:
// t (s from the record's first row), measured, simulated and residual
// (simulated - measured) in the output's unit; with_units: "t [s]" headers.
std::string SystemSimulationCsv(const SystemIdentification& identification, bool with_units);

// Quarter car: writes DIR/spring.json, damper.json, tire.json (version 2
// component files with the effects added and the law factors applied) and
// DIR/vehicle.json referencing them.
void WriteRigModels(const SystemIdentification& identification, const std::string& dir,
                    const model::OutputOptions& options);
// Quarter car: t and, per signal, measured, baseline and final columns
// ("a_s:measured", ...) in the signals' units, the figure's data.
std::string RigOverlayCsv(const SystemIdentification& identification);

}  // namespace qcar::fit
