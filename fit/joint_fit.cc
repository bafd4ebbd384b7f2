#include "fit/joint_fit.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Dense>
#include <ceres/jet.h>
#include <nlopt.hpp>

#include "fit/covariance.h"
#include "fit/fold_refit.h"
#include "fit/streamed_qr.h"

namespace qcar::fit {
namespace {


// sign(e) sqrt(rho(e^2)) for the chosen loss (see joint_fit.h).
template <typename T>
T TransformResidual(const T& e, RobustLoss loss, double scale) {
  using std::abs;
  using std::log1p;
  using std::sqrt;
  switch (loss) {
    case RobustLoss::kSquared:
      return e;
    case RobustLoss::kHuber: {
      if (abs(e) <= T(scale)) return e;
      const T magnitude = sqrt(2.0 * scale * abs(e) - scale * scale);
      return e > T(0) ? magnitude : -magnitude;
    }
    case RobustLoss::kCauchy: {
      if (abs(e) < T(1e-8 * scale)) return e;
      const T u = e / scale;
      const T magnitude = scale * sqrt(log1p(u * u));
      return e > T(0) ? magnitude : -magnitude;
    }
  }
  return e;
}

double SumOfSquaresOn(const std::vector<double>& predicted, const Record& record,
                      const std::vector<int>& rows) {
  double sse = 0;
  for (int row : rows) {
    const double e = record.y[row] - predicted[row];
    sse += e * e;
  }
  return sse;
}

// The joint fit's cost: the residuals on `rows` and their Jacobian from one
// forward sweep through the record (PredictEach on Jets of width B,
// fit/effect_model.h): the effects' states carry their derivatives from
// sample to sample, so the states are integrated once per evaluation, not
// once per block of derivatives, and no n-long array of Jets is kept (each
// row goes to its consumer as its sample is reached). B is the smallest of
// 4, 8, 12, 16, 20, 24, 32 that holds every parameter; a law with more than 32
// takes ceil(k / 32) sweeps of 32 columns each.
class SweepCost {
 public:
  SweepCost(const ModelStructure& structure, const Record& record, const std::vector<int>& rows, RobustLoss loss,
            double scale)
      : structure_(structure), record_(record), rows_list_(rows), loss_(loss), scale_(scale),
        rows_(static_cast<int>(rows.size())),
        position_(static_cast<std::size_t>(record.size()), -1) {
    for (std::size_t i = 0; i < rows.size(); ++i) position_[static_cast<std::size_t>(rows[i])] = static_cast<int>(i);
  }

  bool squared() const { return loss_ == RobustLoss::kSquared; }

  // 0.5 * the sum of the squared (transformed) residuals at p, from one
  // sweep on doubles; not finite where the law cannot be evaluated. With
  // `forces`, the force at every sample goes there too (SumOfSquaresAt).
  double Cost(const double* p, std::vector<double>* forces = nullptr) const {
    double sum = 0;
    if (forces) forces->resize(record_.samples.size());
    PredictEach(structure_, p, record_.samples, record_.Schedule(), [&](std::size_t sample, double force) {
      if (forces) (*forces)[sample] = force;
      if (position_[sample] >= 0) {
        const double r = TransformResidual(record_.y[sample] - force, loss_, scale_);
        sum += r * r;
      }
    });
    return 0.5 * sum;
  }

  // SumOfSquares on the rows from the forces Cost gave (the same sum: no sweep).
  double SumOfSquaresAt(const std::vector<double>& forces) const { return SumOfSquaresOn(forces, record_, rows_list_); }

  // The R factor of [J | e] (k + 1 columns) at p, streamed from the sweep
  // (fit/streamed_qr.h), and the cost; false where the law cannot be
  // evaluated. A law of more than 32 parameters takes a sweep per 32
  // columns, so its rows are kept (n x k) until the last one.
  bool Linearize(const double* p, Eigen::MatrixXd* r, double* cost) const {
    const int k = structure_.ParameterCount();
    internal::StreamedQr qr(k + 1);
    double sum = 0;
    if (k <= 32) {
      ForEachColumnBlock(p, [&](int, int, int, double residual, const double* gradient) {
        double* row = qr.NextRow();
        std::copy(gradient, gradient + k, row);
        row[k] = residual;
        sum += residual * residual;
      });
    } else {
      const std::size_t n = static_cast<std::size_t>(rows_), width = static_cast<std::size_t>(k) + 1;
      std::vector<double> rows(n * width);
      ForEachColumnBlock(p, [&](int i, int first, int columns, double residual, const double* gradient) {
        double* row = rows.data() + static_cast<std::size_t>(i) * width;
        std::copy(gradient, gradient + columns, row + first);
        row[k] = residual;
      });
      for (std::size_t i = 0; i < n; ++i) {
        const double* row = rows.data() + i * width;
        std::copy(row, row + width, qr.NextRow());
        sum += row[k] * row[k];
      }
    }
    *r = qr.R();
    *cost = 0.5 * sum;
    return std::isfinite(*cost) && r->allFinite();
  }

