// qcar: suspension-component test data to models, diagnostics and quarter-car
// simulation. See README.md for the command reference.

#include <exception>
#include <iostream>

#include "model/error.h"
#include "model/output_file.h"
#include "model/version.h"
#include "tools/commands.h"
#include "tools/input_options.h"

namespace {

// The boundary: every exception becomes a message and an exit code. Bad
// input - our InputError, and the library exceptions that bad input can
// cause (model::RethrowAsInputError) - exits 2; a usage error 1; anything
// else is a bug in qcar and exits 3.
int ReportFailure() {
  using namespace qcar::tools;
  try {
    qcar::model::RethrowAsInputError("", "");
  } catch (const qcar::model::InputError& e) {
    std::cerr << "qcar: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const CLI::ParseError& e) {
    std::cerr << "qcar: usage error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "qcar: internal error (a bug in qcar; please report it with the command line): " << e.what()
              << "\n";
  } catch (...) {
    std::cerr << "qcar: internal error (a bug in qcar; please report it with the command line): unknown exception\n";
  }
  return kExitInternal;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace qcar::tools;
  CLI::App app{"qcar: fit, identify and simulate suspension components"};
  app.set_version_flag("--version", std::string("qcar ") + qcar::kVersion);
  app.require_subcommand(1);
  // Global options may also follow the subcommand (`qcar fit ... --max-input-size 2G`).
  app.fallthrough();
  InputLimitArguments limits;
  AddInputLimitOptions(app, limits);

  CommandAction action;
  AddFitCommand(app, action);
  AddEvalCommand(app, action);
  AddPaperCommand(app, action);
  AddSimCommands(app, action);
  AddSweepCommand(app, action);
  AddBenchCommand(app, action);
  AddIdentifyCommand(app, action);
  AddIdentifySystemCommand(app, action);
  AddPredictCommand(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }

  // Every file a command reads is remembered, so that no output replaces
  // an input (model/output_file.h).
  qcar::model::RecordInputFiles(true);
  try {
    ApplyInputLimits(limits);
    return action ? action() : kExitUsage;
  } catch (...) {
    return ReportFailure();
  }
}
