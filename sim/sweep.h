#pragma once
// Sweep specifications (`qcar sweep SPEC.json`): a base quarter car, axes
// over its numeric parameters, a sampling plan and the metrics to record.
// Schema "qcar.sweep", version 1, read strictly: an unknown or missing field,
// an unknown parameter path, an empty axis or a bad range is an InputError
// naming the file and the JSON field ("sweep.json: 'axes[1].range': ...").
//
//   {
//     "schema": "qcar.sweep", "version": 1,
//     "vehicle": "light",               preset or vehicle JSON file (relative to the spec),
//                                       or a vehicle object (schema qcar.vehicle, inline)
//     "model": "nonlinear",             optional: nonlinear | linear-fit | tangent-linear
//     "extrapolate": "polynomial",      optional: polynomial | linear | error
//     "road": "iso8608:class=C,speed=20",  the base road (qcar sim --road syntax, SI)
//     "t_end": 10,                      s
//     "dt": 0.001,                      optional, s (default: qcar sim's choice per run)
//     "sampling": {"method": "grid"}    full factorial
//               | {"method": "lhs", "samples": N, "seed": S}     Latin hypercube
//               | {"method": "random", "samples": N, "seed": S}  independent uniform
//               | {"method": "list"}    run i takes the i-th of every axis's
//                                       values (all axes list as many)
//     "axes": [ AXIS, ... ],
//     "metrics": ["sprung_acceleration_wk_rms", ...]   optional (default: all)
//   }
//   AXIS = {"parameter": PATH, "values": [v, ...]}              listed values
//        | {"parameter": PATH, "range": [lo, hi], "count": n,   grid: n points
//           "spacing": "linear" | "log"}                         (default linear)
//        | {"parameter": PATH, "range": [lo, hi]}                lhs / random
//   Under lhs/random an axis with "values" draws one of them (stratified under
//   lhs), an axis with "range" a value in [lo, hi] (log-uniform with "log").
//
// Parameter paths, all SI (see ParameterUnit):
//   sprung_mass, unsprung_mass [kg], gravity [m/s^2]
//   spring|damper|tire.rate        the similarity rate [N/m, N*s/m]
//   spring|damper|tire.rate_scale  multiplies that rate [1]
//   spring|damper|tire.force_scale F(q) -> s F(q) on the vehicle-scale law [1]
//   spring|damper|tire.input_scale F(q) -> F(q / s) [1]
//   spring|damper|tire.coefficient[k]  sets the vehicle-scale SI coefficient of q^k
//   road.KEY                       any key of the base road's spec (road.speed
//                                  [m/s], road.class [A..H], road.seed, ...)
//   t_end, dt [s]
// Masses and rates change the vehicle definition, so similarity scaling is
// redone (a heavier body gets a spring sized for its load); scales and
// coefficients act on the laws after that. Static equilibrium is solved per
// run.
//
// Run i of a sweep is fully determined by the spec and i, and is computed on
// its own (SweepPoint), never as part of a table of all runs: grid runs are
// numbered with the first axis varying slowest and an axis's k-th grid value
// is computed from k; lhs/random draws are counter-based, a SplitMix64 hash
// of (seed, axis, i), so every machine computes the same runs (what makes
// shards and --resume safe) and a sweep of 10^9 runs needs no more memory
// than one of 10. The Latin hypercube's stratum order on an axis is a keyed
// permutation of [0, n) (a Feistel network with cycle walking), a bijection
// by construction, so each of the n strata holds exactly one run.
//
// The run count is the product of the axes' sizes, checked for overflow at
// parse time (an InputError naming 'axes'); how many runs one process may
// take on is the caller's limit (qcar sweep --max-runs).

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/force_law.h"
#include "model/vehicle.h"
#include "sim/metrics.h"
#include "sim/road.h"
#include "sim/simulator.h"

namespace qcar::sim {

// A parameter value: a number, or text for road.class.
using SweepValue = std::variant<double, std::string>;

struct SweepAxis {
  std::string parameter;
  std::vector<SweepValue> values;  // listed values (empty for a range)
  bool has_range = false;
  double lower = 0, upper = 0;     // range
  bool log_spacing = false;
  std::int64_t count = 0;          // grid points of a range (grid sampling only)

  // Grid points on this axis: the listed values, or the range's count.
  std::int64_t GridSize() const;
  // Grid point k, 0 <= k < GridSize(): a listed value, or the k-th of count
  // points spaced linearly (or logarithmically) from lower to upper.
  SweepValue GridValue(std::int64_t k) const;
  // The value at fraction u in [0, 1) under lhs/random: the range mapped
  // (log-)linearly, or the listed value u * size rounds down to.
  SweepValue SampleValue(double u) const;
};

// kList: run i takes the i-th value of every axis (all axes list the same
// number of values): a table of members, one per row, as a script has them.
enum class SamplingMethod { kGrid, kLatinHypercube, kRandom, kList };

struct SweepSpec {
  std::string source;  // file name, for messages
  std::string sha256;  // of the spec file's bytes
  model::VehicleDefinition vehicle;
  ModelKind model = ModelKind::kNonlinear;
  model::Extrapolation extrapolation = model::Extrapolation::kPolynomial;
  std::string road;
  double t_end = 0.0, dt = 0.0;
  double divergence_limit = 10.0;
  SamplingMethod sampling = SamplingMethod::kGrid;
  std::int64_t samples = 0;  // lhs / random
  std::uint64_t seed = 1;
  std::vector<SweepAxis> axes;
  std::vector<const MetricDefinition*> metrics;
  std::int64_t runs = 0;  // set by ParseSweepSpec, overflow-checked

  std::int64_t RunCount() const { return runs; }
};

// Parses and validates; `text` is the file's content, `path` its name. With
// a fixed dt, a base run needing more than max_steps steps is an error
// naming 't_end'.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& path,
                         std::int64_t max_steps = kDefaultMaxSteps);

// The unit of a parameter path ("-" for text values), for CSV headers.
std::string ParameterUnit(const std::string& path);

// The parameter values of run i (0 <= i < RunCount()), one per axis, in
// O(axes) time and memory.
std::vector<SweepValue> SweepPoint(const SweepSpec& spec, std::int64_t run);

// Builds runs from parameter values, caching what runs share (resolved
// vehicles, roads).
class SweepBuilder {
 public:
  // A run needing more than max_steps RK4 steps is refused (InputError, see
  // ChooseStepGrid), before anything is allocated for it.
  explicit SweepBuilder(const SweepSpec& spec, std::int64_t max_steps = kDefaultMaxSteps);

  struct Run {
    QuarterCarSetup setup;
    std::shared_ptr<const Road> road;
    double t_end = 0.0;
    StepGrid grid;
  };
  // Throws InputError when the run cannot be set up (no static equilibrium,
  // a bad road value...): the sweep records that as the run's error.
  Run Build(const std::vector<SweepValue>& values);

 private:
  const SweepSpec& spec_;
  std::int64_t max_steps_;
  std::map<std::string, std::shared_ptr<const model::Vehicle>> vehicles_;
  std::map<std::string, std::shared_ptr<const Road>> roads_;
};

// Numbers as the shortest text that reads back exactly, strings as they are.
std::string FormatSweepValue(const SweepValue& value);

}  // namespace qcar::sim
