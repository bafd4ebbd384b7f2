#pragma once
// The effects of a component model (model/effects/*.h) as the simulator runs
// them: a fixed-size chain evaluated on the per-step path without allocation
// or virtual calls, through the effect headers themselves (their Apply for a
// memoryless term, their Sim* functions for a stateful one), so each effect's
// force has one definition for the fit and for the simulator.
//
// Coordinates. The effects were fitted in the law file's own coordinates
// (its input sense, SI, rig scale). The simulator holds the law in
// compression coordinates at vehicle scale (model/force_law.h):
//   P_veh(q) = a s P_rig(s q / b),   s = -1 for an extension-positive file, else +1,
// with a, b the force and input scales of the vehicle mapping. The chain is
// therefore run in the file's coordinates and mapped back the same way:
//   x_rig = s q / b, rate_rig = s qdot / b, motion_rig = s v / b,
//   displacement_rig = s d / b,  F_veh = a s chain(P_rig(x_rig), ...).
// Under the damper flip F_c(q) = -F_ext(-q) every input, rate and
// displacement changes sign and so does the force; the internal states (the
// lag's F, Dahl's z) are held in the file's sign and scale, so their ODEs are
// literally those the fit used.
//
// Stages (model/effects/effect.h): the chain is sorted by stage once, when it
// is built (stable within a stage), so additive terms, then the lag, then
// drift, then lift_off (last) apply in the fixed order whatever order the
// file lists them in.

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "model/component_model.h"
#include "model/effects/registry.h"
#include "model/error.h"
#include "model/force_law.h"
#include "model/joint_law.h"

