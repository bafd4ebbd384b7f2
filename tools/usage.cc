#include "tools/usage.h"

#include <algorithm>

#include "model/suggest.h"

namespace qcar::tools {
namespace {

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string list;
  for (const std::string& choice : choices) list += (list.empty() ? "" : ", ") + choice;
  return list;
}

// The subcommands the arguments select, outermost first (app itself first).
std::vector<const CLI::App*> CommandChain(const CLI::App& app, const std::vector<std::string>& args) {
  std::vector<const CLI::App*> chain = {&app};
  for (const std::string& arg : args) {
    if (arg.empty() || arg[0] == '-') continue;
    const auto subcommands = chain.back()->get_subcommands([&](const CLI::App* sub) { return sub->get_name() == arg; });
    if (!subcommands.empty()) chain.push_back(subcommands.front());
  }
  return chain;
}

std::vector<std::string> LongOptionNames(const std::vector<const CLI::App*>& chain) {
  std::vector<std::string> names;
  for (const CLI::App* command : chain) {
    for (const CLI::Option* option : command->get_options()) {
      for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
    }
  }
  return names;
}

std::vector<std::string> SubcommandNames(const CLI::App& command) {
  std::vector<std::string> names;
  for (const CLI::App* sub : command.get_subcommands([](const CLI::App*) { return true; })) {
    names.push_back(sub->get_name());
  }
  return names;
}

// The first argument that is neither an option nor an option's value: with no
// subcommand matched, a misspelt command ("qcar fitt").
std::string FirstWord(const CLI::App& app, const std::vector<std::string>& args) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.empty()) continue;
    if (arg[0] != '-') return arg;
    if (arg.find('=') != std::string::npos) continue;
    const CLI::Option* option = app.get_option_no_throw(arg);
    if (option != nullptr && option->get_type_size() > 0) ++i;  // its value
  }
  return "";
}

std::string CommandName(const std::vector<const CLI::App*>& chain) {
  std::string name = "qcar";
  for (std::size_t i = 1; i < chain.size(); ++i) name += " " + chain[i]->get_name();
  return name;
}

// CLI11's "--x: Value bad not in range" texts start with the option; the
// rest is kept as CLI11 words it.
std::string Lowercase(std::string text) {
  if (!text.empty() && text[0] >= 'A' && text[0] <= 'Z' && (text.size() < 2 || !(text[1] >= 'A' && text[1] <= 'Z'))) {
    text[0] = static_cast<char>(text[0] - 'A' + 'a');
  }
  return text;
}

}  // namespace

CLI::Validator OneOf(std::vector<std::string> choices) {
  const std::string description = "{" + JoinChoices(choices) + "}";
  return CLI::Validator(
      [choices](std::string& value) -> std::string {
        if (std::find(choices.begin(), choices.end(), value) != choices.end()) return "";
        return "'" + value + "' is not one of " + JoinChoices(choices) + model::DidYouMean(value, choices);
      },
      description, "ONE_OF");
}

std::string UsageErrorMessage(const CLI::App& app, const CLI::ParseError& error, const std::vector<std::string>& args) {
  const std::vector<const CLI::App*> chain = CommandChain(app, args);
  const std::string command = CommandName(chain);
  const std::string help = "; run '" + command + " --help' for the options";
  if (dynamic_cast<const CLI::ExtrasError*>(&error) != nullptr) {
    const std::vector<std::string> known = LongOptionNames(chain);
    std::string unknown;
    for (const std::string& arg : args) {
      if (arg.rfind("--", 0) != 0 || arg == "--") continue;
      const std::string name = arg.substr(0, arg.find('='));
      if (std::find(known.begin(), known.end(), name) != known.end()) continue;
      unknown += (unknown.empty() ? "" : "; ") + ("unknown option '" + name + "'" + model::DidYouMean(name, known));
    }
    if (!unknown.empty()) return command + ": " + unknown + help;
  }
  if (chain.size() == 1) {
    if (const std::string word = FirstWord(app, args); !word.empty()) {
      return "unknown command '" + word + "'" + model::DidYouMean(word, SubcommandNames(app)) + " (commands: " +
             JoinChoices(SubcommandNames(app)) + ")" + help;
    }
    if (dynamic_cast<const CLI::RequiredError*>(&error) != nullptr) {
      return "give a command: " + JoinChoices(SubcommandNames(app)) + help;
    }
  }
  return command + ": " + Lowercase(error.what()) + help;
}

}  // namespace qcar::tools
