// The per-cycle definitions against a series computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "solver/scenario/box_results.hpp"
#include "solver/scenario/box_test.hpp"
#include "solver/scenario/cycle_metrics.hpp"
#include "solver/spec/job_spec.hpp"

namespace boxdem::scenario {
namespace {

TEST(CycleMetrics, SyntheticSeriesByHand) {
  // d(t) = creep t + F(t) / K: a bed of stiffness K that also settles at a constant rate.
  const double fmin = 3e3, fmax = 40e3, f = 3.0, K = 80e6, creep = 1e-3;  // 1 mm/s
  std::vector<double> t, d, target, achieved, max_cf, mean_cf;
  const double dt = 1e-4;
  for (int i = 0; i <= 10000; ++i) {
    const double ti = i * dt;
    if (ti > 2.0 / f + 1e-12) break;
    const double F = fmin + (fmax - fmin) * 0.5 * (1 - std::cos(2 * M_PI * f * ti));
    t.push_back(ti);
    d.push_back(creep * ti + F / K);
    target.push_back(F);
    achieved.push_back(F + 10.0 * std::sin(50 * ti));  // a small tracking error
    max_cf.push_back(1000.0 + ti);
    mean_cf.push_back(100.0);
  }
  const SeriesView v{t, d, target, achieved, max_cf, mean_cf};
  const double t1 = 1.0 / f, t2 = 2.0 / f;
  const double F_end = fmin, d_end = creep * t2 + fmin / K;
  const CycleMetrics m = cycle_metrics(v, t1, t2, F_end, d_end, 0.25 / f);
  // The peak sample is within one sample of mid-cycle; by hand at t = 1.5 / f:
  EXPECT_NEAR(m.t_peak_s, 1.5 / f, 2e-4);
  const double tp = m.t_peak_s;
  const double d_peak =
      creep * tp + (fmin + (fmax - fmin) * 0.5 * (1 - std::cos(2 * M_PI * f * tp))) / K;
  EXPECT_NEAR(m.d_peak_m, d_peak, 1e-12);
  EXPECT_DOUBLE_EQ(m.permanent_settlement_m, d_end);
  EXPECT_NEAR(m.resilient_displacement_m, d_peak - d_end, 1e-12);
  const double K_hand = (m.peak_force_N - F_end) / (d_peak - d_end);
  EXPECT_NEAR(m.stiffness_N_per_m / K_hand, 1.0, 1e-12);
  // The creep shortens the unloading branch: K measured is above the bed's elastic K.
  EXPECT_GT(m.stiffness_N_per_m, K);
  EXPECT_NEAR(m.max_contact_force_N, 1000.0 + t2, 1e-3);
  EXPECT_DOUBLE_EQ(m.mean_contact_force_N, 100.0);
  EXPECT_NEAR(m.tracking_rms_N, 10.0 / std::sqrt(2.0), 0.5);
}

TEST(CycleMetrics, FlatCycleHasNoStiffness) {
  std::vector<double> t{0, 0.1, 0.2}, z{0, 0, 0}, F{5, 5, 5};
  const SeriesView v{t, z, F, F, z, z};
  const CycleMetrics m = cycle_metrics(v, 0, 0.2, 5, 0, 0);
  EXPECT_TRUE(std::isnan(m.stiffness_N_per_m));
  EXPECT_EQ(m.samples, 3u);
}

TEST(CycleMetrics, SinkingWhileUnloadingHasNoStiffness) {
  // The peak at t = 0.1 is followed by further settlement, so d_peak - d_end < 0.
  std::vector<double> t{0, 0.1, 0.2}, d{0, 0.001, 0.003}, F{3, 40, 3}, z{0, 0, 0};
  const SeriesView v{t, d, F, F, z, z};
  const CycleMetrics m = cycle_metrics(v, 0, 0.2, 3, 0.003, 0);
  EXPECT_DOUBLE_EQ(m.resilient_displacement_m, -0.002);
  EXPECT_TRUE(std::isnan(m.stiffness_N_per_m));
}

TEST(CycleMetrics, SummaryWritesAnUndefinedStiffnessAsNull) {
  // A campaign averages every number of a summary row; a missing stiffness must not be one.
  BoxTestRecord rec;
  CycleRecord c;
  c.cycle = 1;
  c.stiffness_N_per_m = std::numeric_limits<double>::quiet_NaN();
  rec.cycles.push_back(c);
  c.cycle = 2;
  c.stiffness_N_per_m = 2.5e7;
  rec.cycles.push_back(c);
  const auto j = summarize(spec::parse_job_spec(nlohmann::json::object()), rec);
  EXPECT_TRUE(j["cycles"][0]["stiffness_kN_per_mm"].is_null()) << j["cycles"][0].dump();
  EXPECT_DOUBLE_EQ(j["cycles"][1]["stiffness_kN_per_mm"].get<double>(), 25.0);
}

}  // namespace
}  // namespace boxdem::scenario
