// Rigid-body rotation kernels. The free motion of an asymmetric body is drifted by the symmetric
// splitting of its kinetic energy into rotations about the three principal axes (the NO_SQUISH
// scheme of Miller et al., J. Chem. Phys. 116, 8649 (2002), in quaternion form): each sub-step is
// an exact rotation, the world angular momentum is conserved exactly, and the scheme is symplectic
// and time-reversible, so energy errors stay bounded instead of drifting.
#pragma once
#include <cmath>

#include "solver/core/types.hpp"

namespace boxdem::dynamics {

// cos(h) and sin(h) / h for a half angle h given as h^2. One DEM step turns a body by micro-
// radians, where the Taylor series to h^4 is exact to rounding (the first omitted terms are
// h^6/720 and h^6/5040, below 1e-21 for h < 1e-3); larger angles go to the library. This keeps
// libm's sincos, and the square root it needs, out of the per-body loop.
inline void half_angle_terms(double h2, double& cos_h, double& sinc_h) {
  if (h2 < 1e-6) {
    cos_h = 1.0 - h2 * (0.5 - h2 * (1.0 / 24.0));
    sinc_h = 1.0 - h2 * ((1.0 / 6.0) - h2 * (1.0 / 120.0));
    return;
  }
  const double h = std::sqrt(h2);
  cos_h = std::cos(h);
  sinc_h = std::sin(h) / h;
}

// Rotates orientation q by the world-frame rotation vector theta (angle = |theta|).
inline Quat rotate_world(const Quat& q, const Vec3& theta) {
  const double angle2 = theta.squaredNorm();
  if (angle2 == 0.0) return q;
  double c, sinc;
  half_angle_terms(0.25 * angle2, c, sinc);
  const double s = 0.5 * sinc;  // sin(angle/2) / angle
  const Quat dq(c, s * theta.x(), s * theta.y(), s * theta.z());
  return (dq * q).normalized();
}

// Free rotation for time h of a body with principal moments I and world angular momentum L,
// starting from orientation q (principal frame -> world).
inline Quat free_rotation_drift(const Quat& q_in, const Vec3& L_world, const Vec3& I, double h) {
  Quat q = q_in;
  Vec3 pi = q.conjugate() * L_world;  // body-frame angular momentum
  static constexpr int kAxis[5] = {2, 1, 0, 1, 2};
  static constexpr double kFraction[5] = {0.5, 0.5, 1.0, 0.5, 0.5};
  for (int s = 0; s < 5; ++s) {
    const int k = kAxis[s];
    const double phi = kFraction[s] * h * pi[k] / I[k];
    if (phi == 0.0) continue;
    // Half-angle terms give both the quaternion of the sub-rotation and, by the double-angle
    // formulas, the rotation of the body-frame momentum.
    double ch, sinc;
    half_angle_terms(0.25 * phi * phi, ch, sinc);
    const double sh = 0.5 * phi * sinc;  // sin(phi / 2)
    const double c = 1.0 - 2.0 * sh * sh, sn = 2.0 * sh * ch;
    // Body frame turns by +phi about its axis k; the fixed L's body components turn by -phi.
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const double pa = pi[a], pb = pi[b];
    pi[a] = c * pa + sn * pb;
    pi[b] = -sn * pa + c * pb;
    // q * (ch, sh e_k), written out: the general product spent twelve of its sixteen products
    // on the zeros of the sub-rotation, and a zero term changes no sum, so the values are the
    // product's.
    const double qw = q.w(), qk = q.vec()[k], qa = q.vec()[a], qb = q.vec()[b];
    q.w() = qw * ch - qk * sh;
    q.vec()[k] = qw * sh + qk * ch;
    q.vec()[a] = qa * ch + qb * sh;
    q.vec()[b] = qb * ch - qa * sh;
  }
  return q.normalized();
}

}  // namespace boxdem::dynamics
