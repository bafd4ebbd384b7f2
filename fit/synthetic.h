#pragma once
// Synthetic component test records with a known truth, for testing the
// identification loop on data with an undeclared effect.
//
// Tests: a damper dyno runs sine displacement segments d = A sin(2 pi f t)
// (one segment per frequency, separated by a pause, so the time column has
// gaps), the input is the velocity; a spring or tire rig runs load/unload
// strokes x = mid - half cos(2 pi f t) between two deflections. The output is
// a polynomial in the input plus the effects of the spec, plus white Gaussian
// noise of standard deviation sigma, and optionally a rig vibration (a sine
// at a fixed frequency, outside the effect library).
//
// The physics here is written independently of model/effects/: the rate,
// acceleration and displacement are analytic; stateful effects (lag, Dahl
// hysteresis) are integrated by classical Runge-Kutta with 16 substeps per
// sample; thresholds, the friction sign and the floor are exact (no
// smoothing) unless the effect's definition below says otherwise. So a
// mistake in an effect's header cannot be reproduced by the generator.
//
// Effects and their truth parameters (SI):
//   asymmetry            {k}: + k max(x, 0)
//   coulomb_friction     {Fc, vs}: + Fc tanh(v / vs), v the component's velocity
//   lag                  {tau}: tau dF/dt + F = F_static
//   hysteresis           {kw, rho}: + kw z, dz/dt = rho (v - |v| z), z(0) = 0
//   bouc_wen             {alpha, beta, gamma, delta, nu}: + z, the benchmark's form
//                         dz/dt = alpha v - beta (gamma |v| |z|^(nu-1) z + delta v |z|^nu), z(0) = 0
//   bump_stop            {k, x_t, p}: + k max(x - x_t, 0)^p  (k < 0 with x_t
//                         below the range start is not used: upper end only)
//   lift_off             {floor}: F = max(F, floor)
//   rate_dependence      {c}: + c dx/dt
//   position_dependence  {k}: + k d, d the displacement
//   drift                {r}: F (1 + r (t - t_mid))

#include <cstdint>
#include <string>
#include <vector>

#include "model/component_model.h"

namespace qcar::fit {

struct TrueEffect {
  std::string type;
  std::vector<double> parameters;
};

struct SyntheticSpec {
  model::ComponentKind component = model::ComponentKind::kDamper;
  std::vector<double> polynomial;     // raw ascending coefficients in the SI input
  std::vector<double> frequencies;    // Hz, one segment each
  std::vector<double> amplitudes;     // damper: displacement amplitude per segment, m
  double x_low = 0, x_high = 0;       // spring/tire: stroke range, m
  double cycles = 4;                  // per segment
  double sample_rate = 200;           // Hz
  double pause = 0.5;                 // s between segments
  std::vector<TrueEffect> effects;
  double noise_sigma = 1;             // N
  double vibration_amplitude = 0;     // N
  double vibration_frequency = 0;     // Hz
  std::uint32_t seed = 1;

  bool IsValid(std::string* error) const;
};

struct SyntheticRecord {
  std::vector<double> t, x, y, displacement;  // SI; x is velocity (damper) or deflection
  std::vector<double> noise_free;             // y without noise and vibration
};

// Throws std::invalid_argument for an invalid spec (unknown effect type,
// wrong parameter count, sizes).
SyntheticRecord GenerateRecord(const SyntheticSpec& spec);

}  // namespace qcar::fit
