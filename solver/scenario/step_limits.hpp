// Steps taken under each time-step bound, as JSON ({"translation": 1200, "impact": 50}), so a
// run's summary says which physics its step count paid for. Bounds never hit are left out.
#pragma once
#include <array>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "solver/model/world.hpp"

namespace boxdem::scenario {

using StepLimitCounts = std::array<std::uint64_t, kStepLimitCount>;

// Steps under each bound between two readings of World::steps_by_limit().
inline StepLimitCounts step_limit_delta(const StepLimitCounts& now, const StepLimitCounts& then) {
  StepLimitCounts d{};
  for (std::size_t i = 0; i < kStepLimitCount; ++i) d[i] = now[i] - then[i];
  return d;
}

inline nlohmann::json step_limits_json(const StepLimitCounts& counts) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < kStepLimitCount; ++i)
    if (counts[i] > 0) j[step_limit_name(static_cast<StepLimit>(i))] = counts[i];
  return j;
}

inline StepLimitCounts step_limits_from_json(const nlohmann::json& j) {
  StepLimitCounts counts{};
  if (!j.is_object()) return counts;
  for (std::size_t i = 0; i < kStepLimitCount; ++i)
    counts[i] = j.value(step_limit_name(static_cast<StepLimit>(i)), std::uint64_t{0});
  return counts;
}

}  // namespace boxdem::scenario
