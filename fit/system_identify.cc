#include "fit/system_identify.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

#include "fit/differentiate.h"
#include "fit/generalization.h"
#include "fit/identify.h"

namespace qcar::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// What the effects' parameter boxes are set from: the oscillator as a spring
// deflected by y at rate y', loaded by the equation's force.
model::effects::RecordTraits OscillatorTraits(const SystemRecord& record, const std::vector<SampleRange>& ranges,
                                              double force_scale) {
  model::effects::RecordTraits t;
  t.component = model::ComponentKind::kSpring;  // restoring forces resist the motion: friction >= 0
  t.input = record.output;
  t.displacement = record.output;
  t.output = record.input == model::Dimension::kForce || record.input == model::Dimension::kVoltage
                 ? record.input
                 : model::Dimension::kForce;
  t.has_time = t.has_motion = t.has_displacement = true;
  t.x_min = HUGE_VAL;
  t.x_max = -HUGE_VAL;
  double rate = 0;
  const double dt = record.sample_period;
  for (const SampleRange& r : ranges) {
    for (int i = r.begin; i < r.end; ++i) {
      const double y = record.y[static_cast<std::size_t>(i)];
      t.x_min = std::min(t.x_min, y);
      t.x_max = std::max(t.x_max, y);
      if (i + 1 < r.end) rate = std::max(rate, std::abs(record.y[static_cast<std::size_t>(i + 1)] - y) / dt);
    }
  }
  t.motion_scale = t.rate_scale = rate;
  t.displacement_scale = 0.5 * (t.x_max - t.x_min);
  // The equation's force range: the input's, in the equation unit.
  const Moments u = RangeMoments(record.u, ranges);
  t.y_min = -3 * force_scale * (u.std > 0 ? 1.0 : 0.0);
  t.y_max = 3 * force_scale;
  t.t_min = 0;
  int n = 0;
  for (const SampleRange& r : ranges) n += r.size();
  t.t_max = n * dt;
  t.dt_median = dt;
  return t;
}

// theta for `to` from theta of `from`: every parameter found by name keeps
// its SI value; new polynomial coefficients start at 0, new effect
// parameters at their headers' starting values.
std::vector<double> CarryOver(const OscillatorStructure& from, const std::vector<double>& theta,
                              const OscillatorStructure& to) {
  const std::vector<ParameterInfo> old_info = from.Describe();
  const std::vector<double> old_si = from.ToSi(theta);
  std::map<std::string, double> known;
  for (std::size_t i = 0; i < old_info.size(); ++i) known[old_info[i].name] = old_si[i];
  std::vector<double> si;
  std::map<std::string, double> starts;
  for (const EffectInstance& e : to.effects) {
    for (const auto& spec : e.parameters) starts[e.type() + "." + spec.name] = spec.initial;
  }
  for (const ParameterInfo& p : to.Describe()) {
    if (const auto it = known.find(p.name); it != known.end()) {
      si.push_back(it->second);
    } else if (const auto start = starts.find(p.name); start != starts.end()) {
      si.push_back(start->second);
    } else {
      si.push_back(0.0);
    }
  }
  return to.FromSi(si);
}

struct Trial {
  OscillatorStructure structure;
  std::vector<double> theta;
  SimulationFitSummary fit;
  SystemScore score;
  bool ok = false;
};

class Loop {
 public:
  Loop(const SystemRecord& record, const SystemIdentifyOptions& options, HoldoutSplit split)
      : record_(record), options_(options), split_(std::move(split)) {
    // The first screen_samples of the training pieces (all when 0 or more).
    int left = options.screen_samples > 0 ? options.screen_samples : std::numeric_limits<int>::max();
    for (const SampleRange& r : split_.training) {
      if (left <= 0) break;
      const int take = std::min(r.size(), left);
      if (take >= 2) screen_.push_back({r.begin, r.begin + take});
      left -= take;
    }
  }
  bool screens_on_all() const {
    int n = 0, m = 0;
    for (const SampleRange& r : screen_) n += r.size();
    for (const SampleRange& r : split_.training) m += r.size();
    return n == m;
  }

