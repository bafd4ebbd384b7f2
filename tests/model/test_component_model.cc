#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <set>

#include "model/atomic_file.h"
#include "model/component_model.h"
#include "model/error.h"
#include "model_test_util.h"
#include "tests/sim/test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;
using testing::CatchInputError;
using testing::Contains;
using testing::ExpectErrorAt;
using testing::ScratchDir;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A fitted damper whose numbers are hard to print: they round-trip only if
// every digit that matters is written.
ComponentModel MakeFittedModel() {
  ComponentModel model;
  model.component = ComponentKind::kDamper;
  model.input = {"velocity", "mm/s", "compression positive"};
  model.output = {"force", "kN", "compression positive"};
  model.degree = 3;
  model.coefficients = {0.1, 1.0 / 3.0, -0.0, 5e-324};
  model.coefficients_si = {100.0, 333.33333333333331, 1e308, -2.2250738585072014e-308};
  model.scaling = {12.345678901234567, 0.30000000000000004};
  model.scaled_coefficients = {std::nextafter(1.0, 2.0), -std::numbers::pi, 1e-300,
                               123456789.12345679};
  model.domain = {-1.5, 2.25};
  model.domain_si = {-0.0015, 0.00225};

  FitStatistics& stats = model.stats;
  stats.n = 500;
  stats.dof = 496;
  stats.sse = 1.2345678901234567e-3;
  stats.sst = 98765.43210987654;
  stats.r2 = 0.99999999999999989;
  stats.adj_r2 = 0.9999999999999997;
  stats.rmse = std::sqrt(2.0);
  stats.error_pct = 1.1102230246251565e-14;
  stats.aic = -1234.5678;
  stats.bic = -1220.25;
  stats.cond = 1.5e12;
  stats.rank = 4;
  stats.cv_rmse = kNaN;  // not computed
  stats.stderr_raw = {1e-3, 2e-4, kNaN, 4.5};
  stats.ci95 = {{-1.0, 1.0}, {0.25, 0.75}, {kNaN, kNaN}, {-7.0, 3.0}};

  model.degrees = {{1, 0.9, 0.89, 3.5, 10.0, -100.5, -98.0, 3.75},
                   {3, 0.99999999999999989, 0.9999999999999997, std::sqrt(2.0), 1e-14, -1234.5678,
                    -1220.25, kNaN}};
  model.selection = "elbow(1)";
  model.warnings = {"condition number 1.5e12 is high", "non-ASCII text: \xc3\xbc \xe2\x9c\x93"};
  model.provenance.file = "data/damper.csv";
  model.provenance.sha256 = Sha256Hex("x");
  model.provenance.columns = {{"x", "v"}, {"y", "F"}, {"w", nullptr}};
  model.provenance.options = {{"max_degree", 6}, {"nested", {{"list", {1, 2.5, "three"}}}}};
  model.provenance.version = "0.1.0";

  CoefficientUncertainty uncertainty;
  uncertainty.covariance = {{0.1, 1.0 / 3.0, -1e-5, 0.0},
                            {1.0 / 3.0, 2.0, std::nextafter(0.5, 1.0), 1e-300},
                            {-1e-5, std::nextafter(0.5, 1.0), 7.25, -0.125},
                            {0.0, 1e-300, -0.125, 5e-324}};
  uncertainty.parameters = 4;
  uncertainty.dof = 496;
  uncertainty.sigma = std::sqrt(2.0);
  uncertainty.method = "robust (bisquare)";
  model.uncertainty = uncertainty;
  RobustSummary robust;
  robust.method = "bisquare";
  robust.tuning = 4.685;
  robust.scale = 1.0 / 3.0;
  robust.ols_sigma = 2.5;
  robust.robust_sigma = std::sqrt(2.0);
  robust.sigma = std::sqrt(2.0);
  robust.iterations = 7;
  robust.max_iterations = 50;
  robust.tolerance = 1.4901161193847656e-8;
  robust.converged = true;
  robust.points = 500;
  robust.downweighted = 12;
  robust.rejected = 3;
  robust.min_weight = 0.0;
  model.robust = robust;
  return model;
}

// A law transcribed from a paper: no data, so no statistics.
ComponentModel MakePaperModel() {
  ComponentModel model;
  model.component = ComponentKind::kSpring;
  model.input = {"deflection", "m", "compression positive"};
  model.output = {"force", "N", "compression positive"};
  model.degree = 1;
  model.coefficients = {0.0, 25000.0};
  model.coefficients_si = {0.0, 25000.0};
  model.scaled_coefficients = {0.0, 25000.0};
  model.domain = {0.0, 0.1};
  model.domain_si = {0.0, 0.1};
  FitStatistics& stats = model.stats;
  for (double* unknown : {&stats.sse, &stats.sst, &stats.r2, &stats.adj_r2, &stats.rmse,
                          &stats.error_pct, &stats.aic, &stats.bic, &stats.cond, &stats.cv_rmse}) {
    *unknown = kNaN;
  }
  model.selection = "given";
  return model;
}

