// Rigid rotation and local damping against closed form: the torque-free asymmetric top (bounded
// energy and momentum errors, the intermediate-axis flip period from Jacobi's elliptic solution),
// free fall under damping, and the restitution of a damped 1-DOF spring.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "solver/model/world.hpp"

namespace boxdem {
namespace {

// Complete elliptic integral of the first kind K(k) by the arithmetic-geometric mean.
double elliptic_k(double k) {
  double a = 1.0, b = std::sqrt(1.0 - k * k);
  for (int i = 0; i < 60 && std::abs(a - b) > 1e-16 * a; ++i) {
    const double an = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = an;
  }
  return kPi / (2.0 * a);
}

TEST(RigidBody, TorqueFreeAsymmetricTop) {
  World w;
  w.settings().gravity = Vec3::Zero();
  Material m;
  m.elastic = {28e9, 0.25, false};
  const int mat = w.add_material(m);
  const Vec3 I(1.0, 2.0, 3.0);  // I1 < I2 < I3 (kg m^2)
  const auto b = w.add_body(Vec3::Zero(), Quat::Identity(), 1.0, I, {Vec3::Zero()}, {0.1},
                            static_cast<std::uint16_t>(mat));
  // Spin mostly about the intermediate axis with a small component on the major axis.
  const Vec3 w_body(0.0, 1.0, 0.05);
  w.bodies().L[b] = I.cwiseProduct(w_body);
  w.bodies().omega[b] = w_body;
  const double E0 = 0.5 * w_body.dot(I.cwiseProduct(w_body));
  const Vec3 L0 = w.bodies().L[b];
  const double M2 = L0.squaredNorm();
  ASSERT_GT(M2, 2 * E0 * I[1]);  // Landau & Lifshitz's case M^2 > 2 E I2
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 0.01 / w_body.norm();

  // Closed form (Landau & Lifshitz, Mechanics, section 37): omega_2 ~ sn(tau, k) with
  // tau = t sqrt((I3 - I2)(M^2 - 2 E I1) / (I1 I2 I3)); the period of omega is 4 K(k) in tau.
  const double I1 = I[0], I2 = I[1], I3 = I[2];
  const double k2 = (I2 - I1) * (2 * E0 * I3 - M2) / ((I3 - I2) * (M2 - 2 * E0 * I1));
  const double lambda = std::sqrt((I3 - I2) * (M2 - 2 * E0 * I1) / (I1 * I2 * I3));
  const double period = 4.0 * elliptic_k(std::sqrt(k2)) / lambda;

  double max_e_err = 0.0, max_l_err = 0.0, max_e_err_first_half = 0.0;
  std::vector<double> crossings;  // upward zero crossings of the body-frame omega_2
  double prev_w2 = w_body.y();
  for (int s = 0; s < 100000; ++s) {
    w.step();
    const Mat3 R = w.rotation(b);
    const Vec3 wb = R.transpose() * w.bodies().omega[b];
    const double E = 0.5 * wb.dot(I.cwiseProduct(wb));
    max_e_err = std::max(max_e_err, std::abs(E - E0) / E0);
    if (s == 50000) max_e_err_first_half = max_e_err;
    max_l_err = std::max(max_l_err, (w.bodies().L[b] - L0).norm() / L0.norm());
    if (prev_w2 < 0.0 && wb.y() >= 0.0) {
      crossings.push_back(w.time() - w.dt() * wb.y() / (wb.y() - prev_w2));
    }
    prev_w2 = wb.y();
  }
  EXPECT_LT(max_e_err, 1e-3);
  EXPECT_LT(max_l_err, 1e-12);
  ASSERT_GE(crossings.size(), 3u);
  const double measured = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  EXPECT_NEAR(measured / period, 1.0, 0.02) << "period " << period << " measured " << measured;
  // Bounded, not drifting: the second half adds nothing beyond the first half's excursion.
  EXPECT_LE(max_e_err, 1.01 * max_e_err_first_half);
  std::printf("energy error max %.2e (first half %.2e), |L| error %.2e, period %.4f vs %.4f\n",
              max_e_err, max_e_err_first_half, max_l_err, measured, period);
}

TEST(LocalDamping, FreeFallAcceleratesAtOneMinusAlphaG) {
  World w;
  w.settings().gravity = Vec3(0, 0, -10.0);
  w.settings().damping = 0.7;
  Material m;
  const int mat = w.add_material(m);
  const auto b = w.add_sphere(Vec3(0, 0, 10), 0.01, static_cast<std::uint16_t>(mat));
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 1e-4;
  w.step();  // at rest the damping has no sign to act on
  const double v1 = w.bodies().v[b].z();
  w.run_steps(1000);
  const double a = (w.bodies().v[b].z() - v1) / (1000 * 1e-4);
  EXPECT_NEAR(a / (-10.0 * 0.3), 1.0, 1e-9);
}

// Density scaling (set_inertial_mass): gravity pulls on the true mass, inertia is the scaled one,
// so a free body falls at g m_true / m; the motion it had carries over, the total mass stays the
// true one, and a spin about a principal axis keeps its angular velocity.
TEST(ScaledInertia, FallsAtTrueWeightOverScaledMassAndKeepsItsMotion) {
  World w;
  w.settings().gravity = Vec3(0, 0, -10.0);
  Material m;
  const int mat = w.add_material(m);
  const auto b = w.add_sphere(Vec3(0, 0, 10), 0.01, static_cast<std::uint16_t>(mat));
  const double m_true = w.bodies().mass[b];
  const Vec3 I_true = w.bodies().inertia[b];
  w.bodies().v[b] = Vec3(0.3, 0, 0);
  w.bodies().L[b] = I_true.cwiseProduct(Vec3(0, 0, 2.0));
  w.bodies().omega[b] = Vec3(0, 0, 2.0);
  w.set_inertial_mass(b, 25.0 * m_true, 25.0 * I_true);
  EXPECT_EQ(w.bodies().v[b], Vec3(0.3, 0, 0));
  EXPECT_NEAR(w.bodies().omega[b].z(), 2.0, 1e-12);
  EXPECT_NEAR(w.bodies().L[b].z(), 25.0 * I_true.z() * 2.0, 1e-12 * I_true.z());
  EXPECT_EQ(w.total_mass(), m_true);
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 1e-4;
  w.run_steps(1000);
  EXPECT_NEAR(w.bodies().v[b].z() / (-10.0 / 25.0 * 0.1), 1.0, 1e-9);
  EXPECT_NEAR(w.bodies().v[b].x(), 0.3, 1e-15);
  EXPECT_NEAR(w.bodies().omega[b].z(), 2.0, 1e-12);
  EXPECT_THROW(w.set_inertial_mass(b, 0.0, I_true), std::invalid_argument);
  EXPECT_THROW(w.set_inertial_mass(b + 1, m_true, I_true), std::invalid_argument);
  // Weighing the scaled mass too (a density-scaled body), it falls at g.
  w.set_gravity_mass(b, 25.0 * m_true);
  EXPECT_EQ(w.total_mass(), 25.0 * m_true);
  const double v0 = w.bodies().v[b].z();
  w.run_steps(1000);
  EXPECT_NEAR((w.bodies().v[b].z() - v0) / (-10.0 * 0.1), 1.0, 1e-9);
  EXPECT_THROW(w.set_gravity_mass(b, -1.0), std::invalid_argument);
}

TEST(LocalDamping, SpringLosesSpeedEachHalfCycle) {
  World w;
  w.settings().gravity = Vec3::Zero();
  const double alpha = 0.7;
  w.settings().damping = alpha;
  Material m;
  const int mat = w.add_material(m);
  w.contact_table().set_linear(mat, mat, 1e5, 1e5, 0.0);
  Wall floor;
  floor.facets.push_back(Facet{});
  floor.material = static_cast<std::uint16_t>(mat);
  w.add_wall(floor);
  const double R = 0.01;
  const auto b = w.add_sphere(Vec3(0, 0, R), R, static_cast<std::uint16_t>(mat));
  w.bodies().v[b] = Vec3(0, 0, -0.1);
  w.settings().dt.automatic = false;
  w.settings().dt.fixed_s = 1e-6;
  while (w.bodies().x[b].z() <= R + 1e-9 || w.bodies().v[b].z() < 0) w.step();
  const double ratio = w.bodies().v[b].z() / 0.1;
  EXPECT_NEAR(ratio, std::sqrt((1 - alpha) / (1 + alpha)), 2e-3);
  EXPECT_NEAR(ratio, 0.420, 1e-3);
}

}  // namespace
}  // namespace boxdem
