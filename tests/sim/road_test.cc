// Road specs: shapes, parsing, files.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "sim/road.h"
#include "test_util.h"

namespace qcar::sim {
namespace {

std::string ErrorOf(const std::string& spec) {
  try {
    Road::Parse(spec, 1.0);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Road, Shapes) {
  const Road sine = Road::Parse("sine:amplitude=0.02,frequency=2", 1);
  EXPECT_NEAR(sine(0.125), 0.02, 1e-15);
  const Road step = Road::Parse("step:height=0.05,rise=0.1,start=0.2", 1);
  EXPECT_EQ(step(0.1), 0.0);
  EXPECT_NEAR(step(0.25), 0.025, 1e-15);  // smooth step is symmetric about mid-rise
  EXPECT_EQ(step(0.4), 0.05);
  ASSERT_TRUE(step.step().has_value());
  const Road bump = Road::Parse("bump:height=0.1,length=2,speed=4", 1);
  EXPECT_NEAR(bump(0.25), 0.1, 1e-15);  // x = 1 m: the crest
  EXPECT_EQ(bump(0.6), 0.0);
  const Road twin = Road::Parse("bump:height=0.1,length=2,speed=4,shape=double-cosine", 1);
  EXPECT_NEAR(twin(0.75), 0.1, 1e-15);  // the second crest at x = 3 m
  EXPECT_EQ(twin(1.01), 0.0);
}

TEST(Road, BadSpecsNameTheProblem) {
  EXPECT_NE(ErrorOf("sine:amplitude=0.1").find("missing 'frequency'"), std::string::npos);
  EXPECT_NE(ErrorOf("sine:amplitude=x,frequency=1").find("must be a number"), std::string::npos);
  EXPECT_NE(ErrorOf("wave:height=1").find("unknown road kind"), std::string::npos);
  EXPECT_NE(ErrorOf("sine:amplitude=1,frequency=1,phase=2").find("unknown parameter 'phase'"), std::string::npos);
  EXPECT_NE(ErrorOf("iso8608:class=Z,speed=10").find("A..H"), std::string::npos);
  EXPECT_NE(ErrorOf("bump:height=1,length=1,shape=square").find("shape"), std::string::npos);
  EXPECT_NE(ErrorOf("sine").find("KIND:PARAMETERS"), std::string::npos);
  EXPECT_NE(ErrorOf("sine:amplitude=1").find("--road"), std::string::npos);
  EXPECT_EQ(ErrorOf("sine:amplitude=1,frequency=1"), "");
}

TEST(Road, FileByTimeAndByDistance) {
  const auto dir = testing::TempDir("road");
  testing::WriteText(dir / "time.csv", "t [s],z [mm]\n0,5\n1,15\n2,5\n");
  const Road by_time = Road::Parse("file:" + (dir / "time.csv").string(), 2);
  EXPECT_EQ(by_time(0.0), 0.0);  // measured from its level at t = 0
  EXPECT_NEAR(by_time(0.5), 0.005, 1e-15);
  EXPECT_NEAR(by_time(1.0), 0.010, 1e-15);
  EXPECT_NEAR(by_time(5.0), 0.0, 1e-15);  // end value held
  testing::WriteText(dir / "distance.csv", "x [m],height [m]\n0,0\n10,0.1\n");
  const Road by_distance = Road::Parse("file:" + (dir / "distance.csv").string() + ",speed=5", 2);
  EXPECT_NEAR(by_distance(1.0), 0.05, 1e-15);
  EXPECT_NE(ErrorOf("file:" + (dir / "distance.csv").string()).find("speed"), std::string::npos);
  testing::WriteText(dir / "bad.csv", "t [s],z [m]\n0,0\n1,0.1\n1,0.2\n");
  EXPECT_NE(ErrorOf("file:" + (dir / "bad.csv").string()).find("increase"), std::string::npos);
  EXPECT_NE(ErrorOf("file:" + (dir / "missing.csv").string()), "");
  std::filesystem::remove_all(dir);
}

// Road slopes (dr/dt, what tire damping reads), against oracles that do not
// use Road::Slope's code: the analytic derivatives written out here, and a
// central difference of the height itself (error O(d^2) for a smooth road:
// d = 1e-6 s puts it below 1e-9 of the slopes here).
double CentralDifference(const Road& road, double t, double d = 1e-6) {
  return (road(t + d) - road(t - d)) / (2 * d);
}

TEST(RoadSlope, AnalyticShapes) {
  // sine: A w cos(w t).
  const Road sine = Road::Parse("sine:amplitude=0.02,frequency=2", 1);
  for (double t : {0.0, 0.1, 0.37, 0.8}) {
    EXPECT_NEAR(sine.Slope(t), 0.02 * 4 * std::numbers::pi * std::cos(4 * std::numbers::pi * t), 1e-14) << t;
  }
  // The quintic smooth step: H/T 30 s^2 (1 - s)^2, 1.875 H/T at mid-rise, 0 outside the rise.
  const Road step = Road::Parse("step:height=0.05,rise=0.1,start=0.2", 1);
  EXPECT_NEAR(step.Slope(0.25), 1.875 * 0.05 / 0.1, 1e-13);
  EXPECT_EQ(step.Slope(0.1), 0.0);
  EXPECT_EQ(step.Slope(0.35), 0.0);
  // bump: H/2 (2 pi V / L) sin(2 pi x / L), x = V t; steepest at x = L/4: H pi V / L.
  const Road bump = Road::Parse("bump:height=0.1,length=2,speed=4", 1);
  EXPECT_NEAR(bump.Slope(0.125), 0.1 * std::numbers::pi * 4 / 2, 1e-13);
  EXPECT_NEAR(bump.Slope(0.25), 0.0, 1e-13);  // the crest
  EXPECT_EQ(bump.Slope(0.6), 0.0);            // past it
  // An ideal step: slope 0 on both sides and at the jump (its Dirac impulse
  // is not applied; sim/road.h).
  const Road ideal = Road::Parse("step:height=0.05,start=0.3", 1);
  for (double t : {0.0, 0.2999, 0.3, 0.3001, 0.9}) EXPECT_EQ(ideal.Slope(t), 0.0) << t;
}

TEST(RoadSlope, MatchesTheHeightsDerivativeOnEveryKind) {
  const auto dir = testing::TempDir("road-slope");
  testing::WriteText(dir / "profile.csv", "t [s],z [mm]\n0,5\n0.2,15\n0.5,-3\n0.9,4\n");
  const Road file = Road::Parse("file:" + (dir / "profile.csv").string(), 1);
  const std::vector<std::pair<std::string, Road>> roads = {
      {"sine", Road::Parse("sine:amplitude=0.02,frequency=3", 1)},
      {"step", Road::Parse("step:height=-0.04,rise=0.3,start=0.1", 1)},
      {"bump", Road::Parse("bump:height=0.08,length=1.5,speed=3,shape=double-cosine,start=0.2", 1)},
      {"iso8608", Road::Parse("iso8608:class=C,speed=20,seed=4", 1)},
      {"file", file}};
  for (const auto& [name, road] : roads) {
    double scale = 0, worst = 0;
    int checked = 0;
    for (int i = 0; i < 997; ++i) {
      const double t = 0.001 + 0.998 * i / 996.0;
      // A linear profile's slope jumps at its knots, a Catmull-Rom spline's
      // curvature does: the difference must not straddle one.
      if (name == "file" && std::min({std::abs(t - 0.2), std::abs(t - 0.5), std::abs(t - 0.9)}) < 1e-5) continue;
      if (name == "iso8608") {
        const double knot = road.iso_sample_spacing() / 20;  // s between samples at 20 m/s
        const double from_knot = t - knot * std::round(t / knot);
        if (std::abs(from_knot) < 1e-5) continue;
      }
      const double slope = road.Slope(t);
      scale = std::max(scale, std::abs(slope));
      worst = std::max(worst, std::abs(slope - CentralDifference(road, t)));
      ++checked;
    }
    RecordProperty(name + "_worst", std::to_string(worst / scale));
    EXPECT_GT(scale, 0.0) << name;
    EXPECT_LT(worst, 1e-6 * scale) << name;
    EXPECT_GT(checked, 900) << name;
  }
  // The file road's slope is each cell's chord (in m/s, the header's mm
  // converted), and 0 where its end value is held.
  EXPECT_NEAR(file.Slope(0.1), 0.010 / 0.2, 1e-12);
  EXPECT_NEAR(file.Slope(0.6), 0.007 / 0.4, 1e-12);
  EXPECT_EQ(file.Slope(0.95), 0.0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace qcar::sim