void ExpectSameBits(double expected, double actual, const std::string& what) {
  if (std::isnan(expected)) {
    EXPECT_TRUE(std::isnan(actual)) << what << ": " << actual;
  } else {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(expected), std::bit_cast<std::uint64_t>(actual))
        << what << ": expected " << expected << ", got " << actual;
  }
}

void ExpectSameBits(const std::vector<double>& expected, const std::vector<double>& actual,
                    const std::string& what) {
  ASSERT_EQ(expected.size(), actual.size()) << what;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    ExpectSameBits(expected[i], actual[i], what + "[" + std::to_string(i) + "]");
  }
}

void ExpectSameQuantity(const Quantity& expected, const Quantity& actual) {
  EXPECT_EQ(expected.name, actual.name);
  EXPECT_EQ(expected.unit, actual.unit);
  EXPECT_EQ(expected.convention, actual.convention);
}

void ExpectSameModel(const ComponentModel& expected, const ComponentModel& actual) {
  EXPECT_EQ(expected.component, actual.component);
  ExpectSameQuantity(expected.input, actual.input);
  ExpectSameQuantity(expected.output, actual.output);
  EXPECT_EQ(expected.degree, actual.degree);
  ExpectSameBits(expected.coefficients, actual.coefficients, "coefficients");
  ExpectSameBits(expected.coefficients_si, actual.coefficients_si, "coefficients_si");
  ExpectSameBits(expected.scaling.center, actual.scaling.center, "scaling.center");
  ExpectSameBits(expected.scaling.scale, actual.scaling.scale, "scaling.scale");
  ExpectSameBits(expected.scaled_coefficients, actual.scaled_coefficients, "scaled_coefficients");
  for (int i = 0; i < 2; ++i) {
    ExpectSameBits(expected.domain[i], actual.domain[i], "domain");
    ExpectSameBits(expected.domain_si[i], actual.domain_si[i], "domain_si");
  }

  const FitStatistics& e = expected.stats;
  const FitStatistics& a = actual.stats;
  EXPECT_EQ(e.n, a.n);
  EXPECT_EQ(e.dof, a.dof);
  EXPECT_EQ(e.rank, a.rank);
  ExpectSameBits(e.sse, a.sse, "sse");
  ExpectSameBits(e.sst, a.sst, "sst");
  ExpectSameBits(e.r2, a.r2, "r2");
  ExpectSameBits(e.adj_r2, a.adj_r2, "adj_r2");
  ExpectSameBits(e.rmse, a.rmse, "rmse");
  ExpectSameBits(e.error_pct, a.error_pct, "error_pct");
  ExpectSameBits(e.aic, a.aic, "aic");
  ExpectSameBits(e.bic, a.bic, "bic");
  ExpectSameBits(e.cond, a.cond, "cond");
  ExpectSameBits(e.cv_rmse, a.cv_rmse, "cv_rmse");
  ExpectSameBits(e.stderr_raw, a.stderr_raw, "stderr");
  ASSERT_EQ(e.ci95.size(), a.ci95.size());
  for (std::size_t i = 0; i < e.ci95.size(); ++i) {
    ExpectSameBits(e.ci95[i][0], a.ci95[i][0], "ci95 low");
    ExpectSameBits(e.ci95[i][1], a.ci95[i][1], "ci95 high");
  }

  ASSERT_EQ(expected.degrees.size(), actual.degrees.size());
  for (std::size_t i = 0; i < expected.degrees.size(); ++i) {
    const DegreeSummary& ed = expected.degrees[i];
    const DegreeSummary& ad = actual.degrees[i];
    EXPECT_EQ(ed.degree, ad.degree);
    ExpectSameBits({ed.r2, ed.adj_r2, ed.rmse, ed.error_pct, ed.aic, ed.bic, ed.cv_rmse},
                   {ad.r2, ad.adj_r2, ad.rmse, ad.error_pct, ad.aic, ad.bic, ad.cv_rmse},
                   "degrees[" + std::to_string(i) + "]");
  }
  EXPECT_EQ(expected.selection, actual.selection);
  EXPECT_EQ(expected.warnings, actual.warnings);
  EXPECT_EQ(expected.provenance.file, actual.provenance.file);
  EXPECT_EQ(expected.provenance.sha256, actual.provenance.sha256);
  EXPECT_EQ(expected.provenance.columns, actual.provenance.columns);
  EXPECT_EQ(expected.provenance.options, actual.provenance.options);
  EXPECT_EQ(expected.provenance.version, actual.provenance.version);

  ASSERT_EQ(expected.uncertainty.has_value(), actual.uncertainty.has_value());
  if (expected.uncertainty) {
    const CoefficientUncertainty& eu = *expected.uncertainty;
    const CoefficientUncertainty& au = *actual.uncertainty;
    ASSERT_EQ(eu.covariance.size(), au.covariance.size());
    for (std::size_t i = 0; i < eu.covariance.size(); ++i) {
      ExpectSameBits(eu.covariance[i], au.covariance[i], "covariance[" + std::to_string(i) + "]");
    }
    EXPECT_EQ(eu.parameters, au.parameters);
    EXPECT_EQ(eu.dof, au.dof);
    ExpectSameBits(eu.sigma, au.sigma, "uncertainty.sigma");
    EXPECT_EQ(eu.method, au.method);
  }
  ASSERT_EQ(expected.robust.has_value(), actual.robust.has_value());
  if (expected.robust) {
    const RobustSummary& er = *expected.robust;
    const RobustSummary& ar = *actual.robust;
    EXPECT_EQ(er.method, ar.method);
    ExpectSameBits({er.tuning, er.scale, er.ols_sigma, er.robust_sigma, er.sigma, er.tolerance, er.min_weight},
                   {ar.tuning, ar.scale, ar.ols_sigma, ar.robust_sigma, ar.sigma, ar.tolerance, ar.min_weight},
                   "robust");
    EXPECT_EQ(er.iterations, ar.iterations);
    EXPECT_EQ(er.max_iterations, ar.max_iterations);
    EXPECT_EQ(er.converged, ar.converged);
    EXPECT_EQ(er.points, ar.points);
    EXPECT_EQ(er.downweighted, ar.downweighted);
    EXPECT_EQ(er.rejected, ar.rejected);
  }
}

