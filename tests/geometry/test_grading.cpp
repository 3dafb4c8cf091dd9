// Ballast grading: the curve against EN 13450, number-weighted draws, and the clump count estimate
// for the paper's box.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "solver/geometry/bubble_pack.hpp"
#include "solver/geometry/grading.hpp"
#include "solver/geometry/shapes.hpp"

namespace boxdem::geometry {
namespace {

TEST(Grading, WithinEn13450CategoryA) {
  const Grading g = railway_ballast_grading();
  // EN 13450 31.5/50 mm, category A: percent passing bands per sieve (mm).
  struct Band {
    double mm, lo, hi;
  };
  for (const Band& b : {Band{63, 100, 100}, Band{50, 70, 99}, Band{40, 30, 65}, Band{31.5, 1, 25},
                        Band{22.4, 0, 3}}) {
    const double p = g.percent_passing(b.mm * 1e-3);
    EXPECT_GE(p, b.lo) << b.mm << " mm";
    EXPECT_LE(p, b.hi) << b.mm << " mm";
  }
  // At least half the mass between 31.5 and 50 mm.
  EXPECT_GE(g.percent_passing(50e-3) - g.percent_passing(31.5e-3), 50.0);
  const double d50 = g.aperture_at_percent_m(50.0);
  std::printf("d50 = %.2f mm, d10 = %.2f mm, d90 = %.2f mm\n", d50 * 1e3,
              g.aperture_at_percent_m(10) * 1e3, g.aperture_at_percent_m(90) * 1e3);
  EXPECT_NEAR(d50, 0.040, 0.002);
  EXPECT_NEAR(g.percent_passing(d50), 50.0, 1e-9);
  EXPECT_NEAR(g.aperture_at_percent_m(g.percent_passing(0.045)), 0.045, 1e-12);
}

TEST(Grading, DrawsReproduceTheMassCurve) {
  const Grading g = railway_ballast_grading();
  Rng rng(42);
  constexpr int kDraws = 200000;
  std::vector<double> sizes(kDraws);
  double mass = 0.0, cube_sum = 0.0;
  for (auto& s : sizes) {
    s = g.draw_sieve_size_m(rng);
    ASSERT_GE(s, g.smallest_m());
    ASSERT_LE(s, g.largest_m());
    mass += s * s * s;
  }
  cube_sum = mass;
  for (const double sieve : {31.5e-3, 40e-3, 50e-3}) {
    double passing = 0.0;
    for (const double s : sizes)
      if (s < sieve) passing += s * s * s;
    EXPECT_NEAR(100.0 * passing / mass, g.percent_passing(sieve), 0.5) << sieve;
  }
  EXPECT_NEAR(cube_sum / kDraws, g.mean_size_cubed_m3(), 0.01 * g.mean_size_cubed_m3());
  Rng again(42);
  EXPECT_EQ(g.draw_sieve_size_m(again), sizes[0]);
}

TEST(Grading, RejectsBadCurves) {
  EXPECT_THROW(Grading({{0.03, 0.0}}), std::invalid_argument);
  EXPECT_THROW(Grading({{0.04, 0.0}, {0.03, 100.0}}), std::invalid_argument);
  EXPECT_THROW(Grading({{0.03, 0.0}, {0.04, 50.0}, {0.05, 40.0}, {0.06, 100.0}}),
               std::invalid_argument);
  EXPECT_THROW(Grading({{0.03, 10.0}, {0.04, 100.0}}), std::invalid_argument);
}

TEST(Grading, PaperBoxHoldsAbout1580Clumps) {
  // Mean volume factor V / size^3 of the library's ballast templates.
  std::vector<ClumpTemplate> templates;
  for (const auto& name : library_names())
    if (name.rfind("ballast-", 0) == 0)
      templates.push_back(bubble_pack(*library_shape(name), BubblePackParams::paper()));
  const double factor = mean_volume_factor(templates);
  // Scaling a template leaves its factor unchanged.
  EXPECT_NEAR(mean_volume_factor(std::vector{scaled_to_sieve_size(templates[0], 0.05)}),
              mean_volume_factor(std::vector{templates[0]}), 1e-12);
  // The paper's box, 0.30 x 0.70 x 0.45 m, less the sleeper 0.30 x 0.25 x 0.15 m set in its top.
  const double bulk = 0.30 * 0.70 * 0.45 - 0.30 * 0.25 * 0.15;
  const Grading g = railway_ballast_grading();
  // Paper-scale beds made by `boxdem prepare` (seed 1, shortened phases) reach porosity 0.45-0.46,
  // and the trim keeps 0.90-0.96 of this bulk estimate at the bed's own porosity (three gradings
  // measured: the stones along the walls and around the sleeper's envelope pack looser and are
  // the ones cut). With the middle of both, the grading gives the paper's 1580 clumps.
  constexpr double kPorosity = 0.46, kKeptFraction = 0.93;
  const double count = estimate_stone_count(bulk, kPorosity, g, factor);
  std::printf(
      "volume factor %.3f, mean stone %.1f cm^3, bulk estimate at porosity %.2f: %.0f, "
      "kept about %.0f\n",
      factor, factor * g.mean_size_cubed_m3() * 1e6, kPorosity, count, kKeptFraction * count);
  EXPECT_NEAR(kKeptFraction * count, 1580.0, 0.05 * 1580.0);
}

}  // namespace
}  // namespace boxdem::geometry
