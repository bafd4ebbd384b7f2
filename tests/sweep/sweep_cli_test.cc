// `qcar sweep` through the binary: spec validation (file and field named,
// exit 2), grid/LHS/random sampling, divergence recorded as a row, shards and
// merge, the tty-only progress bar, and resumption after a real SIGKILL.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "model/component_model.h"
#include "tests/sim/test_util.h"

namespace qcar::sim {
namespace {

using testing::ReadText;
using testing::RunQcar;
using testing::TempDir;
using testing::WriteText;

namespace fs = std::filesystem;

// Double-quoted for the shell (built with append: GCC 12 warns falsely on
// "x" + std::string + "x").
std::string Q(const fs::path& p) {
  std::string quoted(1, '"');
  quoted.append(p.string());
  quoted.push_back('"');
  return quoted;
}

// The lines of `text` after its first `skip` lines.
std::vector<std::string> LinesAfter(const std::string& text, int skip) {
  std::vector<std::string> rows;
  std::stringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    if (++n > skip) rows.push_back(line);
  }
  return rows;
}

// The rows of a results file, which starts with its column header (README
// "Output format"), so that numpy and pandas read it with no options.
std::vector<std::string> DataRows(const std::string& csv) {
  EXPECT_EQ(csv.rfind("run,", 0), 0u) << "the results start with their header: " << csv.substr(0, 200);
  return LinesAfter(csv, 1);
}

// The rows of a checkpoint `.partial`: identity line, units note, header.
std::vector<std::string> CheckpointRows(const std::string& partial) {
  EXPECT_EQ(partial.rfind("# qcar sweep: ", 0), 0u) << partial.substr(0, 200);
  return LinesAfter(partial, 3);
}

// The JSON sidecar that says what a results file's rows belong to.
nlohmann::json Sidecar(const fs::path& results) {
  const fs::path path = results.string() + ".json";
  EXPECT_TRUE(fs::exists(path)) << path;
  return nlohmann::json::parse(ReadText(path));
}

// SHA-256 of a file's bytes by coreutils' sha256sum, not by qcar's code.
std::string Sha256Sum(const fs::path& file) {
  const std::string command = "sha256sum \"" + file.string() + "\"";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return "";
  char digest[65] = {};
  const std::size_t n = std::fread(digest, 1, 64, pipe);
  pclose(pipe);
  return std::string(digest, n);
}

// A sidecar without its file's own name and hash: what two results files of
// the same sweep (and shard) have in common.
nlohmann::json Identity(nlohmann::json sidecar) {
  sidecar.erase("results");
  sidecar.erase("results_sha256");
  return sidecar;
}

std::vector<std::string> Cells(const std::string& row) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : row) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) cells.push_back(cell), cell.clear();
    else cell += c;
  }
  cells.push_back(cell);
  return cells;
}

const char* kSmallSpec = R"({
  "schema": "qcar.sweep", "version": 1, "vehicle": "light",
  "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, "dt": 0.001,
  "axes": [{"parameter": "damper.rate_scale", "range": [0.5, 2], "count": 3},
           {"parameter": "sprung_mass", "values": [250, 300]},
           {"parameter": "road.frequency", "values": [1, 3, 9]}],
  "metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio"]
})";

