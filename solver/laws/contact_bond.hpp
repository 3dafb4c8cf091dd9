// Contact bond (PFC's linear contact bond, `linearcbond`, after Potyondy & Cundall 2004) and the
// compression-only linear contact with Coulomb friction that a pair falls back to once the bond
// breaks. Both are pure kernels: state in, new state and force out. This file owns the pair law of
// the paper's pad contacts except the parallel bond (parallel_bond.hpp), which acts in parallel and
// is summed by the engine.
//
// Which stiffness acts when (overlap d > 0 is compression, d < 0 a gap, i.e. tension):
//   bonded,   d >= 0: F_n = k_n(linear) d          the linear spring (the paper's k_lcn)
//   bonded,   d <  0: F_n = k_n(bond) d  (< 0)     the contact bond (the paper's k_cbn)
//   bonded,   shear : incremental with k_s(bond), NOT limited by friction (a bond precludes slip)
//   unbonded, d >  0: F_n = k_n(linear) d, incremental shear with k_s(linear), |F_s| <= mu F_n
//   unbonded, d <= 0: no force; the shear history is dropped (PFC: the contact is inactive)
// so the bond itself carries no compression and the linear spring no tension; with the paper's
// Table 3 (k_cbn = k_lcn = 500.1 N/m) the pair is equally stiff in tension and compression (paper
// Eqs. 1-2, Fig. 6b). The normal force is absolute (from the overlap the engine measures, PFC's
// absolute update mode); the shear force is incremental and its history is carried with the
// contact plane (contact_frame.hpp). Use contact_bond_step INSTEAD of the linear law at a bonded
// pair, not in addition: it already contains the compression spring.
//
// Breaking (Itasca, PFC documentation, "Linear Contact Bond Model"): with tension positive, the
// bond breaks when the tensile normal force exceeds the tensile strength [N] or |F_s| exceeds the
// shear strength [N] (tension is checked first). A tensile break sets both forces to zero. A shear
// break keeps the forces only as far as the unbonded law allows them: the shear force is capped at
// mu F_n if the pair is in compression and both forces vanish otherwise. Strengths of kUnbreakable
// (1e60) never break.
//
// Sign convention (as parallel_bond.hpp): the stored shear force F_s is the force on b, in the
// contact plane; F_n is compression positive here; the force on b is F_n n + F_s, on a the
// opposite, acting at the contact point.
#pragma once
#include <algorithm>
#include <cmath>

#include "solver/core/types.hpp"
#include "solver/laws/contact_frame.hpp"
#include "solver/laws/densifying.hpp"

