#include "fit/joint_law_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "fit/identify.h"
#include "fit/linear_terms.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string InputRole(const Record& record) {
  return record.traits.input == model::Dimension::kVelocity ? "velocity" : "displacement";
}

const char* Symbol(const std::string& role) {
  return role == "displacement" ? "d" : role == "velocity" ? "v" : "a";
}

// Each sample's regressors, input first.
struct Regressors {
  std::vector<std::string> roles;
  std::vector<model::JointRegressor> scaled;  // center, scale, domain from the model rows
};

// The design row of sample i: the pure powers z0^0..z0^d, then the joint monomials.
void DesignRow(const Regressors& g, const std::vector<std::vector<int>>& monomials, int degree,
               const model::effects::Sample& s, double* row) {
  double power[model::kMaxJointRegressors][model::kMaxJointDegree + 1];
  for (std::size_t k = 0; k < g.roles.size(); ++k) {
    const double z = (RegressorAt(s, g.roles[k]) - g.scaled[k].center) / g.scaled[k].scale;
    power[k][0] = 1;
    for (int p = 1; p <= degree; ++p) power[k][p] = power[k][p - 1] * z;
  }
  for (int p = 0; p <= degree; ++p) row[p] = power[0][p];
  for (std::size_t m = 0; m < monomials.size(); ++m) {
    double v = 1;
    for (std::size_t k = 0; k < g.roles.size(); ++k) v *= power[k][monomials[m][k]];
    row[degree + 1 + static_cast<int>(m)] = v;
  }
}

Eigen::MatrixXd Design(const Regressors& g, const std::vector<std::vector<int>>& monomials, int degree,
                       const Record& record, const std::vector<int>& rows) {
  const int p = degree + 1 + static_cast<int>(monomials.size());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> x(rows.size(), p);
  for (std::size_t i = 0; i < rows.size(); ++i) DesignRow(g, monomials, degree, record.samples[rows[i]], x.row(i).data());
  return x;
}

Eigen::VectorXd Targets(const Record& record, const std::vector<int>& rows) {
  Eigen::VectorXd y(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) y[i] = record.y[rows[i]];
  return y;
}

}  // namespace

bool JointLawOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (roles.empty()) return fail("a joint law needs at least one regressor besides the input");
  if (static_cast<int>(roles.size()) + 1 > model::kMaxJointRegressors) {
    return fail("a joint law takes at most " + std::to_string(model::kMaxJointRegressors - 1) +
                " regressors besides the input");
  }
  for (std::size_t i = 0; i < roles.size(); ++i) {
    if (model::JointRoleUnit(roles[i]).empty()) {
      return fail("unknown regressor '" + roles[i] + "' (use displacement, velocity or acceleration)");
    }
    if (std::find(roles.begin(), roles.begin() + i, roles[i]) != roles.begin() + i) {
      return fail("regressor '" + roles[i] + "' given twice");
    }
  }
  if (max_degree < 1 || max_degree > model::kMaxJointDegree) {
    return fail("the joint law's total degree must be 1 to " + std::to_string(model::kMaxJointDegree));
  }
  if (static_cast<int>(model::JointMonomials(static_cast<int>(roles.size()) + 1, max_degree).size()) >
      model::kMaxJointTerms) {
    return fail("a joint law of total degree " + std::to_string(max_degree) + " in " +
                std::to_string(roles.size() + 1) + " regressors has more than " +
                std::to_string(model::kMaxJointTerms) + " joint monomials");
  }
  return true;
}

bool RecordHasRegressor(const Record& record, const std::string& role, std::string* why_not) {
  const std::string input = InputRole(record);
  auto no = [&](const std::string& why) {
    if (why_not) *why_not = why;
    return false;
  };
  if (record.traits.input != model::Dimension::kVelocity && record.traits.input != model::Dimension::kLength) {
    return no("the model input is neither a displacement nor a velocity");
  }
  if (role == input) return no("the " + role + " is the model input itself");
  if (role == "displacement" && !record.traits.has_displacement) return no("the record has no displacement");
  if (role == "velocity" && !record.traits.has_motion) return no("the record has no velocity (no time column)");
  if (role == "acceleration" && (input != "velocity" || !record.traits.has_time)) {
    return no("the record has no acceleration (it is the rate of a velocity input with a time column)");
  }
  return true;
}

double RegressorAt(const model::effects::Sample& s, const std::string& role) {
  if (role == "displacement") return s.displacement;
  if (role == "velocity") return s.motion;
  return s.rate;  // acceleration: the rate of a velocity input
}