TEST(SweepSpec, ValidationErrorsNameFileAndFieldAndExitTwo) {
  const fs::path dir = TempDir("sweep-validate");
  struct Case {
    std::string axes, field, words;
  };
  const std::vector<Case> cases = {
      {R"([{"parameter": "spring.stiffness", "values": [1]}])", "axes[0].parameter", "unknown parameter path"},
      {R"([{"parameter": "sprung_mass", "values": []}])", "axes[0].values", "empty axis"},
      {R"([{"parameter": "sprung_mass", "range": [400, 200], "count": 3}])", "axes[0].range", "bad range"},
      {R"([{"parameter": "sprung_mass", "range": [200, 400]}])", "axes[0].count", "count"},
      {R"([{"parameter": "road.class", "values": ["A"]}])", "axes[0].parameter", "has no key 'class'"},
      {R"([])", "axes", "non-empty"},
  };
  for (const Case& c : cases) {
    const fs::path spec = dir / "bad.json";
    WriteText(spec, R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
      "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, "axes": )" + c.axes + "}");
    const auto r = RunQcar("sweep " + Q(spec) + " --out " + Q(dir / "out.csv"));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("bad.json"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("'" + c.field + "'"), std::string::npos) << c.field << ": " << r.output;
    EXPECT_NE(r.output.find(c.words), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "out.csv"));
  }
  // An unknown metric and an unknown top-level field.
  WriteText(dir / "bad.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5",
    "t_end": 1.0, "axes": [{"parameter": "sprung_mass", "values": [300]}], "metrics": ["comfort"]})");
  auto r = RunQcar("sweep " + Q(dir / "bad.json") + " --out " + Q(dir / "out.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("'metrics[0]'"), std::string::npos) << r.output;
  WriteText(dir / "bad.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5",
    "t_end": 1.0, "tend": 2, "axes": [{"parameter": "sprung_mass", "values": [300]}]})");
  r = RunQcar("sweep " + Q(dir / "bad.json") + " --out " + Q(dir / "out.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("'tend'"), std::string::npos) << r.output;
}

TEST(Sweep, GridRowsUnitsAndDeterminism) {
  const fs::path dir = TempDir("sweep-grid");
  WriteText(dir / "s.json", kSmallSpec);
  const auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "a.csv") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find('\r'), std::string::npos) << "no progress bar when stderr is not a tty";
  const std::string csv = ReadText(dir / "a.csv");
  EXPECT_EQ(csv.rfind("run,damper.rate_scale [1],sprung_mass [kg],road.frequency [Hz],sprung_acceleration_wk_rms "
                      "[m/s^2],dynamic_tire_load_rms_ratio [1],status,error\n",
                      0),
            0u)
      << csv;
  const auto rows = DataRows(csv);
  ASSERT_EQ(rows.size(), 18u);
  // What the rows belong to is in the sidecar: the spec by name and hash, the
  // run count, the shard, and the hash of the CSV's bytes.
  const nlohmann::json sidecar = Sidecar(dir / "a.csv");
  EXPECT_EQ(sidecar["schema"], "qcar.sweep_results");
  EXPECT_EQ(sidecar["version"], 1);
  EXPECT_EQ(sidecar["results"], "a.csv");
  EXPECT_EQ(sidecar["results_sha256"], Sha256Sum(dir / "a.csv"));
  EXPECT_EQ(sidecar["spec"], "s.json");
  EXPECT_EQ(sidecar["spec_sha256"], Sha256Sum(dir / "s.json"));
  EXPECT_EQ(sidecar["runs"], 18);
  EXPECT_EQ(sidecar["rows"], 18);
  EXPECT_EQ(sidecar["shard"], nlohmann::json({{"index", 0}, {"count", 1}}));
  ASSERT_EQ(sidecar["columns"].size(), 8u) << sidecar.dump();
  EXPECT_EQ(sidecar["columns"][2], nlohmann::json({{"name", "sprung_mass"}, {"unit", "kg"}}));
  EXPECT_EQ(sidecar["columns"][6], nlohmann::json({{"name", "status"}, {"unit", nullptr}}));
  // First axis slowest, last fastest.
  EXPECT_EQ(Cells(rows[0])[1], "0.5");
  EXPECT_EQ(Cells(rows[5])[1], "0.5");
  EXPECT_EQ(Cells(rows[6])[1], "1.25");
  EXPECT_EQ(Cells(rows[1])[3], "3");
  EXPECT_EQ(Cells(rows[3])[2], "300");
  std::set<std::string> comfort;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto cells = Cells(rows[i]);
    EXPECT_EQ(cells[0], std::to_string(i));
    EXPECT_EQ(cells[6], "ok");
    comfort.insert(cells[4]);
  }
  EXPECT_EQ(comfort.size(), rows.size()) << "every run differs";
  // More damping, less body acceleration at the 9 Hz input... and the same bytes on 1 thread.
  const auto again = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "b.csv") + " --threads 1");
  ASSERT_EQ(again.exit_code, 0);
  EXPECT_EQ(ReadText(dir / "b.csv"), csv);
  EXPECT_EQ(Identity(Sidecar(dir / "b.csv")), Identity(sidecar));
}

