// One asperity particle squeezed between two platens, slowly: the first asperity breaks when its
// bond's rim stress reaches the strength (tension positive), at the platen force a hand
// calculation gives, not before; each bond's failure is recorded once, with time, position and the
// stresses at failure; counts never decrease; a broken asperity stays a ball with its mass and
// contacts.
//
// The rig. The clump axis is vertical, so each asperity (at 45 degrees from the axis) is the
// highest or lowest point and each platen touches one asperity only; the particle is
// point-symmetric, so both are loaded alike. The platens are frictionless, so each pushes its
// asperity straight along z, through the asperity's centre. The clump may move along z but not
// turn or move sideways: the two platen forces are offset sideways and would tip a free particle
// over (in a bed its neighbours hold it); the asperities, which carry the load, are free.
// Gravity is left out (0.6 N against some 18 kN) so that the statics is exact.
//
// The hand calculation, for the top asperity (radius r, bond radius r, A = pi r^2, I = pi r^4 / 4)
// on its ball (radius R), with the bond normal n at phi = 45 degrees from z and platen force F:
//   along n:      F cos phi = k_n A delta + H(delta)     the bond and the asperity-ball Hertz
//                                                        contact share the compression delta,
//                 H = (4/3) E* sqrt(R* delta) delta,     R* = r R / (r + R)
//   moments about the contact point c (at r - delta/2 from the asperity's centre along -n; the
//   Hertz, Mindlin and bond forces all act there): only the bond's moment balances the platen's,
//                 M_b = F (r - delta/2) sin phi
//   rim stress:   sigma = -k_n A delta / A + M_b r / I    (tension positive: the compression
//                                                        lowers it)
// and F at failure solves sigma(F) = 5e8 Pa. What it leaves out (the asperity turning by the
// bond's bending, sigma / (k_n r) = 0.03 rad, tips n by a further 0.006 rad; the Mindlin shear
// and the time step's inertia) is below 1 %.
#include <gtest/gtest.h>

#include <array>

#include <cmath>
#include <set>

#include "solver/laws/hertz_mindlin.hpp"
#include "solver/scenario/asperity.hpp"

