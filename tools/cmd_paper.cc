// `qcar paper --out DIR`: regenerates the paper's tables, the error-by-degree
// study, the simulation study and the errata as DIR/report.md with figures.

#include <chrono>
#include <iostream>
#include <memory>
#include <string>

#include "experiments/paper/paper.h"
#include "tools/commands.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

struct PaperArguments {
  std::string out;
  bool no_figures = false;
};

int RunPaper(const PaperArguments& args) {
  const auto start = std::chrono::steady_clock::now();
  const experiments::PaperReportSummary summary = experiments::WritePaperReport({args.out});
  if (!args.no_figures) {
    for (const auto& figure : summary.figures) RunPlotScript(figure.script, figure.args);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "wrote " << summary.report << " (" << summary.figures.size() << " figures"
            << (args.no_figures ? " skipped" : "") << ", " << summary.data_files.size() << " data files) in "
            << seconds << " s\n";
  return kExitOk;
}

}  // namespace

void AddPaperCommand(CLI::App& app, CommandAction& action) {
  auto args = std::make_shared<PaperArguments>();
  CLI::App* cmd = app.add_subcommand("paper", "Regenerate Abebe et al.'s tables and study as a report");
  cmd->add_option("--out", args->out, "output directory (created if missing)")->required();
  cmd->add_flag("--no-figures", args->no_figures, "write the report and figure data, draw no PNGs");
  cmd->callback([&action, args] { action = [args] { return RunPaper(*args); }; });
}

}  // namespace qcar::tools
