// `qcar paper`: the transcribed tables are reproduced to the printed
// precision, the Table 4 typo is flagged, the reconstructions are
// deterministic, and the report contains every table.

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "experiments/paper/paper.h"
#include "experiments/paper/reconstruction.h"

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

TEST(PaperReconstruction, IsDeterministicForItsSeedAndMatchesTable7) {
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
  // Every figure the report links has its data written and a drawing job.
  EXPECT_EQ(summary.figures.size(), 3u + 6u);
  for (const auto& file : summary.data_files) EXPECT_TRUE(std::filesystem::exists(file)) << file;
  for (const auto& figure : summary.figures) {
    EXPECT_NE(md.find(std::filesystem::path(figure.png).filename().string()), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace qcar::experiments
