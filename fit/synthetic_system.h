#pragma once
// Synthetic records of a driven oscillator with a known truth, for testing
// the system identification (fit/system_identify.h) on data with and without
// undeclared effects.
//
//   m y'' + c1 y' + c3 y'^3 + k1 y + k2 y^2 + k3 y^3 + effects = u(t) + f0 + d(t)
//
// The truth is written here independently of what it checks: its own
// formulas for the effects (not model/effects/), and its own integrator,
// Boost.Odeint's adaptive Dormand-Prince 5(4) (runge_kutta_dopri5 with
// error control, relative and absolute tolerance 1e-11 of the state scale),
// not the project's fixed-step RK4; the input is evaluated analytically at
// every step the integrator takes. So neither the RK engine, the input
// reconstruction nor an effect header of qcar can reproduce a mistake of its
// own in the generator.
//
// Input: a random-phase multisine, equal amplitudes on every line of the
// grid f = k / (N dt) between f_low and f_high, scaled to `input_rms`,
// evaluated exactly (to rounding) at every time the integrator asks for.
// Output: y at the samples, plus white Gaussian noise of standard deviation
// noise_sigma (std::mt19937_64 seeded with `seed`; std::normal_distribution
// of libstdc++).
//
// Effects (truth, SI):
//   coulomb      + Fc tanh(y' / vs)
//   dahl         + kw z,  z' = rho (y' - |y'| z)
//   bouc_wen     + z,     z' = alpha y' - beta (gamma |y'| |z|^(nu-1) z + delta y' |z|^nu)
//   disturbance  d(t) = A sin(2 pi f_d t): an unmeasured force outside every
//                effect of the library (a rig's motor hum)

#include <cstdint>
#include <vector>

namespace qcar::fit {

struct SyntheticOscillatorSpec {
  double mass = 1;
  double offset = 0;
  double k1 = 1e4, k2 = 0, k3 = 0;
  double c1 = 10, c3 = 0;
  double coulomb_force = 0, coulomb_velocity = 0.01;
  double dahl_force = 0, dahl_rho = 0;
  double bw_alpha = 0, bw_beta = 0, bw_gamma = 0, bw_delta = 0, bw_nu = 1;
  double disturbance_amplitude = 0, disturbance_frequency = 0;

  double sample_rate = 500;  // Hz
  int samples = 4000;
  double f_low = 1, f_high = 50;  // Hz
  double input_rms = 10;
  double noise_sigma = 0;
  std::uint64_t seed = 1;
};

struct SyntheticSystemRecord {
  std::vector<double> t, u, y;   // SI; y with noise
  std::vector<double> y_clean;   // y without noise
};

// Throws std::invalid_argument for a spec that cannot be generated.
SyntheticSystemRecord GenerateOscillatorRecord(const SyntheticOscillatorSpec& spec);

}  // namespace qcar::fit
