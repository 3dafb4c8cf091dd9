// The densifying pad spring (laws/densifying.hpp) against its closed form: the rational branch,
// its tangent and its energy; the linear continuation past the knee; the linear spring as the
// special case, to the bit; no pole for any overlap.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "solver/laws/densifying.hpp"

namespace boxdem::laws {
namespace {

constexpr double kK0 = 1295.0;       // N/m, the order of the soft pad's compression spring
constexpr double kClosure = 1.0e-3;  // m
constexpr double kKnee = 0.75;

TEST(Densifying, LinearSpringIsTheLinearLawToTheBit) {
  const Densification lin = make_densification(0.0, kKnee);
  EXPECT_TRUE(lin.linear());
  for (double d : {0.0, 1e-9, 3.3e-5, 1.234567e-4, 2e-3, 0.5}) {
    const SpringResponse r = densifying_spring(kK0, lin, d);
    EXPECT_EQ(r.force_N, kK0 * d) << d;
    EXPECT_EQ(r.stiffness_N_per_m, kK0) << d;
    EXPECT_EQ(densifying_energy(kK0, lin, d), 0.5 * kK0 * d * d) << d;
  }
}

TEST(Densifying, RationalBranchMatchesItsClosedForm) {
  const Densification s = make_densification(kClosure, kKnee);
  for (double frac : {0.01, 0.1, 0.3, 0.5, 0.7, 0.75}) {
    const double d = frac * kClosure;
    const SpringResponse r = densifying_spring(kK0, s, d);
    const double closed = kK0 * d / std::pow(1.0 - d / kClosure, 2);
    EXPECT_NEAR(r.force_N, closed, 1e-12 * closed) << frac;
    const double tangent = kK0 * (1.0 + d / kClosure) / std::pow(1.0 - d / kClosure, 3);
    EXPECT_NEAR(r.stiffness_N_per_m, tangent, 1e-12 * tangent) << frac;
  }
  // Small overlaps: the small-strain stiffness k0.
  EXPECT_NEAR(densifying_spring(kK0, s, 1e-9).stiffness_N_per_m, kK0, 1e-5 * kK0);
}

TEST(Densifying, TangentIsTheDerivativeAndEnergyTheIntegral) {
  const Densification s = make_densification(kClosure, kKnee);
  for (double frac : {0.05, 0.4, 0.7, 0.8, 1.2, 3.0}) {
    const double d = frac * kClosure, h = 1e-9;
    const double fd =
        (densifying_spring(kK0, s, d + h).force_N - densifying_spring(kK0, s, d - h).force_N) /
        (2 * h);
    const double k = densifying_spring(kK0, s, d).stiffness_N_per_m;
    EXPECT_NEAR(fd, k, 1e-5 * k) << frac;
    const double de =
        (densifying_energy(kK0, s, d + h) - densifying_energy(kK0, s, d - h)) / (2 * h);
    const double f = densifying_spring(kK0, s, d).force_N;
    EXPECT_NEAR(de, f, 1e-5 * f) << frac;
    // Simpson over 2000 intervals from 0.
    const int n = 2000;
    double sum = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      sum += w * densifying_spring(kK0, s, d * i / n).force_N;
    }
    const double integral = sum * (d / n) / 3.0;
    EXPECT_NEAR(densifying_energy(kK0, s, d), integral, 1e-7 * integral) << frac;
  }
}

TEST(Densifying, PastTheKneeTheLawIsLinearWithBoundedStiffness) {
  const Densification s = make_densification(kClosure, kKnee);
  const double knee = kKnee * kClosure;
  const double k_knee = kK0 * (1.0 + kKnee) / std::pow(1.0 - kKnee, 3);
  EXPECT_NEAR(k_knee, 112.0 * kK0, 1e-9 * k_knee);
  // Continuous at the knee, force and tangent.
  const SpringResponse below = densifying_spring(kK0, s, knee);
  const SpringResponse above = densifying_spring(kK0, s, std::nextafter(knee, 1.0));
  EXPECT_NEAR(above.force_N, below.force_N, 1e-9 * below.force_N);
  EXPECT_NEAR(above.stiffness_N_per_m, below.stiffness_N_per_m, 1e-9 * k_knee);
  // Through and far past the closure: finite, monotone, the knee's tangent; no pole.
  double last = below.force_N;
  for (double frac : {0.9, 1.0, 1.5, 10.0, 1e3}) {
    const SpringResponse r = densifying_spring(kK0, s, frac * kClosure);
    EXPECT_TRUE(std::isfinite(r.force_N)) << frac;
    EXPECT_GT(r.force_N, last) << frac;
    EXPECT_EQ(r.stiffness_N_per_m, kK0 * s.knee_stiffness) << frac;
    EXPECT_NEAR(r.force_N, below.force_N + k_knee * (frac * kClosure - knee), 1e-9 * r.force_N)
        << frac;
    last = r.force_N;
  }
}

TEST(Densifying, TenTimesTheBoxTestPressureDoesNotReachTheClosure) {
  // One HCP column of 1.65 mm spheres ((sqrt 3 / 2) d^2 = 9.43 mm^2) under ten times the box
  // test's mean bearing pressure, 40 kN / 0.075 m^2: 50 N on the spring.
  const double column = std::sqrt(3.0) / 2.0 * 3.3e-3 * 3.3e-3;
  const double force = 10.0 * 40e3 / 0.075 * column;
  const Densification s = make_densification(kClosure, kKnee);
  double lo = 0.0, hi = 10.0 * kClosure;  // the force is monotone in d: bisect
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (densifying_spring(kK0, s, mid).force_N < force ? lo : hi) = mid;
  }
  EXPECT_LT(lo, kClosure);
  // A linear spring of the same k0 would need 39 closures' worth.
  EXPECT_GT(force / kK0, 30.0 * kClosure);
}

