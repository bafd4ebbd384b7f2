// The batched engine against the scalar path: same final states and same
// metrics, bitwise, for members that exercise every branch the scalar code
// has (linear extrapolation on both sides, lift-off, steps, every degree 0..10)
// and for diverging members, whose errors must match Simulate's message.

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <tuple>
#include <sstream>
#include <random>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/batch.h"
#include "tests/sim/test_util.h"
#include "sim/batch_benchmark.h"
#include "sim/simulator.h"

namespace qcar::sim {
namespace {

using testing::Dahl;
using testing::Lag;
using testing::RateDependence;

constexpr int W = kBatchLanes;

QuarterCarSetup Light(model::Extrapolation extrapolation = model::Extrapolation::kPolynomial) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  return BuildQuarterCar(light, ModelKind::kNonlinear, extrapolation);
}

// Values compared, and how many of them were not bitwise equal.
int compared = 0, not_bitwise = 0;

// The standard: bitwise, or within 1e-12 relative. Non-bitwise
// agreements are counted and printed, and BitwiseSummary expects none with
// this compiler.
void ExpectSame(double a, double b, const std::string& what) {
  ++compared;
  if (std::memcmp(&a, &b, sizeof a) == 0) return;
  ++not_bitwise;
  std::printf("not bitwise: %s: %.17g vs %.17g\n", what.c_str(), a, b);
  EXPECT_LE(std::abs(a - b), 1e-12 * std::max(std::abs(a), std::abs(b))) << what << ": " << a << " vs " << b;
}

TEST(BatchLaw, EveryDegreeMatchesForceLawBitwise) {
  // A law of each degree 0..10 in lanes 0..10, random-ish coefficients, and
  // inputs inside and on both sides of a domain with linear continuation.
  std::vector<model::ForceLaw> laws;
  for (int d = 0; d <= model::kMaxLawDegree; ++d) {
    std::vector<double> c;
    for (int k = 0; k <= d; ++k) c.push_back(std::sin(1.0 + 3.7 * k + d) * std::pow(3.0, -k));
    model::ForceLaw law(c, -0.5, 0.75);
    law.set_extrapolation(d % 2 == 0 ? model::Extrapolation::kLinear : model::Extrapolation::kPolynomial);
    laws.push_back(law);
  }
  for (int d = 0; d <= model::kMaxLawDegree; ++d) {
    // 8 lanes: not the engine's instantiation (this file has its own flags).
    constexpr int L = 8;
    BatchLaw<L> batch;
    for (int l = 0; l < L; ++l) batch.Set(l, laws[static_cast<std::size_t>(d)]);
    ASSERT_EQ(batch.degree, d);
    for (double q : {-2.0, -0.5, -0.4999, 0.0, 0.3, 0.75, 0.7501, 3.0}) {
      double in[L], out[L];
      for (int l = 0; l < L; ++l) in[l] = q + 1e-3 * l;
      batch(in, out);
      for (int l = 0; l < L; ++l) {
        ExpectSame(out[l], laws[static_cast<std::size_t>(d)](in[l]),
                   "degree " + std::to_string(d) + " at q = " + std::to_string(in[l]));
      }
    }
  }
}

TEST(BatchEngine, FinalStatesMatchIntegrateFixedStepBitwise) {
  const bench::Workload w = bench::PaperWorkload(W + 3, 3000);  // a full batch and a partial one
  for (std::size_t b = 0; b < 2; ++b) {
    std::vector<const QuarterCarParameters*> lanes;
    for (std::size_t i = b * W; i < std::min(w.members.size(), (b + 1) * W); ++i) lanes.push_back(&w.members[i]);
    const BatchState<W> y = IntegrateBatchFixedStep(lanes, bench::SineRoad, 0.0, w.h, w.steps, {});
    for (std::size_t l = 0; l < lanes.size(); ++l) {
      const State scalar = IntegrateFixedStep<ClassicRk4>(QuarterCar(*lanes[l]), bench::SineRoad, 0.0, w.h, w.steps,
                                                          State{0, 0, 0, 0});
      const State lane = LaneState<W>(y, static_cast<int>(l));
      ASSERT_NE(scalar[0], 0.0);  // the car moved
      for (int s = 0; s < 4; ++s) ExpectSame(lane[s], scalar[s], "member " + std::to_string(l) + " component " + std::to_string(s));
    }
  }
}

// A sweep member and what Simulate says about it.
struct Member {
  QuarterCarSetup setup;
  std::shared_ptr<Road> road;
  SimulationOptions options;
};

BatchRun ToRun(const Member& m) {
  BatchRun run;
  run.parameters = &m.setup.parameters;
  run.static_tire_force = m.setup.equilibrium.tire_force;
  run.road = m.road.get();
  const StepGrid grid = ChooseStepGrid(m.options.t_end, m.options.dt);
  run.h = grid.h;
  run.steps = grid.steps;
  run.t_end = m.options.t_end;
  run.divergence_limit = m.options.divergence_limit;
  run.effects = &m.setup.effects;
  return run;
}

// A member run for its metrics only (no time series, no error estimate).
Member MetricsMember(QuarterCarSetup setup, std::shared_ptr<Road> road, double t_end, double dt) {
  Member m{std::move(setup), std::move(road), {}};
  m.options.t_end = t_end;
  m.options.dt = dt;
  m.options.keep_series = false;
  m.options.estimate_error = false;
  return m;
}

// Every member through RunBatches on `threads` threads, counting afresh.
std::vector<BatchResult> RunMembers(const std::vector<Member>& members, int threads) {
  compared = not_bitwise = 0;
  std::vector<BatchRun> runs;
  for (const Member& m : members) runs.push_back(ToRun(m));
  std::vector<BatchResult> results(runs.size());
  RunBatches(runs, results, threads);
  return results;
}

void ExpectSameMetrics(const Metrics& a, const Metrics& b, const std::string& who) {
  for (const MetricDefinition& d : MetricDefinitions()) {
    const auto va = d.value(a), vb = d.value(b);
    ASSERT_EQ(va.has_value(), vb.has_value()) << who << " " << d.key;
    if (va) ExpectSame(*va, *vb, who + " " + d.key);
  }
}

TEST(BatchRunner, MetricsMatchSimulateBitwiseAndDivergenceIsRecorded) {
  std::vector<Member> members;
  auto add = [&](QuarterCarSetup setup, const std::string& road, double t_end, double dt) {
    Member m{std::move(setup), std::make_shared<Road>(Road::Parse(road, t_end)), {}};
    m.options.t_end = t_end;
    m.options.dt = dt;
    m.options.keep_series = false;
    m.options.estimate_error = false;
    members.push_back(std::move(m));
  };
  // Shared roads and distinct ones, in one group (same h, steps, degrees).
  const std::shared_ptr<Road> shared = std::make_shared<Road>(Road::Parse("iso8608:class=D,speed=20,seed=3", 2.0));
  for (int i = 0; i < 20; ++i) {
    QuarterCarSetup s = Light(i % 3 == 0 ? model::Extrapolation::kLinear : model::Extrapolation::kPolynomial);
    s.parameters.sprung_mass *= 1.0 + 0.02 * i;  // equilibrium kept: starts slightly off, moves at once
    Member m{s, i % 2 == 0 ? shared : std::make_shared<Road>(Road::Parse("sine:amplitude=0.03,frequency=" +
                                                                          std::to_string(1 + i) , 2.0)), {}};
    m.options.t_end = 2.0;
    m.options.dt = 1e-3;
    m.options.keep_series = false;
    m.options.estimate_error = false;
    members.push_back(std::move(m));
  }
  // A violent bump: lift-off (the contact select), linear extrapolation far out.
  add(Light(model::Extrapolation::kLinear), "bump:height=0.12,length=0.5,speed=15", 1.0, 5e-4);
  add(Light(), "step:height=0.05,rise=0.05", 3.0, 1e-3);  // overshoot and settling time
  // Ideal steps at t > 0, batched with the 20 above (same h and steps): only
  // their lanes take the two-piece step across the jump, at different steps
  // (0.2345 s between grid points, 0.25 s on one).
  add(Light(), "step:height=0.05,start=0.2345", 2.0, 1e-3);
  add(Light(model::Extrapolation::kLinear), "step:height=0.04,start=0.25", 2.0, 1e-3);
  // Diverges: h = 0.1 s is far beyond RK4's stability limit for the 11 Hz
  // wheel hop (omega h = 7 against about 2.8).
  add(Light(), "sine:amplitude=0.01,frequency=1", 5.0, 0.1);
  // Stops at the first domain excursion under kError.
  add(Light(model::Extrapolation::kError), "bump:height=0.12,length=0.5,speed=15", 1.0, 5e-4);

  compared = not_bitwise = 0;
  std::vector<BatchRun> runs;
  for (const Member& m : members) runs.push_back(ToRun(m));
  std::vector<BatchResult> results(runs.size());
  std::vector<int> seen(runs.size(), 0);
  RunBatches(runs, results, 2, [&](std::span<const std::size_t> done) {
    for (std::size_t i : done) ++seen[i];
  });

  int failures = 0, lift_offs = 0;
  for (std::size_t i = 0; i < members.size(); ++i) {
    EXPECT_EQ(seen[i], 1) << "member " << i << " reported once";
    const std::string who = "member " + std::to_string(i);
    try {
      const SimulationSummary s = Simulate(members[i].setup, *members[i].road, members[i].options);
      ASSERT_TRUE(results[i].ok) << who << ": " << results[i].error;
      ExpectSameMetrics(results[i].metrics, s.metrics, who);
      ASSERT_EQ(results[i].domains.size(), s.domains.size());
      for (std::size_t d = 0; d < s.domains.size(); ++d) {
        ExpectSame(results[i].domains[d].time_outside, s.domains[d].time_outside, who + " domain time");
        ExpectSame(results[i].domains[d].max_value, s.domains[d].max_value, who + " domain max");
      }
      if (s.metrics.lift_off_events > 0) ++lift_offs;
    } catch (const model::InputError& e) {
      ++failures;
      std::printf("%s fails as expected: %s\n", who.c_str(), e.what());
      EXPECT_FALSE(results[i].ok) << who;
      EXPECT_EQ(results[i].error, e.what()) << who;
    }
  }
  EXPECT_EQ(failures, 2) << "the diverging member and the kError member";
  EXPECT_GE(lift_offs, 1) << "the bump should lift the wheel off";
  // With GCC 12 -O3 -march=native every value above agrees bitwise.
  EXPECT_GT(compared, 300);  // 22 finished members, every metric and domain
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values (all within 1e-12 relative)";
}

// Members whose laws carry effects (a lag, a Dahl hysteresis damper, both
// with tire damping, which reads the road's slope) run on the batched
// effects kernel, mixed in one RunBatches call with
// plain members, and agree with Simulate (metrics) and with the scalar
// QuarterCarWithEffects integration (final state, effect states included).
TEST(BatchRunner, MembersWithEffectsMatchSimulateBitwise) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  std::vector<Member> members;
  const std::shared_ptr<Road> shared = std::make_shared<Road>(Road::Parse("iso8608:class=C,speed=20,seed=5", 1.5));
  for (int i = 0; i < 21; ++i) {
    model::Vehicle v = light;
    v.sprung_mass *= 1.0 + 0.03 * i;
    switch (i % 4) {
      case 0: v.damper.effects = {Lag(0.004 + 0.001 * i)}; break;
      case 1: v.damper.effects = {Dahl(100 + 10 * i, 300)}; break;
      case 2:
        v.spring.effects = {Lag(0.01)};
        v.damper.effects = {Dahl(150, 400)};
        v.tire.effects = {RateDependence(150 + 10 * i)};
        break;
      default: break;  // no effects: empty chains and 4 states, batched apart
    }
    // Odd members on their own sine, but members 5 and 9 on an ideal step at
    // t > 0 (the two-piece step on the effects kernel).
    const std::string own = i == 5 || i == 9 ? "step:height=0.03,start=0.4567"
                                             : "sine:amplitude=0.02,frequency=" + std::to_string(1 + i % 5);
    members.push_back(MetricsMember(BuildQuarterCar(v, ModelKind::kNonlinear, model::Extrapolation::kLinear),
                                    i % 2 == 0 ? shared : std::make_shared<Road>(Road::Parse(own, 1.5)), 1.5, 1e-3));
  }
  const std::vector<BatchResult> results = RunMembers(members, 2);

