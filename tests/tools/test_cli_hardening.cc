// Hardening of the qcar command line, end to end through the binary (issue
// 9): no shell anywhere, strict JSON in every reader, exit 2 for every bad
// input, and user files protected by the output rules of
// model/output_file.h. Commands run from argument vectors (RunQcarArgv), so
// hostile arguments reach qcar exactly as written here.

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/qcar_cli.h"

namespace qcar {
namespace {

namespace fs = std::filesystem;
using qcar::testing::RunQcarArgv;
using qcar::testing::SeparateResult;

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

std::string Repeat(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

// A linear spring record in SI (truth F = 18000 x + 5, small deterministic wiggle).
std::string SpringCsv() {
  std::string csv = "deflection [m],force [N]\n";
  for (int i = 0; i <= 60; ++i) {
    const double x = 0.005 * i;
    csv += std::to_string(x) + "," + std::to_string(5 + 18000 * x + ((i * 7) % 5 - 2)) + "\n";
  }
  return csv;
}

// A damper dyno record with time (for identify; truth F = 1500 v + 80 tanh(v / 0.03)).
std::string DamperCsv() {
  std::string csv = "time [s],velocity [m/s],force [N]\n";
  for (int i = 0; i < 400; ++i) {
    const double t = 0.002 * i;
    const double v = 0.4 * std::sin(2 * 3.14159265358979 * 1.5 * t);
    csv += std::to_string(t) + "," + std::to_string(v) + "," +
           std::to_string(1500 * v + 80 * std::tanh(v / 0.03) + ((i * 13) % 7 - 3)) + "\n";
  }
  return csv;
}

// A vehicle whose spring law is a model file (so that a file named inside
// another file is an input too) and whose damper and tire are inline.
std::string VehicleJson(const std::string& spring_law) {
  return R"({"schema": "qcar.vehicle", "version": 1, "name": "test car",
  "sprung_mass": 300, "unsprung_mass": 40, "gravity": 9.80665,
  "spring": {"law": ")" + spring_law + R"("},
  "damper": {"law": {"coefficients_si": [0, 1200]}},
  "tire": {"law": {"coefficients_si": [0, 180000]}}})";
}

const char* kSpec = R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
  "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 0.5, "dt": 0.001,
  "axes": [{"parameter": "sprung_mass", "values": [250, 300]}],
  "metrics": ["sprung_acceleration_wk_rms"]})";

class Hardening : public qcar::testing::TempDirTest {
 protected:
  std::vector<std::string> Fit(const std::string& data) const {
    return {"fit", data, "--x", "deflection", "--y", "force", "--component", "spring", "--degree", "1"};
  }
  std::vector<std::string> Sim(const std::string& vehicle) const {
    return {"sim", "--vehicle", vehicle, "--road", "step:height=0.02,rise=0.05", "--t-end", "0.5", "--dt", "0.001"};
  }
  std::vector<std::string> Identify(const std::string& data) const {
    return {"identify", data, "--x", "velocity", "--y", "force", "--t", "time", "--component", "damper",
            "--max-degree", "3", "--max-effects", "0"};
  }
  static std::vector<std::string> With(std::vector<std::string> base, const std::vector<std::string>& more) {
    base.insert(base.end(), more.begin(), more.end());
    return base;
  }
  // A model file fitted by qcar itself, for the vehicle's spring.
  std::string SpringLaw() const {
    const std::string law = Path("spring_law.json");
    const SeparateResult r = RunQcarArgv(With(Fit(Write("spring_for_law.csv", SpringCsv())), {"--json", law, "--quiet"}));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return law;
  }
  static void ExpectRefused(const SeparateResult& r, int code, const std::string& words) {
    EXPECT_EQ(r.exit_code, code) << r.out << r.err;
    EXPECT_TRUE(Has(r.err, words)) << "missing \"" << words << "\" in: " << r.err;
    EXPECT_FALSE(Has(r.err, "internal error")) << r.err;
  }
};

// ----------------------------------------------------------- 1. no shell

