// qcar bench: RK4 steps per second of the scalar path, the batched engine
// (1 thread and all threads), the batched sweep runner with metrics, members
// with stateful effects, and Boost.Odeint's runge_kutta4, on the workload of
// sim/batch_benchmark.h; the seconds of the all-degrees fit of 10^6
// points (fit/fit_benchmark.h); and the seconds of `identify` on a 10^5-sample
// damper record with stateful and with memoryless effects, on 1 thread
// (fit/identify_benchmark.h), measured once per run. With --reference PATH (or
// $QCAR_REFERENCE_RK4; never looked up by itself: it is not part of qcar) it
// also runs a yardstick that prints "MODE msteps_per_s=X ..." (a build of
// reference_rk4.cpp, not part of qcar: a source file is compiled at bench
// time into a temporary directory), interleaved with ours in the same run;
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

#include <sys/resource.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "fit/fit_benchmark.h"
#include "fit/identify.h"
#include "fit/identify_benchmark.h"
#include "fit/select.h"
#include "model/error.h"
#include "sim/batch.h"
#include "sim/batch_benchmark.h"
#include "tools/commands.h"
#include "tools/process.h"
#include "tools/yardstick.h"

namespace qcar::tools {
namespace {

struct BenchArguments {
  bool json = false;
  int repetitions = 3;
  int members = 1024;
  int scalar_members = 128;
  std::int64_t steps = 10000;
  int threads = 0;
  int fit_points = 1000000;
  int identify_samples = 100000;
  std::string reference;
};

// User plus system CPU seconds of this process (all threads).
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

template <class F>
double MeasureMsteps(F&& work, double member_steps) {
  const auto start = std::chrono::steady_clock::now();
  volatile double checksum = work();
  (void)checksum;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return member_steps / seconds / 1e6;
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
  std::string reference_source;
  if (!reference.empty() && IsSourceFile(reference)) {
    reference_source = reference;
    reference = BuildReference(reference_source, reference_origin);
  }
  const sim::bench::Workload batched = sim::bench::PaperWorkload(a.members, a.steps);
  const sim::bench::Workload scalar = sim::bench::PaperWorkload(a.scalar_members, a.steps);
  // The sweep runner: the same members through RunBatches, with every metric;
  // and members with a lag and a Dahl hysteresis (three effect states each),
  // through the same runner.
  const sim::bench::SweepWorkload sweep = sim::bench::SweepRuns(batched);
  const std::vector<sim::BatchRun>& runs = sweep.runs;
  std::vector<sim::BatchResult> results(runs.size());
  const sim::bench::EffectsWorkload effects = sim::bench::PaperWorkloadWithEffects(a.members, a.steps);
  const sim::bench::SweepWorkload effect_sweep = sim::bench::SweepRuns(effects);
  const std::vector<sim::BatchRun>& effect_runs = effect_sweep.runs;
  std::vector<sim::BatchResult> effect_results(effect_runs.size());
  // The fit: every degree 1..10 with 5-fold CV, as `qcar fit` selects.
  std::vector<double> fit_x, fit_y;
  fit::bench::SpringRecord(a.fit_points, &fit_x, &fit_y);
  fit::DegreeSelectionOptions fit_options;
  fit_options.fit.cv_folds = 5;

  const double batched_steps = static_cast<double>(a.members) * static_cast<double>(a.steps);
  const double scalar_steps = static_cast<double>(a.scalar_members) * static_cast<double>(a.steps);
  Series s_scalar, s_one, s_all, s_sweep, s_effects, s_odeint, s_ref_batched, s_ref_scalar, s_fit, s_fit_cpu;
  int fit_degree = 0;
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
    s_effects.values.push_back(MeasureMsteps(
        [&] {
          sim::RunBatches(effect_runs, effect_results, 1);
          return effect_results[0].metrics.sprung_acceleration_rms;
        },
        batched_steps));
    {
      const double cpu = ProcessCpuSeconds();
      const auto start = std::chrono::steady_clock::now();
      fit_degree = fit::SelectDegree(fit_x, fit_y, {}, fit_options).Chosen().degree;
      s_fit.values.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      s_fit_cpu.values.push_back(ProcessCpuSeconds() - cpu);
    }
    s_odeint.values.push_back(MeasureMsteps([&] { return sim::bench::RunOdeint(scalar); }, scalar_steps));
    if (!reference.empty()) {
      s_ref_batched.values.push_back(RunReference(reference, reference_origin, "batched", a.members, a.steps));
      s_ref_scalar.values.push_back(RunReference(reference, reference_origin, "scalar", a.scalar_members, a.steps));
    }
  }