JointLawFit FitJointLaw(const Record& record, const JointLawOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  for (const std::string& role : options.roles) {
    if (!RecordHasRegressor(record, role, &error)) throw std::invalid_argument("joint law: " + error);
  }
  const std::vector<int> rows = record.ModelRows();
  Regressors g;
  g.roles.push_back(InputRole(record));
  g.roles.insert(g.roles.end(), options.roles.begin(), options.roles.end());
  for (const std::string& role : g.roles) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int i : rows) {
      const double v = RegressorAt(record.samples[i], role);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    model::JointRegressor r;
    r.role = role;
    r.unit = model::JointRoleUnit(role);
    r.center = 0.5 * (lo + hi);
    r.scale = hi > lo ? 0.5 * (hi - lo) : 1.0;
    r.domain = {lo, hi};
    g.scaled.push_back(r);
  }
  const int regressors = static_cast<int>(g.roles.size());
  const std::vector<Record::Fold> folds = record.Folds();
  const double u = record.output_to_si;

  JointLawFit best;
  best.bic = std::numeric_limits<double>::infinity();
  for (int d = 1; d <= options.max_degree; ++d) {
    const std::vector<std::vector<int>> monomials = model::JointMonomials(regressors, d);
    const int p = d + 1 + static_cast<int>(monomials.size());
    if (static_cast<int>(rows.size()) <= p + 1) break;
    const Eigen::MatrixXd x = Design(g, monomials, d, record, rows);
    const Eigen::VectorXd y = Targets(record, rows);
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
    const Eigen::VectorXd beta = qr.solve(y);
    const double sse = (y - x * beta).squaredNorm();
    // In the output's unit, as the loop's BIC (fit/identify.h), so the two compare.
    JointDegreeTrial trial{d, p, Bic(sse / (u * u), static_cast<int>(rows.size()), p), 0};
    // The select score: each fold's law on the rows it holds out, pooled.
    double held_sse = 0;
    std::size_t held_n = 0;
    for (const Record::Fold& fold : folds) {
      if (fold.held_out.empty() || static_cast<int>(fold.fit.size()) <= p) continue;
      const Eigen::VectorXd b = Design(g, monomials, d, record, fold.fit).colPivHouseholderQr().solve(Targets(record, fold.fit));
      held_sse += (Targets(record, fold.held_out) - Design(g, monomials, d, record, fold.held_out) * b).squaredNorm();
      held_n += fold.held_out.size();
    }
    trial.select_rmse = held_n > 0 ? std::sqrt(held_sse / static_cast<double>(held_n)) / u : kNaN;
    best.degrees.push_back(trial);
    if (!(trial.bic < best.bic)) continue;
    best.bic = trial.bic;
    best.select_rmse = trial.select_rmse;
    best.n = static_cast<int>(rows.size());
    best.dof = best.n - p;
    best.sse = sse;
    best.law.total_degree = d;
    best.law.monomials = monomials;
    best.polynomial.assign(beta.data(), beta.data() + d + 1);
    best.law.scaled_coefficients.assign(beta.data() + d + 1, beta.data() + p);
    best.values.assign(beta.data(), beta.data() + p);
  }
  if (best.degrees.empty()) throw std::invalid_argument("joint law: too few model rows for total degree 1");
  best.law.regressors = g.scaled;

  // Every coefficient's uncertainty by the loop's estimator: the pure part
  // as a one-input polynomial, the monomials as linear terms.
  const int d = best.law.total_degree;
  const std::size_t q = best.law.monomials.size();
  ModelStructure pure;
  pure.degree = d;
  pure.scaling = {g.scaled[0].center, g.scaled[0].scale};
  LinearTerms terms;
  for (const auto& e : best.law.monomials) {
    std::string name = "joint";
    for (int k = 0; k < regressors; ++k) {
      if (e[k] > 0) name += std::string(" ") + Symbol(g.roles[k]) + "^" + std::to_string(e[k]);
    }
    terms.names.push_back(name);
    terms.units.push_back(record.traits.OutputSi());
  }
  terms.values = best.law.scaled_coefficients;
  terms.columns.resize(record.samples.size() * q);
  for (std::size_t i = 0; i < record.samples.size(); ++i) {
    JointMonomialRow(best.law, record.samples[i], terms.columns.data() + i * q);
  }
  UncertaintyOptions uncertainty = options.uncertainty;
  uncertainty.degree_at_maximum = d == options.max_degree;
  best.uncertainty = EstimateUncertaintyWithLinearTerms(pure, best.polynomial, record, rows, uncertainty, terms);
  for (std::size_t m = 0; m < q; ++m) {
    const ParameterEstimate& c = best.uncertainty.parameters[static_cast<std::size_t>(d) + 1 + m];
    best.law.stderr_scaled.push_back(c.stderr_si);
    best.law.ci95.push_back(c.interval);
  }
  return best;
}

void JointMonomialRow(const model::JointLaw& law, const model::effects::Sample& s, double* row) {
  Regressors g;
  for (const model::JointRegressor& r : law.regressors) g.roles.push_back(r.role);
  g.scaled = law.regressors;
  std::vector<double> full(static_cast<std::size_t>(law.total_degree + 1) + law.monomials.size());
  DesignRow(g, law.monomials, law.total_degree, s, full.data());
  std::copy(full.begin() + law.total_degree + 1, full.end(), row);
}

std::vector<double> PredictJointLaw(const JointLawFit& fit, const Record& record) {
  const int d = fit.law.total_degree;
  Regressors g;
  for (const model::JointRegressor& r : fit.law.regressors) g.roles.push_back(r.role);
  g.scaled = fit.law.regressors;
  std::vector<double> row(static_cast<std::size_t>(d + 1) + fit.law.monomials.size());
  std::vector<double> out(record.samples.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    DesignRow(g, fit.law.monomials, d, record.samples[i], row.data());
    double sum = 0;
    for (std::size_t j = 0; j < row.size(); ++j) sum += row[j] * fit.values[j];
    out[i] = sum;
  }
  return out;
}

}  // namespace qcar::fit
