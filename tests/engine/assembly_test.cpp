// Many-body checks: the energy balance of a frictional pile settling without local damping, a
// clump at rest on a floor carrying exactly its weight, closest-point normals at a rectangle's edge
// and corner, bit-identical results on one and two threads, and bodies untouched by a removal
// or a neighbour-list rebuild moving on bit for bit.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "solver/core/random.hpp"
#include "solver/model/world.hpp"

namespace boxdem {
namespace {

Material quartz(double mu) {
  Material m;
  m.name = "quartz";
  m.elastic = {28e9, 0.25, false};
  m.friction = mu;
  return m;
}

Wall plane_wall(const Vec3& point, const Vec3& normal, int material) {
  Wall w;
  Facet f;
  f.origin = point;
  f.normal = normal.normalized();
  w.facets.push_back(f);
  w.material = static_cast<std::uint16_t>(material);
  return w;
}

// A box of five planes (open top) and `n` spheres in a loose random cloud above its floor.
void make_pile(World& w, int n, std::uint64_t seed, double mu, double damping, int per_row = 8,
               double spacing = 0.0125, double z_gap = 0.004, double vz = 0.0, double r_lo = 0.8,
               double r_hi = 1.0) {
  w.settings().gravity = Vec3(0, 0, -9.81);
  w.settings().damping = damping;
  const int mat = w.add_material(quartz(mu));
  const double L = per_row * spacing + 1e-4;
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitZ(), mat));
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitX(), mat));
  w.add_wall(plane_wall(Vec3(L, 0, 0), -Vec3::UnitX(), mat));
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitY(), mat));
  w.add_wall(plane_wall(Vec3(0, L, 0), -Vec3::UnitY(), mat));
  Rng rng(seed);
  const double r0 = 0.005;
  for (int i = 0; i < n; ++i) {
    const int ix = i % per_row, iy = (i / per_row) % per_row, iz = i / (per_row * per_row);
    const double r = r0 * rng.uniform(r_lo, r_hi);
    const double jitter = std::max(0.0, 0.5 * (spacing - 2 * r0));
    const Vec3 x(0.5 * spacing + ix * spacing + rng.uniform(-jitter, jitter),
                 0.5 * spacing + iy * spacing + rng.uniform(-jitter, jitter),
                 0.5 * spacing + z_gap + iz * spacing);
    const auto b = w.add_sphere(x, r, static_cast<std::uint16_t>(mat));
    w.bodies().v[b] = Vec3(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-vz, vz));
  }
}

TEST(EnergyBalance, FrictionalPileWithoutLocalDamping) {
  World w;
  make_pile(w, 192, 7, 0.5, 0.0);
  w.settings().track_energy = true;
  // The automatic step resolves each collision in ~40 steps; a fixed 2 us step resolves these
  // 1 g spheres' impacts in only ~14 and the incremental shear springs then leak a few percent.
  w.settings().dt.max_s = 1e-5;
  w.settings().dt.impact_steps = 40.0;
  w.step();
  const double e0 = w.energies().balance();
  const double pot0 = w.energies().gravitational;
  double worst = 0.0;
  while (w.time() < 0.2) {  // the cloud falls, hits and piles up
    w.step();
    worst = std::max(worst, std::abs(w.energies().balance() - e0));
  }
  const Energies& e = w.energies();
  const double released = pot0 - e.gravitational;
  std::printf(
      "released %.4e J, kinetic %.3e, elastic %.3e, friction %.3e, error max %.3e (%.3f%%)\n",
      released, e.kinetic, e.elastic, e.friction, worst, 100 * worst / released);
  ASSERT_GT(released, 0.0);
  EXPECT_GT(e.friction, 0.05 * released);  // friction did real work
  EXPECT_LT(worst, 0.01 * released);
}

TEST(Equilibrium, ClumpOnFloorCarriesItsWeight) {
  World w;
  w.settings().gravity = Vec3(0, 0, -9.81);
  w.settings().damping = 0.7;
  const int mat = w.add_material(quartz(0.5));
  w.add_wall(plane_wall(Vec3::Zero(), Vec3::UnitZ(), mat));
  // A bent clump of four pebbles (mass and inertia as given, not from the pebbles).
  const std::vector<Vec3> offsets = {Vec3(-0.015, 0, -0.002), Vec3(-0.005, 0.004, 0.003),
                                     Vec3(0.006, -0.003, 0.001), Vec3(0.014, 0.002, -0.003)};
  const std::vector<double> radii = {0.008, 0.01, 0.009, 0.007};
  const double mass = 0.05;
  const Vec3 inertia(2e-6, 4e-6, 5e-6);
  w.add_body(Vec3(0, 0, 0.03), Quat(Eigen::AngleAxisd(0.3, Vec3(1, 2, 0.5).normalized())), mass,
             inertia, offsets, radii, static_cast<std::uint16_t>(mat));
  w.settings().dt.max_s = 1e-5;
  while (w.time() < 1.0) w.step();
  EXPECT_LT(w.bodies().v[0].norm(), 1e-6);
  EXPECT_NEAR(w.walls()[0].force.z() / (-mass * 9.81), 1.0, 1e-3);
  EXPECT_GE(w.walls()[0].contacts, 3);  // it rests on at least three pebbles
}