  // Identification, once (tens of seconds): wall and CPU seconds on 1 thread,
  // the "1 core" targets (10 s stateful, 2 s memoryless).
  struct IdentifyTiming {
    double wall = 0, cpu = 0;
    int samples = 0;
    std::string effects;
  };
  const auto time_identify = [&](bool stateful) {
    const fit::Record record = fit::bench::DamperRecord(a.identify_samples, stateful);
    fit::IdentifyOptions options;
    options.threads = 1;
    IdentifyTiming timing;
    timing.samples = record.size();
    const double cpu = ProcessCpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    const fit::IdentifySummary summary = fit::Identify(record, options);
    timing.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    timing.cpu = ProcessCpuSeconds() - cpu;
    for (const auto& e : summary.effects_added) timing.effects += (timing.effects.empty() ? "" : "+") + e.type;
    return timing;
  };
  const IdentifyTiming id_stateful = time_identify(true), id_memoryless = time_identify(false);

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
      {"sweep_metrics_1thread", s_sweep.Median()},
      {"batched_effects_1thread", s_effects.Median()},
      {"odeint", s_odeint.Median()},
      {"fit_1e6_all_degrees_s", s_fit.Median()},
      {"fit_1e6_all_degrees_cpu_s", s_fit_cpu.Median()},
      {"fit_workload", "SelectDegree of " + std::to_string(a.fit_points) +
                           " points (spring record, fit/fit_benchmark.h), degrees 1-10, 5-fold CV, BIC; chosen " +
                           std::to_string(fit_degree) + "; seconds wall and CPU (all threads)"},
      {"identify_1e5_stateful_s", id_stateful.wall},
      {"identify_1e5_stateful_cpu_s", id_stateful.cpu},
      {"identify_1e5_memoryless_s", id_memoryless.wall},
      {"identify_1e5_memoryless_cpu_s", id_memoryless.cpu},
      {"identify_workload",
       "Identify on 1 thread, default options, damper record of fit/identify_benchmark.h: " +
           std::to_string(id_stateful.samples) + " samples with lag + Dahl hysteresis (found: " +
           id_stateful.effects + "), " + std::to_string(id_memoryless.samples) +
           " with Coulomb friction (found: " + id_memoryless.effects + "); seconds wall and CPU, measured once"},
      {"ratios",
       {{"identify_stateful_vs_target", id_stateful.wall / 10.0},
        {"identify_memoryless_vs_target", id_memoryless.wall / 2.0},
        {"sweep_metrics_vs_batched", s_sweep.Median() / s_one.Median()},
        {"batched_effects_vs_batched", s_effects.Median() / s_one.Median()}}},
      {"spread", {{"scalar", spread(s_scalar)}, {"batched_1thread", spread(s_one)}, {"batched_all", spread(s_all)},
                  {"sweep_1thread", spread(s_sweep)}, {"batched_effects_1thread", spread(s_effects)},
                  {"odeint", spread(s_odeint)}, {"fit_1e6_all_degrees_s", spread(s_fit)},
                  {"fit_1e6_all_degrees_cpu_s", spread(s_fit_cpu)}}},
  };
  if (!reference.empty()) {
    out["reference_batched"] = s_ref_batched.Median();
    out["reference_scalar"] = s_ref_scalar.Median();
    out["spread"]["reference_batched"] = spread(s_ref_batched);
    out["spread"]["reference_scalar"] = spread(s_ref_scalar);
    out["reference"] = reference_source.empty() ? reference : reference_source;
    out["ratios"]["batched_vs_reference"] = s_one.Median() / s_ref_batched.Median();
    out["ratios"]["scalar_vs_reference"] = s_scalar.Median() / s_ref_scalar.Median();
    out["ratios"]["sweep_metrics_vs_reference"] = s_sweep.Median() / s_ref_batched.Median();
    out["ratios"]["batched_effects_vs_reference"] = s_effects.Median() / s_ref_batched.Median();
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
  line("lag + hysteresis members, 1 thread", s_effects);
  line("Boost.Odeint runge_kutta4", s_odeint);
  if (!reference.empty()) {
    line("yardstick batched", s_ref_batched);
    line("yardstick scalar", s_ref_scalar);
  }
  std::printf("  batched all / 1 thread: %.2fx\n", s_all.Median() / s_one.Median());
  std::printf("  sweep with metrics / batched: %.2fx, effects / batched: %.2fx\n", s_sweep.Median() / s_one.Median(),
              s_effects.Median() / s_one.Median());
  std::printf("fit of %d points, degrees 1-10, 5-fold CV (chosen %d): %.4f s wall, %.4f s CPU (median)\n",
              a.fit_points, fit_degree, s_fit.Median(), s_fit_cpu.Median());
  std::printf("identify, 1 thread, %d samples, lag + hysteresis (found %s): %.2f s wall, %.2f s CPU (target 10 s)\n",
              id_stateful.samples, id_stateful.effects.c_str(), id_stateful.wall, id_stateful.cpu);
  std::printf("identify, 1 thread, %d samples, Coulomb friction (found %s): %.2f s wall, %.2f s CPU (target 2 s)\n",
              id_memoryless.samples, id_memoryless.effects.c_str(), id_memoryless.wall, id_memoryless.cpu);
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
  bench->add_option("--fit-points", arguments.fit_points, "points of the all-degrees fit (default 1000000)")
      ->check(CLI::Range(100, 100000000));
  bench->add_option("--identify-samples", arguments.identify_samples,
                    "samples of the identification records (default 100000)")
      ->check(CLI::Range(1000, 10000000));
  bench->add_option("--reference", arguments.reference,
                    "yardstick run as 'PATH batched|scalar MEMBERS STEPS'; a .cpp/.cc source is compiled first "
                    "(default $QCAR_REFERENCE_RK4; skipped without either)");
  bench->callback([&action] { action = [] { return RunBench(arguments); }; });
}

}  // namespace qcar::tools