TEST(Sweep, LatinHypercubeStratifiesAndRandomIsSeeded) {
  const fs::path dir = TempDir("sweep-lhs");
  auto spec = [](const std::string& method, int seed) {
    return R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5",
      "t_end": 0.2, "dt": 0.001, "sampling": {"method": ")" + method + R"(", "samples": 10, "seed": )" +
           std::to_string(seed) + R"(},
      "axes": [{"parameter": "sprung_mass", "range": [200, 400]}, {"parameter": "road.speed_unused_check", "range": [0, 1]}]})";
  };
  // (An unknown road key is rejected even under lhs.)
  WriteText(dir / "s.json", spec("lhs", 1));
  EXPECT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "x.csv")).exit_code, 2);

  auto good = [](const std::string& method, int seed) {
    return R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5",
      "t_end": 0.2, "dt": 0.001, "sampling": {"method": ")" + method + R"(", "samples": 10, "seed": )" +
           std::to_string(seed) + R"(},
      "axes": [{"parameter": "sprung_mass", "range": [200, 400]}, {"parameter": "damper.force_scale", "range": [0.5, 2], "spacing": "log"}]})";
  };
  WriteText(dir / "s.json", good("lhs", 7));
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "l.csv")).exit_code, 0);
  std::set<int> mass_strata, damper_strata;
  for (const std::string& row : DataRows(ReadText(dir / "l.csv"))) {
    const auto cells = Cells(row);
    const double m = std::stod(cells[1]), d = std::stod(cells[2]);
    mass_strata.insert(static_cast<int>((m - 200) / 20));
    damper_strata.insert(static_cast<int>(10 * std::log(d / 0.5) / std::log(4.0)));
  }
  EXPECT_EQ(mass_strata.size(), 10u) << "one sample in each tenth of the range";
  EXPECT_EQ(damper_strata.size(), 10u) << "one sample in each tenth of the log range";

  WriteText(dir / "s.json", good("random", 3));
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "r1.csv")).exit_code, 0);
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "r2.csv")).exit_code, 0);
  EXPECT_EQ(ReadText(dir / "r1.csv"), ReadText(dir / "r2.csv"));
  WriteText(dir / "s.json", good("random", 4));
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "r3.csv")).exit_code, 0);
  EXPECT_NE(DataRows(ReadText(dir / "r1.csv")), DataRows(ReadText(dir / "r3.csv")));
}

TEST(Sweep, DivergingRunIsRecordedAndTheSweepGoesOn) {
  const fs::path dir = TempDir("sweep-diverge");
  WriteText(dir / "s.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.01,frequency=1", "t_end": 3,
    "axes": [{"parameter": "dt", "values": [0.001, 0.1, 0.002]}]})");
  const auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "d.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = DataRows(ReadText(dir / "d.csv"));
  ASSERT_EQ(rows.size(), 3u);
  const auto bad = Cells(rows[1]);
  EXPECT_EQ(bad[bad.size() - 2], "diverged");
  EXPECT_NE(bad.back().find("the simulation diverged at t ="), std::string::npos) << rows[1];
  EXPECT_EQ(bad[2], "") << "no metrics for a diverged run";
  EXPECT_EQ(Cells(rows[0])[Cells(rows[0]).size() - 2], "ok");
  EXPECT_EQ(Cells(rows[2])[Cells(rows[2]).size() - 2], "ok");
}

