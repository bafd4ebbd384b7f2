// `qcar paper --out DIR`: regenerates the paper's tables, the error-by-degree
// study, the simulation study and the errata as DIR/report.md with figures.

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "experiments/paper/paper.h"
#include "model/error.h"
#include "model/output_file.h"
#include "tools/commands.h"
#include "tools/outputs.h"
#include "tools/plotting.h"

namespace qcar::tools {
namespace {

struct PaperArguments {
  std::string out;
  bool no_figures = false;
  bool force = false;
};

int RunPaper(const PaperArguments& args) {
  const auto start = std::chrono::steady_clock::now();
  if (model::IsStandardOutput(args.out)) {
    throw CLI::ValidationError("--out", "qcar paper writes a directory (report.md and its figures), not a stream");
  }
  if (std::filesystem::exists(args.out) && !std::filesystem::is_directory(args.out)) {
    throw model::InputError(args.out, 0, "--out", "exists and is not a directory");
  }
  // The report's own file is known in advance: check it before the work.
  if (std::filesystem::is_directory(args.out)) {
    CheckOutputs({{"--out", (std::filesystem::path(args.out) / "report.md").string(), ""}}, args.force);
  }
  const experiments::PaperReportSummary summary = experiments::WritePaperReport({args.out, args.force});
  if (!args.no_figures) {
    for (const auto& figure : summary.figures) DrawFigure(figure.script, figure.png, figure.args, {args.force, "--out"});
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
  AddForceFlag(*cmd, args->force);
  cmd->callback([&action, args] { action = [args] { return RunPaper(*args); }; });
}

}  // namespace qcar::tools
