// qcar: suspension-component test data to models, diagnostics and quarter-car
// simulation. See README.md for the command reference.

#include <exception>
#include <iostream>

#include "model/error.h"
#include "model/version.h"
#include "tools/commands.h"

int main(int argc, char** argv) {
  using namespace qcar::tools;
  CLI::App app{"qcar: fit, identify and simulate suspension components"};
  app.set_version_flag("--version", std::string("qcar ") + qcar::kVersion);
  app.require_subcommand(1);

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

  try {
    return action ? action() : kExitUsage;
  } catch (const qcar::model::InputError& e) {
    std::cerr << "qcar: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const CLI::ParseError& e) {
    std::cerr << "qcar: usage error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "qcar: internal error: " << e.what() << "\n";
    return 3;
  }
}
