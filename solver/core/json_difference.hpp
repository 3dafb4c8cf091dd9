// Where two JSON documents differ, for messages that name the first differing field with both
// values: a sample whose settings are not its spec's, a preparation checkpoint written for other
// settings.
#pragma once
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace boxdem {

// Where `want` differs from `have`, in JSON Patch order: every differing pointer, and the first
// one's two values as JSON text (empty where that side lacks it). Nothing when they are equal.
struct JsonDifference {
  std::vector<std::string> pointers;
  std::string have, want;
};
std::optional<JsonDifference> json_difference(const nlohmann::json& have,
                                              const nlohmann::json& want);

}  // namespace boxdem