  // Candidates are fitted to a looser tolerance than the baseline and the
  // final model: a relative change of the cost of 1e-7 is far below the
  // 2e-4 that a BIC difference of 10 needs on 50 000 samples.
  SimulationFitOptions FitOptions(int iterations, int shooting, bool candidate = false) const {
    SimulationFitOptions o;
    o.substeps = substeps_;
    o.hold = options_.hold;
    o.max_iterations = iterations;
    o.shooting.segment_samples = shooting;
    o.threads = options_.threads;
    if (candidate) {
      o.function_tolerance = 1e-7;
      o.parameter_tolerance = 1e-8;
    }
    return o;
  }
  int HoldoutInitSamples() const { return options_.init_samples > 0 ? options_.init_samples : 50; }
  FreeRunOptions RunOptions(InitialState initial, int init_samples) const {
    FreeRunOptions o;
    o.initial = initial;
    o.init_samples = init_samples;
    o.substeps = substeps_;
    o.hold = options_.hold;
    return o;
  }

  void set_substeps(int k) { substeps_ = k; }
  int substeps() const { return substeps_; }

  // Fits a structure on the training blocks (from `from`'s initial states
  // when given) and scores it.
  Trial Fit(const OscillatorStructure& structure, const std::vector<double>& theta0, int iterations, int shooting,
            const Trial* from = nullptr, bool candidate = false, bool score = true) const {
    Trial t;
    t.structure = structure;
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<SampleRange>& ranges = candidate ? screen_ : split_.training;
    std::vector<std::vector<double>> states;
    if (from) states = MapStates(*from, structure, theta0, ranges);
    t.fit = FitBySimulationError(structure, record_, ranges, theta0, FitOptions(iterations, shooting, candidate),
                                 from ? &states : nullptr);
    if (std::getenv("QCAR_TRACE")) {
      std::fprintf(stderr, "fit s%d d%d e%zu: %d it, %.2f s, rmse %.4g %s\n", structure.spring_degree, structure.damper_degree,
                   structure.effects.size(), t.fit.iterations,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                   std::sqrt(t.fit.sse / std::max(1, t.fit.samples)), t.fit.message.c_str());
    }
    t.theta = t.fit.theta;
    t.ok = t.fit.usable && std::isfinite(t.fit.sse);
    if (!t.ok || !score) return t;
    t.score = Score(structure, t.theta, t.fit);
    t.ok = std::isfinite(t.score.select_rmse);
    return t;
  }

  // theta of `structure` fitted by equation error on the screening pieces,
  // from theta0: a start for the simulation-error fit that does not depend on
  // the current model (which can sit in a local minimum far from a strongly
  // nonlinear truth). Linear in all but the effects' shape parameters.
  std::vector<double> EquationErrorStart(const OscillatorStructure& structure, const std::vector<double>& theta0) const {
    EquationErrorOptions o;
    o.substeps = substeps_;
    o.max_iterations = 20;
    const SimulationFitSummary ee = FitByEquationError(structure, record_, screen_, theta0, o);
    return ee.usable ? ee.theta : theta0;
  }

  // The initial states of `from`'s fit carried over to `to`: y, y' and the
  // states of the effects both have; the others at rest.
  std::vector<std::vector<double>> MapStates(const Trial& from, const OscillatorStructure& to,
                                             const std::vector<double>& theta,
                                             const std::vector<SampleRange>& ranges) const {
    std::vector<std::vector<double>> out;
    const std::vector<double> scales = to.StateScales();
    for (const SampleRange& range : ranges) {
      // The state fitted for the segment that starts this range, if any.
      std::size_t r = from.fit.segments.size();
      for (std::size_t p = 0; p < from.fit.segments.size(); ++p) {
        if (from.fit.segments[p].begin == range.begin) r = p;
      }
      if (r == from.fit.segments.size()) {
        out.push_back(to.InitialStateGuess(theta, record_.y[static_cast<std::size_t>(range.begin)], 0.0));
        continue;
      }
      const std::vector<double>& old_state = from.fit.initial_states[r];
      std::vector<double> state = to.InitialStateGuess(theta, old_state[0] * scales[0], old_state[1] * scales[1]);
      std::size_t offset = 2;
      for (const EffectInstance& e : to.effects) {
        const int old_position = from.structure.Find(e.kind);
        if (old_position >= 0) {
          std::size_t old_offset = 2;
          for (int i = 0; i < old_position; ++i) old_offset += static_cast<std::size_t>(from.structure.effects[static_cast<std::size_t>(i)].state_size());
          for (int j = 0; j < e.state_size(); ++j) state[offset + static_cast<std::size_t>(j)] = old_state[old_offset + static_cast<std::size_t>(j)];
        }
        offset += static_cast<std::size_t>(e.state_size());
      }
      out.push_back(state);
    }
    return out;
  }