std::set<std::string> KeysOf(const json& object) {
  std::set<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.insert(key);
  return keys;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// ------------------------------------------------------------ round trip

TEST(ComponentModel, FileRoundTripIsBitExact) {
  const ScratchDir dir;
  const std::string path = dir.File("damper.json");
  const ComponentModel model = MakeFittedModel();
  WriteComponentModel(path, model);
  ExpectSameModel(model, ReadComponentModel(path));
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"damper.json"}));
}

TEST(ComponentModel, JsonRoundTripIsBitExact) {
  const ComponentModel model = MakeFittedModel();
  ExpectSameModel(model, ComponentModelFromJson(ToJson(model), "memory"));
}

TEST(ComponentModel, PaperLawWithUnknownStatisticsRoundTrips) {
  const ScratchDir dir;
  const std::string path = dir.File("paper.json");
  const ComponentModel model = MakePaperModel();
  WriteComponentModel(path, model);
  const ComponentModel back = ReadComponentModel(path);
  ExpectSameModel(model, back);
  EXPECT_TRUE(std::isnan(back.stats.rmse));
  EXPECT_TRUE(back.stats.stderr_raw.empty());
  EXPECT_TRUE(back.degrees.empty());
}

TEST(ComponentModel, RandomDoublesRoundTripThroughText) {
  std::mt19937_64 bits(20240601);
  ComponentModel model = MakeFittedModel();
  for (int trial = 0; trial < 200; ++trial) {
    for (double& c : model.coefficients) {
      do {
        c = std::bit_cast<double>(bits());
      } while (!std::isfinite(c));
    }
    const std::string text = ToJson(model).dump();
    const ComponentModel back = ComponentModelFromJson(json::parse(text), "memory");
    ExpectSameBits(model.coefficients, back.coefficients, "coefficients");
  }
}

TEST(ComponentModel, UnknownStatisticsAreWrittenAsNull) {
  ComponentModel model = MakeFittedModel();
  model.stats.cond = kInf;  // a singular design: JSON has no infinity either
  const json document = ToJson(model);
  EXPECT_TRUE(document["stats"]["cv_rmse"].is_null());
  EXPECT_TRUE(document["stats"]["cond"].is_null());
  EXPECT_TRUE(document["stats"]["stderr"][2].is_null());
  EXPECT_TRUE(document["stats"]["ci95"][2][0].is_null());
  EXPECT_TRUE(document["degrees"][1]["cv_rmse"].is_null());
  EXPECT_TRUE(document["stats"]["rmse"].is_number_float());

  const ComponentModel back = ComponentModelFromJson(document, "memory");
  EXPECT_TRUE(std::isnan(back.stats.cond));
  EXPECT_TRUE(std::isnan(back.stats.cv_rmse));
}

