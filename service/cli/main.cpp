// The `boxdem` command line: git-style subcommands over the solver and the service, parsed in
// one CLI11 tree (args.hpp). Exit codes: 0 done (and --help, --version), 2 a usage error, others
// as each command says.
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "service/cli/args.hpp"
#include "service/cli/commands.hpp"
#include "service/cli/log.hpp"
#include "solver/core/version.hpp"

namespace {

using boxdem::cli::Command;

struct Entry {
  const char* name;
  const char* help;
  std::unique_ptr<Command> (*make)(CLI::App&);
};

constexpr Entry kCommands[] = {
    {"run", "run a box test: boxdem run SPEC.json -o OUT.h5 [--resume]", boxdem::cli::make_run},
    {"summary", "a results file's summary: JSON, or --table / --csv per cycle",
     boxdem::cli::make_summary},
    {"plot", "the paper's figures of runs: boxdem plot RUN.h5... -o DIR", boxdem::cli::make_plot},
    {"prepare", "prepare a ballast bed: boxdem prepare SPEC.json -o sample.h5",
     boxdem::cli::make_prepare},
    {"pad-test", "the pad's 1-D compression/tension test", boxdem::cli::make_pad_test},
    {"scene", "run a generic scene: boxdem scene SCENE.json", boxdem::cli::make_scene},
    {"serve", "start the HTTP job service", boxdem::cli::make_serve},
    {"worker", "start a worker that runs queued jobs", boxdem::cli::make_worker},
};

int usage_errors(const std::string& who, const std::vector<std::string>& errors) {
  const boxdem::cli::Log log(who);
  for (const std::string& e : errors) log.error(e);
  log.info(who, " --help lists the options");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App root("A DEM solver for the railway-ballast box test, and its HTTP job service.",
                "boxdem");
  boxdem::cli::configure(root);
  root.set_version_flag("--version", "boxdem " + boxdem::version_string(), "print the version");
  root.require_subcommand(0, 1);
  root.footer("boxdem COMMAND --help lists a command's options.");
  std::vector<std::pair<const CLI::App*, std::unique_ptr<Command>>> commands;
  std::vector<std::string> names;
  for (const Entry& e : kCommands) {
    CLI::App* sub = root.add_subcommand(e.name, e.help);
    boxdem::cli::configure(*sub);
    commands.emplace_back(sub, e.make(*sub));
    names.emplace_back(e.name);
  }

  std::vector<std::string> args(argv + 1, argv + argc);
  // `boxdem help [COMMAND]`, as git answers it.
  if (!args.empty() && args[0] == "help") {
    args.erase(args.begin());
    args.resize(std::min<std::size_t>(args.size(), 1));
    args.push_back("--help");
  }
  args = boxdem::cli::join_option_values(root, std::move(args));
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 pops from the back
  try {
    root.parse(reversed);
  } catch (const CLI::Success& e) {  // --help, --version
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    const auto chosen = root.get_subcommands();
    return usage_errors(chosen.empty() ? "boxdem" : "boxdem " + chosen.front()->get_name(),
                        {e.what()});
  }

  std::vector<std::string> errors;
  for (const std::string& extra : root.remaining()) {
    const bool option = extra.size() > 1 && extra[0] == '-';
    const std::string near =
        boxdem::cli::closest(option ? extra.substr(0, extra.find('=')) : extra,
                             option ? std::vector<std::string>{"--help", "--version"} : names);
    const std::string quote = option ? "" : "'";
    errors.push_back((option ? "unknown option " : "unknown command ") + quote + extra + quote +
                     (near.empty() ? "" : " (did you mean " + quote + near + quote + "?)"));
    if (!option) break;  // what follows belongs to the misspelt command
  }
  const auto chosen = root.get_subcommands();
  if (chosen.empty()) {
    if (errors.empty()) {
      std::cerr << root.help();
      return 2;
    }
    return usage_errors("boxdem", errors);
  }
  for (auto& [app, command] : commands) {
    if (app != chosen.front()) continue;
    for (std::string& e : command->errors()) errors.push_back(std::move(e));
    if (!errors.empty()) return usage_errors("boxdem " + app->get_name(), errors);
    return command->run();
  }
  return 2;  // not reached: every subcommand has its command
}