  // visit(i, first, width, residual, gradient): row i of `rows`, its
  // (transformed) residual and columns first..first+width-1 of its gradient,
  // in sample order; all columns in one sweep when the law has at most 32
  // parameters (first = 0, width = k), else in blocks of 32, one sweep each.
  template <typename Visit>
  void ForEachColumnBlock(const double* p, Visit&& visit) const {
    const int k = structure_.ParameterCount();
    const auto sweep = [&](auto width) {
      constexpr int B = decltype(width)::value;
      for (int first = 0; first < k; first += B) Sweep<B>(p, first, visit);
    };
    if (k <= 4) sweep(std::integral_constant<int, 4>{});
    else if (k <= 8) sweep(std::integral_constant<int, 8>{});
    else if (k <= 12) sweep(std::integral_constant<int, 12>{});
    else if (k <= 16) sweep(std::integral_constant<int, 16>{});
    else if (k <= 20) sweep(std::integral_constant<int, 20>{});
    else if (k <= 24) sweep(std::integral_constant<int, 24>{});
    else sweep(std::integral_constant<int, 32>{});
  }

 private:
  // Columns first..first+B-1 of the gradients (and the residuals).
  template <int B, typename Visit>
  void Sweep(const double* p, int first, Visit& visit) const {
    using Jet = ceres::Jet<double, B>;
    const int k = structure_.ParameterCount();
    const int width = std::min(B, k - first);
    std::vector<Jet> q(static_cast<std::size_t>(k));
    for (int j = 0; j < k; ++j) {
      q[static_cast<std::size_t>(j)] = Jet(p[j]);
      if (j >= first && j < first + B) q[static_cast<std::size_t>(j)].v[j - first] = 1;
    }
    PredictEach(structure_, q.data(), record_.samples, record_.Schedule(), [&](std::size_t sample, const Jet& force) {
      const int i = position_[sample];
      if (i < 0) return;
      const Jet r = TransformResidual(Jet(record_.y[sample]) - force, loss_, scale_);
      visit(i, first, width, r.a, r.v.data());
    });
  }

