// MATLAB .mat files through the table interface (model/matlab_file.h,
// model/table.h). The test files are written here with libmatio itself, in
// version 5 and version 7.3 (HDF5); the measured EMPS record is read in its
// original .mat form and compared with excerpts made from it by scipy.

#include <matio.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "model/error.h"
#include "model/table.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::Contains;
using testing::ScratchDir;

// Writes variables into a new .mat file of the given version; false when
// this libmatio cannot create that version (7.3 needs HDF5).
class MatWriter {
 public:
  MatWriter(const std::string& path, mat_ft version) : mat_(Mat_CreateVer(path.c_str(), nullptr, version)) {}
  ~MatWriter() {
    if (mat_) Mat_Close(mat_);
  }
  bool ok() const { return mat_ != nullptr; }

  void Doubles(const char* name, std::size_t rows, std::size_t columns, std::vector<double> data) {
    Write(name, MAT_C_DOUBLE, MAT_T_DOUBLE, rows, columns, data.data());
  }
  void Int16(const char* name, std::vector<std::int16_t> data) {
    Write(name, MAT_C_INT16, MAT_T_INT16, data.size(), 1, data.data());
  }
  void Text(const char* name, std::string text) {
    Write(name, MAT_C_CHAR, MAT_T_UTF8, 1, text.size(), text.data());
  }

 private:
  void Write(const char* name, matio_classes type, matio_types data_type, std::size_t rows, std::size_t columns,
             void* data) {
    size_t dims[2] = {rows, columns};
    matvar_t* var = Mat_VarCreate(name, type, data_type, 2, dims, data, 0);
    ASSERT_NE(var, nullptr) << name;
    EXPECT_EQ(Mat_VarWrite(mat_, var, MAT_COMPRESSION_NONE), 0) << name;
    Mat_VarFree(var);
  }
  mat_t* mat_;
};

// A small record: t (column), x (row vector), force_N (int16, a unit in
// its name), M (4 x 2 matrix), label (text), k (scalar).
void WriteRecord(MatWriter& file) {
  file.Doubles("t", 4, 1, {0.0, 0.01, 0.02, 0.03});
  file.Doubles("x", 1, 4, {1.5, -2.25, 3.0, 1e-3});
  file.Int16("force_N", {10, -20, 30, -40});
  file.Doubles("M", 4, 2, {1, 2, 3, 4, 10, 20, 30, 40});  // column-major
  file.Text("label", "rig 4");
  file.Doubles("k", 1, 1, {7.0});
}

// Writes WriteRecord's record to `path`; false when this libmatio cannot
// create a file of `version`.
bool WriteRecordFile(const std::string& path, enum mat_ft version) {
  MatWriter file(path, version);
  if (!file.ok()) return false;
  WriteRecord(file);
  return true;
}

CsvOptions AssumeSi() {
  CsvOptions options;
  options.assume_si = true;
  return options;
}

void CheckRecord(const std::string& path, const std::string& version) {
  const Table table = ReadTable(path, AssumeSi());
  EXPECT_TRUE(table.format().IsMatlab());
  EXPECT_EQ(table.format().matlab_version, version);
  const std::vector<NumericColumn> columns =
      SelectColumns(table, {{"t", std::nullopt, Dimension::kTime}, {"x", "mm", Dimension::kLength},
                            {"force", std::nullopt, Dimension::kForce}, {"M(:,2)", std::nullopt, std::nullopt}});
  EXPECT_EQ(columns[0].values, (std::vector<double>{0.0, 0.01, 0.02, 0.03}));
  EXPECT_EQ(columns[0].unit_source, UnitSource::kAssumedSi);
  EXPECT_EQ(columns[1].values, (std::vector<double>{1.5, -2.25, 3.0, 1e-3}));
  EXPECT_EQ(columns[1].unit.symbol, "mm");
  EXPECT_EQ(columns[1].unit_source, UnitSource::kOption);
  EXPECT_EQ(columns[2].values, (std::vector<double>{10, -20, 30, -40}));
  EXPECT_EQ(columns[2].unit.symbol, "N");  // from the name force_N
  EXPECT_EQ(columns[2].unit_source, UnitSource::kHeader);
  EXPECT_EQ(columns[3].values, (std::vector<double>{10, 20, 30, 40}));
  // The variable's full name selects it too.
  EXPECT_EQ(SelectColumn(table, "force_N", std::nullopt, Dimension::kForce).values, columns[2].values);
}

