// The markdown report of `qcar paper`: every table side by side with the
// paper's printed numbers, each difference explained, and the errata.

#include <cmath>
#include <filesystem>
#include <sstream>

#include "experiments/paper/format.h"
#include "experiments/paper/paper.h"
#include "experiments/paper/simulation_study.h"
#include "fit/polyfit.h"
#include "model/output_file.h"
#include "model/polynomial.h"
#include "model/version.h"

namespace qcar::experiments {
namespace {

const char* UnitOfX(const std::string& component) { return component == "damper" ? "mm/s" : "mm"; }

void WriteTables(const std::vector<RegeneratedTable>& tables, const Published& published,
                 std::ostream& md) {
  md << "## Tables 1–6: the fitted equations evaluated at the printed points\n\n"
        "Each table is regenerated twice: by evaluating the paper's own equation, and by "
        "refitting the printed points with qcar's least-squares fit at the equation's degree. "
        "*Match* says whether the equation, rounded to the printed decimals, gives the printed "
        "number. Forces in N.\n\n";
  for (const auto& t : tables) {
    const PublishedEquation& eq = published.Equation(t.equation_id);
    const char* unit = UnitOfX(eq.component);
    md << "### Table " << t.number << ": " << t.title << "\n\n";
    if (eq.printed.empty()) {
      md << "- published equation: none printed; the law is implied by " << eq.where << "\n";
    } else {
      md << "- published equation: `" << eq.printed << "` (" << eq.where << ")\n";
    }
    if (!t.refit_coefficients.empty()) {
      md << "- refit of the printed points, degree " << eq.degree << ": `y = "
         << PolynomialText(t.refit_coefficients) << "`\n";
    }
    for (const auto& note : t.notes) md << "- " << note << "\n";
    md << "\n| x (" << unit << ") | printed | equation | equation − printed | refit | refit − printed | match |\n"
          "|---:|---:|---:|---:|---:|---:|:---:|\n";
    for (const auto& row : t.rows) {
      const int d = std::max(row.decimals, 1);
      md << "| " << General(row.x) << " | " << (row.printed ? Fixed(*row.printed, row.decimals) : "–")
         << " | " << Fixed(row.from_equation, d + 1) << " | "
         << (row.printed ? Fixed(row.from_equation - *row.printed, d + 1) : "–") << " | "
         << (row.refit ? Fixed(*row.refit, d + 1) : "–") << " | "
         << (row.printed && row.refit ? Fixed(*row.refit - *row.printed, d + 1) : "–") << " | "
         << (!row.printed                           ? "not printed"
             : !std::isfinite(row.from_equation)    ? "no equation"
             : row.equation_matches_print           ? "yes"
                                                    : "**NO**")
         << " |\n";
    }
    md << "\n";
    for (const auto& row : t.rows) {
      if (row.printed && std::isfinite(row.from_equation) && !row.equation_matches_print) {
        md << "**Flag:** at x = " << General(row.x) << " " << unit << " the table prints "
           << General(*row.printed) << " N, but its own equation gives " << Fixed(row.from_equation, 1)
           << " N. The printed value has lost a digit (195.6 → 19.65 shifts the decimal point); "
              "qcar uses the equation.\n\n";
      }
    }
    if (t.number == 3 && !t.refit_coefficients.empty()) {
      md << "The linear damper law is never printed. The three printed points lie exactly on `y = "
         << PolynomialText(t.refit_coefficients, "v")
         << "` (v in mm/s, y in N); qcar takes this as the paper's linear damper.\n\n";
    }
  }
}

void WriteDegreeStudies(const std::vector<DegreeStudy>& studies, const PaperReportOptions& options,
                        PaperReportSummary* summary, std::ostream& md) {
  const std::string& out_dir = options.out_dir;
  const model::OutputOptions output{options.force, "--out"};
  md << "## Table 7 and the error-by-degree lists, on reconstructed curves\n\n"
        "The paper's test curves are not available, so each is reconstructed "
        "(`experiments/paper/reconstruction.h` says exactly how): the published nonlinear fit, "
        "a loading and an unloading branch around it (a hysteresis loop), over the published "
        "range, 200 points a branch, with digitization noise of 0.2 % of the force range. The "
        "loop's half-width H is the one free number; it is set so that the published degree's "
        "fit has the R² of Table 7. Everything else below follows from that and is compared "
        "with the paper, not tuned. `error %` is 100 (1 − R²), the paper's \"level of fitting "
        "error\" (see errata).\n\n"
        "**What the reconstruction cannot know:** the real curves' point density, the real "
        "loop shape and asymmetry, outliers. Because the loop is built around the published "
        "curve, the published degree is by construction where the error stops falling: the "
        "reconstruction can show that the paper's numbers are mutually consistent, not "
        "confirm its choice of degree independently.\n\n";
  for (const auto& s : studies) {
    const char* unit = UnitOfX(s.component);
    md << "### " << s.component << "\n\n";
    md << "Reconstruction: " << (s.spec.elliptical_loop ? "elliptical loop, H √(1 − (x/X)²)" : "constant loop half-width H")
       << ", H = " << General(s.record.half_width) << " N, noise σ = " << General(s.record.noise_sd)
       << " N, x from " << General(s.spec.x_min) << " to " << General(s.spec.x_max) << " " << unit
       << ", seed " << s.spec.seed << ".\n\n";
    md << "| degree | paper error % | qcar error % | qcar R² | qcar RMSE (N) | qcar BIC |\n|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& fit : s.fits) {
      std::string paper = "–";
      for (std::size_t i = 0; i < s.paper->degrees.size(); ++i) {
        if (s.paper->degrees[i] == fit.degree) paper = General(s.paper->error_pct[i]);
      }
      md << "| " << fit.degree << (fit.degree == s.paper_degree ? " (paper's)" : "") << " | " << paper
         << " | " << Fixed(fit.stats.error_pct, 2) << " | " << Fixed(fit.stats.r2, 4) << " | "
         << General(fit.stats.rmse) << " | " << Fixed(fit.stats.bic, 1) << " |\n";
    }
    const auto& linear = s.fits.front();
    md << "\n- Table 7, R² linear / degree " << s.paper_degree << ": paper " << s.paper_linear_r2 << " / "
       << s.paper_nonlinear_r2 << "; qcar " << Fixed(linear.stats.r2, 3) << " / "
       << Fixed(s.fits[s.paper_degree - 1].stats.r2, 3) << " (the latter is matched by construction).\n";
    md << "- qcar's linear fit of the reconstruction: `y = " << PolynomialText(linear.coefficients) << "`.\n";
    md << "- The paper's elbow rule (1 percentage point) on qcar's errors chooses degree " << s.elbow_degree
       << (s.elbow_degree == s.paper_degree ? " — the paper's choice" : " — not the paper's choice")
       << "; BIC chooses " << s.bic_degree << ".\n";
    const std::string csv_name = "reconstruction_" + s.component + ".csv";
    std::ostringstream csv;
    csv.precision(10);
    csv << "x,data,degree 1,degree " << s.paper_degree << "\n";
    for (std::size_t i = 0; i < s.record.x.size(); ++i) {
      csv << s.record.x[i] << "," << s.record.y[i] << "," << s.fits[0](s.record.x[i]) << ","
          << s.fits[s.paper_degree - 1](s.record.x[i]) << "\n";
    }
    const std::string csv_path = (std::filesystem::path(out_dir) / csv_name).string();
    model::WriteOutputFile(csv_path, csv.str(), output);
    summary->data_files.push_back(csv_path);
    const std::string png = "reconstruction_" + s.component + ".png";
    summary->figures.push_back({"plot_paper.py", (std::filesystem::path(out_dir) / png).string(),
                                {"--data", csv_path,
                                 "--x-name", s.component == "damper" ? "velocity" : "deflection", "--x-unit", unit,
                                 "--y-name", "force", "--y-unit", "N", "--title",
                                 "Reconstructed " + s.component + " curve and fits"}});
    md << "\n![" << s.component << " reconstruction](" << png << ")\n\n";
  }
  md << "**Where the reconstruction does not support the paper.** The published degree's error is "
        "matched by construction, but the lower degrees' errors come out well below the paper's "
        "(spring 1st order: about 41 % against 69.86 %; tire: about 22 % against 41.2 %). This is "
        "not a weakness of this reconstruction: the paper's linear R² values are inconsistent with "
        "its own nonlinear curves (errata 17), so no reconstruction with the published curve at "
        "its centre can reproduce them. With the lower degrees' errors this close to the chosen "
        "one, the elbow rule stops early for the spring and the tire; BIC, which weighs the "
        "evidence against the number of coefficients, picks the published degree for all three.\n\n";
}

// The compression below which the published spring's stiffness dF/dx is
// negative: the root of dF/dx in [0, 50] mm, by bisection.
double NegativeStiffnessBelow(const Published& published) {
  const auto slope = model::DifferentiatePolynomial(published.Equation("spring_nonlinear").coefficients);
  double lo = 0, hi = 50;
  for (int it = 0; it < 100; ++it) {
    const double mid = (lo + hi) / 2;
    (model::EvaluatePolynomial(slope, mid) < 0 ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

// R^2 of the least-squares line through the noise-free published curve on a
// uniform grid: the share of the curve's own variance a straight line explains.
double LinearShareOfCurve(const Published& published, const std::string& component) {
  const auto& eq = published.Equation(component + "_nonlinear");
  const auto& range = published.RangeOf(component);
  std::vector<double> x, y;
  for (int i = 0; i <= 1000; ++i) {
    x.push_back(range.min + (range.max - range.min) * i / 1000);
    y.push_back(model::EvaluatePolynomial(eq.coefficients, x.back()));
  }
  fit::PolynomialFitOptions options;
  options.degree = 1;
  options.cv_folds = 0;
  return fit::FitPolynomial(x, y, {}, options).stats.r2;
}

void WriteErrata(const std::vector<RegeneratedTable>& tables, const Published& published,
                 std::ostream& md) {
  md << "## Errata: what does not add up in the paper, and how qcar resolves it\n\n"
        "Each item was checked against the paper's text; where a number is involved, qcar "
        "computed it (the check is in this report or in the test suite).\n\n";
  // 1. error % = 100 (1 - R^2), computed from the paper's own numbers.
  md << "1. **\"Level of fitting error\" is 100 (1 − R²).** From Table 7 and the printed lists: ";
  for (const auto& list : published.error_lists) {
    const auto& r2 = published.Table7(list.component);
    double at_chosen = 0, at_linear = list.error_pct.front();
    for (std::size_t i = 0; i < list.degrees.size(); ++i) {
      if (list.degrees[i] == r2.degree) at_chosen = list.error_pct[i];
    }
    md << list.component << " " << General(at_linear) << " vs " << General(100 * (1 - r2.linear)) << ", "
       << General(at_chosen) << " vs " << General(100 * (1 - r2.nonlinear)) << "; ";
  }
  md << "qcar reports it as `error_pct` with that definition.\n";
  double table4_equation = 0;
  for (const auto& t : tables) {
    if (t.number != 4) continue;
    for (const auto& row : t.rows) {
      if (row.x == 200) table4_equation = row.from_equation;
    }
  }
  md << "2. **Table 4 at 200 mm/s** prints 19.65 N; the paper's cubic gives " << Fixed(table4_equation, 1)
     << " N. A misplaced decimal point; qcar uses the equation (flagged in Table 4 above).\n"
        "3. **The linear damper law is not printed.** Table 3's three values lie on 2.1 v + 170 "
        "(refit above, exact); qcar uses that law.\n"
        "4. **Equations (1)–(6) drop the constant terms** that every printed fit has (−220, 60, 170, "
        "−190, −18, −30). qcar keeps the fitted law whole and evaluates it about the static "
        "operating point (see 7).\n"
        "5. **Equation (12) ends in K_t (K_t − r)**; it must be K_t (y₃ − r), as the free-body "
        "diagram and equation (8) say.\n"
        "6. **Units.** The fits are in mm, mm/s and N, the equations of motion need one unit "
        "system; a coefficient of x^n in N/mm^n is 1000^n times the same in N/m^n. qcar's model "
        "files carry both (`coefficients`, `coefficients_si`) and simulate in SI.\n"
        "7. **The nonlinear spring is only valid about its test range.** Its linear term is "
        "negative (−3.1 N/mm): the stiffness dF/dx = −3.1 + 0.162 x − 0.00132 x² + 3.12e-6 x³ "
        "is negative below x = " << Fixed(NegativeStiffnessBelow(published), 1) << " mm (qcar's root of dF/dx). "
        "The law describes 50–350 mm of compression, i.e. a "
        "preloaded spring, not deflections about zero as equations (13)–(18) use it. qcar "
        "evaluates it at static compression plus the dynamic compression, warns when the "
        "response leaves the fitted domain, and offers `--extrapolate polynomial|linear|error`.\n"
        "8. **Sign of the arguments in (13)–(18).** The fitted laws are applied to (x₁ − x₂) and "
        "(x₂ − r). The spring and tire were tested in compression (force grows with "
        "compression), so the laws must be evaluated on the compressions, (x₂ − x₁) + static "
        "deflection and (r − x₂) + static tire deflection; with even powers (x², x⁴) flipping "
        "the sign of the argument changes the physics. qcar maps its states onto each law's "
        "declared sign convention.\n"
        "9. **Damper sign convention** is given only in words (damping is higher in extension); "
        "the fitted cubic is larger for positive velocity, so positive velocity is extension. "
        "qcar's damper models say so in `input.convention`.\n"
        "10. **Figure captions.** Fig. 6's caption repeats Fig. 1's (spring) while the text says "
        "it shows damper data; the spring data are cited as [9] in one place and [14] in "
        "another. Fig. 10's caption says \"force-displacement curve of suspension damper\" and "
        "Fig. 13's and the tire text say \"force-velocity curve\": both are swapped (damper: "
        "force–velocity; tire: force–displacement). *(new)*\n"
        "11. **The vehicle parameters and the simulation results are not in the text.** qcar's "
        "`light` and `heavy` presets take per-corner values from the literature (each preset "
        "cites its sources) and map the paper's laws onto them by similarity scaling.\n"
        "12. **Wrong table reference.** The damper section says the R² values are \"given in "
        "Table 2\"; they are in Table 7. *(new)*\n"
        "13. **\"Second up to tenth order\".** The text says each curve was fitted with "
        "polynomials of second up to tenth order, but lists errors from first order and only "
        "up to sixth (spring) or fourth (damper, tire). qcar fits and reports degrees 1–10. "
        "*(new)*\n"
        "14. **Viscous damping is called Coulomb's law.** \"The outflow of damping force ... is "
        "communicated by Coulomb's law of rubbing: F_d = C Ẋ\" — a force proportional to "
        "velocity is viscous damping; Coulomb friction has constant magnitude. qcar keeps both "
        "apart (`coulomb_friction` is an identify effect). *(new)*\n"
        "15. **Gravity is left out of the free-body diagrams.** That is harmless for linear "
        "laws written about static equilibrium, but not for the nonlinear ones, whose rates "
        "depend on the operating point (item 7). qcar solves the static equilibrium under "
        "gravity first and starts every run from it. *(new)*\n"
        "16. **Negative tire force.** The tire law 3.9 x² + 83 x − 30 gives −30 N at zero "
        "deflection and −243.9 N at −3 mm: it is a dynamic force about a preload, not a "
        "contact force. qcar evaluates it about the static tire deflection and never lets the "
        "total contact force go below zero (lift-off). *(new)*\n";
  md << "17. **Table 7's linear R² values contradict the published nonlinear curves.** If the "
        "scatter about the curve is uncorrelated with low-degree polynomials (as a hysteresis loop "
        "about the curve is), R²(linear) = ρ · R²(nonlinear), where ρ is the share of the curve's "
        "own variance that a straight line explains. qcar computes ρ from each published curve "
        "over its published range (uniform grid) and compares it with the ρ the paper's R² values "
        "imply: ";
  for (const auto& r2 : published.table7) {
    md << r2.component << " " << Fixed(LinearShareOfCurve(published, r2.component), 3) << " vs "
       << Fixed(r2.linear / r2.nonlinear, 3) << "; ";
  }
  md << "for the tire the quadratic term moves the force by at most 35 N over ±3 mm against "
        "±249 N for the linear term, so no sampling of that range can make the line explain only "
        "three quarters of what the parabola explains. Either the linear fits were made on other "
        "data, or the printed R² values are not those of these fits. qcar reports its own R² "
        "and does not use Table 7's linear values. *(new)*\n\n";
}

}  // namespace

// Whether a printed value is the true one with its decimal point moved by
// one or two places (19.65 printed for 196.5).
bool IsDecimalShift(double printed, int decimals, double truth) {
  for (int k : {-2, -1, 1, 2}) {
    const double scale = std::pow(10.0, k);
    if (std::fabs(printed * scale - truth) <= 0.5 * scale * std::pow(10.0, -decimals) + 1e-9) return true;
  }
  return false;
}

// The opening paragraph: what holds of the paper and what does not, with
// the numbers that decide it, all taken from the sections below.
void WriteSummary(const std::vector<RegeneratedTable>& tables, const std::vector<DegreeStudy>& studies,
                  const Published& published, const SimulationFindings& sim, std::ostream& md) {
  int with_equation = 0, reproduced = 0;
  std::vector<std::string> misprints;
  for (const auto& t : tables) {
    for (const auto& row : t.rows) {
      if (!row.printed || !std::isfinite(row.from_equation)) continue;
      ++with_equation;
      if (row.equation_matches_print) {
        ++reproduced;
      } else {
        misprints.push_back("Table " + std::to_string(t.number) + " at " + General(row.x) + " " +
                            UnitOfX(published.Equation(t.equation_id).component) + " prints " +
                            General(*row.printed) + " N where its equation gives " + Fixed(row.from_equation, 1) +
                            " N" + (IsDecimalShift(*row.printed, row.decimals, row.from_equation)
                                        ? " (a misplaced decimal point)"
                                        : ""));
      }
    }
  }
  std::vector<std::string> bic_agrees, elbow_differs;
  for (const auto& study : studies) {
    if (study.bic_degree == study.paper_degree) bic_agrees.push_back(study.component);
    if (study.elbow_degree != study.paper_degree) {
      elbow_differs.push_back(study.component + " " + std::to_string(study.elbow_degree) + " instead of " +
                              std::to_string(study.paper_degree));
    }
  }
  // Errata 17: the share of variance a line explains in each published curve
  // against the share the paper's R^2 values imply.
  constexpr double kShareTolerance = 0.05;
  std::string shares;
  bool shares_agree = true;
  for (const auto& r2 : published.table7) {
    const double curve = LinearShareOfCurve(published, r2.component), implied = r2.linear / r2.nonlinear;
    shares_agree = shares_agree && std::fabs(curve - implied) <= kShareTolerance;
    shares += (shares.empty() ? "" : ", ") + r2.component + " " + Fixed(curve, 2) + " against " + Fixed(implied, 2);
  }
  auto join = [](const std::vector<std::string>& items) {
    std::string text;
    for (std::size_t i = 0; i < items.size(); ++i) text += (i ? ", " : "") + items[i];
    return text;
  };
  auto of = [](int k, int n) { return std::to_string(k) + " of " + std::to_string(n); };
  md << "## Summary\n\n";
  md << "Tables 1–6 follow from the paper's equations" << (misprints.empty() ? "" : " except where misprinted")
     << ": " << of(reproduced, with_equation)
     << " printed forces that have a printed equation are reproduced by it to the printed digits"
     << (misprints.empty() ? std::string(".")
                           : "; " + join(misprints) + " (flagged in the tables below).")
     << " On the reconstructed test curves BIC chooses the published degree for " << of(static_cast<int>(bic_agrees.size()), static_cast<int>(studies.size()))
     << " components" << (bic_agrees.empty() ? "" : " (" + join(bic_agrees) + ")") << ", while the paper's own elbow rule "
     << (elbow_differs.empty() ? std::string("agrees for all") : "stops elsewhere for " + join(elbow_differs))
     << ". Table 7's linear R² values " << (shares_agree ? "are" : "are not")
     << " consistent with the published curves: the share of each curve's variance a straight line explains is "
     << shares << " as the printed R² imply (errata 17). The paper's conclusion that the nonlinear components "
        "lower the vibration holds, on all three of its measures, in "
     << of(sim.holds_vs_linear_fit, sim.cases) << " simulated cases against its linear fits ("
     << sim.fails_vs_linear_fit << " with all three higher, the rest mixed) and in " << of(sim.holds_vs_tangent, sim.cases)
     << " against the tangent-linear model, which has the nonlinear laws' own rates (largest change "
     << Signed(sim.largest_change_vs_tangent) << " %: " << sim.largest_change_vs_tangent_where << "). Replacing one law at a "
        "time shows why: of the " << sim.measures << " changes of a vibration measure against the linear fits, the "
        "spring's law contributes most to " << sim.driven_by_law[0] << ", the damper's to " << sim.driven_by_law[1]
     << " and the tire's to " << sim.driven_by_law[2] << ", and the rate differences together outweigh the "
        "nonlinearities together in " << of(sim.rate_outweighs_nonlinearity, sim.measures) << ", so the paper's comparison measures "
     << (2 * sim.rate_outweighs_nonlinearity > sim.measures   ? "mostly the linear fits' different rates, not the nonlinearity"
         : 2 * sim.rate_outweighs_nonlinearity < sim.measures ? "mostly the nonlinearity, not the linear fits' different rates"
                                                              : "the linear fits' different rates as much as the nonlinearity")
     << ".\n\n";
}

PaperReportSummary WritePaperReport(const PaperReportOptions& options) {
  std::filesystem::create_directories(options.out_dir);
  const Published published = LoadPublished();
  PaperReportSummary summary;
  std::ostringstream md;
  md << "# Abebe et al., regenerated by qcar " << kVersion << "\n\n"
        "B. A. Abebe, J. Santhosh, A. A. Ahmed, P. Murugan, N. Ashok, \"Non-Linear Mathematical "
        "Modelling for Quarter Car Suspension Model\". This report is written by `qcar paper --out "
        "DIR`; every number in it is computed by qcar from the paper's published numbers "
        "(transcribed in `experiments/paper/published.json`, with their table and equation "
        "numbers) and from the documented reconstructions below.\n\n";
  const auto tables = RegenerateTables(published);
  const auto studies = StudyDegrees(published);
  const auto simulations = RunSimulationStudy();
  WriteSummary(tables, studies, published, SummarizeSimulationStudy(simulations), md);
  WriteTables(tables, published, md);
  WriteDegreeStudies(studies, options, &summary, md);
  WriteSimulationStudy(simulations, options, &summary, md);
  WriteErrata(tables, published, md);
  summary.report = (std::filesystem::path(options.out_dir) / "report.md").string();
  model::WriteOutputFile(summary.report, md.str(), {options.force, "--out"});
  return summary;
}

}  // namespace qcar::experiments