  const ModelStructure& structure_;
  const Record& record_;
  const std::vector<int>& rows_list_;
  RobustLoss loss_;
  double scale_;
  int rows_;
  std::vector<int> position_;  // index into rows of each sample, or -1
};


struct Bounds {
  std::vector<double> lower, upper;
};

Bounds BoundsOf(const ModelStructure& structure) {
  const int count = structure.ParameterCount();
  Bounds b{std::vector<double>(count, -std::numeric_limits<double>::infinity()),
           std::vector<double>(count, std::numeric_limits<double>::infinity())};
  for (std::size_t e = 0; e < structure.effects.size(); ++e) {
    const int offset = structure.EffectOffset(static_cast<int>(e));
    const auto& specs = structure.effects[e].parameters;
    for (std::size_t j = 0; j < specs.size(); ++j) {
      b.lower[offset + j] = specs[j].lower;
      b.upper[offset + j] = specs[j].upper;
    }
  }
  if (structure.schedule_lag) {
    b.lower[structure.ScheduleLagOffset()] = structure.schedule_lag_lower;
    b.upper[structure.ScheduleLagOffset()] = structure.schedule_lag_upper;
  }
  return b;
}

// ------------------------------------------------------------- minimizer

// The largest change a projected gradient step x - J^T e would make on the box.
double ProjectedGradient(const Eigen::VectorXd& xv, const Eigen::VectorXd& gradient, const Bounds& bounds) {
  double projected = 0;
  for (Eigen::Index j = 0; j < xv.size(); ++j) {
    const double moved = std::clamp(xv(j) - gradient(j), bounds.lower[j], bounds.upper[j]);
    projected = std::max(projected, std::abs(xv(j) - moved));
  }
  return projected;
}

// The step d of MinimizeLevenbergMarquardt below at x (not yet projected on
// the box), from the R factor `r` of J, Q^T e and the gradient J^T e.
Eigen::VectorXd LevenbergMarquardtStep(const Eigen::MatrixXd& r, const Eigen::VectorXd& qte,
                                       const Eigen::VectorXd& gradient, const Eigen::VectorXd& xv,
                                       const Bounds& bounds, double radius) {
  const auto k = static_cast<int>(xv.size());
  // The step over the free parameters, in scaled coordinates.
  std::vector<int> free;
  Eigen::VectorXd column_scale(k);
  for (int j = 0; j < k; ++j) {
    column_scale(j) = 1 / (1 + r.col(j).norm());
    const bool held = (xv(j) <= bounds.lower[j] && gradient(j) > 0) || (xv(j) >= bounds.upper[j] && gradient(j) < 0);
    if (!held) free.push_back(j);
  }
  const auto m = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(r.rows() + m, m);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(r.rows() + m);
  b.head(r.rows()) = -qte;
  const double mu = 1 / radius;
  for (Eigen::Index c = 0; c < m; ++c) {
    const int j = free[static_cast<std::size_t>(c)];
    a.col(c).head(r.rows()) = r.col(j) * column_scale(j);
    const double diagonal = std::clamp(a.col(c).head(r.rows()).squaredNorm(), 1e-6, 1e32);
    a(r.rows() + c, c) = std::sqrt(mu * diagonal);
  }
  const Eigen::VectorXd y = a.householderQr().solve(b);
  Eigen::VectorXd step = Eigen::VectorXd::Zero(k);
  for (Eigen::Index c = 0; c < m; ++c) {
    const int j = free[static_cast<std::size_t>(c)];
    step(j) = y(c) * column_scale(j);
  }
  return step;
}

// Levenberg-Marquardt with box bounds on the reduced system (see joint_fit.h).
// At x the sweep gives R and Q^T e of [J | e] = Q [[R, Q^T e], [0, .]]; the
// step minimizes |R d + Q^T e|^2 + mu |D d|^2 over the free parameters in
// Jacobi-scaled coordinates (column j scaled by 1 / (1 + |J_j|), D^2 the
// scaled J^T J's diagonal clamped to [1e-6, 1e32], mu = 1 / radius), and
// the candidate is x + d projected on the box. A parameter at a bound that
// the gradient pushes outward is held for the step. The radius starts at
// initial_trust_radius (1e4) and follows the gain ratio rho = actual / predicted decrease: a step
// with rho > 1e-3 is taken and the radius divided by max(1/3, 1 - (2 rho -
// 1)^3); a refused one divides it by 2, 4, 8, ... (Ceres' defaults, so the
// iterates are those of Ceres' LEVENBERG_MARQUARDT to rounding and
// tolerance). Stops when the projected gradient's largest entry is below
// 1e-10, the step below parameter_tolerance (|x| + parameter_tolerance),
// the cost change below function_tolerance * cost, after max_iterations
// steps, or after 5 consecutive steps where the law cannot be evaluated.
// Each candidate after a taken step is evaluated with its derivatives (most
// are taken), after a refused one without (the next is likely refused too),
// and so is one whose predicted decrease is below the function tolerance
// (the fit likely stops there).
JointFitSummary MinimizeLevenbergMarquardt(const SweepCost& cost, const Bounds& bounds,
                                           const std::vector<double>& initial, const JointFitOptions& options) {
  const int k = static_cast<int>(initial.size());
  JointFitSummary summary;
  std::vector<double> x = initial;
  for (int j = 0; j < k; ++j) x[j] = std::clamp(x[j], bounds.lower[j], bounds.upper[j]);
  const auto clamp_to_box = [&](const Eigen::VectorXd& point) {
    Eigen::VectorXd out(k);
    for (int j = 0; j < k; ++j) out(j) = std::clamp(point(j), bounds.lower[j], bounds.upper[j]);
    return out;
  };
  Eigen::MatrixXd r_aug;
  double x_cost = 0;
  if (!cost.Linearize(x.data(), &r_aug, &x_cost)) {
    summary.parameters = initial;
    summary.cost = x_cost;
    summary.usable = false;
    summary.report = "Levenberg-Marquardt: the law cannot be evaluated at the start";
    return summary;
  }
  const double initial_cost = x_cost;
  Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x.data(), k);
  Eigen::MatrixXd r = r_aug.topLeftCorner(std::min<Eigen::Index>(r_aug.rows(), k), k);
  Eigen::VectorXd qte = r_aug.col(k).head(r.rows());
  double radius = options.initial_trust_radius, decrease = 2;
  // The forces Cost gave at x (x_forces_valid) and at the candidate: the
  // fit's sum of squares at the end without another sweep (summary.sse).
  std::vector<double> x_forces, candidate_forces;
  bool x_forces_valid = false;
  int iterations = 0, invalid = 0;
  bool derivatives_next = true;  // evaluate the next candidate with its derivatives
  const char* why = "maximum iterations";
  const double gradient_tolerance = 1e-10;
  while (iterations < options.max_iterations) {
    const Eigen::VectorXd gradient = r.transpose() * qte;  // J^T e
    if (ProjectedGradient(xv, gradient, bounds) <= gradient_tolerance) {
      why = "converged (gradient tolerance)";
      break;
    }
    const Eigen::VectorXd step = LevenbergMarquardtStep(r, qte, gradient, xv, bounds, radius);
    ++iterations;
    const Eigen::VectorXd candidate = clamp_to_box(xv + step);
    const Eigen::VectorXd taken = candidate - xv;
    if (!taken.allFinite()) {
      if (++invalid > 5) {
        why = "no finite step";
        break;
      }
      radius /= decrease;
      decrease *= 2;
      continue;
    }
    if (taken.norm() <= options.parameter_tolerance * (xv.norm() + options.parameter_tolerance)) {
      why = "converged (parameter tolerance)";
      break;
    }
    const double predicted = 0.5 * (qte.squaredNorm() - (qte + r * taken).squaredNorm());
    Eigen::MatrixXd candidate_r_aug;
    double candidate_cost = 0;
    bool finite = false;
    // A step the linear model predicts to change the cost by less than the
    // function tolerance most likely ends the fit, and then its derivatives
    // would go unused: it is evaluated without them (and linearized after
    // only if the fit goes on).
    if (predicted <= options.function_tolerance * x_cost) derivatives_next = false;
    if (derivatives_next) {
      finite = cost.Linearize(candidate.data(), &candidate_r_aug, &candidate_cost);
    } else {
      candidate_cost = cost.Cost(candidate.data(), cost.squared() ? &candidate_forces : nullptr);
      finite = std::isfinite(candidate_cost);
    }
    if (!finite) {
      if (++invalid > 5) {
        why = "the law cannot be evaluated near the point";
        break;
      }
      radius /= decrease;
      decrease *= 2;
      derivatives_next = false;
      continue;
    }
    invalid = 0;
    const double actual = x_cost - candidate_cost;
    const bool tolerance_reached = std::abs(actual) <= options.function_tolerance * x_cost;
    const double ratio = predicted > 0 ? actual / predicted : -1;
    if ((ratio > 1e-3 || tolerance_reached) && actual > 0) {
      xv = candidate;
      x_cost = candidate_cost;
      x_forces_valid = !derivatives_next && cost.squared();
      if (x_forces_valid) std::swap(x_forces, candidate_forces);
      if (tolerance_reached) {
        why = "converged (function tolerance)";
        break;
      }
      if (!derivatives_next && !cost.Linearize(xv.data(), &candidate_r_aug, &candidate_cost)) {
        why = "derivatives not finite";
        break;
      }
      r = candidate_r_aug.topLeftCorner(std::min<Eigen::Index>(candidate_r_aug.rows(), k), k);
      qte = candidate_r_aug.col(k).head(r.rows());
      radius = std::min(1e16, radius / std::max(1.0 / 3.0, 1 - std::pow(2 * ratio - 1, 3)));
      decrease = 2;
      derivatives_next = true;
    } else {
      if (tolerance_reached) {
        why = "converged (function tolerance)";
        break;
      }
      radius /= decrease;
      decrease *= 2;
      derivatives_next = false;
      if (radius < 1e-32) {
        why = "converged (trust region below 1e-32)";
        break;
      }
    }
  }
  summary.parameters.assign(xv.data(), xv.data() + k);
  summary.cost = x_cost;
  if (x_forces_valid) summary.sse = cost.SumOfSquaresAt(x_forces);
  summary.iterations = iterations;
  summary.trust_radius = radius;
  summary.usable = true;
  char text[200];
  std::snprintf(text, sizeof text, "Levenberg-Marquardt: %d iterations, cost %.6e -> %.6e, %s", iterations,
                initial_cost, x_cost, why);
  summary.report = text;
  return summary;
}

// ------------------------------------------------------------ initializer

bool LogCoordinate(const model::effects::ParameterSpec& spec) {
  return spec.lower > 0 && spec.upper > 100 * spec.lower;
}

double ToSearch(const model::effects::ParameterSpec& spec, double value) {
  return LogCoordinate(spec) ? std::log(value) : value;
}
double FromSearch(const model::effects::ParameterSpec& spec, double value) {
  return LogCoordinate(spec) ? std::exp(value) : value;
}

// Runs DIRECT-L then BOBYQA on objective(point) over the box of `specs`
// (search coordinates); returns the best point found (in parameter values).
template <typename Objective>
std::vector<double> Search(const std::vector<model::effects::ParameterSpec>& specs,
                           const Objective& objective, int evaluations_per_dimension,
                           double* best_value) {
  const unsigned dim = static_cast<unsigned>(specs.size());
  std::vector<double> lower(dim), upper(dim), start(dim);
  for (unsigned i = 0; i < dim; ++i) {
    lower[i] = ToSearch(specs[i], specs[i].lower);
    upper[i] = ToSearch(specs[i], specs[i].upper);
    start[i] = std::clamp(ToSearch(specs[i], specs[i].initial), lower[i], upper[i]);
  }
  struct State {
    const Objective* objective;
    const std::vector<model::effects::ParameterSpec>* specs;
    double best = std::numeric_limits<double>::infinity();
    std::vector<double> best_point;
  } state{&objective, &specs, std::numeric_limits<double>::infinity(), start};
  const auto function = [](unsigned n, const double* x, double*, void* data) -> double {
    auto* s = static_cast<State*>(data);
    std::vector<double> values(n);
    for (unsigned i = 0; i < n; ++i) values[i] = FromSearch((*s->specs)[i], x[i]);
    const double f = (*s->objective)(values);
    if (std::isfinite(f) && f < s->best) {
      s->best = f;
      s->best_point.assign(x, x + n);
    }
    return std::isfinite(f) ? f : std::numeric_limits<double>::max();
  };
  for (nlopt::algorithm algorithm : {nlopt::GN_DIRECT_L, nlopt::LN_BOBYQA}) {
    nlopt::opt opt(algorithm, dim);
    opt.set_lower_bounds(lower);
    opt.set_upper_bounds(upper);
    opt.set_min_objective(function, &state);
    opt.set_maxeval(evaluations_per_dimension * static_cast<int>(dim));
    opt.set_xtol_rel(1e-6);
    std::vector<double> x = algorithm == nlopt::GN_DIRECT_L ? start : state.best_point;
    double value = 0;
    try {
      opt.optimize(x, value);
    } catch (const std::exception&) {
      // Roundoff or a stopped search: the best point seen is kept.
    }
  }
  std::vector<double> best(dim);
  for (unsigned i = 0; i < dim; ++i) best[i] = FromSearch(specs[i], state.best_point[i]);
  *best_value = state.best;
  return best;
}

bool AllAdditive(const ModelStructure& structure) {
  for (const auto& e : structure.effects) {
    if (e.stage() != model::effects::Stage::kAdditive) return false;
  }
  return true;
}

// Variable projection for an additive effect added to an additive law.
EffectStart InitializeAdditive(const EffectInstance& instance, const ModelStructure& structure,
                               const std::vector<double>& parameters, const Record& record,
                               const std::vector<int>& rows, const JointFitOptions& options) {
  const int d = structure.degree;
  const auto n = static_cast<Eigen::Index>(rows.size());
  // target = y - (the law without its polynomial).
  std::vector<double> no_polynomial = parameters;
  std::fill(no_polynomial.begin(), no_polynomial.begin() + d + 1, 0.0);
  const std::vector<double> others = PredictAll(structure, no_polynomial, record.samples, record.Schedule());
  Eigen::MatrixXd basis(n, d + 1);
  Eigen::VectorXd target(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const int row = rows[i];
    const double z = structure.scaling.ToScaled(record.samples[row].x);
    double power = 1;
    for (int k = 0; k <= d; ++k, power *= z) basis(i, k) = power;
    target(i) = record.y[row] - others[row];
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, d + 1);
  const Eigen::VectorXd target_perp = target - q * (q.transpose() * target);
  const double target_norm2 = target_perp.squaredNorm();

  // The effect alone, gain 1.
  ModelStructure alone;
  alone.degree = 0;
  alone.effects = {instance};
  const auto& specs = instance.parameters;
  const double gain_lower = specs[0].lower, gain_upper = specs[0].upper;

  struct Fit {
    double sse, gain;
    Eigen::VectorXd shape;
  };
  const auto fit_shape = [&](const std::vector<double>& shape_parameters) {
    std::vector<double> p = {0.0, 1.0};
    p.insert(p.end(), shape_parameters.begin(), shape_parameters.end());
    const std::vector<double> shape_all = PredictAll(alone, p, record.samples);
    Eigen::VectorXd g(n);
    for (Eigen::Index i = 0; i < n; ++i) g(i) = shape_all[rows[i]];
    const Eigen::VectorXd g_perp = g - q * (q.transpose() * g);
    const double gg = g_perp.squaredNorm(), gr = g_perp.dot(target_perp);
    double gain = gg > 0 ? gr / gg : 0.0;
    gain = std::clamp(gain, gain_lower, gain_upper);
    return Fit{target_norm2 - 2 * gain * gr + gain * gain * gg, gain, g};
  };

  std::vector<model::effects::ParameterSpec> shape_specs(specs.begin() + 1, specs.end());
  std::vector<double> shape;
  if (!shape_specs.empty()) {
    double best = 0;
    shape = Search(shape_specs, [&](const std::vector<double>& s) { return fit_shape(s).sse; },
                   options.initializer_evaluations, &best);
  }
  const Fit best = fit_shape(shape);
  // Polynomial re-solved with the gain fixed.
  const Eigen::VectorXd coefficients = qr.solve(target - best.gain * best.shape);

  EffectStart start;
  start.instance = instance;
  start.parameters = parameters;
  for (int k = 0; k <= d; ++k) start.parameters[k] = coefficients(k);
  start.parameters.push_back(best.gain);
  start.parameters.insert(start.parameters.end(), shape.begin(), shape.end());
  ModelStructure with = structure;
  with.effects.push_back(instance);
  start.sse = SumOfSquares(with, start.parameters, record, rows);
  return start;
}

// Search over all of the effect's parameters, the rest held. The law's
// polynomial and additive terms do not change in the search, so they are
// computed once (`base`) and each evaluation sweeps only the new effect and
// the law's later stages (PredictEach with a base, fit/effect_model.h): the
// same numbers as the whole law's, without re-integrating a hysteresis state
// hundreds of times.
EffectStart InitializeHeld(const EffectInstance& instance, const ModelStructure& structure,
                           const std::vector<double>& parameters, const Record& record,
                           const std::vector<int>& rows, const JointFitOptions& options) {
  ModelStructure additive, rest;
  additive.degree = structure.degree;
  additive.scaling = rest.scaling = structure.scaling;
  additive.scheduled = structure.scheduled;
  additive.schedule_low = structure.schedule_low;
  additive.schedule_high = structure.schedule_high;
  // A lagged scheduling input: both parts see it, tau_s held.
  additive.schedule_lag = rest.schedule_lag = structure.schedule_lag;
  additive.schedule_lag_lower = rest.schedule_lag_lower = structure.schedule_lag_lower;
  additive.schedule_lag_upper = rest.schedule_lag_upper = structure.schedule_lag_upper;
  std::vector<double> additive_parameters(parameters.begin(), parameters.begin() + structure.EffectOffset(0));
  std::vector<double> rest_parameters = {0.0};  // rest.degree = 0: a coefficient the base replaces
  if (structure.schedule_lag) rest_parameters.push_back(parameters[structure.ScheduleLagOffset()]);
  for (std::size_t e = 0; e < structure.effects.size(); ++e) {
    const auto first = parameters.begin() + structure.EffectOffset(static_cast<int>(e));
    const auto last = first + static_cast<long>(structure.effects[e].parameters.size());
    // The base is what reaches the filters: the polynomial through its
    // prefilters, plus the additive terms.
    const model::effects::Stage stage = structure.effects[e].stage();
    const bool in_base = stage == model::effects::Stage::kPreFilter || stage == model::effects::Stage::kAdditive;
    (in_base ? additive : rest).effects.push_back(structure.effects[e]);
    std::vector<double>& to = in_base ? additive_parameters : rest_parameters;
    to.insert(to.end(), first, last);
  }
  rest.effects.push_back(instance);
  const std::vector<double> base = PredictAll(additive, additive_parameters, record.samples, record.Schedule());
  std::vector<double> predicted(record.samples.size());
  const auto objective = [&](const std::vector<double>& effect_parameters) {
    std::vector<double> p = rest_parameters;
    p.insert(p.end(), effect_parameters.begin(), effect_parameters.end());
    PredictEach(rest, p.data(), record.samples, record.Schedule(),
                [&](std::size_t k, double force) { predicted[k] = force; }, base.data());
    return SumOfSquaresOn(predicted, record, rows);
  };
  double best = 0;
  const std::vector<double> found =
      Search(instance.parameters, objective, options.initializer_evaluations, &best);
  EffectStart start;
  start.instance = instance;
  start.parameters = parameters;
  start.parameters.insert(start.parameters.end(), found.begin(), found.end());
  start.sse = objective(found);
  return start;
}

}  // namespace