// Why the soft pad can read a stiffer box than the hard one (docs/results.md, issue 30): the
// presets share the closure and the knee and differ in k0 only (hard = 4.70 x soft). At one
// force, the softer spring sits nearer its closure, and below the knee its tangent then grows
// as F^(3/2) / k0^(1/2): above about 3 k0_soft dc the soft spring is the stiffer one, up to
// 1.9 x, until it passes its knee. Uniform 0.04-0.53 MPa (the calibration) loads a spring to
// about 1.3 k0_soft dc, where the soft one is softer; the 1.5-7 MPa under stones loads it to
// 4-17 k0_soft dc, where it is 1.2-1.6 x stiffer.
TEST(Densifying, AtOneForceTheSofterSpringIsStifferBelowItsKnee) {
  const Densification s = make_densification(kClosure, 0.9);  // the presets' knee
  const double k_soft = kK0, k_hard = 4.70 * kK0;
  const auto tangent_at = [&](double k0, double force) {
    double lo = 0.0, hi = 10.0 * kClosure;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (densifying_spring(k0, s, mid).force_N < force ? lo : hi) = mid;
    }
    return densifying_spring(k0, s, lo).stiffness_N_per_m;
  };
  const double unit = k_soft * kClosure;
  EXPECT_LT(tangent_at(k_soft, 1.0 * unit), 0.7 * tangent_at(k_hard, 1.0 * unit));
  EXPECT_GT(tangent_at(k_soft, 10.0 * unit), 1.4 * tangent_at(k_hard, 10.0 * unit));
  EXPECT_GT(tangent_at(k_soft, 50.0 * unit), 1.8 * tangent_at(k_hard, 50.0 * unit));
  // Past the soft knee (F(d*) = 90 k0 dc) the order returns.
  EXPECT_LT(tangent_at(k_soft, 300.0 * unit), tangent_at(k_hard, 300.0 * unit));
}

TEST(Densifying, RefusesParametersOutOfRange) {
  EXPECT_THROW(make_densification(-1e-3, kKnee), std::invalid_argument);
  EXPECT_THROW(make_densification(std::numeric_limits<double>::infinity(), kKnee),
               std::invalid_argument);
  EXPECT_THROW(make_densification(kClosure, 0.0), std::invalid_argument);
  EXPECT_THROW(make_densification(kClosure, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace boxdem::laws
