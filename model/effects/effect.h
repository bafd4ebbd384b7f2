#pragma once
// The vocabulary shared by every effect in the library (model/effects/*.h).
//
// An effect is a physically meaningful term with few parameters that a
// polynomial force law lacks: seal friction, a bump stop, fluid lag... Each one
// lives in one header as a struct of static members (no virtual functions, so
// that the force term can be a template and run on Ceres Jets without model/
// including Ceres):
//
//   static constexpr const char* kType;          // the type name in files and reports
//   static constexpr const char* kDescription;   // one line for tables
//   static constexpr const char* kSignatureName; // what the residual is correlated with
//   static constexpr Stage kStage;               // how it combines with the rest
//   static constexpr int kStateSize;             // simulator states (0: memoryless)
//   static constexpr int kWorkspaceSize;         // values carried between samples by Apply
//   static bool Applicable(const RecordTraits&, std::string* why_not);
//   static std::vector<ParameterSpec> Parameters(const RecordTraits&);
//   static std::vector<Setting> Settings(const RecordTraits&);
//   static double Signature(const Sample&, const RecordTraits&, double* signature_state);
//   template <typename T, typename S>
//   static T Apply(const double* settings, const T* parameters, const BasicSample<S>&,
//                  T* state, const T& force);
//
// A stateful effect also has a simulator form (its state as an ODE,
// integrated with the mechanical states by the RK engine):
//   SimForce, SimDerivative, SimRest (templates over the scalar and sample).
// Optional: kIntegrated (a rate-independent state with no closed-form
// per-sample update: Apply is absent and the component identification
// integrates DistanceRate, dz/ds, over each sample in the distance travelled,
// steps set by DistanceRateSlope, DistanceRateSlopeFromRate, SlopeChangeBounds and
// StateScale, fit/effect_model.h;
// kParameterCount gives the number of parameters), kGeneralizes + Generalize (the effect generalizes
// another and is tried only from that one's fit; model/effects/registry.h).
//
// Everything is SI (model/units.h). The force of a model is built in stages:
// kPreFilter effects on the polynomial alone (polynomial_lag), plus every
// kAdditive term, then kFilter effects (a lag acts on that sum), then kScale
// (drift multiplies it), then kBound (lift-off bounds the result). Within a stage, effects apply in the order they were added.
// The stage order is fixed here, not by the loop, so a model file means the
// same law whatever order its effects were found in.
//
// Effects are registered in one place: model/effects/registry.h.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "model/component_model.h"
#include "model/units.h"

namespace qcar::model::effects {

// In the order applied (code compares and sorts by this order).
enum class Stage { kPreFilter, kAdditive, kFilter, kScale, kBound };
inline const char* ToString(Stage stage) {
  switch (stage) {
    case Stage::kPreFilter: return "prefilter";
    case Stage::kAdditive: return "additive";
    case Stage::kFilter: return "filter";
    case Stage::kScale: return "scale";
    case Stage::kBound: return "bound";
  }
  return "additive";
}

// One sample of a test record as the effects see it. All SI.
// The kinematic fields have the type `Scalar`: double for a measured record
// (`Sample`), or the scalar a simulation runs on when they are states of a
// simulated system (an automatic-differentiation type while a system model is
// fitted by simulation error, fit/system_fit.h); the force terms below are
// templates over it, so one definition serves both.
template <typename Scalar>
struct BasicSample {
  double t = 0;             // s from the record's start (0 without a time column)
  double dt = 0;            // s since the previous sample of the same segment; 0 at a segment start
  bool segment_start = true;
  Scalar x = Scalar(0);     // the model input: m (length) or m/s (velocity)
  Scalar rate = Scalar(0);  // dx/dt from the smoothing differentiator; 0 without time
  Scalar motion = Scalar(0);  // the component's velocity, m/s: x for a velocity input, else rate
  double motion_previous = 0;  // motion at the previous sample of the segment (= motion at a start)
  // On a decimated record (fit/record.h): sign(motion) at the full rate,
  // filtered and decimated in parallel with the force (IDIM's sign column,
  // in [-1, 1]); NaN elsewhere (a simulator's samples, an undecimated
  // record), where an effect takes the sign of motion itself (coulomb_sign).
  double motion_sign = std::numeric_limits<double>::quiet_NaN();
  Scalar displacement = Scalar(0);  // the component's position, m: x for a length input, else the
                                    // auxiliary displacement column, else the integrated motion
  // For diagnostics only (never in a force term): the measured output and the
  // baseline polynomial's value and time derivative there, N and N/s.
  double y = 0, baseline = 0, baseline_rate = 0;
};
using Sample = BasicSample<double>;

// What is known about a record as a whole: which effects can be fitted to it
// and the scales their parameter bounds are set from.
struct RecordTraits {
  ComponentKind component = ComponentKind::kGeneric;
  Dimension input = Dimension::kDimensionless;  // kLength, kVelocity or other
  Dimension output = Dimension::kForce;
  bool has_time = false;          // rate, dt and time exist
  bool has_motion = false;        // the component's velocity is known
  bool has_displacement = false;  // the component's position is known
  double x_min = 0, x_max = 0;    // input range, SI
  double motion_scale = 0;        // max |motion|, m/s
  double rate_scale = 0;          // max |dx/dt|, SI input unit / s
  double displacement_scale = 0;  // half the range of displacement within segments, m
  double y_min = 0, y_max = 0;    // output range, N
  double t_min = 0, t_max = 0;    // s
  double dt_median = 0;           // s
  int decimate = 1;               // the record's decimation factor; > 1: samples carry motion_sign
  // What the component's displacement is measured in: a length for every
  // component record; for a system model whose output is another signal (the
  // Silverbox oscillator's output is a voltage) its dimension, so that the
  // effects' parameter units follow (V/s instead of m/s).
  Dimension displacement = Dimension::kLength;

