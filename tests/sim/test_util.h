#pragma once
// Helpers shared by the simulator tests.

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "model/vehicle.h"

namespace qcar::sim::testing {

// A vehicle with inline linear laws through the origin (no preloads), from
// the same JSON path a user's file takes.
inline model::Vehicle LinearVehicle(double ms, double mus, double k, double c, double kt,
                                    double gravity = 9.80665) {
  const nlohmann::json json = {
      {"schema", "qcar.vehicle"},
      {"version", 1},
      {"name", "linear"},
      {"sprung_mass", ms},
      {"unsprung_mass", mus},
      {"gravity", gravity},
      {"spring", {{"law", {{"coefficients_si", {0.0, k}}}}}},
      {"damper", {{"law", {{"coefficients_si", {0.0, c}}}}}},
      {"tire", {{"law", {{"coefficients_si", {0.0, kt}}}}}},
  };
  return model::ResolveVehicle(model::VehicleDefinitionFromJson(json, "test", ""));
}

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// Runs the qcar binary with `arguments` (already shell-quoted where needed).
inline CommandResult RunQcar(const std::string& arguments) {
  const std::string command = std::string("\"") + QCAR_BINARY + "\" " + arguments + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// A fresh directory under the system temp dir for one test's files.
inline std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("qcar-sim-test-" + name + "-" +
                                                             std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace qcar::sim::testing
