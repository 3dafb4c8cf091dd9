// The 20k-sphere benchmark (issues 2 and 8): a dense, settled packing of ~20,000 spheres of radius
// about 5 mm in a box of six walls, Hertz-Mindlin (G = 28 GPa, nu = 0.25, mu = 0.5), density 2960,
// gravity, dt = 1e-6 s, timed over a fixed number of steps.
//
//   bench_spheres prepare OUT.csv [--n 20000] [--seed 1] [--settle 0.6]
//       stacks spheres with radii uniform in [4.75, 5.25] mm in shifted square layers, lets them
//       settle under gravity with local damping 0.7 and the automatic step for up to --settle
//       simulated seconds (or to equilibrium), and writes the packing as "x,y,z,radius"
//       lines (the scene runner's CSV form), with the box size in a leading "# box" comment.
//       The default was 0.1 s until 2026-12-15, which leaves the lattice still collapsing:
//       7,680 contacts among 20,000 spheres (kinetic energy rising through the timed steps).
//       After 0.6 s there are 40,452, two per sphere, with the mean force ratio at 0.03; that
//       took 10 min on one thread.
//   bench_spheres run IN.csv [--steps 2000] [--warmup 200] [--threads T]
//       times the packing at dt = 1e-6 s with no local damping (to match LIGGGHTS, which has
//       none) and prints sphere-steps per second.
//
// run_sphere_bench.sh drives both and the LIGGGHTS comparison.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "solver/core/random.hpp"
#include "solver/model/world.hpp"
#include "tests/bench/state_hash.hpp"

namespace {

// CPU seconds of the whole process (all threads): on a shared machine the wall clock counts the
// time other jobs held the cores, this does not.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

using boxdem::Vec3;

constexpr double kBox = 0.30;  // cube side [m]: walls at 0 and kBox on every axis

struct Sphere {
  Vec3 x;
  double r;
};

boxdem::Material granite() {
  boxdem::Material m;
  m.name = "ballast";
  m.density_kg_per_m3 = 2960.0;
  m.elastic = {28e9, 0.25, false};
  m.friction = 0.5;
  return m;
}

void add_box_walls(boxdem::World& w, std::uint16_t mat) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      boxdem::Wall wall;
      wall.name = std::string(1, "xyz"[axis]) + (side ? "_hi" : "_lo");
      boxdem::Facet f;
      f.kind = boxdem::Facet::Kind::kPlane;
      f.origin = Vec3::Zero();
      f.origin[axis] = side ? kBox : 0.0;
      f.normal = Vec3::Zero();
      f.normal[axis] = side ? -1.0 : 1.0;
      wall.facets.push_back(f);
      wall.material = mat;
      w.add_wall(wall);
    }
  }
}

std::vector<Sphere> lattice(int n, std::uint64_t seed) {
  const double r_lo = 0.00475, r_hi = 0.00525;
  // Square layers of side L, every other layer shifted by (L/2, L/2) so that a sphere sits in
  // the hollow of four below; the layer height h puts those four 0.1 mm beyond contact for the
  // largest radii, so the stack starts close to its settled height instead of collapsing.
  const double L = 2.0 * r_hi + 0.00025;
  const double h = std::sqrt(std::pow(2.0 * r_hi + 0.0001, 2) - 0.5 * L * L);
  const double margin = r_hi + 0.0001;
  boxdem::Rng rng(seed, 1);
  std::vector<Sphere> out;
  for (int k = 0; static_cast<int>(out.size()) < n; ++k) {
    const double shift = (k % 2) ? 0.5 * L : 0.0;
    for (double y = margin + shift; y <= kBox - margin; y += L) {
      for (double x = margin + shift; x <= kBox - margin; x += L) {
        if (static_cast<int>(out.size()) >= n) return out;
        out.push_back({Vec3(x, y, margin + k * h), rng.uniform(r_lo, r_hi)});
      }
    }
  }
  return out;
}

void build(boxdem::World& w, const std::vector<Sphere>& spheres) {
  const auto mat = static_cast<std::uint16_t>(w.add_material(granite()));
  add_box_walls(w, mat);
  for (const auto& s : spheres) w.add_sphere(s.x, s.r, mat);
}

