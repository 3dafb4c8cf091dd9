// The pad's bonds through the batched kernel (WorldSettings::batch_pad_bonds, laws/bond_batch.hpp)
// against the one-bond path, in the world: a patch of the soft pad bonded under a sleeper face,
// squeezed by a rising platen for a few hundred steps, gives the same pebble positions, bond
// states and platen force either way, and the batched run gives the same bits on one and two
// threads.
#include <gtest/gtest.h>
#include <omp.h>

#include <vector>

#include "solver/model/world.hpp"
#include "solver/scenario/box_geometry.hpp"
#include "solver/scenario/pad.hpp"

namespace boxdem {
namespace {

struct Outcome {
  std::vector<double> numbers;  // positions, then bond forces, then the platen force
  std::size_t bonds = 0;
};

Outcome squeeze(bool batch, int threads) {
  omp_set_num_threads(threads);
  World w;
  w.settings().gravity = Vec3(0, 0, -10.0);
  w.settings().damping = 0.7;
  w.settings().batch_pad_bonds = batch;
  Material platen;
  platen.name = "platen";
  platen.density_kg_per_m3 = 2500.0;
  platen.elastic = {28e9, 0.25, false};
  platen.friction = 0.5;
  const auto platen_id = static_cast<std::uint16_t>(w.add_material(platen));
  const scenario::PadSpec spec = scenario::pad_preset("soft");
  const double top = 0.1;
  // 45 x 45 mm of pad: about 2,600 bonds, enough for the bond loop to run on two threads.
  const scenario::PadLattice lattice =
      scenario::hcp_pad_lattice(0.0, 0.045, 0.0, 0.045, top - spec.sphere_radius_m, spec);
  const std::uint32_t sleeper = w.add_wall(plane_wall("sleeper", top, -Vec3::UnitZ(), platen_id));
  const std::uint32_t lower =
      w.add_wall(plane_wall("platen", top - lattice.thickness_m, Vec3::UnitZ(), platen_id));
  scenario::attach_pad(w, lattice, spec, sleeper, std::nullopt);
  w.walls()[lower].velocity = Vec3(0, 0, 0.05);
  // A little spin and drift on every sphere, so shear, twist and bending all load.
  for (std::size_t b = 0; b < w.bodies().size(); ++b) {
    const double s = static_cast<double>(b % 7) - 3.0;
    w.bodies().omega[b] = Vec3(0.5 * s, -0.3 * s, 0.2 * s);
    w.bodies().v[b] += Vec3(1e-4 * s, -2e-4 * s, 0.0);
  }
  w.run_steps(400);
  Outcome o;
  o.bonds = w.bonds();
  for (const Vec3& x : w.pebbles().x) o.numbers.insert(o.numbers.end(), {x.x(), x.y(), x.z()});
  for (std::uint32_t i = 0; i < w.bonds(); ++i) {
    const Vec3 f = w.bond_force(i);
    o.numbers.insert(o.numbers.end(), {f.x(), f.y(), f.z(), w.parallel_bond_state(i).mt_Nm});
  }
  o.numbers.push_back(w.walls()[lower].force.z());
  omp_set_num_threads(omp_get_num_procs());
  return o;
}

TEST(PadBatch, SameNumbersAsTheOneBondPath) {
  const Outcome one = squeeze(false, 1);
  const Outcome batched = squeeze(true, 1);
  ASSERT_GT(one.bonds, 2000u);
  ASSERT_EQ(one.numbers.size(), batched.numbers.size());
  EXPECT_NE(one.numbers.back(), 0.0) << "the platen never loaded the pad";
  std::size_t differ = 0;
  for (std::size_t k = 0; k < one.numbers.size(); ++k) {
    const double a = one.numbers[k], b = batched.numbers[k];
    if (a != b) ++differ;
    EXPECT_LE(std::abs(a - b), 1e-12 * std::max(std::abs(a), 1e-9)) << "number " << k;
  }
  // The kernel follows the one-bond order of operations; record how close "to rounding" is.
  RecordProperty("numbers_that_differ", static_cast<int>(differ));
}

TEST(PadBatch, BitIdenticalOnOneAndTwoThreads) {
  const Outcome one = squeeze(true, 1);
  const Outcome two = squeeze(true, 2);
  ASSERT_EQ(one.numbers.size(), two.numbers.size());
  for (std::size_t k = 0; k < one.numbers.size(); ++k) {
    ASSERT_EQ(one.numbers[k], two.numbers[k]) << "number " << k;
  }
}

}  // namespace
}  // namespace boxdem
