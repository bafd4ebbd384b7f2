#pragma once
// Sweep specifications (`qcar sweep SPEC.json`): a base quarter car, axes
// over its numeric parameters, a sampling plan and the metrics to record.
// Schema "qcar.sweep", version 1, read strictly: an unknown or missing field,
// an unknown parameter path, an empty axis or a bad range is an InputError
// naming the file and the JSON field ("sweep.json: 'axes[1].range': ...").
//
//   {
//     "schema": "qcar.sweep", "version": 1,
//     "vehicle": "light",               preset or vehicle JSON file (relative to the spec)
//     "model": "nonlinear",             optional: nonlinear | linear-fit | tangent-linear
//     "extrapolate": "polynomial",      optional: polynomial | linear | error
//     "road": "iso8608:class=C,speed=20",  the base road (qcar sim --road syntax, SI)
//     "t_end": 10,                      s
//     "dt": 0.001,                      optional, s (default: qcar sim's choice per run)
//     "sampling": {"method": "grid"}    full factorial
//               | {"method": "lhs", "samples": N, "seed": S}     Latin hypercube
//               | {"method": "random", "samples": N, "seed": S}  independent uniform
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
// Run i of a sweep is fully determined by the spec: grid runs are numbered
// with the first axis varying slowest; lhs/random draw from std::mt19937_64
// with 53-bit fractions, so every machine computes the same runs (what makes
// shards and --resume safe).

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
  std::vector<SweepValue> values;  // listed (or the grid points of a range)
  bool has_range = false;
  double lower = 0, upper = 0;     // range
  bool log_spacing = false;
};

enum class SamplingMethod { kGrid, kLatinHypercube, kRandom };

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

  std::int64_t RunCount() const;
};

// Parses and validates; `text` is the file's content, `path` its name.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& path);

// The unit of a parameter path ("-" for text values), for CSV headers.
std::string ParameterUnit(const std::string& path);

// The parameter values of every run, run-major (values[i][axis]).
std::vector<std::vector<SweepValue>> SweepPoints(const SweepSpec& spec);

// Builds runs from parameter values, caching what runs share (resolved
// vehicles, roads).
class SweepBuilder {
 public:
  explicit SweepBuilder(const SweepSpec& spec);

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
  std::map<std::string, std::shared_ptr<const model::Vehicle>> vehicles_;
  std::map<std::string, std::shared_ptr<const Road>> roads_;
};

// Numbers as the shortest text that reads back exactly, strings as they are.
std::string FormatSweepValue(const SweepValue& value);

}  // namespace qcar::sim
