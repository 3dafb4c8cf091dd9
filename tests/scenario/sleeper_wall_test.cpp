// The sleeper is a solid block: a stone or fragment that comes over its side faces' top edges
// (the sleeper sunk below the shoulders) must rest on it, not fall into a hollow shell and be
// caught from behind by the bottom face's one-sided contact.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/model/world.hpp"
#include "solver/scenario/box_geometry.hpp"

namespace boxdem::scenario {
namespace {

Material granite() {
  Material m;
  m.name = "granite";
  m.density_kg_per_m3 = 2960.0;
  m.elastic = {28e9, 0.25, false};
  m.friction = 0.5;
  return m;
}

TEST(SleeperWall, ABallDroppedOnItsTopRestsThere) {
  World w;
  const auto mat = static_cast<std::uint16_t>(w.add_material(granite()));
  const BoxGeometry g;
  const double bottom = g.sleeper_bottom_z() - 0.04;  // sunk 40 mm, below the shoulders
  const std::uint32_t s = add_sleeper_wall(w, g, mat, bottom);
  const double top = bottom + g.sleeper_z_m;
  const double r = 1e-3, m = 2960.0 * 4.0 / 3.0 * M_PI * r * r * r;
  // Over the footprint, 2 cm from a side face's top edge, 10 mm up.
  const std::uint32_t b =
      w.add_body(Vec3(0.1, g.sleeper_y0() + 0.02, top + r + 0.01), Quat::Identity(), m,
                 Vec3::Constant(0.4 * m * r * r), {Vec3::Zero()}, {r}, mat);
  w.settings().gravity = Vec3(0, 0, -10.0);
  w.settings().damping = 0.7;
  double z_min = w.bodies().x[b].z(), v_max = 0.0;
  while (w.time() < 0.15) {
    w.step();
    z_min = std::min(z_min, w.bodies().x[b].z());
    v_max = std::max(v_max, w.bodies().v[b].norm());
  }
  // Hertz under its own weight: d = (3 m g / (4 E* sqrt(r)))^(2/3), E* = E / (2 (1 - nu^2)).
  const double e_star = 2.0 * 28e9 * 1.25 / (2.0 * (1.0 - 0.0625));
  const double d = std::pow(3.0 * m * 10.0 / (4.0 * e_star * std::sqrt(r)), 2.0 / 3.0);
  EXPECT_NEAR(w.bodies().x[b].z(), top + r - d, 0.02 * d);
  // The impact from 10 mm (v = sqrt(2 g h)) dents it by at most Hertz's peak overlap,
  // (15 m v^2 / (16 E* sqrt(r)))^(2/5); damping only lowers it.
  const double v_in = std::sqrt(2.0 * 10.0 * 0.01);
  const double d_impact = std::pow(15.0 * m * v_in * v_in / (16.0 * e_star * std::sqrt(r)), 0.4);
  EXPECT_GT(z_min, top + r - 1.01 * d_impact);
  // It fell 10 mm: about 0.45 m/s, never the blow-up an open shell gave.
  EXPECT_LT(v_max, 0.5);
  EXPECT_LT(w.bodies().v[b].norm(), 1e-3);
  // It weighs on the sleeper: the force on the wall points down and equals m g.
  EXPECT_NEAR(w.walls()[s].force.z(), -m * 10.0, 1e-3 * m * 10.0);
}

}  // namespace
}  // namespace boxdem::scenario
