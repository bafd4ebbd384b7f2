#pragma once
// A force law made of a polynomial and effects from the library, with its
// parameters in one flat vector so that Ceres can fit them jointly:
//   [scaled polynomial coefficients a_0..a_d][tau_s][effect 0 parameters][effect 1]...
// (a scheduled polynomial holds a_0..a_d at s_low, then a_0..a_d at s_high;
// tau_s, the scheduling input's lag, is there only with schedule_lag).
// The polynomial is in z = (x - center) / scale (SI input), as in
// fit/polyfit.h, so its coefficients stay well conditioned. Predict is a
// template so the same code runs on doubles and on Ceres Jets.

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "model/effects/registry.h"
#include "model/polynomial.h"
#include "sim/runge_kutta.h"

namespace qcar::fit {

struct EffectInstance {
  int kind = 0;  // index in model::effects::EffectTypes
  std::vector<model::effects::Setting> settings;
  std::vector<model::effects::ParameterSpec> parameters;  // names, units and bounds
  // A scheduled effect: every parameter is affine in the record's scheduling
  // input s (fit/record.h), p(s) = p_low + (p_high - p_low) (s - s_low) /
  // (s_high - s_low). Its block holds the k parameters at s_low, then the k at
  // s_high (`parameters` lists both, each with the effect's box), so the box
  // and the plausibility rules hold at both ends of the record's range and,
  // the law being affine, everywhere between.
  bool scheduled = false;
  double schedule_low = 0, schedule_high = 0;  // SI

  int EffectParameterCount() const;  // k: the effect's own parameters (half the block when scheduled)

  std::string type() const { return model::effects::EffectTypeName(kind); }
  model::effects::Stage stage() const;
  int state_size() const;      // simulator states
  int workspace_size() const;  // values Apply carries between samples
  std::vector<double> SettingValues() const;
};

// A fresh instance of effect `kind` for a record, with the settings and
// parameter bounds the effect's header derives from the record's traits.
EffectInstance MakeEffectInstance(int kind, const model::effects::RecordTraits& traits);

struct ModelStructure {
  int degree = 0;
  model::Scaling scaling;  // SI input
  std::vector<EffectInstance> effects;
  // A scheduled polynomial: every coefficient affine in the scheduling input
  // s, a_j(s) = a_j,low + (a_j,high - a_j,low) (s - s_low) / (s_high -
  // s_low), held by its two ends as a scheduled effect is (the ends have the
  // same conditioning as the plain coefficients; the intercept at s = 0 of a
  // temperature in K would not).
  bool scheduled = false;
  double schedule_low = 0, schedule_high = 0;  // SI
  // The scheduling input's lag: every scheduled term sees u, the first-order
  // response of the measured input s, tau_s du/dt = s - u (an MR fluid's
  // field builds up behind the coil voltage; Spencer, Dyke, Sain and Carlson
  // 1997, du/dt = -eta (u - v)), discretized as the `lag` effect
  // (model/effects/lag.h), u = s at each segment start. tau_s (s) is the one
  // parameter after the polynomial, boxed in [lower, upper].
  bool schedule_lag = false;
  double schedule_lag_lower = 0, schedule_lag_upper = 0;  // s

  int PolynomialParameterCount() const { return (degree + 1) * (scheduled ? 2 : 1); }
  int ScheduleLagOffset() const { return PolynomialParameterCount(); }  // tau_s, with schedule_lag
  int ParameterCount() const;
  int EffectOffset(int effect) const;  // first parameter of effects[effect]
  bool Has(int kind) const;
  int Find(int kind) const;  // position in effects, or -1
};

// Replaces effects[position] of `structure` by `general`, an effect that
// generalizes it (model/effects/registry.h), writing the new structure to
// `out`; returns the parameters (of `out`) that give the same law.
std::vector<double> GeneralizeEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                     int position, const EffectInstance& general, ModelStructure* out);

// Replaces effects[position] by its scheduled form over [low, high] of the
// scheduling input (`input` names it, e.g. "voltage", `unit` its SI unit),
// writing the new structure to `out`; returns the parameters that give the
// same law (both ends at the current values).
std::vector<double> ScheduleEffect(const ModelStructure& structure, const std::vector<double>& parameters,
                                   int position, double low, double high, const std::string& input,
                                   const std::string& unit, ModelStructure* out);

