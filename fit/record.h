#pragma once
// A component test record prepared for identification: the samples the
// effects see (model/effects/effect.h), in SI, with the derived signals
// (rate, velocity, displacement), the test segments and the rows' roles in
// the three-way protocol (fit, select, test).

#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "fit/differentiate.h"
#include "fit/lowpass.h"
#include "model/component_model.h"
#include "model/effects/effect.h"
#include "model/units.h"

namespace qcar::fit {

// What a record is made of, SI. x is the model input; with
// `x_is_position` it is a position column and the model input becomes its
// time derivative (a velocity), with the position kept as displacement.
struct RecordInput {
  model::ComponentKind component = model::ComponentKind::kGeneric;
  model::Dimension input = model::Dimension::kDimensionless;  // of the model input
  std::vector<double> t;             // s; empty when there is no time column
  std::vector<double> x;
  std::vector<double> y;             // N (or the output's SI unit)
  std::vector<double> displacement;  // m, optional auxiliary column
  // A scheduling input (--aux voltage=COL): effect parameters may depend
  // affinely on it (fit/effect_model.h, scheduled effects). SI (V); empty:
  // none. `schedule_input` names its role ("voltage"), `schedule_unit` its
  // SI unit.
  std::vector<double> schedule;
  std::string schedule_input, schedule_unit;
  bool x_is_position = false;
  double output_to_si = 1;           // errors are reported in the output's given unit
};

struct RecordOptions {
  SavitzkyGolayOptions differentiator;
  // A time step larger than gap_factor times the median step, or a step
  // that is not positive (time restarts), starts a new segment.
  double gap_factor = 1.5;
  int holdout_blocks = 5;  // each segment is cut into this many contiguous blocks
  // The default protocol: the last block of each segment is a test block
  // (no choice sees it) and one other block selects (see BuildRecord). False
  // when the test rows are another record (--validate): then no block is
  // kept for testing. Needs holdout_blocks >= 3.
  bool test_blocks = true;
  // A time-ordered split of the whole record instead of blocks: the first
  // fraction fits, the next selects, the last tests (fractions >= 0, summing
  // to 1; fit and select > 0). Empty: blocks.
  std::vector<double> split;
  // Smooth the output with the same Savitzky-Golay filter (derivative 0) the
  // rates are taken with, per segment ("parallel filtering" of identification
  // practice: the force and the derived accelerations then see the same
  // filter, so its lag and attenuation do not show up as a model error).
  bool smooth_output = false;
  // Zero-phase Butterworth low-pass (fit/lowpass.h), per segment, applied to
  // the raw x column before it is differentiated and, in parallel, to the
  // output: lowpass_hz the cutoff (0: none), lowpass_order the order.
  double lowpass_hz = 0;
  int lowpass_order = 4;
  // Decimation by this factor (1: none), per segment, after the rates are
  // taken: the anti-alias filter of fit/lowpass.h (Butterworth order 8 at
  // 0.8 x the new Nyquist frequency, zero phase) is applied identically to
  // the output, the model input, its rate and the displacement, then every
  // factor-th sample is kept (the first of each segment included). Errors are
  // then computed on the decimated samples. The sign of the full-rate motion
  // is decimated the same way into Sample::motion_sign (IDIM's sign column,
  // model/effects/coulomb_sign.h).
  int decimate = 1;
  // Rates by central differences (fit/differentiate.h: CentralDifference,
  // twice for a second derivative) instead of Savitzky-Golay.
  bool central_differences = false;
  // Samples dropped at both ends of every segment after filtering and
  // differentiation, before decimation (where filters and derivatives have
  // their edge effects). Each segment must keep at least 2 samples.
  int trim_edges = 0;

