#pragma once
// Usage errors, worded the same on every command: "qcar: error: ..." with
// the nearest option, subcommand or choice when a name is misspelt
// ("unknown option '--xunit' (did you mean --x-unit?)"), and the command's
// help named. Every usage error exits 1 (tools/commands.h).

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace qcar::tools {

// A check that a value is one of `choices`, as CLI::IsMember, whose message
// names the choices and the nearest one: "'sprign' is not one of spring,
// damper, tire, generic (did you mean spring?)".
CLI::Validator OneOf(std::vector<std::string> choices);

// The message for a parse error of `app` on the command line `args`
// (argv[1..]), without the "qcar: error: " prefix: an unknown option or
// subcommand with its nearest known name, else CLI11's own message; then
// where to find the options ("run 'qcar fit --help' for the options").
std::string UsageErrorMessage(const CLI::App& app, const CLI::ParseError& error, const std::vector<std::string>& args);

}  // namespace qcar::tools
