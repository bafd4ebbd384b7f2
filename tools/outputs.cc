#include "tools/outputs.h"

#include <sys/stat.h>

#include <filesystem>
#include <map>

#include "model/error.h"
#include "model/output_file.h"

namespace qcar::tools {
namespace {

// What identifies the file a path names: device and inode when it exists,
// else its absolute path with the existing part's links resolved.
std::string FileKey(const std::string& path) {
  struct stat status {};
  if (::stat(path.c_str(), &status) == 0) {
    return std::to_string(status.st_dev) + ":" + std::to_string(status.st_ino);
  }
  std::error_code ignored;
  return std::filesystem::weakly_canonical(std::filesystem::absolute(path, ignored), ignored).string();
}

}  // namespace

void CheckOutputs(const std::vector<PlannedOutput>& outputs, bool force) {
  const PlannedOutput* standard_output = nullptr;
  std::map<std::string, const PlannedOutput*> files;
  for (const PlannedOutput& output : outputs) {
    if (output.path.empty()) continue;
    if (model::IsStandardOutput(output.path)) {
      if (!output.no_standard_output.empty()) {
        throw CLI::ValidationError(output.option, "'-' (standard output) cannot be used here: " +
                                                      output.no_standard_output);
      }
      if (standard_output != nullptr) {
        throw CLI::ValidationError(output.option, "'-' (standard output) is already " + standard_output->option +
                                                      "'s; only one output can go there");
      }
      standard_output = &output;
      continue;
    }
    model::CheckOutputFile(output.path, {force, output.option});
    const auto [it, inserted] = files.emplace(FileKey(output.path), &output);
    if (!inserted) {
      throw model::InputError(output.path, 0, output.option,
                              "is also the file of " + it->second->option + " ('" + it->second->path +
                                  "'): give each output its own file");
    }
  }
  if (standard_output != nullptr) model::ReserveStandardOutput();
}

void AddForceFlag(CLI::App& command, bool& force) {
  command.add_flag("--force", force, "replace output files that are read-only (never an input, never a non-regular file)");
}

}  // namespace qcar::tools
