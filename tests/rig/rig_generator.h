#pragma once
// An independent quarter-car rig: the synthetic truth the quarter-car
// identification (fit/rig_identify.h) is tested against, and the record
// generator of experiments/rig/.
//
// Independent of what it checks: its own equations of motion, its own static
// equilibrium (bisection), its own effect formulas (hard ramps instead of
// the library's smoothed ones), and its own integrator, the fifth-order
// Dormand-Prince solution (Dormand & Prince 1980, the 5th-order weights of
// their 5(4) pair, no step control) at `substeps` steps per output sample,
// not qcar's RK4. The road is a multisine, evaluated exactly at every stage,
// and so is its slope (its analytic derivative), which tire damping reads.
// Sensor noise: Gaussian, independent per channel (std::mt19937_64 and
// std::normal_distribution, seeded).
//
// Coordinates: upward displacements from static equilibrium; suspension
// compression z = z0 + x_u - x_s, tire compression e = e0 + r - x_u;
// laws push the ends apart; the tire cannot pull and leaves the post when
// e <= 0 (lift-off).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace qcar::testing {

struct RigTruth {
  double sprung_mass = 300, unsprung_mass = 40, gravity = 9.80665;
  std::vector<double> spring{0, 20000, 0, 2.0e6};   // N, ascending powers of compression (m), about z = 0
  std::vector<double> damper{0, 1500, 400, 0};       // N, of shortening rate (m/s)
  std::vector<double> tire{0, 200000, 3.0e5};        // N, of compression (m)
  // Effects the vehicle file does not have (zero: absent).
  double bump_force = 0, bump_threshold = 0, bump_length = 0.05, bump_power = 2;  // spring, above its threshold (m, from free length)
  double spring_friction = 0, damper_friction = 0, friction_velocity = 0.01;       // N, m/s
  double damper_lag = 0;                                                           // s
  double damper_dahl_force = 0, damper_dahl_rho = 0;                               // N, 1/m
  double spring_dahl_force = 0, spring_dahl_rho = 0;                               // N, 1/m
  // Tire damping c de/dt on the tire's deflection rate de/dt = dr/dt - v_u
  // (N*s/m), added to the tire's law before the contact rule (no pull).
  double tire_damping = 0;
  // Out of library: a top mount, a mass between the strut and the body on a
  // spring and damper of its own (a series compliance with its own state).
  double mount_stiffness = 0, mount_damping = 0, mount_mass = 2;
};

struct RigNoise {
  double road = 2e-6, a_s = 0.03, a_u = 0.15, x_s = 5e-5, x_u = 5e-5, susp_travel = 5e-5, tire_force = 8;  // SI
};

struct RigRun {
  double duration = 20, sample_rate = 500;
  int substeps = 10;
  double rest = 0.3;          // s at rest before the road moves
  double amplitude = 0.012;   // m, RMS of the multisine
  double f_low = 0.5, f_high = 18;  // Hz
  unsigned seed = 1;
};

struct RigColumnsOut {
  std::vector<double> t, road, a_s, a_u, x_s, x_u, susp_travel, tire_force;  // noisy, SI
  std::vector<double> clean_a_s, clean_a_u, clean_susp_travel, clean_tire_force;
  int lift_off_samples = 0;
};

