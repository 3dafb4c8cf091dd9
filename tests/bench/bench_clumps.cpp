// The clump benchmark (issue 8): ~1,500 rigid clumps of 41 pebbles (bubble-pack templates of the
// library's ballast stones, sieve sizes uniform in 31.5-50 mm), settled in a box of six walls,
// Hertz-Mindlin (G = 28 GPa, nu = 0.25, mu = 0.5), density 2960, gravity, timed at a fixed step.
//
//   bench_clumps prepare OUT.json [--n 1500] [--seed 1] [--settle 6]
//       places the clumps with random orientations on a lattice in a box 1.2 x 1.4 m (walls at 0
//       and the box size), lets them fall and settle (g = 9.81, local damping 0.7, automatic step)
//       until they rest in contact (mean force ratio and largest speed below 2e-3) or for
//       --settle simulated seconds, and writes the packing as a scene file
//       (schemas/scene.schema.json) whose clumps carry their pebbles, mass, centre of mass and
//       inertia tensor, so that another code can be fed exactly the same bodies.
//   bench_clumps run SCENE.json [--steps 1000] [--warmup 100] [--threads T] [--dt 5e-6]
//       loads the scene, at rest, without local damping, and prints clump-steps per second.
//   bench_clumps lammps SCENE.json DIR
//       writes DIR/clumps.data (atom_style hybrid sphere molecular) and DIR/clumps.bodies (the
//       fix rigid/small infile: mass, centre of mass and inertia tensor of every body).
//
// run_clump_bench.sh drives the three and the LAMMPS comparison.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "solver/core/random.hpp"
#include "solver/geometry/bubble_pack.hpp"
#include "solver/geometry/shapes.hpp"
#include "solver/model/world.hpp"
#include "solver/scenario/scene.hpp"
#include "tests/bench/state_hash.hpp"

namespace {

// CPU seconds of the whole process (all threads): on a shared machine the wall clock counts the
// time other jobs held the cores, this does not.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

using boxdem::Mat3;
using boxdem::Quat;
using boxdem::Vec3;
using nlohmann::json;

// A wide, low box: eight layers of the lattice (top 0.72 m) hold 1,500 clumps, and the bed they
// fall into is about 0.15 m deep; it keeps creeping for seconds of simulated time (see prepare).
constexpr double kBoxX = 1.2, kBoxY = 1.4, kBoxZ = 1.0;
constexpr double kDensity = 2960.0;

json material() {
  return {{"name", "ballast"},
          {"density_kg_per_m3", kDensity},
          {"shear_modulus_Pa", 28e9},
          {"poisson_ratio", 0.25},
          {"friction", 0.5}};
}

json walls(double top) {
  json w = json::array();
  const double size[3] = {kBoxX, kBoxY, top};
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      json p = {0.0, 0.0, 0.0}, n = {0.0, 0.0, 0.0};
      p[axis] = side ? size[axis] : 0.0;
      n[axis] = side ? -1.0 : 1.0;
      w.push_back({{"name", std::string(1, "xyz"[axis]) + (side ? "_hi" : "_lo")},
                   {"type", "plane"},
                   {"point_m", p},
                   {"normal", n},
                   {"material", "ballast"}});
    }
  }
  return w;
}

Quat random_rotation(boxdem::Rng& rng) {
  // Uniform on SO(3) (Shoemake).
  const double u1 = rng.uniform(), u2 = rng.uniform() * 2 * boxdem::kPi,
               u3 = rng.uniform() * 2 * boxdem::kPi;
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3));
}

