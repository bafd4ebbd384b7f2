#include "fit/joint_fit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <nlopt.hpp>

#include "fit/covariance.h"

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

// The joint fit's cost: the residuals on `rows` and, when asked, their
// Jacobian, from one forward sweep through the record (PredictEach on Jets of
// width B, fit/effect_model.h): the effects' states carry their derivatives
// from sample to sample, so the states are integrated once per evaluation,
// not once per block of derivatives, and no n-long array of Jets is kept (the
// sink writes each row of the Jacobian as its sample is reached). B is the
// smallest of 4, 8, 12, 16, 24, 32 that holds every parameter; a law with
// more than 32 takes ceil(k / 32) sweeps of 32 columns each.
class SweepCost : public ceres::CostFunction {
 public:
  SweepCost(const ModelStructure& structure, const Record& record, const std::vector<int>& rows, RobustLoss loss,
            double scale)
      : structure_(structure), record_(record), loss_(loss), scale_(scale),
        position_(static_cast<std::size_t>(record.size()), -1) {
    for (std::size_t i = 0; i < rows.size(); ++i) position_[static_cast<std::size_t>(rows[i])] = static_cast<int>(i);
    mutable_parameter_block_sizes()->push_back(structure.ParameterCount());
    set_num_residuals(static_cast<int>(rows.size()));
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (jacobians == nullptr || jacobians[0] == nullptr) {
      PredictEach(structure_, parameters[0], record_.samples, record_.Schedule(), [&](std::size_t sample, double force) {
        if (const int i = position_[sample]; i >= 0) {
          residuals[i] = TransformResidual(record_.y[sample] - force, loss_, scale_);
        }
      });
      return true;
    }
    const auto k = static_cast<std::size_t>(structure_.ParameterCount());
    ForEachColumnBlock(parameters[0], [&](int i, int first, int width, double residual, const double* gradient) {
      residuals[i] = residual;
      std::copy(gradient, gradient + width, jacobian_row(jacobians[0], i, k) + first);
    });
    return true;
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
    else if (k <= 24) sweep(std::integral_constant<int, 24>{});
    else sweep(std::integral_constant<int, 32>{});
  }

 private:
  static double* jacobian_row(double* jacobian, int i, std::size_t k) {
    return jacobian + static_cast<std::size_t>(i) * k;
  }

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
  RobustLoss loss_;
  double scale_;
  std::vector<int> position_;  // index into rows of each sample, or -1
};

std::unique_ptr<SweepCost> MakeCost(const ModelStructure& structure, const Record& record,
                                    const std::vector<int>& rows, RobustLoss loss, double scale) {
  return std::make_unique<SweepCost>(structure, record, rows, loss, scale);
}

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
  return b;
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

double SumOfSquaresOn(const std::vector<double>& predicted, const Record& record,
                      const std::vector<int>& rows) {
  double sse = 0;
  for (int row : rows) {
    const double e = record.y[row] - predicted[row];
    sse += e * e;
  }
  return sse;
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

// Search over all of the effect's parameters, the rest held.
EffectStart InitializeHeld(const EffectInstance& instance, const ModelStructure& structure,
                           const std::vector<double>& parameters, const Record& record,
                           const std::vector<int>& rows, const JointFitOptions& options) {
  ModelStructure with = structure;
  with.effects.push_back(instance);
  const auto objective = [&](const std::vector<double>& effect_parameters) {
    std::vector<double> p = parameters;
    p.insert(p.end(), effect_parameters.begin(), effect_parameters.end());
    return SumOfSquares(with, p, record, rows);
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
  JointFitSummary summary;
  summary.parameters = initial;
  const Bounds bounds = BoundsOf(structure);
  for (std::size_t i = 0; i < initial.size(); ++i) {
    summary.parameters[i] = std::clamp(summary.parameters[i], bounds.lower[i], bounds.upper[i]);
  }
  ceres::Problem problem;
  problem.AddResidualBlock(
      MakeCost(structure, record, rows, options.loss, options.loss_scale).release(), nullptr,
      summary.parameters.data());
  for (std::size_t i = 0; i < initial.size(); ++i) {
    const int index = static_cast<int>(i);
    if (std::isfinite(bounds.lower[i])) problem.SetParameterLowerBound(summary.parameters.data(), index, bounds.lower[i]);
    if (std::isfinite(bounds.upper[i])) problem.SetParameterUpperBound(summary.parameters.data(), index, bounds.upper[i]);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  solver.num_threads = 1;
  ceres::Solver::Summary result;
  ceres::Solve(solver, &problem, &result);
  summary.cost = result.final_cost;
  summary.iterations = static_cast<int>(result.iterations.size());
  summary.usable = result.IsSolutionUsable();
  summary.report = result.BriefReport();
  if (!summary.usable) summary.parameters = initial;
  return summary;
}

bool ResidualJacobian(const ModelStructure& structure, const std::vector<double>& parameters,
                      const Record& record, const std::vector<int>& rows, std::vector<double>* residuals,
                      std::vector<double>* jacobian) {
  const int k = structure.ParameterCount();
  const int n = static_cast<int>(rows.size());
  if (static_cast<int>(parameters.size()) != k) throw std::invalid_argument("ResidualJacobian: wrong parameter count");
  auto cost = MakeCost(structure, record, rows, RobustLoss::kSquared, 0);
  residuals->assign(static_cast<std::size_t>(n), 0.0);
  jacobian->assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(k), 0.0);
  const double* parameter_blocks[] = {parameters.data()};
  double* jacobians[] = {jacobian->data()};
  return cost->Evaluate(parameter_blocks, residuals->data(), jacobians);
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
