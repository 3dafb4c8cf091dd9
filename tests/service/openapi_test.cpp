// Live responses match schemas/openapi.json: drives a real server and worker through every
// operation (successes and errors), records each response, and validates them all with
// Debian's python3-jsonschema (Draft 2020-12) via tests/service/openapi_check.py.
#include <gtest/gtest.h>

#include <fstream>

#include "harness.hpp"

namespace {

using namespace boxdem::test;

class Recorder {
 public:
  explicit Recorder(httplib::Client& c) : c_(c) {}
  httplib::Result get(const std::string& path, const std::string& templ,
                      const httplib::Headers& h = {}) {
    auto r = c_.Get(path, h);
    record("GET", templ, r);
    return r;
  }
  httplib::Result post(const std::string& path, const std::string& templ, const std::string& body,
                       const std::string& type = "application/json") {
    auto r = body.empty() ? c_.Post(path) : c_.Post(path, body, type);
    record("POST", templ, r);
    return r;
  }
  const json& samples() const { return samples_; }

 private:
  void record(const std::string& method, const std::string& templ, const httplib::Result& r) {
    ASSERT_TRUE(r) << method << " " << templ;
    const std::string ct = r->get_header_value("Content-Type");
    json body = nullptr;
    if (ct.find("json") != std::string::npos) body = json::parse(r->body);
    samples_.push_back({{"method", method},
                        {"path", templ},
                        {"status", r->status},
                        {"content_type", ct},
                        {"body", body}});
  }
  httplib::Client& c_;
  json samples_ = json::array();
};

TEST(OpenApi, LiveResponsesMatchTheDocumentPython3Jsonschema) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  ServerProcess server(data);
  auto c = server.client();
  Recorder rec(c);
  rec.get("/v1/health", "/v1/health");
  rec.get("/metrics", "/metrics");
  rec.get("/v1/openapi.json", "/v1/openapi.json");
  rec.get("/v1/health", "/v1/health", {{"Host", "rebound.example"}});  // 421
  const std::string shape =
      json::parse(rec.post("/v1/shapes", "/v1/shapes", tetrahedron_stl(), "model/stl")->body)["id"];
  rec.post("/v1/shapes", "/v1/shapes", tetrahedron_stl(), "application/octet-stream");  // 200
  rec.post("/v1/shapes", "/v1/shapes", "solid x\n", "model/stl");                       // 422
  rec.post("/v1/shapes", "/v1/shapes", tetrahedron_stl(), "text/plain");                // 415
  rec.get("/v1/shapes/" + shape, "/v1/shapes/{id}");
  rec.get("/v1/shapes/stl_" + std::string(64, '0'), "/v1/shapes/{id}");  // 404
  auto created = rec.post("/v1/jobs", "/v1/jobs", tiny_spec(51).dump());
  const std::string id = json::parse(created->body)["id"];
  const std::string queued =
      json::parse(rec.post("/v1/jobs", "/v1/jobs", tiny_spec(52).dump())->body)["id"];
  rec.get("/v1/jobs/" + id + "/summary", "/v1/jobs/{id}/summary");         // 409
  rec.get("/v1/jobs/" + id + "/result", "/v1/jobs/{id}/result");           // 409
  rec.post("/v1/jobs/" + queued + "/cancel", "/v1/jobs/{id}/cancel", "");  // 200
  rec.post("/v1/jobs/" + queued + "/cancel", "/v1/jobs/{id}/cancel", "");  // 409
  rec.post("/v1/jobs", "/v1/jobs", R"({"cycles": 0, "x": 1})");            // 422
  rec.post("/v1/jobs", "/v1/jobs", "{", "application/json");               // 400
  rec.post("/v1/jobs", "/v1/jobs", "{}", "text/plain");                    // 415
  rec.post("/v1/jobs", "/v1/jobs", std::string(2 << 20, ' '));             // 413
  rec.get("/v1/jobs/job_0000000000000000", "/v1/jobs/{id}");               // 404
  rec.get("/v1/jobs?limit=0", "/v1/jobs");                                 // 400
  const json campaign_request = {{"name", "oa"},
                                 {"base", tiny_spec()},
                                 {"variants", {{"a", json::object()}, {"b", {{"pad", "soft"}}}}},
                                 {"seeds", {1, 2}}};
  auto cr = rec.post("/v1/campaigns", "/v1/campaigns", campaign_request.dump());
  rec.post("/v1/campaigns", "/v1/campaigns", R"({"name": "x"})");  // 422
  const std::string cid = json::parse(cr->body)["id"];
  rec.get("/v1/campaigns/" + cid, "/v1/campaigns/{id}");
  rec.get("/v1/campaigns/cmp_0000000000000000", "/v1/campaigns/{id}");               // 404
  rec.get("/v1/campaigns/" + cid + "?include_invalid=maybe", "/v1/campaigns/{id}");  // 400
  rec.get("/v1/campaigns?limit=1", "/v1/campaigns");
  rec.get("/v1/campaigns?limit=0", "/v1/campaigns");  // 400
  // Cancel the campaign (and the beds only it waits for) so that the worker runs only the first
  // job; a second cancel answers as the first.
  rec.post("/v1/campaigns/" + cid + "/cancel", "/v1/campaigns/{id}/cancel", "");           // 200
  rec.post("/v1/campaigns/" + cid + "/cancel", "/v1/campaigns/{id}/cancel", "");           // 200
  rec.post("/v1/campaigns/cmp_0000000000000000/cancel", "/v1/campaigns/{id}/cancel", "");  // 404
  auto worker = start_worker(data);
  const json done = wait_for_job(c, id, kSolverWaitS);
  ASSERT_EQ(done["state"], "succeeded") << done.dump(2);
  auto job = rec.get("/v1/jobs/" + id, "/v1/jobs/{id}");
  rec.get("/v1/jobs/" + id, "/v1/jobs/{id}", {{"If-None-Match", job->get_header_value("ETag")}});
  rec.get("/v1/jobs?limit=2", "/v1/jobs");
  rec.get("/v1/jobs/" + id + "/summary", "/v1/jobs/{id}/summary");
  rec.get("/v1/jobs/" + id + "/result", "/v1/jobs/{id}/result");
  rec.get("/v1/jobs/" + id + "/result?format=xdmf", "/v1/jobs/{id}/result");
  rec.get("/v1/jobs/" + id + "/result?format=zip", "/v1/jobs/{id}/result");  // 400
  rec.get("/v1/campaigns/" + cid, "/v1/campaigns/{id}");
  rec.get("/v1/campaigns/" + cid + "?include_invalid=true", "/v1/campaigns/{id}");

  const fs::path samples = dir.path() / "samples.json";
  std::ofstream(samples) << rec.samples().dump();
  const std::string cmd = std::string("/usr/bin/python3 ") + BOXDEM_SOURCE_DIR +
                          "/tests/service/openapi_check.py " + BOXDEM_SOURCE_DIR +
                          "/schemas/openapi.json " + samples.string() + " > " +
                          (dir.path() / "check.txt").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(dir.path() / "check.txt");
  const std::string report((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(rc, 0) << report;
  EXPECT_NE(report.find("0 mismatches"), std::string::npos) << report;
}

}  // namespace