  SystemScore Score(const OscillatorStructure& structure, const std::vector<double>& theta,
                    const SimulationFitSummary& fit) const {
    SystemScore s;
    s.n = fit.samples;
    s.parameters = structure.ParameterCount() + structure.StateCount() * static_cast<int>(fit.segments.size());
    s.training_rmse = std::sqrt(fit.sse / std::max(1, fit.samples));
    s.fit_bic = Bic(fit.sse, fit.samples, s.parameters);
    double sse = 0;
    int n = 0;
    for (const SampleRange& block : split_.select) {
      const FreeRun run = RunFree(structure, record_, block, theta, RunOptions(InitialState::kEstimate, HoldoutInitSamples()));
      if (run.diverged) {
        s.select_rmse = HUGE_VAL;
        return s;
      }
      sse += run.rmse * run.rmse * run.scored;
      n += run.scored;
    }
    s.select_rmse = n > 0 ? std::sqrt(sse / n) : kNaN;
    return s;
  }

 private:
  const SystemRecord& record_;
  const SystemIdentifyOptions& options_;
  HoldoutSplit split_;
  std::vector<SampleRange> screen_;  // the training pieces candidates are screened on
  int substeps_ = 1;
};


// The residual (simulated - measured) of a model over a range, from x0.
std::vector<double> SimulationResidual(const OscillatorStructure& structure, const SystemRecord& record,
                                       SampleRange range, const std::vector<double>& theta,
                                       const std::vector<double>& x0, int substeps, sim::InputHold hold) {
  bool diverged = false;
  const std::vector<double> u(record.u.begin() + range.begin, record.u.begin() + range.end);
  std::vector<double> y = SimulateInput(structure, u, record.sample_period, theta, x0, substeps, hold, &diverged);
  for (int i = 0; i < range.size(); ++i) y[static_cast<std::size_t>(i)] -= record.y[static_cast<std::size_t>(range.begin + i)];
  return y;
}

// Iterations from each of an effect's starts before the best one goes on.
constexpr int kStartIterations = 2;

// Variants of an effect's start: the headers' value, and a decade below and
// above for every shape parameter that spans decades (the gain, the first
// parameter of an additive effect, starts at 0 and is found by the fit).
std::vector<std::vector<double>> ShapeStarts(const EffectInstance& e) {
  std::vector<std::vector<double>> starts;
  for (double factor : {1.0, 0.1, 10.0}) {
    std::vector<double> values;
    bool changed = factor == 1.0;
    for (std::size_t i = 0; i < e.parameters.size(); ++i) {
      const auto& p = e.parameters[i];
      double v = p.initial;
      if (i > 0 && p.lower > 0 && p.upper > 100 * p.lower) {
        v = std::clamp(p.initial * factor, p.lower, p.upper);
        changed = true;
      }
      values.push_back(v);
    }
    if (changed) starts.push_back(values);
  }
  return starts;
}

// A few iterations from each start, then the best one on with the
// candidate budget.
Trial BestOfStarts(const Loop& loop, const OscillatorStructure& s, const std::vector<std::vector<double>>& starts,
                   const Trial& reference, const SystemIdentifyOptions& options) {
  Trial best;
  for (const std::vector<double>& theta : starts) {
    Trial t = loop.Fit(s, theta, kStartIterations, 0, &reference, true, false);
    if (t.ok && (!best.ok || t.fit.sse < best.fit.sse)) best = std::move(t);
    if (!best.ok && !t.ok) best.fit.message = t.fit.message;  // why every start failed
  }
  if (!best.ok) return best;
  return loop.Fit(s, best.theta, options.candidate_iterations, 0, &best, true);
}

}  // namespace

