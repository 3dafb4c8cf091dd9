// Ballast grading curves and size draws.
#include "solver/geometry/grading.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace boxdem::geometry {

namespace {

// Stones per unit mass in an interval [a0, a1] holding mass fraction dm spread evenly in log size:
//   N = dm / ln(a1/a0) * integral of a^-3 d(ln a) = dm / ln(a1/a0) * (a0^-3 - a1^-3) / 3
// (in units where one stone of size a has mass a^3).
double interval_count(double a0, double a1, double dm) {
  return dm / std::log(a1 / a0) * (std::pow(a0, -3) - std::pow(a1, -3)) / 3.0;
}

}  // namespace

Grading::Grading(std::vector<SievePoint> curve) : curve_(std::move(curve)) {
  if (curve_.size() < 2) throw std::invalid_argument("grading needs at least two sieves");
  for (std::size_t i = 0; i < curve_.size(); ++i) {
    if (!(curve_[i].aperture_m > 0.0))
      throw std::invalid_argument("grading: apertures must be positive");
    if (i > 0 && !(curve_[i].aperture_m > curve_[i - 1].aperture_m))
      throw std::invalid_argument("grading: apertures must increase");
    if (i > 0 && curve_[i].percent_passing < curve_[i - 1].percent_passing)
      throw std::invalid_argument("grading: percent passing must not decrease");
  }
  if (curve_.front().percent_passing != 0.0 || curve_.back().percent_passing != 100.0)
    throw std::invalid_argument("grading must run from 0 % to 100 % passing");
  number_cdf_.assign(curve_.size(), 0.0);
  for (std::size_t i = 1; i < curve_.size(); ++i) {
    const double dm = (curve_[i].percent_passing - curve_[i - 1].percent_passing) / 100.0;
    number_cdf_[i] =
        number_cdf_[i - 1] + interval_count(curve_[i - 1].aperture_m, curve_[i].aperture_m, dm);
  }
  const double total = number_cdf_.back();
  for (auto& v : number_cdf_) v /= total;
}

double Grading::percent_passing(double aperture_m) const {
  if (aperture_m <= curve_.front().aperture_m) return 0.0;
  if (aperture_m >= curve_.back().aperture_m) return 100.0;
  const auto it = std::upper_bound(curve_.begin(), curve_.end(), aperture_m,
                                   [](double a, const SievePoint& p) { return a < p.aperture_m; });
  const SievePoint& hi = *it;
  const SievePoint& lo = *(it - 1);
  const double w = std::log(aperture_m / lo.aperture_m) / std::log(hi.aperture_m / lo.aperture_m);
  return lo.percent_passing + w * (hi.percent_passing - lo.percent_passing);
}

double Grading::aperture_at_percent_m(double percent) const {
  percent = std::clamp(percent, 0.0, 100.0);
  for (std::size_t i = 1; i < curve_.size(); ++i) {
    const SievePoint &lo = curve_[i - 1], &hi = curve_[i];
    if (percent <= hi.percent_passing && hi.percent_passing > lo.percent_passing) {
      const double w = (percent - lo.percent_passing) / (hi.percent_passing - lo.percent_passing);
      return lo.aperture_m * std::pow(hi.aperture_m / lo.aperture_m, std::max(0.0, w));
    }
  }
  return curve_.back().aperture_m;
}

double Grading::draw_sieve_size_m(Rng& rng) const {
  // Pick the interval by stone count, then the size within it by inverting the count's CDF there:
  // a^-3 runs linearly from a0^-3 to a1^-3.
  const double u = rng.uniform();
  std::size_t i = 1;
  while (i + 1 < number_cdf_.size() && !(u < number_cdf_[i])) ++i;
  const double a0 = curve_[i - 1].aperture_m, a1 = curve_[i].aperture_m;
  const double v = rng.uniform();
  const double inv3 = std::pow(a0, -3) - v * (std::pow(a0, -3) - std::pow(a1, -3));
  return std::pow(inv3, -1.0 / 3.0);
}

double Grading::mean_size_cubed_m3() const {
  // Total mass (1) over total count, in the units of interval_count.
  double count = 0.0;
  for (std::size_t i = 1; i < curve_.size(); ++i) {
    const double dm = (curve_[i].percent_passing - curve_[i - 1].percent_passing) / 100.0;
    count += interval_count(curve_[i - 1].aperture_m, curve_[i].aperture_m, dm);
  }
  return 1.0 / count;
}

Grading railway_ballast_grading() {
  return Grading({{22.4e-3, 0.0}, {31.5e-3, 11.0}, {40e-3, 51.0}, {50e-3, 90.0}, {63e-3, 100.0}});
}

double mean_volume_factor(std::span<const ClumpTemplate> templates) {
  if (templates.empty()) throw std::invalid_argument("mean_volume_factor: no templates");
  double sum = 0.0;
  for (const auto& t : templates)
    sum += t.volume_m3 / (t.sieve_size_m * t.sieve_size_m * t.sieve_size_m);
  return sum / static_cast<double>(templates.size());
}

double estimate_stone_count(double bulk_volume_m3, double porosity, const Grading& grading,
                            double volume_factor) {
  return (1.0 - porosity) * bulk_volume_m3 / (volume_factor * grading.mean_size_cubed_m3());
}

}  // namespace boxdem::geometry
