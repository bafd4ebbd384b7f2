// Sweep points on demand (issue 9): run counts checked for overflow, grid
// values computed from their index (no table of runs, whatever the count),
// and the Latin hypercube's stratum order a true permutation on every axis.

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/error.h"
#include "sim/sweep.h"

namespace qcar::sim {
namespace {

std::string Spec(const std::string& sampling, const std::string& axes) {
  return R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, "dt": 0.001, "sampling": )" +
         sampling + R"(, "axes": )" + axes + "}";
}

TEST(SweepSpec, HugeGridsAreCountedExactlyAndComputedOnDemand) {
  // 10^10 runs: parsing and any single run cost nothing (no table of runs).
  const SweepSpec spec = ParseSweepSpec(
      Spec(R"({"method": "grid"})", R"([{"parameter": "sprung_mass", "range": [200, 400], "count": 100000},
        {"parameter": "damper.rate_scale", "range": [0.5, 2], "count": 100000, "spacing": "log"}])"),
      "big.json");
  EXPECT_EQ(spec.RunCount(), 10'000'000'000LL);
  const auto last = SweepPoint(spec, spec.RunCount() - 1);
  EXPECT_EQ(std::get<double>(last[0]), 400.0);
  EXPECT_NEAR(std::get<double>(last[1]), 2.0, 1e-15);
  // Run 1234567890 = 12345 * 100000 + 67890: mass point 12345, damper point 67890.
  const auto some = SweepPoint(spec, 1'234'567'890LL);
  EXPECT_DOUBLE_EQ(std::get<double>(some[0]), 200 + 200.0 * 12345 / 99999);
  EXPECT_DOUBLE_EQ(std::get<double>(some[1]), 0.5 * std::pow(4.0, 67890.0 / 99999));

  // 4 axes of 65536 values are 2^64 runs: an error, not a count wrapped to 0.
  std::string axes = "[";
  for (const char* p : {"sprung_mass", "unsprung_mass", "spring.force_scale", "damper.force_scale"}) {
    axes += std::string(axes.size() > 1 ? "," : "") + R"({"parameter": ")" + p +
            R"(", "range": [1, 2], "count": 65536})";
  }
  axes += "]";
  try {
    (void)ParseSweepSpec(Spec(R"({"method": "grid"})", axes), "wrap.json");
    FAIL() << "2^64 runs accepted";
  } catch (const model::InputError& e) {
    EXPECT_EQ(e.field(), "axes");
    EXPECT_NE(std::string(e.what()).find("more runs than a 64-bit count holds"), std::string::npos) << e.what();
  }
}

TEST(SweepSpec, LatinHypercubePutsOneRunInEachStratumOfEveryAxis) {
  for (std::int64_t n : {1, 2, 3, 1000, 4097}) {
    const SweepSpec spec = ParseSweepSpec(
        Spec(R"({"method": "lhs", "samples": )" + std::to_string(n) + R"(, "seed": 11})",
             R"([{"parameter": "sprung_mass", "range": [0.5, 1.5]},
                 {"parameter": "unsprung_mass", "range": [0.5, 1.5]},
                 {"parameter": "damper.force_scale", "range": [0.01, 100], "spacing": "log"}])"),
        "lhs.json");
    std::vector<std::set<std::int64_t>> strata(3);
    std::int64_t same_order = 0;
    for (std::int64_t i = 0; i < n; ++i) {
      const auto p = SweepPoint(spec, i);
      const double u[3] = {std::get<double>(p[0]) - 0.5, std::get<double>(p[1]) - 0.5,
                           std::log(std::get<double>(p[2]) / 0.01) / std::log(1e4)};
      std::int64_t k[3];
      for (int a = 0; a < 3; ++a) {
        ASSERT_GE(u[a], -1e-12);
        ASSERT_LT(u[a], 1.0 + 1e-12);
        k[a] = std::min<std::int64_t>(n - 1, static_cast<std::int64_t>(u[a] * static_cast<double>(n)));
        strata[static_cast<std::size_t>(a)].insert(k[a]);
      }
      same_order += k[0] == k[1];
    }
    for (int a = 0; a < 3; ++a) EXPECT_EQ(static_cast<std::int64_t>(strata[a].size()), n) << "axis " << a << ", n " << n;
    if (n >= 1000) {
      EXPECT_LT(same_order, n / 50) << "axes are permuted independently";
    }
  }
  // The draws depend on the seed, and are the same every time.
  auto first = [](int seed) {
    const SweepSpec spec = ParseSweepSpec(
        Spec(R"({"method": "random", "samples": 10, "seed": )" + std::to_string(seed) + "}",
             R"([{"parameter": "sprung_mass", "range": [200, 400]}])"),
        "r.json");
    return std::get<double>(SweepPoint(spec, 7)[0]);
  };
  EXPECT_EQ(first(3), first(3));
  EXPECT_NE(first(3), first(4));
}

TEST(SweepSpec, PositiveParametersAreCheckedAtParseTimeNamingTheField) {
  struct Case {
    std::string axes, field;
  };
  for (const Case& c : std::vector<Case>{
           {R"([{"parameter": "dt", "values": [0.001, 0]}])", "axes[0].values[1]"},
           {R"([{"parameter": "sprung_mass", "range": [0, 400], "count": 3}])", "axes[0].range[0]"},
           {R"([{"parameter": "spring.force_scale", "values": [-1]}])", "axes[0].values[0]"},
       }) {
    try {
      (void)ParseSweepSpec(Spec(R"({"method": "grid"})", c.axes), "p.json");
      FAIL() << c.axes;
    } catch (const model::InputError& e) {
      EXPECT_EQ(e.file(), "p.json");
      EXPECT_EQ(e.field(), c.field) << e.what();
      EXPECT_NE(std::string(e.what()).find("must be positive"), std::string::npos) << e.what();
    }
  }
  // A base run above the step limit is refused at once, naming t_end.
  try {
    (void)ParseSweepSpec(Spec(R"({"method": "grid"})", R"([{"parameter": "sprung_mass", "values": [300]}])"),
                         "s.json", 999);
    FAIL();
  } catch (const model::InputError& e) {
    EXPECT_EQ(e.field(), "t_end");
    EXPECT_NE(std::string(e.what()).find("--max-steps"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace qcar::sim
