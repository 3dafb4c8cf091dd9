// The automatic time step against closed form: the rotational bound is the largest eigenvalue of
// I^-1/2 K I^-1/2, not the trace of K over the smallest moment, and a clump stepped at it keeps
// its energy; every step is tallied under the bound that set it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "solver/dynamics/stability.hpp"
#include "solver/model/world.hpp"

namespace boxdem {
namespace {

TEST(Stability, LeverSpringAboutEachPrincipalAxis) {
  const double k = 3e5, a = 0.04;
  const Vec3 I(1.0, 2.0, 4.0);
  Mat3 K = Mat3::Zero();
  dynamics::add_lever_spring(K, k, Vec3(a, 0, 0));
  // A spring on the x axis resists turns about y and z only: k a^2 against I_y and I_z.
  EXPECT_NEAR(dynamics::max_rotational_omega2(K, Quat::Identity(), I), k * a * a / 2.0,
              1e-9 * k * a * a);
  // Turned 90 degrees about z, the world x axis is the body's -y: the spring now turns the body
  // about its x and z axes, and the softest moment I_x = 1 gives the highest frequency.
  const Quat q(Eigen::AngleAxisd(0.5 * kPi, Vec3::UnitZ()));
  EXPECT_NEAR(dynamics::max_rotational_omega2(K, q, I), k * a * a / 1.0, 1e-9 * k * a * a);
  // A third of a turn about (1,1,1) maps body x -> world y, y -> z, z -> x. A spring on the
  // world y axis is then on the body x axis, turning it about y and z: k a^2 / I_y. The same
  // turn with the frame transposed would put it on body z and give k a^2 / I_x.
  Mat3 Ky = Mat3::Zero();
  dynamics::add_lever_spring(Ky, k, Vec3(0, a, 0));
  const Quat q3(Eigen::AngleAxisd(2.0 * kPi / 3.0, Vec3(1, 1, 1).normalized()));
  ASSERT_NEAR((q3 * Vec3::UnitX() - Vec3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(dynamics::max_rotational_omega2(Ky, q3, I), k * a * a / 2.0, 1e-9 * k * a * a);
}

// The directional lever spring against its closed form: a spring kn along n and ks across it,
// at lever rho, resists a small turn theta with the torque rho x (S (theta x rho)), S = kn n n^T
// + ks (1 - n n^T); on a sphere's surface (rho parallel to n) only ks acts, however stiff kn.
TEST(Stability, DirectionalLeverSpringIsTheContactsRotationalStiffness) {
  const double kn = 1.37e6, ks = 1.2e3;
  const Vec3 n = Vec3(0.3, -0.5, 0.8).normalized();
  const Vec3 rho = Vec3(0.004, 0.002, -0.003);
  Mat3 K = Mat3::Zero();
  dynamics::add_lever_spring(K, kn, ks, rho, n);
  const Mat3 S = kn * n * n.transpose() + ks * (Mat3::Identity() - n * n.transpose());
  for (const Vec3& theta : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.2, -0.7, 0.4)}) {
    const Vec3 torque = rho.cross(S * theta.cross(rho));
    EXPECT_LE((K * theta - torque).norm(), 1e-12 * torque.norm() + 1e-300) << theta.transpose();
  }
  // A 1.65 mm sphere bonded at its surface: the turn is resisted by ks r^2 only.
  const double r = 1.65e-3;
  Mat3 Ks = Mat3::Zero();
  dynamics::add_lever_spring(Ks, kn, ks, r * n, n);
  const double I = 0.4 * 2.63e-5 * r * r;
  EXPECT_NEAR(dynamics::max_rotational_omega2(Ks, Quat::Identity(), Vec3(I, I, I)), ks * r * r / I,
              1e-9 * ks * r * r / I);
  // The isotropic bound with k = kn charges kn r^2: a step sqrt(kn / ks) = 34 times smaller.
  Mat3 Ki = Mat3::Zero();
  dynamics::add_lever_spring(Ki, kn, r * n);
  EXPECT_NEAR(dynamics::max_rotational_omega2(Ki, Quat::Identity(), Vec3(I, I, I)) /
                  dynamics::max_rotational_omega2(Ks, Quat::Identity(), Vec3(I, I, I)),
              kn / ks, 1e-6 * kn / ks);
}

// A two-pebble rod (pebbles of radius r at +-a along its long axis) lies on a linear floor. Each
// floor contact is at rho = (+-a, 0, -r) from the centre of mass, so the isotropic springs give
// K = 2 k diag(r^2, a^2 + r^2, a^2) with k = max(kn, ks) = kn. With I_x = 5e-5 the roll about
// the long axis is the fastest mode: omega^2 = 2 k r^2 / I_x = 4 k. The old scalar bound
// charged 2 (kn + ks) (a + r)^2 to I_x: 216 kn, a step sqrt(54) = 7.3 times smaller.
struct Rod {
  World w;
  std::uint32_t body = 0;
  double k = 0.0;
};

Rod make_rod(double safety = 0.5) {
  Rod rod;
  World& w = rod.w;
  w.settings().dt.safety = safety;
  w.settings().dt.max_s = 1.0;
  w.settings().gravity = Vec3(0, 0, -10.0);
  w.settings().dt.impact_steps = 0.0;
  w.settings().track_energy = true;
  Material m;
  const int mat = w.add_material(m);
  const double kn = 2e7, ks = 1e7;
  rod.k = std::max(kn, ks);
  w.contact_table().set_linear(mat, mat, kn, ks, 0.5);
  Wall floor;
  floor.facets.push_back(Facet{});
  floor.material = static_cast<std::uint16_t>(mat);
  w.add_wall(floor);
  const double a = 0.05, r = 0.01;
  // Resting on both springs from the first step (each carries half the weight).
  rod.body =
      w.add_body(Vec3(0, 0, r - 0.5 * 10.0 / kn), Quat::Identity(), 1.0, Vec3(5e-5, 1e-2, 1e-2),
                 {Vec3(-a, 0, 0), Vec3(a, 0, 0)}, {r, r}, static_cast<std::uint16_t>(mat));
  return rod;
}

TEST(TimeStep, RodOnFloorIsBoundByItsRollNotByItsLength) {
  Rod rod = make_rod();
  rod.w.step();
  // The floor contact point sits at r - overlap / 2 below the pebble centre, and each spring
  // carries half the weight: overlap = 5 N / kn.
  const double lever = 0.01 - 0.5 * 5.0 / 2e7;
  const double omega2 = 2.0 * rod.k * lever * lever / 5e-5;
  const double expected = rod.w.settings().dt.safety / std::sqrt(omega2);
  EXPECT_NEAR(rod.w.dt(), expected, 1e-12 * expected);
  EXPECT_EQ(rod.w.step_limit(), StepLimit::kRotation);
  EXPECT_EQ(rod.w.steps_by_limit()[static_cast<std::size_t>(StepLimit::kRotation)], 1u);
}

// A slow roll about the long axis and a tilt: both springs stay loaded, so the fastest mode (the
// roll on the springs) is excited at every step. Returns the largest error of the energy
// balance over the first 20k and the last 80k of 100k steps, and the motion's energy.
struct Rocking {
  double early = 0.0, late = 0.0, motion = 0.0;
  std::uint64_t rotation_steps = 0, steps = 0;
};

Rocking rock(double safety) {
  Rod rod = make_rod(safety);
  const Vec3 omega(0.02, 0.01, 0.0);
  rod.w.bodies().L[rod.body] = Vec3(5e-5 * omega.x(), 1e-2 * omega.y(), 0.0);
  rod.w.step();
  const double e0 = rod.w.current_energies().balance();
  Rocking out;
  out.motion = 0.5 * (5e-5 * omega.x() * omega.x() + 1e-2 * omega.y() * omega.y());
  for (int i = 0; i < 100000; ++i) {
    rod.w.step();
    const double err = std::abs(rod.w.current_energies().balance() - e0);
    double& worst = i < 20000 ? out.early : out.late;
    worst = std::max(worst, err);
  }
  out.rotation_steps = rod.w.steps_by_limit()[static_cast<std::size_t>(StepLimit::kRotation)];
  out.steps = rod.w.steps();
  return out;
}

TEST(TimeStep, RodRockedAtTheBoundKeepsItsEnergy) {
  // Half-step velocities make the measured balance oscillate by O((omega dt)^2) of the energy in
  // the fast mode; an unstable step makes it grow without bound instead.
  const Rocking ok = rock(0.5);
  EXPECT_LT(ok.late, 1.2 * ok.early);
  EXPECT_LT(ok.late, ok.motion);
  // It never left the floor: every step was set by the roll.
  EXPECT_EQ(ok.rotation_steps, ok.steps);
  // The check can see instability: the true roll frequency, with its coupling to translation,
  // is sqrt(3/4) of the bound (2 ks (1/m + r^2/I_x) against 2 kn r^2/I_x), so safety 3 puts
  // omega dt at 2.6, past central differences' limit of 2.
  const Rocking bad = rock(3.0);
  EXPECT_GT(bad.late, 1e3 * bad.motion);
}

}  // namespace
}  // namespace boxdem