TEST(ComponentModel, FileTextUsesTheDocumentedFieldNames) {
  const ScratchDir dir;
  const std::string path = dir.File("damper.json");
  WriteComponentModel(path, MakeFittedModel());
  const std::string text = ReadFile(path);
  EXPECT_EQ(text.back(), '\n');
  EXPECT_FALSE(Contains(text, "NaN"));
  EXPECT_FALSE(Contains(text, "stderr_raw"));

  const json document = json::parse(text);
  EXPECT_EQ(KeysOf(document),
            (std::set<std::string>{"schema", "version", "component", "input", "output", "degree",
                                   "coefficients", "coefficients_si", "scaling",
                                   "scaled_coefficients", "domain", "domain_si", "stats", "degrees",
                                   "selection", "warnings", "provenance", "units", "uncertainty", "robust"}));
  EXPECT_EQ(document["schema"], "qcar.component_model");
  EXPECT_EQ(document["version"], 3);
  EXPECT_EQ(document["component"], "damper");
  EXPECT_EQ(KeysOf(document["input"]), (std::set<std::string>{"name", "unit", "convention"}));
  EXPECT_EQ(KeysOf(document["scaling"]), (std::set<std::string>{"center", "scale"}));
  EXPECT_EQ(KeysOf(document["stats"]),
            (std::set<std::string>{"n", "dof", "sse", "sst", "r2", "adj_r2", "rmse", "error_pct",
                                   "aic", "bic", "cond", "rank", "cv_rmse", "stderr", "ci95"}));
  EXPECT_EQ(KeysOf(document["degrees"][0]),
            (std::set<std::string>{"degree", "r2", "adj_r2", "rmse", "error_pct", "aic", "bic",
                                   "cv_rmse"}));
  EXPECT_EQ(KeysOf(document["provenance"]),
            (std::set<std::string>{"file", "sha256", "columns", "options", "version"}));
  EXPECT_EQ(KeysOf(document["uncertainty"]),
            (std::set<std::string>{"method", "covariance", "parameters", "dof", "sigma"}));
  EXPECT_EQ(KeysOf(document["robust"]),
            (std::set<std::string>{"method", "tuning", "scale", "ols_sigma", "robust_sigma", "sigma", "iterations",
                                   "max_iterations", "tolerance", "converged", "points", "downweighted",
                                   "rejected", "min_weight"}));
  EXPECT_EQ(document["uncertainty"]["covariance"][2][3], -0.125);
  EXPECT_EQ(document["domain"], json::array({-1.5, 2.25}));
  EXPECT_EQ(document["stats"]["ci95"][1], json::array({0.25, 0.75}));
}

TEST(ComponentModel, UnitsObjectDocumentsGivenAndSiUnits) {
  const json units = ToJson(MakeFittedModel())["units"];
  EXPECT_EQ(units["domain"], "mm/s");
  EXPECT_EQ(units["domain_si"], "m/s");
  EXPECT_EQ(units["scaling"], "mm/s");
  EXPECT_EQ(units["scaled_coefficients"], "kN");
  EXPECT_TRUE(Contains(units["coefficients"].get<std::string>(), "kN / (mm/s)^k"))
      << units["coefficients"];
  EXPECT_TRUE(Contains(units["coefficients_si"].get<std::string>(), "N / (m/s)^k"))
      << units["coefficients_si"];

  const json spring = ToJson(MakePaperModel())["units"];
  EXPECT_TRUE(Contains(spring["coefficients_si"].get<std::string>(), "N / m^k"));
}

TEST(ComponentModel, NonUtf8TextIsWrittenNotFatal) {
  const ScratchDir dir;
  const std::string path = dir.File("latin1.json");
  ComponentModel model = MakeFittedModel();
  model.input.name = "Geschwindigkeit \xfc";  // Latin-1, not UTF-8
  ASSERT_NO_THROW(WriteComponentModel(path, model));
  EXPECT_EQ(ReadComponentModel(path).input.name, "Geschwindigkeit \xef\xbf\xbd");  // U+FFFD
}

// ------------------------------------------------------------ the writer refuses

TEST(ComponentModel, WriterRefusesWhatTheReaderWouldReject) {
  const ScratchDir dir;
  const std::string path = dir.File("bad.json");
  WriteText(path, "previous");

  ComponentModel nan_coefficient = MakeFittedModel();
  nan_coefficient.coefficients[1] = kNaN;
  ExpectErrorAt(CatchInputError([&] { WriteComponentModel(path, nan_coefficient); }), path, 0,
                "coefficients[1]", "refusing to write an invalid model: expected a finite number");

  ComponentModel short_si = MakeFittedModel();
  short_si.coefficients_si.pop_back();
  ExpectErrorAt(CatchInputError([&] { WriteComponentModel(path, short_si); }), path, 0,
                "coefficients_si", "has 3 entries, expected degree + 1 = 4");

  EXPECT_EQ(ReadFile(path), "previous");
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"bad.json"}));
}

TEST(ComponentModel, WriteIntoMissingDirectoryThrows) {
  const ScratchDir dir;
  const std::string path = dir.File("missing/model.json");
  ExpectErrorAt(CatchInputError([&] { WriteComponentModel(path, MakeFittedModel()); }), path, 0, "",
                "directory '" + dir.File("missing") + "': No such file or directory");
}

// ------------------------------------------------------------ the reader rejects

// One change to a valid document and the error it must give.
struct Mutation {
  std::string pointer;        // JSON pointer of the value to change
  std::optional<json> value;  // new value; nullopt removes the field
  std::string field;          // the field path the error must name
  std::string fragment;       // part of the explanation
};

json Mutated(const Mutation& mutation) {
  json document = ToJson(MakeFittedModel());
  const json::json_pointer pointer(mutation.pointer);
  if (mutation.value) {
    document[pointer] = *mutation.value;
  } else {
    document.at(pointer.parent_pointer()).erase(pointer.back());
  }
  return document;
}