  int with_effects = 0;
  for (std::size_t i = 0; i < members.size(); ++i) {
    const std::string who = "member " + std::to_string(i);
    const Member& m = members[i];
    const SimulationSummary s = Simulate(m.setup, *m.road, m.options);
    ASSERT_TRUE(results[i].ok) << who << ": " << results[i].error;
    ExpectSameMetrics(results[i].metrics, s.metrics, who);
    ASSERT_EQ(results[i].domains.size(), s.domains.size()) << who;
    if (!m.setup.effects.any()) continue;
    ++with_effects;
    // The scalar loop of Simulate, for the final state.
    const QuarterCarWithEffects car(m.setup.parameters, m.setup.effects);
    EffectState y = car.InitialState(), derivative;
    RoadPoint inputs[ClassicRk4::kStages];
    const BatchRun run = ToRun(m);
    const std::int64_t jump_step = JumpStep(*m.road, run.h, run.steps);
    for (std::int64_t n = 0; n < run.steps; ++n) {
      const double t = static_cast<double>(n) * run.h;
      if (n == jump_step) {
        StepAcrossJump<ClassicRk4>(car, *m.road, t, *m.road->jump_time(), static_cast<double>(n + 1) * run.h, y,
                                   derivative);
        continue;
      }
      for (int k = 0; k < ClassicRk4::kStages; ++k) inputs[k] = m.road->PointAt(t + ClassicRk4::C[k] * run.h);
      RungeKuttaStep<ClassicRk4>(car, inputs, run.h, y, derivative);
    }
    const int states = 4 + m.setup.effects.state_count();
    ASSERT_GT(states, 4);
    ASSERT_NE(y[4], 0.0) << who << ": the effect state moved";
    for (int c = 0; c < kEffectStateSize; ++c) {
      ExpectSame(results[i].final_state[static_cast<std::size_t>(c)], y[static_cast<std::size_t>(c)],
                 who + " final state " + std::to_string(c));
    }
  }
  EXPECT_EQ(with_effects, 16);
  EXPECT_GT(compared, 300);  // 21 members, every metric; 16 final states
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values (all within 1e-12 relative)";
}