namespace qcar::model {

inline constexpr int kMaxLawEffects = 6;
inline constexpr int kMaxEffectValues = 4;  // parameters or settings per effect

// Where the law's input and its motion are at one instant, compression
// coordinates, vehicle scale, SI.
struct LawMotion {
  double q = 0;             // the law's input
  double rate = 0;          // dq/dt: springs, tires; a damper's d(zdot)/dt (LawEffects::Acceleration)
  double displacement = 0;  // the component's compression from static (dampers)
  double schedule = 0;      // the scheduling input (SI) of a scheduled law; unused otherwise
};

struct LawEffect {
  int type = -1;         // registry index (model/effects/registry.h)
  int state_offset = 0;  // first of its states in the law's state block
  // At the rest value s0 of the scheduling input for a scheduled effect
  // (p(s) = parameters + slopes (s - s0)); slopes are 0 for a plain one.
  std::array<double, kMaxEffectValues> parameters{};
  std::array<double, kMaxEffectValues> slopes{};
  std::array<double, kMaxEffectValues> settings{};
};

// One effect of a chain as the chain functions below see it: its type, its
// settings, its parameters (of the scalar T the chain runs on) and where its
// states sit.
template <typename T>
struct EffectLink {
  int type;
  int state_offset;
  const double* settings;
  const T* parameters;
};

// The force of a chain of `count` effects (already in stage order), link(i)
// giving the i-th as an EffectLink<T>, applied to `force` at sample `s`:
// memoryless effects through their Apply, stateful ones through their
// simulator form, reading `state` and writing the states' time derivatives
// to `derivative`. The one definition of how a chain combines, shared by
// component laws in the quarter car (LawEffects) and by system models
// (sim/oscillator.h), on doubles or on automatic-differentiation scalars.
// One link of a chain, effect E, on `force` at sample `s`: a memoryless
// effect through its Apply; a stateful one through its simulator form,
// reading its states `z` and writing their time derivatives to `dz`. The one
// rule of how an effect acts in a simulated chain (EffectChainForce below,
// and the lane-wise chains of LawEffectLanes).
template <typename E, typename T, typename S>
inline T EffectLinkForce(const double* settings, const T* parameters, const effects::BasicSample<S>& s, const T* z,
                         T* dz, const T& force) {
  if constexpr (E::kStateSize == 0) {
    return E::template Apply<T>(settings, parameters, s, nullptr, force);
  } else {
    E::SimDerivative(settings, parameters, z, s, force, dz);
    return E::SimForce(settings, parameters, z, s, force);
  }
}

template <typename T, typename S, typename LinkAt>
T EffectChainForce(int count, const LinkAt& link, const effects::BasicSample<S>& s, const T* state,
                   T* derivative, T force) {
  for (int i = 0; i < count; ++i) {
    const EffectLink<T> e = link(i);
    force = effects::VisitEffect(e.type, [&](auto x) -> T {
      using E = decltype(x);
      return EffectLinkForce<E>(e.settings, e.parameters, s, state + e.state_offset, derivative + e.state_offset,
                                force);
    });
  }
  return force;
}

// The same chain at rest: every stateful effect at its rest state (written to
// rest_state), the memoryless ones applied as they are.
template <typename T, typename S, typename LinkAt>
T EffectChainRest(int count, const LinkAt& link, const effects::BasicSample<S>& s, T* rest_state, T force) {
  for (int i = 0; i < count; ++i) {
    const EffectLink<T> e = link(i);
    force = effects::VisitEffect(e.type, [&](auto x) -> T {
      using E = decltype(x);
      if constexpr (E::kStateSize == 0) {
        return E::template Apply<T>(e.settings, e.parameters, s, nullptr, force);
      } else {
        T* z = rest_state + e.state_offset;
        E::SimRest(e.settings, e.parameters, force, z);
        return E::SimForce(e.settings, e.parameters, static_cast<const T*>(z), s, force);
      }
    });
  }
  return force;
}

// The sample a chain sees, in its file's coordinates, for a law at input q
// with rate `rate` (springs, tires; a damper's is the relative acceleration,
// read only by an acceleration term) and compression from static
// `displacement` (dampers), k = s / b (see above). t = 0: drift runs as at
// the start of the test record (the simulator has no test time). S: double,
// or a vector of lanes (LawEffectLanes::ForceOnGroup), whose sample leaves
// motion_previous (a double) unset: the simulator forms never read it.
template <typename S>
effects::BasicSample<S> FileSampleOf(const S& k, bool velocity_input, const S& q, const S& rate,
                                     const S& displacement) {
  effects::BasicSample<S> s;
  s.t = 0;
  s.segment_start = false;
  s.x = k * q;
  if (velocity_input) {
    s.rate = k * rate;
    s.motion = s.x;
    s.displacement = k * displacement;
  } else {
    s.rate = k * rate;
    s.motion = s.rate;
    s.displacement = s.x;
  }
  if constexpr (std::is_same_v<S, double>) s.motion_previous = s.motion;
  return s;
}
inline effects::Sample FileSample(double k, bool velocity_input, double q, double rate, double displacement) {
  return FileSampleOf<double>(k, velocity_input, q, rate, displacement);
}

// The effects whose simulator form is plain arithmetic on any scalar and
// that have no settings (lag, Dahl hysteresis): they run on lane vectors
// (LawEffectLanes::ForceOnGroup).
template <typename E>
inline constexpr bool kRunsOnLaneVectors =
    std::is_same_v<E, effects::Lag> || std::is_same_v<E, effects::Hysteresis>;  // (LawEffectLanes::Link: these two)

// W chains of one structure (the same effect types in the same order, so the
// same state offsets) with their own parameters, settings, signs and scales:
// the chains of W sweep members' laws side by side, lane l's values at [l].
// Force runs every lane through the same per-lane operations as W = 1, which
// is what LawEffects::Force (the scalar path) runs, so a lane's force does
// not depend on W; with every effect's step branch-free (lag, Dahl, Bouc-Wen
// at nu = 1) the lane loops vectorize.
template <int W>
class LawEffectLanes {
 public:
  LawEffectLanes() {
    for (int l = 0; l < W; ++l) to_file_[l] = from_file_[l] = input_to_file_[l] = 1.0;
  }