// Each of these ran `touch` through popen's shell before (issue 9) and
// exited 0. Now the path is a program name that does not exist: exit 2.
TEST_F(Hardening, BenchReferenceIsNeverShellSyntax) {
  const std::string marker = Path("marker");
  const std::vector<std::string> bench = {"bench", "--repetitions", "1", "--members", "8", "--steps", "10"};
  for (const std::string& reference :
       {"$(touch " + marker + ")", "/bin/true\"; touch " + marker + "; \"", "`touch " + marker + "`"}) {
    const SeparateResult r = RunQcarArgv(With(bench, {"--reference", reference}));
    ExpectRefused(r, 2, "'--reference': yardstick");
    EXPECT_TRUE(Has(r.err, "could not be started")) << r.err;
    EXPECT_FALSE(fs::exists(marker)) << reference;
  }
  for (const std::string& reference : {"`touch " + marker + "`", "$(touch " + marker + ")"}) {
    const SeparateResult r = RunQcarArgv(bench, {"QCAR_REFERENCE_RK4=" + reference});
    ExpectRefused(r, 2, "'$QCAR_REFERENCE_RK4': yardstick");
    EXPECT_FALSE(fs::exists(marker)) << reference;
  }
}

// A real yardstick whose path needs quoting in a shell: it runs, gets its
// three arguments, and its figure is reported; failures are named.
TEST_F(Hardening, BenchRunsAYardstickFromAnArgumentVector) {
  const std::string script = Path("my yardstick's \"rk4\" $(x).sh");
  const std::string log = Path("calls.txt");
  std::ofstream(script) << "#!/bin/sh\necho \"$1 $2 $3\" >> '" << log << "'\necho \"$1 msteps_per_s=12.5 more\"\n";
  ASSERT_EQ(::chmod(script.c_str(), 0755), 0);
  const SeparateResult r =
      RunQcarArgv({"bench", "--json", "--repetitions", "1", "--members", "8", "--steps", "10", "--fit-points", "1000",
                   "--identify-samples", "1000", "--reference", script});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_EQ(out["reference_batched"], 12.5);
  EXPECT_EQ(out["reference_scalar"], 12.5);
  EXPECT_EQ(Slurp(log), "batched 8 10\nscalar 128 10\n");

  const std::string failing = Path("fails.sh");
  std::ofstream(failing) << "#!/bin/sh\necho broken >&2\nexit 4\n";
  ASSERT_EQ(::chmod(failing.c_str(), 0755), 0);
  ExpectRefused(RunQcarArgv({"bench", "--repetitions", "1", "--members", "8", "--steps", "10", "--reference", failing}),
                2, "exited with status 4: broken");
  const std::string silent = Path("silent.sh");
  std::ofstream(silent) << "#!/bin/sh\necho hello\n";
  ASSERT_EQ(::chmod(silent.c_str(), 0755), 0);
  ExpectRefused(RunQcarArgv({"bench", "--repetitions", "1", "--members", "8", "--steps", "10", "--reference", silent}),
                2, "printed no positive 'msteps_per_s=X'");
}

// A yardstick given as source is compiled at bench time (never through a
// shell: the path has spaces and quotes) and run; the issue-15 fields and
// their ratios are reported in the same run.
TEST_F(Hardening, BenchBuildsAYardstickFromSourceAndReportsTheIssueFields) {
  const std::string source = Path("my \"rk4\" $(x).cpp");
  std::ofstream(source) << "#include <cstdio>\nint main(int, char** argv) { std::printf(\"%s msteps_per_s=7.5\\n\", "
                           "argv[1]); }\n";
  const SeparateResult r = RunQcarArgv({"bench", "--json", "--repetitions", "1", "--members", "8", "--steps", "10",
                                        "--fit-points", "500", "--identify-samples", "2000", "--reference", source});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_EQ(out["reference_batched"], 7.5);
  EXPECT_EQ(out["reference"], source);
  for (const char* field : {"sweep_metrics_1thread", "batched_effects_1thread", "fit_1e6_all_degrees_s",
                            "fit_1e6_all_degrees_cpu_s", "identify_1e5_stateful_s", "identify_1e5_stateful_cpu_s",
                            "identify_1e5_memoryless_s", "identify_1e5_memoryless_cpu_s"}) {
    ASSERT_TRUE(out.contains(field)) << field;
    EXPECT_GT(out[field].get<double>(), 0.0) << field;
  }
  EXPECT_DOUBLE_EQ(out["ratios"]["batched_vs_reference"].get<double>(), out["batched_1thread"].get<double>() / 7.5);
  EXPECT_DOUBLE_EQ(out["ratios"]["identify_stateful_vs_target"].get<double>(),
                   out["identify_1e5_stateful_s"].get<double>() / 10.0);
  EXPECT_DOUBLE_EQ(out["ratios"]["batched_effects_vs_batched"].get<double>(),
                   out["batched_effects_1thread"].get<double>() / out["batched_1thread"].get<double>());

  const std::string broken = Path("broken.cpp");
  std::ofstream(broken) << "this is not C++\n";
  ExpectRefused(RunQcarArgv({"bench", "--repetitions", "1", "--members", "8", "--steps", "10", "--fit-points", "500",
                             "--reference", broken}),
                2, "building yardstick");
}

