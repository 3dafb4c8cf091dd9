// The ballast-pad contact study's pieces (solver/scenario/pad_study.hpp) at a small scale: one
// clump indents the pad under every law, a ballast-stiff contact costs time step while the pad's
// own does not, the ballast-platen pad test, and the aggregation of smoke box tests.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>

#include "solver/core/error.hpp"
#include "solver/scenario/pad_study.hpp"

namespace boxdem::scenario {
namespace {

IndentationSpec small_indentation(BallastPadContact law) {
  IndentationSpec s;
  s.pad = pad_preset("linear-soft");
  s.pad.ballast_contact = law;
  s.patch_columns = s.patch_rows = 10;
  s.sieve_size_m = 0.014;
  s.max_force_N = 12.0;
  s.speed_m_per_s = 0.1;
  return s;
}

TEST(PadStudy, IndentationByOneClump) {
  const IndentationResult lin = indent_pad(small_indentation(BallastPadContact::kLinear));
  const IndentationResult hz = indent_pad(small_indentation(BallastPadContact::kHertzBallast));
  for (const IndentationResult* r : {&lin, &hz}) {
    EXPECT_TRUE(r->reached_max_force) << to_string(r->law);
    EXPECT_FALSE(r->reached_sleeper);
    EXPECT_GT(r->pad_contacts_at_peak, 0);
    EXPECT_GT(r->depth_at_max_force_m, 0.0);
    ASSERT_EQ(r->depth_at_force_fraction_m.size(), 4u);
    // Deeper with more force.
    EXPECT_LT(r->depth_at_force_fraction_m[0], r->depth_at_force_fraction_m[3]);
  }
  // The stiff contact leaves the compliance to the lattice: less overlap, a shallower dent, and
  // a much smaller time step.
  EXPECT_LT(hz.peak_ballast_overlap_ratio, 0.1 * lin.peak_ballast_overlap_ratio);
  EXPECT_LT(hz.depth_at_max_force_m, lin.depth_at_max_force_m);
  EXPECT_LT(hz.dt_min_s, 0.5 * lin.dt_min_s);
  // The pad's own contact costs nothing beyond the pad's step.
  EXPECT_GT(lin.dt_min_s, 0.9 * 6.0e-6);
}

// One stone pressed into a pad on a rigid sleeper (issue 30): a 40 mm library stone, flat side
// or corner first, up to `force_N`.
IndentationSpec indentation(const char* pad, const char* stone, StoneUnderPadSpec::Facing facing,
                            double force_N) {
  IndentationSpec s;
  s.pad = pad_preset(pad);
  s.stone = stone;
  s.facing = facing;
  s.sieve_size_m = 0.040;
  s.max_force_N = force_N;
  s.speed_m_per_s = 0.1;
  return s;
}

// Issue 30's indentation check: a 40 mm library stone, corner first, pressed to 5 kN (some four
// times the mean stone load under a 40 kN sleeper) into the working soft pad on a rigid sleeper
// does not reach the sleeper, and bonded spheres stay about at their stretch limit (0.71 r
// measured against 0.65 r; the linear branch past the knee lets them a little beyond). The pad
// before it (knee 0.75, linear tension) let this stone touch the sleeper by 2.0 kN. The issue's
// dent of at most 0.6 t is not met: this dent is 0.95 t.
TEST(PadStudy, OneStoneCornerFirstAtFiveKilonewtonsStaysOffTheSleeper) {
  IndentationSpec spec =
      indentation("soft", "ballast-01", StoneUnderPadSpec::Facing::kCorner, 5000.0);
  // 18 x 18 spheres (59 x 50 mm) give the corner's dent of the study's 26 x 26 (8.26 against
  // 8.29 mm) at about half the cost (80 against 170 s, both beside other runs).
  spec.patch_columns = spec.patch_rows = 18;
  const IndentationResult r = indent_pad(spec);
  const double t = pad_thickness_m(spec.pad);
  EXPECT_TRUE(r.reached_max_force);
  EXPECT_FALSE(r.reached_sleeper);
  EXPECT_LT(r.depth_at_max_force_m, t);
  EXPECT_LT(r.peak_pad_extension_ratio, 1.0);
  std::printf(
      "corner first, soft pad, 5 kN: dent %.2f mm (%.2f t), bonded gap %.2f r, %llu steps\n",
      1e3 * r.depth_at_max_force_m, r.depth_at_max_force_m / t, r.peak_pad_extension_ratio,
      static_cast<unsigned long long>(r.steps));
}

// The indentation study of issue 30 (stones flat side and corner first, to 5 kN, some four
// times the mean stone load under a 40 kN sleeper): run with BOXDEM_PAD_STUDY=1 (some 10 min); it
// prints a table of depth (mm, and over the pad's thickness), whether the stone reached the
// sleeper and at what force, the largest ballast-pad overlap, bonded gap and sideways move of a
// pad sphere over r. Not a CI test: the criterion (no sleeper contact, a dent of at most
// 0.6 t) is not met by the soft pad (no contact, but dents of 0.75-0.96 t).
TEST(PadStudy, IndentationTableOfTheWorkingPad) {
  if (!std::getenv("BOXDEM_PAD_STUDY")) GTEST_SKIP() << "set BOXDEM_PAD_STUDY=1 to run the study";
  for (const char* pad : {"soft", "hard", "linear-soft"}) {
    const double t = pad_thickness_m(pad_preset(pad));
    for (const char* stone : {"ballast-01", "ballast-05"}) {
      for (auto facing : {StoneUnderPadSpec::Facing::kFlat, StoneUnderPadSpec::Facing::kCorner}) {
        const IndentationResult r = indent_pad(indentation(pad, stone, facing, 5000.0));
        std::printf("| %s | %s | %s | %.2f | %.2f | %s | %.0f | %.2f | %.2f | %.2f |\n", pad, stone,
                    facing == StoneUnderPadSpec::Facing::kFlat ? "flat" : "corner",
                    1e3 * r.depth_at_max_force_m, r.depth_at_max_force_m / t,
                    r.reached_sleeper ? "yes" : "no", r.force_at_sleeper_N,
                    r.peak_ballast_overlap_ratio, r.peak_pad_extension_ratio,
                    r.peak_pad_lateral_shift_ratio);
        std::fflush(stdout);
      }
    }
  }
}

// One indentation's curve with how the lattice gives way (BOXDEM_PAD_TRACE=pad,stone,flat|corner):
// depth, force, ballast-pad contacts, the largest bonded separation and sideways move over r.
TEST(PadStudy, IndentationTrace) {
  const char* trace = std::getenv("BOXDEM_PAD_TRACE");
  if (!trace) GTEST_SKIP() << "set BOXDEM_PAD_TRACE=pad,stone,flat|corner to trace one run";
  std::string s = trace;
  const auto c1 = s.find(','), c2 = s.rfind(',');
  ASSERT_TRUE(c1 != std::string::npos && c2 != c1) << s;
  const std::string pad = s.substr(0, c1), stone = s.substr(c1 + 1, c2 - c1 - 1);
  const auto facing = s.substr(c2 + 1) == "corner" ? StoneUnderPadSpec::Facing::kCorner
                                                   : StoneUnderPadSpec::Facing::kFlat;
  IndentationSpec spec = indentation(pad.c_str(), stone.c_str(), facing, 5000.0);
  if (const char* f = std::getenv("BOXDEM_PAD_STRETCH"))
    spec.pad.stretch_limit_fraction = std::atof(f);
  if (const char* f = std::getenv("BOXDEM_PAD_KNEE")) spec.pad.knee_fraction = std::atof(f);
  const IndentationResult r = indent_pad(spec);
  for (std::size_t i = 0; i < r.force_N.size(); ++i) {
    std::printf(
        "%.3f mm %.0f N %d contacts, overlap %.2f r, pad-pad %.2f r, extension %.2f r, shift %.2f "
        "r, lift",
        1e3 * r.indentation_m[i], r.force_N[i], r.pad_contacts[i], r.ballast_overlap_ratio[i],
        r.pad_overlap_ratio[i], r.pad_extension_ratio[i], r.pad_lateral_shift_ratio[i]);
    for (double l : r.layer_lift_ratio[i]) std::printf(" %.2f", l);
    std::printf(" r\n");
  }
  std::printf("sleeper reached: %s at %.0f N, %.2f mm; %llu steps, %.0f s\n",
              r.reached_sleeper ? "yes" : "no", r.force_at_sleeper_N, 1e3 * r.depth_at_sleeper_m,
              static_cast<unsigned long long>(r.steps), r.wall_time_s);
}

TEST(PadStudy, BallastPlatenModulus) {
  PadTestSpec t;
  t.pad = pad_preset("linear-soft");
  t.patch_columns = t.patch_rows = 10;
  t.loading_periods = 20;
  t.bottom_platen = BottomPlaten::kBallast;
  const PadTestCurve c = run_pad_test_mode(t, PadTestMode::kCompression);
  // With the default law the ballast face has the same spring as a bonded platen in compression:
  // the calibrated modulus.
  EXPECT_NEAR(c.modulus_N_per_mm3 / 0.092, 1.0, 0.01);
  EXPECT_GT(c.r_squared, 0.999);
  EXPECT_THROW(run_pad_test_mode(t, PadTestMode::kTension), SpecError);
}

TEST(PadStudy, SmokeBoxAggregation) {
  const BoxSmokeRunner fake = [](const PadSpec& pad, std::uint64_t seed) {
    BoxSmokeOutcome o;
    const double law = static_cast<double>(pad.ballast_contact);
    o.permanent_settlement_m = 1e-3 * (1 + law) + 1e-4 * static_cast<double>(seed);
    o.trackbed_stiffness_N_per_m = 1e8 * (1 + law);
    o.mean_dt_s = 1e-6;
    return o;
  };
  const auto rows = compare_ballast_contacts_in_box(
      pad_preset("linear-soft"), {BallastPadContact::kLinear, BallastPadContact::kHertzBallast},
      {1, 2, 3}, fake);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].runs.size(), 3u);
  EXPECT_NEAR(rows[0].mean_settlement_m, 1e-3 + 2e-4, 1e-15);
  EXPECT_NEAR(rows[0].sd_settlement_m, 1e-4, 1e-15);
  EXPECT_NEAR(rows[1].mean_stiffness_N_per_m, 2e8, 1e-6);
  EXPECT_EQ(rows[1].sd_stiffness_N_per_m, 0.0);
}

