#include "solver/scenario/cycle_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace boxdem::scenario {

CycleMetrics cycle_metrics(const SeriesView& s, double t_begin_s, double t_end_s,
                           double end_force_N, double d_end_m, double track_from_s) {
  CycleMetrics m;
  m.end_force_N = end_force_N;
  m.d_end_m = d_end_m;
  m.permanent_settlement_m = d_end_m;
  double mean_sum = 0.0, err2 = 0.0;
  std::size_t n_err = 0;
  bool have_peak = false;
  for (std::size_t i = 0; i < s.t_s.size(); ++i) {
    const double t = s.t_s[i];
    if (t < t_begin_s || t > t_end_s) continue;
    ++m.samples;
    if (!have_peak || s.achieved_N[i] > m.peak_force_N) {
      have_peak = true;
      m.peak_force_N = s.achieved_N[i];
      m.t_peak_s = t;
      m.d_peak_m = s.displacement_m[i];
    }
    m.max_contact_force_N = std::max(m.max_contact_force_N, s.max_contact_N[i]);
    mean_sum += s.mean_contact_N[i];
    if (t >= track_from_s) {
      const double e = s.target_N[i] - s.achieved_N[i];
      err2 += e * e;
      ++n_err;
    }
  }
  if (m.samples) m.mean_contact_force_N = mean_sum / static_cast<double>(m.samples);
  if (n_err) m.tracking_rms_N = std::sqrt(err2 / static_cast<double>(n_err));
  m.resilient_displacement_m = m.d_peak_m - m.d_end_m;
  // A sleeper that kept sinking while unloading (a loose bed) or did not move has no unloading
  // branch to take Eq. 3 from; NaN says so, where 0 would be averaged as if it were a stiffness.
  m.stiffness_N_per_m = have_peak && m.resilient_displacement_m > 0.0
                            ? (m.peak_force_N - m.end_force_N) / m.resilient_displacement_m
                            : std::numeric_limits<double>::quiet_NaN();
  return m;
}

}  // namespace boxdem::scenario
