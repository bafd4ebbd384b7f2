#include "fit/select.h"

#include "fit/orthogonal.h"

#include <cmath>
#include <stdexcept>

namespace qcar::fit {

const char* ToString(SelectionPolicy policy) {
  switch (policy) {
    case SelectionPolicy::kElbow: return "elbow";
    case SelectionPolicy::kBic: return "bic";
    case SelectionPolicy::kAic: return "aic";
    case SelectionPolicy::kCv: return "cv";
  }
  return "?";
}

SelectionPolicy ParseSelectionPolicy(const std::string& text) {
  for (auto policy : {SelectionPolicy::kElbow, SelectionPolicy::kBic, SelectionPolicy::kAic,
                      SelectionPolicy::kCv}) {
    if (text == ToString(policy)) return policy;
  }
  throw std::invalid_argument("unknown selection policy '" + text + "' (use elbow, bic, aic or cv)");
}

bool DegreeSelectionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (min_degree < 0 || max_degree > 10 || min_degree > max_degree) {
    return fail("degrees must satisfy 0 <= min_degree <= max_degree <= 10");
  }
  if (!(elbow_threshold_pct >= 0)) return fail("the elbow threshold must be >= 0");
  if (policy == SelectionPolicy::kCv && fit.cv_folds == 0) {
    return fail("selection by cv needs cross-validation (cv_folds >= 2)");
  }
  if (robust && !robust->IsValid(error)) return false;
  PolynomialFitOptions probe = fit;
  probe.degree = std::max(min_degree, 1);
  return probe.IsValid(error);
}

int ApplySelectionPolicy(SelectionPolicy policy, const std::vector<double>& error_pct,
                         const std::vector<double>& criterion, double elbow_threshold_pct) {
  const int count = static_cast<int>(error_pct.size());
  if (count == 0) return -1;
  if (policy == SelectionPolicy::kElbow) {
    for (int i = 0; i + 1 < count; ++i) {
      if (error_pct[i] - error_pct[i + 1] < elbow_threshold_pct) return i;
    }
    return count - 1;
  }
  int best = -1;
  for (int i = 0; i < count; ++i) {
    if (std::isfinite(criterion[i]) && (best < 0 || criterion[i] < criterion[best])) best = i;
  }
  return best < 0 ? 0 : best;
}

DegreeSelection SelectDegree(std::span<const double> x, std::span<const double> y,
                             std::span<const double> w, const DegreeSelectionOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  DegreeSelection selection;
  const int distinct = CountDistinct(x, w, kDistinctCountCap);
  for (int degree = options.min_degree; degree <= options.max_degree; ++degree) {
    PolynomialFitOptions fit_options = options.fit;
    fit_options.degree = degree;
    if (!fit_options.IsValid(nullptr)) continue;  // e.g. degree 0 through the origin
    if (EstimatedCoefficientCount(fit_options) > distinct) {
      selection.warnings.push_back("degree " + std::to_string(degree) + " and above skipped: degree >= distinct points (" +
                                   std::to_string(distinct) + " distinct x values)");
      break;
    }
    if (options.robust) selection.fits.push_back(FitRobustPolynomial(x, y, w, fit_options, *options.robust));
  }
  if (!options.robust) {
    // Every degree from one pass (fit/orthogonal.h); the chosen one is
    // refined below.
    selection.fits = FitAllDegrees(x, y, w, options.fit, options.min_degree, options.max_degree);
  }
  if (selection.fits.empty()) {
    throw std::invalid_argument("no degree in " + std::to_string(options.min_degree) + ".." +
                                std::to_string(options.max_degree) + " can be fitted to " +
                                std::to_string(distinct) + " distinct x values");
  }
  std::vector<double> error_pct, criterion;
  for (const auto& fit : selection.fits) {
    error_pct.push_back(fit.stats.error_pct);
    switch (options.policy) {
      case SelectionPolicy::kBic: criterion.push_back(fit.stats.bic); break;
      case SelectionPolicy::kAic: criterion.push_back(fit.stats.aic); break;
      case SelectionPolicy::kCv: criterion.push_back(fit.stats.cv_rmse); break;
      case SelectionPolicy::kElbow: criterion.push_back(0); break;
    }
  }
  selection.chosen = ApplySelectionPolicy(options.policy, error_pct, criterion,
                                          options.elbow_threshold_pct);
  for (int i = 0; i < static_cast<int>(selection.fits.size()); ++i) {
    if (i != selection.chosen) std::vector<double>().swap(selection.fits[i].robust_weights);
  }
  PolynomialFit& chosen = selection.fits[selection.chosen];
  if (chosen.method == "orthogonal") {
    // The accurate fit of the chosen degree, started from the pass's factor
    // and solution (fit/polyfit.h: FitPolynomialFrom).
    PolynomialFitOptions fit_options = options.fit;
    fit_options.degree = chosen.degree;
    FitStart start;
    start.r_factor = chosen.r_factor;
    start.scaled_coefficients = chosen.scaled_coefficients;
    start.cv_rmse = chosen.stats.cv_rmse;
    chosen = FitPolynomialFrom(x, y, w, fit_options, start);
  }
  char rule[64];
  if (options.policy == SelectionPolicy::kElbow) {
    std::snprintf(rule, sizeof rule, "elbow(%g pp)", options.elbow_threshold_pct);
  } else {
    std::snprintf(rule, sizeof rule, "min %s", ToString(options.policy));
  }
  selection.rule = rule;
  return selection;
}

}  // namespace qcar::fit
