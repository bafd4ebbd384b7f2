#pragma once
// The paper's simulation study, redone: light- and heavy-duty quarter cars
// (qcar's `light` and `heavy` presets, the paper's laws scaled onto them),
// sine, step and bump roads, and the nonlinear model against both linear
// references. The paper compares against the linear fits only; the
// tangent-linear reference has the nonlinear model's own small-signal rates,
// so it isolates what the nonlinearity itself does.
//
// Why the nonlinear model differs from the linear fits is found by
// intervention, not by reading the rates: each component's law in the
// nonlinear model is replaced, one at a time, by its linear fit and by its
// tangent at static equilibrium, and the runs are compared (Attribute).

#include <array>
#include <ostream>
#include <string>
#include <vector>

#include "experiments/paper/paper.h"
#include "sim/simulator.h"

namespace qcar::experiments {

struct SimulationCase {
  std::string vehicle;  // preset name
  std::string road;     // road spec (sim/road.h)
  std::string road_label;
  double t_end = 0;     // s
};

// The cases the report runs.
std::vector<SimulationCase> PaperSimulationCases();

// The quarter car's three laws, in the order of kComponents.
enum class Component { kSpring = 0, kDamper = 1, kTire = 2 };
inline constexpr Component kComponents[] = {Component::kSpring, Component::kDamper, Component::kTire};
const char* ToString(Component component);

// What replaces a law in an attribution run.
enum class Replacement { kLinearFit = 0, kTangent = 1 };

struct CaseResult {
  SimulationCase spec;
  std::vector<sim::SimulationSummary> runs;  // nonlinear, linear-fit, tangent-linear
  // The simulator's metrics have no unsprung acceleration; the study takes
  // its peak and RMS from every step of the time series.
  std::vector<double> unsprung_acceleration_peak, unsprung_acceleration_rms;  // m/s^2
  // The attribution runs (metrics only): the nonlinear model with the law of
  // component c replaced, swapped[c][Replacement], on the same road and dt.
  std::array<std::array<sim::SimulationSummary, 2>, 3> swapped;
};

// Runs one case with a common dt for all runs; the kept time series of the
// three models are then thinned to at most `max_samples` points (figures).
CaseResult RunCase(const SimulationCase& spec, int max_samples = 2000);

// The nonlinear setup with one law replaced by the one `source` runs, static
// equilibrium solved again (the spring and tire each carry the same load
// with their new law) and the small-signal rates recomputed.
sim::QuarterCarSetup WithLawOf(const sim::QuarterCarSetup& nonlinear, const sim::QuarterCarSetup& source,
                               Component component);

// One of the paper's vibration measures (peak sprung displacement, RMS
// sprung acceleration, peak unsprung displacement) and how its change from
// the linear-fit model to the nonlinear one splits by component:
//   total    = 100 (m_N - m_L) / |m_L|
//   rate[c]  = 100 (m_N,c<-T - m_N,c<-L) / |m_L|  c's rate difference (both linear laws)
//   shape[c] = 100 (m_N - m_N,c<-T) / |m_L|        c's nonlinearity at its own rate
// where m_N,c<-X is the nonlinear model with c's law replaced by X (L: linear
// fit, T: tangent at equilibrium). rate + shape is the change from replacing
// c's law alone; `interaction` = total - the sum of all six is what the
// one-at-a-time replacements do not explain.
struct MetricAttribution {
  std::string metric;  // e.g. "sprung displacement, peak"
  std::string unit;
  double nonlinear = 0, linear_fit = 0;  // the metric, in `unit`
  double total = 0;                      // %
  std::array<double, 3> rate{}, shape{};  // percentage points of the linear-fit value
  double interaction = 0;

  double LawEffect(Component c) const { return rate[static_cast<int>(c)] + shape[static_cast<int>(c)]; }
  double RateTotal() const { return rate[0] + rate[1] + rate[2]; }
  double ShapeTotal() const { return shape[0] + shape[1] + shape[2]; }
};
std::vector<MetricAttribution> Attribute(const CaseResult& result);

// The study: every case of PaperSimulationCases, run.
std::vector<CaseResult> RunSimulationStudy();

// What the report's summary says of the study, computed from it.
struct SimulationFindings {
  int cases = 0;
  int holds_vs_linear_fit = 0, holds_vs_tangent = 0;  // all three measures lower
  int fails_vs_linear_fit = 0, fails_vs_tangent = 0;  // all three higher
  int measures = 0;  // cases x vibration measures
  // How many measures' changes vs linear-fit have as their largest single-law
  // effect that component's law (by component), and in how many the rate
  // differences together outweigh the nonlinearities together.
  std::array<int, 3> driven_by_law{};
  int rate_outweighs_nonlinearity = 0;
  double largest_change_vs_tangent = 0;  // %, the largest |change| of a measure vs tangent-linear
  std::string largest_change_vs_tangent_where;
};
SimulationFindings SummarizeSimulationStudy(const std::vector<CaseResult>& results);

// The section "Simulation study" of the report: tables, conclusions, the
// attribution of each case, and the figures' data (written to
// options.out_dir; figure jobs added to summary).
void WriteSimulationStudy(const std::vector<CaseResult>& results, const PaperReportOptions& options,
                          PaperReportSummary* summary, std::ostream& md);

}  // namespace qcar::experiments
