// Closed-form checks of the contact bond and the compression-only linear contact
// (solver/laws/contact_bond.hpp): which spring acts in tension and compression, no slip while
// bonded, the step of a tensile or shear break, and Coulomb friction (with its slip energy) after.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/laws/contact_bond.hpp"

namespace boxdem::laws {
namespace {

// The paper's soft pad (Table 3): contact bond and linear springs both 500.1 N/m, friction 0.5.
ContactBondParams pad_params() {
  ContactBondParams p;
  p.linear = {500.1, 500.1, 0.5, {}};
  p.kn_N_per_m = 500.1;
  p.ks_N_per_m = 500.1;
  return p;
}

Vec3 tilted_normal() {
  return Vec3(-0.2, 1.0, 0.7).normalized();
}

// With dt = 1 the velocities are the increments.
ContactKinematics shear_by(const Vec3& n, const Vec3& du) {
  ContactKinematics k;
  k.normal = n;
  k.rel_velocity_m_s = du;
  return k;
}

void expect_vec_near(const Vec3& a, const Vec3& b, double tol) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << "a = " << a.transpose() << "\nb = " << b.transpose();
}

// ---- compression-only linear -----------------------------------------------------------------

TEST(LinearCompressionOnly, CarriesNoTension) {
  const CompressionLinearParams p{1e3, 800.0, 0.5, {}};
  const Vec3 n = tilted_normal();
  ShearHistory h{Vec3(0.1, 0.0, 0.0), n};  // some history from before the gap opened
  for (double gap : {1e-9, 1e-6, 1e-3}) {
    const LinearContactResult r =
        linear_compression_only_step(p, h, shear_by(n, 1e-6 * n.unitOrthogonal()), -gap, 1.0);
    EXPECT_EQ(r.force_on_a_N.norm(), 0.0);
    EXPECT_EQ(r.normal_force_N, 0.0);
    EXPECT_EQ(r.state.fs_N.norm(), 0.0);  // the contact is inactive: history dropped
  }
  const LinearContactResult touching =
      linear_compression_only_step(p, h, shear_by(n, Vec3::Zero()), 0.0, 1.0);
  EXPECT_EQ(touching.force_on_a_N.norm(), 0.0);
}

TEST(LinearCompressionOnly, NormalForceIsKnTimesOverlap) {
  const CompressionLinearParams p{1e3, 800.0, 0.5, {}};
  const Vec3 n = tilted_normal();
  const double d = 2.5e-5;
  const LinearContactResult r =
      linear_compression_only_step(p, ShearHistory{}, shear_by(n, Vec3::Zero()), d, 1.0);
  EXPECT_DOUBLE_EQ(r.normal_force_N, 1e3 * d);
  expect_vec_near(r.force_on_a_N, -1e3 * d * n, 1e-15);  // a is pushed away from b
}

TEST(LinearCompressionOnly, FrictionCapsShearAndCountsSlipEnergy) {
  const CompressionLinearParams p{1e3, 800.0, 0.5, {}};
  const Vec3 n = tilted_normal();
  const Vec3 t = n.unitOrthogonal();
  const double d = 1e-4;  // F_n = 0.1 N, cap 0.05 N
  const double cap = 0.5 * 1e3 * d;
  const double du = 1e-5;  // 8e-3 N a step: elastic for 6 steps, then slip
  ShearHistory h;
  double slip_energy = 0.0;
  const int steps = 40;
  LinearContactResult r;
  for (int i = 1; i <= steps; ++i) {
    r = linear_compression_only_step(p, h, shear_by(n, du * t), d, 1.0);
    h = r.state;
    slip_energy += r.slip_energy_J;
    const double elastic = 800.0 * du * i;
    EXPECT_NEAR(r.state.fs_N.norm(), std::min(elastic, cap), 1e-15) << "step " << i;
    EXPECT_EQ(r.sliding, elastic > cap) << "step " << i;
  }
  // a is dragged along +t by at most mu F_n.
  expect_vec_near(r.force_on_a_N, -1e3 * d * n + cap * t, 1e-15);
  // Energy dissipated = cap x (total displacement - elastic displacement at the cap).
  const double expected = cap * (steps * du - cap / 800.0);
  EXPECT_NEAR(slip_energy, expected, 1e-12 * expected);
}

TEST(LinearCompressionOnly, ShearHistoryTurnsWithTheContactPlane) {
  const CompressionLinearParams p{1e3, 800.0, 0.5, {}};
  const Vec3 n0 = tilted_normal();
  const Vec3 t = n0.unitOrthogonal();
  LinearContactResult r =
      linear_compression_only_step(p, ShearHistory{}, shear_by(n0, 2e-5 * t), 1e-4, 1.0);
  const Vec3 f0 = r.force_on_a_N;
  const Vec3 axis = Vec3(0.3, -1.0, 0.2).normalized();
  const int steps = 1000;
  const double dt = 0.3 / steps;
  for (int i = 1; i <= steps; ++i) {
    ContactKinematics k;
    k.normal = Eigen::AngleAxisd(i * dt, axis) * n0;
    k.omega_a_rad_s = k.omega_b_rad_s = axis;
    r = linear_compression_only_step(p, r.state, k, 1e-4, dt);
  }
  EXPECT_NEAR(r.state.fs_N.norm(), 800.0 * 2e-5, 1e-12 * 800.0 * 2e-5);
  expect_vec_near(r.force_on_a_N, Eigen::AngleAxisd(0.3, axis) * f0, 1e-6 * f0.norm());
}

// ---- contact bond ------------------------------------------------------------------------------

TEST(ContactBond, TensionUsesTheBondStiffnessCompressionTheLinear) {
  ContactBondParams p = pad_params();
  p.kn_N_per_m = 321.0;  // differ from the linear spring, to see which acts
  const Vec3 n = tilted_normal();
  const double u = 3e-5;
  const ContactBondResult tension =
      contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), -u, 1.0);
  EXPECT_DOUBLE_EQ(tension.normal_force_N, -321.0 * u);
  expect_vec_near(tension.force_on_a_N, 321.0 * u * n, 1e-15);  // a pulled towards b
  EXPECT_DOUBLE_EQ(tension.kn_N_per_m, 321.0);
  const ContactBondResult compression =
      contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), u, 1.0);
  EXPECT_DOUBLE_EQ(compression.normal_force_N, 500.1 * u);
  EXPECT_DOUBLE_EQ(compression.kn_N_per_m, 500.1);
  // The bond itself carries no compression: its stiffness does not enter there.
  p.kn_N_per_m = 9e9;
  EXPECT_DOUBLE_EQ(
      contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), u, 1.0).normal_force_N,
      500.1 * u);
}