TEST(Matlab, Version5ThroughTheTableInterface) {
  ScratchDir dir;
  const std::string path = dir.File("record.mat");
  ASSERT_TRUE(WriteRecordFile(path, MAT_FT_MAT5));
  CheckRecord(path, "5.0");
  EXPECT_EQ(ReadTable(path).format().Describe(), "MATLAB 5.0 MAT-file");
}

// Debian's libmatio is built with HDF5 (libmatio11 depends on libhdf5), so
// version 7.3 files are written and read. A libmatio without HDF5 cannot
// create one (Mat_CreateVer returns NULL: the test is skipped, saying so) and
// cannot open one either: ReadTable then throws an InputError naming the file
// ("cannot read as a MATLAB .mat file").
TEST(Matlab, Version73ThroughHdf5) {
  ScratchDir dir;
  const std::string path = dir.File("record73.mat");
  if (!WriteRecordFile(path, MAT_FT_MAT73)) {
    GTEST_SKIP() << "this libmatio has no HDF5: version 7.3 files are not supported";
  }
  CheckRecord(path, "7.3");
  EXPECT_EQ(ReadTable(path).format().Describe(), "MATLAB 7.3 MAT-file (HDF5)");
}

TEST(Matlab, DetectedByContentNotOnlyByExtension) {
  ScratchDir dir;
  const std::string path = dir.File("record.dat");
  ASSERT_TRUE(WriteRecordFile(path, MAT_FT_MAT5));
  EXPECT_TRUE(ReadTable(path, AssumeSi()).format().IsMatlab());
}

TEST(Matlab, ErrorsNameTheFileAndTheVariable) {
  ScratchDir dir;
  const std::string path = dir.File("record.mat");
  {
    MatWriter file(path, MAT_FT_MAT5);
    ASSERT_TRUE(file.ok());
    WriteRecord(file);
    file.Doubles("short", 3, 1, {1, 2, 3});
    file.Doubles("bad", 4, 1, {1, std::numeric_limits<double>::quiet_NaN(), 3, 4});
  }
  const Table table = ReadTable(path, AssumeSi());
  // Vectors of different lengths.
  InputError error = CatchInputError([&] { SelectColumns(table, {{"t", {}, {}}, {"short", {}, {}}}); });
  EXPECT_EQ(error.file(), path);
  EXPECT_EQ(error.field(), "short");
  EXPECT_TRUE(Contains(error.what(), "3 elements but 't' has 4")) << error.what();
  // A matrix: name a column.
  error = CatchInputError([&] { SelectColumn(table, "M", {}, {}); });
  EXPECT_EQ(error.field(), "M");
  EXPECT_TRUE(Contains(error.what(), "M(:,1)")) << error.what();
  // Text.
  error = CatchInputError([&] { SelectColumn(table, "label", {}, {}); });
  EXPECT_TRUE(Contains(error.what(), "char array, not a numeric vector")) << error.what();
  // Not there: the message lists what is.
  error = CatchInputError([&] { SelectColumn(table, "qm", {}, {}); });
  EXPECT_TRUE(Contains(error.what(), "'force_N'")) << error.what();
  // NaN, with the element.
  error = CatchInputError([&] { SelectColumn(table, "bad", {}, {}); });
  EXPECT_EQ(error.field(), "bad");
  EXPECT_TRUE(Contains(error.what(), "element 2 is NaN")) << error.what();
}

TEST(Matlab, UnitsAreNeverGuessed) {
  ScratchDir dir;
  const std::string path = dir.File("record.mat");
  ASSERT_TRUE(WriteRecordFile(path, MAT_FT_MAT5));
  const Table table = ReadTable(path);
  const InputError error =
      CatchInputError([&] { SelectColumns(table, {{"x", std::nullopt, Dimension::kLength, "--x-unit"}}); });
  EXPECT_EQ(error.field(), "x");
  EXPECT_TRUE(Contains(error.what(), "no unit")) << error.what();
  EXPECT_TRUE(Contains(error.what(), "--x-unit")) << error.what();
  EXPECT_TRUE(Contains(error.what(), "--assume-si")) << error.what();
}