  // Lane l runs `chain` (a LawEffectLanes<1>); every lane must share the
  // structure of lane 0 (SameStructure).
  template <int V>
  void SetLane(int l, const LawEffectLanes<V>& chain, int from = 0) {
    count_ = chain.count_;
    velocity_input_ = chain.velocity_input_;
    for (int i = 0; i < kMaxLawEffects; ++i) {
      type_[i] = chain.type_[i];
      offset_[i] = chain.offset_[i];
      for (int k = 0; k < kMaxEffectValues; ++k) {
        settings_[i][k][l] = chain.settings_[i][k][from];
        parameters_[i][k][l] = chain.parameters_[i][k][from];
      }
    }
    to_file_[l] = chain.to_file_[from];
    from_file_[l] = chain.from_file_[from];
    input_to_file_[l] = chain.input_to_file_[from];
    joint_[l] = chain.joint_[from];
    has_joint_ = chain.has_joint_;
  }

  // Lane l's sign s and scales a (force), b (input) (see above).
  void SetScales(int l, double sign, double force_scale, double input_scale) {
    to_file_[l] = sign / force_scale;
    from_file_[l] = force_scale * sign;
    input_to_file_[l] = sign / input_scale;
  }

  // Whether `other` has the same effects in the same order (lanes of one
  // batch must).
  template <int V>
  bool SameStructure(const LawEffectLanes<V>& other) const {
    if (count_ != other.count_ || velocity_input_ != other.velocity_input_ || has_joint_ != other.has_joint_) {
      return false;
    }
    for (int i = 0; i < count_; ++i) {
      if (type_[i] != other.type_[i]) return false;
    }
    return true;
  }

  // out[l] = the force of lane l's law (vehicle scale, compression
  // coordinates) given the polynomial's value there, at input q[l], its rate
  // rate[l] (springs, tires) and the component's compression from static
  // displacement[l] (dampers). `state` and `derivative` address the law's
  // first effect state: state j of lane l at [j W + l].
  void Force(const double* polynomial, const double* q, const double* rate, const double* displacement,
             const double* state, double* derivative, double* out) const {
    if (count_ == 0 && !has_joint_) {  // no effect: the polynomial itself, not mapped there and back
      for (int l = 0; l < W; ++l) out[l] = polynomial[l];
      return;
    }
    alignas(64) double force[W];
    for (int l = 0; l < W; ++l) force[l] = polynomial[l] * to_file_[l];
    if (has_joint_) {  // an additive term in the file's coordinates, before the chain
      for (int l = 0; l < W; ++l) {
        const effects::Sample s = FileSample(input_to_file_[l], velocity_input_, q[l], rate[l], displacement[l]);
        force[l] += joint_[l](s.displacement, s.motion);
      }
    }
    for (int i = 0; i < count_; ++i) {
      effects::VisitEffect(type_[i], [&](auto e) {
        using E = decltype(e);
        constexpr int kStates = E::kStateSize > 0 ? E::kStateSize : 1;
        const double* z_in = state + offset_[i] * W;
        double* dz_out = derivative + offset_[i] * W;
        for (int l = 0; l < W; ++l) {
          double settings[kMaxEffectValues], parameters[kMaxEffectValues], z[kStates], dz[kStates];
          for (int k = 0; k < kMaxEffectValues; ++k) {
            settings[k] = settings_[i][k][l];
            parameters[k] = parameters_[i][k][l];
          }
          for (int j = 0; j < kStates; ++j) z[j] = E::kStateSize > 0 ? z_in[j * W + l] : 0.0;
          const effects::Sample s =
              FileSample(input_to_file_[l], velocity_input_, q[l], rate[l], displacement[l]);
          force[l] = EffectLinkForce<E>(settings, parameters, s, z, dz, force[l]);
          if constexpr (E::kStateSize > 0) {
            for (int j = 0; j < E::kStateSize; ++j) dz_out[j * W + l] = dz[j];
          }
        }
      });
    }
    for (int l = 0; l < W; ++l) out[l] = force[l] * from_file_[l];
  }

