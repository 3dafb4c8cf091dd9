// Basic numeric types shared by every part of the solver. All quantities are SI.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace boxdem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// Small kernels that the bond loop calls several times a bond: inside that large loop GCC's
// inliner left them as calls, arguments and results through the stack, which held a third of the
// pad step's profile samples (bench_pad).
#if defined(__GNUC__)
#define BOXDEM_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define BOXDEM_ALWAYS_INLINE inline
#endif

inline constexpr double kPi = 3.14159265358979323846;

// A value large enough to mean "never breaks" (the paper uses 1e60 for the pad's bond strengths).
inline constexpr double kUnbreakable = 1e60;

}  // namespace boxdem