// The deterministic checks of a faster scheme (issue 8 item 3): the pad-test modulus and one
// stone's free, oblique impact on the pad agree with the exact scheme within 1 %, while the time
// step grows. `faster` turns the exact spec into the scheme's.
void expect_pad_test_modulus_unchanged(const char* scheme,
                                       const std::function<void(PadTestSpec&)>& faster,
                                       double min_dt_gain) {
  PadTestSpec t;
  t.pad = pad_preset("linear-soft");
  t.patch_columns = t.patch_rows = 12;
  t.loading_periods = 20.0;
  t.tension = false;
  const PadTestCurve exact = run_pad_test_mode(t, PadTestMode::kCompression);
  faster(t);
  const PadTestCurve fast = run_pad_test_mode(t, PadTestMode::kCompression);
  std::printf("pad-test modulus: exact %.5f, %s %.5f N/mm^3; min dt %.3g / %.3g s\n",
              exact.modulus_N_per_mm3, scheme, fast.modulus_N_per_mm3, exact.dt_min_s,
              fast.dt_min_s);
  EXPECT_NEAR(fast.modulus_N_per_mm3 / exact.modulus_N_per_mm3, 1.0, 0.01);
  EXPECT_GT(fast.dt_min_s, min_dt_gain * exact.dt_min_s);
}

