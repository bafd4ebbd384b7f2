#pragma once
// The batched engine: many quarter cars integrated in lockstep, for sweeps.
//
// Layout. W sweep members ("lanes") are held as a structure of arrays: the
// batch state is one std::array<double, (4 + S) W> with component s of lane
// l at [s W + l] (S effect states), and every law coefficient, mass and
// static compression is an array over the lanes. The lanes have no
// dependence between them, so they run as SIMD vectors (sim/lane_vector.h
// LaneDouble; -O3 -march=native, plus AVX-512 for sim/batch.cc where the CPU
// has it: 8 lanes per instruction).
//
// One RK4. The step itself is sim/runge_kutta.h's RungeKuttaStepFrom,
// unchanged: it runs on a std::array of 4 + S lane vectors, one vector
// register's lanes at a time (kLaneGroup, sim/lane_vector.h: 8 with AVX-512,
// 4 with AVX2; BatchQuarterCarWithEffects::StepObserved), its loops over
// "the N state components" unrolled over the lane vectors, which stay in
// registers through the whole step, and the system is the right-hand side
// of those lanes, inlined. The road enters as a height and a slope per lane per stage
// (LaneRoadPoints<W>), tabulated outside the step loop; members that share a
// road share its evaluations, also across batches (RunBatches tabulates a
// road that several batches drive over once, for the whole run).
//
// Same numbers as the scalar path. Each lane performs exactly the operations
// of QuarterCar (sim/quarter_car.h) in the same order: the same Horner
// recurrences (a degree-4 law is c0 + q (c1 + q (c2 + q (c3 + q c4))) in both),
// the same contact rule and the same linear continuation, written once as
// scalar functions (QuarterCar::ContactFromLaw, ForceLaw::LinearContinuation)
// and evaluated here for every lane followed by a per-lane select instead of a
// branch. GCC may fuse a * b + c into one FMA (it does by default, also in ISO
// mode), and it fuses the lane loops here as it fuses the scalar code, so the
// states agree bitwise with GCC 12 here; the metrics are accumulated by one
// lane-templated observer for both paths (LaneMetricsObserver<W>, sim/
// metrics.h; the scalar path is its W = 1). tests/sweep/batch_test.cc checks
// bitwise agreement, or within 1e-12 relative (the standard) should
// another compiler fuse differently.
//
// Degrees. A law's degree is a template parameter of its Horner loop (0..10),
// chosen once per law evaluation by a switch on the batch's degree, so every
// degree the fits produce runs fully unrolled. Lanes of one batch may differ
// in degree (the shorter laws are padded with zero coefficients, which leaves
// a finite result unchanged), but the sweep groups members by degree anyway.
//
// Effects. Every batch runs on BatchQuarterCarWithEffects below (the bare
// engine IntegrateBatchFixedStep and the sweep runner RunBatches alike):
// members whose laws carry effects (version-2 models) in batches of their
// own (one structure of effect chains per batch, so each chain runs
// lane-wise, and a state sized to the chains' effect states), the others
// with empty chains and 4 states; BatchQuarterCar holds the mechanics (laws,
// masses, contact). Empty chains and chains of lag and Dahl hysteresis (the
// stateful effects `qcar identify` finds) take the lane-vector step above,
// the chains' lengths compiled in so that every state index is known; the
// effects' own simulator forms run on the vector type, so each lane still
// performs the scalar path's operations. Other chains (memoryless effects,
// joint laws, a schedule's clock) run lane-wise through
// LawEffectLanes::Force, with the RK step over the whole batch state.
//
// No allocation and no virtual call happens per step (one call through a
// pointer to the step compiled for the batch's chains). The metrics of a
// batch are one LaneMetricsObserver<W> (sim/metrics.h), fed with each step's
// start and the forces of the step's first stage (RungeKuttaStepFrom: the RK4
// step reuses that derivative, so observing costs no extra law evaluation),
// in blocks of LaneMetricsObserver<W>::kMaxBlock steps.

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "model/force_law.h"
#include "sim/lane_vector.h"
#include "sim/metrics.h"
#include "sim/quarter_car.h"
#include "sim/quarter_car_effects.h"
#include "sim/road.h"
#include "sim/runge_kutta.h"

