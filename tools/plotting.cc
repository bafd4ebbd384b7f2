#include "tools/plotting.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "model/error.h"

namespace qcar::tools {
namespace {

// Single-quotes an argument for /bin/sh.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

// Debian's python3 (which has python3-matplotlib) rather than whatever python3
// comes first on PATH, unless $QCAR_PYTHON says otherwise.
std::string PythonInterpreter() {
  if (const char* env = std::getenv("QCAR_PYTHON"); env && *env) return env;
  if (std::filesystem::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

}  // namespace

std::string ToolsDirectory() {
  if (const char* env = std::getenv("QCAR_TOOLS_DIR"); env && *env) return env;
  return QCAR_TOOLS_DIR;
}

std::string MakeTemporaryDirectory() {
  std::string pattern = (std::filesystem::temp_directory_path() / "qcar-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) {
    throw model::InputError("", 0, "", "cannot create a temporary directory in " +
                                           std::filesystem::temp_directory_path().string());
  }
  return pattern;
}

void RemoveDirectory(const std::string& path) {
  std::error_code ignored;
  std::filesystem::remove_all(path, ignored);
}

void RunPlotScript(const std::string& script, const std::vector<std::string>& args) {
  const std::filesystem::path script_path = std::filesystem::path(ToolsDirectory()) / script;
  if (!std::filesystem::exists(script_path)) {
    std::string message = "plot script ";
    message.append(script_path.string()).append(" not found (set QCAR_TOOLS_DIR to qcar's tools/ directory)");
    throw model::InputError("", 0, "--plot", message);
  }
  const std::string temp = MakeTemporaryDirectory();
  const std::string err_path = temp + "/stderr.txt";
  std::string command = ShellQuote(PythonInterpreter());
  command.append(" ").append(ShellQuote(script_path.string()));
  for (const auto& a : args) command.append(" ").append(ShellQuote(a));
  command.append(" 2>").append(ShellQuote(err_path)).append(" >&2");
  const int status = std::system(command.c_str());
  std::ifstream err(err_path);
  std::stringstream err_text;
  err_text << err.rdbuf();
  RemoveDirectory(temp);
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw model::InputError("", 0, "--plot",
                            "plotting failed (python3 with matplotlib is needed: run "
                            "tools/bootstrap.sh): " + err_text.str());
  }
}

}  // namespace qcar::tools
