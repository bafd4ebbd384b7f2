#pragma once
// Helpers shared by the simulator tests.

#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <vector>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "model/component_model.h"
#include "model/vehicle.h"
#include "sim/simulator.h"
#include "tests/qcar_cli.h"

namespace qcar::sim::testing {

// Options for a run compared with a reference integration: a fixed step and
// no step-doubling error estimate (it would double the work and the
// comparison is the check).
inline SimulationOptions FixedStepOptions(double t_end, double dt) {
  SimulationOptions options;
  options.t_end = t_end;
  options.dt = dt;
  options.estimate_error = false;
  return options;
}

// A vehicle with inline linear laws through the origin (no preloads), from
// the same JSON path a user's file takes.
inline model::Vehicle LinearVehicle(double ms, double mus, double k, double c, double kt,
                                    double gravity = 9.80665) {
  const nlohmann::json json = {
      {"schema", "qcar.vehicle"},
      {"version", 1},
      {"name", "linear"},
      {"sprung_mass", ms},
      {"unsprung_mass", mus},
      {"gravity", gravity},
      {"spring", {{"law", {{"coefficients_si", {0.0, k}}}}}},
      {"damper", {{"law", {{"coefficients_si", {0.0, c}}}}}},
      {"tire", {{"law", {{"coefficients_si", {0.0, kt}}}}}},
  };
  return model::ResolveVehicle(model::VehicleDefinitionFromJson(json, "test", ""));
}

// Effect terms as `qcar identify` writes them, for models with effects.
// An effect with one parameter.
inline model::EffectTerm OneParameterTerm(const std::string& type, const std::string& name, double value,
                                          const std::string& unit) {
  model::EffectTerm t;
  t.type = type;
  t.parameter_names = {name};
  t.parameters = {value};
  t.parameter_units = {unit};
  return t;
}

inline model::EffectTerm Lag(double tau) { return OneParameterTerm("lag", "time_constant", tau, "s"); }

// The general Bouc-Wen hysteresis (model/effects/bouc_wen.h).
inline model::EffectTerm BoucWen(double alpha, double beta_gamma, double beta_delta, double nu, double z_ref) {
  model::EffectTerm t;
  t.type = "bouc_wen";
  t.parameter_names = {"alpha", "beta_gamma", "beta_delta", "nu"};
  t.parameters = {alpha, beta_gamma, beta_delta, nu};
  t.parameter_units = {"N/m", "1/m", "1/m", "1"};
  t.setting_names = {"reference_force"};
  t.settings = {z_ref};
  t.setting_units = {"N"};
  return t;
}

// rate_dependence: c times the law input's rate (on a tire, tire damping
// c de/dt, c in N*s/m).
inline model::EffectTerm RateDependence(double c) {
  return OneParameterTerm("rate_dependence", "coefficient", c, "N*s/m");
}

inline model::EffectTerm Dahl(double force, double rho) {
  model::EffectTerm t;
  t.type = "hysteresis";
  t.parameter_names = {"force", "rho"};
  t.parameters = {force, rho};
  t.parameter_units = {"N", "1/m"};
  return t;
}

// The complex amplitude a + i b of x = a sin(w t) + b cos(w t) (w = 2 pi f)
// over the last `samples` samples of x (whole periods, the last sample
// closing the window): x = |H| R sin(w t + arg H) for a road R sin(w t).
inline std::complex<double> ProjectOnSine(const std::vector<double>& t, const std::vector<double>& x, double f,
                                          std::size_t samples) {
  const double w = 2 * std::numbers::pi * f;
  const std::size_t start = x.size() - 1 - samples;
  double sin_part = 0, cos_part = 0;
  for (std::size_t i = start; i < start + samples; ++i) {
    sin_part += x[i] * std::sin(w * t[i]);
    cos_part += x[i] * std::cos(w * t[i]);
  }
  const double n = static_cast<double>(samples);
  return {2 * sin_part / n, 2 * cos_part / n};
}

// The shared CLI runner (tests/qcar_cli.h).
using qcar::testing::CommandResult;
using qcar::testing::RunQcar;

// A fresh directory under the system temp dir for one test's files.
inline std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("qcar-sim-test-" + name + "-" +
                                                             std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Classical RK4 written out for reference runs (sharing no code with the
// simulator): dy/dt = derivative(y, t) from y0 at t = 0, at a quarter of dt;
// the states at multiples of dt, y0 first.
template <std::size_t N, typename Derivative>
std::vector<std::array<double, N>> ReferenceRk4(const Derivative& derivative, std::array<double, N> y, double t_end,
                                                double dt) {
  using Y = std::array<double, N>;
  const int substeps = 4, steps = static_cast<int>(std::lround(t_end / dt));
  const double h = dt / substeps;
  std::vector<Y> states{y};
  for (int n = 0; n < steps * substeps; ++n) {
    const double t = n * h;
    Y stage;
    const Y k1 = derivative(y, t);
    for (std::size_t i = 0; i < N; ++i) stage[i] = y[i] + h / 2 * k1[i];
    const Y k2 = derivative(stage, t + h / 2);
    for (std::size_t i = 0; i < N; ++i) stage[i] = y[i] + h / 2 * k2[i];
    const Y k3 = derivative(stage, t + h / 2);
    for (std::size_t i = 0; i < N; ++i) stage[i] = y[i] + h * k3[i];
    const Y k4 = derivative(stage, t + h);
    for (std::size_t i = 0; i < N; ++i) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    if ((n + 1) % substeps == 0) states.push_back(y);
  }
  return states;
}

// The reference run of a test car with a linear tire, written out here and
// sharing no code with the simulator: the quarter car's equations, the
// suspension force (spring plus damper) given by the test as a function of
// the state y = {x_s, v_s, x_u, v_u} and the time, a tire kt that only
// pushes (static compression e0), the road a sin(2 pi f t), classical RK4 at
// a quarter of dt. Returns the states at multiples of dt, t = 0 (rest) first.
template <typename Suspension>
std::vector<std::array<double, 4>> LinearTireCarReference(const Suspension& suspension, double ms, double mus,
                                                          double kt, double g, double e0, double amplitude,
                                                          double frequency, double t_end, double dt) {
  using Y = std::array<double, 4>;
  const auto road = [&](double t) { return amplitude * std::sin(2 * std::numbers::pi * frequency * t); };
  const auto derivative = [&](const Y& y, double t) {
    const double s = suspension(y, t);
    const double e = e0 + road(t) - y[2];
    const double contact = e > 0 ? kt * e : 0.0;
    return Y{y[1], s / ms - g, y[3], (contact - s) / mus - g};
  };
  return ReferenceRk4(derivative, Y{}, t_end, dt);
}

// The rows of a `qcar sim --out` series, header dropped.
inline std::vector<std::string> SeriesRows(const std::string& text) {
  std::vector<std::string> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
}

// A run whose schedule steps at `step` (s) against the run held at the value
// before the step: the same rows before `step` - 1 ms, different rows after
// `differ_from` (and more than 100 of each).
inline void ExpectSameBeforeAndDifferentAfterTheStep(const std::string& stepped, const std::string& held,
                                                     double step = 0.5, double differ_from = 0.6) {
  const std::vector<std::string> s = SeriesRows(stepped), z = SeriesRows(held);
  ASSERT_EQ(s.size(), z.size());
  std::size_t same_before = 0, differ_after = 0, before = 0, after = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = std::stod(s[i].substr(0, s[i].find(',')));
    if (t < step - 1e-3) {
      ++before;
      same_before += s[i] == z[i];
    } else if (t > differ_from) {
      ++after;
      differ_after += s[i] != z[i];
    }
  }
  EXPECT_GT(before, 100u);
  EXPECT_GT(after, 100u);
  EXPECT_EQ(same_before, before);
  EXPECT_EQ(differ_after, after);
}

}  // namespace qcar::sim::testing