namespace boxdem::laws {

// ---- compression-only linear contact with friction --------------------------------------------

struct CompressionLinearParams {
  double kn_N_per_m = 0.0;  // small-strain stiffness of the compression spring
  double ks_N_per_m = 0.0;
  double friction = 0.0;  // Coulomb coefficient mu
  // The compression spring's densification (densifying.hpp); the default is linear.
  Densification densify;
};

// Shear history of a contact: the stored shear force on b and the normal it lies across.
struct ShearHistory {
  Vec3 fs_N = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  // zero = no history yet (taken as the current normal)
};

struct LinearContactResult {
  ShearHistory state;
  Vec3 force_on_a_N = Vec3::Zero();  // b gets the opposite; acts at the contact point
  double normal_force_N = 0.0;       // compression positive
  double slip_energy_J = 0.0;        // dissipated by Coulomb slip in this step, normally >= 0
  bool sliding = false;
  double kn_N_per_m = 0.0;  // active stiffnesses, for the time-step estimate
  double ks_N_per_m = 0.0;
};

namespace detail {

// Coulomb cap on a trial shear force. The slip energy is the cap times the slip displacement,
// (|trial| - cap) / k_s along the force: exact when, within the step, the spring first loads
// elastically up to the cap and then slides at it (PFC's linear model instead takes the mean of
// the old and new forces over the slip, which undercounts the step where sliding starts; Kuhn et
// al. 2020 discuss the transition). The same rule as linear.hpp's coulomb_cap, so the energy
// books of all frictional laws agree.
inline Vec3 coulomb_limit(const Vec3& trial, double limit_N, double ks_N_per_m,
                          double& slip_energy_J, bool& sliding) {
  const double t2 = trial.squaredNorm();
  if (t2 <= limit_N * limit_N) {
    sliding = false;
    return trial;
  }
  sliding = true;
  const double t = std::sqrt(t2);
  if (ks_N_per_m > 0.0) slip_energy_J += limit_N * (t - limit_N) / ks_N_per_m;
  return trial * (limit_N / t);
}

}  // namespace detail

// The step given the step's relative motion and the carry of the history's plane, built from
// h.normal (or n when h has no history) to n with m.twirl_rad: an engine that updates several
// laws on the same pair computes both once.
inline LinearContactResult linear_compression_only_step(const CompressionLinearParams& p,
                                                        const ShearHistory& h, const Vec3& n,
                                                        double overlap_m, const RelativeMotion& m,
                                                        const PlaneCarry& carry) {
  LinearContactResult r;
  r.state.normal = n;
  if (overlap_m <= 0.0) return r;  // not touching: no force, history dropped
  const SpringResponse spring = densifying_spring(p.kn_N_per_m, p.densify, overlap_m);
  r.kn_N_per_m = spring.stiffness_N_per_m;
  r.ks_N_per_m = p.ks_N_per_m;
  const Vec3 fs_old = carry(h.fs_N);
  r.normal_force_N = spring.force_N;
  const Vec3 trial = fs_old - p.ks_N_per_m * m.du_s_m;
  r.state.fs_N = detail::coulomb_limit(trial, p.friction * r.normal_force_N, p.ks_N_per_m,
                                       r.slip_energy_J, r.sliding);
  r.force_on_a_N = -(r.normal_force_N * n + r.state.fs_N);
  return r;
}

inline LinearContactResult linear_compression_only_step(const CompressionLinearParams& p,
                                                        const ShearHistory& h,
                                                        const ContactKinematics& kin,
                                                        double overlap_m, double dt_s) {
  const Vec3& n = kin.normal;
  if (overlap_m <= 0.0) {
    LinearContactResult r;
    r.state.normal = n;
    return r;
  }
  const RelativeMotion m = relative_motion(kin, dt_s);
  return linear_compression_only_step(p, h, n, overlap_m, m,
                                      carry_from_stored(h.normal, n, m.twirl_rad));
}

// ---- contact bond ------------------------------------------------------------------------------

struct ContactBondParams {
  CompressionLinearParams linear;  // compression spring (always) and the whole law once broken
  double kn_N_per_m = 0.0;         // bond normal stiffness, acts in tension (paper's k_cbn)
  double ks_N_per_m = 0.0;         // bond shear stiffness while bonded (paper's k_cbs)
  // The tension spring's stiffening with separation: the same rational law as the compression
  // spring's densification (densifying.hpp), in the separation -d >= 0 instead of the overlap. A
  // pad's lattice stands for a continuous elastomer sheet; a gap opening between bonded spheres is
  // a tear in it, and linear tension lets a stone wedge the lattice open and pass (issue 30). The
  // default is linear.
  Densification stiffen_tension;
  double tensile_strength_N = kUnbreakable;
  double shear_strength_N = kUnbreakable;
};

struct ContactBondState {
  Vec3 fs_N = Vec3::Zero();    // shear force on b, in the contact plane of `normal`
  Vec3 normal = Vec3::Zero();  // zero = taken as the current normal
  bool bonded = true;
};

inline ContactBondState make_contact_bond(const Vec3& normal) {
  ContactBondState s;
  s.normal = normal;
  return s;
}

struct ContactBondResult {
  ContactBondState state;
  Vec3 force_on_a_N = Vec3::Zero();  // b gets the opposite; acts at the contact point
  double normal_force_N = 0.0;       // compression positive, negative = tension held by the bond
  double slip_energy_J = 0.0;        // Coulomb slip, once unbonded
  bool sliding = false;
  // The loads the bond was checked against in this step (tension positive; |F_s|, zero when the
  // shear strength is kUnbreakable); on a break, the loads that broke it. Zero once unbonded.
  double tensile_force_N = 0.0;
  double shear_force_N = 0.0;
  BondFailure failure = BondFailure::kNone;
  // Elastic energy that vanished with the break (the springs' energy just before it minus what the
  // unbonded law keeps), so that an energy balance can close; zero without a break.
  double break_energy_J = 0.0;
  double kn_N_per_m = 0.0;  // active stiffnesses, for the time-step estimate
  double ks_N_per_m = 0.0;
};

namespace detail {
inline double spring_energy(double f2, double k) {
  return k > 0.0 ? 0.5 * f2 / k : 0.0;
}
}  // namespace detail

// Elastic energy held by the pair's springs (normal from the overlap, shear from the history).
inline double contact_bond_strain_energy(const ContactBondParams& p, const ContactBondState& s,
                                         double overlap_m) {
  if (!s.bonded && overlap_m <= 0.0) return 0.0;
  const double ks = s.bonded ? p.ks_N_per_m : p.linear.ks_N_per_m;
  const double normal = overlap_m >= 0.0
                            ? densifying_energy(p.linear.kn_N_per_m, p.linear.densify, overlap_m)
                            : densifying_energy(p.kn_N_per_m, p.stiffen_tension, -overlap_m);
  return normal + detail::spring_energy(s.fs_N.squaredNorm(), ks);
}

// The step given the step's relative motion and the carry of the stored plane, built from
// s.normal (or n when unset) to n with m.twirl_rad (see linear_compression_only_step).
BOXDEM_ALWAYS_INLINE ContactBondResult contact_bond_step(const ContactBondParams& p,
                                                         const ContactBondState& s, const Vec3& n,
                                                         double overlap_m, const RelativeMotion& m,
                                                         const PlaneCarry& carry) {
  ContactBondResult r;
  if (!s.bonded) {
    const LinearContactResult u = linear_compression_only_step(
        p.linear, ShearHistory{s.fs_N, s.normal}, n, overlap_m, m, carry);
    r.state = ContactBondState{u.state.fs_N, u.state.normal, false};
    r.force_on_a_N = u.force_on_a_N;
    r.normal_force_N = u.normal_force_N;
    r.slip_energy_J = u.slip_energy_J;
    r.sliding = u.sliding;
    r.kn_N_per_m = u.kn_N_per_m;
    r.ks_N_per_m = u.ks_N_per_m;
    return r;
  }
  const Vec3 fs = carry(s.fs_N) - p.ks_N_per_m * m.du_s_m;
  // Two half-springs, each active on its own side of zero overlap, each densifying.hpp's law
  // (linear, they are k_lin max(d, 0) and k_cbn min(d, 0), to the bit: -(k x) is k (-x)).
  const SpringResponse compression =
      densifying_spring(p.linear.kn_N_per_m, p.linear.densify, std::max(overlap_m, 0.0));
  const SpringResponse tension =
      densifying_spring(p.kn_N_per_m, p.stiffen_tension, std::max(-overlap_m, 0.0));
  const double fn = compression.force_N - tension.force_N;
  r.tensile_force_N = -fn;
  // An unbreakable shear strength (a pad's) needs no |F_s|: a square root per bond and step.
  r.shear_force_N = p.shear_strength_N < kUnbreakable ? fs.norm() : 0.0;
  r.state.normal = n;
  r.state.fs_N = fs;
  r.failure = r.tensile_force_N > p.tensile_strength_N ? BondFailure::kTension
              : r.shear_force_N > p.shear_strength_N   ? BondFailure::kShear
                                                       : BondFailure::kNone;
  if (r.failure == BondFailure::kNone) {
    r.normal_force_N = fn;
    r.kn_N_per_m = overlap_m >= 0.0 ? compression.stiffness_N_per_m : tension.stiffness_N_per_m;
    r.ks_N_per_m = p.ks_N_per_m;
    r.force_on_a_N = -(fn * n + fs);
    return r;
  }
  const double energy_before = contact_bond_strain_energy(p, r.state, overlap_m);
  r.state.bonded = false;
  r.state.fs_N = Vec3::Zero();
  // A tensile break drops both forces (PFC). After a shear break the forces survive as far as the
  // unbonded law allows them: in compression, the normal spring stays and the shear force drops to
  // mu F_n at once (no slip displacement happens in this step, so no slip energy); in tension,
  // nothing is left.
  if (r.failure == BondFailure::kShear && overlap_m > 0.0) {
    r.normal_force_N = fn;
    const double limit = p.linear.friction * fn;
    const double f = r.shear_force_N;
    r.state.fs_N = f > limit ? Vec3(fs * (limit / f)) : fs;
    r.kn_N_per_m = compression.stiffness_N_per_m;
    r.ks_N_per_m = p.linear.ks_N_per_m;
    r.force_on_a_N = -(fn * n + r.state.fs_N);
  }
  r.break_energy_J = energy_before - contact_bond_strain_energy(p, r.state, overlap_m);
  return r;
}

inline ContactBondResult contact_bond_step(const ContactBondParams& p, const ContactBondState& s,
                                           const ContactKinematics& kin, double overlap_m,
                                           double dt_s) {
  const Vec3& n = kin.normal;
  const RelativeMotion m = relative_motion(kin, dt_s);
  return contact_bond_step(p, s, n, overlap_m, m, carry_from_stored(s.normal, n, m.twirl_rad));
}

}  // namespace boxdem::laws