// The right-hand side of a batch whose chains run on lane vectors
// (DerivativeOnGroups: lag and Dahl chains, inputs, polynomials and chains
// in registers) against QuarterCarWithEffects::Derivative lane by
// lane, at random states: every derivative component and every law input
// and force bitwise, under both extrapolation policies (the linear rule's
// lane select), velocities of both signs, law inputs beyond the domains; and
// a batch with tire damping (rate_dependence: the lane-wise Force path) the
// same way. The states come from a generator with a fixed seed.
TEST(BatchEffects, LaneVectorRightHandSideMatchesScalarDerivativeBitwise) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  std::mt19937 rng(20261224);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  compared = not_bitwise = 0;
  struct Chains {
    std::vector<model::EffectTerm> spring, damper, tire;
    bool on_lanes;
  };
  const std::vector<Chains> structures = {
      {{Lag(0.01)}, {Dahl(150, 400)}, {}, true},
      {{}, {Lag(0.004), Dahl(120, 600)}, {}, true},
      {{Lag(0.02)}, {Dahl(150, 400)}, {RateDependence(200)}, false},
  };
  for (const Chains& chains : structures) {
    for (const model::Extrapolation policy : {model::Extrapolation::kPolynomial, model::Extrapolation::kLinear}) {
      std::vector<QuarterCarSetup> setups;
      for (int l = 0; l < W; ++l) {
        model::Vehicle v = light;
        v.sprung_mass *= uniform(0.8, 1.3);
        v.spring.effects = chains.spring;
        v.damper.effects = chains.damper;
        v.tire.effects = chains.tire;
        for (std::vector<model::EffectTerm>* t : {&v.spring.effects, &v.damper.effects}) {
          for (model::EffectTerm& term : *t) {
            for (double& p : term.parameters) p *= uniform(0.5, 2.0);
          }
        }
        setups.push_back(BuildQuarterCar(v, ModelKind::kNonlinear, policy));
      }
      std::vector<const QuarterCarParameters*> parameters;
      std::vector<const EffectLaws*> effects;
      for (const QuarterCarSetup& s : setups) {
        parameters.push_back(&s.parameters);
        effects.push_back(&s.effects);
      }
      ASSERT_EQ(setups[0].effects.state_count(), 2);
      const BatchQuarterCarWithEffects<W, 2> car(parameters, effects);
      EXPECT_EQ(car.on_lane_vectors(), chains.on_lanes);
      for (int trial = 0; trial < 50; ++trial) {
        BatchEffectState<W, 2> y, dydt, rhs;
        LaneRoadPoints<W> road;
        for (int l = 0; l < W; ++l) {
          EffectState lane = car.lane(l).InitialState();
          lane[kSprungPosition] = uniform(-0.15, 0.15);  // beyond the laws' domains at times
          lane[kSprungVelocity] = uniform(-2, 2);
          lane[kUnsprungPosition] = uniform(-0.08, 0.08);
          lane[kUnsprungVelocity] = uniform(-3, 3);
          lane[4] += uniform(-300, 300);  // a lag's force or a Dahl z, then the second state
          lane[5] = uniform(-1, 1);
          BatchQuarterCarWithEffects<W, 2>::Scatter(y, l, lane);
          road.height[static_cast<std::size_t>(l)] = uniform(-0.05, 0.05);
          road.slope[static_cast<std::size_t>(l)] = uniform(-0.5, 0.5);
        }
        BatchForces<W> f;
        car.Derivative(y, road, dydt, f);
        car(y, road, rhs);
        for (int l = 0; l < W; ++l) {
          const std::string who = "trial " + std::to_string(trial) + " lane " + std::to_string(l);
          EffectState lane_dydt;
          const QuarterCarForces expected = car.lane(l).Derivative(BatchQuarterCarWithEffects<W, 2>::Gather(y, l),
                                                                   {road.height[static_cast<std::size_t>(l)],
                                                                    road.slope[static_cast<std::size_t>(l)]},
                                                                   lane_dydt);
          const EffectState got = BatchQuarterCarWithEffects<W, 2>::Gather(dydt, l);
          const EffectState got_rhs = BatchQuarterCarWithEffects<W, 2>::Gather(rhs, l);
          for (int c = 0; c < 6; ++c) {
            ExpectSame(got[static_cast<std::size_t>(c)], lane_dydt[static_cast<std::size_t>(c)],
                       who + " dydt " + std::to_string(c));
            ExpectSame(got_rhs[static_cast<std::size_t>(c)], lane_dydt[static_cast<std::size_t>(c)],
                       who + " operator() " + std::to_string(c));
          }
          const QuarterCarForces lane_forces = f.Lane(l);
          ExpectSame(lane_forces.spring_compression, expected.spring_compression, who + " spring compression");
          ExpectSame(lane_forces.damper_rate, expected.damper_rate, who + " damper rate");
          ExpectSame(lane_forces.tire_compression, expected.tire_compression, who + " tire compression");
          ExpectSame(lane_forces.spring_force, expected.spring_force, who + " spring force");
          ExpectSame(lane_forces.damper_force, expected.damper_force, who + " damper force");
          ExpectSame(lane_forces.tire_force, expected.tire_force, who + " tire force");
        }
      }
    }
  }
  std::printf("%d values compared, %d not bitwise\n", compared, not_bitwise);
  EXPECT_EQ(compared, 3 * 2 * 50 * W * 18);
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values";
}