  // Whether ForceOnGroup runs this chain: no joint term and only effects
  // that run on lane vectors (kRunsOnLaneVectors).
  bool RunsOnLaneVectors() const {
    if (has_joint_) return false;
    for (int i = 0; i < count_; ++i) {
      if (!effects::VisitEffect(type_[i], [](auto e) { return kRunsOnLaneVectors<decltype(e)>; })) return false;
    }
    return true;
  }

  // Force for a chain that RunsOnLaneVectors, for the lanes [g, g + G) held
  // in a lane vector V of G doubles (sim/lane_vector.h: Load, arithmetic,
  // abs, KeepUnfused), its K effects (one state each, as lag and Dahl
  // hysteresis have) known at compile time: z[i] and dz[i] are effect i's
  // state and its derivative, so that a caller holding its lanes' whole
  // state in registers keeps it there. The same operations per lane as
  // Force, with one dispatch per effect for all G lanes. Where Force passes
  // a value from one loop to the next (the force into the chain, from one
  // link to the next, out of the chain) the compiler cannot fuse a product
  // into the next addition, and a fused multiply-add would round
  // differently; KeepUnfused keeps those boundaries here.
  template <int K, typename V>
  V ForceOnGroup(int g, const V& polynomial, const V& q, const V& rate, const V& displacement, const V* z,
                 V* dz) const {
    if constexpr (K == 0) {
      return polynomial;
    } else {
      V force = polynomial * V::Load(to_file_ + g);
      V::KeepUnfused(force);
      const effects::BasicSample<V> s =
          FileSampleOf<V>(V::Load(input_to_file_ + g), velocity_input_, q, rate, displacement);
      [&]<int... I>(std::integer_sequence<int, I...>) {
        (Link<I>(g, s, z, dz, force), ...);
      }(std::make_integer_sequence<int, K>{});
      V f = force * V::Load(from_file_ + g);
      V::KeepUnfused(f);
      return f;
    }
  }

  // The effect states the chain holds.
  int state_count() const {
    int n = 0;
    for (int i = 0; i < count_; ++i) n += effects::VisitEffect(type_[i], [](auto e) { return decltype(e)::kStateSize; });
    return n;
  }

 private:
  // Link I of ForceOnGroup: force becomes effect I's output. The chain
  // RunsOnLaneVectors, so the link is a lag or a Dahl term (kRunsOnLaneVectors).
  template <int I, typename V>
  void Link(int g, const effects::BasicSample<V>& s, const V* z, V* dz, V& force) const {
    static_assert([]<std::size_t... J>(std::index_sequence<J...>) {
      return (int{kRunsOnLaneVectors<std::tuple_element_t<J, effects::EffectTypes>>} + ...) == 2;
    }(std::make_index_sequence<effects::kEffectCount>{}), "Link chooses between lag and Dahl only");
    if (type_[I] == effects::EffectIndex<effects::Lag>()) {
      LinkOf<effects::Lag>(I, g, s, z, dz, force);
    } else {
      LinkOf<effects::Hysteresis>(I, g, s, z, dz, force);
    }
  }
  template <typename E, typename V>
  void LinkOf(int i, int g, const effects::BasicSample<V>& s, const V* z, V* dz, V& force) const {
    static_assert(kRunsOnLaneVectors<E> && E::kStateSize == 1);
    V parameters[kMaxEffectValues], state[1] = {z[i]}, rate[1];
    for (int p = 0; p < kMaxEffectValues; ++p) parameters[p] = V::Load(parameters_[i][p] + g);
    force = EffectLinkForce<E>(nullptr, parameters, s, state, rate, force);  // (no settings)
    V::KeepUnfused(force);
    V::KeepUnfused(rate[0]);
    dz[i] = rate[0];
  }

  template <int V>
  friend class LawEffectLanes;
  friend class LawEffects;

