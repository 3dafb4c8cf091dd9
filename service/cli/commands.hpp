// The `boxdem` commands. Each make_* binds its options to `app` (its CLI11 subcommand, made and
// named by main.cpp) and returns the command, which runs once the whole line is parsed and its
// errors() are empty; run() returns the process exit code.
#pragma once
#include <memory>

#include "service/cli/args.hpp"

namespace boxdem::cli {
std::unique_ptr<Command> make_run(CLI::App& app);       // solver_commands.cpp: a box test
std::unique_ptr<Command> make_summary(CLI::App& app);   // report_commands.cpp: a run's summary
std::unique_ptr<Command> make_plot(CLI::App& app);      // report_commands.cpp: SVG/PNG figures
std::unique_ptr<Command> make_prepare(CLI::App& app);   // prepare_commands.cpp: a ballast bed
std::unique_ptr<Command> make_pad_test(CLI::App& app);  // pad_commands.cpp: the 1-D pad test
std::unique_ptr<Command> make_scene(CLI::App& app);     // scene_commands.cpp: a generic scene
std::unique_ptr<Command> make_serve(CLI::App& app);     // service_commands.cpp: the HTTP service
std::unique_ptr<Command> make_worker(CLI::App& app);    // service_commands.cpp: a job worker
}  // namespace boxdem::cli