// Every structure of lag and Dahl chains (A, B, C effects on spring, damper
// and tire, A + B + C = S <= 4 states, each chain alternating the two kinds,
// starting with either; the lane-vector kernel is compiled for S <= 2, the
// others take the whole-state step): a few steps of StepObserved against
// QuarterCarWithEffects stepped by RungeKuttaStep lane by lane,
// and the sample at each step's start against the scalar derivative there,
// bitwise, at random states, parameters and stage roads (a generator with a
// fixed seed).
template <int S>
void CheckEveryStructureOfSize(std::mt19937& rng, int& structures, int& on_groups) {
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  using Car = BatchQuarterCarWithEffects<W, S>;
  for (int a = 0; a <= S; ++a) {
    for (int b = 0; a + b <= S; ++b) {
      for (const bool lag_first : {true, false}) {
        const int counts[3] = {a, b, S - a - b};
        std::vector<QuarterCarSetup> setups;
        for (int l = 0; l < W; ++l) {
          model::Vehicle v = light;
          v.sprung_mass *= uniform(0.8, 1.3);
          std::vector<model::EffectTerm>* chains[3] = {&v.spring.effects, &v.damper.effects, &v.tire.effects};
          for (int law = 0; law < 3; ++law) {
            for (int i = 0; i < counts[law]; ++i) {
              chains[law]->push_back((i % 2 == 0) == lag_first ? Lag(uniform(0.003, 0.03))
                                                               : Dahl(uniform(50, 300), uniform(100, 800)));
            }
          }
          setups.push_back(BuildQuarterCar(v, ModelKind::kNonlinear,
                                           l % 2 ? model::Extrapolation::kLinear : model::Extrapolation::kPolynomial));
        }
        std::vector<const QuarterCarParameters*> parameters;
        std::vector<const EffectLaws*> effects;
        for (const QuarterCarSetup& setup : setups) {
          parameters.push_back(&setup.parameters);
          effects.push_back(&setup.effects);
        }
        ASSERT_EQ(setups[0].effects.state_count(), S);
        const Car car(parameters, effects);
        // The larger structures take the whole-state step: checked the same way.
        ASSERT_EQ(car.on_lane_vectors(), S <= kMaxGroupStates) << a << " " << b << " " << S - a - b;
        ++structures;
        if (car.on_lane_vectors()) ++on_groups;
        typename Car::StateType y{};
        std::array<EffectState, W> lanes;
        for (int l = 0; l < W; ++l) {
          EffectState& lane = lanes[static_cast<std::size_t>(l)];
          lane = car.lane(l).InitialState();
          lane[kSprungPosition] = uniform(-0.15, 0.15);
          lane[kSprungVelocity] = uniform(-2, 2);
          lane[kUnsprungPosition] = uniform(-0.08, 0.08);
          lane[kUnsprungVelocity] = uniform(-3, 3);
          for (int s = 4; s < 4 + S; ++s) lane[static_cast<std::size_t>(s)] += uniform(-0.5, 0.5);
          Car::Scatter(y, l, lane);
        }
        const std::string who = "chains " + std::to_string(a) + "/" + std::to_string(b) + "/" +
                                std::to_string(S - a - b) + (lag_first ? " lag first" : " Dahl first");
        for (int step = 0; step < 4; ++step) {
          LaneRoadPoints<W> stages[ClassicRk4::kStages];
          for (LaneRoadPoints<W>& stage : stages) {
            for (int l = 0; l < W; ++l) {
              stage.height[static_cast<std::size_t>(l)] = uniform(-0.05, 0.05);
              stage.slope[static_cast<std::size_t>(l)] = uniform(-0.5, 0.5);
            }
          }
          alignas(64) double x_s[W], x_u[W], a_s[W], spring_compression[W], damper_rate[W], tire_compression[W],
              tire_force[W];
          car.StepObserved(y, stages, 1e-3,
                           {x_s, x_u, a_s, spring_compression, damper_rate, tire_compression, tire_force});
          for (int l = 0; l < W; ++l) {
            const std::string at = who + " step " + std::to_string(step) + " lane " + std::to_string(l);
            EffectState& lane = lanes[static_cast<std::size_t>(l)];
            RoadPoint points[ClassicRk4::kStages];
            for (int i = 0; i < ClassicRk4::kStages; ++i) {
              points[i] = {stages[i].height[static_cast<std::size_t>(l)], stages[i].slope[static_cast<std::size_t>(l)]};
            }
            EffectState start_dydt;
            const QuarterCarForces start = car.lane(l).Derivative(lane, points[0], start_dydt);
            ExpectSame(x_s[l], lane[kSprungPosition], at + " x_s");
            ExpectSame(x_u[l], lane[kUnsprungPosition], at + " x_u");
            ExpectSame(a_s[l], start_dydt[kSprungVelocity], at + " a_s");
            ExpectSame(spring_compression[l], start.spring_compression, at + " spring compression");
            ExpectSame(damper_rate[l], start.damper_rate, at + " damper rate");
            ExpectSame(tire_compression[l], start.tire_compression, at + " tire compression");
            ExpectSame(tire_force[l], start.tire_force, at + " tire force");
            EffectState unused;
            RungeKuttaStep<ClassicRk4>(car.lane(l), points, 1e-3, lane, unused);
            const EffectState got = Car::Gather(y, l);
            for (int c = 0; c < 4 + S; ++c) {
              ExpectSame(got[static_cast<std::size_t>(c)], lane[static_cast<std::size_t>(c)],
                         at + " state " + std::to_string(c));
            }
          }
        }
      }
    }
  }
}