  int count_ = 0;
  int type_[kMaxLawEffects] = {};
  int offset_[kMaxLawEffects] = {};
  bool velocity_input_ = false;
  alignas(64) double settings_[kMaxLawEffects][kMaxEffectValues][W] = {};
  alignas(64) double parameters_[kMaxLawEffects][kMaxEffectValues][W] = {};
  // F_file = s F_veh / a, F_veh = a s F_file and k = s / b per lane, as
  // factors: no division on the per-step path.
  alignas(64) double to_file_[W], from_file_[W], input_to_file_[W];
  // The joint term of each lane's law (model/joint_law.h), if any lane has one.
  JointTerm joint_[W];
  bool has_joint_ = false;
};

class LawEffects {
 public:
  LawEffects() = default;

  // The chain of `terms` (from `file`) for a law whose input is a velocity
  // (dampers) or a length, with sign s and scales a, b as above. rate_known:
  // whether the law's input rate is available to the integrator (the
  // quarter car knows all three: the tire's from the road's slope,
  // sim/quarter_car_effects.h). Throws
  // InputError naming the file and the field for what cannot be simulated:
  // a scheduled effect without a schedule (below), an acceleration term the
  // quarter car cannot make explicit (Acceleration below), an effect needing
  // the rate where it is unknown, more than kMaxLawEffects effects.
  // A scheduled term (EffectTerm::scheduled) needs `schedule_at_rest`, the
  // value s0 of its scheduling input at rest (SI): its parameters are held
  // at p(s0) for statics and moved to p(s) by Force at LawMotion::schedule.
  // Without it a scheduled term is refused: it is never run with its
  // intercepts as if they were the law.
  // `polynomial_slope`: a scheduled polynomial's dF/ds (model/vehicle.h,
  // law_slope; vehicle scale, compression coordinates, with the run's
  // extrapolation policy); Force then adds (s - s0) dF/ds(q) to the
  // polynomial's value, which the caller gives at s0. It needs
  // `schedule_at_rest` like a scheduled effect (refused naming
  // coefficient_schedule without it).
  static LawEffects Build(const std::vector<EffectTerm>& terms, const std::string& file, bool velocity_input,
                          bool rate_known, double sign, double force_scale, double input_scale,
                          std::optional<double> schedule_at_rest = std::nullopt,
                          const std::optional<ForceLaw>& polynomial_slope = std::nullopt) {
    LawEffects out;
    out.velocity_input_ = velocity_input;
    if (polynomial_slope) {
      if (!schedule_at_rest) {
        throw InputError(file, 0, "coefficient_schedule",
                         "the law's polynomial is scheduled (its coefficients depend on the model's scheduling "
                         "input), and this run has no schedule for it (qcar sim --schedule)");
      }
      out.polynomial_slope_ = *polynomial_slope;
      out.polynomial_scheduled_ = out.scheduled_ = true;
      out.schedule_at_rest_ = *schedule_at_rest;
    }
    if (terms.size() > static_cast<std::size_t>(kMaxLawEffects)) {
      throw InputError(file, 0, "effects",
                       "qcar sim runs at most " + std::to_string(kMaxLawEffects) + " effects per law");
    }
    std::vector<StagedEffect> staged;
    for (std::size_t i = 0; i < terms.size(); ++i) {
      const EffectTerm& term = terms[i];
      const std::string field = "effects[" + std::to_string(i) + "]";
      const auto index = effects::FindEffectType(term.type);
      if (!index) throw InputError(file, 0, field + ".type", "unknown effect type '" + term.type + "'");
      if (term.scheduled() && !schedule_at_rest) {
        throw InputError(file, 0, field + ".schedule",
                         "the " + term.type + " effect is scheduled (its parameters depend on the model's "
                         "scheduling input), and this run has no schedule for it (qcar sim --schedule)");
      }
      if (term.parameters.size() > kMaxEffectValues || term.settings.size() > kMaxEffectValues) {
        throw InputError(file, 0, field, "too many parameters for the simulator");
      }
      const bool needs_rate = NeedsRate(term.type, velocity_input);
      out.reads_rate_ = out.reads_rate_ || needs_rate;
      if (needs_rate && !rate_known) {
        throw InputError(file, 0, field + ".type",
                         term.type + " needs the rate of the law's input, which this simulation does not have "
                                     "for this component");
      }
      LawEffect e;
      e.type = *index;
      std::copy(term.parameters.begin(), term.parameters.end(), e.parameters.begin());
      if (term.scheduled()) {
        out.scheduled_ = true;
        std::copy(term.slopes.begin(), term.slopes.end(), e.slopes.begin());
        for (std::size_t k = 0; k < term.slopes.size(); ++k) e.parameters[k] += e.slopes[k] * *schedule_at_rest;
        out.schedule_at_rest_ = *schedule_at_rest;
      }
      std::copy(term.settings.begin(), term.settings.end(), e.settings.begin());
      const int stage = static_cast<int>(effects::EffectStage(*index));
      staged.push_back({stage, static_cast<int>(i), e});
    }
    std::stable_sort(staged.begin(), staged.end(), [](const auto& l, const auto& r) { return l.stage < r.stage; });
    if (velocity_input) out.ClassifyAcceleration(terms, file, staged);
    LawEffectLanes<1>& lane = out.lane_;
    lane.velocity_input_ = velocity_input;
    lane.SetScales(0, sign, force_scale, input_scale);
    for (const auto& [stage, term, e] : staged) {
      LawEffect placed = e;
      placed.state_offset = out.state_count_;
      out.state_count_ += effects::VisitEffect(e.type, [](auto x) { return decltype(x)::kStateSize; });
      const int i = out.count_++;
      out.effects_[static_cast<std::size_t>(i)] = placed;
      lane.type_[i] = placed.type;
      lane.offset_[i] = placed.state_offset;
      for (int k = 0; k < kMaxEffectValues; ++k) {
        lane.settings_[i][k][0] = placed.settings[static_cast<std::size_t>(k)];
        lane.parameters_[i][k][0] = placed.parameters[static_cast<std::size_t>(k)];
      }
    }
    lane.count_ = out.count_;
    return out;
  }

