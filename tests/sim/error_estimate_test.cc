// The simulator's honesty (issue 9): the step-doubling error estimate covers
// forces and is checked against the TRUE error of a linear run, whose exact
// solution comes from the transfer function plus the modal transient
// (Eigen's eigensolver: no code shared with the integrator); an ideal step at
// t > 0 keeps RK4 fourth order; coarse steps are warned about; work limits
// are checked before anything runs.

#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "model/error.h"
#include "model/vehicle.h"
#include "sim/road.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace qcar::sim {
namespace {

using testing::LinearVehicle;
constexpr double kPi = std::numbers::pi;

// The exact response of the linear quarter car from rest to the road
// R sin(w t): y(t) = Im(Y e^{iwt}) + e^{At} (y0 - Im Y), with (iw - A) Y = b R
// (the transfer function at w) and e^{At} from the eigendecomposition of A.
class ExactLinearResponse {
 public:
  ExactLinearResponse(double ms, double mus, double k, double c, double kt, double amplitude, double frequency)
      : w_(2 * kPi * frequency) {
    Eigen::Matrix4d a;
    a << 0, 1, 0, 0,                            //
        -k / ms, -c / ms, k / ms, c / ms,       //
        0, 0, 0, 1,                             //
        k / mus, c / mus, -(k + kt) / mus, -c / mus;
    Eigen::Vector4cd b(0, 0, 0, kt / mus * amplitude);
    const Eigen::Matrix4cd shifted = std::complex<double>(0, w_) * Eigen::Matrix4cd::Identity() - a.cast<std::complex<double>>();
    forced_ = shifted.partialPivLu().solve(b);
    const Eigen::EigenSolver<Eigen::Matrix4d> eigen(a);
    values_ = eigen.eigenvalues();
    vectors_ = eigen.eigenvectors();
    // Modal coordinates of the transient's start: y0 = 0 minus the forced part at t = 0.
    const Eigen::Vector4cd start = -forced_.imag().cast<std::complex<double>>();
    modal_ = vectors_.partialPivLu().solve(start);
  }

  // {x_s, v_s, x_u, v_u} at t.
  Eigen::Vector4d operator()(double t) const {
    const Eigen::Vector4cd forced = forced_ * std::exp(std::complex<double>(0, w_ * t));
    Eigen::Vector4cd transient = Eigen::Vector4cd::Zero();
    for (int m = 0; m < 4; ++m) transient += vectors_.col(m) * (modal_(m) * std::exp(values_(m) * t));
    return forced.imag() + transient.real();
  }

