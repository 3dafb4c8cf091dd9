// Parallel bond of Potyondy & Cundall (2004), "A bonded-particle model for rock", Int. J. Rock
// Mech. Min. Sci. 41:1329-1364, as PFC3D implements it (Itasca, PFC documentation, "Linear
// Parallel Bond Model", linearpbond, with inactive dashpots and zero reference gap): a disc of
// elastic cement of radius R on the contact plane, centred at the contact point, that carries a
// force and a moment between two pebbles or a pebble and a wall, and breaks when the largest
// normal or shear stress at its rim exceeds its strength. This file owns that law as a pure
// kernel: state in, new state and forces out. It knows nothing of bond lists or bodies.
//
// Section (PFC: R = lambda min(R_a, R_b); a pebble-wall bond uses the pebble's radius):
//   A = pi R^2,   I = pi R^4 / 4,   J = 2 I = pi R^4 / 2.
// Incremental update per step, with the relative motion of contact_frame.hpp (b relative to a):
//   F_n += k_n A du_n          (tension positive, du_n = opening)
//   F_s := carry(F_s) - k_s A du_s
//   M_t -= k_s J dtheta_t
//   M_b := carry(M_b) - k_n I dtheta_b
// where carry() turns the stored in-plane vectors with the contact plane (see contact_frame.hpp).
// F_s, M_t, M_b are what the bond applies to b (PFC's convention: the increments oppose b's
// motion relative to a). The bond applies to b the force -F_n n + F_s and the moment M_t n + M_b,
// and to a the opposite of both; the force acts at the contact point, so the engine adds
// (x_c - x_a) x F to a's torque and (x_c - x_b) x (-F) to b's.
// Failure (PFC, with beta = pb_mcf, the moment-contribution factor; beta = 1 is Potyondy &
// Cundall's form):
//   sigma = F_n / A + beta |M_b| R / I  > tensile strength  -> tensile break
//   tau   = |F_s| / A + beta |M_t| R / J > shear strength   -> shear break (no friction angle:
//                                                              the paper gives one shear strength)
// A broken bond is removed with its force and moment in the step it breaks, as in PFC, and carries
// nothing afterwards. Strengths of kUnbreakable (1e60) never break.
#pragma once
#include <algorithm>
#include <cmath>

#include "solver/core/types.hpp"
#include "solver/laws/contact_frame.hpp"

