// `boxdem summary` and `boxdem plot`: a run's results read by a person, in a terminal or as
// figures, without writing code.
#include <spawn.h>
#include <sys/wait.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "service/cli/commands.hpp"
#include "service/cli/read_input.hpp"
#include "service/report/cycle_table.hpp"
#include "service/report/result_figures.hpp"
#include "solver/run.hpp"

extern char** environ;

namespace boxdem::cli {

namespace {

void summary_usage(std::ostream& os) {
  os << "usage: boxdem summary [--json | --table | --csv] FILE\n"
        "Prints a run's summary. FILE is a results file (.h5), a summary JSON file (what\n"
        "GET /v1/jobs/{id}/summary returns), or - for a summary JSON on standard input.\n"
        "  --json   the summary as JSON (default)\n"
        "  --table  one row a cycle for a terminal, then validity and warnings\n"
        "  --csv    every per-cycle quantity, one row a cycle\n";
}

void plot_usage(std::ostream& os) {
  os << "usage: boxdem plot FILE.h5 [FILE.h5 ...] -o DIR [--label NAME ...] [--png]\n"
        "Draws the paper's figures as SVG into DIR (created if missing), with an index.html\n"
        "that shows them all. FILE is a box-test results file or a pad-test file (Fig. 8).\n"
        "Several files are drawn side by side: one line per run.\n"
        "  --label NAME  legend name of the files, in order (default: each file's stem)\n"
        "  --png         also write PNGs, with rsvg-convert (Debian package librsvg2-bin)\n";
}

nlohmann::json load_summary(const std::string& path) {
  if (path == "-" || std::filesystem::path(path).extension() == ".json") {
    nlohmann::json j = nlohmann::json::parse(read_all(path));
    if (!j.is_object() || !j.contains("cycles")) {
      throw std::runtime_error("not a summary: no \"cycles\" member");
    }
    return j;
  }
  return read_summary(path);
}

// Runs rsvg-convert on one file; no shell, so a file name is never interpreted.
bool to_png(const std::filesystem::path& svg, const std::filesystem::path& png) {
  const std::string in = svg.string(), out = png.string();
  std::vector<std::string> args = {"rsvg-convert", "-f", "png", "-o", out, in};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, "rsvg-convert", nullptr, nullptr, argv.data(), environ) != 0) {
    return false;
  }
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

std::string html_escape(const std::string& s) {
  return report::xml_escape(s);
}

}  // namespace

int cmd_summary(int argc, char** argv) {
  std::string format = "json", file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      summary_usage(std::cout);
      return 0;
    } else if (a == "--json" || a == "--table" || a == "--csv") {
      format = a.substr(2);
    } else if (a.size() > 1 && a[0] == '-') {
      std::cerr << "boxdem summary: unknown option '" << a << "'\n";
      summary_usage(std::cerr);
      return 2;
    } else if (file.empty()) {
      file = a;
    } else {
      std::cerr << "boxdem summary: one FILE only (got '" << file << "' and '" << a << "')\n";
      return 2;
    }
  }
  if (file.empty()) {
    summary_usage(std::cerr);
    return 2;
  }
  try {
    const nlohmann::json s = load_summary(file);
    if (format == "table") {
      std::cout << report::cycle_table(s);
    } else if (format == "csv") {
      std::cout << report::cycle_csv(s);
    } else {
      std::cout << s.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "boxdem: cannot read a summary from " << file << ": " << e.what() << "\n";
    return 1;
  }
}

int cmd_plot(int argc, char** argv) {
  std::vector<std::string> files, labels;
  std::string out_dir;
  bool png = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      plot_usage(std::cout);
      return 0;
    } else if (a == "-o" || a == "--output" || a == "--label") {
      if (i + 1 >= argc) {
        std::cerr << "boxdem plot: " << a << " needs a value\n";
        return 2;
      }
      (a == "--label" ? labels.emplace_back(argv[++i]) : out_dir = argv[++i]);
    } else if (a == "--png") {
      png = true;
    } else if (a.size() > 1 && a[0] == '-') {
      std::cerr << "boxdem plot: unknown option '" << a << "'\n";
      plot_usage(std::cerr);
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty() || out_dir.empty()) {
    std::cerr << "boxdem plot: " << (files.empty() ? "no FILE given" : "-o DIR is required")
              << "\n";
    plot_usage(std::cerr);
    return 2;
  }
  if (!labels.empty() && labels.size() != files.size()) {
    std::cerr << "boxdem plot: " << labels.size() << " --label for " << files.size()
              << " files; give one for each file or none\n";
    return 2;
  }
  std::vector<report::RunData> runs;
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      runs.push_back(report::read_run(files[i], labels.empty() ? "" : labels[i]));
    } catch (const std::exception& e) {
      std::cerr << "boxdem plot: cannot read " << files[i] << ": " << e.what() << "\n";
      return 1;
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << "boxdem plot: cannot create " << out_dir << ": " << ec.message() << "\n";
    return 1;
  }
  const std::vector<report::Figure> figs = report::run_figures(runs);
  std::string index =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>boxdem figures</title>"
      "</head><body>\n";
  int png_failed = 0;
  for (const report::Figure& fig : figs) {
    const std::filesystem::path svg = std::filesystem::path(out_dir) / (fig.id + ".svg");
    std::ofstream(svg, std::ios::binary) << report::render_svg(fig);
    std::cout << svg.string() << "\n";
    if (png) {
      const std::filesystem::path p = std::filesystem::path(out_dir) / (fig.id + ".png");
      if (to_png(svg, p)) {
        std::cout << p.string() << "\n";
      } else {
        ++png_failed;
      }
    }
    index += "<p><img src=\"" + html_escape(fig.id) + ".svg\" alt=\"" + html_escape(fig.title) +
             "\"></p>\n";
  }
  index += "</body></html>\n";
  std::ofstream(std::filesystem::path(out_dir) / "index.html", std::ios::binary) << index;
  if (png_failed > 0) {
    std::cerr << "boxdem plot: " << png_failed
              << " PNG(s) not written: rsvg-convert failed or is missing (apt-get install "
                 "librsvg2-bin); the SVGs are complete\n";
    return 1;
  }
  return 0;
}

}  // namespace boxdem::cli
