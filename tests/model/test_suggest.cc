// "Did you mean": the nearest name to a misspelt one, or none.

#include "model/suggest.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace qcar::model {
namespace {

const std::vector<std::string> kOptions = {"--x", "--y", "--x-unit", "--y-unit", "--component", "--max-degree",
                                           "--min-degree", "--force", "--quiet", "--assume-si"};

TEST(Suggest, OneSlipFindsTheOption) {
  EXPECT_EQ(NearestName("--xunit", kOptions), "--x-unit");      // a dash left out
  EXPECT_EQ(NearestName("--compnent", kOptions), "--component");  // a letter left out
  EXPECT_EQ(NearestName("--qiuet", kOptions), "--quiet");       // two letters swapped
  EXPECT_EQ(NearestName("--MAX-DEGREE", kOptions), "--max-degree");  // case
  EXPECT_EQ(NearestName("--assume", kOptions), "--assume-si");  // a prefix
}

TEST(Suggest, NearestWinsOverFarther) {
  // --max-degre is one edit from --max-degree, three from --min-degree.
  EXPECT_EQ(NearestName("--max-degre", kOptions), "--max-degree");
  EXPECT_EQ(NearestName("--min-degre", kOptions), "--min-degree");
}

TEST(Suggest, MisspeltBySound) {
  const std::vector<std::string> presets = {"light", "heavy"};
  EXPECT_EQ(NearestName("lite", presets), "light");
  EXPECT_EQ(NearestName("hevy", presets), "heavy");
  EXPECT_EQ(DidYouMean("lite", presets), " (did you mean light?)");
}

TEST(Suggest, NothingCloseGivesNothing) {
  const std::vector<std::string> presets = {"light", "heavy"};
  EXPECT_EQ(NearestName("truck", presets), "");
  EXPECT_EQ(NearestName("--output", kOptions), "");
  EXPECT_EQ(NearestName("", presets), "");
  EXPECT_EQ(DidYouMean("truck", presets), "");
  // An exact match is no misspelling.
  EXPECT_EQ(NearestName("light", presets), "");
}

TEST(Suggest, ChoicesOfACommand) {
  const std::vector<std::string> components = {"spring", "damper", "tire", "generic"};
  EXPECT_EQ(NearestName("sprign", components), "spring");
  EXPECT_EQ(NearestName("tyre", components), "tire");
  EXPECT_EQ(NearestName("dampr", components), "damper");
}

}  // namespace
}  // namespace qcar::model
