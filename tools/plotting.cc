#include "tools/plotting.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <CLI/CLI.hpp>

#include "model/error.h"
#include "tools/process.h"

namespace qcar::tools {
namespace {

// Debian's python3 (which has python3-matplotlib) rather than whatever python3
// comes first on PATH, unless $QCAR_PYTHON says otherwise.
std::string PythonInterpreter() {
  if (const char* env = std::getenv("QCAR_PYTHON"); env && *env) return env;
  if (std::filesystem::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

// What matplotlib's Agg backend writes (pillow, a dependency of Debian's
// python3-matplotlib, adds the JPEG, TIFF and WebP ones).
constexpr std::array kFigureExtensions = {".png", ".pdf", ".svg", ".svgz", ".eps", ".ps",
                                          ".jpg", ".jpeg", ".tif", ".tiff", ".webp"};

// The last lines of a script's stderr: the Python traceback ends with the cause.
std::string Tail(const std::string& text, std::size_t lines) {
  std::size_t at = text.size();
  while (at > 0 && text[at - 1] == '\n') --at;
  const std::size_t end = at;
  for (std::size_t n = 0; at > 0; --at) {
    if (text[at - 1] == '\n' && ++n == lines) break;
  }
  return text.substr(at, end - at);
}

// Where the plot scripts live relative to the directory of the qcar binary.
constexpr const char* kScriptDirectory = "share/qcar/tools";

}  // namespace

std::string ToolsDirectory() {
  if (const char* env = std::getenv("QCAR_TOOLS_DIR"); env && *env) return env;
  std::error_code error;
  const std::filesystem::path binary = std::filesystem::read_symlink("/proc/self/exe", error).parent_path();
  // Installed: PREFIX/bin/qcar and PREFIX/share/qcar/tools; built:
  // build/qcar and build/share/qcar/tools (links to tools/, tools/CMakeLists.txt).
  const std::filesystem::path installed = binary / ".." / kScriptDirectory;
  const std::filesystem::path built = binary / kScriptDirectory;
  if (!std::filesystem::is_directory(installed, error) && std::filesystem::is_directory(built, error)) {
    return built.lexically_normal().string();
  }
  return installed.lexically_normal().string();
}

std::string FigureExtension(const std::string& output, const std::string& option) {
  if (model::IsStandardOutput(output)) return ".png";
  std::string extension = std::filesystem::path(output).extension().string();
  if (extension.empty()) return ".png";
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (std::find(kFigureExtensions.begin(), kFigureExtensions.end(), extension) == kFigureExtensions.end()) {
    std::string known;
    for (const char* e : kFigureExtensions) known += (known.empty() ? "" : ", ") + std::string(e);
    throw CLI::ValidationError(option, "cannot draw a '" + extension + "' figure (formats: " + known + ")");
  }
  return extension;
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

void DrawFigure(const std::string& script, const std::string& output, const std::vector<std::string>& args,
                model::OutputOptions options) {
  if (options.option.empty()) options.option = "--plot";
  const std::filesystem::path script_path = std::filesystem::path(ToolsDirectory()) / script;
  if (!std::filesystem::exists(script_path)) {
    throw model::InputError("", 0, options.option,
                            "plot script " + script_path.string() +
                                " not found (set QCAR_TOOLS_DIR to qcar's tools/ directory)");
  }
  const std::string temp = MakeTemporaryDirectory();
  const std::string figure = temp + "/figure" + FigureExtension(output, options.option);
  std::vector<std::string> argv = {PythonInterpreter(), script_path.string(), "--out=" + figure};
  argv.insert(argv.end(), args.begin(), args.end());
  ProcessOptions process;
  process.timeout = std::chrono::minutes(10);
  process.environment = {"QCAR_FIGURE_DESTINATION=" + output};
  const ProcessResult run = RunProcess(argv, process);
  std::string figure_bytes;
  const bool drawn = run.Succeeded() && std::filesystem::is_regular_file(figure);
  if (drawn) {  // not model::ReadFile: a temporary file is no input to protect
    std::ifstream in(figure, std::ios::binary);
    figure_bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  RemoveDirectory(temp);
  if (!run.started) {
    throw model::InputError("", 0, options.option,
                            "python3 is needed for figures (run tools/bootstrap.sh): " + run.Describe());
  }
  if (run.err.find("No module named 'matplotlib'") != std::string::npos) {
    throw model::InputError("", 0, options.option,
                            "python3 with matplotlib is needed for figures (run tools/bootstrap.sh)");
  }
  if (!drawn) {
    throw model::InputError("", 0, options.option,
                            "plot script " + script + " " + (run.Succeeded() ? "wrote no figure" : run.Describe()) +
                                (run.err.empty() ? "" : ":\n" + Tail(run.err, 8)));
  }
  model::WriteOutputFile(output, figure_bytes, options);
}

}  // namespace qcar::tools