// Tension stiffening (issue 30): in separation s = -d the bond's normal force follows the
// densifying law k s / (1 - s/sc)^2 up to the knee and its tangent beyond, its tangent is the
// derivative, and the energy the integral; unset, it is the linear bond to the bit.
TEST(ContactBond, TensionStiffeningFollowsItsClosedForm) {
  ContactBondParams p = pad_params();
  p.kn_N_per_m = 321.0;
  const Vec3 n = tilted_normal();
  const ContactBondParams linear = p;
  const double sc = 1e-3, knee = 0.9;
  p.stiffen_tension = make_densification(sc, knee);
  for (double s : {1e-6, 2e-4, 5e-4, 8.9e-4}) {
    const ContactBondResult r =
        contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), -s, 1.0);
    const double u = 1.0 - s / sc;
    EXPECT_NEAR(r.normal_force_N, -321.0 * s / (u * u), 1e-12 * 321.0 * s / (u * u)) << s;
    EXPECT_NEAR(r.kn_N_per_m, 321.0 * (1.0 + s / sc) / (u * u * u), 1e-9 * r.kn_N_per_m) << s;
    // Energy: the integral of the force, k sc^2 (1/u + ln u - 1).
    const double e = 321.0 * sc * sc * (1.0 / u + std::log(u) - 1.0);
    EXPECT_NEAR(contact_bond_strain_energy(p, r.state, -s), e, 1e-9 * e) << s;
    const ContactBondResult lin =
        contact_bond_step(linear, make_contact_bond(n), shear_by(n, Vec3::Zero()), -s, 1.0);
    EXPECT_EQ(lin.normal_force_N, -321.0 * s);
    EXPECT_EQ(lin.kn_N_per_m, 321.0);
  }
  // Past the knee: linear with the knee's tangent, (1 + knee) / (1 - knee)^3 k = 1900 k, never a
  // pole however far the pair is pulled.
  const double s_knee = knee * sc;
  const double f_knee = 321.0 * s_knee / ((1 - knee) * (1 - knee));
  const double k_knee = 321.0 * (1 + knee) / ((1 - knee) * (1 - knee) * (1 - knee));
  for (double s : {1.2e-3, 5e-3}) {
    const ContactBondResult r =
        contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), -s, 1.0);
    EXPECT_NEAR(r.normal_force_N, -(f_knee + k_knee * (s - s_knee)), 1e-9 * f_knee) << s;
    EXPECT_NEAR(r.kn_N_per_m, k_knee, 1e-9 * k_knee);
    EXPECT_TRUE(std::isfinite(r.normal_force_N));
  }
  // Compression is not its business.
  const ContactBondResult c =
      contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), 2e-4, 1.0);
  EXPECT_DOUBLE_EQ(c.normal_force_N, 500.1 * 2e-4);
}

