#include "model/joint_law.h"

#include <algorithm>
#include <cmath>

#include "model/error.h"
#include "model/json_fields.h"

namespace qcar::model {
namespace {

using json = nlohmann::json;

const char* const kField = "joint";

}  // namespace

std::string JointRoleUnit(const std::string& role) {
  if (role == "displacement") return "m";
  if (role == "velocity") return "m/s";
  if (role == "acceleration") return "m/s^2";
  return "";
}

std::vector<std::vector<int>> JointMonomials(int regressors, int degree) {
  std::vector<std::vector<int>> out;
  std::vector<int> e(static_cast<std::size_t>(regressors), 0);
  // Enumerate exponent vectors of total degree t with the first exponent
  // descending, the rest in lexicographic-descending order (recursively).
  for (int t = 1; t <= degree; ++t) {
    auto place = [&](auto&& self, int k, int left) -> void {
      if (k == regressors - 1) {
        e[static_cast<std::size_t>(k)] = left;
        bool other = false;
        for (int j = 1; j < regressors; ++j) other = other || e[static_cast<std::size_t>(j)] > 0;
        if (other) out.push_back(e);
        return;
      }
      for (int v = left; v >= 0; --v) {
        e[static_cast<std::size_t>(k)] = v;
        self(self, k + 1, left - v);
      }
    };
    place(place, 0, t);
  }
  return out;
}

double EvaluateJointLaw(const JointLaw& law, const std::vector<double>& r) {
  if (r.size() != law.regressors.size()) {
    throw InputError("", 0, kField, "expected " + std::to_string(law.regressors.size()) + " regressors, got " +
                                        std::to_string(r.size()));
  }
  double sum = 0;
  for (std::size_t m = 0; m < law.monomials.size(); ++m) {
    double term = law.scaled_coefficients[m];
    for (std::size_t k = 0; k < r.size(); ++k) {
      const double z = (r[k] - law.regressors[k].center) / law.regressors[k].scale;
      term *= std::pow(z, law.monomials[m][k]);
    }
    sum += term;
  }
  return sum;
}

json JointLawToJson(const JointLaw& law) {
  json regressors = json::array();
  for (const JointRegressor& r : law.regressors) {
    regressors.push_back({{"role", r.role},
                          {"name", r.name},
                          {"unit", r.unit},
                          {"convention", r.convention},
                          {"center", r.center},
                          {"scale", r.scale},
                          {"domain", r.domain}});
  }
  json stderrs = json::array(), intervals = json::array();
  for (double s : law.stderr_scaled) stderrs.push_back(NumberOrNull(s));
  for (const auto& [lo, hi] : law.ci95) intervals.push_back({NumberOrNull(lo), NumberOrNull(hi)});
  return {{"regressors", std::move(regressors)},
          {"total_degree", law.total_degree},
          {"monomials", law.monomials},
          {"scaled_coefficients", law.scaled_coefficients},
          {"stderr", std::move(stderrs)},
          {"ci95", std::move(intervals)}};
}

JointLaw JointLawFromJson(const json& value, const std::string& source, const std::string& input_role) {
  const FieldReader reader(source);
  const json& object =
      reader.Object(value, kField, {"regressors", "total_degree", "monomials", "scaled_coefficients", "stderr", "ci95"});
  JointLaw law;
  const json& list = reader.Array(object["regressors"], "joint.regressors");
  if (list.size() < 2 || list.size() > static_cast<std::size_t>(kMaxJointRegressors)) {
    reader.Fail("joint.regressors", "expected 2 to " + std::to_string(kMaxJointRegressors) + " regressors, found " +
                                        std::to_string(list.size()));
  }
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string path = Element("joint.regressors", k);
    const json& item = reader.Object(list[k], path, {"role", "name", "unit", "convention", "center", "scale", "domain"});
    JointRegressor r;
    r.role = reader.String(item["role"], Member(path, "role"));
    const std::string unit = JointRoleUnit(r.role);
    if (unit.empty()) {
      reader.Fail(Member(path, "role"), "unknown role '" + r.role + "' (expected displacement, velocity or acceleration)");
    }
    for (const JointRegressor& earlier : law.regressors) {
      if (earlier.role == r.role) reader.Fail(Member(path, "role"), "role '" + r.role + "' appears twice");
    }
    if (k == 0 && r.role != input_role) {
      reader.Fail(Member(path, "role"), "the first regressor must be the model's input, a " + input_role +
                                            " here, found '" + r.role + "'");
    }
    r.name = reader.String(item["name"], Member(path, "name"));
    r.unit = reader.String(item["unit"], Member(path, "unit"));
    if (r.unit != unit) reader.Fail(Member(path, "unit"), "a " + r.role + " is in " + unit + " (SI), found '" + r.unit + "'");
    r.convention = reader.String(item["convention"], Member(path, "convention"));
    r.center = reader.Finite(item["center"], Member(path, "center"));
    r.scale = reader.Finite(item["scale"], Member(path, "scale"));
    if (!(r.scale > 0)) reader.Fail(Member(path, "scale"), "must be > 0, found " + item["scale"].dump());
    const std::vector<double> domain = reader.FiniteArray(item["domain"], Member(path, "domain"));
    reader.RequireSize(domain.size(), 2, Member(path, "domain"), "[min, max]");
    if (domain[0] > domain[1]) reader.Fail(Member(path, "domain"), "min is greater than max");
    r.domain = {domain[0], domain[1]};
    law.regressors.push_back(r);
  }
  law.total_degree = reader.NonNegativeInteger(object["total_degree"], "joint.total_degree");
  if (law.total_degree < 1 || law.total_degree > kMaxJointDegree) {
    reader.Fail("joint.total_degree", "must be 1 to " + std::to_string(kMaxJointDegree));
  }
  const json& monomials = reader.Array(object["monomials"], "joint.monomials");
  if (monomials.empty()) reader.Fail("joint.monomials", "expected at least one monomial");
  for (std::size_t m = 0; m < monomials.size(); ++m) {
    const std::string path = Element("joint.monomials", m);
    const json& row = reader.Array(monomials[m], path);
    reader.RequireSize(row.size(), law.regressors.size(), path, "one exponent per regressor");
    std::vector<int> e;
    int total = 0;
    bool other = false;
    for (std::size_t k = 0; k < row.size(); ++k) {
      e.push_back(reader.NonNegativeInteger(row[k], Element(path, k)));
      total += e.back();
      other = other || (k > 0 && e.back() > 0);
    }
    if (!other) {
      reader.Fail(path, "a joint monomial needs a positive exponent on a regressor after the first (pure powers of "
                        "the input are the polynomial's)");
    }
    if (total > law.total_degree) reader.Fail(path, "exceeds total_degree " + std::to_string(law.total_degree));
    if (std::find(law.monomials.begin(), law.monomials.end(), e) != law.monomials.end()) {
      reader.Fail(path, "appears twice");
    }
    law.monomials.push_back(e);
  }
  if (law.monomials.size() > static_cast<std::size_t>(kMaxJointTerms)) {
    reader.Fail("joint.monomials", "at most " + std::to_string(kMaxJointTerms) + " monomials");
  }
  law.scaled_coefficients = reader.FiniteArray(object["scaled_coefficients"], "joint.scaled_coefficients");
  reader.RequireSize(law.scaled_coefficients.size(), law.monomials.size(), "joint.scaled_coefficients",
                     "the number of monomials");
  law.stderr_scaled = reader.StatisticArray(object["stderr"], "joint.stderr");
  reader.RequireSize(law.stderr_scaled.size(), law.monomials.size(), "joint.stderr", "the number of monomials");
  const json& intervals = reader.Array(object["ci95"], "joint.ci95");
  reader.RequireSize(intervals.size(), law.monomials.size(), "joint.ci95", "the number of monomials");
  for (std::size_t m = 0; m < intervals.size(); ++m) {
    const std::vector<double> pair = reader.StatisticArray(intervals[m], Element("joint.ci95", m));
    reader.RequireSize(pair.size(), 2, Element("joint.ci95", m), "[lo, hi]");
    law.ci95.push_back({pair[0], pair[1]});
  }
  return law;
}

