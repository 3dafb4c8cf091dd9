// Touching pebble pairs under the Hertz-Mindlin law (hertz_mindlin.hpp, PFC's hz_mode 0), several
// at a time. One pair at a time on Eigen's 3-vectors, the law is a chain of three square roots and
// four or five divisions per pair, on scalar instructions: the pair loop was 53 % of a sphere
// step (20k-sphere benchmark, 1 thread, perf). Here the same arithmetic runs on lanes of
// kPairBatch pairs, component by component, which the compiler turns into packed instructions
// across pairs (two lanes an instruction on the baseline, four with AVX2, eight with AVX-512).
//
// The result is World::compute_pebble_contacts' set-up of the pair followed by hertz_mindlin's,
// in the same order of operations, so it gives the same values; the tests check it against them
// on random pairs. Packed and scalar IEEE arithmetic round alike, and contraction is off
// (CMakeLists.txt), so every instruction set that runs this gives the same bits.
#pragma once
#include "solver/laws/batch_isa.hpp"

namespace boxdem::laws {

inline constexpr int kPairBatch = 8;

// Lanes 0 .. n-1 are used. Vectors are component-major: v[axis][lane]. Side a is the pair's first
// pebble; the normal points from a to b.
struct HertzPairBatch {
  int n = 0;
  // In: pebble centres and radii, each side's body centre of mass, velocity and spin; the pair's
  // effective moduli and friction (HertzParams); the stored shear force on a.
  double xa[3][kPairBatch], xb[3][kPairBatch];
  double ra[kPairBatch], rb[kPairBatch];
  double com_a[3][kPairBatch], com_b[3][kPairBatch];
  double va[3][kPairBatch], vb[3][kPairBatch];
  double wa[3][kPairBatch], wb[3][kPairBatch];
  double e_star[kPairBatch], g_star[kPairBatch], friction[kPairBatch];
  double shear[3][kPairBatch];  // in: stored; out: the new stored shear force
  // Out: normal force, total force on a, contact point, k_n + k_s, overlap, slip energy.
  double fn[kPairBatch], force[3][kPairBatch], point[3][kPairBatch];
  double stiffness[kPairBatch], overlap[kPairBatch], slip[kPairBatch];
};

// One step of lanes 0 .. b.n-1 with time step dt_s (the interval of the shear increment). Every
// lane must be a touching pair: not apart (its distance below the radii's sum, or NaN). Runs the
// widest build of the kernel that the CPU supports.
void hertz_pair_batch_step(HertzPairBatch& b, double dt_s);

// The same with the named build (batch_isa.hpp), which the CPU must support.
void hertz_pair_batch_step(HertzPairBatch& b, double dt_s, BatchIsa isa);

}  // namespace boxdem::laws
