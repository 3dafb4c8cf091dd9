#include "service/cli/args.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

namespace boxdem::cli {

namespace {

// The shortest text that reads back as `v`, so that the help shows 0.25, not 0.250000.
std::string short_number(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s.precision(15);
  s << v;
  return s.str();
}

std::string range_text(double min, double max, bool integer) {
  const auto show = [integer](double v) {
    return integer ? std::to_string(static_cast<long long>(v)) : short_number(v);
  };
  // An integer's bound at its type's end (an int's 2147483647) is no limit a user means to meet.
  const bool low = !std::isinf(min) && (!integer || min > std::numeric_limits<int>::min());
  const bool high = !std::isinf(max) && (!integer || max < std::numeric_limits<int>::max());
  if (low && high) return "must be " + show(min) + " to " + show(max);
  if (low) return "must be at least " + show(min);
  if (high) return "must be at most " + show(max);
  return "";
}

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of
// neighbours ("--tabel" is one from "--table") each count one.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

const CLI::App* find_subcommand(const CLI::App& root, const std::string& name) {
  for (const CLI::App* sub : root.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->get_name() == name) return sub;
  }
  return nullptr;
}

}  // namespace

std::string CommandLine::convert_integer(const std::string& text, long long min, long long max,
                                         long long& out) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || std::isspace(static_cast<unsigned char>(text.front()))) {
    return "'" + text + "' is not an integer";
  }
  if (end != text.c_str() + text.size()) {
    // "1e6" is an integer too, written as a number.
    char* num_end = nullptr;
    const double d = std::strtod(text.c_str(), &num_end);
    if (num_end != text.c_str() + text.size() || !std::isfinite(d) || d != std::floor(d)) {
      return "'" + text + "' is not an integer";
    }
    if (d < static_cast<double>(min) || d > static_cast<double>(max)) {
      return text + " is out of range: " +
             range_text(static_cast<double>(min), static_cast<double>(max), true);
    }
    out = static_cast<long long>(d);
    return "";
  }
  if (errno == ERANGE || v < min || v > max) {
    return text + " is out of range: " +
           range_text(static_cast<double>(min), static_cast<double>(max), true);
  }
  out = v;
  return "";
}

std::string CommandLine::convert_number(const std::string& text, double min, double max,
                                        double& out) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() ||
      std::isspace(static_cast<unsigned char>(text.front())) || std::isnan(v)) {
    return "'" + text + "' is not a number";
  }
  if (v < min || v > max) return text + " is out of range: " + range_text(min, max, false);
  out = v;
  return "";
}

CLI::Option* CommandLine::add(const std::string& names, const std::string& help,
                              const std::string& type, const std::string& default_text,
                              std::function<std::string(const std::string&)> convert) {
  Pending& p = pending_.emplace_back();
  p.convert = std::move(convert);
  p.option = app_.add_option(names, p.text, help)->type_name(type)->default_str(default_text);
  return p.option;
}

CLI::Option* CommandLine::number(const std::string& names, double& target, double min, double max,
                                 const std::string& help) {
  return add(names, help, "NUMBER", short_number(target), [&target, min, max](const auto& text) {
    double v = 0;
    std::string bad = convert_number(text, min, max, v);
    if (bad.empty()) target = v;
    return bad;
  });
}

CLI::Option* CommandLine::threads(int& target, const std::string& zero_means) {
  return integer("--threads", target, 0, 1024, "OpenMP threads, 0-1024; 0: " + zero_means);
}

CLI::Option* CommandLine::text(const std::string& names, std::string& target,
                               const std::string& help, const std::string& default_text) {
  CLI::Option* o = app_.add_option(names, target, help);
  o->type_name(o->get_positional() ? "" : "TEXT");
  if (!default_text.empty()) o->default_str(default_text);
  return o;
}

