// The pad's bonds, several at a time. A pad pair carries a contact bond (contact_bond.hpp) and a
// parallel bond (parallel_bond.hpp), both unbreakable, updated together since bonding and so
// across one stored plane. The general kernels, one bond at a time on Eigen's 3-vectors, leave
// most of the vector units idle and spill to the stack: the bond loop was 60 % of a paper-scale
// soft-pad step and compute-bound (the same cost per bond whether the pad fits in cache or not).
// Here the same arithmetic runs on lanes of kBondBatch bonds, component by component, which the
// compiler turns into packed instructions across bonds.
//
// The result is each law's, in the same order of operations as the one-bond kernels and the
// engine's set-up of the pair (contact point, relative motion, carry of the plane), so it gives
// the same values (the one-bond path starts its force and moment sums at +0, so a component that
// is -0.0 here is +0.0 there); the tests check it against them on random pairs and in a squeezed
// pad. Packed and scalar IEEE
// arithmetic round alike, and contraction is off (CMakeLists.txt), so every instruction set that
// runs this gives the same bits.
//
// Only what a pad pair needs: both bonds intact and unbreakable (no failure checks, no events),
// pebble to pebble, with a stored normal, no strain energies (the engine takes the one-bond path
// when it books energies).
#pragma once
#include "solver/laws/batch_isa.hpp"
#include "solver/laws/contact_frame.hpp"
#include "solver/laws/densifying.hpp"

namespace boxdem::laws {

inline constexpr int kBondBatch = 8;

// One densifying spring's constants (densifying.hpp's Densification), field by field in lanes.
struct DensificationLanes {
  double inv_closure[kBondBatch], knee_overlap[kBondBatch], min_u[kBondBatch];
  double knee_force[kBondBatch], knee_stiffness[kBondBatch];
};

inline void put_lane(DensificationLanes& s, int l, const Densification& d) {
  s.inv_closure[l] = d.inv_closure_per_m;
  s.knee_overlap[l] = d.knee_overlap_m;
  s.min_u[l] = d.min_u;
  s.knee_force[l] = d.knee_force_m;
  s.knee_stiffness[l] = d.knee_stiffness;
}

inline Densification get_lane(const DensificationLanes& s, int l) {
  return {s.inv_closure[l], s.knee_overlap[l], s.min_u[l], s.knee_force[l], s.knee_stiffness[l]};
}

// What a batch's bonds keep from step to step, in lanes: the World holds one of these per batch
// for as long as the pad's bonds stay batched, so a step copies in only the pebbles' motion.
// Copying the state and the kinds' stiffnesses in and out of the lanes every step cost twice the
// kernel itself (34 % of a pad step's samples against 18 %, perf, bench_pad, 1 thread).
// Vectors are stored component-major: v[axis][lane].
struct PadBondLanes {
  double ra[kBondBatch], rb[kBondBatch];  // pebble radii
  // The bond kind's stiffnesses: the linear compression spring and the contact bond's normal and
  // shear springs [N/m]; the parallel bond's k_n A, k_s A [N/m] and k_n I, k_s J [Nm/rad].
  double k_linear[kBondBatch], kn_cb[kBondBatch], ks_cb[kBondBatch];
  double kn_pb[kBondBatch], ks_pb[kBondBatch], k_bend[kBondBatch], k_twist[kBondBatch];
  // The compression spring's densification and the contact bond's tension stiffening
  // (densifying.hpp): put_lane must set both for every lane used (zeros are not the linear spring).
  DensificationLanes compression, tension;
  // State, read and written: the stored plane's normal (both bonds'), the contact bond's shear
  // force, the parallel bond's normal force (tension positive), shear force, twisting and bending
  // moments, with the laws' sign conventions.
  double normal[3][kBondBatch];
  double cb_fs[3][kBondBatch];
  double pb_fn[kBondBatch], pb_fs[3][kBondBatch], pb_mt[kBondBatch], pb_mb[3][kBondBatch];
};

// One step's motion in and forces out. Lanes 0 .. n-1 are used.
struct PadBondBatch {
  int n = 0;
  // The pair: pebble centres, each side's body centre of mass, velocity and spin.
  double xa[3][kBondBatch], xb[3][kBondBatch];
  double com_a[3][kBondBatch], com_b[3][kBondBatch];
  double va[3][kBondBatch], vb[3][kBondBatch];
  double wa[3][kBondBatch], wb[3][kBondBatch];
  // Out: force on a (b gets the opposite), torques about each pebble's centre, contact point,
  // and the summed translational and rotational stiffnesses for the time-step estimate.
  double force_a[3][kBondBatch], torque_a[3][kBondBatch], torque_b[3][kBondBatch];
  double point[3][kBondBatch];
  double k_lin[kBondBatch], k_rot[kBondBatch];
  double k_shear[kBondBatch];  // the shear springs' part of k_lin
  // 1 + cos of the angle the normal turned through this step. A lane at or below
  // kPadBatchFlipLimit (a normal reversed within a step, which the one-bond carry handles apart)
  // must be redone by the one-bond path: its outputs here are not valid, and its state in the
  // lanes is left as it was, for that path to start from. A lane whose stored normal is unset
  // (zero) must not be passed at all (World::batchable_bond refuses such bonds): nothing flags
  // it, and its carried history would come out as zero.
  double one_plus_c[kBondBatch];
};

inline constexpr double kPadBatchFlipLimit = kPlaneFlipLimit;  // PlaneCarry's (contact_frame.hpp)

// One step of lanes 0 .. b.n-1 of `s` with time step dt_s, on the widest build of the kernel that
// the CPU supports; or on the named build (batch_isa.hpp), which the CPU must support.
void pad_bond_batch_step(PadBondBatch& b, PadBondLanes& s, double dt_s);
void pad_bond_batch_step(PadBondBatch& b, PadBondLanes& s, double dt_s, BatchIsa isa);

}  // namespace boxdem::laws
