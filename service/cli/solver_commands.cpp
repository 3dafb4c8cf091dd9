// `boxdem run`: the box test from the command line, with progress on the
// terminal, checkpoints (periodic and on SIGTERM/SIGINT) and --resume.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "service/cli/commands.hpp"
#include "solver/core/error.hpp"
#include "solver/run.hpp"

namespace boxdem::cli {

namespace {

// The one piece of process-wide state: a signal handler can only reach a global, and an atomic
// flag is the only thing it may safely touch.
std::atomic<bool> g_stop_requested{false};

extern "C" void on_stop_signal(int) {
  g_stop_requested.store(true);
}

void run_usage(std::ostream& os) {
  os << "usage: boxdem run SPEC.json -o OUT.h5 [--checkpoint FILE] [--resume] [--threads N]\n"
        "                [--sample SAMPLE.h5] [--pad-cache DIR|none] [--quiet]\n"
        "Runs a box test. Progress (phase, cycle, percent, ETA) goes to stderr, the summary JSON\n"
        "to stdout. SIGTERM or Ctrl-C writes a checkpoint (default OUT.h5.ckpt) and exits 3;\n"
        "--resume continues from it with bit-identical results.\n"
        "--pad-cache: where a pad given by its bedding modulus keeps its calibration (default\n"
        "$XDG_CACHE_HOME/boxdem/pad-calibration, else ~/.cache/boxdem/pad-calibration; none: "
        "off).\n";
}

bool read_json_file(const std::string& path, nlohmann::json& out) {
  std::ifstream in(path);
  if (!in) {
    std::cerr << "boxdem: cannot read " << path << "\n";
    return false;
  }
  try {
    out = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    std::cerr << "boxdem: " << path << " is not valid JSON: " << e.what() << "\n";
    return false;
  }
  return true;
}

std::string format_eta(double s) {
  if (s < 0) return "--";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return buf;
}

}  // namespace

int cmd_run(int argc, char** argv) {
  std::string spec_path, out_path, checkpoint, sample, pad_cache;
  bool pad_cache_given = false;
  bool resume = false, quiet = false;
  int threads = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= argc) return false;
      dst = argv[++i];
      return true;
    };
    std::string v;
    if (a == "-h" || a == "--help") {
      run_usage(std::cout);
      return 0;
    } else if (a == "-o" || a == "--output") {
      if (!value(out_path)) return run_usage(std::cerr), 2;
    } else if (a == "--checkpoint") {
      if (!value(checkpoint)) return run_usage(std::cerr), 2;
    } else if (a == "--sample") {
      if (!value(sample)) return run_usage(std::cerr), 2;
    } else if (a == "--pad-cache") {
      if (!value(pad_cache)) return run_usage(std::cerr), 2;
      pad_cache_given = true;
    } else if (a == "--threads") {
      if (!value(v)) return run_usage(std::cerr), 2;
      threads = std::atoi(v.c_str());
      if (threads < 1) {
        std::cerr << "boxdem: --threads must be at least 1\n";
        return 2;
      }
    } else if (a == "--resume") {
      resume = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      std::cerr << "boxdem: unknown option " << a << "\n";
      return run_usage(std::cerr), 2;
    } else if (spec_path.empty()) {
      spec_path = a;
    } else {
      return run_usage(std::cerr), 2;
    }
  }
  if (spec_path.empty() || out_path.empty()) return run_usage(std::cerr), 2;
  nlohmann::json spec;
  if (!read_json_file(spec_path, spec)) return 2;
  if (checkpoint.empty()) checkpoint = out_path + ".ckpt";

  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGINT, on_stop_signal);
  RunControl control;
  control.stop = &g_stop_requested;
  control.checkpoint_path = checkpoint;
  control.resume = resume;
  control.threads = threads;
  control.sample_file = sample;
  control.checkpoint_interval_s = 0.25;
  if (!pad_cache_given) {
    // The user's cache folder, as the XDG base-directory convention places it.
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) {
      pad_cache = std::string(xdg) + "/boxdem/pad-calibration";
    } else if (const char* home = std::getenv("HOME"); home && *home) {
      pad_cache = std::string(home) + "/.cache/boxdem/pad-calibration";
    }
  }
  if (pad_cache != "none") control.pad_calibration_dir = pad_cache;
  if (!quiet) {
    control.on_progress = [](const RunProgress& p) {
      char broken[64] = "";
      if (p.broken_bonds >= 0)
        std::snprintf(broken, sizeof broken, "  broken %lld (peak %.2f)",
                      static_cast<long long>(p.broken_bonds), std::max(0.0, p.bond_utilisation));
      const std::string phase = p.stage.empty() ? p.phase : p.phase + " " + p.stage;
      std::fprintf(stderr, "\r%-17s cycle %2d/%-2d  t %7.3f s  dt %8.2e s%s  %5.1f%%  ETA %s   ",
                   phase.c_str(), p.cycle, p.cycles_total, p.sim_time_s, p.dt_s, broken, p.percent,
                   format_eta(p.eta_s).c_str());
      std::fflush(stderr);
    };
  }
  try {
    const RunResult r = run_box_test(spec, out_path, control);
    if (!quiet) std::fprintf(stderr, "\n");
    if (r.outcome == RunOutcome::kStopped) {
      if (std::filesystem::exists(checkpoint)) {
        std::cerr << "boxdem: stopped; checkpoint in " << checkpoint << " (resume with --resume)\n";
      } else {
        std::cerr << "boxdem: stopped while the bed's particles were made; no checkpoint\n";
      }
      return 3;
    }
    if (r.outcome == RunOutcome::kCancelled) return 4;
    std::error_code ec;
    std::filesystem::remove(checkpoint, ec);
    std::cout << r.summary.dump(2) << "\n";
    return 0;
  } catch (const SpecError& e) {
    std::cerr << "\nboxdem: invalid spec: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "\nboxdem: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace boxdem::cli
