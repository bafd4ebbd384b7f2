#pragma once
// A damper model with a joint law (model/joint_law.h), written out field by
// field as `qcar identify --joint displacement` would, for the model and
// simulator tests: F = 1200 v + J(v, d) with
//   J = 300 z_v z_d + 800 z_d - 150 z_v^2 z_d,
//   z_v = (v - 0.1) / 0.5 (m/s), z_d = (d - 0.01) / 0.05 (m).

#include "model/component_model.h"

namespace qcar::testing_joint {

inline model::ComponentModel JointDamper() {
  model::ComponentModel m;
  m.component = model::ComponentKind::kDamper;
  m.input = {"v", "m/s", "compression positive"};
  m.output = {"F", "N", "force resisting the input positive"};
  m.degree = 1;
  m.coefficients = m.coefficients_si = m.scaled_coefficients = {0.0, 1200.0};
  m.scaling = {0.0, 1.0};
  m.domain = m.domain_si = {-2.0, 2.0};
  m.selection = "test";
  model::JointLaw j;
  j.regressors = {{"velocity", "v", "m/s", "compression positive", 0.1, 0.5, {-2.0, 2.0}},
                  {"displacement", "d", "m", "compression positive", 0.01, 0.05, {-0.2, 0.2}}};
  j.total_degree = 3;
  j.monomials = {{1, 1}, {0, 1}, {2, 1}};
  j.scaled_coefficients = {300.0, 800.0, -150.0};
  j.stderr_scaled = {1.0, 2.0, 3.0};
  j.ci95 = {{298.0, 302.0}, {796.0, 804.0}, {-156.0, -144.0}};
  m.joint = j;
  return m;
}

}  // namespace qcar::testing_joint
