// An Eigen 3-vector into and out of lane l of a batched kernel's component-major array
// (v[axis][lane]; bond_batch.hpp, hertz_batch.hpp).
#pragma once
#include "solver/core/types.hpp"

namespace boxdem::laws {

template <int W>
void put_lane(double (&v)[3][W], int l, const Vec3& x) {
  v[0][l] = x.x();
  v[1][l] = x.y();
  v[2][l] = x.z();
}

template <int W>
Vec3 get_lane(const double (&v)[3][W], int l) {
  return Vec3(v[0][l], v[1][l], v[2][l]);
}

}  // namespace boxdem::laws