TEST(Sweep, ShardsMergeToTheFullRunAndMergeChecks) {
  const fs::path dir = TempDir("sweep-shards");
  WriteText(dir / "s.json", kSmallSpec);
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "all.csv")).exit_code, 0);
  std::set<std::string> seen;
  std::size_t total = 0;
  for (int i = 0; i < 4; ++i) {
    std::string name = "s";  // appended: GCC 12 warns falsely on "s" + std::string (-Wrestrict)
    name.append(std::to_string(i)).append(".csv");
    const fs::path out = dir / name;
    const auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --shard " + std::to_string(i) + "/4");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json sidecar = Sidecar(out);
    EXPECT_EQ(sidecar["shard"], nlohmann::json({{"index", i}, {"count", 4}}));
    EXPECT_EQ(sidecar["runs"], 18) << "the whole sweep's run count";
    EXPECT_EQ(sidecar["rows"], DataRows(ReadText(out)).size());
    EXPECT_EQ(sidecar["spec_sha256"], Sidecar(dir / "all.csv")["spec_sha256"]);
    for (const std::string& row : DataRows(ReadText(out))) {
      EXPECT_EQ(std::stoi(Cells(row)[0]) % 4, i) << "round-robin shards";
      seen.insert(row);
      ++total;
    }
  }
  EXPECT_EQ(total, 18u);
  EXPECT_EQ(seen.size(), 18u);
  const auto m = RunQcar("sweep merge " + Q(dir / "s2.csv") + " " + Q(dir / "s0.csv") + " " + Q(dir / "s3.csv") + " " +
                         Q(dir / "s1.csv") + " --out " + Q(dir / "merged.csv"));
  ASSERT_EQ(m.exit_code, 0) << m.output;
  EXPECT_EQ(ReadText(dir / "merged.csv"), ReadText(dir / "all.csv"));
  // The merged file's sidecar is the unsharded sweep's.
  EXPECT_EQ(Identity(Sidecar(dir / "merged.csv")), Identity(Sidecar(dir / "all.csv")));
  EXPECT_EQ(Sidecar(dir / "merged.csv")["results_sha256"], Sha256Sum(dir / "merged.csv"));

  // A missing shard.
  auto r = RunQcar("sweep merge " + Q(dir / "s0.csv") + " " + Q(dir / "s1.csv") + " " + Q(dir / "s3.csv") + " --out " +
                   Q(dir / "bad.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("incomplete: 4 of 18 runs missing"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("shards not given: 2/4"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad.csv"));
  // A duplicated row inside a shard file. Without a sidecar it is not merged;
  // with shard 1's sidecar the hash no longer matches the rows; with the hash
  // of the changed file the duplicate itself is found.
  std::string dup = ReadText(dir / "s1.csv");
  dup += DataRows(dup)[0] + "\n";
  WriteText(dir / "s1dup.csv", dup);
  const std::string with_dup = "sweep merge " + Q(dir / "s0.csv") + " " + Q(dir / "s1dup.csv") + " " +
                               Q(dir / "s2.csv") + " " + Q(dir / "s3.csv") + " --out " + Q(dir / "bad.csv");
  r = RunQcar(with_dup);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("s1dup.csv.json: missing: the sidecar"), std::string::npos) << r.output;
  nlohmann::json dup_sidecar = Sidecar(dir / "s1.csv");
  WriteText(dir / "s1dup.csv.json", dup_sidecar.dump());
  r = RunQcar(with_dup);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("s1dup.csv.json: 'results_sha256': does not match"), std::string::npos) << r.output;
  dup_sidecar["results_sha256"] = Sha256Sum(dir / "s1dup.csv");
  WriteText(dir / "s1dup.csv.json", dup_sidecar.dump());
  r = RunQcar(with_dup);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("duplicate: run 1"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad.csv"));
  // A shard of another spec (its sidecar's spec hash differs).
  nlohmann::json other_sidecar = Sidecar(dir / "s1.csv");
  other_sidecar["spec_sha256"] = Sha256Sum(dir / "all.csv");
  fs::copy_file(dir / "s1.csv", dir / "s1other.csv");
  WriteText(dir / "s1other.csv.json", other_sidecar.dump());
  r = RunQcar("sweep merge " + Q(dir / "s0.csv") + " " + Q(dir / "s1other.csv") + " --out " + Q(dir / "bad.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("s1other.csv.json: 'spec_sha256': differs from"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not shards of the same sweep"), std::string::npos) << r.output;
  // The same shard twice.
  r = RunQcar("sweep merge " + Q(dir / "s0.csv") + " " + Q(dir / "s0.csv") + " --out " + Q(dir / "bad.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("given twice"), std::string::npos) << r.output;
}

// Starts qcar with `args`, stdout/stderr to /dev/null; returns the pid.
pid_t Spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string binary = QCAR_BINARY;
    argv.push_back(binary.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    execv(QCAR_BINARY, argv.data());
    _exit(127);
  }
  return pid;
}

TEST(Sweep, ResumeAfterSigkillEqualsAnUninterruptedRun) {
  const fs::path dir = TempDir("sweep-kill");
  // 192 runs of 20 s at 0.25 ms: 0.28 s on one thread with metrics (Zen 5).
  WriteText(dir / "s.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 20, "dt": 0.00025,
    "axes": [{"parameter": "damper.rate_scale", "range": [0.5, 2], "count": 12},
             {"parameter": "road.frequency", "range": [0.5, 12], "count": 16}],
    "metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio", "suspension_travel_peak_to_peak"]})");
  const auto full = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "full.csv") + " --threads 1");
  ASSERT_EQ(full.exit_code, 0) << full.output;
  const std::string expected = ReadText(dir / "full.csv");
  ASSERT_EQ(DataRows(expected).size(), 192u);

  const fs::path out = dir / "killed.csv";
  const fs::path partial = dir / "killed.csv.partial";
  // Every batch is made durable at once, so rows show up long before the end
  // on any machine (with the default 0.25 s a fast machine ran all 192 runs
  // before the first fsync).
  const pid_t pid = Spawn({"sweep", (dir / "s.json").string(), "--out", out.string(), "--threads", "1",
                           "--checkpoint-every", "0"});
  ASSERT_GT(pid, 0);
  // Wait for a checkpoint with some rows, then kill -9 mid-sweep.
  std::size_t rows_at_kill = 0;
  for (int i = 0; i < 10000; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (fs::exists(partial)) {
      rows_at_kill = LinesAfter(ReadText(partial), 3).size();
      if (rows_at_kill >= 16) break;
    }
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the sweep finished before it could be killed";
  ASSERT_TRUE(fs::exists(partial));
  ASSERT_FALSE(fs::exists(out)) << "no final file from a killed sweep";
  const std::string checkpoint = ReadText(partial);
  const std::size_t checkpointed = CheckpointRows(checkpoint).size();
  // The checkpoint's identity line names what the finished file's sidecar does.
  const nlohmann::json full_sidecar = Sidecar(dir / "full.csv");
  EXPECT_EQ(checkpoint.substr(0, checkpoint.find('\n')),
            "# qcar sweep: spec=s.json sha256=" + full_sidecar["spec_sha256"].get<std::string>() + " runs=192 shard=0/1");
  EXPECT_GE(checkpointed, 16u);
  EXPECT_LT(checkpointed, 192u) << "killed midway";
  // A torn last row, as a kill during a write would leave.
  {
    std::ofstream torn(partial, std::ios::app);
    torn << "191,2,12,0.12";
  }
  // Without --resume the checkpoint is protected.
  const auto refused = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out));
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.output.find("--resume"), std::string::npos) << refused.output;

  const auto resumed = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --resume --threads 2");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find(std::to_string(checkpointed) + " of 192 runs already done"), std::string::npos)
      << resumed.output;
  EXPECT_EQ(ReadText(out), expected) << "no loss, no duplicates, same bytes";
  EXPECT_EQ(Identity(Sidecar(out)), Identity(full_sidecar));
  EXPECT_FALSE(fs::exists(partial));

  // A checkpoint from another spec is not resumed.
  WriteText(partial, "# qcar sweep: spec=s.json sha256=00 runs=1 shard=0/1\n");
  const auto other = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --resume");
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_NE(other.output.find("another spec"), std::string::npos) << other.output;
}

