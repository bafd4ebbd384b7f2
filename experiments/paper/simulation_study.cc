#include "experiments/paper/simulation_study.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <utility>

#include "experiments/paper/format.h"
#include "model/output_file.h"
#include "model/vehicle.h"

namespace qcar::experiments {
namespace {

const sim::ModelKind kKinds[] = {sim::ModelKind::kNonlinear, sim::ModelKind::kLinearFit,
                                 sim::ModelKind::kTangentLinear};

struct MetricRow {
  const char* name;
  const char* unit;
  double (*get)(const sim::Metrics&);
  bool vibration;  // one of the paper's vibration measures
};

const MetricRow kRows[] = {
    {"sprung displacement, peak", "mm", [](const sim::Metrics& m) { return 1e3 * m.sprung_displacement_peak; }, true},
    {"sprung displacement, RMS", "mm", [](const sim::Metrics& m) { return 1e3 * m.sprung_displacement_rms; }, false},
    {"sprung acceleration, peak", "m/s²", [](const sim::Metrics& m) { return m.sprung_acceleration_peak; }, false},
    {"sprung acceleration, RMS", "m/s²", [](const sim::Metrics& m) { return m.sprung_acceleration_rms; }, true},
    {"sprung acceleration, Wk-weighted RMS", "m/s²", [](const sim::Metrics& m) { return m.sprung_acceleration_wk_rms; }, false},
    {"unsprung displacement, peak", "mm", [](const sim::Metrics& m) { return 1e3 * m.unsprung_displacement_peak; }, true},
    {"unsprung displacement, RMS", "mm", [](const sim::Metrics& m) { return 1e3 * m.unsprung_displacement_rms; }, false},
    {"suspension travel, peak to peak", "mm", [](const sim::Metrics& m) { return 1e3 * m.suspension_travel_peak_to_peak; }, false},
    {"dynamic tire load RMS / static", "–", [](const sim::Metrics& m) { return m.dynamic_tire_load_rms_ratio; }, false},
    {"lift-off time", "s", [](const sim::Metrics& m) { return m.lift_off_time; }, false},
};

std::string Percent(double a, double b) {
  if (!(std::fabs(b) > 0)) return "–";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%+.1f %%", 100 * (a - b) / std::fabs(b));
  return buffer;
}

// How many of the paper's vibration measures (peak sprung and unsprung
// displacement, RMS sprung acceleration) the nonlinear model shows less of
// than the reference, and how many there are.
std::pair<int, int> Lower(const sim::Metrics& nonlinear, const sim::Metrics& reference) {
  int lower = 0, total = 0;
  for (const auto& row : kRows) {
    if (!row.vibration) continue;
    ++total;
    lower += row.get(nonlinear) < row.get(reference);
  }
  return {lower, total};
}

// "holds" when the nonlinear model shows less of every vibration measure.
std::string Verdict(const sim::Metrics& nonlinear, const sim::Metrics& reference) {
  const auto [lower, total] = Lower(nonlinear, reference);
  if (lower == total) return "**holds** (all three vibration measures lower)";
  if (lower == 0) return "**does not hold** (all three vibration measures higher)";
  std::string higher;
  for (const auto& row : kRows) {
    if (row.vibration && !(row.get(nonlinear) < row.get(reference))) {
      higher += (higher.empty() ? "" : ", ") + std::string(row.name);
    }
  }
  return "**mixed** (higher: " + higher + ")";
}

// The small-signal rate of a component (N/m or N*s/m).
double RateOf(const sim::EffectiveParameters& e, Component c) {
  return c == Component::kSpring ? e.ks : c == Component::kDamper ? e.cs : e.kt;
}
const char* RateSymbol(Component c) { return c == Component::kSpring ? "ks" : c == Component::kDamper ? "cs" : "kt"; }

// The components by decreasing size of their law's effect (rate + shape).
std::array<Component, 3> LawsBySize(const MetricAttribution& a) {
  std::array<Component, 3> laws = {Component::kSpring, Component::kDamper, Component::kTire};
  std::stable_sort(laws.begin(), laws.end(), [&](Component x, Component y) {
    return std::fabs(a.LawEffect(x)) > std::fabs(a.LawEffect(y));
  });
  return laws;
}

// The case's attribution: a table of the six terms and, per measure, what the
// rates and the nonlinearities do together and what each law does.
void WriteAttribution(const CaseResult& r, std::ostream& md) {
  const std::vector<MetricAttribution> attribution = Attribute(r);
  md << "\n**What drives the difference from linear-fit.** Each law of the nonlinear model was replaced, "
        "one at a time, by its linear fit and by its tangent at static equilibrium, on the same road "
        "and dt. A law's *rate* term is the tangent-law run minus the linear-fit-law run (both laws "
        "linear: the rate difference alone); its *nonlinearity* term is the nonlinear run minus the "
        "tangent-law run (the law's curvature at its own rate); the two add up to what replacing that "
        "law does. In percentage points of the linear-fit value; *interaction* is what the "
        "one-at-a-time replacements leave unexplained. The linear fits' rates differ from the "
        "nonlinear laws' at equilibrium by";
  for (Component c : kComponents) {
    md << (c == Component::kSpring ? " " : c == Component::kTire ? " and " : ", ") << RateSymbol(c) << " "
       << Percent(RateOf(r.runs[1].effective, c), RateOf(r.runs[0].effective, c));
  }
  md << ".\n\n| measure | nonlinear vs linear-fit | spring rate | spring nonlinearity | damper rate | damper "
        "nonlinearity | tire rate | tire nonlinearity | interaction |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& a : attribution) {
    md << "| " << a.metric << " | " << Signed(a.total) << " %";
    for (Component c : kComponents) {
      md << " | " << Signed(a.rate[static_cast<int>(c)]) << " | " << Signed(a.shape[static_cast<int>(c)]);
    }
    md << " | " << Signed(a.interaction) << " |\n";
  }
  md << "\n";
  for (const auto& a : attribution) {
    const std::array<Component, 3> laws = LawsBySize(a);
    md << "- " << a.metric << " " << Signed(a.total) << " %: mostly the " << ToString(laws[0]) << "'s law, "
       << Signed(a.LawEffect(laws[0])) << " points (its rate difference " << Signed(a.rate[static_cast<int>(laws[0])])
       << ", its nonlinearity " << Signed(a.shape[static_cast<int>(laws[0])]) << "); then the " << ToString(laws[1]) << "'s " << Signed(a.LawEffect(laws[1])) << " and the "
       << ToString(laws[2]) << "'s " << Signed(a.LawEffect(laws[2])) << ". All rate differences together "
       << Signed(a.RateTotal()) << ", all nonlinearities " << Signed(a.ShapeTotal()) << ", interaction "
       << Signed(a.interaction) << ".\n";
  }
}

// The figures of a case: the whole run, or for a step two windows: the
// transient up to 1.5 times the slowest 2 % settling time of the three models
// (the whole run when one has not settled), and its first half second, where
// the wheel hops and the body reaches its first peak.
struct FigureWindow {
  std::string suffix, caption;
  double t_max = 0;  // s; 0: the whole run
};
constexpr double kStepStartWindow = 0.5;  // s

std::vector<FigureWindow> FigureWindows(const CaseResult& r) {
  if (!r.runs[0].metrics.is_step) return {{"", "", 0}};
  double slowest = 0;
  for (const auto& run : r.runs) {
    slowest = std::max(slowest, run.metrics.settling_time ? *run.metrics.settling_time : r.spec.t_end);
  }
  const double transient = std::ceil(15 * slowest) / 10;  // 1.5 x, rounded up to 0.1 s
  return {{"", "", transient < r.spec.t_end ? transient : 0},
          {"_start", ": the first " + General(kStepStartWindow) + " s", kStepStartWindow}};
}

}  // namespace

