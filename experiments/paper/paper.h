#pragma once
// `qcar paper`: the paper's tables regenerated, side by side with what it
// printed. The published numbers are transcribed in published.json (compiled
// into the binary) with their table and equation numbers; everything else is
// computed here by qcar's own fitting library and simulator.

#include <optional>
#include <string>
#include <vector>

#include "experiments/paper/reconstruction.h"
#include "fit/polyfit.h"

namespace qcar::experiments {

struct PublishedEquation {
  std::string id, component, where, printed;
  int degree = 0;
  std::vector<double> coefficients;  // ascending; empty when not printed
};

struct PublishedTable {
  int number = 0;
  std::string title, equation;
  std::vector<double> x;
  std::vector<std::optional<double>> y;  // nullopt where the paper prints "-"
  std::vector<int> decimals;             // printed decimals of each y
};

struct PublishedDegreeList {
  std::string component, where;
  std::vector<int> degrees;
  std::vector<double> error_pct;
  int chosen = 0;
};

struct Published {
  std::vector<PublishedEquation> equations;
  std::vector<PublishedTable> tables;
  std::vector<PublishedDegreeList> error_lists;
  struct R2 { std::string component; double linear = 0, nonlinear = 0; int degree = 0; };
  std::vector<R2> table7;
  struct Range { std::string component; double min = 0, max = 0; };
  std::vector<Range> ranges;

  const PublishedEquation& Equation(const std::string& id) const;
  const R2& Table7(const std::string& component) const;
  const Range& RangeOf(const std::string& component) const;
};

// The transcription compiled into qcar (experiments/paper/published.json).
Published LoadPublished();

// One table regenerated twice: from the published equation and by refitting
// the printed points.
struct RegeneratedRow {
  double x = 0;
  std::optional<double> printed;
  double from_equation = 0;           // NaN when the equation is not printed
  std::optional<double> refit;        // nullopt when the points cannot determine the fit
  int decimals = 0;
  bool equation_matches_print = false;  // equal after rounding to the printed decimals
};

struct RegeneratedTable {
  int number = 0;
  std::string title, equation_id;
  std::vector<RegeneratedRow> rows;
  std::vector<double> refit_coefficients;  // ascending; empty if not determined
  std::vector<std::string> notes;
};

std::vector<RegeneratedTable> RegenerateTables(const Published& published);

// Table 7 and the error-by-degree lists, on the documented reconstructions.
struct DegreeStudy {
  std::string component;
  ReconstructionSpec spec;
  Reconstruction record;
  std::vector<fit::PolynomialFit> fits;  // degrees 1..10
  int elbow_degree = 0;                  // the paper's rule, 1 pp
  int bic_degree = 0;
  const PublishedDegreeList* paper = nullptr;
  double paper_linear_r2 = 0, paper_nonlinear_r2 = 0;
  int paper_degree = 0;
};

std::vector<DegreeStudy> StudyDegrees(const Published& published);

struct PaperReportOptions {
  std::string out_dir;
  bool force = false;  // replace read-only files in out_dir (model/output_file.h)
};

// A figure the report links to: its data are written as CSV next to the
// report, and the caller draws it (tools/plot_paper.py) - experiments/ does
// not run programs.
struct FigureJob {
  std::string script;             // a plot script in tools/
  std::string png;                // path of the PNG it draws
  std::vector<std::string> args;  // its arguments, less the output (tools/plotting.h adds it)
};

struct PaperReportSummary {
  std::string report;             // out_dir/report.md
  std::vector<std::string> data_files;
  std::vector<FigureJob> figures;
};

// Writes out_dir/report.md and the figures' data (all atomically).
PaperReportSummary WritePaperReport(const PaperReportOptions& options);

}  // namespace qcar::experiments
