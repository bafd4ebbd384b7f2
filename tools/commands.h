#pragma once
// The `qcar` program is one binary with subcommands. Each subcommand lives in
// its own cmd_*.cc, registers its options on the CLI11 app, and sets the
// action that main() runs after parsing. Actions return the exit code
// (kExitOk); bad input is thrown as model::InputError (or a library exception
// that bad input causes, see model::RethrowAsInputError) and main() turns it
// into a message and kExitBadInput.

#include <functional>

#include <CLI/CLI.hpp>

namespace qcar::tools {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInternal = 3;  // a bug in qcar, by definition

using CommandAction = std::function<int()>;

void AddFitCommand(CLI::App& app, CommandAction& action);
void AddEvalCommand(CLI::App& app, CommandAction& action);
void AddPaperCommand(CLI::App& app, CommandAction& action);
// `qcar sim` and `qcar compare` (tools/cmd_sim.cc).
void AddSimCommands(CLI::App& app, CommandAction& action);
// `qcar identify` (tools/cmd_identify.cc).
void AddIdentifyCommand(CLI::App& app, CommandAction& action);
// `qcar sweep` and `qcar sweep merge` (tools/cmd_sweep.cc).
void AddSweepCommand(CLI::App& app, CommandAction& action);
// `qcar bench` (tools/cmd_bench.cc).
void AddBenchCommand(CLI::App& app, CommandAction& action);
// `qcar identify-system` (tools/cmd_identify_system.cc) and `qcar predict` (tools/cmd_predict.cc).
void AddIdentifySystemCommand(CLI::App& app, CommandAction& action);
void AddPredictCommand(CLI::App& app, CommandAction& action);

}  // namespace qcar::tools
