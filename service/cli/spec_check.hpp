// Every schema violation of a spec the command line was given, as the API lists them: the
// solver's parsers throw at the first, and a user fixing a spec should see all at once.
#pragma once
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "schemas/embedded.hpp"
#include "solver/spec/json_schema.hpp"

namespace boxdem::cli {

// Prints "WHO: FILE: POINTER: message" for each violation of `spec` against schemas/`schema`
// (e.g. "job-spec.schema.json"); true if there was any.
inline bool report_schema_violations(const nlohmann::json& spec, const std::string& schema,
                                     const std::string& who, const std::string& file) {
  const spec::JsonSchema validator(nlohmann::json::parse(schemas::get(schema)));
  const auto violations = validator.validate(spec);
  for (const auto& v : violations)
    std::cerr << who << ": " << file << ": " << v.to_string() << "\n";
  if (violations.size() > 1) {
    std::cerr << who << ": " << violations.size() << " errors in " << file << "\n";
  }
  return !violations.empty();
}

}  // namespace boxdem::cli
