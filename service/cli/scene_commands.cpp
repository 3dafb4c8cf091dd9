// `boxdem scene SCENE.json [-o OUT] [--threads N] [--check]`: runs a generic scene
// (solver/scenario/scene.hpp, format schemas/scene.schema.json) and prints a JSON summary on
// stdout. Exit codes: 0 done, 1 the run failed, 2 bad arguments or scene (each schema violation
// named by its JSON pointer).
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "service/cli/commands.hpp"
#include "service/cli/log.hpp"
#include "service/cli/spec_check.hpp"
#include "solver/core/error.hpp"
#include "solver/scenario/scene.hpp"

namespace boxdem::cli {

namespace {

// Every schema violation of the scene file, listed; false when the file is valid, or cannot be
// read as JSON (load_scene_file says so).
bool scene_has_violations(const std::string& path, const Log& log) {
  std::ifstream in(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  return report_schema_violations(j, "scene.schema.json", log, path);
}

constexpr const char* kFooter =
    "SCENE: materials, contacts, spheres/sphere_files/clumps, walls, gravity_m_per_s2, damping,\n"
    "       time_step, steps or duration_s, output (schemas/scene.schema.json)\n"
    "Prints a JSON summary on stdout. Exit codes: 0 done, 1 the run failed, 2 bad arguments or\n"
    "scene (every schema violation listed with its JSON pointer).";

class SceneCommand : public Command {
 public:
  explicit SceneCommand(CLI::App& app) : Command(app) {
    app.footer(kFooter);
    args_.require(args_.text("SCENE", path, "the scene file"), "SCENE");
    args_.text("-o,--output", out,
               "write the records here instead of the scene's output.file (every 100 steps "
               "unless the scene says otherwise; .csv: CSV, else HDF5)");
    args_.threads(threads, "the scene's \"threads\", else as OMP_NUM_THREADS");
    args_.flag("--check", check, "validate and build the scene, run nothing");
  }

  int run() override;

 private:
  std::string path, out;
  int threads = 0;
  bool check = false;
};

}  // namespace

int SceneCommand::run() {
  const Log log("boxdem scene");
  if (scene_has_violations(path, log)) return 2;
  scenario::Scene scene;
  try {
    scene = scenario::load_scene_file(path);
  } catch (const SpecError& e) {
    log.error("invalid scene: ", e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(e.what());
    return 2;
  }
  if (!out.empty()) {
    const bool csv = std::filesystem::path(out).extension() == ".csv";
    scene.output.file = out;
    scene.output.format =
        csv ? scenario::SceneOutput::Format::kCsv : scenario::SceneOutput::Format::kHdf5;
    if (csv) {
      std::filesystem::path b = out;
      b.replace_filename(b.stem().string() + "_bodies.csv");
      scene.output.bodies_file = b;
    } else {
      scene.output.bodies_file.clear();
    }
    scene.world.settings().track_energy = scene.output.energies;
  }
  if (threads > 0) scene.threads = threads;
  nlohmann::json summary;
  summary["bodies"] = scene.world.bodies().size();
  summary["pebbles"] = scene.world.pebbles().size();
  summary["walls"] = scene.world.walls().size();
  if (check) {
    summary["valid"] = true;
    std::cout << summary.dump(2) << "\n";
    return 0;
  }
  try {
    const scenario::SceneRunResult r = scenario::run_scene(scene);
    summary["steps"] = r.steps;
    summary["time_s"] = r.time_s;
    summary["wall_s"] = r.wall_s;
    summary["records"] = r.records;
    summary["body_steps_per_s"] =
        r.wall_s > 0.0 ? static_cast<double>(r.steps * scene.world.bodies().size()) / r.wall_s
                       : 0.0;
    if (scene.output.format != scenario::SceneOutput::Format::kNone) {
      summary["output"] = scene.output.file.string();
    }
    const Energies& e = r.energies;
    summary["energies_J"] = {{"kinetic", e.kinetic},  {"gravitational", e.gravitational},
                             {"elastic", e.elastic},  {"friction", e.friction},
                             {"damping", e.damping},  {"wall_work", e.wall_work},
                             {"balance", e.balance()}};
    std::cout << summary.dump(2) << "\n";
  } catch (const std::exception& e) {
    log.error("run failed: ", e.what());
    return 1;
  }
  return 0;
}

std::unique_ptr<Command> make_scene(CLI::App& app) {
  return std::make_unique<SceneCommand>(app);
}

}  // namespace boxdem::cli