void expect_impact_unchanged(const std::function<void(ImpactSpec&)>& faster,
                             double min_dt_gain = 1.2) {
  ImpactSpec s;
  // The schemes were validated on the linear pad (issue 8); on the densifying one the spin after
  // this impact moves by 4 % (0.61 of 15.6 rad/s): issue 35 re-judges them there.
  s.pad = pad_preset("linear-soft");
  s.patch_columns = s.patch_rows = 16;
  s.sieve_size_m = 0.025;
  const ImpactResult exact = impact_pad(s);
  faster(s);
  const ImpactResult fast = impact_pad(s);
  for (const ImpactResult* r : {&exact, &fast}) {
    std::printf(
        "impact: peak %.4f N, depth %.5f mm, v (%.5f, %.5f, %.5f) m/s, spin %.5f rad/s, contact "
        "%.5f s, %llu steps, mean dt %.3g s\n",
        r->peak_sleeper_force_N, 1e3 * r->max_indentation_m, r->final_velocity_m_s.x(),
        r->final_velocity_m_s.y(), r->final_velocity_m_s.z(), r->final_spin_rad_s.norm(),
        r->contact_time_s, static_cast<unsigned long long>(r->steps), r->dt_mean_s);
  }
  // The stone did hit the pad, hard enough to dent it.
  ASSERT_GT(exact.peak_sleeper_force_N, 1.0);
  ASSERT_GT(exact.max_indentation_m, 1e-4);
  EXPECT_NEAR(fast.peak_sleeper_force_N / exact.peak_sleeper_force_N, 1.0, 0.01);
  EXPECT_NEAR(fast.max_indentation_m / exact.max_indentation_m, 1.0, 0.01);
  EXPECT_LT((fast.final_velocity_m_s - exact.final_velocity_m_s).norm(), 0.01 * s.speed_m_per_s);
  // The oblique hit sets the stone spinning (17 rad/s here); the scheme leaves the spin alone.
  ASSERT_GT(exact.final_spin_rad_s.norm(), 1.0);
  EXPECT_LT((fast.final_spin_rad_s - exact.final_spin_rad_s).norm(),
            0.01 * exact.final_spin_rad_s.norm());
  EXPECT_GT(fast.dt_mean_s, min_dt_gain * exact.dt_mean_s);
}