namespace qcar::sim {

// Lanes per batch (see the layout note above; measured in bench_batch).
inline constexpr int kBatchLanes = 16;

template <int W>
using Lanes = std::array<double, W>;
// Component s of lane l at [s W + l] (s as in StateIndex).
template <int W>
using BatchState = std::array<double, 4 * W>;

// One force law per lane, coefficients by power then lane.
template <int W>
struct BatchLaw {
  alignas(64) double c[model::kMaxLawDegree + 1][W] = {};
  int degree = 0;
  bool linear = false;  // some lane continues linearly outside its domain
  // The kLinear rule per lane; lanes without it hold an unbounded domain, so
  // that their select never fires.
  alignas(64) double lower[W], upper[W], value_lower[W], slope_lower[W], value_upper[W], slope_upper[W];

  BatchLaw() {
    for (int l = 0; l < W; ++l) {
      lower[l] = -std::numeric_limits<double>::infinity();
      upper[l] = std::numeric_limits<double>::infinity();
      value_lower[l] = slope_lower[l] = value_upper[l] = slope_upper[l] = 0.0;
    }
  }

  void Set(int lane, const model::ForceLaw& law) {
    for (int k = 0; k <= model::kMaxLawDegree; ++k) c[k][lane] = law.coefficients()[static_cast<std::size_t>(k)];
    degree = std::max(degree, law.degree());
    if (law.extrapolation() == model::Extrapolation::kLinear) {
      linear = true;
      lower[lane] = law.lower();
      upper[lane] = law.upper();
      value_lower[lane] = law.value_at_lower();
      slope_lower[lane] = law.slope_at_lower();
      value_upper[lane] = law.value_at_upper();
      slope_upper[lane] = law.slope_at_upper();
    }
  }

  // F at q for the lanes [l, l + G) held in a lane vector T of G lanes
  // (sim/lane_vector.h): operator()'s arithmetic in registers.
  template <typename T>
  T At(int l, const T& q) const {
    T out;
    WithDegree([&](auto d) { out = HornerAt<decltype(d)::value>(l, q); });
    return linear ? ContinuedAt(l, q, out) : out;
  }

  // out[l] = F_l(q[l]) for every lane, as ForceLaw::operator() computes it.
  void operator()(const double* q, double* out) const {
    WithDegree([&](auto d) {
      for (int l = 0; l < W; ++l) out[l] = HornerAt<decltype(d)::value>(l, q[l]);
    });
    if (linear) {
      for (int l = 0; l < W; ++l) out[l] = ContinuedAt(l, q[l], out[l]);
    }
  }

 private:
  static_assert(model::kMaxLawDegree == 10, "extend the degree switch");
  // f(std::integral_constant<int, degree>{}): every degree unrolled.
  template <typename F>
  void WithDegree(F&& f) const {
    switch (degree) {
      case 0: f(std::integral_constant<int, 0>{}); break;
      case 1: f(std::integral_constant<int, 1>{}); break;
      case 2: f(std::integral_constant<int, 2>{}); break;
      case 3: f(std::integral_constant<int, 3>{}); break;
      case 4: f(std::integral_constant<int, 4>{}); break;
      case 5: f(std::integral_constant<int, 5>{}); break;
      case 6: f(std::integral_constant<int, 6>{}); break;
      case 7: f(std::integral_constant<int, 7>{}); break;
      case 8: f(std::integral_constant<int, 8>{}); break;
      case 9: f(std::integral_constant<int, 9>{}); break;
      default: f(std::integral_constant<int, 10>{}); break;
    }
  }
  template <int D, typename T>
  T HornerAt(int l, const T& q) const {
    T sum = LoadLanes<T>(c[D] + l);
    for (int k = D - 1; k >= 0; --k) sum = sum * q + LoadLanes<T>(c[k] + l);
    return sum;
  }
  // The kLinear rule's select (the polynomial's value `inside` within the domain).
  template <typename T>
  T ContinuedAt(int l, const T& q, const T& inside) const {
    const T low = LoadLanes<T>(lower + l), high = LoadLanes<T>(upper + l);
    const T below = model::ForceLaw::LinearContinuation(LoadLanes<T>(value_lower + l), LoadLanes<T>(slope_lower + l), q, low);
    const T above = model::ForceLaw::LinearContinuation(LoadLanes<T>(value_upper + l), LoadLanes<T>(slope_upper + l), q, high);
    return Where(q < low, below, Where(q > high, above, inside));
  }
};

// The law inputs and forces of every lane (the batched QuarterCarForces).
template <int W>
struct BatchForces {
  alignas(64) double spring_compression[W], damper_rate[W], tire_compression[W];
  alignas(64) double spring_force[W], damper_force[W], tire_force[W];

