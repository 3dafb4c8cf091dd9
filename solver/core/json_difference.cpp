#include "solver/core/json_difference.hpp"

namespace boxdem {

namespace {

std::string value_at(const nlohmann::json& j, const std::string& pointer) {
  try {
    const nlohmann::json::json_pointer p(pointer);
    if (j.contains(p)) return j.at(p).dump();
  } catch (const nlohmann::json::exception&) {
    // A pointer past an array's end ("/-") names no stored value.
  }
  return "";
}

}  // namespace

std::optional<JsonDifference> json_difference(const nlohmann::json& have,
                                              const nlohmann::json& want) {
  const nlohmann::json patch = nlohmann::json::diff(have, want);
  if (patch.empty()) return std::nullopt;
  JsonDifference d;
  for (const auto& op : patch) d.pointers.push_back(op.at("path").get<std::string>());
  d.have = value_at(have, d.pointers.front());
  d.want = value_at(want, d.pointers.front());
  return d;
}

}  // namespace boxdem
