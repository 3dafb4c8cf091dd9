// The command line's messages on stderr, one line each as "boxdem COMMAND: [warning: |error:
// ]TEXT", so that a warning or an error stands out of a worker's or a server's log.
// BOXDEM_LOG_LEVEL (error, warning or info, the default) hides the levels below it; progress lines
// are not log lines and follow --quiet.
#pragma once
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>

namespace boxdem::cli {

enum class LogLevel { kError = 0, kWarning = 1, kInfo = 2 };

class Log {
 public:
  // `who`: "boxdem run", "boxdem serve", ...
  explicit Log(std::string who) : prefix_(std::move(who) + ": "), shown_(level_from_env()) {}

  template <class... Parts>
  void error(const Parts&... parts) const {
    write(LogLevel::kError, "error: ", parts...);
  }
  template <class... Parts>
  void warning(const Parts&... parts) const {
    write(LogLevel::kWarning, "warning: ", parts...);
  }
  template <class... Parts>
  void info(const Parts&... parts) const {
    write(LogLevel::kInfo, "", parts...);
  }

 private:
  static LogLevel level_from_env() {
    const char* v = std::getenv("BOXDEM_LOG_LEVEL");
    const std::string level = v ? v : "";
    if (level == "error") return LogLevel::kError;
    if (level == "warning") return LogLevel::kWarning;
    return LogLevel::kInfo;
  }

  template <class... Parts>
  void write(LogLevel level, const char* tag, const Parts&... parts) const {
    if (level > shown_) return;
    std::ostringstream line;
    line << prefix_ << tag;
    (line << ... << parts);
    line << '\n';
    // One write, flushed: lines from the server's threads do not interleave, and a line is out
    // before a crash or a SIGKILL.
    std::cerr << line.str() << std::flush;
  }

  std::string prefix_;
  LogLevel shown_;
};

}  // namespace boxdem::cli