  QuarterCarForces Lane(int l) const {
    return {spring_compression[l], damper_rate[l], tire_compression[l],
            spring_force[l],       damper_force[l], tire_force[l]};
  }
};

// The mechanics of W quarter cars: their laws, masses, static compressions
// and the contact rule, lane-wise, for BatchQuarterCarWithEffects.
template <int W>
class BatchQuarterCar {
 public:
  // Lane l runs lanes[l]; lanes past lanes.size() repeat lanes[0] (their
  // results are not used). 1 <= lanes.size() <= W.
  explicit BatchQuarterCar(std::span<const QuarterCarParameters* const> lanes) {
    for (int l = 0; l < W; ++l) {
      const QuarterCarParameters& p = *lanes[static_cast<std::size_t>(l) < lanes.size() ? static_cast<std::size_t>(l) : 0];
      inverse_sprung_[l] = 1.0 / p.sprung_mass;
      inverse_unsprung_[l] = 1.0 / p.unsprung_mass;
      gravity_[l] = p.gravity;
      spring_static_[l] = p.spring_static_compression;
      tire_static_[l] = p.tire_static_compression;
      spring_.Set(l, p.spring);
      damper_.Set(l, p.damper);
      tire_.Set(l, p.tire);
    }
  }

  // The parts of a right-hand side (BatchQuarterCarWithEffects, whose state
  // has the four mechanical components first). The law inputs:
  template <std::size_t N>
  void Inputs(const std::array<double, N>& y, const Lanes<W>& road, double* z, double* zdot, double* e) const {
    for (int l = 0; l < W; ++l) {
      InputsAt(l, y[kSprungPosition * W + l], y[kSprungVelocity * W + l], y[kUnsprungPosition * W + l],
               y[kUnsprungVelocity * W + l], road[l], z[l], zdot[l], e[l]);
    }
  }
  // The same at lanes [l, l + G) held in a lane vector T (or lane l, T = double).
  template <typename T>
  void InputsAt(int l, const T& x_s, const T& v_s, const T& x_u, const T& v_u, const T& road, T& z, T& zdot,
                T& e) const {
    z = LoadLanes<T>(spring_static_ + l) + (x_u - x_s);
    zdot = v_u - v_s;
    e = LoadLanes<T>(tire_static_ + l) + (road - x_u);
  }
  // The polynomials:
  const BatchLaw<W>& spring() const { return spring_; }
  const BatchLaw<W>& damper() const { return damper_; }
  const BatchLaw<W>& tire() const { return tire_; }
  // With f's law forces (the tire's before the contact rule): the contact
  // rule into f.tire_force, and the mechanical derivatives.
  // (Through local copies, so that the lane loops vectorize whether or not
  // the compiler can tell y, f and dydt apart.)
  template <std::size_t N>
  void Accelerations(const std::array<double, N>& y, BatchForces<W>& f, std::array<double, N>& dydt) const {
    alignas(64) double vs[W], vu[W], tire[W], as[W], au[W];
    for (int l = 0; l < W; ++l) {
      vs[l] = y[kSprungVelocity * W + l];
      vu[l] = y[kUnsprungVelocity * W + l];
      AccelerationsAt(l, f.tire_compression[l], f.spring_force[l], f.damper_force[l], f.tire_force[l], tire[l], as[l],
                      au[l]);
    }
    for (int l = 0; l < W; ++l) {
      f.tire_force[l] = tire[l];
      dydt[kSprungPosition * W + l] = vs[l];
      dydt[kSprungVelocity * W + l] = as[l];
      dydt[kUnsprungPosition * W + l] = vu[l];
      dydt[kUnsprungVelocity * W + l] = au[l];
    }
  }
  // The same at lanes [l, l + G) in a lane vector T (or lane l, T = double):
  // the contact force from the tire law's value, and the accelerations.
  template <typename T>
  void AccelerationsAt(int l, const T& tire_compression, const T& spring_force, const T& damper_force,
                       const T& tire_law_force, T& tire, T& a_s, T& a_u) const {
    tire = QuarterCar::ContactFromLaw(tire_compression, tire_law_force);
    const T suspension = spring_force + damper_force;
    a_s = suspension * LoadLanes<T>(inverse_sprung_ + l) - LoadLanes<T>(gravity_ + l);
    a_u = (tire - suspension) * LoadLanes<T>(inverse_unsprung_ + l) - LoadLanes<T>(gravity_ + l);
  }

