// Road specs: shapes, parsing, files.

#include <cmath>
#include <numbers>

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

}  // namespace
}  // namespace qcar::sim