// The polynomial of `structure` made scheduled over [low, high] (SI),
// writing the new structure to `out`; returns the parameters that give the
// same law (both ends at the current coefficients).
std::vector<double> SchedulePolynomial(const ModelStructure& structure, const std::vector<double>& parameters,
                                       double low, double high, ModelStructure* out);

// `structure` with the scheduling input lagged (schedule_lag, tau_s in
// [lower, upper] s), written to `out`; returns the parameters with tau_s
// inserted at `tau`.
std::vector<double> LagSchedule(const ModelStructure& structure, const std::vector<double>& parameters, double tau,
                                double lower, double upper, ModelStructure* out);

// The law with its polynomial at `degree` (each block padded with zeros or
// truncated, the effects' parameters kept), written to `out`.
std::vector<double> WithDegree(const ModelStructure& structure, const std::vector<double>& parameters, int degree,
                               ModelStructure* out);

// The value of a scalar that may be an automatic-differentiation type (a
// ceres::Jet keeps it in `.a`), for choices that are not differentiated.
template <typename T>
double ScalarValue(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(x);
  } else {
    return x.a;
  }
}

// Advances the state of an effect without a closed-form update per sample
// (model/effects/registry.h, IsIntegrated) from the previous sample to `s`,
// and returns its force. Such a state is rate-independent, dz/dt =
// |v| g(sign v, z) (E::DistanceRate), so it is integrated in the distance
// travelled: over each stretch of the sample where the velocity, linear
// between the two samples, keeps its sign (model/effects/effect.h,
// ForEachStretch, as Hysteresis::State). In s the equation is autonomous, and RK4
// (sim/runge_kutta.h, the project's one integrator) takes steps set on the
// local linearization g ~ g'(z) (z - z*). With x = lambda h, lambda the
// larger |g'| at z and where an Euler step would end (so that a slope
// growing along the step, nu > 1 from z = 0, is seen), RK4's local error
// on it is about x^4 |g| h / 120 (x^5 |z - z*| / 120 near z*), kept below
// kStepTolerance * E::StateScale; x <= 2 where the flow contracts (RK4
// stable, the deviation shrinking by R(2) = 1/3 a step) and 0.25 where it
// does not; a step across z = 0 is kept shorter (below). A state settled
// on its branch thus takes a few long steps, one
// within kSettledTolerance of z* none (its error is at most that deviation,
// which the flow only shrinks), and one near z* whose linearization holds
// to the tolerance the linearization's exact solution for the rest of the
// stretch (see below). At most kMaxSteps steps a stretch (bounded
// time on any input), none shorter than 1 / kMaxSteps of it unless that
// would put a contracting step past x = 2; a contracting state still short
// of the stretch's end after them is held. Against a dopri5 oracle at 1e-11
// on multi-sine velocities at 200 Hz and 3 kHz, with an MR damper's law at
// five nu and a soft law at two, the state is within 3.2e-6 z_ref with
// 1.2-12 rate evaluations a sample (tests/fit/test_effect_integration.cc);
// the fixed-step RK4 in time it replaced took 31-215 and was off by up to
// 5e-3 z_ref on the Dyke record's first 3000 samples at the same five nu
// (experiments/identify/dyke/old_substeps_check.py). The steps are chosen on the values
// (ScalarValue), so the Jets of a sweep take the doubles' steps. The slope
// at z comes from the rate already taken there
// (E::DistanceRateSlopeFromRate), and the checks on the slope at a step's
// end or at z* decide on bounds of its change from that one
// (E::SlopeChangeBounds) where they can, so that the steps are those of the
// exact checks with few powers taken (in the test's two passes, doubles and
// Jets, 0.02-0.09 a sample at 3 kHz where the exact checks took 2.5-5.6;
// tests/fit/test_effect_integration.cc). At a segment start the state is
// put at rest.
inline constexpr double kStepTolerance = 1e-7;
inline constexpr double kSettledTolerance = 1e-3;  // of the step tolerance: 1e-10 z_ref
inline constexpr int kMaxSteps = 256;