// Laws with effects (version-2 component models: a lagged spring, a Dahl
// hysteresis damper) run through the batched engine, and every row equals
// `qcar sim` for the same member.
TEST(Sweep, LawsWithEffectsRunAndEqualQcarSim) {
  const fs::path dir = TempDir("sweep-effects");
  const fs::path presets = fs::path(QCAR_SOURCE_DIR) / "model/presets";
  model::ComponentModel spring = model::ReadComponentModel((presets / "paper_spring_nonlinear.json").string());
  model::EffectTerm lag;
  lag.type = "lag";
  lag.parameter_names = {"time_constant"};
  lag.parameters = {0.01};
  lag.parameter_units = {"s"};
  spring.effects = {lag};
  model::WriteComponentModel((dir / "spring_fx.json").string(), spring);
  model::ComponentModel damper = model::ReadComponentModel((presets / "paper_damper_nonlinear.json").string());
  model::EffectTerm dahl;
  dahl.type = "hysteresis";
  dahl.parameter_names = {"force", "rho"};
  dahl.parameters = {150.0, 400.0};
  dahl.parameter_units = {"N", "1/m"};
  damper.effects = {dahl};
  model::WriteComponentModel((dir / "damper_fx.json").string(), damper);
  ASSERT_NE(ReadText(dir / "damper_fx.json").find("\"version\": 2"), std::string::npos);

  nlohmann::json vehicle = nlohmann::json::parse(ReadText(presets / "light.json"));
  for (const char* c : {"spring", "damper", "tire"}) {
    vehicle[c]["law"] = (presets / vehicle[c]["law"].get<std::string>()).string();
    vehicle[c]["linear_fit"] = (presets / vehicle[c]["linear_fit"].get<std::string>()).string();
  }
  vehicle["spring"]["law"] = (dir / "spring_fx.json").string();
  vehicle["damper"]["law"] = (dir / "damper_fx.json").string();
  WriteText(dir / "car.json", vehicle.dump(2));
  WriteText(dir / "s.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "car.json",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, "dt": 0.001,
    "axes": [{"parameter": "road.frequency", "values": [1.5, 4, 9]}],
    "metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio", "suspension_travel_peak_to_peak"]})");
  const auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "fx.csv") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = DataRows(ReadText(dir / "fx.csv"));
  ASSERT_EQ(rows.size(), 3u);
  const char* keys[] = {"sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio", "suspension_travel_peak_to_peak"};
  std::set<std::string> distinct;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto cells = Cells(rows[i]);
    ASSERT_EQ(cells[5], "ok") << rows[i];
    distinct.insert(cells[2]);
    const fs::path json = dir / ("m" + std::to_string(i) + ".json");
    const auto sim = RunQcar("sim --vehicle " + Q(dir / "car.json") + " --road sine:amplitude=0.02,frequency=" +
                             cells[1] + " --t-end 1 --dt 0.001 --json " + Q(json));
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
    const nlohmann::json m = nlohmann::json::parse(ReadText(json))["metrics"];
    for (std::size_t k = 0; k < 3; ++k) {
      const double swept = std::stod(cells[2 + k]), simulated = m[keys[k]].get<double>();
      EXPECT_NEAR(swept, simulated, 1e-12 * std::abs(simulated)) << "row " << i << " " << keys[k];
    }
  }
  EXPECT_EQ(distinct.size(), 3u);
  // The effects are really run: the plain light vehicle gives other numbers.
  const auto plain = RunQcar("sim --vehicle light --road sine:amplitude=0.02,frequency=9 --t-end 1 --dt 0.001 --json " +
                             Q(dir / "plain.json"));
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  const double wk = nlohmann::json::parse(ReadText(dir / "plain.json"))["metrics"]["sprung_acceleration_wk_rms"];
  EXPECT_NE(std::stod(Cells(rows[2])[2]), wk);

  // A broken effect in the model file: exit 2, naming the file and the field.
  nlohmann::json broken = nlohmann::json::parse(ReadText(dir / "damper_fx.json"));
  broken["effects"][0]["type"] = "no_such_effect";
  WriteText(dir / "damper_fx.json", broken.dump(2));
  const auto bad = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "bad.csv"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("damper_fx.json"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("effects[0].type"), std::string::npos) << bad.output;
}

