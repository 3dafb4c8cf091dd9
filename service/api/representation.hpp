// The JSON the API shows for store records (jobs, campaigns) and its problem+json errors
// (RFC 9457). Kept apart from the routes so that the stored idempotent responses and the live
// ones are rendered by the same code.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "service/store/store.hpp"

namespace boxdem::service::api {

// RFC 3339 UTC with milliseconds, e.g. "2026-12-13T04:54:14.123Z".
std::string rfc3339(double unix_s);

// `with_attempts`: the single-job view lists attempts; the list view omits them.
nlohmann::json job_json(const JobRecord& job, bool with_attempts);

// How a campaign's statistics are computed: by default only the runs that are valid by
// docs/results.md ("A valid run"), or every succeeded run.
struct CampaignView {
  bool include_invalid = false;
};
// The campaign with its jobs, counts and per-variant statistics (service/README.md).
nlohmann::json campaign_json(const CampaignRecord& campaign, const CampaignView& view = {});
// One entry of GET /v1/campaigns: state and counts, no jobs or statistics.
nlohmann::json campaign_list_item_json(const CampaignRecord& campaign);

struct Problem {
  int status = 400;
  std::string slug;                                 // short machine name, becomes the type URI
  std::string title;                                // fixed per slug
  std::string detail;                               // this occurrence
  nlohmann::json errors = nlohmann::json::array();  // [{"pointer": "/cycles", "detail": ...}]
  nlohmann::json to_json() const;
};

}  // namespace boxdem::service::api
