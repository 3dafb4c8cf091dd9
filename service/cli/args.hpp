// The command line's one argument parser: CLI11 splits the line, finds options, subcommands and
// positionals, and writes the help; this layer converts and range-checks the numbers after the
// whole line is read, so that every mistake is reported at once (CLI11 stops at the first), and
// suggests the closest name for an unknown option or command (CLI11 does not).
#pragma once
#include <CLI/CLI.hpp>
#include <algorithm>
#include <deque>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace boxdem::cli {

// One command's options. Numbers are taken as text by CLI11; errors() converts each one given
// into its target (an absent option leaves its target at the default) and reports the rest.
class CommandLine {
 public:
  explicit CommandLine(CLI::App& app) : app_(app) {}
  CommandLine(const CommandLine&) = delete;
  CommandLine& operator=(const CommandLine&) = delete;

  CLI::App& app() { return app_; }
  const CLI::App& app() const { return app_; }

  // An integer option in [min, max]; the help shows `target`'s value as the default.
  template <class Int>
  CLI::Option* integer(const std::string& names, Int& target, long long min, long long max,
                       const std::string& help) {
    if constexpr (std::is_signed_v<Int> || sizeof(Int) < sizeof(long long)) {
      max = std::min<long long>(max, std::numeric_limits<Int>::max());
    }
    return add(names, help, "INT", std::to_string(target), [&target, min, max](const auto& text) {
      long long v = 0;
      std::string bad = convert_integer(text, min, max, v);
      if (bad.empty()) target = static_cast<Int>(v);
      return bad;
    });
  }

  // A number option in [min, max] (a bound of +-infinity is no bound).
  CLI::Option* number(const std::string& names, double& target, double min, double max,
                      const std::string& help);

  // `--threads N`, the same rule for every command: 0 leaves the choice to `zero_means`.
  CLI::Option* threads(int& target, const std::string& zero_means);

  // A text option or positional, taken as given; `default_text` is what the help shows.
  CLI::Option* text(const std::string& names, std::string& target, const std::string& help,
                    const std::string& default_text = "");

  // A repeatable text option (one value each time it is given) or a positional of one or more.
  CLI::Option* text(const std::string& names, std::vector<std::string>& target,
                    const std::string& help);

  CLI::Option* flag(const std::string& names, bool& target, const std::string& help);

  // Marks `option` (often a positional) as one the command needs; errors() then says
  // "WHAT is required" when it is absent, with the other errors rather than before them.
  CLI::Option* require(CLI::Option* option, const std::string& what);

  // Every problem of the parsed line: unknown options and extra arguments (with the closest
  // option's name), then each number that does not convert or is out of range. Empty when fine.
  std::vector<std::string> errors() const;

  // The conversions errors() applies: "" with `out` set, or what is wrong with `text`.
  static std::string convert_integer(const std::string& text, long long min, long long max,
                                     long long& out);
  static std::string convert_number(const std::string& text, double min, double max, double& out);

 private:
  struct Pending {
    CLI::Option* option = nullptr;
    std::string text;
    std::function<std::string(const std::string&)> convert;
  };
  CLI::Option* add(const std::string& names, const std::string& help, const std::string& type,
                   const std::string& default_text,
                   std::function<std::string(const std::string&)> convert);

  CLI::App& app_;
  std::vector<std::pair<const CLI::Option*, std::string>> required_;
  std::deque<Pending> pending_;  // a deque: CLI11 holds the address of each `text`
};

// One `boxdem` command: its options, bound when it is made, and what runs it.
class Command {
 public:
  explicit Command(CLI::App& app) : args_(app) {}
  virtual ~Command() = default;
  Command(const Command&) = delete;
  Command& operator=(const Command&) = delete;

  // The parse's problems and the checks among options (one needs another, a count matches).
  virtual std::vector<std::string> errors() const { return args_.errors(); }
  virtual int run() = 0;

  CLI::App& app() { return args_.app(); }
  const CLI::App& app() const { return args_.app(); }

 protected:
  CommandLine args_;
};

// The closest of `candidates` to `typed` by edit distance (a swap of neighbours counts one), if it
// is close enough to be a likely typo; "" otherwise.
std::string closest(const std::string& typed, const std::vector<std::string>& candidates);

// Rewrites "--name VALUE" as "--name=VALUE" (and "-o VALUE" as "-oVALUE") for every option of
// `root` and of the command named in `args` that takes a value, so that a value that starts with
// '-' ("--sbatch-args '--partition=x'", "--max-job-cost -1") stays the option's value, as with the
// hand-written parsers before, and each occurrence takes one value.
std::vector<std::string> join_option_values(const CLI::App& root, std::vector<std::string> args);

// Applies the settings every `boxdem` command shares: help layout, unknown arguments kept for
// errors(), and an option given twice taking its last value.
void configure(CLI::App& app);

}  // namespace boxdem::cli