const char* ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kSquared: return "squared";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "squared";
}

RobustLoss ParseRobustLoss(const std::string& text) {
  if (text == "squared") return RobustLoss::kSquared;
  if (text == "huber") return RobustLoss::kHuber;
  if (text == "cauchy") return RobustLoss::kCauchy;
  throw std::invalid_argument("unknown loss '" + text + "' (expected squared, huber or cauchy)");
}

bool JointFitOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (loss != RobustLoss::kSquared && !(loss_scale > 0)) return fail("a robust loss needs a scale > 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(initial_trust_radius > 0)) return fail("initial_trust_radius must be > 0");
  if (initializer_evaluations < 10) return fail("initializer_evaluations must be >= 10");
  return true;
}

double SumOfSquares(const ModelStructure& structure, const std::vector<double>& parameters,
                    const Record& record, const std::vector<int>& rows) {
  return SumOfSquaresOn(PredictAll(structure, parameters, record.samples, record.Schedule()), record, rows);
}

JointFitSummary FitJointly(const ModelStructure& structure, const Record& record,
                           const std::vector<int>& rows, const std::vector<double>& initial,
                           const JointFitOptions& options) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  if (static_cast<int>(initial.size()) != structure.ParameterCount()) {
    throw std::invalid_argument("FitJointly: wrong number of parameters");
  }
  const Bounds bounds = BoundsOf(structure);
  const SweepCost cost(structure, record, rows, options.loss, options.loss_scale);
  return MinimizeLevenbergMarquardt(cost, bounds, initial, options);
}

