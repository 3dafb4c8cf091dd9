// Sample preparation on a reduced box: it finishes in equilibrium, leaves nothing outside the box
// or in the sleeper-and-pad envelope, its statistics add up, it is bit-for-bit reproducible (also
// across thread counts) and seed-dependent, and it honours the stop flag and reports progress.
// The presets' timings are printed, not asserted.
#include <gtest/gtest.h>
#include <omp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <unordered_set>

#include "solver/scenario/sample_settings.hpp"
#include "tests/prepare/prepare_test_util.hpp"

namespace boxdem::scenario {
namespace {

using testing::expect_same_bodies;
using testing::reduced_bed;
using testing::reduced_settings;
using testing::short_settings;

Vec3 pebble_centre(const World& w, std::uint32_t b, std::uint32_t p) {
  return w.bodies().x[b] + w.rotation(b) * w.pebbles().offset[p];
}

TEST(PrepareBed, ReducedBoxReachesEquilibriumInEveryPhase) {
  const PreparedBed& bed = reduced_bed();
  const BedStatistics& st = bed.stats;
  std::printf("reduced bed: %s\n", to_json(st).dump(1).c_str());
  ASSERT_TRUE(bed.completed);
  ASSERT_EQ(st.phases.size(), 3u);
  const BedSettings s = reduced_settings();
  const PhaseSettings* phases[3] = {&s.prepare.settle, &s.prepare.compact, &s.prepare.relax};
  const char* names[3] = {"settle", "compact", "relax"};
  for (int i = 0; i < 3; ++i) {
    const PhaseRecord& p = st.phases[i];
    EXPECT_EQ(p.name, names[i]);
    EXPECT_EQ(p.gravity_m_per_s2, phases[i]->gravity_m_per_s2);
    EXPECT_TRUE(p.equilibrium_reached) << p.name;
    // The figures recorded at the phase's end meet the criterion it states.
    EXPECT_LE(p.mean_force_ratio, phases[i]->equilibrium.max_mean_force_ratio) << p.name;
    EXPECT_LE(p.mean_speed_m_per_s, phases[i]->equilibrium.max_mean_speed_m_per_s) << p.name;
    EXPECT_LT(p.sim_time_s, phases[i]->max_time_s + 1e-3) << p.name;
    EXPECT_GT(p.steps, 0u);
  }
  EXPECT_TRUE(st.equilibrium_reached());
  EXPECT_GT(st.particles_kept, 10u);
}

TEST(PrepareBed, NothingOutsideTheBoxOrInTheEnvelope) {
  const PreparedBed& bed = reduced_bed();
  const World& w = bed.world;
  const BoxGeometry box = reduced_settings().prepare.box;
  for (std::uint32_t b = 0; b < w.bodies().size(); ++b) {
    for (auto p = w.bodies().pebble_begin[b]; p < w.bodies().pebble_begin[b + 1]; ++p) {
      const Vec3 c = pebble_centre(w, b, p);
      const double r = w.pebbles().radius[p];
      // Inside within the stated 1 % of the radius (contact deformation against the walls).
      EXPECT_TRUE(box.sphere_inside_box(c, 0.99 * r)) << "body " << b << " pebble " << p;
      EXPECT_FALSE(box.sphere_intrudes_envelope(c, r)) << "body " << b << " pebble " << p;
      EXPECT_LE(c.z() + r, bed.stats.bed_height_m + 1e-15);
    }
  }
  // Something was trimmed on both counts, and the box was full before trimming.
  EXPECT_GT(bed.stats.deleted_outside_box, 0u);
  EXPECT_GT(bed.stats.deleted_in_envelope, 0u);
  EXPECT_TRUE(bed.stats.box_filled) << bed.stats.settled_surface_height_m;
}

TEST(PrepareBed, StatisticsAddUp) {
  const PreparedBed& bed = reduced_bed();
  const BedStatistics& st = bed.stats;
  const World& w = bed.world;
  EXPECT_EQ(st.particles_created, st.particles_kept + st.particles_deleted);
  EXPECT_EQ(st.particles_deleted, st.deleted_outside_box + st.deleted_in_envelope);
  EXPECT_EQ(st.bodies_kept, w.bodies().size());
  EXPECT_EQ(st.pebbles_kept, w.pebbles().size());
  ASSERT_EQ(bed.body_particle.size(), w.bodies().size());
  ASSERT_EQ(bed.body_template.size(), w.bodies().size());
  std::set<std::uint32_t> particles(bed.body_particle.begin(), bed.body_particle.end());
  EXPECT_EQ(particles.size(), st.particles_kept);
  EXPECT_EQ(*particles.rbegin() + 1, st.particles_kept);  // numbered 0..kept-1
  double solid = 0.0, mass = 0.0;
  for (std::uint32_t b = 0; b < w.bodies().size(); ++b) {
    const BodyTemplate& t = bed.templates.at(bed.body_template[b]);
    solid += t.mesh_volume_m3;
    mass += w.bodies().mass[b];
    EXPECT_EQ(t.mass_kg, w.bodies().mass[b]);
    EXPECT_EQ(t.offsets_m.size(), w.bodies().pebble_begin[b + 1] - w.bodies().pebble_begin[b]);
    EXPECT_EQ(w.bodies().group[b], kBallastGroup);
  }
  const BoxGeometry box = reduced_settings().prepare.box;
  EXPECT_DOUBLE_EQ(st.bulk_volume_m3, box.ballast_volume_m3());
  EXPECT_NEAR(st.solid_volume_m3, solid, 1e-15);
  EXPECT_NEAR(st.porosity, 1.0 - solid / box.ballast_volume_m3(), 1e-12);
  EXPECT_NEAR(st.ballast_mass_kg, mass, 1e-12);
  EXPECT_GT(st.porosity, 0.25);
  EXPECT_LT(st.porosity, 0.7);
  EXPECT_GT(st.coordination_number, 1.0);
  EXPECT_GE(st.coordination_number_with_walls, st.coordination_number);
  EXPECT_LE(st.bed_height_m, box.height_z_m);
  EXPECT_GT(st.bed_height_m, 0.8 * box.height_z_m);
  EXPECT_GE(st.pluviation_height_m,
            reduced_settings().prepare.pluviation_height_factor * box.height_z_m - 1e-12);
  EXPECT_NEAR(st.sim_time_s,
              st.phases[0].sim_time_s + st.phases[1].sim_time_s + st.phases[2].sim_time_s, 1e-9);
  // The gravity the bed was relaxed under is left in the world.
  EXPECT_EQ(w.settings().gravity.z(), -10.0);
  EXPECT_EQ(w.settings().damping, 0.7);
}

TEST(PrepareBed, SameSeedSameBedBitForBitOnAnyThreadCount) {
  const int saved = omp_get_max_threads();
  const BedSettings s = short_settings(5);
  omp_set_num_threads(1);
  const PreparedBed a = prepare_bed(s.ballast, s.prepare);
  omp_set_num_threads(2);
  const PreparedBed b = prepare_bed(s.ballast, s.prepare);
  omp_set_num_threads(saved);
  // More than 2048 pebbles while the phases ran, so the engine's parallel loops were used.
  ASSERT_GT(a.stats.particles_created * static_cast<std::size_t>(s.ballast.pebbles_per_clump),
            2048u);
  expect_same_bodies(a.world, b.world);
  EXPECT_EQ(a.body_particle, b.body_particle);
  EXPECT_EQ(a.body_template, b.body_template);
  EXPECT_EQ(a.stats.particles_kept, b.stats.particles_kept);
  EXPECT_EQ(a.stats.porosity, b.stats.porosity);
  EXPECT_EQ(a.stats.coordination_number, b.stats.coordination_number);
  EXPECT_EQ(a.world.time(), b.world.time());
  EXPECT_EQ(a.world.steps(), b.world.steps());
}

TEST(PrepareBed, NeighbourSkinDoesNotChangeTheBed) {
  BedSettings s = short_settings(4);
  s.prepare.neighbour_skin_factor = 0.25;
  const PreparedBed a = prepare_bed(s.ballast, s.prepare);
  s.prepare.neighbour_skin_factor = 1.5;
  const PreparedBed b = prepare_bed(s.ballast, s.prepare);
  expect_same_bodies(a.world, b.world);
  EXPECT_EQ(a.world.steps(), b.world.steps());
  EXPECT_LT(b.world.neighbour_rebuilds(), a.world.neighbour_rebuilds());
}

TEST(PrepareBed, AnotherSeedAnotherBed) {
  const BedSettings s5 = short_settings(5), s6 = short_settings(6);
  const PreparedBed a = prepare_bed(s5.ballast, s5.prepare);
  const PreparedBed b = prepare_bed(s6.ballast, s6.prepare);
  // Sizes, shapes and positions all come from the seed.
  const std::size_t n = std::min(a.world.bodies().size(), b.world.bodies().size());
  ASSERT_GT(n, 0u);
  std::size_t same = 0;
  for (std::size_t i = 0; i < n; ++i) same += a.world.bodies().x[i] == b.world.bodies().x[i];
  EXPECT_EQ(same, 0u);
  EXPECT_NE(a.templates[0].mass_kg, b.templates[0].mass_kg);
}

TEST(PrepareBed, StopFlagEndsItEarly) {
  BedSettings s = reduced_settings();
  std::atomic<bool> stop{false};
  PrepareControl c;
  c.stop = &stop;
  int calls = 0;
  c.progress_interval_s = 0.0;
  c.on_progress = [&](const PrepareProgress& p) {
    if (p.phase == "settle" && p.phase_sim_time_s > 0.01) stop = true;
    ++calls;
  };
  const auto t0 = std::chrono::steady_clock::now();
  const PreparedBed bed = prepare_bed(s.ballast, s.prepare, c);
  EXPECT_FALSE(bed.completed);
  EXPECT_GT(calls, 0);
  ASSERT_EQ(bed.stats.phases.size(), 1u);
  EXPECT_LT(bed.stats.phases[0].sim_time_s, 0.1);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
}

TEST(PrepareBed, ProgressIsMonotoneAndReachesOne) {
  BedSettings s = short_settings(3);
  std::vector<PrepareProgress> seen;
  PrepareControl c;
  c.progress_interval_s = 0.0;
  c.on_progress = [&](const PrepareProgress& p) { seen.push_back(p); };
  const PreparedBed bed = prepare_bed(s.ballast, s.prepare, c);
  ASSERT_TRUE(bed.completed);
  ASSERT_GE(seen.size(), 5u);
  std::vector<std::string> order;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    if (i > 0) {
      EXPECT_GE(seen[i].fraction, seen[i - 1].fraction);
    }
    if (order.empty() || order.back() != seen[i].phase) order.push_back(seen[i].phase);
    // A stepping phase reports its step once it has one; create and trim do not step.
    const bool steps = seen[i].phase != "create" && seen[i].phase != "trim";
    if (steps && seen[i].phase_sim_time_s > 0.0) {
      EXPECT_GT(seen[i].time_step_s, 0.0) << seen[i].phase;
      EXPECT_LT(seen[i].time_step_s, seen[i].phase_sim_time_s + 1e-12) << seen[i].phase;
    }
    if (!steps) {
      EXPECT_EQ(seen[i].time_step_s, 0.0) << seen[i].phase;
    }
  }
  EXPECT_EQ(order, (std::vector<std::string>{"create", "settle", "compact", "relax", "trim"}));
  EXPECT_EQ(seen.back().fraction, 1.0);
}

TEST(PrepareBed, CreatedCountFollowsClumpCountOrFillFraction) {
  BedSettings s = short_settings(3);
  s.prepare.settle.max_time_s = s.prepare.compact.max_time_s = s.prepare.relax.max_time_s = 1e-4;
  s.ballast.clump_count = 37;
  EXPECT_EQ(prepare_bed(s.ballast, s.prepare).stats.particles_created, 37u);
  s.ballast.clump_count = 0;
  s.ballast.fill_fraction = 0.5;
  const auto f = make_particle_factory(s.ballast);
  const BoxGeometry& g = s.prepare.box;
  const double expected = 0.5 * (1.0 - s.ballast.porosity_estimate) * g.length_x_m * g.width_y_m *
                          g.height_z_m / f->mean_particle_volume_m3();
  EXPECT_EQ(prepare_bed(*f, s.ballast, s.prepare).stats.particles_created,
            static_cast<std::size_t>(std::lround(expected)));
}

// Not a check, a record: the presets' preparation times on one thread.
TEST(PrepareBed, PresetTimings) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  for (const char* name : {"tiny", "smoke"}) {
    const BedSettings s = bed_preset(name);
    const auto t0 = std::chrono::steady_clock::now();
    std::clock_t c0 = std::clock();
    const PreparedBed bed = prepare_bed(s.ballast, s.prepare);
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const BedStatistics& st = bed.stats;
    std::printf(
        "preset %-5s: %.2f s wall, %.2f s CPU on 1 thread; created %zu, kept %zu (outside %zu, "
        "envelope %zu), porosity %.3f, coordination %.2f, bed height %.4f m, simulated %.3f s, "
        "criterion met: settle %d compact %d relax %d\n",
        name, wall, cpu, st.particles_created, st.particles_kept, st.deleted_outside_box,
        st.deleted_in_envelope, st.porosity, st.coordination_number, st.bed_height_m, st.sim_time_s,
        st.phases[0].equilibrium_reached, st.phases[1].equilibrium_reached,
        st.phases[2].equilibrium_reached);
    EXPECT_TRUE(bed.completed);
    EXPECT_GT(st.particles_kept, 0u);
  }
  omp_set_num_threads(saved);
}

}  // namespace
}  // namespace boxdem::scenario
