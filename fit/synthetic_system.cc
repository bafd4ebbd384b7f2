#include "fit/synthetic_system.h"

#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <stdexcept>

#include <boost/numeric/odeint.hpp>

namespace qcar::fit {
namespace {

using State = std::array<double, 4>;  // y, y', Dahl z, Bouc-Wen z / z_scale

// sum_k A cos(k w1 t + phi_k) over the lines k = first..last of the grid
// f = k f1: the real part of the polynomial sum_k A e^{i phi_k} z^k in
// z = e^{i w1 t}, evaluated by Horner's rule (one complex exponential per
// call instead of one cosine per line; rounding about 1e-13 of A).
struct Multisine {
  double fundamental = 0;  // f1, Hz
  int first = 0;
  std::vector<std::complex<double>> coefficients;  // for k = first, first + 1, ...
  double operator()(double t) const {
    const std::complex<double> z = std::polar(1.0, 2 * std::numbers::pi * fundamental * t);
    std::complex<double> sum = 0;
    for (auto it = coefficients.rbegin(); it != coefficients.rend(); ++it) sum = sum * z + *it;
    return std::real(sum * std::pow(z, first));
  }
};

struct Truth {
  const SyntheticOscillatorSpec& s;
  const Multisine& input;
  double z_scale;  // Bouc-Wen's z is integrated as z / z_scale, of the order of y, for the error control

  void operator()(const State& x, State& dxdt, double t) const {
    const double y = x[0], v = x[1];
    double force = s.k1 * y + s.k2 * y * y + s.k3 * y * y * y + s.c1 * v + s.c3 * v * v * v;
    if (s.coulomb_force != 0) force += s.coulomb_force * std::tanh(v / s.coulomb_velocity);
    force += s.dahl_force * x[2];
    force += x[3] * z_scale;
    double drive = input(t) + s.offset;
    if (s.disturbance_amplitude != 0) {
      drive += s.disturbance_amplitude * std::sin(2 * std::numbers::pi * s.disturbance_frequency * t);
    }
    dxdt[0] = v;
    dxdt[1] = (drive - force) / s.mass;
    dxdt[2] = s.dahl_rho * (v - std::abs(v) * x[2]);
    const double z = x[3] * z_scale;
    const double power = z == 0 ? 0.0 : std::pow(std::abs(z), s.bw_nu);
    const double power_minus_one_z = z == 0 ? 0.0 : power / std::abs(z) * z;
    dxdt[3] = (s.bw_alpha * v - s.bw_beta * (s.bw_gamma * std::abs(v) * power_minus_one_z + s.bw_delta * v * power)) /
              z_scale;
  }
};

}  // namespace

SyntheticSystemRecord GenerateOscillatorRecord(const SyntheticOscillatorSpec& spec) {
  if (!(spec.mass > 0) || !(spec.sample_rate > 0) || spec.samples < 16 || !(spec.f_high > spec.f_low) ||
      !(spec.f_low >= 0) || !(spec.input_rms >= 0) || !(spec.noise_sigma >= 0)) {
    throw std::invalid_argument("GenerateOscillatorRecord: invalid spec");
  }
  std::mt19937_64 random(spec.seed);
  std::uniform_real_distribution<double> uniform(0.0, 2 * std::numbers::pi);
  Multisine input;
  input.fundamental = spec.sample_rate / spec.samples;
  std::vector<double> phases;
  for (int k = 1; k < spec.samples / 2; ++k) {
    const double f = k * input.fundamental;
    if (f < spec.f_low || f > spec.f_high) continue;
    if (phases.empty()) input.first = k;
    phases.push_back(uniform(random));
  }
  if (phases.empty()) throw std::invalid_argument("GenerateOscillatorRecord: no line in the band");
  // Each line cos(...) has mean square 1/2.
  const double amplitude = spec.input_rms / std::sqrt(0.5 * static_cast<double>(phases.size()));
  for (double phase : phases) input.coefficients.push_back(std::polar(amplitude, phase));

  SyntheticSystemRecord out;
  const double dt = 1 / spec.sample_rate;
  // Tolerances relative to the response's scale: the static deflection under the input's RMS.
  const double scale = spec.input_rms / std::max(std::abs(spec.k1) + std::abs(spec.bw_alpha), 1e-300);
  using Stepper = boost::numeric::odeint::runge_kutta_dopri5<State>;
  auto stepper = boost::numeric::odeint::make_controlled(1e-11 * scale, 1e-11, Stepper());
  const Truth truth{spec, input, std::max(std::abs(spec.bw_alpha), 1.0)};
  State x{0, 0, 0, 0};
  double t = 0;
  double h = dt / 20;
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int k = 0; k < spec.samples; ++k) {
    const double target = k * dt;
    while (t < target) {
      if (t + h > target) h = target - t;
      if (stepper.try_step(truth, x, t, h) == boost::numeric::odeint::fail) continue;
      if (!std::isfinite(x[0])) throw std::invalid_argument("GenerateOscillatorRecord: the truth diverges");
    }
    t = target;  // exactly on the grid
    h = std::max(h, dt / 1000);
    out.t.push_back(target);
    out.u.push_back(input(target));
    out.y_clean.push_back(x[0]);
    out.y.push_back(x[0] + (spec.noise_sigma > 0 ? spec.noise_sigma * noise(random) : 0.0));
  }
  return out;
}

}  // namespace qcar::fit
