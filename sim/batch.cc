#include "sim/batch.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <tuple>
#include <type_traits>

#include "model/error.h"
#include "sim/simulator.h"

namespace qcar::sim {
namespace {

using Method = ClassicRk4;
constexpr int kStages = Method::kStages;
constexpr int W = kBatchLanes;
constexpr std::int64_t kBlock = 64;  // steps per road tabulation (64 x 4 x 16 doubles = 32 KiB)

// The stages of a step that need a road height of their own: a stage at the
// previous stage's time reuses its height (RK4: 3 of 4).
constexpr int kDistinctStages = [] {
  int d = 1;
  for (int s = 1; s < kStages; ++s) d += Method::C[s] != Method::C[s - 1] ? 1 : 0;
  return d;
}();
// Stage s reads height slot kStageSlot[s] of its step.
constexpr std::array<int, kStages> kStageSlot = [] {
  std::array<int, kStages> slot{};
  for (int s = 1; s < kStages; ++s) slot[s] = slot[s - 1] + (Method::C[s] != Method::C[s - 1] ? 1 : 0);
  return slot;
}();

// value(t) at the stage times step n needs, one per distinct stage time, at
// the time expressions of Simulate (so the same times): out[kStageSlot[s]]
// is stage s's.
template <class Value>
void AtStageTimes(const Value& value, std::int64_t n, double h, double* out) {
  const double t = static_cast<double>(n) * h;
  for (int s = 0; s < kStages; ++s) {
    if (s > 0 && Method::C[s] == Method::C[s - 1]) continue;
    out[kStageSlot[s]] = value(s == 0 ? t : t + Method::C[s] * h);
  }
}
// The road heights step n needs, and their slopes (the cars with effects:
// a tire's rate).
void StepHeights(const Road& road, std::int64_t n, double h, double* out) { AtStageTimes(road, n, h, out); }
void StepSlopes(const Road& road, std::int64_t n, double h, double* out) {
  AtStageTimes([&](double t) { return road.Slope(t); }, n, h, out);
}

// A road's heights over a whole run (StepHeights of steps 0 .. steps - 1,
// steps x kDistinctStages values), evaluated once for all the batches that
// drive over it instead of once per batch: a sweep's members often share
// one road (1024 members, 64 batches).
using RoadTable = std::vector<double>;
RoadTable TabulateRoad(const Road& road, double h, std::int64_t steps) {
  RoadTable table(static_cast<std::size_t>(steps * kDistinctStages));
  for (std::int64_t n = 0; n < steps; ++n) StepHeights(road, n, h, &table[static_cast<std::size_t>(n * kDistinctStages)]);
  return table;
}
// Roads are tabulated when more than one batch drives over them and the
// table is at most this large (10^6 steps of RK4), all tables of one call
// together at most kRoadTablesBytes.
constexpr std::size_t kRoadTableBytes = std::size_t{24} << 20;
constexpr std::size_t kRoadTablesBytes = std::size_t{256} << 20;

// Whether a member's laws carry effects.
bool HasEffects(const BatchRun& run) { return run.effects != nullptr && run.effects->any(); }
// A member's effects; without any, the same empty chains for every such
// member (they leave the polynomials as they are), so that they share batches.
const EffectLaws& NoEffects() {
  static const EffectLaws kNone{};
  return kNone;
}
const EffectLaws& EffectsOf(const BatchRun& run) { return HasEffects(run) ? *run.effects : NoEffects(); }

// Runs up to W members that share h, steps and the structure of their effect
// chains (S effect states per lane), in lockstep on BatchQuarterCarWithEffects:
// members without effects too, with empty chains (S = 0), so that every batch
// takes BatchQuarterCarWithEffects::StepObserved's lane-vector step.
// tables[l]: lane l's road tabulated over the run (TabulateRoad), or null.
template <int S>
void RunLockstep(std::span<const BatchRun* const> lanes, std::span<const RoadTable* const> tables,
                 std::span<BatchResult* const> results) {
  using Car = BatchQuarterCarWithEffects<W, S>;
  using StateT = BatchEffectState<W, S>;
  using InputT = LaneRoadPoints<W>;  // heights, and slopes (a tire's rate)
  const int count = static_cast<int>(lanes.size());
  const BatchRun& first = *lanes[0];
  const double h = first.h;
  const std::int64_t steps = first.steps;

  std::array<const QuarterCarParameters*, W> parameters;
  std::array<int, W> road_source;  // the first lane with the same road: evaluate once, copy
  for (int l = 0; l < W; ++l) {
    const BatchRun& run = *lanes[static_cast<std::size_t>(l < count ? l : 0)];
    parameters[static_cast<std::size_t>(l)] = run.parameters;
    road_source[static_cast<std::size_t>(l)] = l;
    for (int j = 0; j < l; ++j) {
      if (lanes[static_cast<std::size_t>(j < count ? j : 0)]->road == run.road) {
        road_source[static_cast<std::size_t>(l)] = j;
        break;
      }
    }
  }
  // Every lane on lane 0's road (a sweep over vehicle parameters): one
  // broadcast per stage instead of a copy per lane.
  const bool one_road = std::all_of(road_source.begin(), road_source.end(), [](int source) { return source == 0; });
  std::array<const EffectLaws*, W> effects;
  for (int l = 0; l < W; ++l) {
    effects[static_cast<std::size_t>(l)] = &EffectsOf(*lanes[static_cast<std::size_t>(l < count ? l : 0)]);
  }
  const Car car(std::span<const QuarterCarParameters* const>(parameters.data(), W),
                std::span<const EffectLaws* const>(effects.data(), W));

  LaneMetricsObserver<W> observer(h);
  std::array<bool, W> alive{};
  std::array<double, W> limit;
  for (int l = 0; l < W; ++l) {
    const BatchRun& run = *lanes[static_cast<std::size_t>(l < count ? l : 0)];
    limit[static_cast<std::size_t>(l)] = run.divergence_limit;
    if (l >= count) continue;
    observer.SetLane(l, *run.parameters, run.static_tire_force, run.road->step(),
                     JointDomainsOf(EffectsOf(run)));
    alive[static_cast<std::size_t>(l)] = true;
  }
  int living = count;

  for (BatchResult* r : results) r->warnings.clear();
  StateT y = car.InitialState();
  // As Simulate warns: RK4 is stable for a lag only while h/tau < ~2.78.
  for (int l = 0; l < count; ++l) {
    const BatchRun& run = *lanes[static_cast<std::size_t>(l)];
    std::string why = LagStepWarning(EffectsOf(run), h);
    if (!why.empty()) results[static_cast<std::size_t>(l)]->warnings.push_back(std::move(why));
    why = JumpSlopeWarning(EffectsOf(run), *run.road);
    if (!why.empty()) results[static_cast<std::size_t>(l)]->warnings.push_back(std::move(why));
  }
  StateT before, derivative;
  BatchForces<W> forces;
  constexpr int kComponents = static_cast<int>(std::tuple_size_v<StateT>) / W;
  // Lanes whose road jumps (an ideal step at t > 0) take that one step as
  // Simulate does, in two pieces on the lane's own scalar system
  // (StepAcrossJump), so the lane's numbers stay those of the scalar path.
  std::array<std::int64_t, W> jump_step;
  jump_step.fill(-1);
  std::int64_t next_jump = -1;
  for (int l = 0; l < count; ++l) {
    const std::int64_t n = JumpStep(*lanes[static_cast<std::size_t>(l)]->road, h, steps);
    jump_step[static_cast<std::size_t>(l)] = n;
    if (n >= 0 && (next_jump < 0 || n < next_jump)) next_jump = n;
  }
  auto step_jumping_lanes = [&](std::int64_t n) {
    const double t0 = static_cast<double>(n) * h, t1 = static_cast<double>(n + 1) * h;
    next_jump = -1;
    for (int l = 0; l < count; ++l) {
      const auto lane = static_cast<std::size_t>(l);
      if (jump_step[lane] > n && (next_jump < 0 || jump_step[lane] < next_jump)) next_jump = jump_step[lane];
      if (jump_step[lane] != n || !alive[lane]) continue;
      const Road& road = *lanes[lane]->road;
      EffectState y_lane = Car::Gather(before, l), unused;
      StepAcrossJump<Method>(car.lane(l), road, t0, *road.jump_time(), t1, y_lane, unused);
      Car::Scatter(y, l, y_lane);
    }
  };
  std::vector<InputT> inputs(static_cast<std::size_t>(kBlock * kStages));  // slopes 0 unless read
  // Whether the lanes' tires read the road's slope (one structure per batch,
  // so all lanes or none): the slopes are evaluated only then.
  const bool reads_slope = EffectsOf(first).tire.reads_rate();

  auto kill = [&](int l, std::string why) {
    alive[static_cast<std::size_t>(l)] = false;
    results[static_cast<std::size_t>(l)]->ok = false;
    results[static_cast<std::size_t>(l)]->error = std::move(why);
    // Keeps the dead lane's arithmetic finite.
    Car::Scatter(y, l, EffectState{});
    --living;
  };
  // The samples of up to kObserveBlock steps, observed together (the
  // observer keeps its accumulators in registers over a block). A lane that
  // stops at a domain excursion is ended when its block is observed: its
  // message is that of its first excursion either way, and a lane that
  // diverges has its pending samples observed first, so that it ends as the
  // scalar path would, at the excursion.
  constexpr int kObserveBlock = LaneMetricsObserver<W>::kMaxBlock;
  struct SampleBlock {
    alignas(64) double x_s[kObserveBlock * W], x_u[kObserveBlock * W], a_s[kObserveBlock * W];
    alignas(64) double spring_compression[kObserveBlock * W], damper_rate[kObserveBlock * W];
    alignas(64) double tire_compression[kObserveBlock * W], tire_force[kObserveBlock * W];
    double t[kObserveBlock];
    int count = 0;
  };
  auto pending = std::make_unique<SampleBlock>();
  auto flush = [&] {
    SampleBlock& b = *pending;
    if (b.count == 0) return;
    observer.Observe(b.t, {b.x_s, b.x_u, b.a_s, b.spring_compression, b.damper_rate, b.tire_compression, b.tire_force},
                     b.count);
    b.count = 0;
    if (!observer.any_stop()) return;
    for (int l = 0; l < count; ++l) {
      if (!alive[static_cast<std::size_t>(l)]) continue;
      if (std::string why = observer.StopMessage(l); !why.empty()) kill(l, model::InputError("", 0, "--extrapolate", why).what());
    }
  };
  // The sample at time t of every lane: state `at`, its derivative and the
  // forces there.
  // The block's slots for its next sample, and that sample's time taken.
  auto next_slots = [&](double t) -> typename Car::SampleSlots {
    SampleBlock& b = *pending;
    const int at_n = b.count * W;
    b.t[b.count++] = t;
    return {b.x_s + at_n,         b.x_u + at_n,         b.a_s + at_n,       b.spring_compression + at_n,
            b.damper_rate + at_n, b.tire_compression + at_n, b.tire_force + at_n};
  };
  auto flush_if_full = [&] {
    if (pending->count == kObserveBlock) flush();
  };
  std::array<bool, W> diverged;

  for (std::int64_t block_start = 0; block_start < steps && living > 0; block_start += kBlock) {
    const std::int64_t block_end = std::min(steps, block_start + kBlock);
    for (std::int64_t n = block_start; n < block_end; ++n) {
      const auto i = static_cast<std::size_t>(n - block_start);
      // Each distinct road once (StepHeights, or its table), then every
      // lane from its road's first lane.
      for (int l = 0; l < (one_road ? 1 : W); ++l) {
        if (road_source[static_cast<std::size_t>(l)] != l) continue;
        const std::size_t lane = static_cast<std::size_t>(l < count ? l : 0);
        double computed[kDistinctStages];
        const double* heights = computed;
        if (tables[lane]) {
          heights = tables[lane]->data() + n * kDistinctStages;
        } else {
          StepHeights(*lanes[lane]->road, n, h, computed);
        }
        for (int s = 0; s < kStages; ++s) {
          inputs[i * kStages + static_cast<std::size_t>(s)].height[static_cast<std::size_t>(l)] = heights[kStageSlot[s]];
        }
        if (!reads_slope) continue;
        double slopes[kDistinctStages];
        StepSlopes(*lanes[lane]->road, n, h, slopes);
        for (int s = 0; s < kStages; ++s) {
          inputs[i * kStages + static_cast<std::size_t>(s)].slope[static_cast<std::size_t>(l)] = slopes[kStageSlot[s]];
        }
      }
      for (int s = 0; s < kStages; ++s) {
        Lanes<W>& stage = inputs[i * kStages + static_cast<std::size_t>(s)].height;
        if (one_road) {
          stage.fill(stage[0]);
        } else {
          for (int l = 0; l < W; ++l) stage[static_cast<std::size_t>(l)] = stage[static_cast<std::size_t>(road_source[static_cast<std::size_t>(l)])];
        }
        if (!reads_slope) continue;
        Lanes<W>& slope = inputs[i * kStages + static_cast<std::size_t>(s)].slope;
        if (one_road) {
          slope.fill(slope[0]);
        } else {
          for (int l = 0; l < W; ++l) slope[static_cast<std::size_t>(l)] = slope[static_cast<std::size_t>(road_source[static_cast<std::size_t>(l)])];
        }
      }
    }
    for (std::int64_t n = block_start; n < block_end && living > 0; ++n) {
      const auto i = static_cast<std::size_t>(n - block_start);
      const double t = static_cast<double>(n) * h;
      // The sample at t_n, written straight into the block: the step's
      // first stage, whose derivative the step uses, gives the forces the
      // observer reads, so observing costs no extra evaluation.
      if (n == next_jump) before = y;
      static_assert(std::is_same_v<Method, typename Car::StepMethod>);
      car.StepObserved(y, &inputs[i * kStages], h, next_slots(t));
      flush_if_full();
      if (n == next_jump) step_jumping_lanes(n);
      if (!DivergedLanes<W, kComponents>(y.data(), limit.data(), diverged.data())) continue;
      flush();
      for (int l = 0; l < count; ++l) {
        if (!alive[static_cast<std::size_t>(l)] || !diverged[static_cast<std::size_t>(l)]) continue;
        kill(l, DivergenceMessage(t + h, LaneState<W>(y, l), limit[static_cast<std::size_t>(l)], h, ""));
      }
    }
  }
  if (living > 0) {
    InputT road_end;
    for (int l = 0; l < W; ++l) {
      const Road& road = *lanes[static_cast<std::size_t>(l < count ? l : 0)]->road;
      road_end.height[static_cast<std::size_t>(l)] = road(first.t_end);
      road_end.slope[static_cast<std::size_t>(l)] = reads_slope ? road.Slope(first.t_end) : 0.0;
    }
    car.Derivative(y, road_end, derivative, forces);
    Car::WriteSample(y, derivative, forces, next_slots(first.t_end));
    flush_if_full();
  }
  flush();
  for (int l = 0; l < count; ++l) {
    if (!alive[static_cast<std::size_t>(l)]) continue;
    BatchResult& r = *results[static_cast<std::size_t>(l)];
    r.ok = true;
    r.error.clear();
    r.domains.clear();
    r.final_state = Car::Gather(y, l);
    observer.Finish(l, y[static_cast<std::size_t>(kSprungPosition * W + l)], first.t_end, steps + 1, r.metrics,
                    r.domains, r.warnings);
  }
}

}  // namespace

BatchState<kBatchLanes> IntegrateBatchFixedStep(std::span<const QuarterCarParameters* const> lanes,
                                                const std::function<double(double)>& road, double t0, double h,
                                                std::int64_t steps, const BatchState<kBatchLanes>& y0) {
  std::array<const QuarterCarParameters*, W> all;
  for (int l = 0; l < W; ++l) all[static_cast<std::size_t>(l)] = lanes[static_cast<std::size_t>(l) < lanes.size() ? static_cast<std::size_t>(l) : 0];
  std::array<const EffectLaws*, W> none;
  none.fill(&NoEffects());
  const BatchQuarterCarWithEffects<W, 0> car(std::span<const QuarterCarParameters* const>(all.data(), W),
                                             std::span<const EffectLaws* const>(none.data(), W));
  static_assert(std::is_same_v<Method, BatchQuarterCarWithEffects<W, 0>::StepMethod>);
  BatchEffectState<W, 0> y = y0;
  LaneRoadPoints<W> inputs[kStages] = {};  // slopes 0: no law reads them
  alignas(64) double unobserved[7][W];     // the sample at each step's start
  for (std::int64_t n = 0; n < steps; ++n) {
    const double t = t0 + static_cast<double>(n) * h;
    for (int i = 0; i < kStages; ++i) {
      if (i > 0 && Method::C[i] == Method::C[i - 1]) {
        inputs[i].height = inputs[i - 1].height;  // same stage time, same height
      } else {
        inputs[i].height.fill(road(t + Method::C[i] * h));
      }
    }
    car.StepObserved(y, inputs, h,
                     {unobserved[0], unobserved[1], unobserved[2], unobserved[3], unobserved[4], unobserved[5],
                      unobserved[6]});
  }
  return y;
}

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void ParallelFor(std::size_t count, int threads, const std::function<void(std::size_t)>& task) {
  const int n = std::min(ResolveThreads(threads), static_cast<int>(std::max<std::size_t>(count, 1)));
  if (n <= 1) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    for (std::size_t i = next++; i < count; i = next++) {
      try {
        task(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = count;  // stop handing out work
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(n - 1));
  for (int i = 1; i < n; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

void RunBatches(std::span<const BatchRun> runs, std::span<BatchResult> results, int threads,
                const std::function<void(std::span<const std::size_t>)>& done) {
  if (results.size() != runs.size()) throw std::invalid_argument("RunBatches: one result per run");
  // Lockstep needs one h and one step count; equal degrees keep every lane on
  // exactly its own arithmetic (no zero padding).
  // Members share a batch only when their chains have the same structure
  // (the lanes run each chain together): -1 without effects, else the index
  // of the first chain of that structure.
  std::vector<const EffectLaws*> structures;
  auto structure_of = [&](const BatchRun& r) {
    if (!HasEffects(r)) return -1;
    for (std::size_t k = 0; k < structures.size(); ++k) {
      if (SameEffectStructure(*structures[k], *r.effects)) return static_cast<int>(k);
    }
    structures.push_back(r.effects);
    return static_cast<int>(structures.size() - 1);
  };
  using Key = std::tuple<bool, int, double, std::int64_t, int, int, int>;
  std::map<Key, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const BatchRun& r = runs[i];
    groups[{HasEffects(r), structure_of(r), r.h, r.steps, r.parameters->spring.degree(),
            r.parameters->damper.degree(), r.parameters->tire.degree()}]
        .push_back(i);
  }
  std::vector<std::vector<std::size_t>> batches;
  std::vector<int> batch_effect_states;  // the effect states per lane
  for (auto& [key, members] : groups) {
    for (std::size_t start = 0; start < members.size(); start += W) {
      const std::size_t end = std::min(members.size(), start + W);
      batches.emplace_back(members.begin() + static_cast<std::ptrdiff_t>(start),
                           members.begin() + static_cast<std::ptrdiff_t>(end));
      batch_effect_states.push_back(EffectsOf(runs[members[start]]).state_count());
    }
  }
  // The roads that more than one batch drives over (with the same h and
  // steps), tabulated once (in parallel, one road per task).
  using RoadKey = std::tuple<const Road*, double, std::int64_t>;
  std::map<RoadKey, std::set<std::size_t>> road_batches;
  for (std::size_t b = 0; b < batches.size(); ++b) {
    for (std::size_t i : batches[b]) road_batches[{runs[i].road, runs[i].h, runs[i].steps}].insert(b);
  }
  std::map<RoadKey, RoadTable> tables;
  std::vector<std::pair<const RoadKey*, RoadTable*>> to_tabulate;
  std::size_t table_bytes = 0;
  for (const auto& [key, users] : road_batches) {
    const std::size_t bytes = static_cast<std::size_t>(std::get<2>(key) * kDistinctStages) * sizeof(double);
    if (users.size() < 2 || bytes > kRoadTableBytes || table_bytes + bytes > kRoadTablesBytes) continue;
    table_bytes += bytes;
    auto [it, inserted] = tables.try_emplace(key);
    to_tabulate.emplace_back(&it->first, &it->second);
  }
  ParallelFor(to_tabulate.size(), threads, [&](std::size_t k) {
    const auto& [road, h, steps] = *to_tabulate[k].first;
    *to_tabulate[k].second = TabulateRoad(*road, h, steps);
  });
  std::mutex done_mutex;
  ParallelFor(batches.size(), threads, [&](std::size_t b) {
    const std::vector<std::size_t>& members = batches[b];
    std::vector<const BatchRun*> lanes;
    std::vector<const RoadTable*> lane_tables;
    std::vector<BatchResult*> out;
    for (std::size_t i : members) {
      lanes.push_back(&runs[i]);
      const auto table = tables.find({runs[i].road, runs[i].h, runs[i].steps});
      lane_tables.push_back(table == tables.end() ? nullptr : &table->second);
      out.push_back(&results[i]);
    }
    static_assert(kMaxEffectStates == 4, "extend the state-count switch");
    switch (batch_effect_states[b]) {
      case 0: RunLockstep<0>(lanes, lane_tables, out); break;
      case 1: RunLockstep<1>(lanes, lane_tables, out); break;
      case 2: RunLockstep<2>(lanes, lane_tables, out); break;
      case 3: RunLockstep<3>(lanes, lane_tables, out); break;
      default: RunLockstep<4>(lanes, lane_tables, out); break;
    }
    if (done) {
      std::lock_guard<std::mutex> lock(done_mutex);
      done(members);
    }
  });
}

}  // namespace qcar::sim