 private:
  BatchLaw<W> spring_, damper_, tire_;
  alignas(64) double inverse_sprung_[W], inverse_unsprung_[W], gravity_[W], spring_static_[W], tire_static_[W];
};

// W quarter cars whose laws carry effects (sim/quarter_car_effects.h), as
// one system for RungeKuttaStep. The state holds every lane's EffectState,
// component s of lane l at [s W + l] (the four mechanical components first,
// as in BatchState, then the effect states). The lanes of one batch share
// the structure of their effect chains (RunBatches groups members by it), so
// each chain runs lane-wise (model::LawEffectLanes): one dispatch per effect
// for all lanes, and each lane through the same operations as the scalar
// QuarterCarWithEffects, so the lanes agree with Simulate. The polynomials,
// contact rule and mechanics are BatchQuarterCar's lane loops.
// The batch state holds the effect states the chains actually have, S of
// them (0 .. kMaxEffectStates; every lane of a batch has the same chains, so
// the same S): the RK combinations then run over 4 + S components per lane,
// not the scalar EffectState's 4 + kMaxEffectStates. The slots past S are
// zero in the scalar path and stay zero there, so a lane's numbers are the
// same either way.
inline constexpr int kEffectStateSize = 4 + kMaxEffectStates;
template <int W, int S = kMaxEffectStates>
using BatchEffectState = std::array<double, (4 + S) * W>;

// Every lane's road point at one stage (RoadPoint lane-wise): the stage
// input of the batched cars, whose tire's rate (tire effects) needs the
// road's slope.
template <int W>
struct LaneRoadPoints {
  alignas(64) Lanes<W> height;
  alignas(64) Lanes<W> slope;
};

// Whether two members' effect chains have the same structure (the same
// effect types in the same order on each law), so that they can share a batch.
inline bool SameEffectStructure(const EffectLaws& a, const EffectLaws& b) {
  return a.spring.lanes().SameStructure(b.spring.lanes()) && a.damper.lanes().SameStructure(b.damper.lanes()) &&
         a.tire.lanes().SameStructure(b.tire.lanes());
}

// The lane-vector step is compiled for chains of at most this many effect
// states together (the 10 structures of 0, 1 or 2 lag and Dahl states on
// the three laws: the bench's lag + Dahl, and what `qcar identify` usually
// finds); larger ones take the step over the whole batch state. Each
// structure is a large inlined function (sim/batch.cc compiles in 33 s with
// all 35 up to 4 states, and for minutes under the sanitizers).
inline constexpr int kMaxGroupStates = 2;

// G, the lane-vector width: a template parameter for the reason
// WkFilterLanes (sim/iso2631.h) gives.
template <int W, int S = kMaxEffectStates, int G = kLaneGroup<W>>
class BatchQuarterCarWithEffects {
  static_assert(0 <= S && S <= kMaxEffectStates);

 public:
  using StateType = BatchEffectState<W, S>;

  // Lane l runs lanes[l] with effects[l]; lanes past lanes.size() repeat
  // lane 0. 1 <= lanes.size() == effects.size() <= W; every effects[l] has
  // the structure of effects[0] (SameEffectStructure).
  BatchQuarterCarWithEffects(std::span<const QuarterCarParameters* const> lanes,
                             std::span<const EffectLaws* const> effects)
      : mechanics_(lanes) {
    cars_.reserve(W);
    for (int l = 0; l < W; ++l) {
      const std::size_t i = static_cast<std::size_t>(l) < lanes.size() ? static_cast<std::size_t>(l) : 0;
      const EffectLaws& e = *effects[i];
      if (!SameEffectStructure(e, *effects[0])) {
        throw std::invalid_argument("BatchQuarterCarWithEffects: lanes with different effect chains");
      }
      if (e.state_count() != S) throw std::invalid_argument("BatchQuarterCarWithEffects: not S effect states");
      cars_.emplace_back(*lanes[i], e);
      spring_.SetLane(l, e.spring.lanes());
      damper_.SetLane(l, e.damper.lanes());
      tire_.SetLane(l, e.tire.lanes());
    }
    spring_offset_ = effects[0]->spring_offset;
    damper_offset_ = effects[0]->damper_offset;
    tire_offset_ = effects[0]->tire_offset;
    // The group kernels take the laws' states one after the other from 4
    // (EffectLaws' layout), no clock.
    const int a = spring_.state_count(), b = damper_.state_count();
    if constexpr (S <= kMaxGroupStates) {
      if (spring_.RunsOnLaneVectors() && damper_.RunsOnLaneVectors() && tire_.RunsOnLaneVectors() &&
          a + b + tire_.state_count() == S && spring_offset_ == 4 && damper_offset_ == 4 + a &&
          tire_offset_ == 4 + a + b) {
        ChooseGroups<0, 0>(a, b);
      }
    }
  }