namespace rig_internal {

inline double Poly(const std::vector<double>& c, double x) {
  double s = 0;
  for (std::size_t k = c.size(); k-- > 0;) s = s * x + c[k];
  return s;
}

// x with Poly(c, x) = target on [lo, hi] (Poly increasing), bisection.
inline double Solve(const std::vector<double>& c, double target, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (Poly(c, mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct Multisine {
  std::vector<double> amplitude, omega, phase;
  double rest = 0;
  double operator()(double t) const {
    if (t <= rest) return 0;
    const double u = t - rest;
    const double window = u < 1.0 ? 0.5 * (1 - std::cos(std::numbers::pi * u)) : 1.0;  // 1 s fade-in
    double s = 0;
    for (std::size_t i = 0; i < omega.size(); ++i) s += amplitude[i] * (std::sin(omega[i] * u + phase[i]) - std::sin(phase[i]));
    return window * s;
  }
  // d/dt of operator(): (window s)' = window' s + window s'.
  double Slope(double t) const {
    if (t <= rest) return 0;
    const double u = t - rest;
    const double window = u < 1.0 ? 0.5 * (1 - std::cos(std::numbers::pi * u)) : 1.0;
    const double window_rate = u < 1.0 ? 0.5 * std::numbers::pi * std::sin(std::numbers::pi * u) : 0.0;
    double s = 0, s_rate = 0;
    for (std::size_t i = 0; i < omega.size(); ++i) {
      s += amplitude[i] * (std::sin(omega[i] * u + phase[i]) - std::sin(phase[i]));
      s_rate += amplitude[i] * omega[i] * std::cos(omega[i] * u + phase[i]);
    }
    return window_rate * s + window * s_rate;
  }
};

}  // namespace rig_internal

// Generates the record. States: x_s, v_s, x_u, v_u, lag force, the damper's
// Dahl z, mount mass position and velocity, the spring's Dahl z.
inline RigColumnsOut GenerateRig(const RigTruth& truth, const RigRun& run, const RigNoise& noise) {
  using namespace rig_internal;
  using State = std::array<double, 9>;
  const double g = truth.gravity;
  const bool mount = truth.mount_stiffness > 0;
  // Static equilibrium: the strut carries the body (and the mount mass), the tire the corner.
  const double body_load = (truth.sprung_mass + (mount ? truth.mount_mass : 0)) * g;
  const double bump_rest = 0;  // thresholds are set beyond the static point
  const double z0 = Solve(truth.spring, body_load - truth.damper[0] - bump_rest, -0.5, 0.5);
  const double e0 = Solve(truth.tire, (truth.sprung_mass + truth.unsprung_mass + (mount ? truth.mount_mass : 0)) * g, 0.0, 0.5);
  const double mount_d0 = mount ? (truth.sprung_mass * g) / truth.mount_stiffness : 0;  // mount compression at rest
  std::mt19937_64 engine(run.seed);
  Multisine road;
  road.rest = run.rest;
  {
    std::uniform_real_distribution<double> phase(0, 2 * std::numbers::pi);
    const int lines = 60;
    double power = 0;
    for (int i = 0; i < lines; ++i) {
      const double f = run.f_low * std::pow(run.f_high / run.f_low, i / double(lines - 1));
      road.omega.push_back(2 * std::numbers::pi * f);
      road.amplitude.push_back(1 / f);  // displacement falling as 1/f (velocity spectrum flat)
      road.phase.push_back(phase(engine));
      power += 0.5 / (f * f);
    }
    for (double& a : road.amplitude) a *= run.amplitude / std::sqrt(power);
  }
  const auto tire_force = [&](double e, double e_rate) {
    return e > 0 ? std::max(0.0, Poly(truth.tire, e) + truth.tire_damping * e_rate) : 0.0;
  };
  const auto strut = [&](const State& y, double top_x, double top_v, State* d) {
    // Compression of the strut between the wheel and its top (the body, or the mount mass).
    const double z = z0 + y[2] - top_x, zdot = y[3] - top_v;
    double spring = Poly(truth.spring, z);
    if (truth.bump_force > 0) {
      const double depth = std::max(0.0, z - truth.bump_threshold) / truth.bump_length;
      spring += truth.bump_force * std::pow(depth, truth.bump_power);
    }
    spring += truth.spring_friction * std::tanh(zdot / truth.friction_velocity);
    if (truth.spring_dahl_force > 0) {
      spring += truth.spring_dahl_force * y[8];
      if (d) (*d)[8] = truth.spring_dahl_rho * (zdot - std::abs(zdot) * y[8]);
    }
    double damper = Poly(truth.damper, zdot) + truth.damper_friction * std::tanh(zdot / truth.friction_velocity);
    if (truth.damper_dahl_force > 0) {
      damper += truth.damper_dahl_force * y[5];
      if (d) (*d)[5] = truth.damper_dahl_rho * (zdot - std::abs(zdot) * y[5]);
    }
    if (truth.damper_lag > 0) {
      if (d) (*d)[4] = (damper - y[4]) / truth.damper_lag;
      damper = y[4];
    }
    return spring + damper;
  };
  const auto rhs = [&](double t, const State& y, State& d) {
    d = State{};
    const double r = road(t);
    const double top_x = mount ? y[6] : y[0], top_v = mount ? y[7] : y[1];
    const double f_strut = strut(y, top_x, top_v, &d);
    const double f_tire = tire_force(e0 + r - y[2], road.Slope(t) - y[3]);
    d[0] = y[1];
    d[2] = y[3];
    d[3] = (f_tire - f_strut) / truth.unsprung_mass - g;
    if (mount) {
      // mount compression = d0 + x_m - x_s; it pushes the body up and the mount mass down.
      const double f_mount = truth.mount_stiffness * (mount_d0 + y[6] - y[0]) + truth.mount_damping * (y[7] - y[1]);
      d[1] = f_mount / truth.sprung_mass - g;
      d[6] = y[7];
      d[7] = (f_strut - f_mount) / truth.mount_mass - g;
    } else {
      d[1] = f_strut / truth.sprung_mass - g;
    }
  };
  // Dormand-Prince 5th-order weights.
  static constexpr double a21 = 1.0 / 5, a31 = 3.0 / 40, a32 = 9.0 / 40, a41 = 44.0 / 45, a42 = -56.0 / 15,
                          a43 = 32.0 / 9, a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                          a54 = -212.0 / 729, a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                          a64 = 49.0 / 176, a65 = -5103.0 / 18656, b1 = 35.0 / 384, b3 = 500.0 / 1113,
                          b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
  State y{};
  {
    // Effects at rest: the lag holds the static damper force (zero rate).
    y[4] = Poly(truth.damper, 0.0);
  }
  const double dt = 1 / run.sample_rate, h = dt / run.substeps;
  const int n = static_cast<int>(std::lround(run.duration * run.sample_rate));
  RigColumnsOut out;
  std::normal_distribution<double> gauss(0, 1);
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    State d;
    rhs(t, y, d);
    const double r = road(t);
    const double f_tire = tire_force(e0 + r - y[2], road.Slope(t) - y[3]);
    if (!(e0 + r - y[2] > 0)) ++out.lift_off_samples;
    out.t.push_back(t);
    out.clean_a_s.push_back(d[1]);
    out.clean_a_u.push_back(d[3]);
    out.clean_susp_travel.push_back(y[0] - y[2]);
    out.clean_tire_force.push_back(f_tire);
    out.road.push_back(r + noise.road * gauss(engine));
    out.a_s.push_back(d[1] + noise.a_s * gauss(engine));
    out.a_u.push_back(d[3] + noise.a_u * gauss(engine));
    out.x_s.push_back(y[0] + noise.x_s * gauss(engine));
    out.x_u.push_back(y[2] + noise.x_u * gauss(engine));
    out.susp_travel.push_back(y[0] - y[2] + noise.susp_travel * gauss(engine));
    out.tire_force.push_back(f_tire + noise.tire_force * gauss(engine));
    for (int j = 0; j < run.substeps; ++j) {
      const double s = t + j * h;
      State k1, k2, k3, k4, k5, k6, w;
      rhs(s, y, k1);
      for (std::size_t i = 0; i < y.size(); ++i) w[i] = y[i] + h * a21 * k1[i];
      rhs(s + h / 5, w, k2);
      for (std::size_t i = 0; i < y.size(); ++i) w[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
      rhs(s + 3 * h / 10, w, k3);
      for (std::size_t i = 0; i < y.size(); ++i) w[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
      rhs(s + 4 * h / 5, w, k4);
      for (std::size_t i = 0; i < y.size(); ++i) w[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
      rhs(s + 8 * h / 9, w, k5);
      for (std::size_t i = 0; i < y.size(); ++i) w[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
      rhs(s + h, w, k6);
      for (std::size_t i = 0; i < y.size(); ++i) y[i] += h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]);
    }
  }
  return out;
}

// The truth of one named case (experiments/rig/make_rig_record --effect, the
// tests): none, spring_bump_stop, spring_friction, spring_hysteresis,
// damper_friction, damper_lag, damper_hysteresis, tire_damping, top_mount.
// False for an unknown name.
inline bool RigTruthFor(const std::string& effect, RigTruth* t) {
  *t = RigTruth{};
  if (effect == "spring_bump_stop") {
    // The static compression is 0.0852 m: the stop engages 6 mm above it.
    t->bump_force = 3000;
    t->bump_threshold = 0.091;
    t->bump_length = 0.02;
  } else if (effect == "spring_friction") {
    t->spring_friction = 60;
  } else if (effect == "spring_hysteresis") {
    // A Dahl loop in the spring (interleaf or bushing friction), the same
    // size as the damper case's.
    t->spring_dahl_force = 80;
    t->spring_dahl_rho = 400;
  } else if (effect == "damper_friction") {
    t->damper_friction = 60;
  } else if (effect == "damper_lag") {
    t->damper_lag = 0.008;
  } else if (effect == "damper_hysteresis") {
    t->damper_dahl_force = 80;
    t->damper_dahl_rho = 400;
  } else if (effect == "tire_damping") {
    // About 7 % of the wheel-hop mode's critical damping on the tire
    // (2 sqrt(kt m_u) = 5.7 kN*s/m): a quasi-static tire test cannot show it.
    t->tire_damping = 400;
  } else if (effect == "top_mount") {
    t->mount_stiffness = 1.5e5;
    t->mount_damping = 300;
  } else if (effect != "none") {
    return false;
  }
  return true;
}

// A vehicle file with the truth's laws inline (and none of its effects).
// The polynomials are about the free length (compression z from 0).
inline std::string RigVehicleJson(const RigTruth& truth) {
  const auto list = [](const std::vector<double>& c) {
    std::string s = "[";
    char b[64];
    for (std::size_t i = 0; i < c.size(); ++i) {
      std::snprintf(b, sizeof b, "%s%.17g", i ? ", " : "", c[i]);
      s += b;
    }
    return s + "]";
  };
  char head[256];
  std::snprintf(head, sizeof head, "{\"schema\": \"qcar.vehicle\", \"version\": 1, \"name\": \"rig-truth\", "
                "\"description\": \"test vehicle\", \"sources\": [], \"sprung_mass\": %.17g, \"unsprung_mass\": %.17g, "
                "\"gravity\": %.17g,", truth.sprung_mass, truth.unsprung_mass, truth.gravity);
  return std::string(head) + " \"spring\": {\"law\": {\"coefficients_si\": " + list(truth.spring) +
         "}}, \"damper\": {\"law\": {\"coefficients_si\": " + list(truth.damper) +
         "}}, \"tire\": {\"law\": {\"coefficients_si\": " + list(truth.tire) + "}}}\n";
}

}  // namespace qcar::testing