template <class E, typename T>
void IntegrateStretch(const double* settings, const T* p, const double* values, double sigma, double distance,
                      T& z) {
  constexpr double kContractingX = 2.0, kOtherX = 0.25;
  const double tolerance = kStepTolerance * std::abs(E::StateScale(settings));
  const auto rhs = [&](const std::array<T, 1>& y, double direction, std::array<T, 1>& dy) {
    dy[0] = E::DistanceRate(settings, p, direction, y[0]);
  };
  const double directions[sim::ClassicRk4::kStages] = {sigma, sigma, sigma, sigma};
  const double least = distance / kMaxSteps;
  // A step of x = lambda h fits where it is stable enough and its error on
  // the local linearization, x^4 |g| h / 120 (= x^5 |z - z*| / 120 near z*),
  // is within the tolerance.
  const auto fits = [&](double h, double lambda, double rate, bool contracting) {
    const double x = h * lambda;
    return x <= (contracting ? kContractingX : kOtherX) && x * x * x * x * std::abs(rate) * h <= 120 * tolerance;
  };
  std::array<T, 1> y{z}, first;
  double remaining = distance;
  // The step is the stretch halved k times (k at most one less than the
  // last step's): the steps then change with the parameters only where a k
  // does, so the Jets (which hold h fixed) are the derivatives of the
  // doubles' map.
  double h = distance;
  for (int step = 0; step < kMaxSteps && remaining > 0; ++step) {
    rhs(y, sigma, first);
    const double z0 = ScalarValue(y[0]), rate = ScalarValue(first[0]);
    const double local = E::DistanceRateSlopeFromRate(settings, values, sigma, z0, rate);
    if (local < 0.0 && std::isfinite(local) && z0 != 0.0) {
      const double deviation = std::abs(rate / local);
      if (deviation <= kSettledTolerance * tolerance) break;  // within that of z* for the rest of the stretch
      // Near z* the flow is its linearization at z to within about
      // |dg'| |z - z*| / (2 lambda), dg' the change of the slope from z to
      // the linearization's z* (on the same side of 0). Where that is within
      // the tolerance the rest of the stretch is the linearization's exact
      // solution, z + g (1 - e^(-lambda s)) / lambda, on T with lambda's own
      // derivatives.
      const double target = z0 - rate / local;
      if ((target > 0.0) == (z0 > 0.0)) {
        // The change bounded first (E::SlopeChangeBounds); the slope at
        // target is taken only where the bounds do not decide.
        const auto linearization_holds = [&](double change) { return change * deviation <= 2 * -local * tolerance; };
        double lower, upper;
        const bool bounded = target != 0.0 && E::SlopeChangeBounds(values, z0, target, &lower, &upper);
        const auto holds = [&] {
          if (bounded && linearization_holds(-local * upper)) return true;
          if (bounded && !linearization_holds(-local * lower)) return false;
          return linearization_holds(std::abs(E::DistanceRateSlope(settings, values, sigma, target) - local));
        };
        if (holds()) {
          T lambda;  // on doubles the slope already taken; on Jets with its derivatives
          if constexpr (std::is_same_v<T, double>) {
            lambda = -local;
          } else {
            lambda = -E::DistanceRateSlopeFromRate(settings, p, sigma, y[0], first[0]);
          }
          using std::expm1;
          y[0] = y[0] - first[0] * expm1(-lambda * remaining) / lambda;
          break;
        }
      }
    }
    // An infinite slope (z = 0 for nu < 1) is integrable: judged at the step's end.
    const double local_lambda = std::isfinite(local) ? std::abs(local) : 0.0;
    h = std::min(2 * h, distance);
    while (h > least && !fits(h, local_lambda, rate, local <= 0.0)) h *= 0.5;
    for (;;) {  // the slope where an Euler step would end, so that one growing along the step is seen
      const double reach = z0 + rate * std::min(h, remaining);
      // On z's side of 0 the end slope has the local one's sign and is
      // within E::SlopeChangeBounds of it: a step that fits at the upper
      // bound fits at the slope itself (fits grows stricter with lambda),
      // which is then not taken.
      double lower, upper;
      if (std::isfinite(local) && z0 != 0.0 && reach != 0.0 && (reach < 0.0) == (z0 < 0.0) &&
          E::SlopeChangeBounds(values, z0, reach, &lower, &upper) &&
          fits(h, local_lambda * (1.0 + upper), rate, local <= 0.0)) {
        break;
      }
      const double end = E::DistanceRateSlope(settings, values, sigma, reach);
      const double lambda = std::max(local_lambda, std::abs(end));
      const bool contracting = local <= 0.0 && end <= 0.0;
      // A step across z = 0, where g' jumps (the beta_delta term's kink,
      // |z|^nu's at a non-integer nu), is RK4 of low order: its error, about
      // |g'(end) - g'(z)| |g| h^2, is kept within the tolerance too.
      const bool crosses = z0 != 0.0 && (reach < 0.0) != (z0 < 0.0);
      const bool across = !crosses || std::abs(end - local) * std::abs(rate) * h * h <= tolerance;
      if (fits(h, lambda, rate, contracting) && across) break;
      const bool unstable = contracting && h * lambda > kContractingX;
      if (!(h > 0x1p-60 * distance && (h > least || unstable))) break;
      h *= 0.5;
    }
    const double taken = std::min(h, remaining);
    sim::RungeKuttaStepFrom<sim::ClassicRk4>(rhs, directions, taken, y, first);
    remaining -= taken;
  }
  z = y[0];
}