std::vector<SimulationCase> PaperSimulationCases() {
  std::vector<SimulationCase> cases;
  for (const char* vehicle : {"light", "heavy"}) {
    cases.push_back({vehicle, "sine:amplitude=0.02,frequency=1.5", "sine, 20 mm at 1.5 Hz", 8.0});
    cases.push_back({vehicle, "step:height=0.05,rise=0.02", "step, 50 mm (20 ms rise)", 5.0});
    cases.push_back({vehicle, "bump:height=0.08,length=2,shape=cosine,speed=10", "bump, 80 mm × 2 m at 10 m/s", 4.0});
  }
  return cases;
}

const char* ToString(Component component) {
  switch (component) {
    case Component::kSpring: return "spring";
    case Component::kDamper: return "damper";
    case Component::kTire: return "tire";
  }
  return "?";
}

sim::QuarterCarSetup WithLawOf(const sim::QuarterCarSetup& nonlinear, const sim::QuarterCarSetup& source,
                               Component component) {
  sim::QuarterCarSetup setup = nonlinear;
  model::ForceLaw sim::QuarterCarParameters::*law = component == Component::kSpring   ? &sim::QuarterCarParameters::spring
                                                    : component == Component::kDamper ? &sim::QuarterCarParameters::damper
                                                                                      : &sim::QuarterCarParameters::tire;
  setup.parameters.*law = source.parameters.*law;
  setup.equilibrium = sim::SolveStaticEquilibrium(setup.parameters);
  setup.parameters.spring_static_compression = setup.equilibrium.spring_compression;
  setup.parameters.tire_static_compression = setup.equilibrium.tire_compression;
  setup.effective = sim::Linearize(setup.parameters);
  return setup;
}