bool ResidualJacobian(const ModelStructure& structure, const std::vector<double>& parameters,
                      const Record& record, const std::vector<int>& rows, std::vector<double>* residuals,
                      std::vector<double>* jacobian) {
  const int k = structure.ParameterCount();
  const int n = static_cast<int>(rows.size());
  if (static_cast<int>(parameters.size()) != k) throw std::invalid_argument("ResidualJacobian: wrong parameter count");
  const SweepCost cost(structure, record, rows, RobustLoss::kSquared, 0);
  residuals->assign(static_cast<std::size_t>(n), 0.0);
  jacobian->assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(k), 0.0);
  bool finite = true;
  cost.ForEachColumnBlock(parameters.data(), [&](int i, int first, int width, double residual, const double* gradient) {
    (*residuals)[static_cast<std::size_t>(i)] = residual;
    std::copy(gradient, gradient + width, jacobian->data() + static_cast<std::size_t>(i) * k + first);
    finite = finite && std::isfinite(residual);
  });
  return finite;
}

void ForEachResidualRow(const ModelStructure& structure, const std::vector<double>& parameters,
                        const Record& record, const std::vector<int>& rows,
                        const std::function<void(int, double, const double*)>& visit) {
  const int k = structure.ParameterCount();
  if (static_cast<int>(parameters.size()) != k) throw std::invalid_argument("ForEachResidualRow: wrong parameter count");
  if (k > 32) {
    std::vector<double> residuals, jacobian;
    ResidualJacobian(structure, parameters, record, rows, &residuals, &jacobian);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      visit(static_cast<int>(i), residuals[i], jacobian.data() + i * static_cast<std::size_t>(k));
    }
    return;
  }
  const SweepCost cost(structure, record, rows, RobustLoss::kSquared, 0);
  cost.ForEachColumnBlock(parameters.data(), [&](int i, int, int, double residual, const double* gradient) {
    visit(i, residual, gradient);
  });
}