template <class E, typename T>
T IntegrateOverSample(const double* settings, const T* p, const model::effects::Sample& s, T* state,
                      const T& force) {
  static_assert(E::kStateSize == 1, "an integrated effect has one state");
  if (s.segment_start) {
    E::SimRest(settings, p, force, state);
    return E::SimForce(settings, p, static_cast<const T*>(state), s, force);
  }
  std::array<double, E::kParameterCount> values;
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = ScalarValue(p[i]);
  model::effects::ForEachStretch(s, [&](double sigma, double distance) {
    if (sigma != 0.0 && distance > 0.0) IntegrateStretch<E>(settings, p, values.data(), sigma, distance, state[0]);
  });
  return E::SimForce(settings, p, static_cast<const T*>(state), s, force);
}

namespace internal {
// On Jets of more than W derivatives, NarrowJet<W, T>::type is the Jet of W;
// on doubles (and Jets of at most W) it is T itself. The widths an additive
// effect's own sensitivities are carried in (see PredictEach): kLocalWidth
// for its parameters, kScheduledLocalWidth for a scheduled one of at most
// kLocalWidth parameters (its 2 x 4 ends and the scheduling input it sees).
inline constexpr int kLocalWidth = 4;
inline constexpr int kScheduledLocalWidth = 2 * kLocalWidth + 1;
template <int W, typename T>
struct NarrowJet {
  using type = T;
};
template <int W, template <typename, int> class Jet, int N>
  requires(N > W)
struct NarrowJet<W, Jet<double, N>> {
  using type = Jet<double, W>;
};

// Where a parameter's Jet is a seed: the one derivative equal to 1 (its
// index), kZeroSeed when it has none (a parameter outside a sweep's column
// block), kGeneralSeed otherwise. The chain rule of PredictEach then adds a
// sparse term's derivative to that one entry; the sum is the same as the
// full product's (x * 1 = x, x * 0 adds 0).
inline constexpr int kZeroSeed = -1, kGeneralSeed = -2;
template <typename Derivatives>
int SeedIndex(const Derivatives& v) {
  int index = kZeroSeed;
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    if (v[i] == 0.0) continue;
    if (v[i] != 1.0 || index != kZeroSeed) return kGeneralSeed;
    index = i;
  }
  return index;
}

