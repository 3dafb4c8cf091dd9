// The batched Hertz-Mindlin pair step (see hertz_batch.hpp). Each line mirrors the one-pair code
// it stands for: World::compute_pebble_contacts for the pair's set-up, hertz_mindlin,
// rotate_into_plane and coulomb_cap (hertz_mindlin.hpp) for the law. Their branches are selects
// here, each computing both sides and keeping the one the branch would take.
#include "solver/laws/hertz_batch.hpp"

#include <cmath>

#include "solver/laws/lane_vec.hpp"

namespace boxdem::laws {

using namespace lanes;

namespace {

inline V select(bool keep_first, V a, V b) {
  return {keep_first ? a.x : b.x, keep_first ? a.y : b.y, keep_first ? a.z : b.z};
}

__attribute__((always_inline)) inline void step_lanes(HertzPairBatch& __restrict b, double dt_s) {
  const int n = b.n;
  for (int l = 0; l < n; ++l) {
    // compute_pebble_contacts
    const V xa = load(b.xa, l), xb = load(b.xb, l);
    const V d = xb - xa;
    const double rsum = b.ra[l] + b.rb[l];
    const double dist = std::sqrt(dot(d, d));
    const V nrm = {d.x / dist, d.y / dist, d.z / dist};
    const double overlap = rsum - dist;
    const V c = xa + nrm * (b.ra[l] - 0.5 * overlap);
    const V vel_a = load(b.va, l) + cross(load(b.wa, l), c - load(b.com_a, l));
    const V vel_b = load(b.vb, l) + cross(load(b.wb, l), c - load(b.com_b, l));
    const V vrel = vel_b - vel_a;
    const V du = (vrel - nrm * dot(nrm, vrel)) * dt_s;
    const double r_eff = b.ra[l] * b.rb[l] / rsum;
    // hertz_mindlin, hz_mode 0
    const double contact_radius = std::sqrt(r_eff * overlap);
    const double fn = (4.0 / 3.0) * b.e_star[l] * contact_radius * overlap;
    const double kn = 2.0 * b.e_star[l] * contact_radius;
    const double ks = 8.0 * b.g_star[l] * contact_radius;
    // rotate_into_plane
    const V prev = load(b.shear, l);
    const double mag2 = dot(prev, prev);
    const V projected = prev - nrm * dot(nrm, prev);
    const double p2 = dot(projected, projected);
    const V turned = projected * std::sqrt(mag2 / p2);
    const V zero = {0.0, 0.0, 0.0};
    const V shear = select(mag2 == 0.0, prev, select(p2 == 0.0, zero, turned));
    // coulomb_cap
    const V trial = shear + ks * du;
    const double limit = b.friction[l] * fn;
    const double t2 = dot(trial, trial);
    const bool sticks = (t2 <= limit * limit) | (t2 == 0.0);
    const double t = std::sqrt(t2);
    const V capped = trial * (limit / t);
    // Computed whatever ks is and then chosen: a division under a condition keeps the loop
    // from vectorising (it might trap where the branch would not have run it).
    const double slip_if_ks = limit * (t - limit) / ks;
    const double slip = 0.0 + (ks > 0.0 ? slip_if_ks : 0.0);
    const V shear_force = select(sticks, trial, capped);

    store(b.shear, l, shear_force);
    b.fn[l] = fn;
    store(b.force, l, shear_force - fn * nrm);
    store(b.point, l, c);
    b.stiffness[l] = kn + ks;
    b.overlap[l] = overlap;
    b.slip[l] = sticks ? 0.0 : slip;
  }
}

// Three builds of the same source: the baseline (SSE2, two lanes an instruction), AVX2 (four)
// and AVX-512 (eight; 1.02x over AVX2 on the sphere benchmark). Named rather than target_clones,
// so that a test can run each one the CPU has.
__attribute__((target("avx512f"))) void step_avx512(HertzPairBatch& __restrict b, double dt_s) {
  step_lanes(b, dt_s);
}
__attribute__((target("avx2"))) void step_avx2(HertzPairBatch& __restrict b, double dt_s) {
  step_lanes(b, dt_s);
}
void step_baseline(HertzPairBatch& __restrict b, double dt_s) {
  step_lanes(b, dt_s);
}

}  // namespace

void hertz_pair_batch_step(HertzPairBatch& b, double dt_s, BatchIsa isa) {
  switch (isa) {
    case BatchIsa::kAvx512:
      step_avx512(b, dt_s);
      return;
    case BatchIsa::kAvx2:
      step_avx2(b, dt_s);
      return;
    case BatchIsa::kBaseline:
      step_baseline(b, dt_s);
      return;
  }
}

void hertz_pair_batch_step(HertzPairBatch& b, double dt_s) {
  hertz_pair_batch_step(b, dt_s, best_batch_isa());
}

}  // namespace boxdem::laws