// ---------------------------------------------------------------- issue 9

// A checkpoint as an interrupted (or doubly written) sweep leaves it: the
// preamble (README: identity line, units note, header), with the identity
// taken from the finished results file's sidecar, then the first `keep` data
// rows of that file, then `extra` lines.
std::string Checkpoint(const fs::path& results, std::size_t keep, const std::vector<std::string>& extra) {
  const nlohmann::json id = Sidecar(results);
  std::string out = "# qcar sweep: spec=" + id["spec"].get<std::string>() +
                    " sha256=" + id["spec_sha256"].get<std::string>() + " runs=" + std::to_string(id["runs"].get<int>()) +
                    " shard=" + std::to_string(id["shard"]["index"].get<int>()) + "/" +
                    std::to_string(id["shard"]["count"].get<int>()) + "\n" +
                    "# one row per run; SI units in brackets ([1]: dimensionless, [-]: text); status ok|diverged|failed\n";
  std::stringstream in(ReadText(results));
  std::string line;
  for (std::size_t n = 0; n < 1 + keep && std::getline(in, line); ++n) out += line + "\n";
  for (const std::string& e : extra) out += e + "\n";
  return out;
}

TEST(SweepCounts, HugeSweepsAreRefusedBeforeAnythingIsAllocated) {
  const fs::path dir = TempDir("sweep-counts");
  const std::string head = R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, "dt": 0.001, )";
  // A grid count of 10^10: the axis is never materialized, the run count is
  // above the per-process limit.
  WriteText(dir / "grid.json", head + R"("axes": [{"parameter": "sprung_mass", "range": [200, 400], "count": 10000000000}]})");
  auto r = RunQcar("sweep " + Q(dir / "grid.json") + " --out " + Q(dir / "o.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("grid.json: 'axes': 10000000000 runs, more than the limit of 1000000"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("--max-runs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;
  // LHS with 2^40 samples.
  WriteText(dir / "lhs.json", head + R"("sampling": {"method": "lhs", "samples": 1099511627776, "seed": 1},
    "axes": [{"parameter": "sprung_mass", "range": [200, 400]}]})");
  r = RunQcar("sweep " + Q(dir / "lhs.json") + " --out " + Q(dir / "o.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("lhs.json: 'sampling.samples': 1099511627776 runs"), std::string::npos) << r.output;
  // 4 axes x 65536 = 2^64 runs: an error, not an empty result.
  std::string axes;
  for (const char* p : {"sprung_mass", "unsprung_mass", "spring.force_scale", "damper.force_scale"}) {
    axes += std::string(axes.empty() ? "" : ",") + R"({"parameter": ")" + p + R"(", "range": [1, 2], "count": 65536})";
  }
  WriteText(dir / "wrap.json", head + R"("axes": [)" + axes + "]}");
  r = RunQcar("sweep " + Q(dir / "wrap.json") + " --out " + Q(dir / "o.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("wrap.json: 'axes': the grid has more runs than a 64-bit count holds"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.csv"));
  // The limit can be raised (and lowered).
  WriteText(dir / "s.json", kSmallSpec);
  r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "o.csv") + " --max-runs 17");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "o.csv") + " --max-runs 18").exit_code, 0);
  // A per-run step limit: a t_end beyond it is refused at parse time.
  WriteText(dir / "long.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1e9, "dt": 0.001,
    "axes": [{"parameter": "sprung_mass", "values": [300]}]})");
  r = RunQcar("sweep " + Q(dir / "long.json") + " --out " + Q(dir / "l.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("long.json: 't_end'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--max-steps"), std::string::npos) << r.output;
  // The checkpoint interval is a duration: negative, NaN and absurd values are usage errors.
  for (const char* every : {"-1", "nan", "1e9"}) {
    r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "e.csv") + " --checkpoint-every " + every);
    EXPECT_EQ(r.exit_code, 1) << every << ": " << r.output;
    EXPECT_NE(r.output.find("--checkpoint-every: must be between 0 and 86400 seconds"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "e.csv.partial"));
  }
}

