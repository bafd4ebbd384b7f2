// End-to-end tests of how qcar reads its inputs: the CSV dialects users
// bring (quoted exports, German Excel, the layouts of measured benchmark
// files), the options that settle what detection cannot, the format stated
// in the output and the provenance, and the size caps and regular-file rule
// on every command. The expected numbers come from a fit of the same values
// written as plain CSV, never from the reader under test.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fit/synthetic.h"
#include "model/component_model.h"
#include "tests/qcar_cli.h"

namespace qcar {
namespace {

using qcar::testing::RunQcar;
using RunResult = qcar::testing::CommandResult;

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class InputCli : public qcar::testing::TempDirTest {
 protected:
  // A spring curve (truth 20 + 3 x + 0.01 x^2, x in mm) as number pairs.
  std::vector<std::pair<std::string, std::string>> SpringPoints(int n = 30) const {
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0, 2);
    std::vector<std::pair<std::string, std::string>> points;
    char x[32], y[32];
    for (int i = 0; i < n; ++i) {
      const double xi = 10 + 5.0 * i;
      std::snprintf(x, sizeof x, "%.4f", xi);
      std::snprintf(y, sizeof y, "%.4f", 20 + 3 * xi + 0.01 * xi * xi + noise(rng));
      points.emplace_back(x, y);
    }
    return points;
  }

  static std::string WithDecimalComma(std::string number) {
    for (char& c : number) c = c == '.' ? ',' : c;
    return number;
  }

  // Fits `file` at degree 2 and returns the model written.
  model::ComponentModel FitModel(const std::string& file, const std::string& extra, RunResult* run = nullptr) {
    std::string name = "m";  // appended piecewise: GCC 12 warns falsely (-Wrestrict) on "m" + std::string
    name += std::to_string(++fits_);
    name += ".json";
    const std::string json = Path(name);
    const RunResult result = RunQcar("fit " + file + " --x deflection --y force --component spring --degree 2 --json " +
                                     json + " " + extra);
    if (run) *run = result;
    EXPECT_EQ(result.exit_code, 0) << result.output;
    return model::ReadComponentModel(json);
  }

  // The same points as plain CSV, fitted: the reference for every dialect.
  model::ComponentModel PlainReference() {
    std::string csv = "deflection [mm],force [N]\n";
    for (const auto& [x, y] : SpringPoints()) csv += x + "," + y + "\n";
    return FitModel(Write("plain.csv", csv), "");
  }