  bool IsValid(std::string* error) const;
};

// The role of a row in the three-way protocol: the law's parameters are
// fitted on kFit rows, every choice (effects, degree, elimination) is made by
// the error on kSelect rows, and kTest rows are scored once, at the end.
enum class RowRole : char { kFit = 0, kSelect = 1, kTest = 2 };

struct Record {
  std::vector<model::effects::Sample> samples;
  std::vector<double> y;                // SI
  model::effects::RecordTraits traits;
  std::vector<int> segment_starts;      // first sample of each segment, ascending
  std::vector<RowRole> role;            // per sample
  // The selection folds (fit/identify.h): fold[i] is the fold that holds
  // row i out, 0 .. folds - 1, or -1 for a row no fold holds out (test
  // rows; the fit rows of a `split`). Fold 0 holds out the select rows.
  // Empty: one fold, the select rows.
  std::vector<int> fold;
  int folds = 1;
  double output_to_si = 1;
  // The scheduling input per sample (SI; empty: none), what it is and its
  // range over the record.
  std::vector<double> schedule;
  std::string schedule_input, schedule_unit;
  double schedule_min = 0, schedule_max = 0;

  // The per-sample schedule for Predict (fit/effect_model.h), or null.
  const double* Schedule() const { return schedule.empty() ? nullptr : schedule.data(); }

  int size() const { return static_cast<int>(y.size()); }
  std::vector<int> FitRows() const;
  std::vector<int> SelectRows() const;
  std::vector<int> TestRows() const;
  std::vector<int> ModelRows() const;  // fit and select: what the final law is refitted on
  std::vector<int> AllRows() const;
  // Per fold: the model rows it fits on (those it does not hold out) and
  // the rows it holds out, both ascending.
  struct Fold {
    std::vector<int> fit, held_out;
  };
  std::vector<Fold> Folds() const;
  std::vector<double> X() const;
  std::pair<int, int> LongestSegment() const;  // first sample and length
};

// A thinned copy for a global search that evaluates a law many times (the
// effect initializer, fit/joint_fit.h): every factor-th sample of each
// segment (its first included), factor = ceil(size / max_samples), with dt
// and motion_previous spanning the kept samples, so the stateful effects'
// updates (exact for an input linear between samples, or integrated in
// substeps) run on the longer steps. The roles, the output and the
// scheduling input are those of the kept samples; the traits stay the full
// record's, so effect bounds and settings are the same. A record of at most
// max_samples is returned as it is.
Record ThinnedCopy(const Record& record, int max_samples);

// The screening windows of the identification loop (fit/identify.h,
// IdentifyOptions::screen_samples): every run of consecutive samples of one
// segment with the same role and fold keeps its first ceil(f * length)
// samples (at least 2, at most the run), f = max_model_rows / model rows, and
// each window is a segment of its own, so a stateful effect starts at rest
// there as at any segment start. Test rows are dropped. Contiguous windows,
// not every k-th sample: a stiff state (a Bouc-Wen term at 3 kHz) is
// integrated in substeps whose number follows the time covered, so thinning
// saves little, while shorter windows save in proportion. Every fold keeps
// rows to fit and rows to hold out. A record with at most max_model_rows
// model rows (or max_model_rows < 1) is returned as it is.
Record ScreeningCopy(const Record& record, int max_model_rows);

// Builds the record: segments from gaps and restarts in t; per segment the
// rate (and, with x_is_position, the velocity and its rate) by Savitzky-Golay
// at the segment's median step; the displacement from the auxiliary column,
// else x (length input), else the velocity integrated by the trapezoid rule
// with each segment's mean removed. Roles: each segment is cut into
// K = holdout_blocks contiguous blocks; with test_blocks the last one tests
// and block (s + 2) mod (K - 1) of segment s selects, else block
// (s + 2) mod K selects; the rest fit. So every segment is fitted, selected
// and tested on, never by random points. The selection folds rotate the
// select block over the segment's other non-test blocks: fold f holds out
// block (s + 2 + f) mod (K - 1) (or mod K), so every non-test block is held
// out once and fold 0 is the select rows. With `split`, one fold: the select
// rows. With `split` the roles follow the
// sample order of the whole record instead. With lowpass_hz or decimate (both need time) the signals are filtered as
// RecordOptions says; segments and held-out blocks are those of the
// decimated samples. Throws std::invalid_argument for inconsistent sizes, or
// a cutoff not below half the sampling frequency (callers check data).
Record BuildRecord(const RecordInput& input, const RecordOptions& options);

}  // namespace qcar::fit