TEST(BatchEffects, EveryLaneVectorChainStructureStepsAsTheScalarPath) {
  std::mt19937 rng(20261225);
  compared = not_bitwise = 0;
  int structures = 0, on_groups = 0;
  CheckEveryStructureOfSize<0>(rng, structures, on_groups);
  CheckEveryStructureOfSize<1>(rng, structures, on_groups);
  CheckEveryStructureOfSize<2>(rng, structures, on_groups);
  CheckEveryStructureOfSize<3>(rng, structures, on_groups);
  CheckEveryStructureOfSize<4>(rng, structures, on_groups);
  static_assert(kMaxEffectStates == 4 && kMaxGroupStates == 2, "check the larger structures too");
  std::printf("%d structures (%d on the lane-vector step), %d values compared, %d not bitwise\n", structures,
              on_groups, compared, not_bitwise);
  EXPECT_EQ(structures, 2 * (1 + 3 + 6 + 10 + 15));
  EXPECT_EQ(on_groups, 2 * (1 + 3 + 6));
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values";
}

// The lane-wise metrics (LaneMetricsObserver<16>, lane-wise effect chains)
// against the width-1 instantiation Simulate runs, on random members: a
// generator (fixed seed, so the protocol is fixed before any result is seen)
// draws masses, a per-law extrapolation policy, effect chains of several
// structures with random parameters, and roads of every kind with random
// parameters, all run in one RunBatches call (so batches mix roads, policies
// and, within a structure, effect parameters). Tolerance: bitwise, or 1e-12
// relative (ExpectSame) should the compiler fuse a * b + c differently in
// the two instantiations; with GCC 12 here every value is bitwise equal.
TEST(BatchRunner, RandomMembersLaneMetricsEqualWidthOneMetrics) {
  std::mt19937_64 random(20261215);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(random); };
  auto pick = [&](int n) { return static_cast<int>(std::uniform_int_distribution<int>(0, n - 1)(random)); };
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const model::Extrapolation policies[] = {model::Extrapolation::kPolynomial, model::Extrapolation::kLinear,
                                           model::Extrapolation::kError};
  constexpr double kTEnd = 1.2, kDt = 5e-4;
  std::vector<Member> members;
  for (int i = 0; i < 72; ++i) {
    model::Vehicle v = light;
    v.sprung_mass *= uniform(0.7, 1.5);
    v.unsprung_mass *= uniform(0.7, 1.4);
    switch (pick(5)) {
      case 0: v.spring.effects = {Lag(uniform(0.003, 0.03))}; break;
      case 1: v.damper.effects = {Dahl(uniform(50, 300), uniform(100, 800))}; break;
      case 2:
        v.spring.effects = {Lag(uniform(0.003, 0.03))};
        v.damper.effects = {Dahl(uniform(50, 300), uniform(100, 800))};
        break;
      case 3: v.damper.effects = {Lag(uniform(0.002, 0.01)), Dahl(uniform(50, 300), uniform(100, 800))}; break;
      default: break;
    }
    QuarterCarSetup setup = BuildQuarterCar(v, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
    // Each law its own policy (each domain monitor must follow its own law's).
    setup.parameters.spring.set_extrapolation(policies[pick(3)]);
    setup.parameters.damper.set_extrapolation(policies[pick(3)]);
    setup.parameters.tire.set_extrapolation(policies[pick(3)]);
    std::string road;
    switch (pick(4)) {
      case 0: road = "sine:amplitude=" + std::to_string(uniform(0.005, 0.04)) + ",frequency=" + std::to_string(uniform(0.5, 15)); break;
      case 1:
        road = "bump:height=" + std::to_string(uniform(0.02, 0.14)) + ",length=" + std::to_string(uniform(0.3, 2.0)) +
               ",speed=" + std::to_string(uniform(5, 20));
        break;
      case 2: road = "iso8608:class=" + std::string(1, "BCDE"[pick(4)]) + ",speed=" + std::to_string(uniform(10, 30)) +
                     ",seed=" + std::to_string(pick(1000)); break;
      default: road = "step:height=" + std::to_string(uniform(0.01, 0.06)) + ",rise=" + std::to_string(uniform(0.01, 0.1)); break;
    }
    members.push_back(MetricsMember(std::move(setup), std::make_shared<Road>(Road::Parse(road, kTEnd)), kTEnd, kDt));
  }
  const std::vector<BatchResult> results = RunMembers(members, 1);
  int stopped = 0, lifted = 0, outside = 0, with_effects = 0;
  for (std::size_t i = 0; i < members.size(); ++i) {
    const std::string who = "member " + std::to_string(i) + " (" + members[i].road->spec() + ")";
    try {
      const SimulationSummary s = Simulate(members[i].setup, *members[i].road, members[i].options);
      ASSERT_TRUE(results[i].ok) << who << ": " << results[i].error;
      ExpectSameMetrics(results[i].metrics, s.metrics, who);
      ASSERT_EQ(results[i].domains.size(), s.domains.size()) << who;
      for (std::size_t d = 0; d < s.domains.size(); ++d) {
        const DomainExcursion &a = results[i].domains[d], &b = s.domains[d];
        EXPECT_EQ(a.component, b.component) << who;
        EXPECT_EQ(a.static_point_outside, b.static_point_outside) << who;
        for (auto [x, y, what] : {std::tuple{a.time_outside, b.time_outside, "time outside"},
                                  std::tuple{a.max_beyond, b.max_beyond, "max beyond"},
                                  std::tuple{a.first_time, b.first_time, "first time"},
                                  std::tuple{a.min_value, b.min_value, "min"}, std::tuple{a.max_value, b.max_value, "max"}}) {
          ExpectSame(x, y, who + " " + a.component + " " + what);
        }
        if (a.time_outside > 0) ++outside;
      }
      EXPECT_EQ(results[i].warnings, s.warnings) << who;
      if (s.metrics.lift_off_events > 0) ++lifted;
      if (members[i].setup.effects.any()) ++with_effects;
    } catch (const model::InputError& e) {
      ++stopped;
      EXPECT_FALSE(results[i].ok) << who;
      EXPECT_EQ(results[i].error, e.what()) << who;
    }
  }
  std::printf("%d members: %d stopped under 'error', %d lifted off, %d domain excursions, %d with effects; "
              "%d values compared, %d not bitwise\n",
              static_cast<int>(members.size()), stopped, lifted, outside, with_effects, compared, not_bitwise);
  // The draw must exercise what it is meant to (fixed seed: these hold by
  // construction of the sample, checked so that a change to the generator
  // cannot silently empty a branch).
  EXPECT_GE(stopped, 3);
  EXPECT_GE(lifted, 3);
  EXPECT_GE(outside, 3);
  EXPECT_GE(with_effects, 20);
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values (all within 1e-12 relative)";
}