void ExpectRejected(const std::vector<Mutation>& mutations) {
  for (const Mutation& mutation : mutations) {
    SCOPED_TRACE(mutation.pointer);
    const json document = Mutated(mutation);
    ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(document, "spring.json"); }),
                  "spring.json", 0, mutation.field, mutation.fragment);
  }
}

TEST(ComponentModelReader, RejectsMissingFields) {
  const std::string missing = "missing required field";
  std::vector<Mutation> mutations;
  for (const char* field :
       {"schema", "version", "component", "input", "output", "degree", "coefficients",
        "coefficients_si", "scaling", "scaled_coefficients", "domain", "domain_si", "stats",
        "degrees", "selection", "warnings", "provenance", "units", "uncertainty", "robust"}) {
    mutations.push_back({std::string("/") + field, std::nullopt, field, missing});
  }
  for (const char* field : {"method", "covariance", "parameters", "dof", "sigma"}) {
    mutations.push_back(
        {std::string("/uncertainty/") + field, std::nullopt, std::string("uncertainty.") + field, missing});
  }
  for (const char* field : {"method", "tuning", "scale", "ols_sigma", "robust_sigma", "sigma", "iterations",
                            "max_iterations", "tolerance", "converged", "points", "downweighted", "rejected",
                            "min_weight"}) {
    mutations.push_back({std::string("/robust/") + field, std::nullopt, std::string("robust.") + field, missing});
  }
  for (const char* field : {"name", "unit", "convention"}) {
    mutations.push_back(
        {std::string("/input/") + field, std::nullopt, std::string("input.") + field, missing});
    mutations.push_back(
        {std::string("/output/") + field, std::nullopt, std::string("output.") + field, missing});
  }
  for (const char* field : {"center", "scale"}) {
    mutations.push_back(
        {std::string("/scaling/") + field, std::nullopt, std::string("scaling.") + field, missing});
  }
  for (const char* field : {"n", "dof", "sse", "sst", "r2", "adj_r2", "rmse", "error_pct", "aic",
                            "bic", "cond", "rank", "cv_rmse", "stderr", "ci95"}) {
    mutations.push_back(
        {std::string("/stats/") + field, std::nullopt, std::string("stats.") + field, missing});
  }
  for (const char* field :
       {"degree", "r2", "adj_r2", "rmse", "error_pct", "aic", "bic", "cv_rmse"}) {
    mutations.push_back({std::string("/degrees/1/") + field, std::nullopt,
                         std::string("degrees[1].") + field, missing});
  }
  for (const char* field : {"file", "sha256", "columns", "options", "version"}) {
    mutations.push_back({std::string("/provenance/") + field, std::nullopt,
                         std::string("provenance.") + field, missing});
  }
  ExpectRejected(mutations);
}

TEST(ComponentModelReader, RejectsUnknownFieldsAtEveryLevel) {
  const std::string unknown = "unknown field";
  ExpectRejected({
      {"/extra", json(1), "extra", unknown},
      {"/Degree", json(3), "Degree", unknown},
      {"/input/units", json("mm"), "input.units", unknown},
      {"/output/scale", json(1), "output.scale", unknown},
      {"/scaling/offset", json(0), "scaling.offset", unknown},
      {"/stats/stderr_raw", json::array(), "stats.stderr_raw", unknown},
      {"/stats/rmsee", json(1.0), "stats.rmsee", "expected one of: n, dof"},
      {"/degrees/0/sse", json(1.0), "degrees[0].sse", unknown},
      {"/provenance/date", json("today"), "provenance.date", unknown},
  });
}

TEST(ComponentModelReader, FreeFormObjectsAcceptAnything) {
  for (const char* pointer : {"/provenance/columns/z", "/provenance/options/new_option",
                              "/units/note", "/units/coefficients"}) {
    SCOPED_TRACE(pointer);
    const json document = Mutated({pointer, json({{"any", {1, 2}}}), "", ""});
    const ComponentModel model = ComponentModelFromJson(document, "spring.json");
    EXPECT_EQ(model.degree, 3);
  }
  json no_units_content = ToJson(MakeFittedModel());
  no_units_content["units"] = json::object();
  EXPECT_NO_THROW(ComponentModelFromJson(no_units_content, "spring.json"));
}

TEST(ComponentModelReader, RejectsWrongSchemaAndVersion) {
  ExpectRejected({
      {"/schema", json("qcar.vehicle"), "schema", "not a component model"},
      {"/schema", json(1), "schema", "expected a string"},
      {"/version", json(8), "version",
       "unsupported schema version 8 (this qcar reads versions 1 to 7)"},
      {"/version", json(0), "version", "unsupported schema version 0"},
      {"/version", json("1"), "version", "expected an integer"},
      {"/version", json(1.0), "version", "expected an integer"},
  });
}

