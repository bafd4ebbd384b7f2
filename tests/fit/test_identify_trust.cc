// Identification you can trust (issue 12), on generated records with a known
// truth (fit/synthetic.h, or a generator written here): the test rows never
// reach a choice; intervals cover the truth at their stated rate; at-bound
// and unidentifiable parameters are flagged.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "tests/fit/identify_test_util.h"

namespace qcar {
namespace {

using fit::SyntheticSpec;
using model::ComponentKind;
using testing_identify::AddedTypes;
using testing_identify::CsvUnits;
using testing_identify::RecordFromCsv;
using testing_identify::ToCsv;

SyntheticSpec FrictionDyno(unsigned seed) {
  SyntheticSpec s;
  s.component = ComponentKind::kDamper;
  s.polynomial = {0, 1500, 0, 600};
  s.frequencies = {0.5, 1.2, 2.5};
  s.amplitudes = {0.04, 0.04, 0.025};
  s.cycles = 4;
  s.sample_rate = 200;
  s.noise_sigma = 5;
  s.seed = seed;
  s.effects = {{"coulomb_friction", {50, 0.02}}};
  return s;
}

CsvUnits DamperUnits() {
  CsvUnits u;
  u.x = "m/s";
  return u;
}

// The test rows are scored, never used: replacing their force by anything
// changes the test score and nothing that was chosen or fitted.
TEST(IdentifyProtocol, TestRowsReachNoChoice) {
  const SyntheticSpec spec = FrictionDyno(41);
  const fit::Record record =
      RecordFromCsv(ToCsv(fit::GenerateRecord(spec), DamperUnits()), spec.component, DamperUnits());
  ASSERT_FALSE(record.TestRows().empty());
  fit::Record corrupted = record;
  std::mt19937 rng(3);
  std::normal_distribution<double> big(0, 500);
  for (int r : record.TestRows()) {
    corrupted.y[r] += 2000 + big(rng);
    corrupted.samples[r].y = corrupted.y[r];
  }
  const fit::IdentifySummary a = fit::Identify(record, fit::IdentifyOptions{});
  const fit::IdentifySummary b = fit::Identify(corrupted, fit::IdentifyOptions{});
  EXPECT_EQ(AddedTypes(a), AddedTypes(b));
  EXPECT_EQ(AddedTypes(a), std::vector<std::string>{"coulomb_friction"});
  EXPECT_EQ(a.final_structure.degree, b.final_structure.degree);
  ASSERT_EQ(a.final_parameters.size(), b.final_parameters.size());
  for (std::size_t j = 0; j < a.final_parameters.size(); ++j) {
    EXPECT_EQ(a.final_parameters[j], b.final_parameters[j]) << j;
  }
  EXPECT_EQ(a.final.select.rmse, b.final.select.rmse);
  EXPECT_EQ(a.final.fit.rmse, b.final.fit.rmse);
  // The test score sees the corruption, and on clean data it is near the noise.
  EXPECT_GT(b.final.test.rmse, 1000);
  EXPECT_LT(a.final.test.rmse, 1.3 * spec.noise_sigma);
  EXPECT_EQ(a.final.test.n, static_cast<int>(record.TestRows().size()));
}

// A separate test record: the data record fits and selects with all its rows,
// and the test score is over all the other record's rows.
TEST(IdentifyProtocol, TestRecordIsScoredWholly) {
  const CsvUnits units = DamperUnits();
  const SyntheticSpec spec = FrictionDyno(42);
  fit::RecordOptions options;
  options.test_blocks = false;
  const model::Table table = model::ParseTable(ToCsv(fit::GenerateRecord(spec), units), "a.csv");
  SyntheticSpec other_spec = spec;
  other_spec.seed = 43;
  const model::Table other_table = model::ParseTable(ToCsv(fit::GenerateRecord(other_spec), units), "b.csv");
  fit::RecordColumns columns;
  columns.x = "input";
  columns.y = "force";
  columns.t = "time";
  columns.component = spec.component;
  const fit::Record record = fit::BuildRecord(fit::ReadRecordInput(table, columns), options);
  const fit::Record other = fit::BuildRecord(fit::ReadRecordInput(other_table, columns), options);
  EXPECT_TRUE(record.TestRows().empty());
  const fit::IdentifySummary s = fit::Identify(record, fit::IdentifyOptions{}, &other);
  EXPECT_EQ(s.final.test.n, other.size());
  EXPECT_EQ(s.final.fit.n, record.size());
  EXPECT_LT(s.final.test.rmse, 1.3 * spec.noise_sigma);
  EXPECT_LT(s.final.test.rmse, s.baseline.test.rmse);
  // A record with test rows of its own cannot take a test record too.
  const fit::Record with_test = RecordFromCsv(ToCsv(fit::GenerateRecord(spec), units), spec.component, units);
  EXPECT_THROW(fit::Identify(with_test, fit::IdentifyOptions{}, &other), std::invalid_argument);
}

}  // namespace
}  // namespace qcar
