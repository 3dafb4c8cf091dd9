// The `boxdem` command line as a user meets it: --help everywhere, precise value errors, every
// error at once, "did you mean", and a spec's schema violations all listed. Runs the binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct CliRun {
  int code = -1;
  std::string out;
};

std::string quoted(const std::string& arg) {
  // Appended piecewise here and below: GCC 12 warns (-Wrestrict, falsely) on `" " + q`.
  std::string q(1, '\'');
  for (char c : arg) {
    if (c == '\'') {
      q.append("'\\''");
    } else {
      q.push_back(c);
    }
  }
  q.push_back('\'');
  return q;
}

// `boxdem ARGS...`; `streams` picks what is captured ("2>&1": both, "2>/dev/null": stdout);
// `env` ("NAME=VALUE ") is set for the command.
CliRun boxdem(const std::vector<std::string>& args, const std::string& streams = "2>&1",
              const std::string& env = "") {
  std::string cmd = env;
  cmd.append(quoted(BOXDEM_BINARY));
  for (const auto& a : args) cmd.append(" ").append(quoted(a));
  cmd.append(" ").append(streams).append(" </dev/null");
  CliRun r;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) r.out.append(buf, n);
  const int status = ::pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

bool has(const CliRun& r, const std::string& text) {
  return r.out.find(text) != std::string::npos;
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "boxdem_cli_test";
  fs::create_directories(dir);
  return dir / name;
}

}  // namespace

// Each command's help goes to stdout, exits 0, and names the options the tests, deploy/ and
// tools/ use (a sample of each command's, with their defaults where they have one).
TEST(Cli, HelpOnEveryCommandExitsZeroAndNamesItsOptions) {
  const std::map<std::string, std::vector<std::string>> options = {
      {"run",
       {"SPEC", "-o,--output", "--checkpoint", "--resume", "--threads INT=0", "--sample",
        "--pad-cache", "--quiet"}},
      {"summary", {"FILE", "--json", "--table", "--csv"}},
      {"plot", {"FILE", "-o,--output", "--label", "--png"}},
      {"prepare", {"SPEC", "-o,--output", "--checkpoint", "--resume", "--threads", "--quiet"}},
      {"pad-test", {"SPEC", "-o,--output", "--ballast-study"}},
      {"scene", {"SCENE", "-o,--output", "--threads", "--check"}},
      {"serve",
       {"--port INT=8080", "--data TEXT=boxdem-data", "--db", "--bind TEXT=127.0.0.1",
        "--token-file", "--http-threads INT=64", "--max-body-bytes", "--executor", "--sbatch-args",
        "--shape-folder", "--max-job-cost", "--header-timeout-s", "--remote-lease-s",
        "--max-waiting-connections"}},
      {"worker",
       {"--data", "--db", "--threads", "--lease-s NUMBER=30", "--heartbeat-s",
        "--checkpoint-interval-s", "--exit-when-idle", "--one", "--attempt", "--server",
        "--token-file"}},
  };
  for (const auto& [command, names] : options) {
    for (const char* flag : {"--help", "-h"}) {
      const CliRun r = boxdem({command, flag}, "2>/dev/null");
      EXPECT_EQ(r.code, 0) << command << " " << flag << "\n" << r.out;
      for (const auto& n : names)
        EXPECT_TRUE(has(r, n)) << command << " lacks " << n << "\n" << r.out;
    }
    const CliRun via_help = boxdem({"help", command}, "2>/dev/null");
    EXPECT_EQ(via_help.code, 0);
    EXPECT_TRUE(has(via_help, "Usage: boxdem " + command)) << via_help.out;
  }
  for (const char* flag : {"-h", "--help", "help"}) {
    const CliRun top = boxdem({flag}, "2>/dev/null");
    EXPECT_EQ(top.code, 0) << flag;
    for (const auto& [command, names] : options) EXPECT_TRUE(has(top, command)) << top.out;
  }
  const CliRun version = boxdem({"--version"}, "2>/dev/null");
  EXPECT_EQ(version.code, 0);
  EXPECT_EQ(version.out.rfind("boxdem ", 0), 0u) << version.out;
  const CliRun none = boxdem({});
  EXPECT_EQ(none.code, 2);
  EXPECT_TRUE(has(none, "run")) << none.out;
}

// One rule for --threads everywhere, and a value that is not a number is named as such.
TEST(Cli, ThreadsValueErrorsNameTheValue) {
  for (const char* command : {"run", "prepare", "scene", "worker"}) {
    const CliRun abc = boxdem({command, "x.json", "-o", "y.h5", "--threads", "abc"});
    EXPECT_EQ(abc.code, 2) << command;
    EXPECT_TRUE(has(abc, "--threads: 'abc' is not an integer")) << command << "\n" << abc.out;
    const CliRun negative = boxdem({command, "--threads", "-1"});
    EXPECT_EQ(negative.code, 2);
    EXPECT_TRUE(has(negative, "--threads: -1 is out of range: must be 0 to 1024")) << negative.out;
  }
  const CliRun half = boxdem({"worker", "--lease-s", "2.5x"});
  EXPECT_TRUE(has(half, "--lease-s: '2.5x' is not a number")) << half.out;
}