// Figure paths and titles with shell syntax, quotes or a leading '-' are
// just names: the figure appears under exactly that name, nothing runs.
TEST_F(Hardening, PlotPathsAreOnlyNames) {
  // Run in the scratch directory, where a shell would create the marker.
  const std::string marker = Path("marker");
  const std::string data = Write("-spring $(touch marker).csv", SpringCsv());  // also the plot's title
  const std::string strange = Path("fig 'q' \"d\" $(touch marker) `touch marker`.png");
  SeparateResult r = RunQcarArgv(With(Fit(data), {"--plot", strange, "--quiet"}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Slurp(strange).substr(0, 4), "\x89PNG");

  r = RunQcarArgv(With(Fit(data), {"--plot", "-dash.svg", "--quiet"}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Has(Slurp(Path("-dash.svg")), "<svg")) << "the extension chooses the format";

  // A title that starts with '-' (the vehicle's name) is not an option to the script.
  std::string vehicle = VehicleJson(SpringLaw());
  vehicle.replace(vehicle.find("test car"), 8, "-car $(touch marker)");
  r = RunQcarArgv(With(Sim(Write("car.json", vehicle)), {"--plot", Path("sim.pdf")}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Slurp(Path("sim.pdf")).substr(0, 5), "%PDF-");
  EXPECT_FALSE(fs::exists(marker));
}

TEST_F(Hardening, PlotErrorsSayWhatIsWrong) {
  const std::string data = Write("spring.csv", SpringCsv());
  SeparateResult r = RunQcarArgv(With(Fit(data), {"--plot", Path("missing/dir/fig.png")}));
  ExpectRefused(r, 2, "'--plot': cannot write here: directory '" + Path("missing/dir") + "': No such file or directory");
  EXPECT_FALSE(Has(r.err, "matplotlib")) << r.err;
  EXPECT_FALSE(Has(r.out, "chosen")) << "checked before the fit";

  r = RunQcarArgv(With(Fit(data), {"--plot", Path("fig.txt")}));
  ExpectRefused(r, 1, "cannot draw a '.txt' figure");

  r = RunQcarArgv(With(Fit(data), {"--plot", Path("fig.png")}), {"QCAR_PYTHON=/no/such/python3"});
  ExpectRefused(r, 2, "python3 is needed for figures");
}

// ------------------------------------------------- 2. strict JSON readers

TEST_F(Hardening, EveryJsonReaderRejectsDuplicatesOverflowAndDepth) {
  const std::string spring = SpringLaw();
  std::string vehicle = VehicleJson(spring);
  // Duplicate key in a vehicle file (json::parse kept the last one before).
  const std::string dup = Write("dup.json", vehicle.replace(vehicle.find("\"unsprung_mass\""), 0, "\"sprung_mass\": 1,\n"));
  SeparateResult r = RunQcarArgv(Sim(dup));
  ExpectRefused(r, 2, dup + ":2: 'sprung_mass': duplicate field");

  // Numbers beyond double: exit 3 ("internal error") before, for vehicles and specs.
  vehicle = VehicleJson(spring);
  const std::string big = Write("big.json", vehicle.replace(vehicle.find("300"), 3, "3e888"));
  ExpectRefused(RunQcarArgv(Sim(big)), 2, big + ":2: 'sprung_mass': number overflow");
  std::string spec = kSpec;
  const std::string big_spec = Write("big_spec.json", spec.replace(spec.find("250"), 3, "1e400"));
  ExpectRefused(RunQcarArgv({"sweep", big_spec, "--out", Path("out.csv")}), 2,
                big_spec + ":3: 'axes[0].values[0]': number overflow");

  // 10^5 levels: 4 min and 17.8 GB before; now stopped at level 65.
  const std::string deep = "{\"schema\": \"qcar.component_model\", \"version\": 1, \"x\": " + Repeat("[", 100000) +
                           Repeat("]", 100000) + "}";
  ExpectRefused(RunQcarArgv({"eval", Write("deep_model.json", deep), "1"}), 2, "nested deeper than 64 levels");
  ExpectRefused(RunQcarArgv(Sim(Write("deep_vehicle.json", deep))), 2, "nested deeper than 64 levels");
  ExpectRefused(RunQcarArgv({"sweep", Write("deep_spec.json", deep), "--out", Path("out.csv")}), 2,
                "nested deeper than 64 levels");
  EXPECT_FALSE(fs::exists(Path("out.csv")));
}

// ---------------------------------------------------- 3. exit codes

TEST_F(Hardening, LibraryExceptionsOnBadInputExitTwo) {
  // 2^40 Latin-hypercube samples ask for terabytes (std::bad_alloc: exit 3 before).
  const std::string lhs = Write("lhs.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 0.5, "sampling": {"method": "lhs", "samples": 1099511627776},
    "axes": [{"parameter": "sprung_mass", "range": [250, 300]}]})");
  ExpectRefused(RunQcarArgv({"sweep", lhs, "--out", Path("lhs.csv")}), 2, "qcar: error:");
  // A shard whose sidecar gives its run count as text (nlohmann's type_error):
  // the CSV is the sweep's own, so only the sidecar field is wrong.
  const std::string shard = Path("shard.csv");
  ASSERT_EQ(RunQcarArgv({"sweep", Write("spec.json", kSpec), "--out", shard}).exit_code, 0);
  nlohmann::json sidecar = nlohmann::json::parse(Slurp(shard + ".json"));
  ASSERT_TRUE(sidecar["runs"].is_number_integer()) << sidecar.dump();
  sidecar["runs"] = "many";
  Write("shard.csv.json", sidecar.dump());
  ExpectRefused(RunQcarArgv({"sweep", "merge", shard, "--out", Path("all.csv")}), 2,
                shard + ".json: 'runs': unexpected JSON content: type must be number, but is string");
  EXPECT_FALSE(fs::exists(Path("all.csv")));
}

// ---------------------------------------------------- 4. protected files

TEST_F(Hardening, AnOutputIsNeverAnInputByAnyName) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string before = Slurp(data);
  const std::string hard = Path("hard.csv");
  ASSERT_EQ(::link(data.c_str(), hard.c_str()), 0);
  const std::string soft = Path("soft.json");
  fs::create_symlink(data, soft);
  for (const std::string& out : {data, hard, soft}) {
    const SeparateResult r = RunQcarArgv(With(Fit(data), {"--json", out, "--force"}));
    ExpectRefused(r, 2, "'--json': is the same file as the input '" + data + "'");
    EXPECT_FALSE(Has(r.out, "chosen")) << "refused before the fit";
  }
  EXPECT_EQ(Slurp(data), before);
  EXPECT_TRUE(fs::is_symlink(soft));

  // sim: the vehicle file, a law given by option, a law named inside the vehicle file.
  const std::string law = SpringLaw();
  const std::string law_text = Slurp(law);
  const std::string vehicle = Write("car.json", VehicleJson(law));
  const std::string vehicle_text = Slurp(vehicle);
  ExpectRefused(RunQcarArgv(With(Sim(vehicle), {"--out", vehicle})), 2, "is the same file as the input");
  ExpectRefused(RunQcarArgv(With(Sim(vehicle), {"--json", law})), 2, "is the same file as the input '" + law + "'");
  const std::string other_law = Write("other_law.json", law_text);
  ExpectRefused(RunQcarArgv(With(Sim(vehicle), {"--spring", other_law, "--plot", Path("fig.png"), "--out", other_law})),
                2, "'--out': is the same file as the input '" + other_law + "'");
  EXPECT_EQ(Slurp(vehicle), vehicle_text);
  EXPECT_EQ(Slurp(law), law_text);
  EXPECT_EQ(Slurp(other_law), law_text);

  // identify: the record, and the --validate record (read before the work).
  const std::string record = Write("damper.csv", DamperCsv());
  const std::string other = Write("other.csv", DamperCsv());
  ExpectRefused(RunQcarArgv(With(Identify(record), {"--report", record})), 2, "'--report': is the same file");
  ExpectRefused(RunQcarArgv(With(Identify(record), {"--report", Path("r.json"), "--validate", other,
                                                    "--residual-out", other})),
                2, "'--residual-out': is the same file as the input '" + other + "'");
  EXPECT_FALSE(fs::exists(Path("r.json")));

  // sweep: the spec (refused before any run: no checkpoint appears); merge: a shard.
  const std::string spec = Write("spec.json", kSpec);
  ExpectRefused(RunQcarArgv({"sweep", spec, "--out", spec}), 2, "'--out': is the same file as the input");
  EXPECT_FALSE(fs::exists(spec + ".partial"));
  const std::string shard = Path("all.csv");
  ASSERT_EQ(RunQcarArgv({"sweep", spec, "--out", shard}).exit_code, 0);
  const std::string merged = Slurp(shard);
  ExpectRefused(RunQcarArgv({"sweep", "merge", shard, "--out", shard}), 2, "is the same file as the input");
  EXPECT_EQ(Slurp(shard), merged);
}

TEST_F(Hardening, NonRegularOutputsAreRefusedAndKept) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string fifo = Path("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  const std::string fifo_link = Path("pipe-link.json");
  fs::create_symlink(fifo, fifo_link);
  // The test's standard output is a file or a pipe; a link to /dev/stdout
  // must stay a link either way (the rename replaced /dev/stdout itself before).
  const std::string stdout_link = Path("stdout-link.json");
  fs::create_symlink("/dev/stdout", stdout_link);
  fs::create_directory(Path("folder"));
  for (const std::string& out : {fifo, fifo_link, Path("folder")}) {
    ExpectRefused(RunQcarArgv(With(Fit(data), {"--json", out, "--force"})), 2, "not a regular file");
  }
  const SeparateResult through_stdout = RunQcarArgv(With(Fit(data), {"--json", stdout_link, "--quiet"}));
  EXPECT_TRUE(fs::is_symlink(stdout_link));
  EXPECT_EQ(fs::read_symlink(stdout_link), "/dev/stdout");
  EXPECT_FALSE(Has(through_stdout.err, "internal error")) << through_stdout.err;
  struct stat status {};
  ASSERT_EQ(::lstat(fifo.c_str(), &status), 0);
  EXPECT_TRUE(S_ISFIFO(status.st_mode));
  EXPECT_TRUE(fs::is_directory(Path("folder")));

  if (::geteuid() == 0) {  // a device node of our own, not the machine's /dev/null
    const std::string device = Path("null");
    ASSERT_EQ(::mknod(device.c_str(), S_IFCHR | 0666, ::makedev(1, 3)), 0);
    ExpectRefused(RunQcarArgv(With(Sim("light"), {"--out", device})), 2, "is a character device");
    ASSERT_EQ(::lstat(device.c_str(), &status), 0);
    EXPECT_TRUE(S_ISCHR(status.st_mode));
  }
}

TEST_F(Hardening, SymlinkToARegularFileIsWrittenThrough) {
  const std::string data = Write("spring.csv", SpringCsv());
  fs::create_directory(Path("models"));
  const std::string target = Write("models/spring.json", "old");
  const std::string link = Path("latest.json");
  fs::create_symlink("models/spring.json", link);
  const SeparateResult r = RunQcarArgv(With(Fit(data), {"--json", link, "--quiet"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::read_symlink(link), "models/spring.json");
  EXPECT_TRUE(Has(Slurp(target), "qcar.component_model"));
}

TEST_F(Hardening, ReadOnlyOutputsNeedForce) {
  const std::string data = Write("spring.csv", SpringCsv());
  const std::string json = Write("model.json", "keep me");
  const std::string csv = Write("series.csv", "keep me");
  const std::string report = Write("report.json", "keep me");
  const std::string spec = Write("spec.json", kSpec);
  const std::string results = Write("results.csv", "keep me");
  const std::string merged = Write("merged.csv", "keep me");
  const std::string record = Write("damper.csv", DamperCsv());
  for (const std::string& f : {json, csv, report, results, merged}) ASSERT_EQ(::chmod(f.c_str(), 0444), 0);

  struct Case {
    std::vector<std::string> command;
    std::string file;
  };
  const std::vector<Case> cases = {
      {With(Fit(data), {"--json", json}), json},
      {With(Sim("light"), {"--out", csv}), csv},
      {With(Identify(record), {"--report", report}), report},
      {{"sweep", spec, "--out", results}, results},
  };
  for (const Case& c : cases) {
    ExpectRefused(RunQcarArgv(c.command), 2, "is read-only: refusing to replace it (--force replaces it)");
    EXPECT_EQ(Slurp(c.file), "keep me");
    EXPECT_FALSE(fs::exists(results + ".partial")) << "the sweep is refused before it runs";
    const SeparateResult forced = RunQcarArgv(With(c.command, {"--force"}));
    EXPECT_EQ(forced.exit_code, 0) << forced.err;
    EXPECT_NE(Slurp(c.file), "keep me");
    EXPECT_EQ(fs::status(c.file).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::group_read |
                                                                     fs::perms::others_read);
  }
  ExpectRefused(RunQcarArgv({"sweep", "merge", results, "--out", merged}), 2, "read-only");
  EXPECT_EQ(RunQcarArgv({"sweep", "merge", results, "--out", merged, "--force"}).exit_code, 0);
  EXPECT_EQ(Slurp(merged), Slurp(results));
}

TEST_F(Hardening, PaperChecksItsReportFirst) {
  fs::create_directory(Path("paper"));
  const std::string report = Write("paper/report.md", "keep me");
  ASSERT_EQ(::chmod(report.c_str(), 0444), 0);
  const SeparateResult r = RunQcarArgv({"paper", "--out", Path("paper"), "--no-figures"});
  ExpectRefused(r, 2, "'--out': is read-only");
  EXPECT_EQ(Slurp(report), "keep me");
  EXPECT_EQ(std::distance(fs::directory_iterator(Path("paper")), {}), 1) << "refused before any file is written";
  ExpectRefused(RunQcarArgv({"paper", "--out", "-"}, {}, dir_.string()), 1, "writes a directory");
  EXPECT_FALSE(fs::exists(Path("-")));
  ExpectRefused(RunQcarArgv({"paper", "--out", report}), 2, "exists and is not a directory");
}

// '-' is standard output, which then holds exactly that output; the
// command's summary moves to standard error. No file named '-' appears.
TEST_F(Hardening, DashIsStandardOutput) {
  const std::string data = Write("spring.csv", SpringCsv());
  SeparateResult r = RunQcarArgv(With(Fit(data), {"--json", "-"}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["schema"], "qcar.component_model");
  EXPECT_TRUE(Has(r.err, "chosen: degree 1")) << "the table goes to stderr";

  r = RunQcarArgv(With(Sim("light"), {"--out", "-"}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("t [s],road [m],x_s [m]", 0), 0u) << r.out.substr(0, 200);
  EXPECT_TRUE(Has(r.err, "RK4 steps"));

  r = RunQcarArgv(With(Sim("light"), {"--json", "-", "--out", Path("ts.csv")}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["schema"], "qcar.sim_metrics");
  EXPECT_TRUE(fs::exists(Path("ts.csv")));

  const std::string record = Write("damper.csv", DamperCsv());
  for (const std::string option : {"--report", "--model-out", "--residual-out"}) {
    std::vector<std::string> command = With(Identify(record), {option, "-"});
    if (std::string(option) != "--report") command = With(command, {"--report", Path("r.json")});
    r = RunQcarArgv(command, {}, dir_.string());
    ASSERT_EQ(r.exit_code, 0) << option << r.err;
    if (std::string(option) == "--residual-out") {
      EXPECT_EQ(r.out.rfind("t [s],x [m/s],y [N],baseline [N],final [N],residual_before [N],residual_after [N],"
                            "role [1]\n",
                            0),
                0u)
          << r.out.substr(0, 200);
    } else {
      EXPECT_NO_THROW(nlohmann::json::parse(r.out)) << option;
    }
  }

  const std::string spec = Write("spec.json", kSpec);
  ASSERT_EQ(RunQcarArgv({"sweep", spec, "--out", Path("results.csv")}).exit_code, 0);
  r = RunQcarArgv({"sweep", "merge", Path("results.csv"), "--out", "-"}, {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, Slurp(Path("results.csv")));

  r = RunQcarArgv(With(Fit(data), {"--plot", "-", "--quiet"}), {}, dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, 4), "\x89PNG");

  // Where '-' cannot be: a usage error before any work.
  ExpectRefused(RunQcarArgv({"sweep", spec, "--out", "-"}, {}, dir_.string()), 1, "checkpoint");
  ExpectRefused(RunQcarArgv({"compare", "--vehicle", "light", "--road", "step:height=0.02", "--t-end", "0.5", "--out",
                             "-"},
                            {}, dir_.string()),
                1, "one series per model");
  ExpectRefused(RunQcarArgv(With(Fit(data), {"--json", "-", "--plot", "-"}), {}, dir_.string()), 1,
                "only one output can go there");
  EXPECT_FALSE(fs::exists(Path("-")));
  EXPECT_FALSE(fs::exists(Path("-.partial")));
}

TEST_F(Hardening, TwoOutputsCannotShareAFile) {
  const std::string data = Write("spring.csv", SpringCsv());
  ExpectRefused(RunQcarArgv(With(Fit(data), {"--json", Path("a.png"), "--plot", Path("./a.png")})), 2,
                "'--plot': is also the file of --json");
}

}  // namespace
}  // namespace qcar