// A lag's step coefficients (model/effects/lag.h, Lag::StepOf) for each
// distinct step length of a sweep, computed once each: a record sampled at
// a fixed rate has a few distinct dt (to rounding), and the exponential and
// the quotients need not be taken at every sample. At most kLagSteps are
// kept; past that a step's are computed where needed.
template <typename T>
class LagSteps {
 public:
  const model::effects::Lag::Step<T>& At(const T& tau, double dt) {
    if (last_ < dt_.size() && dt_[last_] == dt) return steps_[last_];
    for (std::size_t i = 0; i < dt_.size(); ++i) {
      if (dt_[i] == dt) {
        last_ = i;
        return steps_[i];
      }
    }
    if (dt_.size() == kLagSteps) {
      spare_ = model::effects::Lag::StepOf(tau, dt);
      return spare_;
    }
    dt_.push_back(dt);
    steps_.push_back(model::effects::Lag::StepOf(tau, dt));
    last_ = dt_.size() - 1;
    return steps_.back();
  }

 private:
  static constexpr std::size_t kLagSteps = 32;
  std::vector<double> dt_;
  std::vector<model::effects::Lag::Step<T>> steps_;
  model::effects::Lag::Step<T> spare_;
  std::size_t last_ = 0;
};
}  // namespace internal

