// The paper's figures drawn from boxdem's own files: one box-test result (or several side by
// side), a pad-test file (Fig. 8), and a campaign's per-variant statistics. What to draw is
// decided here once, for `boxdem plot` and for the service's web page alike.
#pragma once
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "service/report/svg_plot.hpp"

namespace boxdem::report {

// A force network at one instant: segments (centre to centre, or to the wall contact point) in
// metres, and each one's force magnitude.
struct Network {
  double time_s = 0;
  double sleeper_bottom_z_m = 0;
  std::vector<double> y0, z0, y1, z1, force_N;
};

// What the figures need from one results file. Missing groups leave their members empty.
struct RunData {
  std::string label;       // legend text: the job's name, or the file's stem
  nlohmann::json summary;  // the file's summary: per-cycle values in display units
  std::vector<double> t_s, displacement_m, target_N, achieved_N, max_contact_N, mean_contact_N;
  Network min_load, max_load;
  bool breakage_model = false;  // the spec asked for breakage (even if nothing broke)
  std::vector<double> break_t_s, break_y_m, break_z_m;
  std::vector<std::int64_t> break_zone;
  double box_width_y_m = 0, box_height_z_m = 0, sleeper_y_m = 0, sleeper_z_m = 0;
  bool pad = false;
  // The pad's 1-D compression curve (Fig. 8): a pad-test file's, or a pad job's /pad_datasheet.
  std::vector<double> pad_displacement_m, pad_stress_Pa;
  double pad_c_stat_N_per_mm3 = 0;
};

// Reads a box-test results file (or a `boxdem pad-test --output` file, which gives only the pad
// curve). Throws std::runtime_error naming the file when it is neither.
RunData read_run(const std::filesystem::path& file, std::string label = "");

// Figures of one run, or of several runs overlaid (one series per run) where the quantity is
// comparable; the per-run views (force networks, breakage positions) come once per run.
std::vector<Figure> run_figures(const std::vector<RunData>& runs);

// One seed of a campaign variant, for the per-seed lines.
struct CampaignRun {
  std::string variant;
  std::int64_t seed = 0;
  bool valid = true;
  bool included = true;    // counted in the variant's mean
  nlohmann::json summary;  // the job's summary ({"cycles": [...]})
};

// Mean +- sd per cycle for each variant (from the campaign representation's
// results[variant].cycles), each seed's own line beneath, invalid runs drawn grey and named.
std::vector<Figure> campaign_figures(const nlohmann::json& campaign,
                                     const std::vector<CampaignRun>& runs);

}  // namespace boxdem::report