// The pad spheres' moments of inertia scaled, their mass true. The scale reaches the spheres:
// their rotation no longer sets the step. Since issue 30 the rotational bound no longer charges a
// bond's normal stiffness to a sphere's turning (it acts through the centre), so the exact
// scheme's step is already larger and the scale gains only 9-12 % (it gained over 20 % before).
TEST(PadInertiaScaling, PadTestModulusIsUnchanged) {
  expect_pad_test_modulus_unchanged(
      "inertia x4", [](PadTestSpec& t) { t.pad.rotational_inertia_scale = 4.0; }, 1.05);
}

TEST(PadInertiaScaling, OneStoneImpactIsUnchangedWithALargerStep) {
  expect_impact_unchanged([](ImpactSpec& s) { s.pad.rotational_inertia_scale = 4.0; }, 1.05);
}

// The step safety factor raised from 0.5 to 0.8, so that omega dt stays within 1.6 (central
// differences' limit is 2) even where the per-body bound under-counts the coupled frequency by
// the factor 2 of world.hpp. The quasi-static pad test's step follows the factor in full.
constexpr double kLargerSafety = 0.8;

TEST(PadTimestepSafety, PadTestModulusIsUnchanged) {
  expect_pad_test_modulus_unchanged(
      "safety 0.8", [](PadTestSpec& t) { t.timestep_safety = kLargerSafety; },
      0.95 * kLargerSafety / 0.5);
}

TEST(PadTimestepSafety, OneStoneImpactIsUnchangedWithALargerStep) {
  expect_impact_unchanged([](ImpactSpec& s) { s.timestep_safety = kLargerSafety; });
}

TEST(PadTimestepSafety, OutOfRangeIsRejectedByName) {
  PadTestSpec t;
  t.timestep_safety = 1.5;
  try {
    run_pad_test_mode(t, PadTestMode::kCompression);
    FAIL() << "no error";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("timestep_safety"), std::string::npos) << e.what();
  }
  ImpactSpec s;
  s.timestep_safety = 0.0;
  EXPECT_THROW(impact_pad(s), SpecError);
}

}  // namespace
}  // namespace boxdem::scenario
