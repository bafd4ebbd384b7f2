#pragma once
// The speed workload of the batched engine, shared by `qcar bench` (tools/cmd_bench.cc)
// and the Google Benchmark binary (tests/sweep/bench_batch.cc), so that both
// measure the same thing:
//
//   the paper's nonlinear quarter car (the light preset: spring degree 4,
//   damper degree 3, tire degree 2, similarity-scaled), sine road
//   r = 0.05 sin(6 t) m evaluated at every stage time, h = 1 ms, from rest;
//   member i has sprung mass m_s + 0.01 i kg (as
//   the reference_rk4.cpp yardstick varies its members).
//
// Four ways through it: the scalar path (IntegrateFixedStep, one member at a
// time), the batched engine on one thread and on several, and Boost.Odeint's
// runge_kutta4 stepping the scalar QuarterCar. Odeint is used here only, as a
// reference point; the engine does not depend on it. Each function returns a
// checksum (sum of x_s^2 at the end) so that no work can be optimized away,
// and so that the paths can be seen to agree.

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include "model/vehicle.h"
#include "sim/batch.h"
#include "sim/simulator.h"

namespace qcar::sim::bench {

inline double SineRoad(double t) { return 0.05 * std::sin(6.0 * t); }

struct Workload {
  std::vector<QuarterCarParameters> members;
  std::int64_t steps = 10000;
  double h = 1e-3;  // s
};

inline Workload PaperWorkload(int members, std::int64_t steps) {
  const model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const QuarterCarSetup setup = BuildQuarterCar(light, ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  Workload w;
  w.steps = steps;
  for (int i = 0; i < members; ++i) {
    QuarterCarParameters p = setup.parameters;
    p.sprung_mass += 0.01 * i;
    w.members.push_back(p);
  }
  return w;
}

// The same members with every law raised to degree `degree` by tiny extra
// terms (c_k = 1e-30 for the added powers): the cost of a generic law, to
// check that high degrees stay on the fast path.
inline Workload WithDegree(Workload w, int degree) {
  for (QuarterCarParameters& p : w.members) {
    for (model::ForceLaw* law : {&p.spring, &p.damper, &p.tire}) {
      std::vector<double> c(law->coefficients().begin(), law->coefficients().begin() + degree + 1);
      for (int k = law->degree() + 1; k <= degree; ++k) c[static_cast<std::size_t>(k)] = 1e-30;
      *law = model::ForceLaw(c, law->lower(), law->upper());
    }
  }
  return w;
}

// The members of PaperWorkload with stateful effects: a first-order lag of
// 10 ms on the spring and a Dahl hysteresis (150 N, rho 400 1/m) on the
// damper, two extra states per member, as `qcar identify` writes them.
struct EffectsWorkload {
  std::vector<QuarterCarSetup> setups;
  std::int64_t steps = 10000;
  double h = 1e-3;  // s
};

inline EffectsWorkload PaperWorkloadWithEffects(int members, std::int64_t steps) {
  model::Vehicle light = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  model::EffectTerm lag;
  lag.type = "lag";
  lag.parameter_names = {"time_constant"};
  lag.parameters = {0.01};
  lag.parameter_units = {"s"};
  model::EffectTerm dahl;
  dahl.type = "hysteresis";
  dahl.parameter_names = {"force", "rho"};
  dahl.parameters = {150, 400};
  dahl.parameter_units = {"N", "1/m"};
  light.spring.effects = {lag};
  light.damper.effects = {dahl};
  EffectsWorkload w;
  w.steps = steps;
  for (int i = 0; i < members; ++i) {
    model::Vehicle v = light;
    v.sprung_mass += 0.01 * i;
    w.setups.push_back(BuildQuarterCar(v, ModelKind::kNonlinear, model::Extrapolation::kPolynomial));
  }
  return w;
}

// The members as sweep runs for RunBatches (the sweep runner with every
// metric): the same sine road as a Road spec (2 pi 0.954929658551372 = 6
// rad/s), t_end = steps h. The runs point into the members and the road.
struct SweepWorkload {
  std::unique_ptr<Road> road;
  std::vector<BatchRun> runs;
};

// Member i: parameters[i] with static contact force static_tire_force[i]
// and effects (null: none).
inline SweepWorkload SweepRuns(std::vector<const QuarterCarParameters*> parameters,
                               const std::vector<double>& static_tire_force,
                               const std::vector<const EffectLaws*>& effects, double h, std::int64_t steps) {
  SweepWorkload out;
  const double t_end = h * static_cast<double>(steps);
  out.road = std::make_unique<Road>(Road::Parse("sine:amplitude=0.05,frequency=0.954929658551372", t_end));
  out.runs.resize(parameters.size());
  for (std::size_t i = 0; i < out.runs.size(); ++i) {
    out.runs[i].parameters = parameters[i];
    out.runs[i].static_tire_force = static_tire_force[i];
    out.runs[i].effects = effects[i];
    out.runs[i].road = out.road.get();
    out.runs[i].h = h;
    out.runs[i].steps = steps;
    out.runs[i].t_end = t_end;
  }
  return out;
}

inline SweepWorkload SweepRuns(const Workload& w) {
  std::vector<const QuarterCarParameters*> parameters;
  std::vector<double> static_tire_force;
  for (const QuarterCarParameters& p : w.members) {
    parameters.push_back(&p);
    static_tire_force.push_back(p.tire(p.tire_static_compression));
  }
  return SweepRuns(parameters, static_tire_force, std::vector<const EffectLaws*>(parameters.size()), w.h, w.steps);
}

inline SweepWorkload SweepRuns(const EffectsWorkload& w) {
  std::vector<const QuarterCarParameters*> parameters;
  std::vector<double> static_tire_force;
  std::vector<const EffectLaws*> effects;
  for (const QuarterCarSetup& s : w.setups) {
    parameters.push_back(&s.parameters);
    static_tire_force.push_back(s.equilibrium.tire_force);
    effects.push_back(&s.effects);
  }
  return SweepRuns(parameters, static_tire_force, effects, w.h, w.steps);
}

inline double RunScalar(const Workload& w) {
  double checksum = 0;
  for (const QuarterCarParameters& p : w.members) {
    const QuarterCar car(p);
    const State y = IntegrateFixedStep<ClassicRk4>(car, SineRoad, 0.0, w.h, w.steps, State{0, 0, 0, 0});
    checksum += y[kSprungPosition] * y[kSprungPosition];
  }
  return checksum;
}

// Batch b of the workload through the engine; returns its checksum.
inline double RunBatch(const Workload& w, std::size_t b) {
  constexpr int W = kBatchLanes;
  std::vector<const QuarterCarParameters*> lanes;
  for (std::size_t i = b * W; i < std::min(w.members.size(), (b + 1) * W); ++i) lanes.push_back(&w.members[i]);
  const BatchState<W> y = IntegrateBatchFixedStep(lanes, SineRoad, 0.0, w.h, w.steps, BatchState<W>{});
  double checksum = 0;
  for (std::size_t l = 0; l < lanes.size(); ++l) checksum += y[l] * y[l];
  return checksum;
}

inline std::size_t BatchCount(const Workload& w) { return (w.members.size() + kBatchLanes - 1) / kBatchLanes; }

inline double RunBatched(const Workload& w, int threads) {
  std::vector<double> sums(BatchCount(w), 0.0);
  ParallelFor(sums.size(), threads, [&](std::size_t b) { sums[b] = RunBatch(w, b); });
  double checksum = 0;
  for (double s : sums) checksum += s;
  return checksum;
}

inline double RunOdeint(const Workload& w) {
  using OdeintState = std::array<double, 4>;
  boost::numeric::odeint::runge_kutta4<OdeintState> stepper;
  double checksum = 0;
  for (const QuarterCarParameters& p : w.members) {
    const QuarterCar car(p);
    auto system = [&car](const OdeintState& y, OdeintState& dydt, double t) { car(y, SineRoad(t), dydt); };
    OdeintState y{0, 0, 0, 0};
    for (std::int64_t n = 0; n < w.steps; ++n) stepper.do_step(system, y, static_cast<double>(n) * w.h, w.h);
    checksum += y[kSprungPosition] * y[kSprungPosition];
  }
  return checksum;
}

}  // namespace qcar::sim::bench