TEST(WallGeometry, RectangleEdgeAndCornerNormals) {
  // The sleeper's bottom face: a rectangle facing down (-z) at z = 0.3.
  Facet f;
  f.kind = Facet::Kind::kRect;
  f.origin = Vec3(0.15, 0.35, 0.3);
  f.normal = -Vec3::UnitZ();
  f.u = Vec3::UnitX();
  f.v = -Vec3::UnitY();
  f.half_u = 0.15;
  f.half_v = 0.125;
  const double r = 0.01;
  // Under the face.
  ClosestPoint cp = closest_point(f, Vec3::Zero(), Vec3(0.1, 0.3, 0.295), r);
  ASSERT_TRUE(cp.valid);
  EXPECT_NEAR(cp.distance, 0.005, 1e-12);
  EXPECT_TRUE(cp.normal.isApprox(-Vec3::UnitZ()));
  // Beyond the edge y = 0.225, below the face plane: normal points from the edge to the centre.
  const Vec3 x_edge(0.1, 0.225 - 0.004, 0.3 - 0.003);
  cp = closest_point(f, Vec3::Zero(), x_edge, r);
  ASSERT_TRUE(cp.valid);
  EXPECT_NEAR(cp.distance, 0.005, 1e-12);
  EXPECT_TRUE(cp.normal.isApprox(Vec3(0, -0.8, -0.6), 1e-12));
  EXPECT_TRUE(cp.point.isApprox(Vec3(0.1, 0.225, 0.3), 1e-12));
  // Beyond the corner (x = 0, y = 0.225).
  const Vec3 x_corner(-0.002, 0.225 - 0.002, 0.3 - 0.001);
  cp = closest_point(f, Vec3::Zero(), x_corner, r);
  ASSERT_TRUE(cp.valid);
  EXPECT_TRUE(cp.point.isApprox(Vec3(0.0, 0.225, 0.3), 1e-12));
  EXPECT_TRUE(cp.normal.isApprox(Vec3(-2, -2, -1).normalized(), 1e-12));
  // Behind the face plane and beyond the edge: the neighbouring face's business, not this one's.
  EXPECT_FALSE(closest_point(f, Vec3::Zero(), Vec3(0.1, 0.22, 0.305), r).valid);

  // Through the world: a sleeper made of bottom and side faces gives one contact at the edge,
  // pushing along the edge normal, not two.
  World w;
  w.settings().gravity = Vec3::Zero();
  const int mat = w.add_material(quartz(0.5));
  Wall sleeper;
  sleeper.facets.push_back(f);
  Facet side;
  side.kind = Facet::Kind::kRect;
  side.origin = Vec3(0.15, 0.225, 0.375);
  side.normal = -Vec3::UnitY();
  side.u = Vec3::UnitX();
  side.v = Vec3::UnitZ();
  side.half_u = 0.15;
  side.half_v = 0.075;
  sleeper.facets.push_back(side);
  sleeper.material = static_cast<std::uint16_t>(mat);
  w.add_wall(sleeper);
  const Vec3 x = Vec3(0.1, 0.225, 0.3) + Vec3(0, -1, -1).normalized() * (r - 1e-5);
  w.add_sphere(x, r, static_cast<std::uint16_t>(mat), 0, kFixTranslation | kFixRotation);
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 1e-7;
  w.step();
  EXPECT_EQ(w.walls()[0].contacts, 1);
  EXPECT_TRUE(w.walls()[0].force.normalized().isApprox(Vec3(0, 1, 1).normalized(), 1e-9));
}

std::vector<double> run_pile_state(int threads) {
  omp_set_num_threads(threads);
  World w;
  // Above the parallel threshold of every loop, on a lattice whose neighbours overlap by up to
  // 10 um, so thousands of contacts act from the first step.
  make_pile(w, 4000, 11, 0.5, 0.7, 20, 0.01, 0.0, 0.1, 0.999, 1.001);
  w.settings().dt.max_s = 1e-5;
  w.run_steps(1500);
  std::vector<double> state;
  for (std::size_t b = 0; b < w.bodies().size(); ++b) {
    for (int c = 0; c < 3; ++c) {
      state.push_back(w.bodies().x[b][c]);
      state.push_back(w.bodies().v[b][c]);
      state.push_back(w.bodies().omega[b][c]);
    }
  }
  state.push_back(w.dt());
  state.push_back(static_cast<double>(w.active_contacts()));
  return state;
}

TEST(Reproducibility, BitIdenticalOnOneAndTwoThreads) {
  const auto one = run_pile_state(1);
  const auto two = run_pile_state(2);
  omp_set_num_threads(omp_get_num_procs());
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(double)), 0);
  EXPECT_GT(one.back(), 1000.0);  // the spheres really interact
}

