// Campaign fan-out and per-variant statistics (see aggregate.hpp).
#include "service/campaign/aggregate.hpp"

#include <array>
#include <cmath>
#include <stdexcept>

namespace boxdem::service {

using nlohmann::json;

json campaign_job_spec(const json& base, const json& variant_patch, int64_t seed) {
  json spec = base;
  spec.merge_patch(variant_patch);  // nlohmann implements RFC 7396 exactly
  spec["seed"] = seed;
  return spec;
}

double student_t_95(int64_t df) {
  // t_{0.95, df}, df = 1..30, from the regularised incomplete beta function (mpmath, 30 digits).
  static constexpr std::array<double, 30> kTable = {
      6.313752, 2.919986, 2.353363, 2.131847, 2.015048, 1.943180, 1.894579, 1.859548,
      1.833113, 1.812461, 1.795885, 1.782288, 1.770933, 1.761310, 1.753050, 1.745884,
      1.739607, 1.734064, 1.729133, 1.724718, 1.720743, 1.717144, 1.713872, 1.710882,
      1.708141, 1.705618, 1.703288, 1.701131, 1.699127, 1.697261};
  if (df < 1) throw std::invalid_argument("student_t_95: df must be >= 1");
  if (df <= static_cast<int64_t>(kTable.size())) return kTable[static_cast<size_t>(df - 1)];
  // Beyond the table the normal quantile alone would understate the interval (1.645 against
  // 1.684 at df 40); four terms of the expansion in 1/df are within 1e-6 from df 31 on.
  const double z = 1.6448536269514722;
  const double v = static_cast<double>(df);
  const double z2 = z * z;
  return z + z * (z2 + 1) / (4 * v) + z * ((5 * z2 + 16) * z2 + 3) / (96 * v * v) +
         z * (((3 * z2 + 19) * z2 + 17) * z2 - 15) / (384 * v * v * v);
}

json aggregate_cycles(const std::vector<LabelledSummary>& runs) {
  // cycle -> quantity -> (label, value), in run order
  std::map<int64_t, std::map<std::string, std::vector<std::pair<std::string, double>>>> values;
  for (const auto& [label, summary] : runs) {
    if (!summary.is_object() || !summary.contains("cycles") || !summary["cycles"].is_array()) {
      continue;
    }
    const json& cycles = summary["cycles"];
    for (size_t i = 0; i < cycles.size(); ++i) {
      const json& row = cycles[i];
      if (!row.is_object()) continue;
      const int64_t cycle = row.contains("cycle") && row["cycle"].is_number_integer()
                                ? row["cycle"].get<int64_t>()
                                : static_cast<int64_t>(i) + 1;
      auto& quantities = values[cycle];
      for (const auto& [name, v] : row.items()) {
        if (name == "cycle" || !v.is_number()) continue;
        quantities[name].emplace_back(label, v.get<double>());
      }
    }
  }
  json out = json::array();
  for (const auto& [cycle, quantities] : values) {
    json row = {{"cycle", cycle}};
    for (const auto& [name, xs] : quantities) {
      const double n = static_cast<double>(xs.size());
      double sum = 0;
      json by_seed = json::object();
      for (const auto& [label, x] : xs) {
        sum += x;
        by_seed[label] = x;
      }
      const double mean = sum / n;
      json stddev = nullptr;  // undefined for a single value
      json ci90 = nullptr;
      if (xs.size() > 1) {
        double ss = 0;
        for (const auto& [label, x] : xs) ss += (x - mean) * (x - mean);
        const double s = std::sqrt(ss / (n - 1));
        stddev = s;
        ci90 = student_t_95(static_cast<int64_t>(xs.size()) - 1) * s / std::sqrt(n);
      }
      row[name] = {{"mean", mean},
                   {"std", stddev},
                   {"n", xs.size()},
                   {"ci90", ci90},
                   {"by_seed", std::move(by_seed)}};
    }
    out.push_back(std::move(row));
  }
  return out;
}

}  // namespace boxdem::service