TEST(ComponentModelReader, VersionIsCheckedBeforeFields) {
  // A newer file may have new fields; the message must be about the version.
  json document = ToJson(MakeFittedModel());
  document["version"] = 8;
  document["new_in_version_8"] = true;
  document.erase("stats");
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(document, "spring.json"); }),
                "spring.json", 0, "version", "unsupported schema version 8");
}

TEST(ComponentModelReader, RejectsNonObjectDocument) {
  for (const json& document : {json::array(), json(3), json("text"), json(nullptr)}) {
    ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(document, "spring.json"); }),
                  "spring.json", 0, "", "expected a JSON object at the top level");
  }
}

TEST(ComponentModelReader, RejectsWrongTypes) {
  ExpectRejected({
      {"/component", json("wheel"), "component", "unknown component kind 'wheel'"},
      {"/component", json(1), "component", "expected a string"},
      {"/input", json("velocity"), "input", "expected an object"},
      {"/input/unit", json("furlong"), "input.unit", "unknown unit 'furlong'"},
      {"/output/unit", json("KN"), "output.unit", "unknown unit 'KN'"},
      {"/output/convention", json(nullptr), "output.convention", "expected a string, found null"},
      {"/degree", json("3"), "degree", "expected an integer"},
      {"/degree", json(3.5), "degree", "expected an integer"},
      {"/degree", json(-1), "degree", "must not be negative"},
      {"/coefficients", json::object(), "coefficients", "expected an array"},
      {"/coefficients/1", json(nullptr), "coefficients[1]", "expected a finite number, found null"},
      {"/coefficients/1", json("1.0"), "coefficients[1]",
       "expected a finite number, found the string"},
      {"/coefficients_si/0", json(true), "coefficients_si[0]", "expected a finite number"},
      {"/scaled_coefficients/3", json::array(), "scaled_coefficients[3]",
       "expected a finite number"},
      {"/scaling", json::array({1, 2}), "scaling", "expected an object"},
      {"/scaling/center", json(nullptr), "scaling.center", "expected a finite number"},
      {"/domain/0", json(nullptr), "domain[0]", "expected a finite number"},
      {"/domain_si", json("0..1"), "domain_si", "expected an array"},
      {"/stats", json(1), "stats", "expected an object"},
      {"/stats/rmse", json("0.5"), "stats.rmse", "expected a number or null"},
      {"/stats/cv_rmse", json::array(), "stats.cv_rmse", "expected a number or null"},
      {"/stats/n", json(2.5), "stats.n", "expected an integer"},
      {"/stats/n", json(-1), "stats.n", "must not be negative"},
      {"/stats/rank", json(nullptr), "stats.rank", "expected an integer"},
      {"/stats/dof", json(10000000000LL), "stats.dof", "out of range"},
      {"/stats/dof", json(10000000000ULL), "stats.dof", "out of range"},
      {"/stats/stderr", json(nullptr), "stats.stderr", "expected an array"},
      {"/stats/stderr/2", json("a"), "stats.stderr[2]", "expected a number or null"},
      {"/stats/ci95/1/0", json(true), "stats.ci95[1][0]",
       "expected a number or null, found boolean"},
      {"/stats/ci95/1", json(0.5), "stats.ci95[1]", "expected an array"},
      {"/degrees", json::object(), "degrees", "expected an array"},
      {"/degrees/0", json(5), "degrees[0]", "expected an object"},
      {"/degrees/0/degree", json(1.5), "degrees[0].degree", "expected an integer"},
      {"/degrees/1/r2", json("high"), "degrees[1].r2", "expected a number or null"},
      {"/selection", json(3), "selection", "expected a string"},
      {"/warnings", json("none"), "warnings", "expected an array"},
      {"/warnings/0", json(1), "warnings[0]", "expected a string"},
      {"/provenance", json::array(), "provenance", "expected an object"},
      {"/provenance/file", json(nullptr), "provenance.file", "expected a string"},
      {"/provenance/sha256", json("xyz"), "provenance.sha256", "64 lower-case hex digits"},
      {"/provenance/sha256", json(std::string(64, 'A')), "provenance.sha256", "64 lower-case hex"},
      {"/provenance/columns", json::array(), "provenance.columns", "expected an object"},
      {"/provenance/options", json("fast"), "provenance.options", "expected an object"},
      {"/provenance/version", json(1), "provenance.version", "expected a string"},
      {"/units", json("SI"), "units", "expected an object"},
  });
}

TEST(ComponentModelReader, RejectsNonFiniteNumbers) {
  // Only a json built in memory can hold these; a file can only say null.
  ExpectRejected({
      {"/coefficients/0", json(kNaN), "coefficients[0]", "found a non-finite number"},
      {"/coefficients_si/2", json(kInf), "coefficients_si[2]", "expected a finite number"},
      {"/scaling/center", json(-kInf), "scaling.center", "expected a finite number"},
      {"/domain/1", json(kNaN), "domain[1]", "expected a finite number"},
      {"/stats/rmse", json(kInf), "stats.rmse", "expected a number or null, found a non-finite"},
      {"/stats/ci95/0/1", json(kNaN), "stats.ci95[0][1]", "expected a number or null"},
  });
}

