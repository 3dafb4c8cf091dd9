// World::max_speed, which a box test's peak body speed and its instability guard read: after each
// step it is the fastest body's speed, here in closed form for bodies that touch nothing (central
// differences give v = v0 + g n dt exactly in the falling component, up to rounding).
#include <gtest/gtest.h>

#include <cmath>

#include "solver/model/world.hpp"

namespace boxdem {
namespace {

TEST(MaxSpeed, IsTheFastestBodysSpeedAfterEveryStep) {
  World w;
  const double g = 9.81, dt = 1e-4;
  w.settings().gravity = Vec3(0, 0, -g);
  w.settings().damping = 0.0;
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = dt;
  Material m;
  m.name = "quartz";
  const auto mat = static_cast<std::uint16_t>(w.add_material(m));
  // Far apart: no contact. One falls from rest; the other moves sideways at 0.5 m/s and falls.
  const auto a = w.add_sphere(Vec3(0, 0, 10), 0.01, mat);
  const auto b = w.add_sphere(Vec3(5, 0, 10), 0.01, mat);
  w.bodies().v[b] = Vec3(0.5, 0, 0);
  const auto c = w.add_sphere(Vec3(-5, 0, 10), 0.01, mat);
  w.bodies().flags[c] |= kNoGravity;  // at rest, weightless: never the fastest
  (void)a;
  for (int n = 1; n <= 2000; ++n) {
    w.step();
    const double vz = g * n * dt;
    const double expected = std::hypot(0.5, vz);  // body b
    ASSERT_NEAR(w.max_speed(), expected, 1e-12 * (1.0 + expected)) << "step " << n;
    ASSERT_GT(w.max_speed(), w.bodies().v[a].norm());
  }
  EXPECT_NEAR(w.max_speed(), std::hypot(0.5, g * 0.2), 1e-9);
  EXPECT_EQ(w.bodies().v[c].norm(), 0.0);
}

}  // namespace
}  // namespace boxdem
