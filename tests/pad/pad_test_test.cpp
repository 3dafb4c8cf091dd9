// The 1-D pad test and its calibration (solver/scenario/pad_test.hpp) against the closed form and
// the criteria: linear over 0-0.53 MPa (R^2 > 0.999), tension = compression within 2 %,
// soft = 0.092 and hard = 0.28 N/mm^3 within 1 %, a modulus independent of the patch size and of
// the loading speed, and the lattice's state at the peak load. Small patches (12 x 12 spheres a
// layer) keep each test to a few seconds.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/scenario/pad_test.hpp"

namespace boxdem::scenario {
namespace {

PadTestSpec quick(const char* preset, int columns = 12) {
  PadTestSpec s;
  s.pad = pad_preset(preset);
  s.patch_columns = s.patch_rows = columns;
  s.loading_periods = 20.0;
  return s;
}

void expect_linear_and_symmetric(const PadTestResult& r, double target) {
  ASSERT_TRUE(r.compression && r.tension);
  const PadTestCurve& c = *r.compression;
  const PadTestCurve& t = *r.tension;
  EXPECT_TRUE(c.reached_max_stress);
  EXPECT_TRUE(t.reached_max_stress);
  EXPECT_NEAR(c.modulus_N_per_mm3 / target, 1.0, 0.01) << "compression " << c.modulus_N_per_mm3;
  EXPECT_NEAR(t.modulus_N_per_mm3 / target, 1.0, 0.01) << "tension " << t.modulus_N_per_mm3;
  EXPECT_LT(std::abs(r.tension_compression_difference()), 0.02);
  EXPECT_GT(c.r_squared, 0.999);
  EXPECT_GT(t.r_squared, 0.999);
  // The whole load range was covered, in both senses.
  EXPECT_GE(c.peak_stress_Pa, 40e3 / 0.075);
  EXPECT_LE(t.peak_stress_Pa, -0.99 * 40e3 / 0.075);
  EXPECT_LT(t.displacement_m.back(), 0.0);
}

TEST(PadTest, SoftIs0092InCompressionAndTension) {
  const PadTestResult r = pad_test(quick("linear-soft"));
  expect_linear_and_symmetric(r, 0.092);
  const PadTestCurve& c = *r.compression;
  // The soft pad squeezes 5.8 mm of its 8.7 mm at 0.53 MPa.
  EXPECT_NEAR(c.peak_displacement_m / (c.peak_stress_Pa / 0.092e9), 1.0, 0.01);
  EXPECT_NEAR(c.peak_displacement_m, 5.8e-3, 0.1e-3);
  // The lattice keeps its layer order, but each platen interface (one contact per sphere against
  // three between layers) takes a quarter of the squeeze, sinking the outer layers' centres past
  // the platens: the overlap there is the column's force over the interface's spring.
  const LatticeCheck& l = c.lattice;
  EXPECT_TRUE(l.layers_ordered);
  EXPECT_GT(l.min_layer_gap_ratio, 0.3);
  const PadSpec& p = r.pad;
  const double k_platen = p.stiffness.linear_kn_N_per_m +
                          p.stiffness.parallel_bond_kn_Pa_per_m * parallel_bond_area_m2(p);
  const double column = 0.5 * std::sqrt(3.0) * std::pow(2 * p.sphere_radius_m, 2);
  EXPECT_NEAR(l.max_platen_overlap_ratio, c.peak_stress_Pa * column / k_platen / p.sphere_radius_m,
              0.03);
  EXPECT_FALSE(l.centres_between_platens);
  EXPECT_FALSE(l.sound);
  EXPECT_LT(l.max_lateral_drift_ratio, 0.1);
  // In tension nothing overlaps and the lattice is sound.
  EXPECT_TRUE(r.tension->lattice.sound);
  EXPECT_LT(r.tension->peak_overlap_ratio_max, 0.05);
}

TEST(PadTest, HardIs028) {
  expect_linear_and_symmetric(pad_test(quick("linear-hard")), 0.28);
}

TEST(PadTest, Table4AsItStandsMatchesTheClosedForm) {
  const PadTestResult r = pad_test(quick("table4"));
  const double k = r.closed_form.compression_N_per_mm3;
  EXPECT_NEAR(k, 0.2132, 1e-3);
  expect_linear_and_symmetric(r, k);
  EXPECT_TRUE(r.compression->lattice.layers_ordered);
}

TEST(PadTest, Table3AsItStandsIsSofterThanTheTargetAndCollapsesInCompression) {
  PadTestSpec s = quick("table3");
  const PadTestResult r = pad_test(s);
  ASSERT_TRUE(r.compression && r.tension);
  // Tension is linear and as the closed form says: 0.0355, not 0.092.
  EXPECT_NEAR(r.tension->modulus_N_per_mm3 / r.closed_form.tension_N_per_mm3, 1.0, 0.01);
  EXPECT_GT(r.tension->r_squared, 0.999);
  // 0.53 MPa would need 15 mm of its 8.7: the platens pass each other through the lattice.
  const LatticeCheck& l = r.compression->lattice;
  EXPECT_FALSE(l.sound);
  EXPECT_FALSE(l.layers_ordered);
  EXPECT_LT(l.thickness_fraction, 0.0);
}

TEST(PadTest, PatchSizeDoesNotChangeTheModulus) {
  PadTestSpec small = quick("linear-soft", 10);
  PadTestSpec large = quick("linear-soft", 16);
  small.tension = large.tension = false;
  const PadTestResult a = pad_test(small), b = pad_test(large);
  EXPECT_NEAR(a.compression->modulus_N_per_mm3 / b.compression->modulus_N_per_mm3, 1.0, 0.005);
  // The free-edge figure does depend on it: edge spheres miss neighbours.
  EXPECT_LT(a.compression->free_edge_modulus_N_per_mm3, b.compression->free_edge_modulus_N_per_mm3);
}

TEST(PadTest, HalvingTheSpeedDoesNotChangeTheModulus) {
  PadTestSpec fast = quick("linear-soft", 10);
  fast.tension = false;
  PadTestSpec slow = fast;
  slow.loading_periods = 2 * fast.loading_periods;
  const PadTestResult a = pad_test(fast), b = pad_test(slow);
  EXPECT_NEAR(b.compression->platen_speed_m_per_s / a.compression->platen_speed_m_per_s, 0.5,
              1e-12);
  EXPECT_NEAR(a.compression->modulus_N_per_mm3 / b.compression->modulus_N_per_mm3, 1.0, 0.003);
}

TEST(PadTest, CalibrationReachesATargetWithinOnePercent) {
  PadTestSpec s = quick("table3", 10);
  s.loading_periods = 10.0;  // two to four tests here; the modulus moves < 0.1 % with this
  const CalibrationResult c = calibrate_pad(0.15, s);
  ASSERT_TRUE(c.converged);
  ASSERT_FALSE(c.steps.empty());
  const CalibrationStep& last = c.steps.back();
  EXPECT_NEAR(last.compression_N_per_mm3 / 0.15, 1.0, 0.01);
  EXPECT_NEAR(last.tension_N_per_mm3 / 0.15, 1.0, 0.01);
  // One factor on Table 3, ratios kept.
  const PadStiffness& k = c.pad.stiffness;
  EXPECT_NEAR(k.linear_kn_N_per_m / 500.1, c.scale, 1e-12);
  EXPECT_NEAR(k.parallel_bond_kn_Pa_per_m / 4.6e7, c.scale, 1e-12);
  EXPECT_NEAR(k.contact_bond_ks_N_per_m / 500.1, c.scale, 1e-12);
  // A custom pad given by its modulus resolves the same way.
  PadSpec custom = pad_preset("table3");
  custom.target_bedding_modulus_N_per_mm3 = 0.15;
  const PadSpec resolved = resolve_pad_spec(custom, s);
  EXPECT_FALSE(resolved.target_bedding_modulus_N_per_mm3);
  EXPECT_NEAR(resolved.stiffness.linear_kn_N_per_m / k.linear_kn_N_per_m, 1.0, 1e-9);
}

// The working pads (densifying, issue 30), calibrated on a 20 x 20 patch at the default speed,
// re-measured on a 16 x 16 patch at half that platen speed up to a uniform 1 MPa: C_stat within
// 3 % of its target, a box-range secant well above it (the pad stiffens as it closes), and a
// lattice that holds: no pad-pad overlap and no platen overlap beyond half a radius.
void expect_working_pad(const char* preset, double c_stat) {
  PadTestSpec s = quick(preset, 16);
  s.loading_periods = 80.0;
  s.max_stress_Pa = 1e6;
  s.tension = false;
  const PadTestResult r = pad_test(s);
  ASSERT_TRUE(r.compression);
  const PadTestCurve& c = *r.compression;
  EXPECT_TRUE(c.reached_max_stress);
  EXPECT_NEAR(c.c_stat_N_per_mm3 / c_stat, 1.0, 0.03) << c.c_stat_N_per_mm3;
  EXPECT_GT(c.box_secant_N_per_mm3, 1.4 * c.c_stat_N_per_mm3);
  EXPECT_TRUE(c.lattice.sound);
  EXPECT_LT(c.lattice.max_pad_overlap_ratio, 0.5);
  EXPECT_LT(c.lattice.max_platen_overlap_ratio, 0.5);
  EXPECT_GT(c.lattice.thickness_fraction, 0.45);  // the closure limit (0.55 of t) holds
}

TEST(PadTest, DensifyingSoftHoldsAtOneMegapascal) {
  expect_working_pad("soft", 0.092);
}
TEST(PadTest, DensifyingHardHoldsAtOneMegapascal) {
  expect_working_pad("hard", 0.28);
}

// Tension stays linear: the small-strain closed form of the same springs.
// Without its stretch limit the densifying pad is linear in tension (its closed form); with the
// presets' (0.65 r) the 1-D tension test, which pulls the stack to some twice its thickness's
// worth of bond stretch, stiffens it well beyond that.
TEST(PadTest, DensifyingPadIsLinearInTensionWithoutItsStretchLimit) {
  PadTestSpec s = quick("soft");
  s.compression = false;
  s.pad.stretch_limit_fraction = 0.0;
  const PadTestResult r = pad_test(s);
  ASSERT_TRUE(r.tension);
  EXPECT_NEAR(r.tension->modulus_N_per_mm3 / r.closed_form.tension_N_per_mm3, 1.0, 0.02);
  EXPECT_GT(r.tension->r_squared, 0.999);
  s.pad.stretch_limit_fraction = pad_preset("soft").stretch_limit_fraction;
  const PadTestResult stiffened = pad_test(s);
  ASSERT_TRUE(stiffened.tension);
  EXPECT_GT(stiffened.tension->modulus_N_per_mm3, 1.5 * r.tension->modulus_N_per_mm3);
}

TEST(PadTest, NaturalPeriodOfOneSphereBetweenPlatens) {
  PadSpec p = pad_preset("linear-soft");
  p.layers = 1;
  const double m = 1400.0 * 4.0 / 3.0 * kPi * std::pow(p.sphere_radius_m, 3);
  const double k = p.stiffness.linear_kn_N_per_m +
                   p.stiffness.parallel_bond_kn_Pa_per_m * parallel_bond_area_m2(p);
  EXPECT_NEAR(pad_natural_period_s(p), 2 * kPi * std::sqrt(m / (2 * k)), 1e-12);
}

}  // namespace
}  // namespace boxdem::scenario
