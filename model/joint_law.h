#pragma once
// A joint law: a polynomial in several regressors at once,
//   J(r) = sum_m c_m prod_k z_k^e_mk,   z_k = (r_k - center_k) / scale_k,
// for a damper whose force-velocity curve changes with stroke position
// (F = sum c_ij x^i v^j with cross terms), or a spring whose stiffness
// depends on its rate. The regressors are the component's displacement
// (m), velocity (m/s) and acceleration (m/s^2), SI, counted in the sense of
// the model's input (input.convention): the velocity is the time derivative
// of the displacement, the acceleration that of the velocity.
//
// Why a separate term and not a longer polynomial: the one-input polynomial
// (ComponentModel::coefficients) stays the law's pure part in its input, so
// everything that reads a law in one input (qcar eval, similarity scaling,
// the linear-fit reference, the domain monitor) keeps its meaning. The
// joint term holds only the monomials that involve a regressor other than
// the input (regressors[0]); the law is polynomial + joint term + effects.
//
// Why scaled regressors: the monomials are fitted and evaluated in z, where
// each regressor spans about [-1, 1] and the design is well conditioned, as
// the one-input polynomial is (model/polynomial.h). Raw-power coefficients
// of a product basis would lose digits at higher degree and are not stored.
//
// Outside the fitted box (each regressor's domain) the joint term follows
// the run's extrapolation policy as the one-input ForceLaw does: kPolynomial
// evaluates it anyway; kLinear continues from the nearest point of the box
// with its value and gradient there (in one regressor: ForceLaw's rule);
// kError is evaluated like kPolynomial (stopping is the simulator's job).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/force_law.h"

namespace qcar::model {

inline constexpr int kMaxJointRegressors = 3;
inline constexpr int kMaxJointTerms = 36;  // every monomial of total degree <= 7 in two regressors
inline constexpr int kMaxJointDegree = 7;

// The roles a regressor can take, and the SI unit of each.
inline constexpr const char* kJointRoles[] = {"displacement", "velocity", "acceleration"};
// "m", "m/s", "m/s^2"; empty for an unknown role.
std::string JointRoleUnit(const std::string& role);

struct JointRegressor {
  std::string role;        // "displacement", "velocity" or "acceleration"
  std::string name;        // the input column's name for the input; the role for the others
  std::string unit;        // the role's SI symbol
  std::string convention;  // sign convention in words (that of the model's input)
  double center = 0;       // SI: z = (r - center) / scale
  double scale = 1;        // SI, > 0
  std::array<double, 2> domain{0, 0};  // [min, max] over the fitted rows, SI
};

struct JointLaw {
  std::vector<JointRegressor> regressors;  // [0] is the model's input
  int total_degree = 0;                    // of the whole law (the polynomial's degree is at most this)
  // Exponents per regressor, one row per monomial; each row has a positive
  // exponent on some regressor after the first.
  std::vector<std::vector<int>> monomials;
  std::vector<double> scaled_coefficients;  // output SI unit (N), of the monomials in z
  std::vector<double> stderr_scaled;        // standard errors of them; NaN when unknown
  std::vector<std::array<double, 2>> ci95;  // 95 % intervals of them; NaN when unknown
};

// Every monomial of total degree 1..degree in `regressors` regressors with a
// positive exponent after the first, in graded order (by total degree, then
// by the first regressor's exponent descending): the joint term's basis.
std::vector<std::vector<int>> JointMonomials(int regressors, int degree);

// The value at raw SI regressors r (ignoring the domain), for tests and
// scripts. Throws InputError for a wrong number of regressors.
double EvaluateJointLaw(const JointLaw& law, const std::vector<double>& r);

// The file form (README, "The JSON model file", joint). Read strictly; every
// error names `source` and the field path under "joint". `input_role` is the
// role the model's input takes (regressors[0] must have it).
nlohmann::json JointLawToJson(const JointLaw& law);
JointLaw JointLawFromJson(const nlohmann::json& value, const std::string& source, const std::string& input_role);

// The joint term as the simulator runs it: fixed size, no allocation, one
// evaluation per force call. Regressors are read from a sample's
// displacement and motion (the velocity), in the file's coordinates.
class JointTerm {
 public:
  JointTerm() = default;  // empty: contributes 0
  // Throws InputError naming `file` and joint.regressors[k].role for an
  // acceleration regressor (the quarter car's accelerations follow from its
  // forces: an acceleration-dependent force would make the equations of
  // motion implicit) and for more terms or regressors than fit here.
  JointTerm(const JointLaw& law, const std::string& file, Extrapolation policy);

  bool empty() const { return terms_ == 0; }
  // J at displacement d and velocity v (SI, file coordinates) under the policy.
  double operator()(double displacement, double velocity) const {
    if (terms_ == 0) return 0.0;
    double r[kMaxJointRegressors];
    for (int k = 0; k < regressors_; ++k) r[k] = role_[k] == 0 ? displacement : velocity;
    if (policy_ == Extrapolation::kLinear) return Linear(r);
    return Polynomial(r);
  }
  // J and its gradient in the raw regressors, ignoring the domain.
  double Polynomial(const double* r, double* gradient = nullptr) const;
  // Whether (d, v) lies in every regressor's domain.
  bool Contains(double displacement, double velocity) const;
  // The domain of the regressor with `role` ("displacement" or "velocity"),
  // file coordinates; false when the term does not read it.
  bool Domain(const std::string& role, double* lower, double* upper) const;
  Extrapolation policy() const { return policy_; }

 private:
  double Linear(const double* r) const;

  int terms_ = 0, regressors_ = 0;
  int role_[kMaxJointRegressors] = {};  // 0 displacement, 1 velocity
  std::uint8_t exponent_[kMaxJointTerms][kMaxJointRegressors] = {};
  double coefficient_[kMaxJointTerms] = {};
  double center_[kMaxJointRegressors] = {}, inverse_scale_[kMaxJointRegressors] = {};
  double lower_[kMaxJointRegressors] = {}, upper_[kMaxJointRegressors] = {};
  Extrapolation policy_ = Extrapolation::kPolynomial;
};

}  // namespace qcar::model
