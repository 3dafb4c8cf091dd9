// Closed-form checks of the parallel bond kernel (solver/laws/parallel_bond.hpp): stiffness of each
// of its four springs, objectivity under rigid rotation of the bonded pair, and the step at which
// it breaks under slowly increasing tension, shear, bending and twisting.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "solver/laws/parallel_bond.hpp"

namespace boxdem::laws {
namespace {

constexpr double kRa = 1.65e-3;  // the paper's pad sphere
constexpr double kRb = 2.0e-3;

ParallelBondParams params() {
  ParallelBondParams p;
  p.kn_Pa_per_m = 4.6e7;
  p.ks_Pa_per_m = 3.1e7;  // unlike kn, so that a mixed-up stiffness shows
  p.radius_multiplier = 0.8;
  return p;
}

// A normal off the axes, so that no component cancels by accident.
Vec3 tilted_normal() {
  return Vec3(1.0, 2.0, -0.5).normalized();
}

// Two unit vectors completing n to a right-handed frame.
void plane_axes(const Vec3& n, Vec3& t1, Vec3& t2) {
  t1 = n.unitOrthogonal();
  t2 = n.cross(t1);
}

// Kinematics that, with dt = 1, prescribe the relative increments directly.
ContactKinematics increments(const Vec3& n, const Vec3& du, const Vec3& dtheta) {
  ContactKinematics k;
  k.normal = n;
  k.rel_velocity_m_s = du;
  k.omega_a_rad_s = -0.5 * dtheta;
  k.omega_b_rad_s = 0.5 * dtheta;
  return k;
}

void expect_vec_near(const Vec3& a, const Vec3& b, double tol) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << "a = " << a.transpose() << "\nb = " << b.transpose();
}

TEST(ParallelBondSection, FollowsPotyondyCundall) {
  const ParallelBondParams p = params();
  const ParallelBondSection s = parallel_bond_section(p, kRb, kRa);
  const double r = 0.8 * kRa;
  EXPECT_DOUBLE_EQ(s.radius_m, r);
  EXPECT_DOUBLE_EQ(s.area_m2, kPi * r * r);
  EXPECT_DOUBLE_EQ(s.inertia_m4, kPi * r * r * r * r / 4.0);
  EXPECT_DOUBLE_EQ(s.polar_m4, kPi * r * r * r * r / 2.0);
  // A wall has infinite radius: the bond takes the pebble's.
  const ParallelBondSection w =
      parallel_bond_section(p, kRb, std::numeric_limits<double>::infinity());
  EXPECT_DOUBLE_EQ(w.radius_m, 0.8 * kRb);
}

class ParallelBondStiffness : public ::testing::Test {
 protected:
  ParallelBondParams p = params();
  ParallelBondSection sec = parallel_bond_section(p, kRa, kRb);
  Vec3 n = tilted_normal();
  Vec3 t1, t2;
  void SetUp() override { plane_axes(n, t1, t2); }

