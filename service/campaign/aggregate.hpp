// Campaign arithmetic that needs no database: building each job's spec from the base and a
// variant (JSON Merge Patch, RFC 7396, then the seed), and averaging the runs' per-cycle
// summaries per variant (mean, sample standard deviation with n - 1, n, the half-width of the
// two-sided 90 % confidence interval of the mean, and the values they came from).
#pragma once
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace boxdem::service {

// base <- merge patch <- {"seed": seed}.
nlohmann::json campaign_job_spec(const nlohmann::json& base, const nlohmann::json& variant_patch,
                                 int64_t seed);

// The 0.95 quantile of Student's t with `df` >= 1 degrees of freedom (the factor of a two-sided
// 90 % interval): tabulated for df 1-30, a Cornish-Fisher expansion beyond (error < 1e-6).
double student_t_95(int64_t df);

// One run's per-cycle summary ({"cycles": [{"cycle": 1, "q": 1.0, ...}, ...]}) and the key its
// values are listed under (the seed, as text).
struct LabelledSummary {
  std::string label;
  nlohmann::json summary;
};

// The summaries of one variant's runs. Returns [{"cycle": c, "<q>": {"mean": m, "std": s|null,
// "n": n, "ci90": h|null, "by_seed": {"<label>": x, ...}}, ...]} over every numeric quantity of
// every cycle present in at least one summary, ordered by cycle. std and ci90 are null for n = 1;
// ci90 is t_{0.95, n-1} s / sqrt(n).
nlohmann::json aggregate_cycles(const std::vector<LabelledSummary>& runs);

}  // namespace boxdem::service
