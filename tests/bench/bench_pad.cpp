// The pad benchmark (issue 8): the cost of a step of the paper's full under sleeper pad (the soft
// preset, three HCP layers under the whole 0.30 x 0.25 m sleeper face, bonded to the sleeper),
// squeezed by a rigid platen rising from below, so every bond is loaded and the pad-platen
// contacts are active. This is the part of a pad-bearing box test that the ballast does not have:
// the bond kernel, the per-sphere gather and the integration of the light pad spheres.
//
//   bench_pad [--steps 2000] [--warmup 200] [--threads T] [--pad soft|hard] [--fraction F]
//             [--batch 1|0]
//
// --fraction F < 1 keeps that fraction of the face (in x): a pad whose bonds fit in cache shows
// how much of the full pad's cost is memory traffic. --batch 0 sends every bond through the
// one-bond kernels (WorldSettings::batch_pad_bonds off), the baseline of the batched kernel.
// Prints spheres, bonds, the step (fixed after the warm-up's estimate), microseconds per step,
// nanoseconds per bond-step (wall clock and CPU time of all threads), and a checksum of the
// platen force so that two builds can be checked to compute the same thing.
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include "solver/model/world.hpp"
#include "solver/scenario/box_geometry.hpp"
#include "solver/scenario/pad.hpp"

namespace {

using boxdem::Vec3;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  long steps = 2000, warmup = 200;
  int threads = 1;
  std::string pad_name = "soft";
  double fraction = 1.0;
  bool batch = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--steps") {
      steps = std::atol(v.c_str());
    } else if (a == "--warmup") {
      warmup = std::atol(v.c_str());
    } else if (a == "--threads") {
      threads = std::atoi(v.c_str());
    } else if (a == "--fraction") {
      fraction = std::atof(v.c_str());
    } else if (a == "--batch") {
      batch = std::atoi(v.c_str()) != 0;
    } else if (a == "--pad") {
      pad_name = v;
    } else {
      std::fprintf(stderr, "bench_pad: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  omp_set_num_threads(threads);

  boxdem::World w;
  w.settings().gravity = Vec3(0, 0, -10.0);
  w.settings().damping = 0.7;
  w.settings().batch_pad_bonds = batch;
  boxdem::Material platen;
  platen.name = "platen";
  platen.density_kg_per_m3 = 2500.0;
  platen.elastic = {28e9, 0.25, false};
  platen.friction = 0.5;
  const auto platen_id = static_cast<std::uint16_t>(w.add_material(platen));

  const boxdem::scenario::PadSpec spec = boxdem::scenario::pad_preset(pad_name);
  const boxdem::scenario::BoxGeometry g;
  const double top = 0.1;
  const boxdem::scenario::PadLattice lattice = boxdem::scenario::hcp_pad_lattice(
      0.0, fraction * g.sleeper_x_m, 0.0, g.sleeper_y_m, top - spec.sphere_radius_m, spec);
  const std::uint32_t sleeper =
      w.add_wall(boxdem::plane_wall("sleeper", top, -Vec3::UnitZ(), platen_id));
  const std::uint32_t lower =
      w.add_wall(boxdem::plane_wall("platen", top - lattice.thickness_m, Vec3::UnitZ(), platen_id));
  const boxdem::scenario::PadInfo info =
      boxdem::scenario::attach_pad(w, lattice, spec, sleeper, std::nullopt);
  // About a tenth of the pad's thickness over the run: loaded, far from collapse.
  w.walls()[lower].velocity = Vec3(0, 0, 0.05);

  for (long i = 0; i < warmup; ++i) w.step();
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = w.dt();
  const double c0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  double checksum = 0.0;
  for (long i = 0; i < steps; ++i) {
    w.step();
    checksum += w.walls()[lower].force.z();
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu_s = cpu_seconds() - c0;
  const double bond_steps = static_cast<double>(w.bonds()) * static_cast<double>(steps);
  std::printf(
      "pad %s  batch %d  threads %d  spheres %u  bonds %zu  dt %.3e s  steps %ld\n"
      "  %.1f us/step  %.1f ns/bond-step (wall)  %.1f ns/bond-step (cpu)  checksum %.17g\n",
      pad_name.c_str(), batch ? 1 : 0, threads, info.sphere_count, w.bonds(), w.dt(), steps,
      1e6 * wall_s / steps, 1e9 * wall_s / bond_steps, 1e9 * cpu_s / bond_steps, checksum);
  return 0;
}