namespace boxdem::laws {

struct ParallelBondParams {
  double kn_Pa_per_m = 0.0;                   // normal stiffness per area (PFC pb_kn)
  double ks_Pa_per_m = 0.0;                   // shear stiffness per area (PFC pb_ks)
  double radius_multiplier = 1.0;             // PFC pb_rmul
  double tensile_strength_Pa = kUnbreakable;  // PFC pb_ten
  double shear_strength_Pa = kUnbreakable;    // PFC pb_coh with pb_fa = 0
  double moment_contribution = 1.0;           // PFC pb_mcf
};

// Cross-section of one bond; fixed at bonding (the pebbles' radii do not change), so the engine may
// compute it once and keep it with the bond.
struct ParallelBondSection {
  double radius_m = 0.0;
  double area_m2 = 0.0;
  double inertia_m4 = 0.0;  // I, second moment about a diameter
  double polar_m4 = 0.0;    // J = 2 I
  // Rim-stress factors, so the failure check of every step multiplies instead of dividing:
  // sigma = F_n / A + beta |M_b| R / I, tau = |F_s| / A + beta |M_t| R / J.
  double inv_area_per_m2 = 0.0;
  double bending_stress_per_Nm = 0.0;   // R / I
  double twisting_stress_per_Nm = 0.0;  // R / J
};

// radius_b_m = +infinity for a wall (std::numeric_limits<double>::infinity()), so that
// min(R_a, R_b) = R_a needs no special case.
inline ParallelBondSection parallel_bond_section(const ParallelBondParams& p, double radius_a_m,
                                                 double radius_b_m) {
  ParallelBondSection s;
  s.radius_m = p.radius_multiplier * std::min(radius_a_m, radius_b_m);
  const double r2 = s.radius_m * s.radius_m;
  s.area_m2 = kPi * r2;
  s.inertia_m4 = 0.25 * kPi * r2 * r2;
  s.polar_m4 = 2.0 * s.inertia_m4;
  s.inv_area_per_m2 = 1.0 / s.area_m2;
  s.bending_stress_per_Nm = s.radius_m / s.inertia_m4;
  s.twisting_stress_per_Nm = s.radius_m / s.polar_m4;
  return s;
}

struct ParallelBondState {
  double fn_N = 0.0;           // normal force, tension positive
  Vec3 fs_N = Vec3::Zero();    // shear force on b, in the contact plane of `normal`
  double mt_Nm = 0.0;          // twisting moment on b about +normal
  Vec3 mb_Nm = Vec3::Zero();   // bending moment on b, in the contact plane of `normal`
  Vec3 normal = Vec3::Zero();  // contact normal (a -> b) of the last update
  bool broken = false;
};

// A fresh, unloaded bond across the current contact normal (PFC bonds carry no force when made).
inline ParallelBondState make_parallel_bond(const Vec3& normal) {
  ParallelBondState s;
  s.normal = normal;
  return s;
}

struct ParallelBondResult {
  ParallelBondState state;
  Vec3 force_on_a_N = Vec3::Zero();    // b gets the opposite; acts at the contact point
  Vec3 moment_on_a_Nm = Vec3::Zero();  // b gets the opposite
  // Largest rim stresses after this step's update (tension positive); on a break, the stresses
  // that broke the bond. Zero for a bond that was already broken, and for one whose strengths
  // are both kUnbreakable (never evaluated).
  double sigma_Pa = 0.0;
  double tau_Pa = 0.0;
  BondFailure failure = BondFailure::kNone;
  // Elastic energy the bond held when it broke, lost with it (for an energy balance); else zero.
  double break_energy_J = 0.0;
  // The bond's stiffnesses, for the time-step estimate: k_n A, k_s A [N/m]; k_n I, k_s J [Nm/rad].
  double kn_N_per_m = 0.0;
  double ks_N_per_m = 0.0;
  double kbend_Nm_per_rad = 0.0;
  double ktwist_Nm_per_rad = 0.0;
};

// Elastic energy stored in the bond: each of its four springs holds F^2 / (2 k).
inline double parallel_bond_strain_energy(const ParallelBondParams& p,
                                          const ParallelBondSection& sec,
                                          const ParallelBondState& s) {
  if (s.broken) return 0.0;
  auto spring = [](double f2, double k) { return k > 0.0 ? 0.5 * f2 / k : 0.0; };
  return spring(s.fn_N * s.fn_N, p.kn_Pa_per_m * sec.area_m2) +
         spring(s.fs_N.squaredNorm(), p.ks_Pa_per_m * sec.area_m2) +
         spring(s.mt_Nm * s.mt_Nm, p.ks_Pa_per_m * sec.polar_m4) +
         spring(s.mb_Nm.squaredNorm(), p.kn_Pa_per_m * sec.inertia_m4);
}

// The step given the step's relative motion and the carry of the stored plane, built from
// s.normal (or n when unset) to n with m.twirl_rad: a pair that also has a contact bond shares
// both with it.
BOXDEM_ALWAYS_INLINE ParallelBondResult parallel_bond_step(const ParallelBondParams& p,
                                                           const ParallelBondSection& sec,
                                                           const ParallelBondState& s,
                                                           const Vec3& n, const RelativeMotion& m,
                                                           const PlaneCarry& carry) {
  ParallelBondResult r;
  if (s.broken) {
    r.state = s;
    return r;
  }
  r.kn_N_per_m = p.kn_Pa_per_m * sec.area_m2;
  r.ks_N_per_m = p.ks_Pa_per_m * sec.area_m2;
  r.kbend_Nm_per_rad = p.kn_Pa_per_m * sec.inertia_m4;
  r.ktwist_Nm_per_rad = p.ks_Pa_per_m * sec.polar_m4;

  ParallelBondState& out = r.state;
  out.normal = n;
  out.fn_N = s.fn_N + r.kn_N_per_m * m.du_n_m;
  out.fs_N = carry(s.fs_N) - r.ks_N_per_m * m.du_s_m;
  out.mt_Nm = s.mt_Nm - r.ktwist_Nm_per_rad * m.dtheta_t_rad;
  out.mb_Nm = carry(s.mb_Nm) - r.kbend_Nm_per_rad * m.dtheta_b_rad;

  // An unbreakable bond (a pad's) skips its rim stresses: two square roots in a kernel that runs
  // for every bond of every step.
  if (p.tensile_strength_Pa < kUnbreakable || p.shear_strength_Pa < kUnbreakable) {
    r.sigma_Pa = out.fn_N * sec.inv_area_per_m2 +
                 p.moment_contribution * out.mb_Nm.norm() * sec.bending_stress_per_Nm;
    r.tau_Pa = out.fs_N.norm() * sec.inv_area_per_m2 +
               p.moment_contribution * std::abs(out.mt_Nm) * sec.twisting_stress_per_Nm;
    if (r.sigma_Pa > p.tensile_strength_Pa) {
      r.failure = BondFailure::kTension;
    } else if (r.tau_Pa > p.shear_strength_Pa) {
      r.failure = BondFailure::kShear;
    }
  }
  if (r.failure != BondFailure::kNone) {
    r.break_energy_J = parallel_bond_strain_energy(p, sec, out);
    out = ParallelBondState{};
    out.normal = n;
    out.broken = true;
    r.kn_N_per_m = r.ks_N_per_m = r.kbend_Nm_per_rad = r.ktwist_Nm_per_rad = 0.0;
    return r;
  }
  r.force_on_a_N = out.fn_N * n - out.fs_N;
  r.moment_on_a_Nm = -(out.mt_Nm * n + out.mb_Nm);
  return r;
}

inline ParallelBondResult parallel_bond_step(const ParallelBondParams& p,
                                             const ParallelBondSection& sec,
                                             const ParallelBondState& s,
                                             const ContactKinematics& kin, double dt_s) {
  if (s.broken) {
    ParallelBondResult r;
    r.state = s;
    return r;
  }
  const Vec3& n = kin.normal;
  const RelativeMotion m = relative_motion(kin, dt_s);
  return parallel_bond_step(p, sec, s, n, m, carry_from_stored(s.normal, n, m.twirl_rad));
}

}  // namespace boxdem::laws
