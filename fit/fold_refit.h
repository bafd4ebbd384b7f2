#pragma once
// The K-fold refits of a cross-validated law (fit/identify.h, Validate):
// for each fold, the law refitted on the rows the fold keeps, started from
// its model-row optimum x*, and its prediction.
//
// Two steps instead of a refit. A fold drops one block of K - 1, so its
// optimum is near x*, and the first Levenberg-Marquardt steps from x*
// (fit/joint_fit.h) do nearly all of a refit. Step 1 needs only the R factor
// of [J | e] at x* on the fold's rows, and every fold's comes from one sweep:
// the sweep reduces each block's rows to their own R factor
// (fit/streamed_qr.h), and a fold's is the QR of the other blocks' factors
// stacked. Step 2 linearizes on the fold's rows at step 1's end (one sweep
// per fold) and is kept when its gain ratio rho = actual / predicted
// decrease is within kTwoStepGainTolerance of 1 (or the decrease is below
// the function tolerance). Why that test: along a Gauss-Newton step d, rho =
// 1 - d'Sd / d'J'Jd to second order, S the residuals' curvature the
// linearization leaves out, so |rho - 1| bounds the step's relative distance
// from the fold's optimum; after two steps what is left is of order
// |rho - 1| times the second step, itself a small part of the first. A fold
// whose steps fail (a cost that rises, rho out of range, a law that cannot
// be evaluated) is refitted in full from x*, as FoldRefit::kFull does every
// fold. The held-out block enters the fold law only through x*, as it
// enters a full refit through its start. Cost: one sweep with derivatives
// for all folds, then one per fold, against 5-10 per fold for refits.
// Measured against full refits: README (`qcar identify`, the loop) and
// tests/fit/test_identify_sweep.cc.

#include <vector>

#include "fit/effect_model.h"
#include "fit/joint_fit.h"
#include "fit/record.h"

namespace qcar::fit {

enum class FoldRefit {
  kTwoSteps,  // the two steps above, a full refit where they are not kept
  kFull,      // every fold refitted to convergence
};

inline constexpr double kTwoStepGainTolerance = 0.05;
// The steps' trust radius: nearly Gauss-Newton (damping 1e-8 of the scaled
// diagonal), so that a step the gain ratio accepts is not one a small radius
// merely shortened.
inline constexpr double kFoldStepTrustRadius = 1e8;

struct FoldLaw {
  std::vector<double> parameters;  // empty for a fold with no rows held out or none kept
  std::vector<double> predicted;   // the fold law's force at every sample (SI)
  bool stepped = false;            // the two steps were kept (no full refit)
};

// Per fold of `folds` (its fit rows and held-out rows, fit/record.h), from
// the model-row optimum `optimum`, with `options` (the fold refits' trust
// radius and tolerances).
std::vector<FoldLaw> FitFolds(const ModelStructure& structure, const Record& record,
                              const std::vector<Record::Fold>& folds, const std::vector<double>& optimum,
                              const JointFitOptions& options, FoldRefit mode);

}  // namespace qcar::fit