CaseResult RunCase(const SimulationCase& spec, int max_samples) {
  CaseResult result;
  result.spec = spec;
  const model::Vehicle vehicle = model::ResolveVehicle(model::LoadVehicleDefinition(spec.vehicle));
  const sim::Road road = sim::Road::Parse(spec.road, spec.t_end);
  std::vector<sim::QuarterCarSetup> setups;
  double dt = INFINITY;
  for (sim::ModelKind kind : kKinds) {
    setups.push_back(sim::BuildQuarterCar(vehicle, kind, model::Extrapolation::kLinear));
    dt = std::min(dt, sim::DefaultTimeStep(setups.back().effective, road));
  }
  sim::SimulationOptions options;
  options.t_end = spec.t_end;
  options.dt = dt;
  const std::size_t every = std::max(1, static_cast<int>(std::ceil(spec.t_end / dt / max_samples)));
  for (const auto& setup : setups) {
    sim::SimulationSummary run = sim::Simulate(setup, road, options);
    double peak = 0, sum_sq = 0;
    for (double a : run.series.a_u) {
      peak = std::max(peak, std::fabs(a));
      sum_sq += a * a;
    }
    result.unsprung_acceleration_peak.push_back(peak);
    result.unsprung_acceleration_rms.push_back(std::sqrt(sum_sq / static_cast<double>(std::max<std::size_t>(run.series.size(), 1))));
    sim::TimeSeries thinned;
    for (std::size_t i = 0; i < run.series.size(); i += every) {
      thinned.t.push_back(run.series.t[i]);
      thinned.road.push_back(run.series.road[i]);
      thinned.x_s.push_back(run.series.x_s[i]);
      thinned.v_s.push_back(run.series.v_s[i]);
      thinned.a_s.push_back(run.series.a_s[i]);
      thinned.x_u.push_back(run.series.x_u[i]);
      thinned.v_u.push_back(run.series.v_u[i]);
      thinned.a_u.push_back(run.series.a_u[i]);
      thinned.susp_travel.push_back(run.series.susp_travel[i]);
      thinned.tire_force.push_back(run.series.tire_force[i]);
    }
    run.series = std::move(thinned);
    result.runs.push_back(std::move(run));
  }
  // The attribution runs need only the metrics.
  options.keep_series = false;
  options.estimate_error = false;
  for (Component c : kComponents) {
    for (Replacement r : {Replacement::kLinearFit, Replacement::kTangent}) {
      const sim::QuarterCarSetup& source = setups[r == Replacement::kLinearFit ? 1 : 2];
      result.swapped[static_cast<int>(c)][static_cast<int>(r)] =
          sim::Simulate(WithLawOf(setups[0], source, c), road, options);
    }
  }
  return result;
}