namespace boxdem::scenario {
namespace {

constexpr double kPhi = 45.0 * kPi / 180.0;
// Platen speed: the asperity's natural period is some 10 us, the loading to failure takes 0.1 s.
constexpr double kSpeed = 1e-2;

struct Rig {
  World w;
  AsperitySettings s;
  AsperityParticle p;
  PlacedAsperityParticle placed;
  std::uint32_t top = 0, bottom = 0;
  Material ballast;
};

Wall platen(const char* name, double z, double normal_z, double speed, std::uint16_t material) {
  Wall wall;
  wall.name = name;
  Facet f;
  f.kind = Facet::Kind::kPlane;
  f.origin = Vec3::Zero();
  f.normal = Vec3(0, 0, normal_z);
  wall.facets = {f};
  wall.position = Vec3(0, 0, z);
  wall.velocity = Vec3(0, 0, normal_z * speed);  // towards the particle
  wall.material = material;
  return wall;
}

void build(Rig& r, double speed_m_per_s) {
  World& w = r.w;
  w.settings().gravity = Vec3::Zero();
  w.settings().damping = 0.7;  // Table 5
  r.ballast.name = "ballast";  // Table 5: density 2960, G 28 GPa, nu 0.25, friction 0.5
  Material plate = r.ballast;
  plate.name = "platen";
  plate.friction = 0.0;
  const auto mb = static_cast<std::uint16_t>(w.add_material(r.ballast));
  const auto mp = static_cast<std::uint16_t>(w.add_material(plate));
  // The rig needs each asperity to be its particle's highest (lowest) point, so that a platen
  // touches it alone. At 45 degrees that takes r/R above about 0.17: the default 0.10 asperity
  // sits on the ball's shoulder below the ball's top, so the rig uses r/R 0.25 (a 5 mm asperity
  // on a 20 mm ball). The law and the hand calculation do not depend on the size.
  r.s.asperity_radius_ratio = 0.25;
  r.p = make_asperity_particle(r.s, 0.04, r.ballast.density_kg_per_m3);
  const int kind = w.add_bond_kind(asperity_bond_kind(r.s));
  // Particle x (the clump axis) up; particle y, where the asperities lean, along world x.
  Mat3 M;
  M.col(0) = Vec3::UnitZ();
  M.col(1) = Vec3::UnitX();
  M.col(2) = Vec3::UnitY();
  r.placed = add_asperity_particle(w, r.p, Vec3::Zero(), Quat(M), mb, kind);
  w.bodies().flags[r.placed.clump_body] = kFixRotation | kFixX | kFixY;
  const double z_top = (M * r.p.asperity_centre_m[1]).z() + r.p.asperity_radius_m;
  r.top = w.add_wall(platen("top", z_top, -1.0, speed_m_per_s, mp));
  r.bottom = w.add_wall(platen("bottom", -z_top, 1.0, speed_m_per_s, mp));
  // Frictionless side walls 50 mm out, clear of the particle (23 mm), keep a freed asperity
  // (shot out at some 16 m/s) near the rig. (Without them it flies off, and far from every
  // other pebble the broad phase reads outside its grid: see the note.)
  for (const Vec3& n : std::array<Vec3, 4>{Vec3::UnitX(), Vec3(-Vec3::UnitX()), Vec3::UnitY(),
                                           Vec3(-Vec3::UnitY())}) {
    Wall side = platen("side", 0.0, 1.0, 0.0, mp);
    side.facets[0].normal = n;
    side.position = -0.05 * n;
    side.velocity = Vec3::Zero();
    w.add_wall(side);
  }
}

// Root of a monotone increasing function on [lo, hi] by bisection.
template <class F>
double bisect(F f, double target, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double hand_failure_force_N(const Rig& rig) {
  const double r = rig.p.asperity_radius_m, R = rig.p.ball_radius_m;
  const double rb = rig.s.bond_radius_multiplier * r;
  const double A = kPi * rb * rb, I = 0.25 * kPi * rb * rb * rb * rb;
  const double kb = rig.s.bond_normal_stiffness_Pa_per_m * A;
  const laws::HertzParams h =
      laws::hertz_params(rig.ballast.elastic, rig.ballast.elastic, rig.ballast.friction);
  const double r_star = r * R / (r + R);
  auto normal_load = [&](double d) {
    return kb * d + 4.0 / 3.0 * h.e_star_Pa * std::sqrt(r_star * d) * d;
  };
  auto sigma = [&](double F) {
    const double d = bisect(normal_load, F * std::cos(kPhi), 0.0, 1.0);
    const double moment = F * (r - 0.5 * d) * std::sin(kPhi);
    return -kb * d / A + moment * rb / I;
  };
  // Up to four times the bond's pure-tension capacity: the compression there (4 sigma_t cos phi /
  // k_n, 0.4 mm) is still well below r, so sigma(F) is monotone over the bracket.
  return bisect(sigma, rig.s.bond_tensile_strength_Pa, 0.0,
                4.0 * rig.s.bond_tensile_strength_Pa * A);
}

double rim_sigma(const World& w, std::uint32_t bond, double rb) {
  const laws::ParallelBondState& st = w.parallel_bond_state(bond);
  const double A = kPi * rb * rb, I = 0.25 * kPi * rb * rb * rb * rb;
  return st.fn_N / A + st.mb_Nm.norm() * rb / I;
}

TEST(AsperityPlatens, FirstBreakAtTheHandCalculatedForce) {
  Rig rig;
  build(rig, kSpeed);
  World& w = rig.w;
  const double F_hand = hand_failure_force_N(rig);
  const double rb = rig.p.asperity_radius_m;
  const double strength = rig.s.bond_tensile_strength_Pa;
  // Sanity of the rig: bending breaks the bond at about half the force pure tension would need
  // (sigma = F (4 sin phi - cos phi) / A at small compression; some 18 kN for the rig's 5 mm
  // asperity at 500 MPa).
  const double tension_N = strength * kPi * rb * rb;
  ASSERT_GT(F_hand, 0.3 * tension_N);
  ASSERT_LT(F_hand, 0.6 * tension_N);

  double max_sigma = -1e300, last_force = 0.0;
  while (w.bond_events().empty() && w.time() < 0.5) {
    w.step();
    if (!w.bond_events().empty()) break;
    for (std::uint32_t i = 0; i < 2; ++i) max_sigma = std::max(max_sigma, rim_sigma(w, i, rb));
    last_force = w.walls()[rig.top].force.z();
  }
  ASSERT_FALSE(w.bond_events().empty()) << "no break; platen force " << last_force;
  const BondEvent e = w.bond_events().front();
  const double F_fail = w.walls()[rig.top].force.z();
  std::printf(
      "hand failure force %.1f N, platen force at the break %.1f N (step before %.1f N), "
      "sigma at failure %.4g Pa, largest intact sigma %.4g Pa\n",
      F_hand, F_fail, last_force, e.sigma_Pa, max_sigma);
  // At the hand value, and not before (the step before it was intact at nearly the same force).
  EXPECT_NEAR(F_fail / F_hand, 1.0, 0.05);
  EXPECT_NEAR(last_force / F_hand, 1.0, 0.05);
  // It broke in tension at the strength: just above it (one step's increment), never below.
  EXPECT_EQ(e.mode, laws::BondFailure::kTension);
  EXPECT_GE(e.sigma_Pa, strength);
  EXPECT_LT(e.sigma_Pa, 1.01 * strength);
  EXPECT_LT(max_sigma, strength);
  EXPECT_GT(max_sigma, 0.97 * strength);
  EXPECT_LT(e.tau_Pa, strength);
  // Event fields: time, pebbles, and the position of the bond (its contact point).
  EXPECT_EQ(e.part, BondEvent::Part::kParallelBond);
  EXPECT_FALSE(e.wall);
  EXPECT_NEAR(e.time_s, w.time() - w.dt(), 1e-12);
  const std::uint32_t k = e.bond == rig.placed.bond[0] ? 0u : 1u;
  ASSERT_EQ(e.bond, rig.placed.bond[k]);
  const Pebbles& pb = w.pebbles();
  EXPECT_EQ(pb.body[e.a], rig.placed.clump_body);
  EXPECT_EQ(pb.body[e.b], rig.placed.asperity_body[k]);
  const Vec3 ball = pb.x[e.a], asp = pb.x[e.b];
  const Vec3 c_expected = ball + (asp - ball).normalized() * pb.radius[e.a];
  EXPECT_LT((e.position - c_expected).norm(), 0.05 * rb);
}

TEST(AsperityPlatens, EachBondFailsOnceAndCountsNeverDecrease) {
  Rig rig;
  build(rig, kSpeed);
  World& w = rig.w;
  const std::uint32_t asp[2] = {rig.placed.asperity_body[0], rig.placed.asperity_body[1]};
  const double mass[2] = {w.bodies().mass[asp[0]], w.bodies().mass[asp[1]]};
  std::size_t count = 0;
  double t_both = -1.0;
  bool touched_after_break[2] = {false, false};
  while (w.time() < 0.5) {
    w.step();
    const auto& ev = w.bond_events();
    ASSERT_GE(ev.size(), count) << "the event count went down";
    count = ev.size();
    // A broken asperity is a free ball that keeps its contacts: it still touches something.
    for (int k = 0; k < 2; ++k) {
      if (w.bond_intact(rig.placed.bond[k]) || touched_after_break[k]) continue;
      const std::uint32_t pebble = w.bodies().pebble_begin[asp[k]];
      for (const ContactView& c : w.contacts())
        if (c.a == pebble || (!c.wall && c.b == pebble)) touched_after_break[k] = true;
    }
    if (count == 2 && t_both < 0.0) t_both = w.time();
    if (t_both >= 0.0 && w.time() > t_both + 0.01) break;  // and some more squeezing after
  }
  const auto& ev = w.bond_events();
  ASSERT_EQ(ev.size(), 2u) << "both asperities should have broken";
  std::set<std::uint32_t> bonds;
  for (const BondEvent& e : ev) bonds.insert(e.bond);
  EXPECT_EQ(bonds.size(), 2u) << "a bond recorded twice";
  EXPECT_LE(ev[0].time_s, ev[1].time_s);
  EXPECT_EQ(w.intact_bonds(), 0u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(w.bodies().mass[asp[k]], mass[k]);
    EXPECT_TRUE(touched_after_break[k]) << "asperity " << k << " lost its contacts at once";
  }
  std::printf("breaks at t = %.6f s and %.6f s\n", ev[0].time_s, ev[1].time_s);
}

TEST(AsperityPlatens, SameRigSameEvents) {
  auto run = [] {
    Rig rig;
    build(rig, kSpeed);
    while (rig.w.bond_events().size() < 2 && rig.w.time() < 0.5) rig.w.step();
    return rig.w.bond_events();
  };
  const auto a = run(), b = run();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].time_s, b[i].time_s);
    EXPECT_EQ(a[i].bond, b[i].bond);
    EXPECT_EQ(a[i].sigma_Pa, b[i].sigma_Pa);
    EXPECT_EQ(a[i].position, b[i].position);
  }
}

