#pragma once
// Figures are drawn by matplotlib (Debian's python3-matplotlib), never by the
// C++ side: a command writes its data to a temporary CSV/JSON file and runs one
// of the scripts in tools/ on it. The scripts are found relative to the
// binary, never through a path compiled in, so an installed qcar needs no
// source tree: PREFIX/share/qcar/tools beside PREFIX/bin/qcar, or in a build
// tree build/share/qcar/tools beside build/qcar; $QCAR_TOOLS_DIR overrides.
//
// The script is run from an argument vector (tools/process.h), never a shell,
// and never sees the user's output path: it draws into a private temporary
// directory, and the figure is then written to the output like every other
// qcar output (model/output_file.h: atomic, "-" is standard output, an input
// or a non-regular file is never replaced). A path starting with '-' is
// therefore just a file name, and option values are passed as "--title=TEXT"
// so that a title starting with '-' is not taken for an option either. The
// script's environment names where the figure will end up
// ($QCAR_FIGURE_DESTINATION), for a wrapper around python3 such as the
// figure test's probe (tests/figures/figure_probe.py).

#include <string>
#include <vector>

#include "model/output_file.h"

namespace qcar::tools {

// Directory holding the plot_*.py scripts: $QCAR_TOOLS_DIR when set, else
// BINARY_DIR/../share/qcar/tools when it exists, else BINARY_DIR/share/qcar/tools.
std::string ToolsDirectory();

// The figure format matplotlib will write for `output`, from its extension
// (".png" when there is none, or for "-"). Throws CLI::ValidationError
// (naming `option`) for an extension matplotlib does not write.
std::string FigureExtension(const std::string& output, const std::string& option);

// Runs `python3 TOOLS_DIR/script --out=TEMP/figure.EXT args...`, waits (at
// most 10 minutes), and writes the figure to `output` with
// model::WriteOutputFile(output, ..., options). Throws model::InputError
// (field options.option, "--plot" by default) when python3, matplotlib or the
// script is missing or the script fails, with the script's stderr.
void DrawFigure(const std::string& script, const std::string& output, const std::vector<std::string>& args,
                model::OutputOptions options = {});

// A fresh private temporary directory (removed by the caller via
// RemoveDirectory when done).
std::string MakeTemporaryDirectory();
void RemoveDirectory(const std::string& path);

}  // namespace qcar::tools