TEST(Cli, UnknownOptionSuggestsTheCloseOne) {
  const CliRun r = boxdem({"run", "x.json", "-o", "y.h5", "--thread", "2"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(has(r, "unknown option --thread (did you mean --threads?)")) << r.out;
  EXPECT_FALSE(has(r, "unexpected argument '2'")) << r.out;  // the unknown option's value
  const CliRun s = boxdem({"summary", "--tabel", "x.json"});
  EXPECT_EQ(s.code, 2);
  EXPECT_TRUE(has(s, "did you mean --table?")) << s.out;
  const CliRun far = boxdem({"serve", "--frobnicate"});
  EXPECT_EQ(far.code, 2);
  EXPECT_TRUE(has(far, "unknown option --frobnicate")) << far.out;
  EXPECT_FALSE(has(far, "did you mean")) << far.out;
}

TEST(Cli, UnknownCommandSuggestsTheCloseOne) {
  const CliRun r = boxdem({"sreve", "--port", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(has(r, "unknown command 'sreve' (did you mean 'serve'?)")) << r.out;
  const CliRun pad = boxdem({"padtest", "x.json"});
  EXPECT_TRUE(has(pad, "did you mean 'pad-test'?")) << pad.out;
}

// Every mistake of a line in one answer, and values that start with '-' stay values.
TEST(Cli, EveryErrorOfTheLineAtOnce) {
  const CliRun r = boxdem({"serve", "--port", "99999", "--max-job-cost", "x", "--executor", "slrm",
                           "--sbatch-args", "--partition=a --time=1", "--http-threads", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(has(r, "--port: 99999 is out of range: must be 0 to 65535")) << r.out;
  EXPECT_TRUE(has(r, "--max-job-cost: 'x' is not a number")) << r.out;
  EXPECT_TRUE(has(r, "--executor: 'slrm' is neither local nor slurm")) << r.out;
  EXPECT_TRUE(has(r, "--http-threads: 0 is out of range: must be 1 to 1024")) << r.out;
  EXPECT_FALSE(has(r, "sbatch")) << r.out;
  // Given twice, an option takes its last value (a unit's extra arguments override its own).
  const CliRun twice = boxdem({"worker", "--lease-s", "1", "--lease-s", "0.1"});
  EXPECT_TRUE(has(twice, "--lease-s: 0.1 is out of range: must be at least 0.5")) << twice.out;
  const CliRun run = boxdem({"run", "--quiet"});
  EXPECT_TRUE(has(run, "SPEC is required")) << run.out;
  EXPECT_TRUE(has(run, "-o OUT.h5 is required")) << run.out;
}

// The command line lists a spec's schema violations as the API does, each with its pointer.
TEST(Cli, SpecWithTwoErrorsListsBoth) {
  const fs::path spec = scratch("two_errors.json");
  std::ofstream(spec) << R"({"preset": "tiny", "seed": -3, "cycels": 2})";
  for (const char* command : {"run", "prepare"}) {
    const CliRun r = boxdem({command, spec.string(), "-o", scratch("out.h5").string()});
    EXPECT_EQ(r.code, 2) << command << "\n" << r.out;
    EXPECT_TRUE(has(r, spec.string() + ": /seed: ")) << r.out;
    EXPECT_TRUE(has(r, spec.string() + ": /cycels: ")) << r.out;
    EXPECT_TRUE(has(r, "2 errors in " + spec.string())) << r.out;
    EXPECT_TRUE(has(r, "(did you mean \"cycles\"?)")) << r.out;
  }
  const fs::path pad = scratch("pad_two_errors.json");
  std::ofstream(pad) << R"({"pad": "soft", "max_stress_Pa": -1, "bogus": true})";
  const CliRun p = boxdem({"pad-test", pad.string()});
  EXPECT_EQ(p.code, 2) << p.out;
  EXPECT_TRUE(has(p, "/max_stress_Pa: ")) << p.out;
  EXPECT_TRUE(has(p, "/bogus: ")) << p.out;
}

// Messages carry their level; BOXDEM_LOG_LEVEL hides the levels below the one it names.
TEST(Cli, LogLinesCarryTheirLevel) {
  const fs::path spec = scratch("two_errors_log.json");
  std::ofstream(spec) << R"({"seed": -3, "cycels": 2})";
  const CliRun all = boxdem({"run", spec.string(), "-o", scratch("o.h5").string()});
  EXPECT_TRUE(has(all, "boxdem run: error: " + spec.string() + ": /seed: ")) << all.out;
  EXPECT_TRUE(has(all, "boxdem run: 2 errors in ")) << all.out;
  const CliRun errors_only = boxdem({"run", spec.string(), "-o", scratch("o.h5").string()}, "2>&1",
                                    "BOXDEM_LOG_LEVEL=error ");
  EXPECT_EQ(errors_only.code, 2);
  EXPECT_TRUE(has(errors_only, "/cycels: ")) << errors_only.out;
  EXPECT_FALSE(has(errors_only, "2 errors in")) << errors_only.out;
}
