// The batched pad-bond kernel (solver/laws/bond_batch.hpp) against the one-bond laws it stands
// for: on random pad pairs (loaded, moving, spinning, with a stored plane a little off the current
// normal) every output and every state word equals what contact_bond_step + parallel_bond_step
// give with the engine's set-up of the pair; a batch shorter than the lane count leaves the
// unused lanes alone; and a normal reversed within the step is flagged for the one-bond path,
// its lane's state left as it was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "solver/laws/bond_batch.hpp"
#include "solver/laws/contact_bond.hpp"
#include "solver/laws/lane_io.hpp"
#include "solver/laws/parallel_bond.hpp"
#include "tests/laws/batch_isas.hpp"

namespace boxdem::laws {
namespace {

constexpr double kR = 1.65e-3;  // the paper's pad sphere
constexpr double kDt = 7.5e-6;

struct Pair {
  Vec3 xa, xb, com_a, com_b, va, vb, wa, wb;
  double ra = kR, rb = kR;
  ContactBondState cb;
  ParallelBondState pb;
};

ContactBondParams cb_params() {
  ContactBondParams p;
  p.linear.kn_N_per_m = 500.1;  // paper Table 3
  p.linear.ks_N_per_m = 500.1;
  p.linear.friction = 0.5;
  p.kn_N_per_m = 731.0;  // unlike the linear spring, so that a mixed-up side shows
  p.ks_N_per_m = 412.0;
  return p;
}

ParallelBondParams pb_params() {
  ParallelBondParams p;
  p.kn_Pa_per_m = 4.6e10;
  p.ks_Pa_per_m = 3.1e10;
  return p;
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

Pair random_pair(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pair p;
  const Vec3 n = random_unit(rng);
  p.xa = Vec3(u(rng), u(rng), u(rng)) * 0.1;
  // Pebbles overlapping by up to 2 % of a radius or apart by as much: both bond springs act.
  p.xb = p.xa + n * (2 * kR * (1.0 + 0.02 * u(rng)));
  p.com_a = p.xa + Vec3(u(rng), u(rng), u(rng)) * 1e-4;  // a pebble off its body's centre
  p.com_b = p.xb;
  p.va = Vec3(u(rng), u(rng), u(rng)) * 0.05;
  p.vb = Vec3(u(rng), u(rng), u(rng)) * 0.05;
  p.wa = Vec3(u(rng), u(rng), u(rng)) * 30.0;
  p.wb = Vec3(u(rng), u(rng), u(rng)) * 30.0;
  // The plane stored a step ago, turned by up to ~1e-3 rad, carrying loads in it.
  const Vec3 stored = (n + random_unit(rng) * 1e-3).normalized();
  const auto in_plane = [&](double scale) {
    const Vec3 v = random_unit(rng) * scale;
    return Vec3(v - stored * stored.dot(v));
  };
  p.cb = make_contact_bond(stored);
  p.cb.fs_N = in_plane(0.3);
  p.pb = make_parallel_bond(stored);
  p.pb.fn_N = 0.5 * u(rng);
  p.pb.fs_N = in_plane(0.4);
  p.pb.mt_Nm = 1e-4 * u(rng);
  p.pb.mb_Nm = in_plane(2e-4);
  return p;
}

struct OneBond {
  ContactBondState cb;
  ParallelBondState pb;
  Vec3 force_a, torque_a, torque_b, point;
  double k_lin = 0.0, k_shear = 0.0, k_rot = 0.0;
};

// What World::compute_bonds does for a pebble-pebble pair with both bonds intact.
OneBond one_bond(const Pair& p, const ContactBondParams& cp, const ParallelBondParams& pp,
                 const ParallelBondSection& sec) {
  const Vec3 d = p.xb - p.xa;
  const double dist = d.norm();
  const Vec3 n = d * (1.0 / dist);
  const double overlap = p.ra + p.rb - dist;
  const Vec3 c = p.xa + n * (p.ra - 0.5 * overlap);
  ContactKinematics kin;
  kin.normal = n;
  kin.rel_velocity_m_s = (p.vb + p.wb.cross(c - p.com_b)) - (p.va + p.wa.cross(c - p.com_a));
  kin.omega_a_rad_s = p.wa;
  kin.omega_b_rad_s = p.wb;
  const RelativeMotion m = relative_motion(kin, kDt);
  const PlaneCarry carry = carry_from_stored(p.cb.normal, n, m.twirl_rad);
  const ContactBondResult rc = contact_bond_step(cp, p.cb, n, overlap, m, carry);
  const ParallelBondResult rp = parallel_bond_step(pp, sec, p.pb, n, m, carry);
  OneBond o;
  o.cb = rc.state;
  o.pb = rp.state;
  o.force_a = rc.force_on_a_N + rp.force_on_a_N;
  const Vec3 moment = rp.moment_on_a_Nm;
  o.torque_a = (c - p.xa).cross(o.force_a) + moment;
  o.torque_b = (c - p.xb).cross(-o.force_a) - moment;
  o.point = c;
  o.k_lin = (rc.kn_N_per_m + rc.ks_N_per_m) + (rp.kn_N_per_m + rp.ks_N_per_m);
  o.k_shear = rc.ks_N_per_m + rp.ks_N_per_m;
  o.k_rot = rp.kbend_Nm_per_rad + rp.ktwist_Nm_per_rad;
  return o;
}

void load(PadBondBatch& b, PadBondLanes& s, int l, const Pair& p, const ContactBondParams& cp,
          const ParallelBondParams& pp, const ParallelBondSection& sec) {
  put_motion(b, l, p);
  s.ra[l] = p.ra;
  s.rb[l] = p.rb;
  s.k_linear[l] = cp.linear.kn_N_per_m;
  put_lane(s.compression, l, cp.linear.densify);
  put_lane(s.tension, l, cp.stiffen_tension);
  s.kn_cb[l] = cp.kn_N_per_m;
  s.ks_cb[l] = cp.ks_N_per_m;
  s.kn_pb[l] = pp.kn_Pa_per_m * sec.area_m2;
  s.ks_pb[l] = pp.ks_Pa_per_m * sec.area_m2;
  s.k_bend[l] = pp.kn_Pa_per_m * sec.inertia_m4;
  s.k_twist[l] = pp.ks_Pa_per_m * sec.polar_m4;
  put_lane(s.normal, l, p.cb.normal);
  put_lane(s.cb_fs, l, p.cb.fs_N);
  s.pb_fn[l] = p.pb.fn_N;
  put_lane(s.pb_fs, l, p.pb.fs_N);
  s.pb_mt[l] = p.pb.mt_Nm;
  put_lane(s.pb_mb, l, p.pb.mb_Nm);
}

// Equal to a few units in the last place of the vector's size (the kernel follows the one-bond
// code's order of operations, so in practice the bits agree).
void expect_same(const Vec3& batch, const Vec3& one, const char* what, int lane) {
  const double scale = std::max(one.norm(), 1e-300);
  EXPECT_LE((batch - one).norm(), 1e-14 * scale)
      << what << " lane " << lane << ": " << batch.transpose() << " vs " << one.transpose();
}

class BondBatch : public ::testing::Test {
 protected:
  const ContactBondParams cp = cb_params();
  const ParallelBondParams pp = pb_params();
  const ParallelBondSection sec = parallel_bond_section(pp, kR, kR);
};

// 50 batches of random pairs stepped by the kernel under the contact bond `cb`, every output
// and state word checked against the one-bond laws; returns the pairs' overlaps over kR.
std::vector<double> expect_batch_matches_one_bond(const ContactBondParams& cb,
                                                  const ParallelBondParams& pp,
                                                  const ParallelBondSection& sec,
                                                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<double> overlaps;
  for (int round = 0; round < 50; ++round) {
    PadBondBatch b;
    PadBondLanes s;
    b.n = kBondBatch;
    Pair pairs[kBondBatch];
    for (int l = 0; l < kBondBatch; ++l) {
      pairs[l] = random_pair(rng);
      load(b, s, l, pairs[l], cb, pp, sec);
    }
    pad_bond_batch_step(b, s, kDt);
    for (int l = 0; l < kBondBatch; ++l) {
      const OneBond o = one_bond(pairs[l], cb, pp, sec);
      overlaps.push_back((2 * kR - (pairs[l].xb - pairs[l].xa).norm()) / kR);
      EXPECT_GT(b.one_plus_c[l], kPadBatchFlipLimit);
      expect_same(get_lane(s.normal, l), o.cb.normal, "normal", l);
      expect_same(get_lane(s.normal, l), o.pb.normal, "normal (parallel bond)", l);
      expect_same(get_lane(s.cb_fs, l), o.cb.fs_N, "contact bond shear", l);
      EXPECT_NEAR(s.pb_fn[l], o.pb.fn_N, 1e-14 * std::abs(o.pb.fn_N));
      expect_same(get_lane(s.pb_fs, l), o.pb.fs_N, "parallel bond shear", l);
      EXPECT_NEAR(s.pb_mt[l], o.pb.mt_Nm, 1e-14 * std::abs(o.pb.mt_Nm));
      expect_same(get_lane(s.pb_mb, l), o.pb.mb_Nm, "bending moment", l);
      expect_same(get_lane(b.force_a, l), o.force_a, "force", l);
      expect_same(get_lane(b.torque_a, l), o.torque_a, "torque a", l);
      expect_same(get_lane(b.torque_b, l), o.torque_b, "torque b", l);
      expect_same(get_lane(b.point, l), o.point, "contact point", l);
      EXPECT_DOUBLE_EQ(b.k_lin[l], o.k_lin);
      EXPECT_DOUBLE_EQ(b.k_shear[l], o.k_shear);
      EXPECT_DOUBLE_EQ(b.k_rot[l], o.k_rot);
    }
  }
  return overlaps;
}

TEST_F(BondBatch, MatchesTheOneBondLawsOnRandomPairs) {
  const std::vector<double> overlaps = expect_batch_matches_one_bond(cp, pp, sec, 7);
  // Both sides of the contact bond's kink were exercised.
  EXPECT_GT(std::count_if(overlaps.begin(), overlaps.end(), [](double d) { return d >= 0; }), 50);
  EXPECT_GT(std::count_if(overlaps.begin(), overlaps.end(), [](double d) { return d < 0; }), 50);
}

// The working pad's laws (issue 30): the compression spring densifying and the contact bond's
// tension stiffening, both with their knees (0.03 kR) inside the pairs' +-0.04 kR range of
// overlaps, so that every branch on both sides of touching is exercised.
TEST_F(BondBatch, MatchesTheOneBondLawsWithDensificationAndTensionStiffening) {
  ContactBondParams dp = cp;
  dp.linear.densify = make_densification(0.05 * kR, 0.6);
  dp.stiffen_tension = make_densification(0.05 * kR, 0.6);
  const std::vector<double> overlaps = expect_batch_matches_one_bond(dp, pp, sec, 11);
  EXPECT_GT(std::count_if(overlaps.begin(), overlaps.end(), [](double d) { return d > 0.03; }), 10);
  EXPECT_GT(std::count_if(overlaps.begin(), overlaps.end(), [](double d) { return d < -0.03; }),
            10);
}

// Every build of the kernel this CPU runs (batch_isa.hpp) gives the same bytes as the one the
// engine runs, on random pairs and on a lane whose normal flipped: IEEE rounding makes them agree
// whenever the source neither contracts nor reassociates.
TEST_F(BondBatch, EveryBuildGivesTheSameBits) {
  std::mt19937_64 rng(17);
  const auto isas = runnable_batch_isas();
  ASSERT_FALSE(isas.empty());
  for (BatchIsa isa : isas) std::printf("kernel build tested here: %s\n", batch_isa_name(isa));
  const auto same_bytes = [](const auto& x, const auto& y, const auto& first) {
    // From the first array to the end: doubles only, no padding.
    const auto* px = reinterpret_cast<const unsigned char*>(&x);
    const auto* py = reinterpret_cast<const unsigned char*>(&y);
    const std::size_t from = reinterpret_cast<const unsigned char*>(&first) - px;
    return std::memcmp(px + from, py + from, sizeof(x) - from) == 0;
  };
  for (int round = 0; round < 20; ++round) {
    PadBondBatch b;
    PadBondLanes s;
    b.n = kBondBatch;
    for (int l = 0; l < kBondBatch; ++l) load(b, s, l, random_pair(rng), cp, pp, sec);
    if (round % 4 == 0) {  // a flipped lane: the selects that keep its state run too
      for (int k = 0; k < 3; ++k) s.normal[k][round % kBondBatch] *= -1.0;
    }
    PadBondBatch b_ref = b;
    PadBondLanes s_ref = s;
    pad_bond_batch_step(b_ref, s_ref, kDt);
    for (BatchIsa isa : isas) {
      PadBondBatch bi = b;
      PadBondLanes si = s;
      pad_bond_batch_step(bi, si, kDt, isa);
      EXPECT_TRUE(same_bytes(bi, b_ref, bi.xa)) << batch_isa_name(isa) << " round " << round;
      EXPECT_TRUE(same_bytes(si, s_ref, si.ra)) << batch_isa_name(isa) << " round " << round;
    }
  }
}

TEST_F(BondBatch, AShortBatchLeavesTheUnusedLanesAlone) {
  std::mt19937_64 rng(11);
  PadBondBatch b;
  PadBondLanes s;
  for (int l = 0; l < kBondBatch; ++l) load(b, s, l, random_pair(rng), cp, pp, sec);
  for (int l = 0; l < kBondBatch; ++l) b.force_a[0][l] = s.pb_fn[l] = -123.0;
  b.n = 5;
  pad_bond_batch_step(b, s, kDt);
  for (int l = 0; l < 5; ++l) EXPECT_NE(b.force_a[0][l], -123.0);
  for (int l = 5; l < kBondBatch; ++l) {
    EXPECT_EQ(b.force_a[0][l], -123.0) << l;
    EXPECT_EQ(s.pb_fn[l], -123.0) << l;
  }
}

TEST_F(BondBatch, AReversedNormalIsFlaggedForTheOneBondPathWithItsStateKept) {
  std::mt19937_64 rng(13);
  PadBondBatch b;
  PadBondLanes s;
  b.n = 2;
  Pair flipped = random_pair(rng);
  const Vec3 n = (flipped.xb - flipped.xa).normalized();
  flipped.cb.normal = flipped.pb.normal = -n;
  const Pair kept = random_pair(rng);
  load(b, s, 0, kept, cp, pp, sec);
  load(b, s, 1, flipped, cp, pp, sec);
  pad_bond_batch_step(b, s, kDt);
  EXPECT_GT(b.one_plus_c[0], kPadBatchFlipLimit);
  EXPECT_FALSE(b.one_plus_c[1] > kPadBatchFlipLimit);
  // The one-bond path redoes lane 1 from its state before the step, so the lane must still hold
  // it, word for word; lane 0 moved on.
  EXPECT_EQ(get_lane(s.normal, 1), -n);
  EXPECT_EQ(get_lane(s.cb_fs, 1), flipped.cb.fs_N);
  EXPECT_EQ(s.pb_fn[1], flipped.pb.fn_N);
  EXPECT_EQ(get_lane(s.pb_fs, 1), flipped.pb.fs_N);
  EXPECT_EQ(s.pb_mt[1], flipped.pb.mt_Nm);
  EXPECT_EQ(get_lane(s.pb_mb, 1), flipped.pb.mb_Nm);
  EXPECT_NE(get_lane(s.cb_fs, 0), kept.cb.fs_N);
}

}  // namespace
}  // namespace boxdem::laws
