#pragma once
// Figures are drawn by matplotlib (Debian's python3-matplotlib), never by the
// C++ side: a command writes its data to a temporary CSV/JSON file and runs one
// of the scripts in tools/ on it. The scripts are found next to the binary's
// source tree (QCAR_TOOLS_DIR) or in $QCAR_TOOLS_DIR when that is set.

#include <string>
#include <vector>

namespace qcar::tools {

// Directory holding the plot_*.py scripts.
std::string ToolsDirectory();

// Runs `python3 TOOLS_DIR/script args...` and waits. Throws
// model::InputError (field "--plot") when python3 or the script is missing or
// the script fails, with the script's stderr in the message.
void RunPlotScript(const std::string& script, const std::vector<std::string>& args);

// A fresh private temporary directory (removed by the caller via
// RemoveDirectory when done).
std::string MakeTemporaryDirectory();
void RemoveDirectory(const std::string& path);

}  // namespace qcar::tools
