// The oscillator structure (sim/oscillator.h) on the RK engine, and the
// input reconstruction between samples (sim/sampled_input.h), checked
// against analytic solutions.

#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "sim/oscillator.h"
#include "sim/runge_kutta.h"
#include "sim/sampled_input.h"

namespace qcar::sim {
namespace {

OscillatorLaw<double> Linear(double m, double c, double k) {
  OscillatorLaw<double> law;
  law.mass = m;
  law.spring[0] = k;
  law.damper[0] = c;
  return law;
}

// The free response of m y'' + c y' + k y = 0 from y(0) = 1, y'(0) = 0.
double FreeResponse(double m, double c, double k, double t) {
  const double wn = std::sqrt(k / m), zeta = c / (2 * std::sqrt(k * m));
  const double wd = wn * std::sqrt(1 - zeta * zeta);
  return std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
}

double FreeRunError(int substeps) {
  const double m = 2, c = 10, k = 5e4, fs = 750;
  const Oscillator<double, 2> system(Linear(m, c, k));
  const std::vector<double> u(1500, 0.0);
  const std::vector<double> table = TabulateStageInputs<ClassicRk4>(u, 0, u.size(), substeps, InputHold::kLinear);
  std::array<double, 2> x = {1.0, 0.0};
  double worst = 0;
  RunSampled<ClassicRk4>(system, table.data(), u.size(), substeps, 1 / fs, x, [&](std::size_t i, const auto& state) {
    worst = std::max(worst, std::abs(state[0] - FreeResponse(m, c, k, static_cast<double>(i) / fs)));
    return true;
  });
  return worst;
}

TEST(Oscillator, FreeResponseConvergesAtFourthOrder) {
  // omega_n h = 0.30, 0.15, 0.075 per step over 2 s (71 periods).
  const double e1 = FreeRunError(1), e2 = FreeRunError(2), e4 = FreeRunError(4);
  RecordProperty("free_run_error_1_2_4_substeps", std::to_string(e1) + " " + std::to_string(e2) + " " + std::to_string(e4));
  EXPECT_LT(e2, 1e-3);
  EXPECT_NEAR(std::log2(e1 / e2), 4.0, 0.4);
  EXPECT_NEAR(std::log2(e2 / e4), 4.0, 0.4);
}

// The steady-state response to a sine at 30 Hz sampled at 750 Hz (25
// samples per period), against the transfer function 1 / (k - m w^2 + i c w):
// the cubic input hold is accurate to 1e-4, the linear hold loses h^2 w^2 / 12
// of the amplitude on average (0.5 %), the zero-order hold adds half a sample
// of delay.
double SineResponseError(InputHold hold) {
  const double m = 2, c = 10, k = 5e4, fs = 750, f = 30, w = 2 * std::numbers::pi * f;
  const Oscillator<double, 2> system(Linear(m, c, k));
  const int n = 6000;
  std::vector<double> u(n);
  for (int i = 0; i < n; ++i) u[static_cast<std::size_t>(i)] = std::sin(w * i / fs);
  const std::vector<double> table = TabulateStageInputs<ClassicRk4>(u, 0, u.size(), 8, hold);
  const std::complex<double> g = 1.0 / std::complex<double>(k - m * w * w, c * w);
  std::array<double, 2> x = {std::imag(g), std::real(g) * w};  // y = Im(g e^{iwt}) at t = 0
  double worst = 0;
  RunSampled<ClassicRk4>(system, table.data(), u.size(), 8, 1 / fs, x, [&](std::size_t i, const auto& state) {
    const double t = static_cast<double>(i) / fs;
    const double exact = std::imag(g * std::exp(std::complex<double>(0, w * t)));
    if (i > 10 && i + 10 < u.size()) worst = std::max(worst, std::abs(state[0] - exact));
    return true;
  });
  return worst / std::abs(g);
}

TEST(SampledInput, CubicHoldIsTheAccurateOneForBandLimitedInput) {
  const double cubic = SineResponseError(InputHold::kCubic);
  const double linear = SineResponseError(InputHold::kLinear);
  const double zoh = SineResponseError(InputHold::kZeroOrder);
  RecordProperty("relative_error_cubic_linear_zoh",
                 std::to_string(cubic) + " " + std::to_string(linear) + " " + std::to_string(zoh));
  EXPECT_LT(cubic, 2e-4);
  EXPECT_GT(linear, 10 * cubic);
  EXPECT_GT(zoh, 10 * linear);
}

TEST(SampledInput, HoldsInterpolateAsStated) {
  std::vector<double> u;
  for (int i = 0; i < 12; ++i) u.push_back(0.5 * i * i - 2.0 * i + 1.0);  // a quadratic
  const int substeps = 2;
  for (InputHold hold : {InputHold::kZeroOrder, InputHold::kLinear, InputHold::kCubic}) {
    const std::vector<double> table = TabulateStageInputs<ClassicRk4>(u, 2, 8, substeps, hold);
    ASSERT_EQ(table.size(), 7u * substeps * ClassicRk4::kStages);
    for (int k = 0; k < 7; ++k) {
      for (int j = 0; j < substeps; ++j) {
        for (int i = 0; i < ClassicRk4::kStages; ++i) {
          const double s = (j + ClassicRk4::C[i]) / substeps;
          const double x = 2 + k + s;
          const double v = table[static_cast<std::size_t>((k * substeps + j) * ClassicRk4::kStages + i)];
          const double u0 = u[static_cast<std::size_t>(2 + k)], u1 = u[static_cast<std::size_t>(3 + k)];
          if (hold == InputHold::kZeroOrder) {
            EXPECT_EQ(v, u0);
          } else if (hold == InputHold::kLinear) {
            EXPECT_DOUBLE_EQ(v, u0 + s * (u1 - u0));
          } else {
            EXPECT_NEAR(v, 0.5 * x * x - 2 * x + 1, 1e-9);  // the spline through a quadratic is the quadratic
          }
        }
      }
    }
  }
  EXPECT_EQ(ParseInputHold("cubic"), InputHold::kCubic);
  EXPECT_THROW(ParseInputHold("spline"), std::invalid_argument);
}

TEST(Oscillator, EffectsRunThroughTheLibraryChain) {
  // A Coulomb friction term (memoryless) and a Dahl term (one state) as the
  // effect headers define them: R = k y + c v + Fc tanh(v / vs) + kw z.
  OscillatorLaw<double> law = Linear(2, 10, 5e4);
  const double coulomb_settings[1] = {0};
  const double coulomb[2] = {3.0, 0.01};
  law.AddEffect(*model::effects::FindEffectType("coulomb_friction"), coulomb_settings, 0, coulomb, 2);
  const double dahl[2] = {5.0, 300.0};
  law.AddEffect(*model::effects::FindEffectType("hysteresis"), coulomb_settings, 0, dahl, 2);
  law.SortByStage();
  ASSERT_EQ(law.effect_states, 1);
  const Oscillator<double, 3> system(law);
  const std::array<double, 3> x = {1e-3, 0.2, 0.4};
  std::array<double, 3> dx{};
  system(x, 7.0, dx);
  const double restoring = 5e4 * 1e-3 + 10 * 0.2 + 3.0 * std::tanh(0.2 / 0.01) + 5.0 * 0.4;
  EXPECT_NEAR(dx[1], (7.0 - restoring) / 2, 1e-12);
  EXPECT_NEAR(dx[2], 300.0 * (0.2 - 0.2 * 0.4), 1e-12);
  EXPECT_EQ(dx[0], 0.2);
}

}  // namespace
}  // namespace qcar::sim