TEST(Matlab, NotAMatFile) {
  ScratchDir dir;
  const std::string path = dir.File("broken.mat");
  std::ofstream(path) << "MATLAB 5.0 MAT-file, but nothing after the header text\n";
  const InputError error = CatchInputError([&] { ReadTable(path); });
  EXPECT_EQ(error.file(), path);
}

// The measured EMPS records in their original .mat form (SOURCE.md beside
// them) against excerpts made from them with scipy.io.loadmat at %.17g
// (DATA_EMPS_first500.csv, DATA_EMPS_PULSES_first100.csv): the first rows
// are the same doubles, bit for bit, and each variable has 24841 rows.
void ExpectMatStartsWithCsv(const std::string& mat_path, const std::string& csv_path,
                            const std::vector<ColumnRequest>& mat_columns,
                            const std::vector<ColumnRequest>& csv_columns, std::size_t csv_rows) {
  const Table mat = ReadTable(mat_path);
  EXPECT_EQ(mat.format().matlab_version, "5.0");
  const std::vector<NumericColumn> from_mat = SelectColumns(mat, mat_columns);
  const std::vector<NumericColumn> from_csv = SelectColumns(ReadTable(csv_path), csv_columns);
  ASSERT_EQ(from_mat.size(), from_csv.size());
  for (std::size_t c = 0; c < from_mat.size(); ++c) {
    ASSERT_EQ(from_mat[c].values.size(), 24841u) << from_mat[c].name;
    ASSERT_EQ(from_csv[c].values.size(), csv_rows) << from_csv[c].name;
    const std::vector<double> first(from_mat[c].values.begin(), from_mat[c].values.begin() + csv_rows);
    EXPECT_EQ(first, from_csv[c].values) << from_mat[c].name;
  }
}

TEST(Matlab, EmpsMatStartsWithItsExcerpt) {
  const std::string dir = std::string(QCAR_SOURCE_DIR) + "/experiments/identify/data/emps/";
  ExpectMatStartsWithCsv(dir + "DATA_EMPS.mat", dir + "DATA_EMPS_first500.csv",
                         {{"t", "s", Dimension::kTime}, {"qm", "m", Dimension::kLength},
                          {"qg", "m", Dimension::kLength}, {"vir", "1", std::nullopt}},
                         {{"t_s", std::nullopt, Dimension::kTime}, {"qm", std::nullopt, Dimension::kLength},
                          {"qg_m", std::nullopt, Dimension::kLength}, {"vir", "1", std::nullopt}},
                         500);
  // The PULSES record's force pulses are uint8 in the .mat, read as 0..5.
  ExpectMatStartsWithCsv(dir + "DATA_EMPS_PULSES.mat", dir + "DATA_EMPS_PULSES_first100.csv",
                         {{"t", "s", Dimension::kTime}, {"qm", "m", Dimension::kLength},
                          {"qg", "m", Dimension::kLength}, {"vir", "1", std::nullopt},
                          {"pulses_N", std::nullopt, Dimension::kForce}},
                         {{"t_s", std::nullopt, Dimension::kTime}, {"qm_m", std::nullopt, Dimension::kLength},
                          {"qg_m", std::nullopt, Dimension::kLength}, {"vir", "1", std::nullopt},
                          {"pulses_N", std::nullopt, Dimension::kForce}},
                         100);
  // The scalars are columns of one element; mixing them with vectors is refused.
  const Table mat = ReadTable(dir + "DATA_EMPS.mat");
  const std::string mixed = CatchInputError([&] { SelectColumns(mat, {{"t", "s", {}}, {"gtau", "1", {}}}); }).what();
  EXPECT_TRUE(Contains(mixed, "equal length")) << mixed;
}

}  // namespace
}  // namespace qcar::model