// Each domain monitor follows its own law's policy: a damper whose policy
// is 'error' stops the run when the damper leaves its domain although the
// spring's policy is 'polynomial' (the monitors once all read the spring's).
TEST(DomainMonitor, EachLawStopsUnderItsOwnPolicy) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const Road road = Road::Parse("bump:height=0.12,length=0.5,speed=15", 1.0);
  QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const SimulationOptions options = MetricsMember(setup, nullptr, 1.0, 5e-4).options;
  const SimulationSummary free_run = Simulate(setup, road, options);
  ASSERT_EQ(free_run.domains.size(), 3u);
  ASSERT_EQ(free_run.domains[1].component, "damper");
  ASSERT_GT(free_run.domains[1].time_outside, 0.0) << "the bump must drive the damper out of its domain";
  const double first = free_run.domains[1].first_time;

  setup.parameters.damper.set_extrapolation(model::Extrapolation::kError);
  try {
    Simulate(setup, road, options);
    FAIL() << "a damper under 'error' outside its domain must stop the run";
  } catch (const model::InputError& e) {
    const std::string what = e.what();
    // The first excursion of any law under 'error' stops it: the damper's,
    // unless another law (still 'polynomial') would have stopped it, which it
    // may not.
    EXPECT_NE(what.find("damper left its fitted domain"), std::string::npos) << what;
    std::ostringstream at;
    at << "at t = " << first << " s";
    EXPECT_NE(what.find(at.str()), std::string::npos) << what << " (expected " << at.str() << ")";
  }
  // The batched runner says the same.
  Member m{setup, std::make_shared<Road>(road), options};
  const BatchRun run = ToRun(m);
  BatchResult result;
  RunBatches(std::span<const BatchRun>(&run, 1), std::span<BatchResult>(&result, 1), 1);
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.error.find("damper left its fitted domain"), std::string::npos) << result.error;
  // And a spring under 'error' whose own input stays inside runs through
  // the damper's excursion.
  if (free_run.domains[0].time_outside == 0) {
    QuarterCarSetup spring_only = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
    spring_only.parameters.spring.set_extrapolation(model::Extrapolation::kError);
    EXPECT_NO_THROW(Simulate(spring_only, road, options));
  }
}