  int fits_ = 0;
};

TEST_F(InputCli, QuotedExportFromRWithRowNamesReadsAsThePlainFile) {
  // R's write.csv: quoted header, a quoted row-name column with an empty name.
  std::string csv = "\"\",\"deflection (mm)\",\"force (N)\"\r\n";
  int row = 0;
  for (const auto& [x, y] : SpringPoints()) {
    csv += '"';
    csv += std::to_string(++row);
    csv += "\"," + x + "," + y + "\r\n";
  }
  RunResult run;
  const model::ComponentModel quoted = FitModel(Write("r.csv", csv), "", &run);
  EXPECT_TRUE(Has(run.output, "csv: delimiter ',' (detected), decimal point")) << run.output;
  EXPECT_EQ(quoted.input.unit, "mm");
  EXPECT_EQ(quoted.input.name, "deflection");
  EXPECT_EQ(quoted.coefficients, PlainReference().coefficients);
  EXPECT_EQ(quoted.provenance.options["csv"]["delimiter"], ",");
  EXPECT_EQ(quoted.provenance.options["csv"]["delimiter_detected"], true);
}

TEST_F(InputCli, GermanExcelExportReadsWithDecimalComma) {
  std::string csv = "\xEF\xBB\xBF\"deflection [mm]\";\"force [N]\"\r\n";
  for (const auto& [x, y] : SpringPoints()) csv += WithDecimalComma(x) + ";" + WithDecimalComma(y) + "\r\n";
  const std::string file = Write("de.csv", csv);

  const RunResult refused = RunQcar("fit " + file + " --x deflection --y force --degree 2");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_TRUE(Has(refused.output, file + ":2: 'deflection'")) << refused.output;
  EXPECT_TRUE(Has(refused.output, "--decimal-comma")) << refused.output;

  RunResult run;
  const model::ComponentModel german = FitModel(file, "--decimal-comma", &run);
  EXPECT_TRUE(Has(run.output, "csv: delimiter ';' (detected), decimal comma")) << run.output;
  EXPECT_EQ(german.provenance.options["csv"]["decimal_mark"], ",");
  EXPECT_EQ(german.coefficients, PlainReference().coefficients);
}

TEST_F(InputCli, AmbiguousDelimiterNamesTheOptionAndTheOptionSettlesIt) {
  std::string csv;
  for (const auto& [x, y] : SpringPoints()) csv += WithDecimalComma(x) + ";" + WithDecimalComma(y) + "\n";
  const std::string file = Write("bare.csv", csv);
  const RunResult ambiguous = RunQcar("fit " + file + " --x 1 --y 2 --degree 2");
  EXPECT_EQ(ambiguous.exit_code, 2) << ambiguous.output;
  EXPECT_TRUE(Has(ambiguous.output, "'--delimiter': cannot tell the delimiter")) << ambiguous.output;

  const std::string json = Path("bare.json");
  const RunResult given = RunQcar("fit " + file + " --x 1 --y 2 --degree 2 --delimiter ';' --decimal-comma --json " + json);
  ASSERT_EQ(given.exit_code, 0) << given.output;
  EXPECT_TRUE(Has(given.output, "delimiter ';' (given), decimal comma")) << given.output;
  EXPECT_EQ(model::ReadComponentModel(json).provenance.options["csv"]["delimiter_detected"], false);

  EXPECT_EQ(RunQcar("fit " + file + " --x 1 --y 2 --delimiter x").exit_code, 1);
}

TEST_F(InputCli, SilverboxLayoutWithQuotedHeaderAndTrailingDelimiter) {
  std::string csv = "\"deflection\",\"force\",\n";
  for (const auto& [x, y] : SpringPoints()) csv += x + "," + y + ",\n";
  RunResult run;
  const model::ComponentModel m = FitModel(Write("sb.csv", csv), "--x-unit mm --y-unit N", &run);
  EXPECT_TRUE(Has(run.output, "trailing delimiter")) << run.output;
  EXPECT_EQ(m.provenance.options["csv"]["trailing_delimiter"], true);
  EXPECT_EQ(m.coefficients, PlainReference().coefficients);
}

TEST_F(InputCli, IdentifyReadsTheDykeNeesLayoutAndReportsTheFormat) {
  // Quoted names, a trailing comma, and an unused column filled only on the
  // first row, as in the MR damper benchmark's converted files.
  fit::SyntheticSpec spec;
  spec.component = model::ComponentKind::kDamper;
  spec.polynomial = {0, 1500, 0, 400};
  spec.frequencies = {0.8};
  spec.amplitudes = {0.05};
  spec.effects = {{"coulomb_friction", {50, 0.02}}};
  spec.noise_sigma = 5;
  spec.seed = 5;
  const fit::SyntheticRecord r = fit::GenerateRecord(spec);
  std::string csv = "\"t\",\"fs\",\"V\",\"F\",\n";
  char line[160];
  for (std::size_t i = 0; i < r.x.size(); ++i) {
    std::snprintf(line, sizeof line, "%.6f,%s,%.7f,%.5f,\n", r.t[i], i == 0 ? "3004.8" : "", r.x[i], r.y[i]);
    csv += line;
  }
  const std::string report_path = Path("report.json");
  const RunResult run = RunQcar("identify " + Write("dyke.csv", csv) +
                                " --x V --y F --t t --x-unit m/s --y-unit N --component damper"
                                " --effects coulomb_friction --report " + report_path);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(Has(run.output, "csv: delimiter ',' (detected), trailing delimiter, decimal point")) << run.output;
  std::ifstream in(report_path);
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["input"]["csv"]["trailing_delimiter"], true);
  EXPECT_EQ(report["input"]["n"], r.x.size());
  // The unused column's empty cells are no error, but selecting it is.
  const RunResult fs = RunQcar("identify " + Path("dyke.csv") + " --x fs --y F --t t --report " + Path("r2.json"));
  EXPECT_EQ(fs.exit_code, 2) << fs.output;
  EXPECT_TRUE(Has(fs.output, "dyke.csv:3: 'fs': empty cell")) << fs.output;
}

TEST_F(InputCli, SimRoadFileTakesTheCsvOptions) {
  const std::string road = Write("road.csv", "t [s];road [m]\n0;0\n0,25;0,01\n0,5;0\n0,75;-0,01\n1;0\n");
  const std::string base = "sim --vehicle light --t-end 0.5 --road file:" + road;
  const RunResult refused = RunQcar(base);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_TRUE(Has(refused.output, "--decimal-comma")) << refused.output;
  const RunResult run = RunQcar(base + " --decimal-comma");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(Has(run.output, "road file: csv delimiter ';' (detected), decimal comma")) << run.output;
  const RunResult compare = RunQcar("compare" + base.substr(3) + " --delimiter ';' --decimal-comma");
  EXPECT_EQ(compare.exit_code, 0) << compare.output;
  EXPECT_TRUE(Has(compare.output, "road file: csv delimiter ';' (given), decimal comma")) << compare.output;
}