bool SystemIdentifyOptions::IsValid(std::string* error) const {
  const auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (max_degree < 1 || max_degree > sim::kOscillatorMaxDegree) {
    return fail("max degree must be 1.." + std::to_string(sim::kOscillatorMaxDegree));
  }
  if (substeps < 0 || substeps > 1000) return fail("substeps must be 0 (automatic) .. 1000");
  if (init_samples < 0) return fail("init samples must be >= 0");
  if (holdout_blocks < 2) return fail("holdout blocks must be >= 2");
  if (!(min_delta_bic >= 0)) return fail("min delta BIC must be >= 0");
  if (!(min_improvement >= 0 && min_improvement < 1)) return fail("min improvement must be in [0, 1)");
  if (screen_samples < 0) return fail("screen samples must be >= 0");
  if (max_iterations < 1 || candidate_iterations < 1) return fail("iterations must be >= 1");
  if (!(fixed_mass >= 0)) return fail("the fixed mass must be > 0");
  if (!whiteness.IsValid(error)) return false;
  for (const std::string& type : effects) {
    const auto kind = model::effects::FindEffectType(type);
    if (!kind) return fail("unknown effect type '" + type + "'");
    if (!OscillatorAllowsEffect(*kind)) return fail("the oscillator does not take effect '" + type + "'");
  }
  return true;
}