// A pile settling in a box, behind six weightless spheres (bodies 0-5, in three overlapping pairs
// high above it) that push apart. At step `at` the pile's contacts are read and, with `remove`,
// those six go first: the pile's pebbles then all shift down by six, so every pair of the pile is
// remapped with its history.
struct PileRun {
  std::vector<double> state;     // the pile's positions, velocities and angular momenta at the end
  std::vector<double> contacts;  // the pile's contacts (ends, forces) read at step `at`
};

PileRun run_pile_behind_floaters(std::uint64_t steps, std::uint64_t at, bool remove,
                                 bool rebuild_every_step = false) {
  World w;
  w.settings().gravity = Vec3(0, 0, -9.81);
  w.settings().damping = 0.7;
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 2e-6;
  const int mat = w.add_material(quartz(0.5));
  const double L = 8 * 0.01 + 1e-4;
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitZ(), mat));
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitX(), mat));
  w.add_wall(plane_wall(Vec3(L, 0, 0), -Vec3::UnitX(), mat));
  w.add_wall(plane_wall(Vec3(0, 0, 0), Vec3::UnitY(), mat));
  w.add_wall(plane_wall(Vec3(0, L, 0), -Vec3::UnitY(), mat));
  constexpr std::uint32_t kFloaters = 6;
  for (int k = 0; k < 3; ++k) {
    const Vec3 c(0.01 + 0.025 * k, 0.04, 0.5);
    w.add_sphere(c, 0.005, static_cast<std::uint16_t>(mat), 0, kNoGravity);
    w.add_sphere(c + Vec3(0.0099, 0.0003 * k, 0), 0.005, static_cast<std::uint16_t>(mat), 0,
                 kNoGravity);
  }
  // A lattice whose neighbours overlap by up to 10 um (as run_pile_state's), shaken a little.
  constexpr int kPile = 150;
  Rng rng(5);
  for (int i = 0; i < kPile; ++i) {
    const int ix = i % 8, iy = (i / 8) % 8, iz = i / 64;
    const Vec3 x(0.005 + ix * 0.01, 0.005 + iy * 0.01, 0.005 + iz * 0.01);
    const auto b =
        w.add_sphere(x, 0.005 * rng.uniform(0.999, 1.001), static_cast<std::uint16_t>(mat));
    w.bodies().v[b] = Vec3(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
  }
  PileRun out;
  for (std::uint64_t s = 0; s < steps; ++s) {
    if (s == at) {
      std::uint32_t first = kFloaters;  // the pile's first pebble
      if (remove) {
        EXPECT_EQ(w.remove_bodies([](std::uint32_t b) { return b < kFloaters; }), kFloaters);
        first = 0;
      }
      for (const ContactView& c : w.contacts()) {
        if (c.a < first || (!c.wall && c.b < first)) continue;
        out.contacts.push_back(c.a - first);
        out.contacts.push_back(c.wall ? -1.0 - c.b : c.b - first);
        for (int k = 0; k < 3; ++k) out.contacts.push_back(c.force_on_a[k]);
      }
    }
    if (rebuild_every_step) w.invalidate_neighbours();
    w.step();
  }
  for (std::size_t b = w.bodies().size() - kPile; b < w.bodies().size(); ++b) {
    for (int c = 0; c < 3; ++c) {
      out.state.push_back(w.bodies().x[b][c]);
      out.state.push_back(w.bodies().v[b][c]);
      out.state.push_back(w.bodies().L[b][c]);
    }
  }
  return out;
}

// Removing bodies keeps every other contact's state (shear history, normal force, whether it
// touches), so the bodies it does not touch move on bit for bit, and the contact network read
// between the removal and the next step is the one before it, less the removed bodies'.
TEST(RemoveBodies, BodiesItDoesNotTouchMoveOnBitForBit) {
  constexpr std::uint64_t kSteps = 20000, kAt = 10000;
  const PileRun removed = run_pile_behind_floaters(kSteps, kAt, true);
  const PileRun reference = run_pile_behind_floaters(kSteps, kAt, false);
  ASSERT_EQ(removed.state.size(), reference.state.size());
  EXPECT_EQ(std::memcmp(removed.state.data(), reference.state.data(),
                        removed.state.size() * sizeof(double)),
            0);
  EXPECT_GT(reference.contacts.size(), 5u * 100);  // the pile is in contact when it happens
  EXPECT_EQ(removed.contacts, reference.contacts);
}

// A neighbour-list rebuild carries each pair's history (and whether it touches) into the new
// list, so rebuilding at every step, where contacts open and close, changes no bit.
TEST(NeighbourList, RebuildingEveryStepChangesNoBit) {
  constexpr std::uint64_t kSteps = 20000, kAt = 10000;
  const PileRun every = run_pile_behind_floaters(kSteps, kAt, false, true);
  const PileRun reference = run_pile_behind_floaters(kSteps, kAt, false);
  ASSERT_EQ(every.state.size(), reference.state.size());
  EXPECT_EQ(
      std::memcmp(every.state.data(), reference.state.data(), every.state.size() * sizeof(double)),
      0);
  EXPECT_EQ(every.contacts, reference.contacts);
}

}  // namespace
}  // namespace boxdem
