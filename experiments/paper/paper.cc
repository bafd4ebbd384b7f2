#include "experiments/paper/paper.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "experiments/paper/format.h"
#include "experiments/paper/published_json.h"
#include "fit/select.h"
#include "model/atomic_file.h"
#include "model/polynomial.h"

namespace qcar::experiments {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Decimals as printed: the JSON keeps the printed digits (no trailing zeros
// occur in Tables 1-6), so the shortest round-trip text shows them.
int PrintedDecimals(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.15g", v);
  const char* dot = std::strchr(buffer, '.');
  return dot ? static_cast<int>(std::strlen(dot + 1)) : 0;
}

double RoundTo(double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(v * scale) / scale;
}

fit::PolynomialFit FitDegree(const std::vector<double>& x, const std::vector<double>& y, int degree) {
  fit::PolynomialFitOptions options;
  options.degree = degree;
  options.cv_folds = 0;
  return fit::FitPolynomial(x, y, {}, options);
}

}  // namespace

const PublishedEquation& Published::Equation(const std::string& id) const {
  for (const auto& e : equations) {
    if (e.id == id) return e;
  }
  throw std::out_of_range("no published equation " + id);
}

const Published::R2& Published::Table7(const std::string& component) const {
  for (const auto& r : table7) {
    if (r.component == component) return r;
  }
  throw std::out_of_range("no Table 7 entry for " + component);
}

const Published::Range& Published::RangeOf(const std::string& component) const {
  for (const auto& r : ranges) {
    if (r.component == component) return r;
  }
  throw std::out_of_range("no published range for " + component);
}

Published LoadPublished() {
  const auto j = nlohmann::json::parse(kPublishedJson);
  Published p;
  for (const auto& e : j.at("equations")) {
    PublishedEquation eq;
    eq.id = e.at("id");
    eq.component = e.at("component");
    eq.where = e.at("where");
    eq.printed = e.at("printed").is_null() ? "" : e.at("printed").get<std::string>();
    eq.degree = e.at("degree");
    if (!e.at("coefficients").is_null()) eq.coefficients = e.at("coefficients").get<std::vector<double>>();
    p.equations.push_back(eq);
  }
  for (const auto& t : j.at("tables")) {
    PublishedTable table;
    table.number = t.at("table");
    table.title = t.at("title");
    table.equation = t.at("equation");
    table.x = t.at("x").get<std::vector<double>>();
    for (const auto& v : t.at("y")) {
      table.y.push_back(v.is_null() ? std::nullopt : std::optional<double>(v.get<double>()));
      table.decimals.push_back(v.is_null() ? 0 : PrintedDecimals(v.get<double>()));
    }
    p.tables.push_back(table);
  }
  for (const auto& l : j.at("error_by_degree_pct")) {
    p.error_lists.push_back({l.at("component"), l.at("where"), l.at("degrees").get<std::vector<int>>(),
                             l.at("error_pct").get<std::vector<double>>(), l.at("chosen")});
  }
  for (const auto& r : j.at("table7_r2")) {
    p.table7.push_back({r.at("component"), r.at("linear"), r.at("nonlinear"), r.at("nonlinear_degree")});
  }
  for (const auto& [component, range] : j.at("ranges").items()) {
    p.ranges.push_back({component, range.at(0), range.at(1)});
  }
  return p;
}

std::vector<RegeneratedTable> RegenerateTables(const Published& published) {
  std::vector<RegeneratedTable> out;
  for (const auto& table : published.tables) {
    const PublishedEquation& eq = published.Equation(table.equation);
    RegeneratedTable r;
    r.number = table.number;
    r.title = table.title;
    r.equation_id = eq.id;
    // Refit the printed points at the equation's degree, when they determine it.
    std::vector<double> px, py;
    for (std::size_t i = 0; i < table.x.size(); ++i) {
      if (table.y[i]) {
        px.push_back(table.x[i]);
        py.push_back(*table.y[i]);
      }
    }
    std::optional<fit::PolynomialFit> refit;
    if (static_cast<int>(px.size()) >= eq.degree + 1) {
      refit = FitDegree(px, py, eq.degree);
      r.refit_coefficients = refit->coefficients;
    } else {
      r.notes.push_back("the " + std::to_string(px.size()) + " printed points cannot determine a degree-" +
                        std::to_string(eq.degree) + " law, so no refit");
    }
    for (std::size_t i = 0; i < table.x.size(); ++i) {
      RegeneratedRow row;
      row.x = table.x[i];
      row.printed = table.y[i];
      row.decimals = table.decimals[i];
      row.from_equation = eq.coefficients.empty() ? kNaN : model::EvaluatePolynomial(eq.coefficients, row.x);
      if (refit) row.refit = (*refit)(row.x);
      row.equation_matches_print = row.printed && std::isfinite(row.from_equation) &&
                                   RoundTo(row.from_equation, row.decimals) == RoundTo(*row.printed, row.decimals);
      r.rows.push_back(row);
    }
    out.push_back(r);
  }
  return out;
}

std::vector<DegreeStudy> StudyDegrees(const Published& published) {
  std::vector<DegreeStudy> out;
  unsigned seed = 20261213;
  for (const auto& list : published.error_lists) {
    DegreeStudy study;
    study.component = list.component;
    study.paper = &list;
    const auto& r2 = published.Table7(list.component);
    study.paper_linear_r2 = r2.linear;
    study.paper_nonlinear_r2 = r2.nonlinear;
    study.paper_degree = r2.degree;
    const auto& range = published.RangeOf(list.component);
    ReconstructionSpec& spec = study.spec;
    spec.component = list.component;
    spec.published = published.Equation(list.component + "_nonlinear").coefficients;
    spec.published_degree = r2.degree;
    spec.published_r2 = r2.nonlinear;
    spec.x_min = range.min;
    spec.x_max = range.max;
    spec.elliptical_loop = list.component != "spring";
    spec.seed = seed++;
    study.record = Reconstruct(spec);
    std::vector<double> error_pct, bic;
    for (int degree = 1; degree <= 10; ++degree) {
      study.fits.push_back(FitDegree(study.record.x, study.record.y, degree));
      error_pct.push_back(study.fits.back().stats.error_pct);
      bic.push_back(study.fits.back().stats.bic);
    }
    study.elbow_degree = 1 + fit::ApplySelectionPolicy(fit::SelectionPolicy::kElbow, error_pct, {}, 1.0);
    study.bic_degree = 1 + fit::ApplySelectionPolicy(fit::SelectionPolicy::kBic, error_pct, bic, 1.0);
    out.push_back(std::move(study));
  }
  return out;
}

}  // namespace qcar::experiments