  // Adds a joint law (model/joint_law.h) of the same file, run in the file's
  // coordinates like the effects, under the run's extrapolation policy.
  // Throws InputError (file, joint field) for what the simulator cannot run:
  // an acceleration regressor.
  void SetJoint(const JointLaw& law, const std::string& file, Extrapolation policy) {
    lane_.joint_[0] = JointTerm(law, file, policy);
    lane_.has_joint_ = true;
    for (const JointRegressor& r : law.regressors) {
      if (!velocity_input_ && r.role == "velocity") reads_rate_ = true;
    }
  }
  bool has_joint() const { return lane_.has_joint_; }
  // The factor k = s / b that takes the law's vehicle-scale input (and its
  // displacement, its rate) to the file's coordinates (see above).
  double input_to_file() const { return lane_.input_to_file_[0]; }
  const JointTerm& joint() const { return lane_.joint_[0]; }

  // Whether an effect of type `type` reads the rate of a law's input (of a
  // length input: a velocity input's rate would be an acceleration).
  static bool NeedsRate(const std::string& type, bool velocity_input) {
    return !velocity_input && (type == "rate_dependence" || type == "coulomb_friction" || type == "hysteresis" ||
                               type == "bouc_wen");
  }

  // An acceleration term: rate_dependence on a velocity input (a damper's),
  // c times the rate of the velocity, i.e. a force proportional to the
  // relative acceleration zddot = a_u - a_s (an inertance: the inertia of
  // moving parts or of fluid). The force depends on the accelerations the
  // force itself produces; the quarter car (sim/quarter_car_effects.h) runs
  // it explicitly in two cases:
  //   kLagged: a lag follows it in the chain. The law's force is then the
  //     lag's state F (explicit); only dF/dt = (F_in - F) / tau reads zddot,
  //     which the state (F included) gives at every RK stage.
  //   kInertance: only additive effects and drifts follow it, so the force
  //     is F0 + b zddot, affine in zddot with b = Inertance(s) (a drift, run
  //     at t = 0, scales b with the rest): b moves into a 2x2 mass matrix
  //     [[m_s + b, -b], [-b, m_u + b]] solved per stage.
  // Anything else (a bound effect after it with no lag between) is refused
  // by Build, naming the file and the effect.
  enum class Acceleration { kNone, kLagged, kInertance };
  Acceleration acceleration() const { return acceleration_; }
  // The file's field of the (first) acceleration term, e.g. "effects[2]".
  const std::string& acceleration_field() const { return acceleration_field_; }
  // b (kg, vehicle scale, compression coordinates) at scheduling input s:
  // the sum of the acceleration terms' c(s) times a / b_in, and for
  // kInertance times the factor of the drifts after them as the chain runs
  // them (at t = 0). The sense cancels: the flip changes the sign of both
  // the rate and the force.
  double Inertance(double s) const {
    double c = 0, scale = 1;
    for (int i = 0; i < count_; ++i) {
      const LawEffect& e = effects_[static_cast<std::size_t>(i)];
      const bool drift = e.type == DriftType() && acceleration_ == Acceleration::kInertance;
      if (e.type != RateDependenceType() && !drift) continue;
      const double* p = e.parameters.data();
      std::array<double, kMaxEffectValues> at_s;  // a scheduled effect's parameters at s
      if (scheduled_) {
        for (int k = 0; k < kMaxEffectValues; ++k) at_s[k] = e.parameters[k] + e.slopes[k] * (s - schedule_at_rest_);
        p = at_s.data();
      }
      if (drift) {
        scale = effects::Drift::Apply<double, double>(e.settings.data(), p, ToSample(LawMotion{}), nullptr, scale);
      } else {
        c += p[0];
      }
    }
    return c * scale * lane_.from_file_[0] * lane_.input_to_file_[0];
  }
  // Whether some effect of the chain reads LawMotion::rate.
  bool reads_rate() const { return reads_rate_; }

