// `boxdem summary` and `boxdem plot`: a run's results read by a person, in a terminal or as
// figures, without writing code.
#include <spawn.h>
#include <sys/wait.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "service/cli/commands.hpp"
#include "service/cli/log.hpp"
#include "service/cli/read_input.hpp"
#include "service/report/cycle_table.hpp"
#include "service/report/result_figures.hpp"
#include "solver/run.hpp"

extern char** environ;

namespace boxdem::cli {

namespace {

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

class SummaryCommand : public Command {
 public:
  explicit SummaryCommand(CLI::App& app) : Command(app) {
    app.footer(
        "FILE is a results file (.h5), a summary JSON file (what GET /v1/jobs/{id}/summary\n"
        "returns), or - for a summary JSON on standard input.");
    args_.require(args_.text("FILE", file, "the results file or summary"), "FILE");
    CLI::Option* json = args_.flag("--json", as_json, "the summary as JSON (the default)");
    CLI::Option* table =
        args_.flag("--table", table_, "one row a cycle for a terminal, then validity and warnings");
    CLI::Option* csv = args_.flag("--csv", csv_, "every per-cycle quantity, one row a cycle");
    json->excludes(table)->excludes(csv);
    table->excludes(csv);
  }

  int run() override;

 private:
  std::string file;
  bool as_json = false, table_ = false, csv_ = false;
};

int SummaryCommand::run() {
  try {
    const nlohmann::json s = load_summary(file);
    if (table_) {
      std::cout << report::cycle_table(s);
    } else if (csv_) {
      std::cout << report::cycle_csv(s);
    } else {
      std::cout << s.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    Log("boxdem summary").error("cannot read a summary from ", file, ": ", e.what());
    return 1;
  }
}

class PlotCommand : public Command {
 public:
  explicit PlotCommand(CLI::App& app) : Command(app) {
    app.footer(
        "Draws the paper's figures as SVG into DIR (created if missing), with an index.html that\n"
        "shows them all. FILE is a box-test results file or a pad-test file (Fig. 8). Several\n"
        "files are drawn side by side: one line per run.");
    args_.text("FILE", files, "results files (.h5), one or more; required");
    args_.text("-o,--output", out_dir, "the folder of the figures; required");
    args_.text("--label", labels,
               "legend name of the files, once for each, in order (default: each file's stem)");
    args_.flag("--png", png, "also write PNGs, with rsvg-convert (Debian package librsvg2-bin)");
  }

  std::vector<std::string> errors() const override {
    std::vector<std::string> e = args_.errors();
    if (files.empty()) e.push_back("no FILE given");
    if (out_dir.empty()) e.push_back("-o DIR is required");
    if (!labels.empty() && labels.size() != files.size()) {
      e.push_back(std::to_string(labels.size()) + " --label for " + std::to_string(files.size()) +
                  " files; give one for each file or none");
    }
    return e;
  }

  int run() override;

 private:
  std::vector<std::string> files, labels;
  std::string out_dir;
  bool png = false;
};

int PlotCommand::run() {
  const Log log("boxdem plot");
  std::vector<report::RunData> runs;
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      runs.push_back(report::read_run(files[i], labels.empty() ? "" : labels[i]));
    } catch (const std::exception& e) {
      log.error("cannot read ", files[i], ": ", e.what());
      return 1;
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    log.error("cannot create ", out_dir, ": ", ec.message());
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
    index += "<p><img src=\"" + report::xml_escape(fig.id) + ".svg\" alt=\"" +
             report::xml_escape(fig.title) + "\"></p>\n";
  }
  index += "</body></html>\n";
  std::ofstream(std::filesystem::path(out_dir) / "index.html", std::ios::binary) << index;
  if (png_failed > 0) {
    log.error(png_failed,
              " PNG(s) not written: rsvg-convert failed or is missing (apt-get install "
              "librsvg2-bin); the SVGs are complete");
    return 1;
  }
  return 0;
}

}  // namespace

std::unique_ptr<Command> make_summary(CLI::App& app) {
  return std::make_unique<SummaryCommand>(app);
}

std::unique_ptr<Command> make_plot(CLI::App& app) {
  return std::make_unique<PlotCommand>(app);
}

}  // namespace boxdem::cli
