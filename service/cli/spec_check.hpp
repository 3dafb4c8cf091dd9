// Every schema violation of a spec the command line was given, as the API lists them: the
// solver's parsers throw at the first, and a user fixing a spec should see all at once.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "schemas/embedded.hpp"
#include "service/cli/log.hpp"
#include "solver/spec/json_schema.hpp"

namespace boxdem::cli {

// Logs "FILE: POINTER: message" as an error for each violation of `spec` against
// schemas/`schema` (e.g. "job-spec.schema.json"); true if there was any.
inline bool report_schema_violations(const nlohmann::json& spec, const std::string& schema,
                                     const Log& log, const std::string& file) {
  const spec::JsonSchema validator(nlohmann::json::parse(schemas::get(schema)));
  const auto violations = validator.validate(spec);
  for (const auto& v : violations) log.error(file, ": ", v.to_string());
  if (violations.size() > 1) log.info(violations.size(), " errors in ", file);
  return !violations.empty();
}

}  // namespace boxdem::cli
