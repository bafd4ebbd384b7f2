#include "tools/yardstick.h"

#include <cstdlib>
#include <filesystem>

#include <stdlib.h>

#include "model/error.h"
#include "tools/process.h"

namespace qcar::tools {

std::string BuildReference(const std::string& source, const std::string& origin) {
  std::string pattern = (std::filesystem::temp_directory_path() / "qcar-bench-XXXXXX").string();
  if (!mkdtemp(pattern.data())) {
    throw model::InputError("", 0, origin, "cannot create a temporary directory to build '" + source + "'");
  }
  const std::string binary = (std::filesystem::path(pattern) / "reference_rk4").string();
  const char* cxx = std::getenv("CXX");
  const ProcessResult build = RunProcess(
      {cxx && *cxx ? cxx : "c++", "-O3", "-march=native", "-fopenmp-simd", source, "-o", binary});
  if (!build.Succeeded()) {
    throw model::InputError("", 0, origin,
                            "building yardstick '" + source + "' " + build.Describe() +
                                (build.err.empty() ? "" : ": " + build.err));
  }
  return binary;
}

bool IsSourceFile(const std::string& path) {
  const std::string extension = std::filesystem::path(path).extension().string();
  return extension == ".cpp" || extension == ".cc" || extension == ".cxx";
}

double RunReference(const std::string& path, const std::string& origin, const std::string& mode, int members,
                    std::int64_t steps) {
  const ProcessResult run = RunProcess({path, mode, std::to_string(members), std::to_string(steps)});
  if (!run.Succeeded()) {
    throw model::InputError("", 0, origin,
                            "yardstick '" + path + "' " + run.Describe() + (run.err.empty() ? "" : ": " + run.err));
  }
  const std::size_t at = run.out.find("msteps_per_s=");
  char* end = nullptr;
  const double value = at == std::string::npos ? 0.0 : std::strtod(run.out.c_str() + at + 13, &end);
  if (at == std::string::npos || end == run.out.c_str() + at + 13 || !(value > 0)) {
    throw model::InputError("", 0, origin,
                            "yardstick '" + path + "' printed no positive 'msteps_per_s=X' for '" + mode + "'");
  }
  return value;
}

}  // namespace qcar::tools
