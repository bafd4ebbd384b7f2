// qcar bench: RK4 steps per second of the scalar path, the batched engine
// (1 thread and all threads), the batched sweep runner with metrics, and
// Boost.Odeint's runge_kutta4, on the workload of sim/batch_benchmark.h.
// With --reference PATH (or $QCAR_REFERENCE_RK4) it also runs a yardstick
// binary that prints "MODE msteps_per_s=X ..." (e.g. a build of
// reference_rk4.cpp, not part of qcar), interleaved with ours in the same run;
// without one that part is skipped.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/error.h"
#include "sim/batch.h"
#include "sim/batch_benchmark.h"
#include "tools/commands.h"
#include "tools/process.h"

namespace qcar::tools {
namespace {

struct BenchArguments {
  bool json = false;
  int repetitions = 3;
  int members = 1024;
  int scalar_members = 128;
  std::int64_t steps = 10000;
  int threads = 0;
  std::string reference;
};

template <class F>
double MeasureMsteps(F&& work, double member_steps) {
  const auto start = std::chrono::steady_clock::now();
  volatile double checksum = work();
  (void)checksum;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return member_steps / seconds / 1e6;
}

// Runs the yardstick as the argument vector PATH MODE MEMBERS STEPS (never
// through a shell: PATH may hold any characters) and reads its
// "msteps_per_s=X". A yardstick that cannot be run or prints no figure is
// bad input (exit 2), named by the option or variable it came from.
double RunReference(const std::string& path, const std::string& origin, const std::string& mode, int members,
                    std::int64_t steps) {
  const ProcessResult run = RunProcess({path, mode, std::to_string(members), std::to_string(steps)});
  if (!run.Succeeded()) {
    throw model::InputError("", 0, origin,
                            "yardstick '" + path + "' " + run.Describe() + (run.err.empty() ? "" : ": " + run.err));
  }
  const std::size_t at = run.out.find("msteps_per_s=");
  char* end = nullptr;
  const double value = at == std::string::npos ? 0.0 : std::strtod(run.out.c_str() + at + 13, &end);
  if (at == std::string::npos || end == run.out.c_str() + at + 13 || !(value > 0)) {
    throw model::InputError("", 0, origin,
                            "yardstick '" + path + "' printed no positive 'msteps_per_s=X' for '" + mode + "'");
  }
  return value;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

struct Series {
  std::vector<double> values;
  double Median() const {
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
  }
  double Min() const { return values.empty() ? 0 : *std::min_element(values.begin(), values.end()); }
  double Max() const { return values.empty() ? 0 : *std::max_element(values.begin(), values.end()); }
};

int RunBench(const BenchArguments& a) {
  const int threads = sim::ResolveThreads(a.threads);
  std::string reference = a.reference;
  std::string reference_origin = "--reference";
  if (reference.empty()) {
    if (const char* env = std::getenv("QCAR_REFERENCE_RK4")) reference = env;
    reference_origin = "$QCAR_REFERENCE_RK4";
  }
  const sim::bench::Workload batched = sim::bench::PaperWorkload(a.members, a.steps);
  const sim::bench::Workload scalar = sim::bench::PaperWorkload(a.scalar_members, a.steps);
  // The sweep runner: the same members through RunBatches, with every metric.
  const sim::Road road = sim::Road::Parse("sine:amplitude=0.05,frequency=0.954929658551372", 10.0);
  std::vector<sim::BatchRun> runs(batched.members.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].parameters = &batched.members[i];
    runs[i].road = &road;
    runs[i].h = batched.h;
    runs[i].steps = batched.steps;
    runs[i].t_end = batched.h * static_cast<double>(batched.steps);
  }
  std::vector<sim::BatchResult> results(runs.size());

  const double batched_steps = static_cast<double>(a.members) * static_cast<double>(a.steps);
  const double scalar_steps = static_cast<double>(a.scalar_members) * static_cast<double>(a.steps);
  Series s_scalar, s_one, s_all, s_sweep, s_odeint, s_ref_batched, s_ref_scalar;
  for (int r = 0; r < a.repetitions; ++r) {
    s_scalar.values.push_back(MeasureMsteps([&] { return sim::bench::RunScalar(scalar); }, scalar_steps));
    s_one.values.push_back(MeasureMsteps([&] { return sim::bench::RunBatched(batched, 1); }, batched_steps));
    s_all.values.push_back(MeasureMsteps([&] { return sim::bench::RunBatched(batched, threads); }, batched_steps));
    s_sweep.values.push_back(MeasureMsteps(
        [&] {
          sim::RunBatches(runs, results, 1);
          return results[0].metrics.sprung_acceleration_rms;
        },
        batched_steps));
    s_odeint.values.push_back(MeasureMsteps([&] { return sim::bench::RunOdeint(scalar); }, scalar_steps));
    if (!reference.empty()) {
      s_ref_batched.values.push_back(RunReference(reference, reference_origin, "batched", a.members, a.steps));
      s_ref_scalar.values.push_back(RunReference(reference, reference_origin, "scalar", a.scalar_members, a.steps));
    }
  }

  auto spread = [](const Series& s) { return nlohmann::json{{"min", s.Min()}, {"max", s.Max()}}; };
  nlohmann::json out = {
      {"unit", "million RK4 steps per second (member-steps), median of the repetitions"},
      {"workload", "paper's nonlinear quarter car (light preset: spring degree 4, damper 3, tire 2), "
                   "sine road 0.05 sin(6 t) m, h = 1 ms"},
      {"machine", CpuModel() + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads"},
      {"threads", threads},
      {"lanes", sim::kBatchLanes},
      {"repetitions", a.repetitions},
      {"scalar", s_scalar.Median()},
      {"batched_1thread", s_one.Median()},
      {"batched_all", s_all.Median()},
      {"sweep_1thread", s_sweep.Median()},
      {"odeint", s_odeint.Median()},
      {"spread", {{"scalar", spread(s_scalar)}, {"batched_1thread", spread(s_one)}, {"batched_all", spread(s_all)},
                  {"sweep_1thread", spread(s_sweep)}, {"odeint", spread(s_odeint)}}},
  };
  if (!reference.empty()) {
    out["reference_batched"] = s_ref_batched.Median();
    out["reference_scalar"] = s_ref_scalar.Median();
    out["spread"]["reference_batched"] = spread(s_ref_batched);
    out["spread"]["reference_scalar"] = spread(s_ref_scalar);
    out["reference"] = reference;
  }
  if (a.json) {
    std::cout << out.dump() << "\n";
    return kExitOk;
  }
  std::printf("machine: %s\n", out["machine"].get<std::string>().c_str());
  std::printf("workload: %s\n", out["workload"].get<std::string>().c_str());
  std::printf("million RK4 steps/s, median (min-max) of %d repetitions:\n", a.repetitions);
  auto line = [](const char* name, const Series& s) {
    std::printf("  %-34s %8.1f  (%.1f-%.1f)\n", name, s.Median(), s.Min(), s.Max());
  };
  line("scalar (IntegrateFixedStep)", s_scalar);
  line("batched, 1 thread", s_one);
  line(("batched, " + std::to_string(threads) + " threads").c_str(), s_all);
  line("sweep runner with metrics, 1 thread", s_sweep);
  line("Boost.Odeint runge_kutta4", s_odeint);
  if (!reference.empty()) {
    line("yardstick batched", s_ref_batched);
    line("yardstick scalar", s_ref_scalar);
  }
  std::printf("  batched all / 1 thread: %.2fx\n", s_all.Median() / s_one.Median());
  return kExitOk;
}

}  // namespace

void AddBenchCommand(CLI::App& app, CommandAction& action) {
  static BenchArguments arguments;
  CLI::App* bench = app.add_subcommand("bench", "Measure RK4 steps per second (scalar, batched, Boost.Odeint)");
  bench->add_flag("--json", arguments.json, "print one JSON object");
  bench->add_option("--repetitions", arguments.repetitions, "measurements per path (default 3)")
      ->check(CLI::PositiveNumber);
  bench->add_option("--members", arguments.members, "members for the batched paths (default 1024)")
      ->check(CLI::PositiveNumber);
  bench->add_option("--steps", arguments.steps, "RK4 steps per member (default 10000)")->check(CLI::PositiveNumber);
  bench->add_option("--threads", arguments.threads, "threads for batched_all (default: all)")
      ->check(CLI::NonNegativeNumber);
  bench->add_option("--reference", arguments.reference,
                    "yardstick binary run as 'PATH batched|scalar MEMBERS STEPS' (default $QCAR_REFERENCE_RK4; "
                    "skipped when unset)");
  bench->callback([&action] { action = [] { return RunBench(arguments); }; });
}

}  // namespace qcar::tools