  double XRange() const { return x_max - x_min; }
  double YRange() const { return y_max - y_min; }
  double XScale() const { return std::max(std::abs(x_min), std::abs(x_max)); }
  // Whether force-like gains carry a physical sign (friction resists motion).
  bool SignedConventions() const { return component != ComponentKind::kGeneric; }
  std::string InputSi() const { return SiSymbol(input); }
  std::string OutputSi() const { return SiSymbol(output); }
  std::string DisplacementSi() const { return SiSymbol(displacement); }
  std::string MotionSi() const { return DisplacementSi() + "/s"; }
};

// A fitted parameter: its name in files, its SI unit, the box the fit keeps
// it in (set from RecordTraits, so it scales with the data), and a typical
// starting value.
struct ParameterSpec {
  std::string name;
  std::string unit;
  double lower = 0;
  double upper = 0;
  double initial = 0;
};

// A fixed value chosen when the effect is added (a smoothing width, the end a
// bump stop sits at); stored in the model file so the law is reproduced.
struct Setting {
  std::string name;
  std::string unit;
  double value = 0;
};

// Smooth ramp max(u, 0) of width eps: 0.5 (u + sqrt(u^2 + eps^2)). It is
// differentiable everywhere, so Ceres sees a gradient at the kink. For u < 0
// it is evaluated as 0.5 eps^2 / (sqrt(u^2 + eps^2) - u), the same value
// without the cancellation that would make it exactly 0 far below the kink
// (where a power of it, as in bump_stop, has no derivative in its exponent).
template <typename T>
T SmoothRamp(const T& u, double eps) {
  using std::sqrt;
  const T root = sqrt(u * u + eps * eps);
  if (u < T(0)) return 0.5 * eps * eps / (root - u);
  return 0.5 * (u + root);
}

// Numerically stable softplus log(1 + e^u).
template <typename T>
T Softplus(const T& u) {
  using std::exp;
  using std::log1p;
  if (u > T(0)) return u + log1p(exp(-u));
  return log1p(exp(u));
}

inline double Sign(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

// The travel of a measured sample for a rate-independent state (Dahl's
// exact update, an integrated effect's distance form), the velocity linear
// from motion_previous to motion: stretch(sign, distance) for the part of
// one velocity sign, twice when the velocity changes sign inside the sample
// (split at its zero). sign is 0 where the velocity is 0 throughout.
template <class Stretch>
void ForEachStretch(const Sample& s, Stretch&& stretch) {
  const double v0 = s.motion_previous, v1 = s.motion;
  if (v0 * v1 >= 0) {
    stretch(Sign(v0 + v1), 0.5 * std::abs(v0 + v1) * s.dt);
  } else {
    const double crossing = v0 / (v0 - v1);  // fraction of the sample before v = 0
    stretch(Sign(v0), 0.5 * std::abs(v0) * crossing * s.dt);
    stretch(Sign(v1), 0.5 * std::abs(v1) * (1 - crossing) * s.dt);
  }
}

}  // namespace qcar::model::effects