TEST(ContactBond, PadIsEquallyStiffInTensionAndCompression) {
  const ContactBondParams p = pad_params();
  const Vec3 n = Vec3::UnitZ();
  for (double u : {1e-6, 1e-4}) {
    const double c = contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), u, 1.0)
                         .normal_force_N;
    const double t = contact_bond_step(p, make_contact_bond(n), shear_by(n, Vec3::Zero()), -u, 1.0)
                         .normal_force_N;
    EXPECT_DOUBLE_EQ(c, -t);
  }
}

TEST(ContactBond, IntactBondDoesNotSlip) {
  const ContactBondParams p = pad_params();
  const Vec3 n = tilted_normal();
  const Vec3 t = n.unitOrthogonal();
  const double d = 1e-5;  // F_n = 5e-3 N: mu F_n = 2.5e-3 N, passed after one step
  ContactBondState s = make_contact_bond(n);
  ContactBondResult r;
  for (int i = 1; i <= 50; ++i) {
    r = contact_bond_step(p, s, shear_by(n, 1e-5 * t), d, 1.0);
    s = r.state;
    EXPECT_FALSE(r.sliding);
    EXPECT_NEAR(r.state.fs_N.norm(), 500.1 * 1e-5 * i, 1e-15);
  }
  EXPECT_GT(r.state.fs_N.norm(), 50 * p.linear.friction * r.normal_force_N);
  EXPECT_EQ(r.slip_energy_J, 0.0);
  // In tension too.
  r = contact_bond_step(p, s, shear_by(n, 1e-5 * t), -d, 1.0);
  EXPECT_NEAR(r.state.fs_N.norm(), 500.1 * 1e-5 * 51, 1e-15);
}

TEST(ContactBond, BreaksAtTheTensileStrengthAndThenCarriesNoTension) {
  ContactBondParams p = pad_params();
  p.tensile_strength_N = 1e-2;
  const Vec3 n = tilted_normal();
  // The gap opens by strength / (k 100.37) a step: intact after 100 steps, broken at 101.
  const double dgap = 1e-2 / (500.1 * 100.37);
  ContactBondState s = make_contact_bond(n);
  int broke_at = -1;
  ContactBondResult r, before;
  for (int i = 1; i <= 300 && broke_at < 0; ++i) {
    r = contact_bond_step(p, s, shear_by(n, Vec3::Zero()), -dgap * i, 1.0);
    if (!r.state.bonded)
      broke_at = i;
    else
      before = r;
    s = r.state;
  }
  ASSERT_EQ(broke_at, 101);
  EXPECT_EQ(r.failure, BondFailure::kTension);
  EXPECT_NEAR(before.tensile_force_N, 1e-2 * 100.0 / 100.37, 1e-15);
  EXPECT_NEAR(r.tensile_force_N, 1e-2 * 101.0 / 100.37, 1e-15);
  EXPECT_LT(before.tensile_force_N, p.tensile_strength_N);
  EXPECT_EQ(r.force_on_a_N.norm(), 0.0);
  EXPECT_EQ(r.state.fs_N.norm(), 0.0);
  const double held = 0.5 * 500.1 * std::pow(dgap * 101, 2);  // the bond spring's energy
  EXPECT_NEAR(r.break_energy_J, held, 1e-12 * held);
  // Unbonded: nothing in tension, the linear spring in compression.
  EXPECT_EQ(contact_bond_step(p, s, shear_by(n, Vec3::Zero()), -1e-7, 1.0).force_on_a_N.norm(),
            0.0);
  const ContactBondResult back = contact_bond_step(p, s, shear_by(n, Vec3::Zero()), 1e-6, 1.0);
  EXPECT_DOUBLE_EQ(back.normal_force_N, 500.1 * 1e-6);
  EXPECT_EQ(back.failure, BondFailure::kNone);
}