 private:
  double w_;
  Eigen::Vector4cd forced_, values_, modal_;
  Eigen::Matrix4cd vectors_;
};

TEST(ErrorEstimate, ForceEstimatesMatchTheTrueErrorOfALinearRun) {
  const double ms = 300, mus = 40, k = 18000, c = 1200, kt = 180000;
  const double amplitude = 5e-3, frequency = 3.0, t_end = 3.0;
  const QuarterCarSetup setup =
      BuildQuarterCar(LinearVehicle(ms, mus, k, c, kt), ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const Road road = Road::Parse("sine:amplitude=0.005,frequency=3", t_end);
  const ExactLinearResponse exact(ms, mus, k, c, kt, amplitude, frequency);
  for (double dt : {4e-3, 2e-3}) {
    SimulationOptions options;
    options.t_end = t_end;
    options.dt = dt;
    const SimulationSummary run = Simulate(setup, road, options);
    ASSERT_TRUE(run.error.computed);
    double true_tire = 0, true_suspension = 0, true_x_u = 0;
    for (std::size_t i = 0; i < run.series.size(); ++i) {
      const Eigen::Vector4d y = exact(run.series.t[i]);
      const double r = amplitude * std::sin(2 * kPi * frequency * run.series.t[i]);
      // Dynamic forces (the static preloads cancel in the difference).
      const double tire_exact = kt * (r - y(2)) + (ms + mus) * 9.80665;
      const double suspension_exact = k * (y(2) - y(0)) + c * (y(3) - y(1));
      const double suspension_sim = k * -run.series.susp_travel[i] + c * (run.series.v_u[i] - run.series.v_s[i]);
      true_tire = std::max(true_tire, std::abs(run.series.tire_force[i] - tire_exact));
      true_suspension = std::max(true_suspension, std::abs(suspension_sim - suspension_exact));
      true_x_u = std::max(true_x_u, std::abs(run.series.x_u[i] - y(2)));
    }
    std::printf("  dt %.0e: tire force error %.4g N (estimate %.4g), suspension force %.4g N (estimate %.4g), "
                "x_u %.4g m (estimate %.4g)\n",
                dt, true_tire, run.error.tire_force, true_suspension, run.error.suspension_force, true_x_u,
                run.error.x_u);
    EXPECT_NEAR(run.error.tire_force / true_tire, 1.0, 0.2) << "dt " << dt;
    EXPECT_NEAR(run.error.suspension_force / true_suspension, 1.0, 0.2) << "dt " << dt;
    EXPECT_NEAR(run.error.x_u / true_x_u, 1.0, 0.2) << "dt " << dt;
    EXPECT_NEAR(run.error.tire_force_relative, run.error.tire_force / (ms + mus) / 9.80665, 1e-9);
  }
}

SimulationSummary RunStep(const QuarterCarSetup& setup, const Road& road, double dt, bool estimate) {
  SimulationOptions options;
  options.t_end = 1.0;
  options.dt = dt;
  options.estimate_error = estimate;
  return Simulate(setup, road, options);
}

TEST(StepAcrossJump, AnIdealStepAtTGreaterThanZeroKeepsRk4FourthOrder) {
  // The step starts between grid points for every dt tried (0.2345 / dt is
  // never whole), and at a grid point for none.
  const QuarterCarSetup setup = BuildQuarterCar(model::ResolveVehicle(model::LoadVehicleDefinition("light")),
                                                ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const Road road = Road::Parse("step:height=0.01,start=0.2345", 1.0);
  ASSERT_TRUE(road.jump_time().has_value());
  const double h = 2e-3;
  const SimulationSummary reference = RunStep(setup, road, h / 64, false);
  auto final_error = [&](const SimulationSummary& s) {
    return std::max(std::abs(s.series.x_s.back() - reference.series.x_s.back()),
                    std::abs(s.series.x_u.back() - reference.series.x_u.back()));
  };
  double previous = final_error(RunStep(setup, road, h, false));
  for (double step = h / 2; step >= h / 8; step /= 2) {
    const double current = final_error(RunStep(setup, road, step, false));
    const double order = std::log2(previous / current);
    std::printf("  dt %.3g: final-state error %.3e, observed order %.2f\n", step, current, order);
    EXPECT_NEAR(order, 4.0, 0.3) << "dt " << step;
    previous = current;
  }

  // The same road straight through RK4 (the stages sample both sides of the
  // jump) is first order: what the two-piece step fixes.
  const QuarterCar car(setup.parameters);
  auto naive = [&](double step) {
    return IntegrateFixedStep<ClassicRk4>(car, road, 0.0, step, std::llround(1.0 / step), State{0, 0, 0, 0});
  };
  const State naive_reference = naive(h / 64);
  const double coarse = std::abs(naive(h)[0] - naive_reference[0]);
  const double fine = std::abs(naive(h / 4)[0] - naive_reference[0]);
  const double naive_order = std::log2(coarse / fine) / 2;
  std::printf("  straight across the jump: observed order %.2f\n", naive_order);
  EXPECT_LT(naive_order, 1.5);

  // And the Richardson factor is right there: the estimate matches the true
  // error of x_s (against the fine reference, at the same sample times).
  for (double dt : {h, h / 2}) {
    const SimulationSummary run = RunStep(setup, road, dt, true);
    const auto stride = static_cast<std::size_t>(std::llround(dt / (h / 64)));
    double true_x_s = 0;
    for (std::size_t i = 0; i < run.series.size(); ++i) {
      true_x_s = std::max(true_x_s, std::abs(run.series.x_s[i] - reference.series.x_s[i * stride]));
    }
    std::printf("  dt %.3g: x_s error %.4g m, estimate %.4g m\n", dt, true_x_s, run.error.x_s);
    EXPECT_NEAR(run.error.x_s / true_x_s, 1.0, 0.2) << "dt " << dt;
  }
}

TEST(StepAcrossJump, JumpStepFindsTheStepHoldingTheJump) {
  const Road road = Road::Parse("step:height=0.01,start=0.25", 1.0);
  // 0.25 on a grid of 1 ms: step 249 ends at it (the piece after is empty).
  EXPECT_EQ(JumpStep(road, 1e-3, 1000), 249);
  EXPECT_EQ(JumpStep(road, 3e-3, 334), 83);  // 0.249 < 0.25 <= 0.252
  EXPECT_EQ(JumpStep(road, 1e-3, 100), -1);  // after the run
  EXPECT_EQ(JumpStep(Road::Parse("step:height=0.01", 1.0), 1e-3, 1000), -1);  // at t = 0: no jump inside
  EXPECT_EQ(JumpStep(Road::Parse("step:height=0.01,start=0.25,rise=0.1", 1.0), 1e-3, 1000), -1);  // smooth
  EXPECT_EQ(road.LeftLimit(0.25), 0.0);
  EXPECT_EQ(road(0.25), 0.01);
}

TEST(StepWarnings, CoarseUserStepIsWarnedAboutAndAFineOneIsNot) {
  const QuarterCarSetup setup = BuildQuarterCar(model::ResolveVehicle(model::LoadVehicleDefinition("light")),
                                                ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  auto run = [&](const std::string& spec, double dt) {
    SimulationOptions options;
    options.t_end = 1.0;
    options.dt = dt;
    options.keep_series = false;
    return Simulate(setup, Road::Parse(spec, 1.0), options);
  };
  auto warnings = [](const SimulationSummary& s) {
    std::string all;
    for (const std::string& w : s.warnings) all += w + "\n";
    return all;
  };
  // A 20 Hz bump at 5 ms: under 1/(10 f_max) = 8.9 ms (f_max = 11.2 Hz), but
  // the estimate puts the forces and several metrics far above 1e-3.
  const std::string bump = "bump:height=0.05,length=0.5,speed=10";
  const SimulationSummary coarse = run(bump, 5e-3);
  EXPECT_EQ(warnings(coarse).find("1/(10 f_max)"), std::string::npos) << warnings(coarse);
  EXPECT_NE(warnings(coarse).find("step-doubling estimate puts relative errors above 0.001 on suspension force"),
            std::string::npos)
      << warnings(coarse);
  EXPECT_GT(coarse.error.suspension_force_relative, kErrorWarningLevel);
  EXPECT_GE(coarse.error.metrics.size(), 10u) << "every defined metric has its estimate";
  EXPECT_FALSE(coarse.error.worst.empty());
  // A gentle 2 Hz sine at 10 ms: accurate by the estimate, but coarser than
  // a tenth of the wheel-hop period.
  const SimulationSummary slow = run("sine:amplitude=0.01,frequency=2", 0.01);
  EXPECT_NE(warnings(slow).find("--dt 0.01 s exceeds 1/(10 f_max) = 0.00892"), std::string::npos) << warnings(slow);
  EXPECT_LT(slow.error.worst_relative, kErrorWarningLevel);
  EXPECT_EQ(warnings(slow).find("step-doubling"), std::string::npos) << warnings(slow);
  // A fine step on the bump: neither.
  const SimulationSummary fine = run(bump, 5e-4);
  EXPECT_EQ(warnings(fine).find("1/(10 f_max)"), std::string::npos) << warnings(fine);
  EXPECT_EQ(warnings(fine).find("step-doubling"), std::string::npos) << warnings(fine);
}

TEST(WorkLimits, StepAndRowCountsAreCheckedBeforeAnythingRuns) {
  const QuarterCarSetup setup = BuildQuarterCar(model::ResolveVehicle(model::LoadVehicleDefinition("light")),
                                                ModelKind::kNonlinear, model::Extrapolation::kPolynomial);
  const Road road = Road::Parse("sine:amplitude=0.01,frequency=2", 1e9);
  SimulationOptions options;
  options.t_end = 1e9;  // 10^12 steps at the default 1 ms
  try {
    (void)Simulate(setup, road, options);
    FAIL() << "10^12 steps ran";
  } catch (const model::InputError& e) {
    EXPECT_EQ(e.field(), "--t-end");
    EXPECT_NE(std::string(e.what()).find("--max-steps"), std::string::npos) << e.what();
  }
  // A t_end / dt beyond 2^63 is no overflow either.
  EXPECT_THROW((void)ChooseStepGrid(1e300, 1e-300), model::InputError);
  EXPECT_EQ(ChooseStepGrid(1.0, 1e-3, 1000).steps, 1000);
  EXPECT_THROW((void)ChooseStepGrid(1.0, 1e-3, 999), model::InputError);

  options.t_end = 100;  // 10^5 steps, 10^5 + 1 rows
  options.max_series_rows = 50'000;
  try {
    (void)Simulate(setup, road, options);
    FAIL() << "the series was kept";
  } catch (const model::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--every 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--max-rows"), std::string::npos) << e.what();
  }
  options.every = 3;
  EXPECT_LE(Simulate(setup, road, options).series.size(), 50'000u);
}

}  // namespace
}  // namespace qcar::sim
