// Per-cycle quantities from the sampled time series, as a pure function so that the definitions
// (box_test.hpp) can be checked against a series computed by hand.
#pragma once
#include <cstddef>
#include <vector>

namespace boxdem::scenario {

struct SeriesView {
  const std::vector<double>& t_s;
  const std::vector<double>& displacement_m;
  const std::vector<double>& target_N;
  const std::vector<double>& achieved_N;
  const std::vector<double>& max_contact_N;
  const std::vector<double>& mean_contact_N;
};

struct CycleMetrics {
  double t_peak_s = 0.0, peak_force_N = 0.0, d_peak_m = 0.0;
  double end_force_N = 0.0, d_end_m = 0.0;
  double permanent_settlement_m = 0.0;
  double resilient_displacement_m = 0.0;
  double stiffness_N_per_m = 0.0;  // NaN when the unloading branch has no extent
  double max_contact_force_N = 0.0;
  double mean_contact_force_N = 0.0;  // time average of the per-sample mean
  double tracking_rms_N = 0.0;        // over samples at t >= track_from_s
  std::size_t samples = 0;
};

// The cycle spanning [t_begin, t_end]: its peak is the sample with the largest achieved force,
// its end the state (end_force, d_end) at t_end; K = (F_peak - F_end) / (d_peak - d_end).
CycleMetrics cycle_metrics(const SeriesView& s, double t_begin_s, double t_end_s,
                           double end_force_N, double d_end_m, double track_from_s);

}  // namespace boxdem::scenario