std::vector<MetricAttribution> Attribute(const CaseResult& result) {
  std::vector<MetricAttribution> out;
  const sim::Metrics& nonlinear = result.runs[0].metrics;
  const sim::Metrics& linear_fit = result.runs[1].metrics;
  for (const auto& row : kRows) {
    if (!row.vibration) continue;
    MetricAttribution a;
    a.metric = row.name;
    a.unit = row.unit;
    a.nonlinear = row.get(nonlinear);
    a.linear_fit = row.get(linear_fit);
    const double scale = 100 / std::fabs(a.linear_fit);
    a.total = scale * (a.nonlinear - a.linear_fit);
    double explained = 0;
    for (Component c : kComponents) {
      const auto& swapped = result.swapped[static_cast<int>(c)];
      const double with_fit = row.get(swapped[static_cast<int>(Replacement::kLinearFit)].metrics);
      const double with_tangent = row.get(swapped[static_cast<int>(Replacement::kTangent)].metrics);
      a.rate[static_cast<int>(c)] = scale * (with_tangent - with_fit);
      a.shape[static_cast<int>(c)] = scale * (a.nonlinear - with_tangent);
      explained += a.rate[static_cast<int>(c)] + a.shape[static_cast<int>(c)];
    }
    a.interaction = a.total - explained;
    out.push_back(a);
  }
  return out;
}

std::vector<CaseResult> RunSimulationStudy() {
  std::vector<CaseResult> results;
  for (const auto& spec : PaperSimulationCases()) results.push_back(RunCase(spec));
  return results;
}

SimulationFindings SummarizeSimulationStudy(const std::vector<CaseResult>& results) {
  SimulationFindings f;
  for (const auto& r : results) {
    ++f.cases;
    const auto outcome = [&](const sim::Metrics& reference) { return Lower(r.runs[0].metrics, reference); };
    const auto [lower_lf, total_lf] = outcome(r.runs[1].metrics);
    const auto [lower_tl, total_tl] = outcome(r.runs[2].metrics);
    f.holds_vs_linear_fit += lower_lf == total_lf;
    f.fails_vs_linear_fit += lower_lf == 0;
    f.holds_vs_tangent += lower_tl == total_tl;
    f.fails_vs_tangent += lower_tl == 0;
    for (const MetricAttribution& a : Attribute(r)) {
      ++f.measures;
      ++f.driven_by_law[static_cast<int>(LawsBySize(a).front())];
      f.rate_outweighs_nonlinearity += std::fabs(a.RateTotal()) > std::fabs(a.ShapeTotal());
    }
    for (const auto& row : kRows) {
      if (!row.vibration) continue;
      const double change = 100 * (row.get(r.runs[0].metrics) - row.get(r.runs[2].metrics)) /
                            std::fabs(row.get(r.runs[2].metrics));
      if (std::fabs(change) > std::fabs(f.largest_change_vs_tangent)) {
        f.largest_change_vs_tangent = change;
        f.largest_change_vs_tangent_where = std::string(row.name) + "; " + r.spec.vehicle + " vehicle, " + r.spec.road_label;
      }
    }
  }
  return f;
}