EffectStart InitializeEffect(int kind, const ModelStructure& structure,
                             const std::vector<double>& parameters, const Record& record,
                             const std::vector<int>& rows, const JointFitOptions& options) {
  EffectInstance instance = MakeEffectInstance(kind, record.traits);
  std::vector<EffectInstance> variants = {instance};
  // A bump stop may sit at either end: try both.
  if (instance.type() == model::effects::BumpStop::kType) {
    EffectInstance lower = instance;
    lower.settings[0].value = -1;
    lower.parameters = model::effects::BumpStop::ParametersForSide(record.traits, -1);
    variants.push_back(lower);
  }
  EffectStart best;
  best.sse = std::numeric_limits<double>::infinity();
  for (const EffectInstance& variant : variants) {
    // (Variable projection solves one polynomial block: not a scheduled one.)
    const bool projectable =
        variant.stage() == model::effects::Stage::kAdditive && AllAdditive(structure) && !structure.scheduled;
    EffectStart start = projectable
                            ? InitializeAdditive(variant, structure, parameters, record, rows, options)
                            : InitializeHeld(variant, structure, parameters, record, rows, options);
    if (start.sse < best.sse) best = std::move(start);
  }
  return best;
}

}  // namespace qcar::fit

namespace qcar::fit {

std::vector<FoldLaw> FitFolds(const ModelStructure& structure, const Record& record,
                              const std::vector<Record::Fold>& folds, const std::vector<double>& optimum,
                              const JointFitOptions& options, FoldRefit mode) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  const int k = structure.ParameterCount();
  if (static_cast<int>(optimum.size()) != k) throw std::invalid_argument("FitFolds: wrong number of parameters");
  const Bounds bounds = BoundsOf(structure);
  const int count = static_cast<int>(folds.size());
  std::vector<FoldLaw> laws(folds.size());
  const auto used = [&](int f) { return !folds[f].held_out.empty() && !folds[f].fit.empty(); };
  const auto refit = [&](int f) {
    const SweepCost cost(structure, record, folds[f].fit, options.loss, options.loss_scale);
    laws[f].parameters = MinimizeLevenbergMarquardt(cost, bounds, optimum, options).parameters;
    laws[f].predicted = PredictAll(structure, laws[f].parameters, record.samples, record.Schedule());
    laws[f].stepped = false;
  };
  // Blocks: the rows fold f holds out are block f; the model rows no fold
  // holds out (a split's fit rows) are block `count`.
  std::vector<int> block(static_cast<std::size_t>(record.size()), -1);
  for (int f = 0; f < count; ++f) {
    for (int r : folds[f].held_out) block[r] = f;
  }
  for (int f = 0; f < count; ++f) {
    for (int r : folds[f].fit) {
      if (block[r] < 0) block[r] = count;
    }
  }
  std::vector<int> rows;
  for (int r = 0; r < record.size(); ++r) {
    if (block[r] >= 0) rows.push_back(r);
  }
  bool linearized = mode == FoldRefit::kTwoSteps && k <= 32;
  std::vector<internal::StreamedQr> factors;
  std::vector<double> block_cost(static_cast<std::size_t>(count) + 1, 0.0);
  if (linearized) {
    for (int b = 0; b <= count; ++b) factors.emplace_back(k + 1);
    std::vector<double> x = optimum;
    for (int j = 0; j < k; ++j) x[j] = std::clamp(x[j], bounds.lower[j], bounds.upper[j]);
    const SweepCost cost(structure, record, rows, options.loss, options.loss_scale);
    cost.ForEachColumnBlock(x.data(), [&](int i, int, int, double residual, const double* gradient) {
      const int b = block[rows[i]];
      double* row = factors[b].NextRow();
      std::copy(gradient, gradient + k, row);
      row[k] = residual;
      block_cost[b] += 0.5 * residual * residual;
    });
    for (double c : block_cost) linearized = linearized && std::isfinite(c);
  }
  // One Levenberg-Marquardt step at x from the R factor of [J | e] there
  // (r, Q^T e; the cost at x is x_cost), projected on the box: the point and
  // the decrease the linear model predicts; with `scored`, also the force at
  // every sample and the fold's cost there (one sweep on doubles).
  struct StepResult {
    Eigen::VectorXd x;
    double predicted = 0, cost = 0;
    std::vector<double> predicted_force;
  };
  const auto TakeStep = [&](const Eigen::MatrixXd& r, const Eigen::VectorXd& qte, const Eigen::VectorXd& x,
                            double x_cost, const std::vector<int>& fit_rows, bool scored) {
    StepResult out{x, 0, x_cost, {}};
    const Eigen::VectorXd gradient = r.transpose() * qte;
    if (ProjectedGradient(x, gradient, bounds) > 1e-10) {
      const Eigen::VectorXd step = LevenbergMarquardtStep(r, qte, gradient, x, bounds, kFoldStepTrustRadius);
      for (int j = 0; j < k; ++j) out.x(j) = std::clamp(x(j) + step(j), bounds.lower[j], bounds.upper[j]);
      const Eigen::VectorXd taken = out.x - x;
      out.predicted = 0.5 * (qte.squaredNorm() - (qte + r * taken).squaredNorm());
    }
    if (!scored) return out;
    out.predicted_force = PredictAll(structure, std::vector<double>(out.x.data(), out.x.data() + k), record.samples,
                                     record.Schedule());
    out.cost = 0;
    for (int row : fit_rows) {
      const double e = TransformResidual(record.y[row] - out.predicted_force[row], options.loss, options.loss_scale);
      out.cost += 0.5 * e * e;
    }
    return out;
  };
  for (int f = 0; f < count; ++f) {
    if (!used(f)) continue;
    if (!linearized) {
      refit(f);
      continue;
    }
    // The R factor of [J | e] on the fold's rows, from the other blocks'.
    Eigen::Index stacked = 0;
    for (int b = 0; b <= count; ++b) {
      if (b != f) stacked += factors[b].R().rows();
    }
    Eigen::MatrixXd stack(stacked, k + 1);
    double x_cost = 0;
    for (int b = 0, at = 0; b <= count; ++b) {
      if (b == f) continue;
      const Eigen::MatrixXd& r = factors[b].R();
      stack.middleRows(at, r.rows()) = r;
      at += static_cast<int>(r.rows());
      x_cost += block_cost[b];
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack);
    const Eigen::Index top = std::min<Eigen::Index>(stacked, k);
    const Eigen::MatrixXd r = qr.matrixQR().topLeftCorner(top, k).triangularView<Eigen::Upper>();
    const Eigen::VectorXd qte = qr.matrixQR().col(k).head(top);
    Eigen::VectorXd xv(k);
    for (int j = 0; j < k; ++j) xv(j) = std::clamp(optimum[j], bounds.lower[j], bounds.upper[j]);
    // Step 1, on the shared linearization at x*; it must lower the fold's
    // cost, which the fold's own linearization at its end (step 2's) gives.
    const StepResult first = TakeStep(r, qte, xv, x_cost, folds[f].fit, false);
    const SweepCost fold_cost(structure, record, folds[f].fit, options.loss, options.loss_scale);
    Eigen::MatrixXd r_aug;
    double cost = 0;
    bool kept = fold_cost.Linearize(first.x.data(), &r_aug, &cost) && cost <= x_cost;
    // Step 2, on that linearization; kept when its gain ratio is within
    // kTwoStepGainTolerance of 1.
    FoldLaw& law = laws[f];
    if (kept) {
      const Eigen::Index rows2 = std::min<Eigen::Index>(r_aug.rows(), k);
      const StepResult second = TakeStep(r_aug.topLeftCorner(rows2, k), r_aug.col(k).head(rows2), first.x, cost,
                                         folds[f].fit, true);
      const double actual = cost - second.cost;
      kept = std::isfinite(second.cost) &&
             std::abs(actual - second.predicted) <=
                 std::max(kTwoStepGainTolerance * second.predicted, options.function_tolerance * cost);
      law.parameters.assign(second.x.data(), second.x.data() + k);
      law.predicted = second.predicted_force;
    }
    law.stepped = kept;
    if (!kept) refit(f);
  }
  return laws;
}

}  // namespace qcar::fit
