#pragma once
// lag: the force lags the input as a first-order lag, tau dF/dt + F = F_in,
// with F_in the static law (polynomial plus additive effects); fluid
// compressibility or a series compliance (a Maxwell element). Needs time.
// Discretized exactly for an input linear over each step (first-order hold):
//   F_k = u_k + (F_{k-1} - u_{k-1}) e - (u_k - u_{k-1}) (tau / dt) (1 - e),
//   e = exp(-dt / tau), u = F_in,
// started at F = F_in at each segment start. (Holding u constant instead
// would bias the fitted tau by dt / 2.) Simulator state: F (N); the
// recursion also carries u_{k-1}.

#include <string>
#include <vector>

#include "model/effects/effect.h"

namespace qcar::model::effects {

struct Lag {
  static constexpr const char* kType = "lag";
  static constexpr const char* kDescription = "first-order lag of the force (time constant tau)";
  static constexpr const char* kSignatureName = "-d(baseline force)/dt";
  static constexpr Stage kStage = Stage::kFilter;
  static constexpr int kStateSize = 1;
  static constexpr int kWorkspaceSize = 2;

  static bool Applicable(const RecordTraits& r, std::string* why_not) {
    if (!r.has_time && why_not) *why_not = "needs a time column";
    return r.has_time && r.t_max > r.t_min;
  }
  static std::vector<ParameterSpec> Parameters(const RecordTraits& r) {
    return {{"time_constant", "s", 0.2 * r.dt_median, 0.05 * (r.t_max - r.t_min), 3 * r.dt_median}};
  }
  static std::vector<Setting> Settings(const RecordTraits&) { return {}; }
  static double Signature(const Sample& s, const RecordTraits&, double*) { return -s.baseline_rate; }

  // The recursion's coefficients over a step dt: e and the hold's tau / dt.
  // They depend on tau and dt only, so a sweep through a record with few
  // distinct steps may compute them once per step length
  // (fit/effect_model.h) and Advance with them, the same numbers as Apply.
  template <typename T>
  struct Step {
    T e, tau_over_dt, one_minus_e;
  };
  template <typename T>
  static Step<T> StepOf(const T& tau, double dt) {
    using std::exp;
    const T e = exp(-dt / tau);
    return {e, tau / dt, 1.0 - e};
  }
  template <typename T>
  static T Advance(const Step<T>& c, const Sample& s, T* state, const T& force) {
    if (s.segment_start) {
      state[0] = force;
    } else {
      state[0] = force + (state[0] - state[1]) * c.e - (force - state[1]) * c.tau_over_dt * c.one_minus_e;
    }
    state[1] = force;
    return state[0];
  }

  template <typename T>
  static T Apply(const double*, const T* p, const Sample& s, T* state, const T& force) {
    if (s.segment_start) return Advance(Step<T>{}, s, state, force);
    return Advance(StepOf(p[0], s.dt), s, state, force);
  }

  // Simulator form (sim/quarter_car_effects.h): the ODE the recursion above
  // solves exactly, integrated with the mechanical states by the same RK
  // step. The state is F in the law file's own sign and scale; at rest F = F_in.
  template <typename T, typename S>
  static T SimForce(const double*, const T*, const T* state, const BasicSample<S>&, const T&) {
    return state[0];
  }
  template <typename T, typename S>
  static void SimDerivative(const double*, const T* p, const T* state, const BasicSample<S>&, const T& force,
                            T* derivative) {
    derivative[0] = (force - state[0]) / p[0];
  }
  template <typename T>
  static void SimRest(const double*, const T*, const T& force, T* state) {
    state[0] = force;
  }
};

}  // namespace qcar::model::effects