JointTerm::JointTerm(const JointLaw& law, const std::string& file, Extrapolation policy) : policy_(policy) {
  if (law.regressors.size() > static_cast<std::size_t>(kMaxJointRegressors) ||
      law.monomials.size() > static_cast<std::size_t>(kMaxJointTerms)) {
    throw InputError(file, 0, kField, "too many regressors or monomials for the simulator");
  }
  regressors_ = static_cast<int>(law.regressors.size());
  for (int k = 0; k < regressors_; ++k) {
    const JointRegressor& r = law.regressors[static_cast<std::size_t>(k)];
    if (r.role == "acceleration") {
      throw InputError(file, 0, "joint.regressors[" + std::to_string(k) + "].role",
                       "the simulator has no acceleration regressor: a force that depends on the component's "
                       "acceleration would make the quarter car's equations of motion implicit");
    }
    role_[k] = r.role == "displacement" ? 0 : 1;
    center_[k] = r.center;
    inverse_scale_[k] = 1.0 / r.scale;
    lower_[k] = r.domain[0];
    upper_[k] = r.domain[1];
  }
  terms_ = static_cast<int>(law.monomials.size());
  for (int m = 0; m < terms_; ++m) {
    coefficient_[m] = law.scaled_coefficients[static_cast<std::size_t>(m)];
    for (int k = 0; k < regressors_; ++k) {
      exponent_[m][k] = static_cast<std::uint8_t>(law.monomials[static_cast<std::size_t>(m)][static_cast<std::size_t>(k)]);
    }
  }
}

