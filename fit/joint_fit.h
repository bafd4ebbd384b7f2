#pragma once
// Fitting a polynomial and its effects jointly (Ceres), and starting a new
// effect's parameters where the joint fit can find the right optimum
// (NLopt).
//
// Joint fit. The residuals y_i - F(x_i) over the chosen rows are computed in
// time order (states such as a lag's need the whole sequence), with their
// Jacobian by forward-mode automatic differentiation in the same sweep:
// Ceres Jets carry the derivatives of the effects' states from sample to
// sample (fit/effect_model.h, PredictEach), one sweep per evaluation for laws
// of up to 32 parameters. Levenberg-Marquardt (Ceres' trust-region rules,
// fit/joint_fit.cc) on the reduced system: each row [j_i, e_i] is folded
// into the (k+1) x (k+1) R factor of [J | e] as the sweep reaches it
// (fit/streamed_qr.h), so the n x k Jacobian is never stored and a step is
// a k x k solve with QR's accuracy; memory is O(k^2) besides the record.
// Effect parameters are kept inside the bounds their headers give. A robust
// loss is optional: each residual e is replaced by sign(e) sqrt(rho(e^2)),
// whose square is rho(e^2): the same objective as a per-point loss, and exact
// for Huber (e unchanged within the scale) and Cauchy.
//
// Initializer. A candidate effect is added to the current law with the
// current parameters held. For an additive effect F += g * shape(theta) the
// gain g enters linearly: for each theta the gain and the polynomial are
// re-solved by linear least squares (variable projection), so the search
// runs over the shape parameters only (a smoothing velocity, a Dahl rho, a
// bump stop's threshold and power). Other effects (lag, drift, lift_off) are
// searched over all their parameters with the rest of the law held. The
// search is NLopt's DIRECT-L (global, derivative-free, on the bounded box,
// in log coordinates for parameters spanning more than two decades),
// polished by BOBYQA. A bump stop tries both ends. The joint fit then starts
// from the best point.

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/record.h"

namespace qcar::fit {

enum class RobustLoss { kSquared, kHuber, kCauchy };
const char* ToString(RobustLoss loss);
RobustLoss ParseRobustLoss(const std::string& text);  // throws std::invalid_argument

struct JointFitOptions {
  RobustLoss loss = RobustLoss::kSquared;
  double loss_scale = 0;  // SI output; required > 0 for a robust loss
  int max_iterations = 100;
  double function_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;
  int initializer_evaluations = 150;
  // Levenberg-Marquardt's first trust radius (Ceres' default); a refit from
  // a nearby optimum may start at the radius that fit ended with
  // (JointFitSummary::trust_radius), so that it need not grow it back.
  double initial_trust_radius = 1e4;  // per searched dimension (DIRECT-L), plus as many for BOBYQA

  bool IsValid(std::string* error) const;
};

struct JointFitSummary {
  std::vector<double> parameters;
  double cost = 0;       // 0.5 * sum of (transformed) squared residuals at the end
  // SumOfSquares at the end (SI) when the last cost came from a sweep on
  // doubles with the squared loss (kept from that sweep); NaN otherwise.
  double sse = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;
  double trust_radius = 0;  // Levenberg-Marquardt's at the end
  bool usable = false;   // false only when the law cannot be evaluated at the start
  std::string report;    // one line: iterations, cost before and after, why it stopped
};

// Fits every parameter of `structure` to record.y on `rows`, from `initial`.
JointFitSummary FitJointly(const ModelStructure& structure, const Record& record,
                           const std::vector<int>& rows, const std::vector<double>& initial,
                           const JointFitOptions& options);

// Sum of squared residuals (SI) of the law on `rows`.
double SumOfSquares(const ModelStructure& structure, const std::vector<double>& parameters,
                    const Record& record, const std::vector<int>& rows);

// The residuals y - F on `rows` and their Jacobian with respect to every
// parameter (row-major, rows x ParameterCount), at `parameters`, by the
// joint fit's automatic differentiation. Returns false when the law cannot
// be evaluated there.
bool ResidualJacobian(const ModelStructure& structure, const std::vector<double>& parameters,
                      const Record& record, const std::vector<int>& rows, std::vector<double>* residuals,
                      std::vector<double>* jacobian);

// visit(i, e_i, gradient_i) for each of `rows` in sample order (i its index
// in `rows`): the residual y - F there and its gradient with respect to every
// parameter (ParameterCount values, valid during the call), from one forward
// sweep through the record: nothing n-long is stored (a law of more than 32
// parameters falls back to ResidualJacobian).
void ForEachResidualRow(const ModelStructure& structure, const std::vector<double>& parameters,
                        const Record& record, const std::vector<int>& rows,
                        const std::function<void(int, double, const double*)>& visit);

struct EffectStart {
  EffectInstance instance;
  std::vector<double> parameters;  // the whole law's, with the new effect's appended
  double sse = 0;                  // on the rows, at the start (SI)
};

// Adds effect `kind` to `structure` (with `parameters`) and returns the best
// start found on `rows` by the initializer described above.
EffectStart InitializeEffect(int kind, const ModelStructure& structure,
                             const std::vector<double>& parameters, const Record& record,
                             const std::vector<int>& rows, const JointFitOptions& options);

}  // namespace qcar::fit