int prepare(const std::string& out_path, int n, std::uint64_t seed, double settle_s) {
  std::vector<boxdem::geometry::ClumpTemplate> templates;
  for (const auto& name : boxdem::geometry::library_names()) {
    if (name.rfind("ballast-", 0) != 0) continue;
    templates.push_back(boxdem::geometry::bubble_pack(*boxdem::geometry::library_shape(name),
                                                      boxdem::geometry::BubblePackParams::paper()));
  }
  std::fprintf(stderr, "%zu templates of %zu pebbles\n", templates.size(),
               templates[0].pebbles.size());
  boxdem::Rng rng(seed, 7);
  // Lattice spacing: the largest bounding diameter at the largest sieve size.
  double reach = 0.0;
  for (const auto& t : templates) {
    const double f = 0.050 / t.sieve_size_m;
    for (const auto& p : t.pebbles) reach = std::max(reach, f * (p.centre_m.norm() + p.radius_m));
  }
  const double a = 2.0 * reach + 0.001;
  const int nx = static_cast<int>(kBoxX / a), ny = static_cast<int>(kBoxY / a);
  boxdem::World w;
  boxdem::Material m;
  m.density_kg_per_m3 = kDensity;
  m.elastic = {28e9, 0.25, false};
  m.friction = 0.5;
  w.add_material(m);
  for (const auto& j : walls(kBoxZ)) {
    boxdem::Wall wall;
    wall.name = j["name"];
    wall.position = Vec3(j["point_m"][0], j["point_m"][1], j["point_m"][2]);
    boxdem::Facet f;
    f.origin = Vec3::Zero();
    f.normal = Vec3(j["normal"][0], j["normal"][1], j["normal"][2]);
    wall.facets.push_back(f);
    w.add_wall(wall);
  }
  for (int i = 0; i < n; ++i) {
    const auto& t = templates[rng.below(templates.size())];
    const double f = rng.uniform(0.0315, 0.050) / t.sieve_size_m;
    const int ix = i % nx, iy = (i / nx) % ny, iz = i / (nx * ny);
    const Vec3 x(a * (ix + 0.5), a * (iy + 0.5), a * (iz + 0.5));
    std::vector<Vec3> offsets;
    std::vector<double> radii;
    for (const auto& p : t.pebbles) {
      offsets.push_back(f * p.centre_m);
      radii.push_back(f * p.radius_m);
    }
    const double mass = kDensity * t.volume_m3 * f * f * f;
    const Vec3 inertia = kDensity * t.principal_moments_m5 * std::pow(f, 5);
    w.add_body(x, random_rotation(rng), mass, inertia, offsets, radii, 0);
  }
  std::fprintf(stderr, "lattice %d x %d, spacing %.4f m, top %.3f m\n", nx, ny, a,
               a * (n / (nx * ny) + 1));
  w.settings().damping = 0.7;
  w.settings().dt.automatic = true;
  w.settings().dt.max_s = 2e-5;
  const auto t0 = std::chrono::steady_clock::now();
  // Clumps still falling have no contacts, so a low force ratio and a low speed mean rest only
  // once every clump touches something: the bed's contacts then outnumber its clumps.
  while (w.time() < settle_s) {
    w.run_steps(1000);
    std::fprintf(stderr, "settle: t = %.4f s, dt %.2e, ratio %.2e, vmax %.2e m/s, contacts %zu\n",
                 w.time(), w.dt(), w.mean_force_ratio(), w.max_speed(), w.active_contacts());
    if (w.active_contacts() > w.bodies().size() && w.mean_force_ratio() < 2e-3 &&
        w.max_speed() < 2e-3)
      break;
  }
  double top = 0.0;
  for (std::size_t p = 0; p < w.pebbles().size(); ++p) {
    top = std::max(top, w.pebbles().x[p].z() + w.pebbles().radius[p]);
  }
  json clumps = json::array();
  const auto& bd = w.bodies();
  for (std::size_t b = 0; b < bd.size(); ++b) {
    json peb = json::array();
    for (auto p = bd.pebble_begin[b]; p < bd.pebble_begin[b + 1]; ++p) {
      const Vec3& x = w.pebbles().x[p];
      peb.push_back({x.x(), x.y(), x.z(), w.pebbles().radius[p]});
    }
    const Mat3 R = w.rotation(static_cast<std::uint32_t>(b));
    const Mat3 I = R * bd.inertia[b].asDiagonal() * R.transpose();
    clumps.push_back({{"material", "ballast"},
                      {"pebbles", peb},
                      {"mass_kg", bd.mass[b]},
                      {"centre_of_mass_m", {bd.x[b].x(), bd.x[b].y(), bd.x[b].z()}},
                      {"inertia_kg_m2", {I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)}}});
  }
  const double lid = std::ceil((top + 0.01) * 100.0) / 100.0;
  json out = {{"description", "bench_clumps packing: " + std::to_string(bd.size()) +
                                  " clumps of 41 pebbles settled for " + std::to_string(w.time()) +
                                  " s, " + std::to_string(w.active_contacts()) + " contacts"},
              {"materials", {material()}},
              {"walls", walls(lid)},
              {"clumps", clumps},
              {"time_step", 5e-6},
              {"steps", 1000}};
  std::ofstream(out_path) << out.dump();
  std::fprintf(
      stderr,
      "prepared %zu clumps in %.0f s wall: settled %.3f s, %zu contacts, mean force ratio %.2e, "
      "largest speed %.2e m/s, bed top %.3f m, lid %.2f m\n",
      bd.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
      w.time(), w.active_contacts(), w.mean_force_ratio(), w.max_speed(), top, lid);
  return 0;
}

int run(const std::string& path, int steps, int warmup, int threads, double dt) {
  if (threads > 0) omp_set_num_threads(threads);
  auto scene = boxdem::scenario::load_scene_file(path);
  boxdem::World& w = scene.world;
  w.settings().damping = 0.0;
  w.settings().track_energy = false;
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = dt;
  w.run_steps(static_cast<std::uint64_t>(warmup));
  const auto rebuilds0 = w.neighbour_rebuilds();
  const double c0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  w.run_steps(static_cast<std::uint64_t>(steps));
  const double cpu = cpu_seconds() - c0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double n = static_cast<double>(w.bodies().size());
  std::printf(
      "boxdem clumps=%zu pebbles=%zu threads=%d steps=%d seconds=%.4f clump_steps_per_s=%.4e "
      "cpu_seconds=%.4f clump_steps_per_cpu_s=%.4e contacts=%zu rebuilds=%llu state_hash=%016llx\n",
      w.bodies().size(), w.pebbles().size(), omp_get_max_threads(), steps, secs, n * steps / secs,
      cpu, n * steps / cpu, w.active_contacts(),
      static_cast<unsigned long long>(w.neighbour_rebuilds() - rebuilds0),
      static_cast<unsigned long long>(boxdem::bench::state_hash(w)));
  return 0;
}