CLI::Option* CommandLine::text(const std::string& names, std::vector<std::string>& target,
                               const std::string& help) {
  CLI::Option* o = app_.add_option(names, target, help);
  if (!o->get_positional()) o->type_name("TEXT")->allow_extra_args(false);
  return o;
}

CLI::Option* CommandLine::flag(const std::string& names, bool& target, const std::string& help) {
  return app_.add_flag(names, target, help);
}

CLI::Option* CommandLine::require(CLI::Option* option, const std::string& what) {
  required_.emplace_back(option, what);
  // Not CLI11's required(): it would stop the parse there, before the other errors are found.
  return option->description(option->get_description() + " (required)");
}

std::vector<std::string> CommandLine::errors() const {
  std::vector<std::string> out;
  const std::vector<std::string> known = option_names(app_);
  bool after_unknown_option = false;
  for (const std::string& extra : app_.remaining()) {
    const bool option = extra.size() > 1 && extra[0] == '-';
    // A word after an unknown option is most likely its value: one mistake, said once.
    const bool its_value = !option && after_unknown_option;
    after_unknown_option = option && extra.find('=') == std::string::npos;
    if (its_value) continue;
    if (option) {
      const std::string name = extra.substr(0, extra.find('='));
      const std::string near = closest(name, known);
      out.push_back("unknown option " + name +
                    (near.empty() ? std::string() : " (did you mean " + near + "?)"));
    } else {
      out.push_back("unexpected argument '" + extra + "'");
    }
  }
  for (const Pending& p : pending_) {
    if (p.option->count() == 0) continue;
    const std::string bad = p.convert(p.text);
    if (!bad.empty()) out.push_back(p.option->get_name() + ": " + bad);
  }
  for (const auto& [option, what] : required_) {
    if (option->count() == 0) out.push_back(what + " is required");
  }
  return out;
}

std::string closest(const std::string& typed, const std::vector<std::string>& candidates) {
  // Within a third of the name (two edits at least): "--thread", "--tabel", "sreve" are found,
  // "--port" is not offered for "--data".
  const std::size_t limit = std::max<std::size_t>(2, typed.size() / 3);
  std::string best;
  std::size_t best_distance = limit + 1;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(typed, c);
    if (d < best_distance && d < std::max(typed.size(), c.size())) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

std::vector<std::string> join_option_values(const CLI::App& root, std::vector<std::string> args) {
  const CLI::App* app = &root;
  std::vector<std::string> out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--") {  // the rest is positional
      out.insert(out.end(), args.begin() + static_cast<std::ptrdiff_t>(i), args.end());
      break;
    }
    if (app == &root) {
      if (const CLI::App* sub = find_subcommand(root, a)) {
        app = sub;
        out.push_back(a);
        continue;
      }
    }
    const CLI::Option* takes_value = nullptr;
    if (a.size() > 1 && a[0] == '-' && a.find('=') == std::string::npos && i + 1 < args.size() &&
        !args[i + 1].empty()) {
      for (const CLI::Option* o : app->get_options()) {
        if (o->get_expected_max() == 0) continue;  // a flag
        const std::string bare = a.substr(a[1] == '-' ? 2 : 1);
        const auto& names = a[1] == '-' ? o->get_lnames() : o->get_snames();
        if (std::find(names.begin(), names.end(), bare) != names.end()) takes_value = o;
      }
    }
    if (!takes_value) {
      out.push_back(a);
    } else if (a[1] == '-') {
      out.push_back(a + "=" + args[++i]);
    } else {
      out.push_back(a + args[++i]);  // "-oVALUE", CLI11's form of a short option's value
    }
  }
  return out;
}

void configure(CLI::App& app) {
  app.allow_extras();
  // An option given twice takes its last value, as with the parsers before: a systemd unit's
  // $BOXDEM_WORKER_ARGS may override the --data written before it.
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.get_formatter()->column_width(36);
  app.get_formatter()->label("TEXT", "TEXT");
}

}  // namespace boxdem::cli