TEST(ContactBond, BreaksAtTheShearStrengthAndThenFrictionCapsShear) {
  ContactBondParams p = pad_params();
  p.shear_strength_N = 2e-2;
  const Vec3 n = tilted_normal();
  const Vec3 t = n.unitOrthogonal();
  const double d = 2e-5;                      // F_n = 0.010002 N in compression
  const double cap = 0.5 * 500.1 * d;         // 5.0e-3 N, well below the shear strength
  const double du = 2e-2 / (500.1 * 100.37);  // |F_s| = strength x i / 100.37
  ContactBondState s = make_contact_bond(n);
  int broke_at = -1;
  ContactBondResult r, before;
  for (int i = 1; i <= 300 && broke_at < 0; ++i) {
    r = contact_bond_step(p, s, shear_by(n, du * t), d, 1.0);
    if (!r.state.bonded)
      broke_at = i;
    else
      before = r;
    s = r.state;
  }
  ASSERT_EQ(broke_at, 101);
  EXPECT_EQ(r.failure, BondFailure::kShear);
  EXPECT_NEAR(before.shear_force_N, 2e-2 * 100.0 / 100.37, 1e-15);
  EXPECT_NEAR(r.shear_force_N, 2e-2 * 101.0 / 100.37, 1e-15);
  // The pair is in compression: the shear force drops to the Coulomb limit at once, with no slip
  // in this step; the energy the shear spring loses is reported as the break's.
  EXPECT_FALSE(r.sliding);
  EXPECT_EQ(r.slip_energy_J, 0.0);
  EXPECT_NEAR(r.state.fs_N.norm(), cap, 1e-15);
  EXPECT_DOUBLE_EQ(r.normal_force_N, 500.1 * d);
  const double released = (std::pow(r.shear_force_N, 2) - cap * cap) / (2 * 500.1);
  EXPECT_NEAR(r.break_energy_J, released, 1e-12 * released);
  // Further shear slides at mu F_n.
  for (int i = 0; i < 20; ++i) {
    r = contact_bond_step(p, s, shear_by(n, du * t), d, 1.0);
    s = r.state;
    EXPECT_TRUE(r.sliding);
    EXPECT_NEAR(r.state.fs_N.norm(), cap, 1e-15);
    EXPECT_NEAR(r.slip_energy_J, cap * du, 1e-12 * cap * du);
  }
  expect_vec_near(r.force_on_a_N, -500.1 * d * n + cap * t, 1e-15);
}

TEST(ContactBond, ShearBreakInTensionLeavesNoForce) {
  ContactBondParams p = pad_params();
  p.shear_strength_N = 1e-3;
  const Vec3 n = tilted_normal();
  const ContactBondResult r = contact_bond_step(p, make_contact_bond(n),
                                                shear_by(n, 1e-5 * n.unitOrthogonal()), -1e-6, 1.0);
  EXPECT_EQ(r.failure, BondFailure::kShear);
  EXPECT_FALSE(r.state.bonded);
  EXPECT_EQ(r.force_on_a_N.norm(), 0.0);
}

TEST(ContactBond, UnbreakableNeverBreaks) {
  const ContactBondParams p = pad_params();  // strengths 1e60, as the paper's pad
  const Vec3 n = tilted_normal();
  ContactBondState s = make_contact_bond(n);
  for (int i = 1; i <= 100; ++i) {
    const ContactBondResult r =
        contact_bond_step(p, s, shear_by(n, 1e-2 * n.unitOrthogonal()), -1e-2 * i, 1.0);
    ASSERT_TRUE(r.state.bonded);
    s = r.state;
  }
}

}  // namespace
}  // namespace boxdem::laws
