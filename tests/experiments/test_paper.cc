// `qcar paper`: the transcribed tables are reproduced to the printed
// precision, the Table 4 typo is flagged, the reconstructions are
// deterministic, and the report contains every table.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "experiments/paper/paper.h"
#include "experiments/paper/reconstruction.h"
#include "experiments/paper/simulation_study.h"
#include "model/vehicle.h"
#include "sim/road.h"
#include "sim/simulator.h"

namespace qcar::experiments {
namespace {

TEST(PaperTables, EveryPrintedForceIsReproducedExceptTheTable4Typo) {
  const Published published = LoadPublished();
  const auto tables = RegenerateTables(published);
  ASSERT_EQ(tables.size(), 6u);
  int checked = 0;
  for (const auto& t : tables) {
    for (const auto& row : t.rows) {
      if (!row.printed) continue;
      const double resolution = 0.5 * std::pow(10.0, -row.decimals);
      if (t.number == 4 && row.x == 200) {
        // The paper prints 19.65 N; its equation gives 195.6 N.
        EXPECT_FALSE(row.equation_matches_print);
        EXPECT_NEAR(row.from_equation, 195.6, 1e-9);
        continue;
      }
      if (std::isfinite(row.from_equation)) {
        EXPECT_TRUE(row.equation_matches_print) << "Table " << t.number << " x = " << row.x;
        EXPECT_LE(std::fabs(row.from_equation - *row.printed), resolution + 1e-9)
            << "Table " << t.number << " x = " << row.x;
      }
      // Where the printed points determine the law, the refit reproduces
      // them to the print resolution as well (Table 3 has no equation).
      if (row.refit) {
        EXPECT_LE(std::fabs(*row.refit - *row.printed), resolution + 1e-9) << "Table " << t.number;
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 7 + 7 + 3 + 2 + 6 + 6);
}

TEST(PaperTables, Table3ImpliesTheLinearDamperLaw) {
  const auto tables = RegenerateTables(LoadPublished());
  const auto& t3 = tables[2];
  ASSERT_EQ(t3.number, 3);
  ASSERT_EQ(t3.refit_coefficients.size(), 2u);
  EXPECT_NEAR(t3.refit_coefficients[0], 170.0, 1e-9);
  EXPECT_NEAR(t3.refit_coefficients[1], 2.1, 1e-12);
}

// The R^2 asserted here is the calibration target the loop width was
// bisected to hit: a REGRESSION check of the construction, not evidence that
// the fitter computes R^2 right. ReconstructionR2MatchesAnIndependentFit
// below is that evidence.
TEST(PaperReconstruction, RegressionIsDeterministicForItsSeedAndHitsItsCalibrationR2) {
  const Published published = LoadPublished();
  const auto first = StudyDegrees(published);
  const auto second = StudyDegrees(published);
  ASSERT_EQ(first.size(), 3u);
  for (std::size_t c = 0; c < first.size(); ++c) {
    ASSERT_EQ(first[c].record.y.size(), second[c].record.y.size());
    for (std::size_t i = 0; i < first[c].record.y.size(); ++i) {
      ASSERT_EQ(first[c].record.y[i], second[c].record.y[i]);
    }
    for (std::size_t d = 0; d < first[c].fits.size(); ++d) {
      EXPECT_EQ(first[c].fits[d].stats.r2, second[c].fits[d].stats.r2);
    }
    // The one free number (the loop width) is set by the published R^2.
    const auto& chosen = first[c].fits[first[c].paper_degree - 1];
    EXPECT_NEAR(chosen.stats.r2, first[c].paper_nonlinear_r2, 1e-9) << first[c].component;
    // Beyond the published degree (the construction's polynomial), more
    // degrees explain nothing more than the noise.
    EXPECT_LT(first[c].fits.back().stats.error_pct, chosen.stats.error_pct);
    EXPECT_GT(first[c].fits.back().stats.error_pct, chosen.stats.error_pct - 0.5);
    EXPECT_EQ(first[c].bic_degree, first[c].paper_degree) << first[c].component;
  }
  // Another seed gives another record.
  ReconstructionSpec spec = first[0].spec;
  spec.seed += 1;
  const Reconstruction other = Reconstruct(spec);
  EXPECT_NE(other.y[0], first[0].record.y[0]);
}

// The published degree's fit on each reconstruction against a least-squares
// fit written here (Eigen's Householder QR on a Vandermonde matrix in a
// centred, unit-half-range input: no code shared with fit/polyfit), and its
// SSE against what the construction implies: y - f = +-h(x) + e with the
// loop's sign opposite on the two branches at the same x, so a polynomial in
// x absorbs none of h, and SSE ~ sum h^2 + (n - p) sigma^2 (p coefficients),
// within 4 standard deviations: the noise's share has sd sqrt(2 (n - p))
// sigma^2, the cross term 2 sum h e has sd 2 sigma sqrt(sum h^2).
TEST(PaperReconstruction, ReconstructionR2MatchesAnIndependentFit) {
  const auto studies = StudyDegrees(LoadPublished());
  ASSERT_EQ(studies.size(), 3u);
  for (const DegreeStudy& study : studies) {
    const std::vector<double>& x = study.record.x;
    const std::vector<double>& y = study.record.y;
    const int n = static_cast<int>(x.size()), p = study.paper_degree + 1;
    const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
    const double centre = 0.5 * (*lo + *hi), half = 0.5 * (*hi - *lo);
    Eigen::MatrixXd v(n, p);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) {
      const double u = (x[static_cast<std::size_t>(i)] - centre) / half;
      double power = 1;
      for (int k = 0; k < p; ++k, power *= u) v(i, k) = power;
      b(i) = y[static_cast<std::size_t>(i)];
    }
    const Eigen::VectorXd coefficients = v.householderQr().solve(b);
    const double sse = (b - v * coefficients).squaredNorm();
    const double mean = b.mean();
    const double sst = (b.array() - mean).square().sum();
    const double r2 = 1 - sse / sst;
    const fit::PolynomialFit& chosen = study.fits[static_cast<std::size_t>(study.paper_degree - 1)];
    EXPECT_NEAR(chosen.stats.r2, r2, 1e-10 * (1 - r2)) << study.component;

    double sum_h2 = 0;
    const ReconstructionSpec& spec = study.spec;
    for (double xi : x) {
      double h = study.record.half_width;
      if (spec.elliptical_loop) {
        const double half_range = (spec.x_max - spec.x_min) / 2;
        const double u = (xi - (spec.x_min + half_range)) / half_range;
        h *= std::sqrt(std::max(0.0, 1 - u * u));
      }
      sum_h2 += h * h;
    }
    const double s2 = study.record.noise_sd * study.record.noise_sd;
    const double expected = sum_h2 + (n - p) * s2;
    const double sd = std::sqrt(2.0 * (n - p) * s2 * s2 + 4 * s2 * sum_h2);
    std::printf("  %s: R^2 %.8f (independent %.8f), SSE %.6g, construction %.6g +- %.3g\n", study.component.c_str(),
                chosen.stats.r2, r2, sse, expected, sd);
    EXPECT_NEAR(sse, expected, 4 * sd) << study.component;
  }
}

TEST(PaperReport, IsWrittenWithEveryTableAndSection) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("qcar-paper-" + std::to_string(::getpid()));
  const PaperReportSummary summary = WritePaperReport({dir.string()});
  std::ifstream in(summary.report);
  std::stringstream text;
  text << in.rdbuf();
  const std::string md = text.str();
  for (int t = 1; t <= 6; ++t) {
    EXPECT_NE(md.find("### Table " + std::to_string(t) + ":"), std::string::npos) << "Table " << t;
  }
  for (const char* section : {"## Table 7", "### spring", "### damper", "### tire", "## Simulation study",
                              "### Vehicle `light`", "### Vehicle `heavy`", "## Errata", "**Flag:**"}) {
    EXPECT_NE(md.find(section), std::string::npos) << section;
  }
  // Every figure the report links has its data written and a drawing job:
  // the 3 reconstructions, one per simulated case and a second (its start)
  // per step case.
  std::size_t steps = 0;
  const auto cases = PaperSimulationCases();
  for (const auto& c : cases) steps += c.road.rfind("step:", 0) == 0;
  EXPECT_EQ(summary.figures.size(), 3u + cases.size() + steps);
  for (const auto& file : summary.data_files) EXPECT_TRUE(std::filesystem::exists(file)) << file;
  for (const auto& figure : summary.figures) {
    EXPECT_NE(md.find(std::filesystem::path(figure.png).filename().string()), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

// The report's text, written to a temporary directory that is then removed.
std::string ReadReport(const std::string& tag) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("qcar-paper-" + tag + "-" + std::to_string(::getpid()));
  const PaperReportSummary summary = WritePaperReport({dir.string()});
  std::ifstream in(summary.report);
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove_all(dir);
  return text.str();
}

// The paper's three vibration measures, named here rather than taken from
// the study's own table of rows.
int LowerMeasures(const sim::Metrics& nonlinear, const sim::Metrics& reference) {
  return (nonlinear.sprung_displacement_peak < reference.sprung_displacement_peak) +
         (nonlinear.sprung_acceleration_rms < reference.sprung_acceleration_rms) +
         (nonlinear.unsprung_displacement_peak < reference.unsprung_displacement_peak);
}

TEST(PaperReport, OpensWithASummaryOfNumbersComputedFromTheSections) {
  const std::string md = ReadReport("summary");
  const std::size_t summary = md.find("## Summary\n\n");
  ASSERT_NE(summary, std::string::npos);
  EXPECT_EQ(md.find("\n## "), summary - 1) << "the summary is the first section";
  const std::string paragraph = md.substr(summary, md.find("\n## ", summary + 1) - summary);
  EXPECT_EQ(std::count(paragraph.begin(), paragraph.end(), '\n'), 3) << "one paragraph: " << paragraph;

  // The printed forces that have an equation, and how many it reproduces.
  int with_equation = 0, reproduced = 0;
  for (const auto& t : RegenerateTables(LoadPublished())) {
    for (const auto& row : t.rows) {
      if (!row.printed || !std::isfinite(row.from_equation)) continue;
      ++with_equation;
      reproduced += std::fabs(row.from_equation - *row.printed) <= 0.5 * std::pow(10.0, -row.decimals) + 1e-9;
    }
  }
  EXPECT_NE(paragraph.find(std::to_string(reproduced) + " of " + std::to_string(with_equation) + " printed forces"),
            std::string::npos)
      << paragraph;

  // The verdict counts, recounted from the runs.
  int holds_fit = 0, holds_tangent = 0;
  const auto study = RunSimulationStudy();
  for (const auto& r : study) {
    holds_fit += LowerMeasures(r.runs[0].metrics, r.runs[1].metrics) == 3;
    holds_tangent += LowerMeasures(r.runs[0].metrics, r.runs[2].metrics) == 3;
  }
  const std::string n = std::to_string(study.size());
  EXPECT_NE(paragraph.find("in " + std::to_string(holds_fit) + " of " + n + " simulated cases against its linear fits"),
            std::string::npos)
      << paragraph;
  EXPECT_NE(paragraph.find("and in " + std::to_string(holds_tangent) + " of " + n + " against the tangent-linear"),
            std::string::npos)
      << paragraph;
}

TEST(PaperReport, Table3SaysItsLawIsImpliedNotPrinted) {
  const std::string md = ReadReport("t3");
  EXPECT_EQ(md.find("not printed (not printed"), std::string::npos);
  const std::size_t t3 = md.find("### Table 3:");
  ASSERT_NE(t3, std::string::npos);
  const std::string section = md.substr(t3, md.find("### Table 4:") - t3);
  EXPECT_NE(section.find("- published equation: none printed; the law is implied by Table 3's three points"),
            std::string::npos)
      << section;
}

TEST(PaperReport, EachCaseExplainsItsOwnMechanism) {
  const std::string md = ReadReport("cases");
  EXPECT_EQ(md.find("which is what the nonlinearity alone does"), std::string::npos) << "the old boilerplate";
  // One attribution per case, and no two alike.
  std::vector<std::string> explanations;
  for (std::size_t at = md.find("**What drives the difference"); at != std::string::npos;
       at = md.find("**What drives the difference", at + 1)) {
    const std::size_t end = md.find("\n####", at);
    explanations.push_back(md.substr(at, end == std::string::npos ? std::string::npos : end - at));
  }
  ASSERT_EQ(explanations.size(), PaperSimulationCases().size());
  for (std::size_t i = 0; i < explanations.size(); ++i) {
    for (std::size_t j = i + 1; j < explanations.size(); ++j) EXPECT_NE(explanations[i], explanations[j]);
  }
}

// A step case's figures show the first instants, where the wheel hops and
// the tire force peaks, at a readable scale, and the whole transient until
// every model has settled.
TEST(PaperReport, StepCasesShowTheirStartAndTheirWholeTransient) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("qcar-paper-steps-" + std::to_string(::getpid()));
  const PaperReportSummary summary = WritePaperReport({dir.string()});
  std::filesystem::remove_all(dir);
  int checked = 0;
  for (const auto& spec : PaperSimulationCases()) {
    if (spec.road.rfind("step:", 0) != 0) continue;
    const CaseResult r = RunCase(spec);
    double slowest = 0;
    for (const auto& run : r.runs) slowest = std::max(slowest, run.metrics.settling_time.value_or(spec.t_end));
    std::vector<double> windows;  // t_end when the whole run is drawn
    for (const auto& job : summary.figures) {
      if (job.png.find("sim_" + spec.vehicle + "_step") == std::string::npos) continue;
      const auto at = std::find(job.args.begin(), job.args.end(), "--t-max");
      windows.push_back(at == job.args.end() ? spec.t_end : std::stod(*(at + 1)));
    }
    ASSERT_EQ(windows.size(), 2u) << spec.vehicle;
    std::sort(windows.begin(), windows.end());
    EXPECT_LE(windows[0], 0.2 * spec.t_end) << spec.vehicle;
    EXPECT_GE(windows[1], slowest) << spec.vehicle;
    ++checked;
  }
  EXPECT_EQ(checked, 2);
}

// The attribution's hybrid models: replacing the laws one after another by
// the linear fits' (or the tangents') must give exactly the linear-fit (or
// tangent-linear) model that BuildQuarterCar makes, and replacing a law by
// itself must change nothing.
TEST(SimulationAttribution, ReplacingEveryLawGivesTheReferenceModel) {
  const model::Vehicle vehicle = model::ResolveVehicle(model::LoadVehicleDefinition("light"));
  const sim::Road road = sim::Road::Parse("bump:height=0.08,length=2,shape=cosine,speed=10", 2.0);
  sim::SimulationOptions options;
  options.t_end = 2.0;
  options.dt = 1e-3;
  options.keep_series = false;
  const auto nonlinear = sim::BuildQuarterCar(vehicle, sim::ModelKind::kNonlinear, model::Extrapolation::kLinear);
  const auto base = sim::Simulate(nonlinear, road, options).metrics;
  for (sim::ModelKind kind : {sim::ModelKind::kLinearFit, sim::ModelKind::kTangentLinear}) {
    const auto reference = sim::BuildQuarterCar(vehicle, kind, model::Extrapolation::kLinear);
    sim::QuarterCarSetup hybrid = nonlinear;
    for (Component c : kComponents) hybrid = WithLawOf(hybrid, reference, c);
    EXPECT_NEAR(hybrid.equilibrium.spring_compression, reference.equilibrium.spring_compression, 1e-12);
    EXPECT_NEAR(hybrid.equilibrium.tire_compression, reference.equilibrium.tire_compression, 1e-12);
    EXPECT_NEAR(hybrid.effective.ks, reference.effective.ks, 1e-9 * reference.effective.ks);
    const auto a = sim::Simulate(hybrid, road, options).metrics;
    const auto b = sim::Simulate(reference, road, options).metrics;
    EXPECT_NEAR(a.sprung_displacement_peak, b.sprung_displacement_peak, 1e-9) << sim::ToString(kind);
    EXPECT_NEAR(a.sprung_acceleration_rms, b.sprung_acceleration_rms, 1e-7) << sim::ToString(kind);
    EXPECT_NEAR(a.unsprung_displacement_peak, b.unsprung_displacement_peak, 1e-9) << sim::ToString(kind);
    // and the hybrid differs from the nonlinear model, so the check has teeth
    EXPECT_GT(std::fabs(a.sprung_acceleration_rms - base.sprung_acceleration_rms), 1e-3);
  }
  for (Component c : kComponents) {
    const auto same = sim::Simulate(WithLawOf(nonlinear, nonlinear, c), road, options).metrics;
    EXPECT_NEAR(same.sprung_acceleration_rms, base.sprung_acceleration_rms, 1e-9) << ToString(c);
  }
}

// At a small amplitude every law is close to its tangent, so the
// nonlinearity terms vanish and the rate differences carry the whole change;
// at the report's amplitudes they do not.
TEST(SimulationAttribution, NonlinearityTermsVanishAtSmallAmplitude) {
  const CaseResult small = RunCase({"light", "sine:amplitude=0.0002,frequency=1.5", "sine, 0.2 mm", 6.0});
  const CaseResult large = RunCase({"light", "sine:amplitude=0.02,frequency=1.5", "sine, 20 mm", 6.0});
  const auto small_terms = Attribute(small);
  const auto large_terms = Attribute(large);
  ASSERT_EQ(small_terms.size(), 3u);
  // The size of the nonlinearity terms, whatever their signs.
  auto nonlinearity = [](const MetricAttribution& a) {
    return std::fabs(a.shape[0]) + std::fabs(a.shape[1]) + std::fabs(a.shape[2]);
  };
  for (std::size_t m = 0; m < small_terms.size(); ++m) {
    const auto& a = small_terms[m];
    EXPECT_GT(std::fabs(a.RateTotal()), 5.0) << a.metric;  // the linear fits' rates differ a lot
    EXPECT_LT(nonlinearity(a), 0.05 * std::fabs(a.RateTotal())) << a.metric;
    EXPECT_LT(std::fabs(a.total - a.RateTotal() - a.ShapeTotal() - a.interaction), 1e-9) << a.metric;
    EXPECT_GT(nonlinearity(large_terms[m]), 10 * nonlinearity(a)) << a.metric;
  }
}

}  // namespace
}  // namespace qcar::experiments