// The contact rule checked on its own, not against the scalar path (both
// call QuarterCar::ContactFromLaw, so a bug there would cancel in the
// bitwise comparisons above). The tire law F(e) = kt e - F_off is negative
// for 0 < e < F_off / kt: the tire would pull while still compressed, and
// the rule says the contact force is zero there. The reference is an RK4
// written here, with the car's equations and the rule "contact force =
// F(e) when e > 0 and F(e) > 0, else 0" spelled out; it shares no code with
// sim/. Every lane must pass through the pulling band, and the same reference
// with the rule "F(e) when e > 0" (a tire that pulls) must land far away, so
// the comparison has the power to see a wrong rule.
struct PullingTireCar {
  double ms = 300, mus = 40, k = 18000, c = 1200, kt = 180000, offset = 0, g = 9.80665;
  double amplitude = 0.01, frequency = 11;  // road r = A sin(2 pi f t), m and Hz
  bool tire_may_pull = false;               // the wrong rule, for the power check

  double SpringStatic() const { return ms * g / k; }
  double TireStatic() const { return ((ms + mus) * g + offset) / kt; }
  double Road(double t) const { return amplitude * std::sin(2 * std::numbers::pi * frequency * t); }
  double Contact(double e) const {
    const double f = kt * e - offset;
    if (tire_may_pull) return e > 0 ? f : 0.0;
    return e > 0 && f > 0 ? f : 0.0;
  }
  std::array<double, 4> Derivative(const std::array<double, 4>& y, double t) const {
    const double suspension = k * (SpringStatic() + y[2] - y[0]) + c * (y[3] - y[1]);
    const double tire = Contact(TireStatic() + Road(t) - y[2]);
    return {y[1], suspension / ms - g, y[3], (tire - suspension) / mus - g};
  }
};

struct PullingTireReference {
  std::array<double, 4> final_state{};
  double lift_off_time = 0;        // s: samples with zero contact force, times h
  double dynamic_load_ratio = 0;   // RMS(F - F_static) / F_static over the samples
  int stages_in_pulling_band = 0;  // stages with 0 < e < offset / kt
};

PullingTireReference IntegratePullingTire(const PullingTireCar& car, double h, int steps) {
  PullingTireReference out;
  std::array<double, 4> y{};
  const double static_load = (car.ms + car.mus) * car.g;
  double sum = 0;
  int samples = 0;
  auto sample = [&](double t) {
    const double f = car.Contact(car.TireStatic() + car.Road(t) - y[2]);
    if (f == 0.0) out.lift_off_time += h;
    sum += (f - static_load) * (f - static_load);
    ++samples;
  };
  auto stage = [&](const std::array<double, 4>& s, double t) {
    const double e = car.TireStatic() + car.Road(t) - s[2];
    if (e > 0 && car.kt * e < car.offset) ++out.stages_in_pulling_band;
    return car.Derivative(s, t);
  };
  auto plus = [](std::array<double, 4> a, const std::array<double, 4>& b, double scale) {
    for (int i = 0; i < 4; ++i) a[i] += scale * b[i];
    return a;
  };
  sample(0.0);
  for (int n = 0; n < steps; ++n) {
    const double t = n * h;
    const auto k1 = stage(y, t);
    const auto k2 = stage(plus(y, k1, h / 2), t + h / 2);
    const auto k3 = stage(plus(y, k2, h / 2), t + h / 2);
    const auto k4 = stage(plus(y, k3, h), t + h);
    for (int i = 0; i < 4; ++i) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    sample((n + 1) * h);
  }
  out.final_state = y;
  out.dynamic_load_ratio = std::sqrt(sum / samples) / static_load;
  return out;
}