  int count() const { return count_; }
  int state_count() const { return state_count_; }
  // No effect and fixed coefficients: the polynomial alone.
  bool empty() const { return count_ == 0 && !polynomial_scheduled_ && !lane_.has_joint_; }
  const LawEffect& effect(int i) const { return effects_[static_cast<std::size_t>(i)]; }

  // The force at `m` given the polynomial's value there (vehicle scale,
  // compression coordinates): runs the chain on `state` (the law's block of
  // effect states) and writes the states' time derivatives to `derivative`.
  // The same as LawEffectLanes at one lane (lanes(), which the batched
  // engine replicates).
  // A scheduled law runs a copy of its chain with the parameters at
  // m.schedule, p(s) = p(s0) + slope (s - s0), on its polynomial at
  // m.schedule (F(q, s0) + (s - s0) dF/ds(q) when that is scheduled).
  double Force(double polynomial, const LawMotion& m, const double* state, double* derivative) const {
    double out;
    if (!scheduled_) {
      lane_.Force(&polynomial, &m.q, &m.rate, &m.displacement, state, derivative, &out);
      return out;
    }
    LawEffectLanes<1> lane = lane_;
    const double shift = m.schedule - schedule_at_rest_;
    if (polynomial_scheduled_) polynomial += shift * polynomial_slope_(m.q);
    for (int i = 0; i < count_; ++i) {
      const LawEffect& e = effects_[static_cast<std::size_t>(i)];
      for (int k = 0; k < kMaxEffectValues; ++k) {
        lane.parameters_[i][k][0] = e.parameters[static_cast<std::size_t>(k)] + e.slopes[static_cast<std::size_t>(k)] * shift;
      }
    }
    lane.Force(&polynomial, &m.q, &m.rate, &m.displacement, state, derivative, &out);
    return out;
  }
  bool scheduled() const { return scheduled_; }
  const LawEffectLanes<1>& lanes() const { return lane_; }