TEST(ComponentModelReader, RejectsBadSizesAndRanges) {
  json four = json::array({1, 2, 3, 4});
  ExpectRejected({
      {"/coefficients", json::array({1, 2, 3}), "coefficients",
       "has 3 entries, expected degree + 1 = 4"},
      {"/coefficients_si", json::array({1, 2, 3, 4, 5}), "coefficients_si", "has 5 entries"},
      {"/scaled_coefficients", json::array(), "scaled_coefficients", "has 0 entries"},
      {"/degree", json(2), "coefficients", "has 4 entries, expected degree + 1 = 3"},
      {"/stats/stderr", json::array({1, 2}), "stats.stderr", "expected 0 or degree + 1 = 4"},
      {"/stats/ci95", json::array({json::array({1, 2})}), "stats.ci95",
       "expected 0 or degree + 1 = 4"},
      {"/stats/ci95/2", json::array({1, 2, 3}), "stats.ci95[2]", "has 3 entries"},
      {"/domain", json::array({3, 1}), "domain", "min 3.0 is greater than max 1.0"},
      {"/domain", json::array({1}), "domain", "has 1 entries, expected [min, max] = 2"},
      {"/domain", four, "domain", "has 4 entries"},
      {"/domain_si", json::array({0.1, -0.1}), "domain_si", "greater than max"},
      {"/scaling/scale", json(0), "scaling.scale", "must be > 0"},
      {"/scaling/scale", json(-1.5), "scaling.scale", "must be > 0"},
  });
}

TEST(ComponentModelReader, RejectsAnUncertaintyThatIsNoCovariance) {
  ExpectRejected({
      {"/uncertainty", json("none"), "uncertainty", "expected an object"},
      {"/uncertainty/covariance", json::array({json::array({1, 0, 0, 0})}), "uncertainty.covariance",
       "has 1 entries, expected degree + 1 = 4"},
      {"/uncertainty/covariance/1", json::array({0, 1, 0}), "uncertainty.covariance[1]", "has 3 entries"},
      {"/uncertainty/covariance/1/2", json(nullptr), "uncertainty.covariance[1][2]", "expected a finite number"},
      {"/uncertainty/covariance/2/2", json(-1.0), "uncertainty.covariance[2][2]", "a variance must not be negative"},
      {"/uncertainty/covariance/3/0", json(1e-3), "uncertainty.covariance[3][0]", "not symmetric"},
      {"/uncertainty/parameters", json(5), "uncertainty.parameters", "must be in 1..degree + 1 = 4"},
      {"/uncertainty/parameters", json(0), "uncertainty.parameters", "must be in 1..degree + 1"},
      {"/uncertainty/dof", json(0), "uncertainty.dof", "must be >= 1"},
      {"/uncertainty/sigma", json(-0.5), "uncertainty.sigma", "must not be negative"},
      {"/uncertainty/sigma", json(nullptr), "uncertainty.sigma", "expected a finite number"},
      {"/uncertainty/method", json(1), "uncertainty.method", "expected a string"},
      {"/uncertainty/extra", json(1), "uncertainty.extra", "unknown field"},
      {"/robust/method", json("cauchy"), "robust.method", "expected \"bisquare\" or \"huber\""},
      {"/robust/converged", json(1), "robust.converged", "expected true or false"},
      {"/robust/iterations", json(-1), "robust.iterations", "must not be negative"},
      {"/robust/min_weight", json(1.5), "robust.min_weight", "must be in [0, 1]"},
      {"/robust/tuning", json(nullptr), "robust.tuning", "expected a finite number"},
      {"/robust/weights", json::array(), "robust.weights", "unknown field"},
  });
}

TEST(ComponentModelReader, NullMeansNoUncertaintyOrLeastSquares) {
  json document = ToJson(MakeFittedModel());
  document["uncertainty"] = nullptr;
  document["robust"] = nullptr;
  const ComponentModel model = ComponentModelFromJson(document, "spring.json");
  EXPECT_FALSE(model.uncertainty);
  EXPECT_FALSE(model.robust);
  EXPECT_TRUE(ToJson(model)["uncertainty"].is_null());
}

// A file older qcar wrote (version 1) reads on, without an uncertainty; a
// version-1 file holding one is malformed.
TEST(ComponentModelReader, Version1FilesStayReadable) {
  json document = ToJson(MakeFittedModel());
  document["version"] = 1;
  document.erase("uncertainty");
  document.erase("robust");
  const ComponentModel model = ComponentModelFromJson(document, "old.json");
  EXPECT_FALSE(model.uncertainty);
  EXPECT_EQ(model.degree, 3);
  document["uncertainty"] = nullptr;
  ExpectErrorAt(CatchInputError([&] { ComponentModelFromJson(document, "old.json"); }), "old.json", 0,
                "uncertainty", "unknown field");
}