double JointTerm::Polynomial(const double* r, double* gradient) const {
  // Powers of each scaled regressor once, then one product per monomial.
  double power[kMaxJointRegressors][kMaxJointDegree + 1];
  for (int k = 0; k < regressors_; ++k) {
    const double z = (r[k] - center_[k]) * inverse_scale_[k];
    power[k][0] = 1.0;
    for (int p = 1; p <= kMaxJointDegree; ++p) power[k][p] = power[k][p - 1] * z;
  }
  double sum = 0;
  if (gradient) std::fill(gradient, gradient + regressors_, 0.0);
  for (int m = 0; m < terms_; ++m) {
    double term = coefficient_[m];
    for (int k = 0; k < regressors_; ++k) term *= power[k][exponent_[m][k]];
    sum += term;
    if (!gradient) continue;
    for (int j = 0; j < regressors_; ++j) {
      const int e = exponent_[m][j];
      if (e == 0) continue;
      double d = coefficient_[m] * e * power[j][e - 1] * inverse_scale_[j];
      for (int k = 0; k < regressors_; ++k) {
        if (k != j) d *= power[k][exponent_[m][k]];
      }
      gradient[j] += d;
    }
  }
  return sum;
}

double JointTerm::Linear(const double* r) const {
  double nearest[kMaxJointRegressors];
  bool inside = true;
  for (int k = 0; k < regressors_; ++k) {
    nearest[k] = std::clamp(r[k], lower_[k], upper_[k]);
    inside = inside && nearest[k] == r[k];
  }
  if (inside) return Polynomial(r);
  double gradient[kMaxJointRegressors];
  double value = Polynomial(nearest, gradient);
  for (int k = 0; k < regressors_; ++k) value += gradient[k] * (r[k] - nearest[k]);
  return value;
}

bool JointTerm::Contains(double displacement, double velocity) const {
  for (int k = 0; k < regressors_; ++k) {
    const double v = role_[k] == 0 ? displacement : velocity;
    if (!(v >= lower_[k] && v <= upper_[k])) return false;
  }
  return true;
}

bool JointTerm::Domain(const std::string& role, double* lower, double* upper) const {
  const int wanted = role == "displacement" ? 0 : 1;
  for (int k = 0; k < regressors_; ++k) {
    if (role_[k] != wanted) continue;
    *lower = lower_[k];
    *upper = upper_[k];
    return true;
  }
  return false;
}

}  // namespace qcar::model
