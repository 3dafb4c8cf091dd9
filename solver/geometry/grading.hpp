// Ballast grading: the particle size distribution stones are drawn from, where a stone's size is
// its sieve size (form.hpp). A grading curve gives the mass percentage passing each square-mesh
// sieve and is read as piecewise linear in log(aperture) between the listed sieves, the usual way
// grading charts are drawn.
//
// Because the curve is by mass while a sample is built one stone at a time, draw_sieve_size_m
// samples by number: within a sieve interval the number of stones per log-size goes as
// size^-3 times the mass there, so a large drawn sample reproduces the mass curve.
#pragma once
#include <span>
#include <vector>

#include "solver/core/random.hpp"
#include "solver/geometry/bubble_pack.hpp"

namespace boxdem::geometry {

struct SievePoint {
  double aperture_m;
  double percent_passing;  // by mass
};

class Grading {
 public:
  // Apertures strictly increasing, percentages non-decreasing from 0 at the first sieve to 100 at
  // the last. Throws std::invalid_argument otherwise.
  explicit Grading(std::vector<SievePoint> curve);

  double percent_passing(double aperture_m) const;
  // Aperture that `percent` of the mass passes (d50 for 50).
  double aperture_at_percent_m(double percent) const;
  double smallest_m() const { return curve_.front().aperture_m; }
  double largest_m() const { return curve_.back().aperture_m; }
  const std::vector<SievePoint>& curve() const { return curve_; }

  // A stone's sieve size, drawn by number (see above).
  double draw_sieve_size_m(Rng& rng) const;
  // Number-weighted mean of sieve size cubed: a stone of volume factor k = V / size^3 has mean
  // volume k * mean_size_cubed_m3().
  double mean_size_cubed_m3() const;

 private:
  std::vector<SievePoint> curve_;
  std::vector<double> number_cdf_;  // cumulative stone count per interval, normalised to 1
};

// The default grading: EN 13450 railway ballast 31.5/50 mm, grading category A, whose bands are
// (percent passing) 63 mm: 100; 50 mm: 70-99; 40 mm: 30-65; 31.5 mm: 1-25; 22.4 mm: 0-3; and at
// least 50 % between 31.5 and 50 mm (31.5/50 mm is also the size Network Rail specifies for track
// ballast). Within the bands we take the curve 22.4: 0, 31.5: 11, 40: 51, 50: 90, 63: 100 (d50
// 39.8 mm), near the bands' middle: with the library's stones (volume about 0.55 of the sieve size
// cubed) it fills the paper's box with about 1580 clumps after the trim (see the grading test).
// Paper-scale beds of seed 1 kept 1,294, 1,476, 1,658 and 1,710 clumps with gradings whose mean
// stone was 1.17, 1.02, 0.98 and 0.96 times this one's (the first the earlier default, 31.5: 5,
// 40: 45, 50: 85): the count moves more than the stone volume, so it has a seed-to-seed spread.
// This curve itself kept 1,518 (seed 1) and 1,471 (seed 2); the paper preset scales its sizes by
// 0.998 (scenario::bed_preset), which kept 1,636 and 1,612.
Grading railway_ballast_grading();

// Mean of volume / sieve_size^3 over the templates a sample draws from evenly.
double mean_volume_factor(std::span<const ClumpTemplate> templates);

// Number of stones of mean volume factor `volume_factor` (V / size^3, averaged over the templates
// in use) drawn from `grading` that fill `bulk_volume_m3` at `porosity`.
double estimate_stone_count(double bulk_volume_m3, double porosity, const Grading& grading,
                            double volume_factor);

}  // namespace boxdem::geometry