  // Lane l's state as the scalar path holds it (the slots past S zero), and back.
  static EffectState Gather(const StateType& y, int l) {
    EffectState out{};
    for (int s = 0; s < 4 + S; ++s) {
      out[static_cast<std::size_t>(s)] = y[static_cast<std::size_t>(s * W + l)];
    }
    return out;
  }
  static void Scatter(StateType& y, int l, const EffectState& lane) {
    for (int s = 0; s < 4 + S; ++s) {
      y[static_cast<std::size_t>(s * W + l)] = lane[static_cast<std::size_t>(s)];
    }
  }

  // dy/dt of every lane and the law inputs and forces there, lane l on
  // road point (road.height[l], road.slope[l]): QuarterCarWithEffects::
  // Derivative lane-wise.
  void Derivative(const StateType& y, const LaneRoadPoints<W>& road, StateType& dydt, BatchForces<W>& f) const {
    if (derivative_on_groups_ != nullptr) {
      (this->*derivative_on_groups_)(y, road, dydt, f);
      return;
    }
    alignas(64) double polynomial[W], displacement[W], zero[W], tire_rate[W];
    mechanics_.Inputs(y, road.height, f.spring_compression, f.damper_rate, f.tire_compression);
    for (int i = 4 * W; i < (4 + S) * W; ++i) dydt[static_cast<std::size_t>(i)] = 0.0;
    for (int l = 0; l < W; ++l) {
      displacement[l] = y[kUnsprungPosition * W + l] - y[kSprungPosition * W + l];
      tire_rate[l] = road.slope[l] - y[kUnsprungVelocity * W + l];
      zero[l] = 0.0;
    }
    const double* state = y.data();
    double* d = dydt.data();
    mechanics_.spring()(f.spring_compression, polynomial);
    spring_.Force(polynomial, f.spring_compression, f.damper_rate, zero, state + spring_offset_ * W,
                  d + spring_offset_ * W, f.spring_force);
    mechanics_.damper()(f.damper_rate, polynomial);
    damper_.Force(polynomial, f.damper_rate, zero, displacement, state + damper_offset_ * W, d + damper_offset_ * W,
                  f.damper_force);
    mechanics_.tire()(f.tire_compression, polynomial);
    tire_.Force(polynomial, f.tire_compression, tire_rate, zero, state + tire_offset_ * W, d + tire_offset_ * W,
                f.tire_force);
    mechanics_.Accelerations(y, f, dydt);
  }

  using StepMethod = ClassicRk4;  // StepObserved's

  // Where StepObserved writes the sample at a step's start: W lanes at each
  // pointer (the state's x_s, x_u, the derivative's a_s, the law inputs and
  // the contact force).
  struct SampleSlots {
    double *x_s, *x_u, *a_s, *spring_compression, *damper_rate, *tire_compression, *tire_force;
  };
  // The sample of state y with derivative dydt and forces f, into `out`.
  static void WriteSample(const StateType& y, const StateType& dydt, const BatchForces<W>& f, const SampleSlots& out) {
    std::copy_n(&y[kSprungPosition * W], W, out.x_s);
    std::copy_n(&y[kUnsprungPosition * W], W, out.x_u);
    std::copy_n(&dydt[kSprungVelocity * W], W, out.a_s);
    std::copy_n(f.spring_compression, W, out.spring_compression);
    std::copy_n(f.damper_rate, W, out.damper_rate);
    std::copy_n(f.tire_compression, W, out.tire_compression);
    std::copy_n(f.tire_force, W, out.tire_force);
  }

