#pragma once
// One test curve fitted into a component model: what `qcar fit` and the
// Python module's qcar.fit() share. The caller supplies the columns (read
// from a CSV file by the command line, numpy arrays from a script); this
// checks them, selects the degree (fit/select.h), builds the model file's
// content (model/component_model.h) and words the summary the command
// prints, so the two give the same model, bit for bit, and the same text.
// The summary includes the robust fit's account and the bands (fit/bands.h)
// at five points across the domain.

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fit/bands.h"
#include "fit/select.h"
#include "model/component_model.h"
#include "model/units.h"

namespace qcar::fit {

// What a component's axes measure and their default sign conventions
// (see README, "Sign conventions"); all unset/"as measured" for generic.
struct ComponentAxes {
  std::optional<model::Dimension> x, y;
  std::string x_name, y_name, x_convention, y_convention;
};
ComponentAxes AxesOf(model::ComponentKind kind);

// The options of `qcar fit`, with its defaults.
struct ComponentFitOptions {
  model::ComponentKind component = model::ComponentKind::kGeneric;
  std::string x_convention, y_convention;  // "": the component's default
  int degree = -1;                         // >= 0: fit this degree only
  int min_degree = 1, max_degree = 10;
  std::string select = "bic";              // bic, aic, cv, elbow
  double elbow_threshold = 1.0;            // percentage points of error %
  bool through_origin = false;
  std::optional<double> fixed_intercept;   // output units
  int cv_folds = 5;
  std::string robust;                      // "", "bisquare" or "huber" (fit/robust.h)
  double level = 0.95;                     // of the bands in the summary and figure
  bool simultaneous = false;               // Working-Hotelling/Scheffe bands

  // The degree selection these options ask for; false (and `error`) when
  // they are inconsistent (an unknown rule or robust weight function,
  // degrees out of 0..10, min above max, an origin constraint with a fixed
  // intercept, too few folds, a level outside (0, 1)...).
  bool ToSelection(DegreeSelectionOptions* selection, std::string* error) const;
};

// The band options of a fit's summary and figure (`level`, `simultaneous`).
IntervalOptions BandOptions(const ComponentFitOptions& options, IntervalKind kind);

// The columns of one fit, in their own units (not converted).
struct ComponentFitData {
  std::span<const double> x, y, w;   // w empty: unit weights
  model::Unit x_unit, y_unit;
  std::string x_name, y_name;        // "": the component's quantity names
  std::string w_name;                // the weight column's name ("" without one)
  // Where the data came from, for messages and provenance: the file ("" for
  // arrays), its SHA-256 and the file line of row i (null: rows have no lines,
  // messages then name the row as "w[i]").
  std::string file;
  std::string sha256;
  std::function<int(std::size_t)> line_of_row;
  // The CSV dialect the file was read in: its provenance record (null for
  // arrays) and the summary's "csv: ..." line ("" prints none).
  nlohmann::json csv_format;
  std::string csv_description;
};

struct ComponentFit {
  DegreeSelection selection;    // every degree tried, the chosen one marked
  model::ComponentModel model;  // what --json writes (schema qcar.component_model, version 3)
  ComponentFitOptions options;  // as given
};

// Checks the data (finite values, weights >= 0, enough distinct x for the lowest degree:
// InputErrors naming the file, line and column), fits and builds the model.
// Library errors that bad data cause are rethrown as InputError naming the
// file. Options must satisfy ToSelection (else std::invalid_argument).
ComponentFit FitComponent(const ComponentFitData& data, const ComponentFitOptions& options);

// The summary `qcar fit` prints: a headline ("FILE: force [N] vs deflection
// [mm], 302 points, spring", without a newline), the degree table, the
// chosen model's coefficients with standard errors and 95 % intervals, the
// robust fit's account (under `robust`) and the bands.
std::string FitHeadline(const ComponentFit& fit, const ComponentFitData& data);
std::string DegreeTableText(const DegreeSelection& selection);
std::string ChosenModelText(const ComponentFit& fit);
std::string RobustText(const model::RobustSummary& robust, const std::string& unit);
std::string BandsText(const ComponentFit& fit);
// Headline, the CSV dialect, a blank line, table, chosen model, robust
// account and bands: the whole summary.
std::string FitSummaryText(const ComponentFit& fit, const ComponentFitData& data);

// The bands of a model file's polynomial at x (input units), as `qcar eval
// --interval` prints them. Throws InputError naming `file` when the model
// carries no covariance (a version-1 or -2 file, a law from a paper, a fit
// without degrees of freedom), std::invalid_argument for invalid options.
std::vector<Interval> ModelIntervals(const model::ComponentModel& model, const std::vector<double>& x,
                                     const IntervalOptions& options, const std::string& file);

// "N/mm^2": the unit of the coefficient of x^k.
std::string CoefficientUnit(const std::string& y_unit, const std::string& x_unit, int k);

}  // namespace qcar::fit
