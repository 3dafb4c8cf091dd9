// The `boxdem` command line: git-style subcommands over the solver and the service.
#include <cstring>
#include <iostream>
#include <string>

#include "service/cli/commands.hpp"
#include "service/cli/service_commands.hpp"
#include "solver/core/version.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

constexpr Command kCommands[] = {
    {"run", boxdem::cli::cmd_run, "run a box test: boxdem run SPEC.json -o OUT.h5 [--resume]"},
    {"summary", boxdem::cli::cmd_summary,
     "a results file's summary: JSON, or --table / --csv per cycle"},
    {"plot", boxdem::cli::cmd_plot, "the paper's figures of runs: boxdem plot RUN.h5... -o DIR"},
    {"prepare", boxdem::cli::cmd_prepare,
     "prepare a ballast bed: boxdem prepare SPEC.json -o sample.h5"},
    {"pad-test", boxdem::cli::cmd_pad_test, "the pad's 1-D compression/tension test"},
    {"scene", boxdem::cli::cmd_scene, "run a generic scene: boxdem scene SCENE.json"},
    {"serve", boxdem::cli::cmd_serve, "start the HTTP job service"},
    {"worker", boxdem::cli::cmd_worker, "start a worker that runs queued jobs"},
};

void usage(std::ostream& os) {
  os << "usage: boxdem <command> [args]   (boxdem <command> --help for details)\n\ncommands:\n";
  for (const auto& c : kCommands)
    os << "  " << c.name << std::string(10 - std::strlen(c.name), ' ') << c.help << "\n";
  os << "  --version print the version\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(std::cerr);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "--version") {
    std::cout << "boxdem " << boxdem::version_string() << "\n";
    return 0;
  }
  if (cmd == "--help" || cmd == "help") {
    usage(std::cout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (cmd == c.name) return c.run(argc - 1, argv + 1);
  }
  std::cerr << "boxdem: unknown command '" << cmd << "'\n";
  usage(std::cerr);
  return 2;
}
