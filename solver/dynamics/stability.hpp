// Bounds on the highest vibration frequency of a rigid body on its springs, for the explicit
// step's stability limit (central differences are stable for omega * dt < 2).
#pragma once
#include <Eigen/Eigenvalues>

#include "solver/core/types.hpp"

namespace boxdem::dynamics {

// Adds to K (world frame) the rotational stiffness of a spring of stiffness k acting at lever
// arm rho from the centre of mass. The spring is taken as isotropic: a contact's kn n n^T +
// ks (1 - n n^T) is below k 1 in the positive semi-definite order whenever k >= max(kn, ks), so
// the bound stays on the safe side without knowing the contact's normal. A small rotation theta
// moves the point by theta x rho, and the spring answers with the torque
// k (|rho|^2 theta - rho (rho . theta)).
inline void add_lever_spring(Mat3& K, double k, const Vec3& rho) {
  K.noalias() -= k * rho * rho.transpose();
  K.diagonal().array() += k * rho.squaredNorm();
}

// The same for a spring whose stiffness is kn along the unit normal n and ks across it (a
// contact's or a bond's), exactly: the torque of a small rotation theta is
// ks (|rho|^2 theta - rho (rho . theta)) + (kn - ks) (n x rho) ((n x rho) . theta). A sphere's
// spring acts on the line through its centre (rho parallel to n), so its normal stiffness, however
// stiff, does not resist the sphere's turning; the isotropic bound above charges it in full.
inline void add_lever_spring(Mat3& K, double kn, double ks, const Vec3& rho, const Vec3& n) {
  add_lever_spring(K, ks, rho);
  const Vec3 a = n.cross(rho);
  K.noalias() += (kn - ks) * a * a.transpose();
}

// Largest squared angular frequency of free rotation under the world-frame rotational stiffness
// K, for a body with principal moments I (body frame) and orientation q (body -> world): the
// largest eigenvalue of I^-1/2 R^T K R I^-1/2. Bounding it instead by trace(K) / min(I), as a
// scalar sum does, charges every lever against the smallest moment: for an elongated stone that
// is the axis its levers hardly turn.
inline double max_rotational_omega2(const Mat3& K, const Quat& q, const Vec3& I) {
  const Mat3 R = q.toRotationMatrix();
  const Vec3 d = I.cwiseInverse().cwiseSqrt();
  const Mat3 A = d.asDiagonal() * (R.transpose() * K * R) * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(A, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

}  // namespace boxdem::dynamics