// sink(k, F) with F the law's force at samples[k] (N), k ascending. Runs
// through the samples in order, carrying the effects' states; each segment
// start resets them. `schedule` (one value per sample, SI) is the scheduling
// input a scheduled effect or polynomial needs; null without one (then a
// scheduled term is an error). On Ceres Jets this is forward-mode differentiation: the
// states carry their sensitivities to the parameters from sample to sample,
// so one sweep gives the force and its gradient at every sample, and a sink
// can use them without storing n Jets.
//
// Sparse sensitivities. An additive effect's term depends on its own
// parameters only (model/effects/effect.h: the polynomial plus every
// additive term), and so does its state. On wide Jets a plain additive
// effect of at most 4 parameters is therefore evaluated on a Jet of 4 seeded
// with its own parameters, and its term is added by the chain rule,
// dF/dtheta += sum_j dterm/dq_j dq_j/dtheta (dq_j/dtheta is q_j's seed). The
// value and the derivatives are the same; a Bouc-Wen state's RK4 substeps
// then carry 4 derivatives, not the whole law's.
//
// A scheduled additive effect is sparse the same way, on a Jet of 9: its
// parameters at a sample are affine in its 2k ends with the weight w of the
// scheduling input, and w depends on no parameter but tau_s, the input's lag.
// Its term and state therefore depend on its ends and tau_s alone: the ends
// are seeded 0..2k-1 and tau_s 2k (w carries dw/dtau_s there). Not w itself:
// a state's sensitivity to an earlier sample's w is not one to this one's.
//
// With `base` (one value per sample, N), base[k] takes the polynomial's
// place and p's polynomial coefficients are not read: a search that holds
// the polynomial and the additive terms of a law computes them once
// (PredictAll of that part) and sweeps only the rest.
template <typename T, typename Sink>
void PredictEach(const ModelStructure& m, const T* p, const std::vector<model::effects::Sample>& samples,
                 const double* schedule, Sink&& sink, const double* base = nullptr) {
  using model::effects::Stage;
  using Local = typename internal::NarrowJet<internal::kLocalWidth, T>::type;
  using ScheduledLocal = typename internal::NarrowJet<internal::kScheduledLocalWidth, T>::type;
  constexpr bool kSparse = !std::is_same_v<Local, T>;
  constexpr bool kScheduledSparse = !std::is_same_v<ScheduledLocal, T>;
  struct Active {
    int kind, offset, state_offset;
    std::vector<double> settings;
    bool scheduled;
    double low, high;
    int count;
    std::vector<T> at;  // the scheduled parameters at the current sample
    // Evaluated on Local (plain) or ScheduledLocal (scheduled): see above.
    bool sparse = false;
    std::vector<Local> local, local_state;  // its parameters seeded 0..count-1, its state
    std::vector<ScheduledLocal> ends, at_local, scheduled_state;  // its ends seeded 0..2k-1, their values at w, its state
    std::vector<int> seeds;           // SeedIndex of each parameter's Jet, when sparse
    internal::LagSteps<T> lag_steps;  // a plain lag's coefficients (when it is one)
  };
  std::vector<Active> ordered;
  int state_size = 0;
  int tau_seed = internal::kZeroSeed;  // the lagged input's tau_s seed, for the scheduled sparse effects
  if constexpr (kScheduledSparse) {
    if (m.schedule_lag) tau_seed = internal::SeedIndex(p[m.ScheduleLagOffset()].v);
  }
  if (m.scheduled && schedule == nullptr) {
    throw std::invalid_argument("Predict: the polynomial is scheduled and the record has no scheduling input");
  }
  const int d = m.degree;
  std::vector<T> coefficients(static_cast<std::size_t>(d) + 1, T(0));
  for (Stage stage : {Stage::kPreFilter, Stage::kAdditive, Stage::kFilter, Stage::kScale, Stage::kBound}) {
    for (std::size_t i = 0; i < m.effects.size(); ++i) {
      if (m.effects[i].stage() != stage) continue;
      const EffectInstance& e = m.effects[i];
      if (e.scheduled && schedule == nullptr) {
        throw std::invalid_argument("Predict: " + e.type() + " is scheduled and the record has no scheduling input");
      }
      const int count = e.EffectParameterCount();
      Active& a = ordered.emplace_back();
      a.kind = e.kind;
      a.offset = m.EffectOffset(static_cast<int>(i));
      a.state_offset = state_size;
      a.settings = e.SettingValues();
      a.scheduled = e.scheduled;
      a.low = e.schedule_low;
      a.high = e.schedule_high;
      a.count = count;
      a.at.assign(e.scheduled ? static_cast<std::size_t>(count) : 0, T(0));
      const bool small_additive = stage == Stage::kAdditive && count <= internal::kLocalWidth;
      const int seeded = e.scheduled ? 2 * count : count;
      if constexpr (kSparse) {
        if (small_additive && !e.scheduled) {
          a.sparse = true;
          for (int j = 0; j < count; ++j) a.local.push_back(Local(p[a.offset + j].a, j));
          a.local_state.assign(static_cast<std::size_t>(e.workspace_size()), Local(0));
        }
      }
      if constexpr (kScheduledSparse) {
        // A lagged input's weight w is seeded with tau_s: w at every sample depends on it alone.
        if (small_additive && e.scheduled && tau_seed != internal::kGeneralSeed) {
          a.sparse = true;
          for (int j = 0; j < seeded; ++j) a.ends.push_back(ScheduledLocal(p[a.offset + j].a, j));
          a.at_local.assign(static_cast<std::size_t>(count), ScheduledLocal(0));
          a.scheduled_state.assign(static_cast<std::size_t>(e.workspace_size()), ScheduledLocal(0));
        }
      }
      if constexpr (kSparse) {
        if (a.sparse) {
          for (int j = 0; j < seeded; ++j) a.seeds.push_back(internal::SeedIndex(p[a.offset + j].v));
        }
      }
      state_size += m.effects[i].workspace_size();
    }
  }
  std::vector<T> state(static_cast<std::size_t>(state_size), T(0));
  if (m.schedule_lag && schedule == nullptr) {
    throw std::invalid_argument("Predict: the scheduling input is lagged and the record has no scheduling input");
  }
  // The scheduling input the scheduled terms see: s, or its lag u (a T: tau_s is fitted).
  T lagged(0);
  T lag_state[2] = {T(0), T(0)};
  internal::LagSteps<T> schedule_lag_steps;
  const auto schedule_at = [&](std::size_t k) -> T {
    return m.schedule_lag ? lagged : T(schedule[k]);
  };
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const auto& s = samples[k];
    if (m.schedule_lag) {
      const T* tau = p + m.ScheduleLagOffset();
      lagged = s.segment_start
                   ? model::effects::Lag::Apply<T>(nullptr, tau, s, lag_state, T(schedule[k]))
                   : model::effects::Lag::Advance(schedule_lag_steps.At(*tau, s.dt), s, lag_state, T(schedule[k]));
    }
    T force;
    if (base) {
      force = T(base[k]);
    } else {
      const double z = m.scaling.ToScaled(s.x);
      const T* c = p;
      if (m.scheduled) {
        const T w = (schedule_at(k) - m.schedule_low) / (m.schedule_high - m.schedule_low);
        for (int j = 0; j <= d; ++j) coefficients[static_cast<std::size_t>(j)] = p[j] + (p[d + 1 + j] - p[j]) * w;
        c = coefficients.data();
      }
      force = c[d];
      for (int j = d - 1; j >= 0; --j) force = force * z + c[j];
    }
    for (Active& a : ordered) {
      if constexpr (kSparse) {
        if (a.sparse) {
          // The additive term on its own Jet, then the chain rule into force.
          const auto add = [&](auto* q, auto* local_state, int seeded) {
            using L = std::remove_pointer_t<decltype(q)>;
            const L term = model::effects::VisitEffect(a.kind, [&](auto effect) -> L {
              using E = decltype(effect);
              if constexpr (model::effects::IsIntegrated<E>()) {
                return IntegrateOverSample<E>(a.settings.data(), q, s, local_state, L(0));
              } else {
                return E::template Apply<L>(a.settings.data(), q, s, local_state, L(0));
              }
            });
            force.a += term.a;
            for (int j = 0; j < seeded; ++j) {
              const int seed = a.seeds[static_cast<std::size_t>(j)];
              if (seed >= 0) {
                force.v[seed] += term.v[j];
              } else if (seed == internal::kGeneralSeed) {
                force.v += term.v[j] * p[a.offset + j].v;
              }
            }
            return term;
          };
          if (!a.scheduled) {
            add(a.local.data(), a.local_state.data(), a.count);
            continue;
          }
          if constexpr (kScheduledSparse) {
            const T w = (schedule_at(k) - a.low) / (a.high - a.low);
            const int slot = 2 * a.count;  // tau_s's seed, with a lagged input
            ScheduledLocal local_w(w.a);
            if (tau_seed >= 0) local_w.v[slot] = w.v[tau_seed];  // dw/dtau_s
            for (int j = 0; j < a.count; ++j) {
              const std::size_t low = static_cast<std::size_t>(j), high = low + static_cast<std::size_t>(a.count);
              a.at_local[low] = a.ends[low] + (a.ends[high] - a.ends[low]) * local_w;
            }
            const ScheduledLocal term = add(a.at_local.data(), a.scheduled_state.data(), slot);
            if (tau_seed >= 0) force.v[tau_seed] += term.v[slot];
            continue;
          }
        }
      }
      const T* q = p + a.offset;
      if (a.scheduled) {
        const T w = (schedule_at(k) - a.low) / (a.high - a.low);
        for (int j = 0; j < a.count; ++j) a.at[static_cast<std::size_t>(j)] = q[j] + (q[a.count + j] - q[j]) * w;
        q = a.at.data();
      }
      force = model::effects::VisitEffect(a.kind, [&](auto effect) -> T {
        using E = decltype(effect);
        if constexpr (model::effects::IsIntegrated<E>()) {
          return IntegrateOverSample<E>(a.settings.data(), q, s, state.data() + a.state_offset, force);
        } else if constexpr (std::is_base_of_v<model::effects::Lag, E>) {
          // A scheduled lag's tau changes from sample to sample: no steps kept.
          if (s.segment_start || a.scheduled) {
            return E::template Apply<T>(a.settings.data(), q, s, state.data() + a.state_offset, force);
          }
          return E::Advance(a.lag_steps.At(q[0], s.dt), s, state.data() + a.state_offset, force);
        } else {
          return E::template Apply<T>(a.settings.data(), q, s, state.data() + a.state_offset, force);
        }
      });
    }
    sink(k, static_cast<const T&>(force));
  }
}

// out[k] = the law's force at samples[k] (N); see PredictEach.
template <typename T>
void Predict(const ModelStructure& m, const T* p, const std::vector<model::effects::Sample>& samples,
             T* out, const double* schedule = nullptr) {
  PredictEach(m, p, samples, schedule, [out](std::size_t k, const T& force) { out[k] = force; });
}

std::vector<double> PredictAll(const ModelStructure& m, const std::vector<double>& parameters,
                               const std::vector<model::effects::Sample>& samples, const double* schedule = nullptr);

}  // namespace qcar::fit