TEST(ComponentModel, WriterRefusesEffectsWithAnUncertainty) {
  const ScratchDir dir;
  ComponentModel model = MakeFittedModel();
  model.effects = {sim::testing::Lag(0.02)};
  ExpectErrorAt(CatchInputError([&] { WriteComponentModel(dir.File("m.json"), model); }), dir.File("m.json"), 0,
                "uncertainty", "no schema version holds both effects and an uncertainty");
  EXPECT_TRUE(dir.Entries().empty());
}

TEST(ComponentModelReader, AcceptsEmptyUncertaintiesAndIntegerNumbers) {
  json document = ToJson(MakeFittedModel());
  document["stats"]["stderr"] = json::array();
  document["stats"]["ci95"] = json::array();
  document["domain"] = json::array({-2, 3});    // integers are numbers too
  document["domain_si"] = json::array({5, 5});  // min == max is allowed
  const ComponentModel model = ComponentModelFromJson(document, "spring.json");
  EXPECT_TRUE(model.stats.stderr_raw.empty());
  EXPECT_TRUE(model.stats.ci95.empty());
  EXPECT_EQ(model.domain[0], -2.0);
  EXPECT_EQ(model.domain_si[1], 5.0);
}

// ------------------------------------------------------------ reading files

TEST(ComponentModelFile, SyntaxErrorNamesTheLine) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteText(path,
            "{\n  \"schema\": \"qcar.component_model\",\n  \"version\": 1,\n"
            "  \"component\": spring,\n  \"degree\": 1\n}\n");
  const InputError error = CatchInputError([&] { ReadComponentModel(path); });
  ExpectErrorAt(error, path, 4, "", "invalid JSON");
  EXPECT_FALSE(Contains(error.what(), "[json.exception")) << error.what();
}

TEST(ComponentModelFile, TrailingCommaAndTruncationNameTheLine) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteText(path, "{\r\n  \"schema\": \"qcar.component_model\",\r\n}\r\n");
  ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 3, "", "invalid JSON");
  WriteText(path, "{\n  \"schema\": \"qcar");
  ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 2, "", "invalid JSON");
  WriteText(path, "");
  ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 1, "", "invalid JSON");
}

TEST(ComponentModelFile, NumberOverflowNamesTheLine) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  WriteText(path,
            "{\n\"schema\": \"qcar.component_model\",\n\"version\": 1,\n\n\"degree\": 1e400\n}\n");
  ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 5, "degree", "number overflow");
}

TEST(ComponentModelFile, DuplicateFieldsAreRejectedWithTheirPath) {
  const ScratchDir dir;
  const std::string path = dir.File("model.json");
  const std::pair<const char*, const char*> cases[] = {
      {R"({"selection": "a", "selection": "b"})", "selection"},
      {R"({"stats": {"n": 1, "n": 2}})", "stats.n"},
      {R"({"degrees": [{"r2": 1}, {"r2": 1, "bic": 2, "r2": 2}]})", "degrees[1].r2"},
      {R"({"a": [[], [1, {"b": {"c": 1, "c": 1}}]]})", "a[1][1].b.c"},
  };
  for (const auto& [text, field] : cases) {
    WriteText(path, text);
    ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 1, field,
                  "duplicate field");
  }
}

TEST(ComponentModelFile, ValidationErrorsNameFileAndField) {
  const ScratchDir dir;
  const std::string path = dir.File("spring.json");
  json document = ToJson(MakeFittedModel());
  document["stats"]["rmse"] = "small";
  WriteText(path, document.dump(2));
  const InputError error = CatchInputError([&] { ReadComponentModel(path); });
  ExpectErrorAt(error, path, 0, "stats.rmse", "expected a number or null");
  EXPECT_TRUE(Contains(error.what(), path + ": 'stats.rmse': expected a number or null"))
      << error.what();
}

TEST(ComponentModelFile, MissingFile) {
  const ScratchDir dir;
  const std::string path = dir.File("none.json");
  ExpectErrorAt(CatchInputError([&] { ReadComponentModel(path); }), path, 0, "", "cannot open");
}

// ------------------------------------------------------------ component kinds

TEST(ComponentKind, NamesRoundTrip) {
  for (ComponentKind kind : {ComponentKind::kSpring, ComponentKind::kDamper, ComponentKind::kTire,
                             ComponentKind::kGeneric}) {
    EXPECT_EQ(ParseComponentKind(ToString(kind), "--component"), kind);
  }
  EXPECT_STREQ(ToString(ComponentKind::kTire), "tire");
}

TEST(ComponentKind, UnknownNameNamesContext) {
  const InputError error = CatchInputError([] { ParseComponentKind("Spring", "--component"); });
  EXPECT_EQ(error.field(), "--component");
  EXPECT_TRUE(Contains(error.what(), "'--component': unknown component kind 'Spring'"))
      << error.what();
  EXPECT_TRUE(Contains(error.what(), "spring, damper, tire, generic")) << error.what();
}

}  // namespace
}  // namespace qcar::model