SystemIdentifySummary IdentifySystem(const SystemRecord& record, const std::vector<SampleRange>& training,
                                     const std::vector<NamedRange>& tests, const SystemIdentifyOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  const std::clock_t cpu_started = std::clock();
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  if (std::string error = record.Validate(); !error.empty()) throw std::invalid_argument(error);
  if (training.empty()) throw std::invalid_argument("no training rows");
  for (const SampleRange& r : training) {
    if (r.begin < 0 || r.end > record.size() || r.size() < 2) throw std::invalid_argument("a training range is empty or outside the record");
  }
  SystemIdentifySummary summary;
  // A held-out block must hold its initial samples and enough to score.
  const int holdout_init = options.init_samples > 0 ? options.init_samples : 50;
  summary.split = SplitForHoldout(training, options.holdout_blocks, holdout_init + 100);
  if (summary.split.select.empty()) {
    throw std::invalid_argument("the training rows are too short for " + std::to_string(options.holdout_blocks) +
                                " held-out blocks of more than " + std::to_string(holdout_init + 100) + " samples");
  }
  Loop loop(record, options, summary.split);
  const std::vector<SampleRange>& fit_ranges = summary.split.training;

  // Scales and the linear start by equation error.
  OscillatorStructure linear;
  linear.fixed_mass = options.fixed_mass;
  linear.output_unit = model::SiSymbol(record.output);
  linear.force_unit = options.fixed_mass > 0 ? "N" : model::SiSymbol(record.input);
  linear.input_unit = model::SiSymbol(record.input);
  const Moments y = RangeMoments(record.y, fit_ranges), u = RangeMoments(record.u, fit_ranges);
  if (!(y.std > 0) || !(u.std > 0)) throw std::invalid_argument("the output or the input is constant on the training rows");
  linear.scales.output = y.std;
  linear.scales.input = u.std;
  linear.scales.time = 10 * record.sample_period;  // provisional; equation error does not depend on it
  linear.scales.force = options.fixed_mass > 0 ? options.fixed_mass * y.std / std::pow(linear.scales.time, 2) : u.std;
  std::vector<double> theta(static_cast<std::size_t>(linear.ParameterCount()), 0.0);
  theta[0] = 1.0;
  theta[2] = 1.0;  // a positive stiffness; the problem is linear in theta, so the start does not matter
  EquationErrorOptions equation;
  equation.substeps = 1;
  const SimulationFitSummary ee = FitByEquationError(linear, record, fit_ranges, theta, equation);
  std::vector<double> si = linear.ToSi(ee.theta);
  const double mass = linear.mass_fitted() ? si[0] : options.fixed_mass;
  const double stiffness = si[2];
  double omega0 = stiffness > 0 && mass > 0 ? std::sqrt(stiffness / mass) : kNaN;
  if (!std::isfinite(omega0)) {
    // No positive stiffness: the output's dominant frequency instead.
    std::vector<double> piece(record.y.begin() + fit_ranges[0].begin, record.y.begin() + fit_ranges[0].end);
    const DominantFrequency peak = FindDominantFrequency(piece, record.sample_period);
    omega0 = 2 * std::numbers::pi * (std::isfinite(peak.frequency_hz) ? peak.frequency_hz : 0.05 / record.sample_period);
    summary.warnings.push_back("the equation-error linear model has no positive stiffness; the time scale is the "
                               "output's dominant frequency");
    si[0] = linear.mass_fitted() ? u.std / (y.std * omega0 * omega0) : si[0];
    si[2] = mass * omega0 * omega0;
  }
  summary.omega0 = omega0;
  if (std::getenv("QCAR_TRACE")) std::fprintf(stderr, "omega0 %.4g rad/s (%.4g Hz)\n", omega0, omega0 / (2 * std::numbers::pi));
  OscillatorStructure baseline = linear;
  baseline.scales.time = 1 / omega0;
  if (options.fixed_mass > 0) baseline.scales.force = options.fixed_mass * y.std * omega0 * omega0;
  const std::vector<double> linear_theta = baseline.FromSi(si);
  summary.linear_equation_error_theta = linear_theta;
  const int substeps =
      options.substeps > 0 ? options.substeps
                           : std::max(1, static_cast<int>(std::ceil(omega0 * record.sample_period / 0.25)));
  loop.set_substeps(substeps);
  summary.substeps = substeps;
  const double period_samples = 2 * std::numbers::pi / (omega0 * record.sample_period);
  summary.shooting_samples = options.shooting_samples < 0 ? 0
                             : options.shooting_samples > 0
                                 ? options.shooting_samples
                                 : std::max(20, static_cast<int>(std::lround(20 * period_samples)));

  // Baseline: the linear model by simulation error.
  Trial current = loop.Fit(baseline, linear_theta, options.max_iterations, summary.shooting_samples);
  if (!current.ok) {
    throw std::runtime_error("the linear model cannot be fitted by simulation error: " + current.fit.message);
  }
  summary.baseline_structure = baseline;
  summary.baseline_theta = current.theta;
  summary.baseline = current.score;

  const model::effects::RecordTraits traits = OscillatorTraits(record, fit_ranges, baseline.scales.force);
  const auto allowed = [&](int kind) {
    if (!OscillatorAllowsEffect(kind)) return false;
    if (options.all_effects) return true;
    const std::string type = model::effects::EffectTypeName(kind);
    return std::find(options.effects.begin(), options.effects.end(), type) != options.effects.end();
  };

  // A change qualifies on the screening fit (the first screen_samples of the
  // training pieces, compared with the current model refitted there) and is
  // confirmed on all training pieces before it is taken.
  const ChangeRule rule{options.min_delta_bic, options.min_improvement};
  const auto qualifies = [&](const Trial& candidate, const Trial& reference, double* delta_bic) {
    return rule.Qualifies(reference.score.fit_bic, candidate.score.fit_bic, reference.score.select_rmse,
                          candidate.score.select_rmse, delta_bic);
  };
  for (int step = 0; step < options.max_changes; ++step) {
    std::vector<SystemCandidate> trials;
    std::vector<std::pair<Trial, int>> qualifying;  // fit, index in trials
    Trial reference = loop.screens_on_all()
                          ? current
                          : loop.Fit(current.structure, current.theta, options.candidate_iterations, 0, &current, true);
    if (!reference.ok) reference = current;
    std::vector<std::string> generalizes_of;
    const auto consider = [&](SystemCandidate candidate, const std::vector<Trial>& fits,
                              const std::string& generalizes) {
      const Trial* pick = nullptr;
      for (const Trial& t : fits) {
        if (t.ok && (!pick || t.fit.sse < pick->fit.sse)) pick = &t;
      }
      if (!pick) {
        candidate.failed = true;
        candidate.message = fits.empty() ? "" : fits.front().fit.message;
        if (candidate.message.empty()) candidate.message = "the simulation diverges";
        trials.push_back(candidate);
        generalizes_of.push_back(generalizes);
        return;
      }
      candidate.select_rmse = pick->score.select_rmse;
      candidate.qualifies = qualifies(*pick, reference, &candidate.delta_bic);
      if (candidate.qualifies) qualifying.emplace_back(*pick, static_cast<int>(trials.size()));
      trials.push_back(candidate);
      generalizes_of.push_back(generalizes);
    };

    // Polynomial degrees.
    for (int which = 0; which < 2; ++which) {
      const int degree = which == 0 ? current.structure.spring_degree : current.structure.damper_degree;
      for (int d = degree + 1; d <= options.max_degree; ++d) {
        OscillatorStructure s = current.structure;
        (which == 0 ? s.spring_degree : s.damper_degree) = d;
        SystemCandidate c;
        c.change = std::string(which == 0 ? "spring" : "damper") + " degree " + std::to_string(d);
        // From the current model with the new coefficients at 0, and from the
        // candidate's equation-error fit; the better one goes on.
        const std::vector<double> carried = CarryOver(reference.structure, reference.theta, s);
        consider(c, {BestOfStarts(loop, s, {carried, loop.EquationErrorStart(s, carried)}, reference, options)}, "");
      }
    }
    // Effects.
    for (int kind = 0; kind < model::effects::kEffectCount; ++kind) {
      if (!allowed(kind) || current.structure.Find(kind) >= 0) continue;
      SystemCandidate c;
      c.effect = model::effects::EffectTypeName(kind);
      c.change = "effect " + c.effect;
      c.applicable = model::effects::VisitEffect(kind, [&](auto e) { return decltype(e)::Applicable(traits, &c.why_not); });
      const int replaces = GeneralizationTarget(
          kind, [&](int k) { return current.structure.Find(k); }, "model", &c.applicable, &c.why_not);
      const int special = model::effects::GeneralizedEffect(kind);
      if (!c.applicable) {
        trials.push_back(c);
        generalizes_of.push_back("");
        continue;
      }
      const EffectInstance instance = MakeEffectInstance(kind, traits);
      std::vector<Trial> fits;
      if (replaces >= 0) {
        c.change = "effect " + c.effect + " (generalizing " + model::effects::EffectTypeName(special) + ")";
        OscillatorStructure s = reference.structure;
        s.effects[static_cast<std::size_t>(replaces)] = instance;
        // The same law: the special case's parameters mapped onto the general effect.
        std::vector<double> theta_si = reference.structure.ToSi(reference.theta);
        const int offset = reference.structure.EffectOffset(replaces);
        const auto count =
            static_cast<long>(reference.structure.effects[static_cast<std::size_t>(replaces)].parameters.size());
        const std::vector<double> mapped = model::effects::GeneralizeParameters(
            kind, std::vector<double>(theta_si.begin() + offset, theta_si.begin() + offset + count));
        theta_si.erase(theta_si.begin() + offset, theta_si.begin() + offset + count);
        theta_si.insert(theta_si.begin() + offset, mapped.begin(), mapped.end());
        fits.push_back(loop.Fit(s, s.FromSi(theta_si), options.candidate_iterations, 0, &reference, true));
        consider(c, fits, model::effects::EffectTypeName(special));
        continue;
      }
      OscillatorStructure s = reference.structure;
      const int position = s.AddEffect(instance);
      // Starts: the headers' shape values a decade apart, and the equation-
      // error fit from the first.
      std::vector<std::vector<double>> starts;
      for (const std::vector<double>& shape : ShapeStarts(instance)) {
        std::vector<double> theta_si = s.ToSi(CarryOver(reference.structure, reference.theta, s));
        std::copy(shape.begin(), shape.end(), theta_si.begin() + s.EffectOffset(position));
        starts.push_back(s.FromSi(theta_si));
      }
      starts.push_back(loop.EquationErrorStart(s, starts.front()));
      consider(c, {BestOfStarts(loop, s, starts, reference, options)}, "");
    }
    // The qualifying candidates by select RMSE; the first that is confirmed
    // on all training pieces (refitted with the full budget) is taken.
    std::sort(qualifying.begin(), qualifying.end(),
              [](const auto& a, const auto& b) { return a.first.score.select_rmse < b.first.score.select_rmse; });
    bool taken = false;
    for (const auto& [screened, index] : qualifying) {
      Trial refit = loop.Fit(screened.structure, screened.theta, options.max_iterations, 0, &screened);
      double delta_bic = 0;
      if (!refit.ok || !qualifies(refit, current, &delta_bic)) {
        trials[static_cast<std::size_t>(index)].message = "not confirmed on all training rows";
        continue;
      }
      SystemCandidate& chosen = trials[static_cast<std::size_t>(index)];
      chosen.added = true;
      summary.changes.push_back({chosen.change, chosen.effect, generalizes_of[static_cast<std::size_t>(index)],
                                 refit.score.select_rmse, delta_bic});
      current = refit;
      taken = true;
      break;
    }
    summary.steps.push_back(trials);
    if (!taken) break;
  }

  // Final fit on the whole training range.
  summary.final_structure = current.structure;
  SimulationFitOptions final_options = loop.FitOptions(options.max_iterations, 0);
  // Each range starts from the state fitted for the piece that starts it, if any.
  std::vector<std::vector<double>> final_start;
  for (const SampleRange& r : training) {
    std::vector<double> state = current.structure.InitialStateGuess(current.theta, record.y[static_cast<std::size_t>(r.begin)], 0.0);
    for (std::size_t p = 0; p < current.fit.segments.size(); ++p) {
      if (current.fit.segments[p].begin == r.begin) state = current.fit.initial_states[p];
    }
    final_start.push_back(state);
  }
  summary.final_fit =
      FitBySimulationError(current.structure, record, training, current.theta, final_options, &final_start);
  if (!summary.final_fit.usable) {
    summary.warnings.push_back("the final fit on the whole training range failed (" + summary.final_fit.message +
                               "); the training-block fit is kept");
    summary.final_fit = current.fit;
  }
  summary.final_theta = summary.final_fit.theta;
  summary.final = current.score;
  summary.final_stderr = SimulationStandardErrors(current.structure, record, summary.final_fit, final_options);

  // Residuals of the simulations over the longest training range.
  std::size_t longest = 0;
  for (std::size_t i = 0; i < training.size(); ++i) {
    if (training[i].size() > training[longest].size()) longest = i;
  }
  const SampleRange shown = training[longest];
  summary.residual_range = shown;
  const auto residual_of = [&](const FreeRun& run) {
    std::vector<double> e(run.y.size());
    for (std::size_t i = 0; i < e.size(); ++i) e[i] = run.y[i] - record.y[static_cast<std::size_t>(shown.begin) + i];
    return e;
  };
  summary.residual_before = SummarizeResidual(
      residual_of(RunFree(summary.baseline_structure, record, shown, summary.baseline_theta,
                          loop.RunOptions(InitialState::kEstimate, loop.HoldoutInitSamples()))),
      record.sample_period, options.whiteness);
  if (summary.final_fit.segments.size() == training.size() && summary.final_fit.segments[longest].begin == shown.begin) {
    summary.final_residual = SimulationResidual(current.structure, record, shown, summary.final_theta,
                                                summary.final_fit.initial_states[longest], substeps, options.hold);
  } else {
    summary.final_residual = residual_of(
        RunFree(current.structure, record, shown, summary.final_theta, loop.RunOptions(InitialState::kEstimate, loop.HoldoutInitSamples())));
  }
  summary.residual_after = SummarizeResidual(summary.final_residual, record.sample_period, options.whiteness);

  // The final structure by equation error, for comparison.
  EquationErrorOptions final_equation;
  final_equation.substeps = substeps;
  const SimulationFitSummary final_ee =
      FitByEquationError(current.structure, record, training, summary.final_theta, final_equation);
  summary.equation_error_theta = final_ee.theta;

  // Tests, scored once, at the end.
  for (const NamedRange& test : tests) {
    TestResult r;
    r.range = test;
    const auto named = options.test_initial_by_name.find(test.name);
    const FreeRunOptions run = loop.RunOptions(
        named != options.test_initial_by_name.end() ? named->second : options.test_initial, options.init_samples);
    r.final_run = RunFree(current.structure, record, test.rows, summary.final_theta, run);
    r.baseline_run = RunFree(summary.baseline_structure, record, test.rows, summary.baseline_theta, run);
    r.equation_error_run = RunFree(current.structure, record, test.rows, summary.equation_error_theta, run);
    summary.tests.push_back(std::move(r));
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  summary.cpu_seconds = static_cast<double>(std::clock() - cpu_started) / CLOCKS_PER_SEC;
  return summary;
}

}  // namespace qcar::fit