// solver.asperity_mass_scale's deterministic check (issue 8 item 3(a)'s 1 %): the asperities'
// mass and moments scaled, weight true, the platen force at the first break is within 1 % of the
// exact scheme's, and the step grows as the square root of the scale.
TEST(AsperityPlatens, ScaledAsperityMassBreaksAtTheSameForce) {
  struct Outcome {
    double force_N = 0.0, dt_s = 0.0, sigma_Pa = 0.0;
  };
  auto first_break = [](double scale) {
    Rig rig;
    build(rig, kSpeed);
    World& w = rig.w;
    for (const std::uint32_t b : rig.placed.asperity_body) {
      w.set_inertial_mass(b, scale * w.bodies().mass[b], scale * w.bodies().inertia[b]);
    }
    Outcome o;
    while (w.bond_events().empty() && w.time() < 0.5) {
      w.step();
      o.dt_s = std::max(o.dt_s, w.dt());
    }
    if (w.bond_events().empty()) return o;
    o.force_N = w.walls()[rig.top].force.z();
    o.sigma_Pa = w.bond_events().front().sigma_Pa;
    return o;
  };
  const Outcome exact = first_break(1.0);
  ASSERT_GT(exact.force_N, 0.0);
  for (const double scale : {25.0, 100.0}) {
    const Outcome o = first_break(scale);
    std::printf(
        "scale %g: platen force at the break %.1f N (exact %.1f N), largest step %.3g s "
        "(exact %.3g s)\n",
        scale, o.force_N, exact.force_N, o.dt_s, exact.dt_s);
    ASSERT_GT(o.force_N, 0.0) << "no break at scale " << scale;
    EXPECT_NEAR(o.force_N / exact.force_N, 1.0, 0.01) << "scale " << scale;
    EXPECT_GE(o.sigma_Pa, 5e8);
    // The asperities set the step in this rig, at any of these scales.
    EXPECT_NEAR(o.dt_s / exact.dt_s, std::sqrt(scale), 0.05 * std::sqrt(scale)) << scale;
  }
}

}  // namespace
}  // namespace boxdem::scenario
