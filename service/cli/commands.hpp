// Subcommands of the `boxdem` command line. Each takes the arguments after the command name
// (argv[0] is the command) and returns the process exit code.
#pragma once

namespace boxdem::cli {
int cmd_run(int argc, char** argv);       // solver_commands.cpp: a box test
int cmd_summary(int argc, char** argv);   // report_commands.cpp: a results file's summary
int cmd_plot(int argc, char** argv);      // report_commands.cpp: SVG/PNG figures of runs
int cmd_prepare(int argc, char** argv);   // prepare_commands.cpp: a ballast bed
int cmd_pad_test(int argc, char** argv);  // pad_commands.cpp: the 1-D pad test
int cmd_scene(int argc, char** argv);     // scene_commands.cpp: a generic scene
}  // namespace boxdem::cli