TEST(BatchContact, ATireLawThatPullsAtSmallCompressionGivesNoPullMatchingAnIndependentIntegration) {
  const double h = 1e-4, t_end = 1.0;
  const int steps = 10000;
  // Offsets 0 .. 1500 N (a band up to 8.3 mm wide) and road amplitudes that
  // unload the tire into the band or lift the wheel; 11 Hz is near wheel hop.
  std::vector<PullingTireCar> cars;
  for (double offset : {0.0, 600.0, 1500.0}) {
    for (double amplitude : {0.006, 0.012, 0.02}) {
      PullingTireCar car;
      car.offset = offset;
      car.amplitude = amplitude;
      cars.push_back(car);
    }
  }
  std::vector<QuarterCarParameters> parameters;
  std::vector<std::unique_ptr<Road>> roads;
  for (const PullingTireCar& car : cars) {
    QuarterCarParameters p;
    p.sprung_mass = car.ms;
    p.unsprung_mass = car.mus;
    p.gravity = car.g;
    const double spring[2] = {0, car.k}, damper[2] = {0, car.c}, tire[2] = {-car.offset, car.kt};
    p.spring = model::ForceLaw(spring, -model::ForceLaw::kUnbounded, model::ForceLaw::kUnbounded);
    p.damper = model::ForceLaw(damper, -model::ForceLaw::kUnbounded, model::ForceLaw::kUnbounded);
    p.tire = model::ForceLaw(tire, -model::ForceLaw::kUnbounded, model::ForceLaw::kUnbounded);
    p.spring_static_compression = car.SpringStatic();
    p.tire_static_compression = car.TireStatic();
    parameters.push_back(p);
    roads.push_back(std::make_unique<Road>(Road::Parse(
        "sine:amplitude=" + std::to_string(car.amplitude) + ",frequency=" + std::to_string(car.frequency), t_end)));
  }
  std::vector<BatchRun> runs;
  for (std::size_t i = 0; i < cars.size(); ++i) {
    BatchRun run;
    run.parameters = &parameters[i];
    run.static_tire_force = (cars[i].ms + cars[i].mus) * cars[i].g;
    run.road = roads[i].get();
    run.h = h;
    run.steps = steps;
    run.t_end = t_end;
    runs.push_back(run);
  }
  std::vector<BatchResult> results(runs.size());
  RunBatches(runs, results, 1);

  int pulled_lanes = 0;
  for (std::size_t i = 0; i < cars.size(); ++i) {
    const std::string who = "offset " + std::to_string(cars[i].offset) + " N, amplitude " +
                            std::to_string(cars[i].amplitude) + " m";
    ASSERT_TRUE(results[i].ok) << who << ": " << results[i].error;
    const PullingTireReference reference = IntegratePullingTire(cars[i], h, steps);
    PullingTireCar pulling = cars[i];
    pulling.tire_may_pull = true;
    const PullingTireReference wrong = IntegratePullingTire(pulling, h, steps);
    double scale = 0, difference = 0, wrong_difference = 0;
    for (int s = 0; s < 4; ++s) {
      scale = std::max(scale, std::abs(reference.final_state[s]));
      difference = std::max(difference, std::abs(results[i].final_state[s] - reference.final_state[s]));
      wrong_difference = std::max(wrong_difference, std::abs(wrong.final_state[s] - reference.final_state[s]));
    }
    std::printf("  %s: %d stages in the pulling band, lift-off %.4f s (reference %.4f s), final state "
                "difference %.2e (a pulling tire: %.2e)\n",
                who.c_str(), reference.stages_in_pulling_band, results[i].metrics.lift_off_time,
                reference.lift_off_time, difference / scale, wrong_difference / scale);
    EXPECT_LE(difference, 1e-9 * scale) << who;
    EXPECT_NEAR(results[i].metrics.lift_off_time, reference.lift_off_time, 1.5 * h) << who;
    EXPECT_NEAR(results[i].metrics.dynamic_tire_load_rms_ratio, reference.dynamic_load_ratio,
                1e-6 * reference.dynamic_load_ratio)
        << who;
    if (cars[i].offset > 0 && reference.stages_in_pulling_band > 0) {
      ++pulled_lanes;
      // Power: the wrong rule lands far outside the tolerance above (1e-9).
      EXPECT_GT(wrong_difference, 1e-6 * scale) << who << ": the check cannot tell the rules apart";
      EXPECT_GT(std::abs(wrong.lift_off_time - reference.lift_off_time), 10 * h) << who;
    }
  }
  EXPECT_GE(pulled_lanes, 4) << "lanes whose tire law went negative while compressed";
}

}  // namespace
}  // namespace qcar::sim

namespace qcar::sim {
namespace {

// Members whose damper has a joint law (model/joint_law.h) in velocity and
// displacement, each its own coefficients, batched together (and with
// plain members), agree with Simulate, under both extrapolation policies
// that run (the strokes leave the joint law's displacement domain).
TEST(BatchRunner, MembersWithAJointLawDamperMatchSimulateBitwise) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  model::JointLaw law;
  law.regressors = {{"velocity", "v", "m/s", "compression positive", 0.0, 0.5, {-1.0, 1.0}},
                    {"displacement", "d", "m", "compression positive", 0.0, 0.01, {-0.01, 0.01}}};
  law.total_degree = 2;
  law.monomials = {{0, 1}, {1, 1}, {0, 2}};
  std::vector<Member> members;
  for (int i = 0; i < 10; ++i) {
    model::Vehicle v = light;
    if (i % 5 != 4) {
      law.scaled_coefficients = {100.0 + 10 * i, 200.0 - 15 * i, 30.0 * i};
      v.damper.joint = law;
    }
    const model::Extrapolation policy = i % 2 == 0 ? model::Extrapolation::kLinear : model::Extrapolation::kPolynomial;
    members.push_back(MetricsMember(BuildQuarterCar(v, ModelKind::kNonlinear, policy),
                                    std::make_shared<Road>(Road::Parse("sine:amplitude=0.03,frequency=" +
                                                                       std::to_string(1 + i % 3), 1.0)),
                                    1.0, 1e-3));
  }
  const std::vector<BatchResult> results = RunMembers(members, 2);
  int joint = 0;
  for (std::size_t i = 0; i < members.size(); ++i) {
    const std::string who = "member " + std::to_string(i);
    const SimulationSummary s = Simulate(members[i].setup, *members[i].road, members[i].options);
    ASSERT_TRUE(results[i].ok) << who << ": " << results[i].error;
    ExpectSameMetrics(results[i].metrics, s.metrics, who);
    joint += members[i].setup.effects.damper.has_joint() ? 1 : 0;
  }
  EXPECT_EQ(joint, 8);
  EXPECT_EQ(not_bitwise, 0) << "of " << compared << " values";
  // The joint laws' stroke domain (+-10 mm) is left and reported alike.
  for (std::size_t i = 0; i < members.size(); ++i) {
    const SimulationSummary s = Simulate(members[i].setup, *members[i].road, members[i].options);
    ASSERT_EQ(results[i].domains.size(), s.domains.size()) << i;
    ASSERT_EQ(s.domains.size(), i % 5 != 4 ? 4u : 3u) << i;
    for (std::size_t k = 0; k < s.domains.size(); ++k) {
      EXPECT_EQ(results[i].domains[k].time_outside, s.domains[k].time_outside) << i << " " << k;
    }
  }
  EXPECT_GT(results[0].domains[3].time_outside, 0.0);
  // The term acts: member 0 differs from the same car without it.
  model::Vehicle plain = light;
  const SimulationSummary without = Simulate(BuildQuarterCar(plain, ModelKind::kNonlinear, model::Extrapolation::kLinear),
                                             *members[0].road, members[0].options);
  EXPECT_NE(without.metrics.sprung_acceleration_rms, results[0].metrics.sprung_acceleration_rms);
}

}  // namespace
}  // namespace qcar::sim
