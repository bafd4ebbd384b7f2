#pragma once
// `qcar identify-system --structure quarter-car`: the options it adds to
// identify-system (tools/cmd_identify_system.cc registers them) and its run
// (tools/cmd_identify_rig.cc; the loop is fit/rig_identify.h).

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "model/table.h"

namespace qcar::tools {

struct RigArguments {
  std::string data;
  model::CsvOptions csv;  // the dialect of the record and --validate files
  std::string vehicle = "";
  std::string spring, damper, tire;
  std::string t_column;
  std::string road;
  std::vector<std::string> measures;
  std::vector<std::string> validate;
  bool fit_masses = false;
  bool no_law_factors = false;
  std::vector<std::string> effects;
  bool effects_given = false;
  int rest_samples = 50;
  double test_fraction = 0.2;
  int substeps = 0;
  int holdout_blocks = 5;
  double min_delta_bic = 10;
  double min_improvement_pct = 2;
  double max_misfit = 4;
  int max_changes = 3;
  std::string extrapolate = "polynomial";
  std::string report_out, model_out, plot_out;
  bool quiet = false;
  bool force = false;
};

// The quarter-car options, on identify-system's command.
void AddRigOptions(CLI::App& command, RigArguments& args);
int RunIdentifyRig(const RigArguments& args);

}  // namespace qcar::tools
