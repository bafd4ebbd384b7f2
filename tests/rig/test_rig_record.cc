// Reading quarter-car rig records (fit/rig_record.h): units, signs, the
// static level, and errors that name the file, the line and the column.

#include <gtest/gtest.h>

#include <string>

#include "fit/rig_record.h"
#include "model/error.h"
#include "model/table.h"

namespace qcar {
namespace {

const char* kCsv =
    "t [s],post [mm],acc [g],travel [mm],load [kN]\n"
    "0.00,1.0,0.0,2.0,3.0\n"
    "0.01,1.0,0.0,2.0,3.0\n"
    "0.02,1.0,0.1,2.0,3.0\n";

std::string Rows(int extra) {
  std::string s = kCsv;
  for (int i = 0; i < extra; ++i) s += std::to_string(0.03 + 0.01 * i) + ",3.0,-0.1,5.0,3.5\n";
  return s;
}

fit::RigColumns Columns(const model::Table& table, const std::vector<std::string>& measures, int rest = 3) {
  fit::RigColumns c;
  c.t = std::string(1, 't');
  c.road = fit::ParseColumnSpec("post", table);
  for (const auto& m : measures) c.measures.push_back(fit::ParseRigMeasure(m, table));
  c.rest_samples = rest;
  return c;
}

TEST(RigRecord, UnitsSignsAndRestLevel) {
  const model::Table table = model::ParseTable(Rows(20), "rig.csv");
  const fit::RigRecord r = fit::ReadRigRecord(
      table, Columns(table, {"a_s=acc", "susp_compression=travel", "tire_force=load"}));
  ASSERT_EQ(r.size(), 23);
  EXPECT_NEAR(r.sample_period, 0.01, 1e-12);
  // Road and displacements from their mean over the rest rows; mm -> m.
  EXPECT_NEAR(r.road[0], 0.0, 1e-15);
  EXPECT_NEAR(r.road[5], 2e-3, 1e-15);
  const fit::RigSignal* a = r.Find(fit::RigSignalKind::kBodyAcceleration);
  ASSERT_NE(a, nullptr);
  EXPECT_NEAR(a->values[2], 0.1 * 9.80665, 1e-12);  // g, not a displacement: as measured
  EXPECT_EQ(a->unit.symbol, "g");
  const fit::RigSignal* z = r.Find(fit::RigSignalKind::kSuspensionCompression);
  ASSERT_NE(z, nullptr);
  EXPECT_NEAR(z->values[5], 3e-3, 1e-15);
  EXPECT_NEAR(z->rest_level, 2e-3, 1e-15);
  const fit::RigSignal* f = r.Find(fit::RigSignalKind::kTireForce);
  ASSERT_NE(f, nullptr);
  EXPECT_NEAR(f->values[0], 3000, 1e-9);  // static load kept
  // A unit given with the column overrides the header's.
  const fit::RigRecord m = fit::ReadRigRecord(table, Columns(table, {"x_s=travel:m"}));
  EXPECT_NEAR(m.signals[0].values[5], 3.0, 1e-12);
}

std::string ErrorOf(const std::string& csv, const std::vector<std::string>& measures, int rest = 3) {
  try {
    const model::Table table = model::ParseTable(csv, "rig.csv");
    fit::ReadRigRecord(table, Columns(table, measures, rest));
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RigRecord, ErrorsNameFileLineAndField) {
  EXPECT_NE(ErrorOf(Rows(20), {"a_s=travel"}).find("travel"), std::string::npos);  // a length as an acceleration
  EXPECT_NE(ErrorOf(Rows(20), {"a_s=acc", "a_s=acc"}).find("given twice"), std::string::npos);
  EXPECT_NE(ErrorOf(Rows(20), {"body=acc"}).find("unknown signal 'body'"), std::string::npos);
  EXPECT_NE(ErrorOf(Rows(20), {"a_s"}).find("SIGNAL=COL"), std::string::npos);
  EXPECT_NE(ErrorOf(Rows(20), {}).find("at least one"), std::string::npos);
  EXPECT_NE(ErrorOf(Rows(2), {"a_s=acc"}).find("rest samples"), std::string::npos);
  const std::string bad = Rows(15) + "0.18,3.0,-0.1,5.0,x.5\n" + "0.19,3.0,-0.1,5.0,3.5\n";
  const std::string e = ErrorOf(bad, {"tire_force=load"});
  EXPECT_NE(e.find("rig.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("load"), std::string::npos) << e;
  const std::string uneven = Rows(15) + "0.185,3.0,-0.1,5.0,3.5\n" + "0.19,3.0,-0.1,5.0,3.5\n";
  EXPECT_NE(ErrorOf(uneven, {"a_s=acc"}).find("uniform"), std::string::npos);
}

}  // namespace
}  // namespace qcar