  // One step of StepMethod of every lane from y, stage i's road at
  // stage_inputs[i], writing the step's start sample to `out`: lane vector by
  // lane vector for chains of lag and Dahl (on_lane_vectors()), each group's
  // state in registers through the step; else Derivative and
  // RungeKuttaStepFrom on the whole batch state.
  void StepObserved(StateType& y, const LaneRoadPoints<W>* stage_inputs, double h, const SampleSlots& out) const {
    if (step_on_groups_ != nullptr) {
      (this->*step_on_groups_)(y, stage_inputs, h, out);
      return;
    }
    StateType derivative;
    BatchForces<W> f;
    Derivative(y, stage_inputs[0], derivative, f);
    WriteSample(y, derivative, f, out);
    RungeKuttaStepFrom<StepMethod>(*this, stage_inputs, h, y, derivative);
  }

  void operator()(const StateType& y, const LaneRoadPoints<W>& road, StateType& dydt) const {
    BatchForces<W> unused;
    Derivative(y, road, dydt, unused);
  }

  // Whether Derivative and StepObserved run lane vector by lane vector
  // (every chain of lag and Dahl hysteresis only, no joint term, at most
  // kMaxGroupStates effect states).
  bool on_lane_vectors() const { return derivative_on_groups_ != nullptr; }

  // Lane l's own system (for the step across a road's jump).
  const QuarterCarWithEffects& lane(int l) const { return cars_[static_cast<std::size_t>(l)]; }

  // Every lane at its static equilibrium with its effects at rest.
  StateType InitialState() const {
    StateType y{};
    for (int l = 0; l < W; ++l) Scatter(y, l, cars_[static_cast<std::size_t>(l)].InitialState());
    return y;
  }

 private:
  // Chains that run on lane vectors (lag, Dahl hysteresis: one state per
  // effect) are run a lane vector of G lanes at a time, with the chains'
  // lengths A (spring), B (damper), C (tire) as template parameters, so that
  // every state index is known at compile time and the G lanes' whole state
  // stays in registers: through the right-hand side, and through the whole
  // RK step (StepOnGroups, RungeKuttaStepFrom on lane vectors), which
  // otherwise spends its time moving the (4 + S) W doubles of each stage
  // through memory. Each lane performs the scalar path's operations; where
  // that path passes a value through memory, KeepUnfused keeps a product
  // from being fused into the next addition.
  static constexpr int kGroup = G;
  using GroupDouble = LaneDouble<kGroup>;
  using GroupState = std::array<GroupDouble, 4 + S>;
  struct GroupRoad {
    GroupDouble height, slope;
  };
  // The law inputs and forces of a group (BatchForces' fields).
  struct GroupForces {
    GroupDouble spring_compression, damper_rate, tire_compression, spring_force, damper_force, tire_force;
  };

  // dy/dt of lanes [g, g + kGroup) and their law inputs and forces.
  template <int A, int B, int C>
  void GroupDerivative(int g, const GroupState& y, const GroupRoad& road, GroupState& dydt, GroupForces& f) const {
    static_assert(A + B + C == S);
    using V = GroupDouble;
    const V x_s = y[kSprungPosition], v_s = y[kSprungVelocity], x_u = y[kUnsprungPosition];
    const V v_u = y[kUnsprungVelocity];
    mechanics_.InputsAt(g, x_s, v_s, x_u, v_u, road.height, f.spring_compression, f.damper_rate, f.tire_compression);
    const V displacement = x_u - x_s, tire_rate = road.slope - v_u;
    const V zero(0.0);  // the input a law does not read (Force's zero lanes)
    const V* z = y.data() + 4;
    V* dz = dydt.data() + 4;
    f.spring_force = spring_.template ForceOnGroup<A>(g, mechanics_.spring().At(g, f.spring_compression),
                                                      f.spring_compression, f.damper_rate, zero, z, dz);
    f.damper_force = damper_.template ForceOnGroup<B>(g, mechanics_.damper().At(g, f.damper_rate), f.damper_rate,
                                                      zero, displacement, z + A, dz + A);
    const V tire_law = tire_.template ForceOnGroup<C>(g, mechanics_.tire().At(g, f.tire_compression),
                                                     f.tire_compression, tire_rate, zero, z + A + B, dz + A + B);
    dydt[kSprungPosition] = v_s;
    dydt[kUnsprungPosition] = v_u;
    mechanics_.AccelerationsAt(g, f.tire_compression, f.spring_force, f.damper_force, tire_law, f.tire_force,
                               dydt[kSprungVelocity], dydt[kUnsprungVelocity]);
  }

