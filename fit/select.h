#pragma once
// Choosing the polynomial degree. Every candidate degree is fitted and its
// statistics kept, so the choice can be shown and argued with; the policy
// only marks one of them.

#include <span>
#include <string>
#include <vector>

#include "fit/polyfit.h"
#include "fit/robust.h"

namespace qcar::fit {

enum class SelectionPolicy {
  // The paper's rule: the smallest degree after which one more degree lowers
  // error_pct = 100 (1 - R^2) by less than `elbow_threshold_pct` percentage
  // points. With the paper's printed lists (spring, damper, tire) and the
  // default 1 point, this gives its choices 4, 3 and 2.
  kElbow,
  kBic,  // smallest BIC
  kAic,  // smallest AIC
  kCv,   // smallest k-fold contiguous cross-validated RMSE
};

const char* ToString(SelectionPolicy policy);
// Parses "elbow", "bic", "aic", "cv"; throws std::invalid_argument otherwise.
SelectionPolicy ParseSelectionPolicy(const std::string& text);

struct DegreeSelectionOptions {
  int min_degree = 1;
  int max_degree = 10;
  SelectionPolicy policy = SelectionPolicy::kBic;
  double elbow_threshold_pct = 1.0;
  PolynomialFitOptions fit;  // its degree is ignored
  // Fit every degree robustly (fit/robust.h): the policies then compare the
  // statistics of each degree's final weighted fit, as that header defines them.
  std::optional<RobustOptions> robust;

  bool IsValid(std::string* error) const;
};

struct DegreeSelection {
  std::vector<PolynomialFit> fits;  // one per degree tried, ascending
  int chosen = -1;                  // index into fits
  std::string rule;                 // e.g. "elbow(1 pp)"
  std::vector<std::string> warnings;

  const PolynomialFit& Chosen() const { return fits.at(chosen); }
};

// Fits min_degree..max_degree. Degrees that would need more distinct x values
// than the data have are skipped with a warning ("degree >= distinct points").
// Under `robust` only the chosen fit keeps its robust_weights (memory).
// Throws std::invalid_argument when not even min_degree can be fitted.
DegreeSelection SelectDegree(std::span<const double> x, std::span<const double> y,
                             std::span<const double> w, const DegreeSelectionOptions& options);
inline DegreeSelection SelectDegree(const std::vector<double>& x, const std::vector<double>& y,
                                    const std::vector<double>& w, const DegreeSelectionOptions& options) {
  return SelectDegree(std::span<const double>(x), std::span<const double>(y), std::span<const double>(w), options);
}

// The policy applied to a list of per-degree values (exposed for tests and
// for the paper's printed lists). `error_pct`, `criterion` are per degree,
// ascending; returns the chosen index. For kElbow `criterion` is ignored; for
// the others the smallest finite criterion wins (ties: lowest degree).
int ApplySelectionPolicy(SelectionPolicy policy, const std::vector<double>& error_pct,
                         const std::vector<double>& criterion, double elbow_threshold_pct);

}  // namespace qcar::fit