  // The force at rest at input q (rate 0, displacement 0, drift as at the
  // start of the test, a scheduled law at s0) with every stateful effect at its rest state; writes
  // those rest states to `rest_state` when it is not null.
  double StaticForce(double polynomial, double q, double* rest_state = nullptr) const {
    LawMotion m;
    m.q = q;
    std::array<double, 2 * kMaxLawEffects> local{};
    if (count_ == 0 && !lane_.has_joint_) return polynomial;  // as Force
    const effects::Sample s = ToSample(m);
    const double start = polynomial * lane_.to_file_[0] + lane_.joint_[0](s.displacement, s.motion);
    const double f = EffectChainRest(count_, Link(), s, local.data(), start);
    if (rest_state) std::copy(local.begin(), local.begin() + state_count_, rest_state);
    return f * lane_.from_file_[0];
  }

 private:
  static int RateDependenceType() {
    static const int index = *effects::FindEffectType(effects::RateDependence::kType);
    return index;
  }
  static int DriftType() {
    static const int index = *effects::FindEffectType(effects::Drift::kType);
    return index;
  }

  // An effect of the chain being built: its stage, its index in the file's
  // `effects`, and the effect.
  struct StagedEffect {
    int stage;
    int term;
    LawEffect effect;
  };

  // Sets acceleration_ from the chain in stage order, or refuses a chain
  // whose acceleration term cannot be run explicitly.
  void ClassifyAcceleration(const std::vector<EffectTerm>& terms, const std::string& file,
                            const std::vector<StagedEffect>& staged) {
    std::size_t first = 0;
    while (first < staged.size() && staged[first].effect.type != RateDependenceType()) ++first;
    if (first == staged.size()) return;
    acceleration_field_ = "effects[" + std::to_string(staged[first].term) + "]";
    acceleration_ = Acceleration::kInertance;
    for (std::size_t k = first + 1; k < staged.size(); ++k) {
      const auto stage = static_cast<effects::Stage>(staged[k].stage);
      if (stage == effects::Stage::kFilter) {
        acceleration_ = Acceleration::kLagged;
        return;
      }
      // A drift scales F0 + b zddot as a whole: still affine in zddot.
      if (stage == effects::Stage::kScale && staged[k].effect.type == DriftType()) continue;
      if (stage != effects::Stage::kAdditive) {
        const int other = staged[k].term;
        throw InputError(file, 0, acceleration_field_ + ".type",
                         "rate_dependence on a velocity input is a force proportional to the relative "
                         "acceleration (an inertance), and it feeds effects[" + std::to_string(other) + "] (" +
                             terms[static_cast<std::size_t>(other)].type +
                             ") with no lag between: the force would depend nonlinearly on the accelerations it "
                             "causes (implicit equations of motion), which qcar sim does not solve; it runs an "
                             "inertance followed by additive effects and drift only, or by a lag");
      }
    }
  }

  effects::Sample ToSample(const LawMotion& m) const {
    return FileSample(lane_.input_to_file_[0], velocity_input_, m.q, m.rate, m.displacement);
  }

  struct LinkAt {
    const LawEffects* chain;
    EffectLink<double> operator()(int i) const {
      const LawEffect& e = chain->effects_[static_cast<std::size_t>(i)];
      return {e.type, e.state_offset, e.settings.data(), e.parameters.data()};
    }
  };
  LinkAt Link() const { return {this}; }

  std::array<LawEffect, kMaxLawEffects> effects_{};
  LawEffectLanes<1> lane_;  // the chain as Force runs it (a scheduled one at s0)
  ForceLaw polynomial_slope_;  // dF/ds of a scheduled polynomial
  bool polynomial_scheduled_ = false;
  bool scheduled_ = false;
  bool reads_rate_ = false;
  Acceleration acceleration_ = Acceleration::kNone;
  std::string acceleration_field_;
  double schedule_at_rest_ = 0;
  int count_ = 0;
  int state_count_ = 0;
  bool velocity_input_ = false;
};

}  // namespace qcar::model