void WriteSimulationStudy(const std::vector<CaseResult>& results, const PaperReportOptions& options,
                          PaperReportSummary* summary, std::ostream& md) {
  const std::string& out_dir = options.out_dir;
  md << "## Simulation study: light- and heavy-duty quarter cars\n\n"
        "The paper gives neither its vehicle parameters nor its results (errata 11). qcar uses its "
        "`light` and `heavy` presets (per-corner values from the literature, cited in "
        "`model/presets/*.json`), with the paper's fitted laws mapped onto each vehicle by "
        "similarity scaling so that each carries the static load at the vehicle's nominal rate. "
        "Every run starts from static equilibrium under gravity, integrates by classic RK4 at "
        "one common dt for all runs of a case, and evaluates the laws on the compressions with "
        "their declared sign conventions (errata 7–9). Outside a law's tested range the law is "
        "continued linearly (`--extrapolate linear`): a quartic or cubic beyond its data is not "
        "data, and with polynomial extrapolation the heavy vehicle's bump run diverges within "
        "0.3 s. The time spent outside each domain is reported per case. Three models are compared:\n\n"
        "- **nonlinear**: the paper's degree-4 spring, degree-3 damper and degree-2 tire;\n"
        "- **linear-fit**: the paper's linear fits (its own comparison), scaled the same way;\n"
        "- **tangent-linear**: the nonlinear laws linearised at static equilibrium: the same "
        "small-signal rates as the nonlinear model, so any difference from it is the "
        "nonlinearity itself.\n\n"
        "The paper concludes that the nonlinear components lower the sprung and unsprung "
        "vibration. Below, that conclusion **holds** for a case when the nonlinear model shows "
        "less of all three of the paper's measures (peak sprung displacement, RMS sprung "
        "acceleration, peak unsprung displacement) than the reference.\n\n";
  md << "| case | vs linear-fit | vs tangent-linear |\n|---|---|---|\n";
  for (const auto& r : results) {
    md << "| " << r.spec.vehicle << ", " << r.spec.road_label << " | " << Verdict(r.runs[0].metrics, r.runs[1].metrics)
       << " | " << Verdict(r.runs[0].metrics, r.runs[2].metrics) << " |\n";
  }
  const SimulationFindings f = SummarizeSimulationStudy(results);
  auto tally = [&](int holds, int fails) {
    return std::to_string(holds) + " holds, " + std::to_string(f.cases - holds - fails) + " mixed, " +
           std::to_string(fails) + " does not hold";
  };
  md << "\nOf " << f.cases << " cases: against linear-fit " << tally(f.holds_vs_linear_fit, f.fails_vs_linear_fit)
     << "; against tangent-linear " << tally(f.holds_vs_tangent, f.fails_vs_tangent)
     << ". The linear fits have other small-signal rates than the nonlinear laws at the operating "
        "point (tables below), so the paper's comparison mixes a change of rates with the nonlinearity; the "
        "tangent-linear column shows the nonlinearity alone. Each case below says which law's rate or "
        "nonlinearity drives each measure's change, from runs with one law replaced at a time.\n\n";
  std::string current_vehicle;
  for (const CaseResult& result : results) {
    const SimulationCase& spec = result.spec;
    const auto& nonlinear = result.runs[0];
    const auto& linear_fit = result.runs[1];
    const auto& tangent = result.runs[2];
    if (spec.vehicle != current_vehicle) {
      current_vehicle = spec.vehicle;
      md << "### Vehicle `" << spec.vehicle << "`\n\n"
            "Small-signal parameters at static equilibrium (SI):\n\n"
            "| model | ks (N/m) | cs (N·s/m) | kt (N/m) | f_body (Hz) | f_wheel (Hz) |\n|---|---:|---:|---:|---:|---:|\n";
      for (const auto& run : result.runs) {
        md << "| " << sim::ToString(run.kind) << " | " << General(run.effective.ks, 5) << " | "
           << General(run.effective.cs, 5) << " | " << General(run.effective.kt, 5) << " | "
           << Fixed(run.effective.natural_frequencies_hz[0], 3) << " | "
           << Fixed(run.effective.natural_frequencies_hz[1], 2) << " |\n";
      }
      md << "\nStatic spring deflection " << Fixed(1e3 * nonlinear.equilibrium.spring_compression, 1)
         << " mm, tire deflection " << Fixed(1e3 * nonlinear.equilibrium.tire_compression, 2)
         << " mm (nonlinear laws).\n\n";
    }
    md << "#### " << spec.vehicle << ", " << spec.road_label << " (`" << spec.road << "`, " << spec.t_end
       << " s, dt = " << General(nonlinear.dt) << " s)\n\n"
       << "| metric | nonlinear | linear-fit | tangent-linear | nonlinear vs linear-fit | nonlinear vs tangent-linear |\n"
          "|---|---:|---:|---:|---:|---:|\n";
    for (const auto& row : kRows) {
      const double a = row.get(nonlinear.metrics), b = row.get(linear_fit.metrics), c = row.get(tangent.metrics);
      md << "| " << row.name << " (" << row.unit << ") | " << General(a) << " | " << General(b) << " | "
         << General(c) << " | " << Percent(a, b) << " | " << Percent(a, c) << " |\n";
    }
    md << "| unsprung acceleration, peak (m/s²) | " << General(result.unsprung_acceleration_peak[0]) << " | "
       << General(result.unsprung_acceleration_peak[1]) << " | " << General(result.unsprung_acceleration_peak[2])
       << " | " << Percent(result.unsprung_acceleration_peak[0], result.unsprung_acceleration_peak[1]) << " | "
       << Percent(result.unsprung_acceleration_peak[0], result.unsprung_acceleration_peak[2]) << " |\n";
    md << "| unsprung acceleration, RMS (m/s²) | " << General(result.unsprung_acceleration_rms[0]) << " | "
       << General(result.unsprung_acceleration_rms[1]) << " | " << General(result.unsprung_acceleration_rms[2])
       << " | " << Percent(result.unsprung_acceleration_rms[0], result.unsprung_acceleration_rms[1]) << " | "
       << Percent(result.unsprung_acceleration_rms[0], result.unsprung_acceleration_rms[2]) << " |\n";
    if (nonlinear.metrics.is_step) {
      auto settle = [](const sim::SimulationSummary& s) {
        return s.metrics.settling_time ? General(*s.metrics.settling_time) : std::string("not settled");
      };
      md << "| overshoot (%) | " << General(nonlinear.metrics.overshoot_percent) << " | "
         << General(linear_fit.metrics.overshoot_percent) << " | " << General(tangent.metrics.overshoot_percent)
         << " | | |\n| 2 % settling time (s) | " << settle(nonlinear) << " | " << settle(linear_fit) << " | "
         << settle(tangent) << " | | |\n";
    }
    md << "\n- Paper's conclusion against linear-fit: " << Verdict(nonlinear.metrics, linear_fit.metrics) << ".\n";
    md << "- Against tangent-linear: " << Verdict(nonlinear.metrics, tangent.metrics) << ".\n";
    std::vector<std::string> domain_notes;
    for (const auto& d : nonlinear.domains) {
      if (d.time_outside > 0) {
        domain_notes.push_back(d.component + " outside its fitted domain for " + General(d.time_outside, 3) + " s");
      }
    }
    if (!domain_notes.empty()) {
      md << "- Domain: ";
      for (std::size_t i = 0; i < domain_notes.size(); ++i) md << (i ? "; " : "") << domain_notes[i];
      md << " (nonlinear model; continued linearly there).\n";
    }
    // The figures: the three models overlaid, each window drawn from the same data.
    const std::string stem = "sim_" + spec.vehicle + "_" + spec.road.substr(0, spec.road.find(':'));
    std::vector<std::string> runs;
    for (std::size_t i = 0; i < result.runs.size(); ++i) {
      const std::string csv = (std::filesystem::path(out_dir) / (stem + "_" + sim::ToString(result.runs[i].kind) + ".csv")).string();
      model::WriteOutputFile(csv, sim::TimeSeriesCsv(result.runs[i].series), {options.force, "--out"});
      summary->data_files.push_back(csv);
      runs.push_back(std::string(sim::ToString(result.runs[i].kind)) + "=" + csv);
    }
    md << "\n";
    for (const FigureWindow& window : FigureWindows(result)) {
      const std::string name = stem + window.suffix + ".png";
      const std::string png = (std::filesystem::path(out_dir) / name).string();
      std::vector<std::string> args = {"--title", spec.vehicle + ", " + spec.road_label + window.caption};
      if (window.t_max > 0) args.insert(args.end(), {"--t-max", General(window.t_max)});
      args.insert(args.end(), runs.begin(), runs.end());
      summary->figures.push_back({"plot_sim.py", png, args});
      md << "![" << stem << window.suffix << "](" << name << ")\n";
    }
    WriteAttribution(result, md);
    md << "\n";
  }
}

}  // namespace qcar::experiments