TEST(SweepCheckpoint, ASecondWriterFailsAtOnceNamingTheFirstsPid) {
  const fs::path dir = TempDir("sweep-lock");
  // 96 runs of 100 s at 0.25 ms on one thread: 0.7 s on Zen 5, several times
  // what the two refused sweeps below take to start and fail.
  WriteText(dir / "s.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 100, "dt": 0.00025,
    "axes": [{"parameter": "damper.rate_scale", "range": [0.5, 2], "count": 8},
             {"parameter": "road.frequency", "range": [0.5, 12], "count": 12}],
    "metrics": ["sprung_acceleration_wk_rms"]})");
  const fs::path out = dir / "r.csv";
  const fs::path partial = dir / "r.csv.partial";
  const pid_t first = Spawn({"sweep", (dir / "s.json").string(), "--out", out.string(), "--threads", "1"});
  ASSERT_GT(first, 0);
  for (int i = 0; i < 2000 && !fs::exists(dir / "r.csv.partial.owner"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(fs::exists(partial));
  const std::string pid = "pid " + std::to_string(first) + " on ";
  for (const char* flag : {"", " --resume"}) {
    const auto second = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --threads 1" + flag);
    int status = 0;
    ASSERT_EQ(waitpid(first, &status, WNOHANG), 0) << "the first sweep ended before the second was tried";
    EXPECT_EQ(second.exit_code, 2) << second.output;
    EXPECT_NE(second.output.find("another sweep (" + pid), std::string::npos) << second.output;
    EXPECT_NE(second.output.find("is writing this checkpoint"), std::string::npos) << second.output;
  }
  int status = 0;
  waitpid(first, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the first sweep was not disturbed";
  EXPECT_EQ(DataRows(ReadText(out)).size(), 96u);
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_FALSE(fs::exists(dir / "r.csv.partial.owner"));
}

TEST(SweepCheckpoint, ResumeRepairsIdenticalDuplicatesAndRefusesDifferingOnes) {
  const fs::path dir = TempDir("sweep-dup");
  WriteText(dir / "s.json", kSmallSpec);
  ASSERT_EQ(RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "full.csv")).exit_code, 0);
  const std::string full = ReadText(dir / "full.csv");
  const auto rows = DataRows(full);
  ASSERT_EQ(rows.size(), 18u);

  // Two sweeps resumed the same checkpoint before locking existed: runs 3 and
  // 5 twice, the same bytes each time (and a torn last row).
  const fs::path out = dir / "r.csv";
  WriteText(dir / "r.csv.partial", Checkpoint(dir / "full.csv", 10, {rows[3], rows[5], rows[10]}) + "11,1.25,30");
  auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("dropped 2 duplicate row(s) of identical content (run 3, 5)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("11 of 18 runs already done"), std::string::npos) << r.output;
  EXPECT_EQ(ReadText(out), full) << "repaired, completed, the same bytes as one uninterrupted sweep";
  EXPECT_EQ(Identity(Sidecar(out)), Identity(Sidecar(dir / "full.csv")));

  // Run 4 twice with different results: refused, naming both lines, and the
  // checkpoint is left as it was.
  std::string changed = rows[4];
  changed.replace(changed.find(",ok,"), 4, ",failed,");
  const std::string bad = Checkpoint(dir / "full.csv", 10, {changed});
  WriteText(dir / "r.csv.partial", bad);
  fs::remove(out);
  r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(out) + " --resume");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("r.csv.partial:14: 'run': run 4 appears twice with different results (lines 8 and 14)"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(ReadText(dir / "r.csv.partial"), bad);
  EXPECT_FALSE(fs::exists(out));
}

TEST(SweepCheckpoint, TheSummaryCountsTheFilesFailuresAfterAResume) {
  const fs::path dir = TempDir("sweep-count");
  // Runs: frequency -1 cannot be set up (failed), dt 0.1 diverges.
  WriteText(dir / "s.json", R"({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
    "road": "sine:amplitude=0.01,frequency=1", "t_end": 3,
    "axes": [{"parameter": "road.frequency", "values": [1, -1, 3]}, {"parameter": "dt", "values": [0.001, 0.1]}]})");
  auto r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "full.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("6 runs (2 ok, 2 failed, 2 diverged)"), std::string::npos) << r.output;
  // Interrupted after runs 0-3 (one diverged, two failed): the resumed sweep
  // runs only 4 and 5, and still counts all six.
  WriteText(dir / "r.csv.partial", Checkpoint(dir / "full.csv", 4, {}));
  r = RunQcar("sweep " + Q(dir / "s.json") + " --out " + Q(dir / "r.csv") + " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("4 of 6 runs already done"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("6 runs (2 ok, 2 failed, 2 diverged)"), std::string::npos) << r.output;
  EXPECT_EQ(ReadText(dir / "r.csv"), ReadText(dir / "full.csv"));
}

}  // namespace
}  // namespace qcar::sim