int lammps(const std::string& path, const std::string& dir) {
  const auto scene = boxdem::scenario::load_scene_file(path);
  const boxdem::World& w = scene.world;
  const auto& bd = w.bodies();
  const auto& pb = w.pebbles();
  double lid = 0.0;
  for (const auto& wall : w.walls()) lid = std::max(lid, wall.position.z());
  std::ofstream d(dir + "/clumps.data");
  d.precision(17);
  d << "LAMMPS data file from a boxdem clump packing\n\n"
    << pb.size() << " atoms\n1 atom types\n\n"
    << "0 " << kBoxX << " xlo xhi\n0 " << kBoxY << " ylo yhi\n0 " << lid << " zlo zhi\n\n"
    << "Atoms # hybrid sphere molecular\n\n";
  // The infile sets each body's mass properties, but LAMMPS applies gravity per atom: each
  // pebble's density is scaled so that its body's atoms weigh exactly the body (overlapping
  // pebbles would otherwise count the overlaps twice).
  std::vector<double> atom_density(bd.size());
  for (std::size_t b = 0; b < bd.size(); ++b) {
    double v = 0.0;
    for (auto p = bd.pebble_begin[b]; p < bd.pebble_begin[b + 1]; ++p) {
      v += 4.0 / 3.0 * boxdem::kPi * std::pow(pb.radius[p], 3);
    }
    atom_density[b] = bd.mass[b] / v;
  }
  for (std::size_t p = 0; p < pb.size(); ++p) {
    const Vec3& x = pb.x[p];
    d << p + 1 << " 1 " << x.x() << " " << x.y() << " " << x.z() << " " << 2 * pb.radius[p] << " "
      << atom_density[pb.body[p]] << " " << pb.body[p] + 1 << "\n";
  }
  std::ofstream f(dir + "/clumps.bodies");
  f.precision(17);
  f << "# fix rigid/small infile: id mass xcm ycm zcm ixx iyy izz ixy ixz iyz vxcm vycm vzcm "
       "lx ly lz ixcm iycm izcm\n"
    << bd.size() << "\n";
  for (std::size_t b = 0; b < bd.size(); ++b) {
    const Mat3 R = w.rotation(static_cast<std::uint32_t>(b));
    const Mat3 I = R * bd.inertia[b].asDiagonal() * R.transpose();
    f << b + 1 << " " << bd.mass[b] << " " << bd.x[b].x() << " " << bd.x[b].y() << " "
      << bd.x[b].z() << " " << I(0, 0) << " " << I(1, 1) << " " << I(2, 2) << " " << I(0, 1) << " "
      << I(0, 2) << " " << I(1, 2) << " 0 0 0 0 0 0 0 0 0\n";
  }
  double r_min = pb.radius.empty() ? 0.0 : pb.radius[0];
  for (double r : pb.radius) r_min = std::min(r_min, r);
  // boxdem's default neighbour skin, for the other code's input.
  std::printf("clumps=%zu pebbles=%zu lid=%.4f skin=%.6g box_x=%g box_y=%g\n", bd.size(), pb.size(),
              lid, 0.25 * r_min, kBoxX, kBoxY);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: bench_clumps prepare OUT.json [--n N] [--seed S] [--settle SECONDS (6)]\n"
                 "       bench_clumps run SCENE.json [--steps N] [--warmup N] [--threads T] "
                 "[--dt S]\n"
                 "       bench_clumps lammps SCENE.json DIR\n";
    return 2;
  }
  const std::string mode = argv[1], path = argv[2];
  if (mode == "lammps") return argc > 3 ? lammps(path, argv[3]) : 2;
  int n = 1500, steps = 1000, warmup = 100, threads = 0;
  double settle_s = 6.0, dt = 5e-6;
  std::uint64_t seed = 1;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--n")
      n = std::atoi(v);
    else if (k == "--seed")
      seed = std::strtoull(v, nullptr, 10);
    else if (k == "--settle")
      settle_s = std::atof(v);
    else if (k == "--steps")
      steps = std::atoi(v);
    else if (k == "--warmup")
      warmup = std::atoi(v);
    else if (k == "--threads")
      threads = std::atoi(v);
    else if (k == "--dt")
      dt = std::atof(v);
    else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  try {
    if (mode == "prepare") return prepare(path, n, seed, settle_s);
    if (mode == "run") return run(path, steps, warmup, threads, dt);
  } catch (const std::exception& e) {
    std::cerr << "bench_clumps: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "unknown mode " << mode << "\n";
  return 2;
}