  // Applies the same increment `steps` times and returns the last result.
  ParallelBondResult drive(const Vec3& du, const Vec3& dtheta, int steps) {
    ParallelBondState s = make_parallel_bond(n);
    ParallelBondResult r;
    for (int i = 0; i < steps; ++i) {
      r = parallel_bond_step(p, sec, s, increments(n, du, dtheta), 1.0);
      s = r.state;
    }
    return r;
  }
};

TEST_F(ParallelBondStiffness, AxialIsKnA) {
  const double du = 3e-8;
  const ParallelBondResult r = drive(du * n, Vec3::Zero(), 10);
  const double expected = p.kn_Pa_per_m * sec.area_m2 * 10 * du;  // tension, pulls a towards b
  EXPECT_NEAR(r.state.fn_N, expected, 1e-13 * expected);
  expect_vec_near(r.force_on_a_N, expected * n, 1e-13 * expected);
  EXPECT_EQ(r.moment_on_a_Nm.norm(), 0.0);
  EXPECT_DOUBLE_EQ(r.kn_N_per_m, p.kn_Pa_per_m * sec.area_m2);
  // Compression: same stiffness, opposite sign.
  const ParallelBondResult c = drive(-du * n, Vec3::Zero(), 10);
  EXPECT_NEAR(c.state.fn_N, -expected, 1e-13 * expected);
}

TEST_F(ParallelBondStiffness, ShearIsKsA) {
  const double du = 2e-8;
  const Vec3 dir = (t1 + 2.0 * t2).normalized();
  const ParallelBondResult r = drive(du * dir, Vec3::Zero(), 10);
  const double expected = p.ks_Pa_per_m * sec.area_m2 * 10 * du;
  // b moves along +dir: the bond drags a along +dir and holds b back.
  expect_vec_near(r.force_on_a_N, expected * dir, 1e-13 * expected);
  expect_vec_near(r.state.fs_N, -expected * dir, 1e-13 * expected);
  EXPECT_NEAR(r.state.fn_N, 0.0, 1e-13 * expected);
  EXPECT_EQ(r.moment_on_a_Nm.norm(), 0.0);
}

TEST_F(ParallelBondStiffness, BendingIsKnI) {
  const double dth = 1e-5;
  const ParallelBondResult r = drive(Vec3::Zero(), dth * t2, 10);
  const double expected = p.kn_Pa_per_m * sec.inertia_m4 * 10 * dth;
  expect_vec_near(r.moment_on_a_Nm, expected * t2, 1e-13 * expected);
  expect_vec_near(r.state.mb_Nm, -expected * t2, 1e-13 * expected);
  EXPECT_NEAR(r.state.mt_Nm, 0.0, 1e-13 * expected);
  EXPECT_EQ(r.force_on_a_N.norm(), 0.0);
  EXPECT_DOUBLE_EQ(r.kbend_Nm_per_rad, p.kn_Pa_per_m * sec.inertia_m4);
}

TEST_F(ParallelBondStiffness, TwistingIsKsJ) {
  const double dth = 1e-5;
  const ParallelBondResult r = drive(Vec3::Zero(), dth * n, 10);
  const double expected = p.ks_Pa_per_m * sec.polar_m4 * 10 * dth;
  expect_vec_near(r.moment_on_a_Nm, expected * n, 1e-13 * expected);
  EXPECT_NEAR(r.state.mt_Nm, -expected, 1e-13 * expected);
  EXPECT_NEAR(r.state.mb_Nm.norm(), 0.0, 1e-13 * expected);
  EXPECT_DOUBLE_EQ(r.ktwist_Nm_per_rad, p.ks_Pa_per_m * sec.polar_m4);
}

TEST_F(ParallelBondStiffness, StrainEnergyIsHalfKUSquared) {
  const double du = 1e-7, dth = 1e-5;
  const ParallelBondResult r = drive(du * (n + t1), dth * (n + t2), 1);
  const double e = 0.5 * p.kn_Pa_per_m * sec.area_m2 * du * du +
                   0.5 * p.ks_Pa_per_m * sec.area_m2 * du * du +
                   0.5 * p.ks_Pa_per_m * sec.polar_m4 * dth * dth +
                   0.5 * p.kn_Pa_per_m * sec.inertia_m4 * dth * dth;
  EXPECT_NEAR(parallel_bond_strain_energy(p, sec, r.state), e, 1e-13 * e);
}

// A loaded bond turned rigidly with both pebbles: the bond must keep its load in its own frame,
// so in the world frame every force and moment turns by the same rotation, with no spurious part.
class ParallelBondRigidRotation : public ::testing::TestWithParam<Vec3> {};

TEST_P(ParallelBondRigidRotation, KeepsTheLoadInTheBondFrame) {
  const ParallelBondParams p = params();
  const ParallelBondSection sec = parallel_bond_section(p, kRa, kRb);
  const Vec3 n0 = tilted_normal();
  Vec3 t1, t2;
  plane_axes(n0, t1, t2);
  // Load it in tension, shear, bending and twist at once.
  ParallelBondResult r = parallel_bond_step(
      p, sec, make_parallel_bond(n0), increments(n0, 1e-7 * (n0 + t1), 1e-5 * (n0 + t2)), 1.0);
  const ParallelBondState loaded = r.state;
  const Vec3 f0 = r.force_on_a_N, m0 = r.moment_on_a_Nm;

  // Then rotate both pebbles together at omega about the contact point for total angle 1 rad.
  const Vec3 omega = GetParam().normalized() * 1.0;  // rad/s
  const int steps = 2000;
  const double dt = 1.0 / steps;
  ParallelBondState s = loaded;
  for (int i = 1; i <= steps; ++i) {
    ContactKinematics k;
    k.normal = Eigen::AngleAxisd(omega.norm() * i * dt, omega.normalized()) * n0;
    k.omega_a_rad_s = omega;
    k.omega_b_rad_s = omega;  // rigid: no relative velocity or spin
    r = parallel_bond_step(p, sec, s, k, dt);
    s = r.state;
  }
  const Mat3 rot = Eigen::AngleAxisd(1.0, omega.normalized()).toRotationMatrix();
  // Magnitudes and the scalar parts are kept to rounding.
  EXPECT_NEAR(s.fn_N, loaded.fn_N, 1e-14 * std::abs(loaded.fn_N));
  EXPECT_NEAR(s.mt_Nm, loaded.mt_Nm, 1e-14 * std::abs(loaded.mt_Nm));
  EXPECT_NEAR(s.fs_N.norm(), loaded.fs_N.norm(), 1e-12 * loaded.fs_N.norm());
  EXPECT_NEAR(s.mb_Nm.norm(), loaded.mb_Nm.norm(), 1e-12 * loaded.mb_Nm.norm());
  // The in-plane vectors stay in the plane.
  EXPECT_NEAR(s.fs_N.dot(s.normal), 0.0, 1e-14 * loaded.fs_N.norm());
  EXPECT_NEAR(s.mb_Nm.dot(s.normal), 0.0, 1e-14 * loaded.mb_Nm.norm());
  // And they turned with the pair. Tilt + twirl matches the rigid rotation up to a per-step error
  // of third order in the step angle, so the total error falls as its square (about 1e-8 here).
  expect_vec_near(r.force_on_a_N, rot * f0, 1e-6 * f0.norm());
  expect_vec_near(r.moment_on_a_Nm, rot * m0, 1e-6 * m0.norm());
}

// About an in-plane axis (pure tilt), about the normal (pure twirl), and about a general axis.
INSTANTIATE_TEST_SUITE_P(Axes, ParallelBondRigidRotation,
                         ::testing::Values(tilted_normal().unitOrthogonal(), tilted_normal(),
                                           Vec3(-0.3, 0.4, 1.2)));

TEST(ParallelBondRigidRotation, PureTiltOrTwirlIsExact) {
  // About a single in-plane axis or about the normal, tilt and twirl are each the exact rotation.
  const ParallelBondParams p = params();
  const ParallelBondSection sec = parallel_bond_section(p, kRa, kRb);
  const Vec3 n0 = tilted_normal();
  const Vec3 t1 = n0.unitOrthogonal();
  for (const Vec3& axis : {t1, n0}) {
    ParallelBondResult r = parallel_bond_step(p, sec, make_parallel_bond(n0),
                                              increments(n0, 1e-7 * t1, 1e-5 * n0.cross(t1)), 1.0);
    const Vec3 f0 = r.force_on_a_N, m0 = r.moment_on_a_Nm;
    ParallelBondState s = r.state;
    const int steps = 1000;
    const double dt = 0.5 / steps;  // 0.5 rad in all, 5e-4 rad a step
    for (int i = 1; i <= steps; ++i) {
      ContactKinematics k;
      k.normal = Eigen::AngleAxisd(i * dt, axis) * n0;
      k.omega_a_rad_s = k.omega_b_rad_s = axis;
      r = parallel_bond_step(p, sec, s, k, dt);
      s = r.state;
    }
    const Mat3 rot = Eigen::AngleAxisd(0.5, axis).toRotationMatrix();
    // Twirl is a Cayley rotation by 2 atan(phi/2): 1000 steps x phi^3/12 = 1e-8 rad in all.
    expect_vec_near(r.force_on_a_N, rot * f0, 1e-7 * f0.norm());
    expect_vec_near(r.moment_on_a_Nm, rot * m0, 1e-7 * m0.norm());
  }
}

TEST(ParallelBondRigidMotion, UnloadedBondStaysUnloaded) {
  // Translating and spinning the pair together loads nothing, whatever the speed.
  const ParallelBondParams p = params();
  const ParallelBondSection sec = parallel_bond_section(p, kRa, kRb);
  const Vec3 n0 = tilted_normal();
  const Vec3 omega(30.0, -20.0, 45.0);
  ParallelBondState s = make_parallel_bond(n0);
  const double dt = 1e-4;
  for (int i = 1; i <= 100; ++i) {
    ContactKinematics k;
    k.normal = Eigen::AngleAxisd(omega.norm() * i * dt, omega.normalized()) * n0;
    k.omega_a_rad_s = k.omega_b_rad_s = omega;
    const ParallelBondResult r = parallel_bond_step(p, sec, s, k, dt);
    s = r.state;
    ASSERT_EQ(r.force_on_a_N.norm(), 0.0);
    ASSERT_EQ(r.moment_on_a_Nm.norm(), 0.0);
  }
}

// Loads a bond by the same increment each step until it breaks; returns the failing step (or -1)
// and the result of that step.
struct BreakRun {
  int step = -1;
  ParallelBondResult at_break;
  ParallelBondResult before;
};

BreakRun load_until_break(const ParallelBondParams& p, const ParallelBondSection& sec,
                          ParallelBondState s, const Vec3& n, const Vec3& du, const Vec3& dtheta,
                          int max_steps) {
  BreakRun run;
  for (int i = 1; i <= max_steps; ++i) {
    const ParallelBondResult r = parallel_bond_step(p, sec, s, increments(n, du, dtheta), 1.0);
    if (r.state.broken) {
      run.step = i;
      run.at_break = r;
      return run;
    }
    run.before = r;
    s = r.state;
  }
  return run;
}

class ParallelBondStrength : public ::testing::Test {
 protected:
  ParallelBondParams p = params();
  ParallelBondSection sec;
  Vec3 n = tilted_normal();
  Vec3 t1, t2;
  static constexpr double kSigmaC = 2.0e6, kTauC = 1.5e6;
  // The stress grows by strength / kSteps per step, so the bond must fail at step 101 exactly:
  // 100 steps stay 0.37 % below the strength, 101 steps exceed it.
  static constexpr double kSteps = 100.37;
  void SetUp() override {
    p.tensile_strength_Pa = kSigmaC;
    p.shear_strength_Pa = kTauC;
    sec = parallel_bond_section(p, kRa, kRb);
    plane_axes(n, t1, t2);
  }
  // `offset` is the stress already present before the ramp starts.
  void expect_breaks_at_101(const BreakRun& run, BondFailure mode, double strength,
                            double ramp = 0.0, double offset = 0.0) {
    if (ramp == 0.0) ramp = strength;
    ASSERT_EQ(run.step, 101);
    EXPECT_EQ(run.at_break.failure, mode);
    EXPECT_EQ(run.before.failure, BondFailure::kNone);
    const double stress_before =
        mode == BondFailure::kTension ? run.before.sigma_Pa : run.before.tau_Pa;
    const double stress_at =
        mode == BondFailure::kTension ? run.at_break.sigma_Pa : run.at_break.tau_Pa;
    EXPECT_NEAR(stress_before, offset + ramp * 100.0 / kSteps, 1e-10 * strength);
    EXPECT_NEAR(stress_at, offset + ramp * 101.0 / kSteps, 1e-10 * strength);
    EXPECT_GT(run.at_break.break_energy_J, 0.0);
    // A broken bond carries nothing, now and later.
    EXPECT_EQ(run.at_break.force_on_a_N.norm(), 0.0);
    EXPECT_EQ(run.at_break.moment_on_a_Nm.norm(), 0.0);
    EXPECT_EQ(run.at_break.state.fn_N, 0.0);
    EXPECT_EQ(run.at_break.state.fs_N.norm(), 0.0);
    const ParallelBondResult later =
        parallel_bond_step(p, sec, run.at_break.state, increments(n, 1e-3 * n, 1e-2 * t1), 1.0);
    EXPECT_TRUE(later.state.broken);
    EXPECT_EQ(later.force_on_a_N.norm(), 0.0);
    EXPECT_EQ(later.moment_on_a_Nm.norm(), 0.0);
    EXPECT_EQ(later.failure, BondFailure::kNone);  // the break is reported once
  }
};

TEST_F(ParallelBondStrength, BreaksInTensionAtTheTensileStrength) {
  // sigma = F_n / A = k_n du_n per step.
  const double du = kSigmaC / kSteps / p.kn_Pa_per_m;
  const BreakRun run =
      load_until_break(p, sec, make_parallel_bond(n), n, du * n, Vec3::Zero(), 500);
  expect_breaks_at_101(run, BondFailure::kTension, kSigmaC);
  // The energy lost with it is that of the normal spring at the breaking force.
  const double f = run.at_break.sigma_Pa * sec.area_m2;
  const double e = 0.5 * f * f / (p.kn_Pa_per_m * sec.area_m2);
  EXPECT_NEAR(run.at_break.break_energy_J, e, 1e-12 * e);
}

TEST_F(ParallelBondStrength, BreaksInShearAtTheShearStrength) {
  // tau = |F_s| / A = k_s du_s per step.
  const double du = kTauC / kSteps / p.ks_Pa_per_m;
  expect_breaks_at_101(
      load_until_break(p, sec, make_parallel_bond(n), n, du * t1, Vec3::Zero(), 500),
      BondFailure::kShear, kTauC);
}

TEST_F(ParallelBondStrength, BreaksInBendingAtTheTensileStrength) {
  // sigma = |M_b| R / I = k_n R dtheta per step.
  const double dth = kSigmaC / kSteps / (p.kn_Pa_per_m * sec.radius_m);
  expect_breaks_at_101(
      load_until_break(p, sec, make_parallel_bond(n), n, Vec3::Zero(), dth * t2, 500),
      BondFailure::kTension, kSigmaC);
}

TEST_F(ParallelBondStrength, BreaksInTwistAtTheShearStrength) {
  // tau = |M_t| R / J = k_s R dtheta per step.
  const double dth = kTauC / kSteps / (p.ks_Pa_per_m * sec.radius_m);
  expect_breaks_at_101(
      load_until_break(p, sec, make_parallel_bond(n), n, Vec3::Zero(), dth * n, 500),
      BondFailure::kShear, kTauC);
}

TEST_F(ParallelBondStrength, TensionAndBendingAdd) {
  // Half the stress from tension, half from bending.
  const double du = 0.5 * kSigmaC / kSteps / p.kn_Pa_per_m;
  const double dth = 0.5 * kSigmaC / kSteps / (p.kn_Pa_per_m * sec.radius_m);
  expect_breaks_at_101(load_until_break(p, sec, make_parallel_bond(n), n, du * n, dth * t1, 500),
                       BondFailure::kTension, kSigmaC);
}

TEST_F(ParallelBondStrength, CompressionDelaysBendingFailure) {
  // Pre-compress to F_n = -P, then bend: the rim reaches the strength only when
  // |M_b| R / I = sigma_c + P / A.
  const double p_over_a = 0.5 * kSigmaC;
  ParallelBondResult pre =
      parallel_bond_step(p, sec, make_parallel_bond(n),
                         increments(n, -(p_over_a / p.kn_Pa_per_m) * n, Vec3::Zero()), 1.0);
  ASSERT_FALSE(pre.state.broken);
  EXPECT_NEAR(pre.sigma_Pa, -p_over_a, 1e-12 * kSigmaC);
  const double dth = (kSigmaC + p_over_a) / kSteps / (p.kn_Pa_per_m * sec.radius_m);
  expect_breaks_at_101(load_until_break(p, sec, pre.state, n, Vec3::Zero(), dth * t1, 500),
                       BondFailure::kTension, kSigmaC, kSigmaC + p_over_a, -p_over_a);
}

TEST_F(ParallelBondStrength, UnbreakableNeverBreaks) {
  p.tensile_strength_Pa = kUnbreakable;
  p.shear_strength_Pa = kUnbreakable;
  const BreakRun run =
      load_until_break(p, sec, make_parallel_bond(n), n, 1e-3 * (n + t1), 1e-1 * (n + t2), 1000);
  EXPECT_EQ(run.step, -1);
  // The load went far past the finite strength; the kernel does not evaluate the stresses of a
  // bond that cannot break, so they are worked out here from the bond's state.
  const ParallelBondState& s = run.before.state;
  const double sigma = s.fn_N * sec.inv_area_per_m2 + s.mb_Nm.norm() * sec.bending_stress_per_Nm;
  EXPECT_GT(sigma, 10 * kSigmaC);
  EXPECT_EQ(run.before.sigma_Pa, 0.0);
  EXPECT_EQ(run.before.tau_Pa, 0.0);
}

TEST(ParallelBondWall, UsesThePebbleRadius) {
  ParallelBondParams p = params();
  const ParallelBondSection sec =
      parallel_bond_section(p, kRa, std::numeric_limits<double>::infinity());
  const Vec3 n = Vec3::UnitZ();
  const ParallelBondResult r =
      parallel_bond_step(p, sec, make_parallel_bond(n), increments(n, 1e-7 * n, Vec3::Zero()), 1.0);
  const double a = kPi * std::pow(0.8 * kRa, 2);
  EXPECT_NEAR(r.force_on_a_N.z(), p.kn_Pa_per_m * a * 1e-7, 1e-13 * p.kn_Pa_per_m * a * 1e-7);
}

}  // namespace
}  // namespace boxdem::laws