  // Derivative lane vector by lane vector (the chains of lag and Dahl only).
  template <int A, int B, int C>
  [[gnu::flatten]] void DerivativeOnGroups(const StateType& y, const LaneRoadPoints<W>& road, StateType& dydt,
                                           BatchForces<W>& f) const {
    for (int g = 0; g < W; g += kGroup) {
      GroupState yg, dg;
      GroupForces fg;
      LoadGroup(y, g, yg);
      const GroupRoad at{GroupDouble::Load(road.height.data() + g), GroupDouble::Load(road.slope.data() + g)};
      GroupDerivative<A, B, C>(g, yg, at, dg, fg);
      StoreGroup(dg, g, dydt);
      StoreForces(fg, g, f);
    }
  }

  static void LoadGroup(const StateType& y, int g, GroupState& out) {
    for (int s = 0; s < 4 + S; ++s) out[static_cast<std::size_t>(s)] = GroupDouble::Load(y.data() + s * W + g);
  }
  static void StoreGroup(const GroupState& in, int g, StateType& y) {
    for (int s = 0; s < 4 + S; ++s) GroupDouble::Store(y.data() + s * W + g, in[static_cast<std::size_t>(s)]);
  }
  static void StoreForces(const GroupForces& in, int g, BatchForces<W>& f) {
    GroupDouble::Store(f.spring_compression + g, in.spring_compression);
    GroupDouble::Store(f.damper_rate + g, in.damper_rate);
    GroupDouble::Store(f.tire_compression + g, in.tire_compression);
    GroupDouble::Store(f.spring_force + g, in.spring_force);
    GroupDouble::Store(f.damper_force + g, in.damper_force);
    GroupDouble::Store(f.tire_force + g, in.tire_force);
  }

  template <int A, int B, int C>
  [[gnu::flatten]] void StepOnGroups(StateType& y, const LaneRoadPoints<W>* stage_inputs, double h,
                                     const SampleSlots& out) const {
    using V = GroupDouble;
    constexpr int kStages = StepMethod::kStages;
    for (int g = 0; g < W; g += kGroup) {
      GroupState yg, first;
      LoadGroup(y, g, yg);
      GroupRoad road[kStages];
      for (int i = 0; i < kStages; ++i) {
        road[i] = {V::Load(stage_inputs[i].height.data() + g), V::Load(stage_inputs[i].slope.data() + g)};
      }
      GroupForces f;
      GroupDerivative<A, B, C>(g, yg, road[0], first, f);
      V::Store(out.x_s + g, yg[kSprungPosition]);
      V::Store(out.x_u + g, yg[kUnsprungPosition]);
      V::Store(out.a_s + g, first[kSprungVelocity]);
      V::Store(out.spring_compression + g, f.spring_compression);
      V::Store(out.damper_rate + g, f.damper_rate);
      V::Store(out.tire_compression + g, f.tire_compression);
      V::Store(out.tire_force + g, f.tire_force);
      const auto system = [&](const GroupState& x, const GroupRoad& r, GroupState& dx) {
        GroupForces unused;
        GroupDerivative<A, B, C>(g, x, r, dx, unused);
      };
      RungeKuttaStepFrom<StepMethod>(system, road, h, yg, first);
      StoreGroup(yg, g, y);
    }
  }

  using DerivativeOnGroupsFunction = void (BatchQuarterCarWithEffects::*)(const StateType&, const LaneRoadPoints<W>&,
                                                                          StateType&, BatchForces<W>&) const;
  using StepOnGroupsFunction = void (BatchQuarterCarWithEffects::*)(StateType&, const LaneRoadPoints<W>*, double,
                                                                    const SampleSlots&) const;
  // The instantiations for chains of A, B and S - A - B effects.
  template <int A, int B>
  void ChooseGroups(int a, int b) {
    if constexpr (A <= S && B <= S - A) {
      if (a == A && b == B) {
        derivative_on_groups_ = &BatchQuarterCarWithEffects::DerivativeOnGroups<A, B, S - A - B>;
        step_on_groups_ = &BatchQuarterCarWithEffects::StepOnGroups<A, B, S - A - B>;
        return;
      }
      if constexpr (B < S - A) {
        ChooseGroups<A, B + 1>(a, b);
      } else {
        ChooseGroups<A + 1, 0>(a, b);
      }
    }
  }