std::vector<Sphere> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<Sphere> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ss(line);
    Sphere s;
    if (ss >> s.x.x() >> s.x.y() >> s.x.z() >> s.r) out.push_back(s);
  }
  return out;
}

int prepare(const std::string& out_path, int n, std::uint64_t seed, double settle_s) {
  boxdem::World w;
  build(w, lattice(n, seed));
  w.settings().damping = 0.7;
  w.settings().dt.automatic = true;
  w.settings().dt.max_s = 2e-5;
  const auto t0 = std::chrono::steady_clock::now();
  // Local damping stops accelerations, not steady rolling, so a few surface spheres may roll on;
  // the settle ends at `settle_s` simulated seconds or at equilibrium, whichever comes first, and
  // the timed runs start the packing at rest.
  while (w.time() < settle_s) {
    w.run_steps(1000);
    const double ratio = w.mean_force_ratio();
    std::fprintf(stderr, "settle: t = %.4f s, steps %llu, dt %.2e, ratio %.2e, vmax %.2e m/s\n",
                 w.time(), static_cast<unsigned long long>(w.steps()), w.dt(), ratio,
                 w.max_speed());
    if (ratio < 2e-3 && w.max_speed() < 2e-3) break;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream out(out_path);
  out.precision(17);
  out << "# box " << kBox << " " << kBox << " " << kBox << "\n";
  out << "# settled by bench_spheres prepare: " << w.steps() << " steps, " << w.time() << " s\n";
  double ztop = 0.0;
  for (std::size_t b = 0; b < w.bodies().size(); ++b) {
    const Vec3& x = w.bodies().x[b];
    const double r = w.pebbles().radius[w.bodies().pebble_begin[b]];
    ztop = std::max(ztop, x.z() + r);
    out << x.x() << "," << x.y() << "," << x.z() << "," << r << "\n";
  }
  std::fprintf(stderr, "prepared %zu spheres in %.1f s wall, bed height %.4f m, contacts %zu\n",
               w.bodies().size(), secs, ztop, w.active_contacts());
  return 0;
}

int run(const std::string& in_path, int steps, int warmup, int threads) {
  if (threads > 0) omp_set_num_threads(threads);
  boxdem::World w;
  build(w, read_csv(in_path));
  w.settings().damping = 0.0;
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 1e-6;
  w.run_steps(static_cast<std::uint64_t>(warmup));
  const auto rebuilds0 = w.neighbour_rebuilds();
  const double c0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  w.run_steps(static_cast<std::uint64_t>(steps));
  const double cpu = cpu_seconds() - c0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double n = static_cast<double>(w.bodies().size());
  const std::uint64_t hash = boxdem::bench::state_hash(w);
  std::printf(
      "boxdem spheres=%zu threads=%d steps=%d seconds=%.4f sphere_steps_per_s=%.4e "
      "cpu_seconds=%.4f sphere_steps_per_cpu_s=%.4e contacts=%zu rebuilds=%llu "
      "state_hash=%016llx\n",
      w.bodies().size(), omp_get_max_threads(), steps, secs, n * steps / secs, cpu, n * steps / cpu,
      w.active_contacts(), static_cast<unsigned long long>(w.neighbour_rebuilds() - rebuilds0),
      static_cast<unsigned long long>(hash));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr
        << "usage: bench_spheres prepare OUT.csv [--n N] [--seed S] [--settle SECONDS (0.6)]\n"
           "       bench_spheres run IN.csv [--steps N] [--warmup N] [--threads T]\n";
    return 2;
  }
  const std::string mode = argv[1], path = argv[2];
  int n = 20000, steps = 2000, warmup = 200, threads = 0;
  double settle_s = 0.6;
  std::uint64_t seed = 1;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--n")
      n = std::atoi(v);
    else if (k == "--seed")
      seed = std::strtoull(v, nullptr, 10);
    else if (k == "--steps")
      steps = std::atoi(v);
    else if (k == "--settle")
      settle_s = std::atof(v);
    else if (k == "--warmup")
      warmup = std::atoi(v);
    else if (k == "--threads")
      threads = std::atoi(v);
    else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  try {
    if (mode == "prepare") return prepare(path, n, seed, settle_s);
    if (mode == "run") return run(path, steps, warmup, threads);
  } catch (const std::exception& e) {
    std::cerr << "bench_spheres: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "unknown mode " << mode << "\n";
  return 2;
}