// ------------------------------------------------------------ regular files and caps

TEST_F(InputCli, NonRegularInputsAreRefusedAtOnce) {
  const RunResult zero = RunQcar("fit /dev/zero --x 1 --y 2");
  EXPECT_EQ(zero.exit_code, 2) << zero.output;
  EXPECT_TRUE(Has(zero.output, "/dev/zero: cannot read: a character device, not a regular file")) << zero.output;

  const RunResult directory = RunQcar("identify " + dir_.string() + " --x 1 --y 2 --report " + Path("r.json"));
  EXPECT_EQ(directory.exit_code, 2) << directory.output;
  EXPECT_TRUE(Has(directory.output, "a directory, not a regular file")) << directory.output;

  const RunResult law = RunQcar("sim --vehicle light --spring /dev/zero --road sine:amplitude=0.01,frequency=1 --t-end 0.1");
  EXPECT_EQ(law.exit_code, 2) << law.output;
  EXPECT_TRUE(Has(law.output, "character device")) << law.output;

  const std::string fifo = Path("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Should qcar wait for a writer, this opens one after 20 s so the test ends.
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::seconds(20));
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  });
  const auto start = std::chrono::steady_clock::now();
  const RunResult pipe = RunQcar("fit " + fifo + " --x 1 --y 2");
  const auto seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  release.detach();
  EXPECT_EQ(pipe.exit_code, 2) << pipe.output;
  EXPECT_TRUE(Has(pipe.output, "a pipe or FIFO, not a regular file")) << pipe.output;
  EXPECT_LT(seconds, 15) << "qcar waited for a writer on the FIFO";
}

TEST_F(InputCli, DataCapIsRaisedByTheGlobalOptionBeforeOrAfterTheCommand) {
  std::string csv = "deflection [mm],force [N]\n";
  for (const auto& [x, y] : SpringPoints(200)) csv += x + "," + y + "\n";
  ASSERT_GT(csv.size(), 2048u);
  const std::string file = Write("spring.csv", csv);
  const std::string fit = "fit " + file + " --x deflection --y force --degree 2";

  const RunResult capped = RunQcar("--max-input-size 2K " + fit);
  EXPECT_EQ(capped.exit_code, 2) << capped.output;
  EXPECT_TRUE(Has(capped.output, "larger than the 2 KiB limit for data files")) << capped.output;
  EXPECT_TRUE(Has(capped.output, "--max-input-size")) << capped.output;

  EXPECT_EQ(RunQcar(fit + " --max-input-size 2K").exit_code, 2);  // after the subcommand too
  EXPECT_EQ(RunQcar(fit + " --max-input-size 1M").exit_code, 0);
  EXPECT_EQ(RunQcar("--max-input-size 1M " + fit).exit_code, 0);

  const RunResult bad = RunQcar("--max-input-size lots " + fit);
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_TRUE(Has(bad.output, "--max-input-size")) << bad.output;
}

TEST_F(InputCli, JsonCapCoversModelFilesAndSweepSpecs) {
  std::string csv = "deflection [mm],force [N]\n";
  for (const auto& [x, y] : SpringPoints()) csv += x + "," + y + "\n";
  const std::string json = Path("spring.json");
  ASSERT_EQ(RunQcar("fit " + Write("s.csv", csv) + " --x deflection --y force --component spring --json " + json)
                .exit_code,
            0);
  const std::string eval = "eval " + json + " 50";
  const RunResult capped = RunQcar("--max-json-size 1K " + eval);
  EXPECT_EQ(capped.exit_code, 2) << capped.output;
  EXPECT_TRUE(Has(capped.output, json + ": cannot read")) << capped.output;
  EXPECT_TRUE(Has(capped.output, "limit for JSON files; raise it with `qcar --max-json-size SIZE`")) << capped.output;
  // The data cap does not apply to JSON files.
  EXPECT_EQ(RunQcar("--max-input-size 1K " + eval).exit_code, 0);

  const std::string spec = Write("sweep.json", "{" + std::string(2000, ' ') + "}");
  const RunResult sweep = RunQcar("--max-json-size 1K sweep " + spec + " --out " + Path("out.csv"));
  EXPECT_EQ(sweep.exit_code, 2) << sweep.output;
  EXPECT_TRUE(Has(sweep.output, "--max-json-size")) << sweep.output;
}

}  // namespace
}  // namespace qcar