  BatchQuarterCar<W> mechanics_;
  model::LawEffectLanes<W> spring_, damper_, tire_;
  int spring_offset_ = 4, damper_offset_ = 4, tire_offset_ = 4;
  // Set for chains of lag and Dahl only (on_lane_vectors()).
  DerivativeOnGroupsFunction derivative_on_groups_ = nullptr;
  StepOnGroupsFunction step_on_groups_ = nullptr;
  std::vector<QuarterCarWithEffects> cars_;  // built once per batch, not per step
};

// Lane l of a batch state (its mechanical components), and back.
template <int W, std::size_t N>
State LaneState(const std::array<double, N>& y, int l) {
  static_assert(N >= 4 * W);
  return {y[static_cast<std::size_t>(l)], y[static_cast<std::size_t>(W + l)], y[static_cast<std::size_t>(2 * W + l)],
          y[static_cast<std::size_t>(3 * W + l)]};
}
template <int W, std::size_t N>
void SetLaneState(std::array<double, N>& y, int l, const State& s) {
  for (int i = 0; i < 4; ++i) y[static_cast<std::size_t>(i * W + l)] = s[static_cast<std::size_t>(i)];
}

// The bare engine: the batched IntegrateFixedStep (sim/simulator.h), every
// lane over the same road function, evaluated at the stage times exactly as
// the scalar loop does, with classic RK4 and kBatchLanes lanes (lanes[l] in
// lane l; at most kBatchLanes) and the integration alone (no observers), on
// BatchQuarterCarWithEffects with empty chains; what the benchmark drives.
// Returns y(t0 + steps h). It lives in sim/batch.cc, the one translation unit
// built with AVX-512 where the CPU has it (sim/CMakeLists.txt), so callers
// get the wide kernel whatever their own flags. `road` is called once per
// distinct stage time and shared by all lanes.
BatchState<kBatchLanes> IntegrateBatchFixedStep(std::span<const QuarterCarParameters* const> lanes,
                                                const std::function<double(double)>& road, double t0, double h,
                                                std::int64_t steps, const BatchState<kBatchLanes>& y0);

// One sweep member for the metrics runner.
struct BatchRun {
  const QuarterCarParameters* parameters = nullptr;  // static compressions filled in
  double static_tire_force = 0.0;                    // N, the equilibrium's
  const Road* road = nullptr;                        // members may share one
  double h = 0.0;                                    // s, the step actually taken
  std::int64_t steps = 0;                            // t_end = steps h (as Simulate)
  double t_end = 0.0;                                // s
  double divergence_limit = 10.0;                    // m
  // The laws' effects (QuarterCarSetup::effects); null or empty: none. Members
  // with effects are batched apart, by the structure of their chains.
  const EffectLaws* effects = nullptr;
};

struct BatchResult {
  bool ok = false;
  std::string error;  // why not ok: divergence, or a domain excursion under kError
  Metrics metrics;
  std::vector<DomainExcursion> domains;
  std::vector<std::string> warnings;  // from the run itself (not the setup's)
  // The state at t_end when ok: the four mechanical states, then the effect
  // states (zeros without effects).
  EffectState final_state{};
};

// Runs the members with the same metrics, divergence test and messages as
// Simulate (without the step-doubling error estimate and the time series),
// results[i] for runs[i]. Members are grouped by (h, steps), by law
// degrees and by the structure of their laws' effect chains
// (BatchRun::effects), cut into batches of kBatchLanes, and the batches are
// spread over `threads` threads (0: all hardware threads). `done(first, count)` is called
// (from a worker thread, serialized) after each batch with the indices that
// batch finished; results of those indices are final then.
void RunBatches(std::span<const BatchRun> runs, std::span<BatchResult> results, int threads,
                const std::function<void(std::span<const std::size_t>)>& done = {});

// Runs task(i) for i in [0, count) on `threads` threads (0: all hardware
// threads), each thread taking the next unclaimed index.
void ParallelFor(std::size_t count, int threads, const std::function<void(std::size_t)>& task);

// The number of threads `threads` means (0: std::thread::hardware_concurrency()).
int ResolveThreads(int threads);

}  // namespace qcar::sim
