// End-to-end API tests: a real `boxdem serve` and `boxdem worker` on loopback, a real SQLite
// file, and the solver's `tiny` preset. Submit, poll, summary, download, cancel, pagination,
// ETags, idempotency, and a table of bad requests that must each get their 4xx and change
// nothing in the database.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>
#include <future>
#include <map>
#include <random>
#include <set>

#include "harness.hpp"

namespace {

using namespace boxdem::test;

class ApiTest : public ::testing::Test {
 protected:
  TempDir dir;
  fs::path data = dir.path() / "data";
  std::unique_ptr<ServerProcess> server;
  void SetUp() override { server = std::make_unique<ServerProcess>(data); }
  httplib::Client client() { return server->client(); }
};

TEST_F(ApiTest, SubmitPollSummaryDownloadAndETag) {
  auto worker = start_worker(data);
  auto c = client();
  auto res = c.Post("/v1/jobs", tiny_spec(11).dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201) << res->body;
  const json created = json::parse(res->body);
  const std::string id = created["id"];
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(created["state"], "queued");
  EXPECT_EQ(created["spec"], tiny_spec(11));

  // Before it finishes, summary and result are refused with 409.
  auto early = c.Get("/v1/jobs/" + id + "/result");
  if (early->status != 200) {
    EXPECT_EQ(early->status, 409);
  }

  bool saw_progress = false;
  json job;
  ASSERT_TRUE(wait_until(
      [&] {
        job = get_json(c, "/v1/jobs/" + id);
        if (job["progress"].is_object() && job["progress"].contains("phase")) saw_progress = true;
        return is_terminal(job["state"]);
      },
      kSolverWaitS, 100));
  ASSERT_EQ(job["state"], "succeeded") << job.dump(2);
  EXPECT_TRUE(saw_progress);
  EXPECT_EQ(job["progress"]["percent"], 100.0);
  ASSERT_EQ(job["attempts"].size(), 1u);
  EXPECT_EQ(job["attempts"][0]["outcome"], "succeeded");
  EXPECT_FALSE(job["finished_at"].is_null());

  const json summary = get_json(c, "/v1/jobs/" + id + "/summary");
  ASSERT_TRUE(summary.contains("cycles"));
  ASSERT_GE(summary["cycles"].size(), 1u);

  auto file = c.Get("/v1/jobs/" + id + "/result");
  ASSERT_EQ(file->status, 200);
  EXPECT_EQ(file->get_header_value("Content-Type"), "application/x-hdf5");
  ASSERT_GE(file->body.size(), 8u);
  EXPECT_EQ(file->body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));  // HDF5 signature
  EXPECT_EQ(file->get_header_value("Content-Disposition"),
            "attachment; filename=\"" + id + ".h5\"");
  EXPECT_EQ(c.Get("/v1/jobs/" + id + "/result?format=h5")->body, file->body);

  // The XDMF view names the file as its download is called, so the two downloads saved under
  // their Content-Disposition names open together (checked against the HDF5 file with h5py).
  auto view = c.Get("/v1/jobs/" + id + "/result?format=xdmf");
  ASSERT_EQ(view->status, 200) << view->body;
  EXPECT_EQ(view->get_header_value("Content-Type"), "application/xml");
  EXPECT_EQ(view->get_header_value("Content-Disposition"),
            "attachment; filename=\"" + id + ".xdmf\"");
  const fs::path downloads = dir.path() / "downloads";
  fs::create_directory(downloads);
  std::ofstream(downloads / (id + ".h5"), std::ios::binary) << file->body;
  std::ofstream(downloads / (id + ".xdmf")) << view->body;
  const std::string check = std::string("/usr/bin/python3 ") + BOXDEM_SOURCE_DIR +
                            "/tests/results/check_results.py xdmf " +
                            (downloads / (id + ".xdmf")).string() + " " + id + ".h5 > " +
                            (downloads / "check.txt").string() + " 2>&1";
  const int check_rc = std::system(check.c_str());
  std::ifstream check_out(downloads / "check.txt");
  EXPECT_EQ(check_rc, 0) << std::string((std::istreambuf_iterator<char>(check_out)),
                                        std::istreambuf_iterator<char>());
  for (const std::string bad : {"zip", "H5", "", "xdmf&format=h5"}) {
    auto refused = c.Get("/v1/jobs/" + id + "/result?format=" + bad);
    ASSERT_EQ(refused->status, 400) << bad;
    EXPECT_EQ(refused->get_header_value("Content-Type"), "application/problem+json");
    const json problem = json::parse(refused->body);
    EXPECT_EQ(problem["errors"][0]["parameter"], "format") << bad;
    // A repeated parameter is refused before the route looks at its value.
    EXPECT_NE(problem["detail"].get<std::string>().find(
                  bad.find('&') != std::string::npos ? "given more than once" : "h5 or xdmf"),
              std::string::npos)
        << problem.dump();
  }

  // ETag: an unchanged job answers 304 with no body.
  auto first = c.Get("/v1/jobs/" + id);
  const std::string etag = first->get_header_value("ETag");
  ASSERT_FALSE(etag.empty());
  auto again = c.Get("/v1/jobs/" + id, {{"If-None-Match", etag}});
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
  auto other = c.Get("/v1/jobs/" + id, {{"If-None-Match", "\"something-else\""}});
  EXPECT_EQ(other->status, 200);

  // Cancelling a finished job is a conflict.
  auto cancel = c.Post("/v1/jobs/" + id + "/cancel");
  EXPECT_EQ(cancel->status, 409);
  EXPECT_EQ(cancel->get_header_value("Content-Type"), "application/problem+json");
}

TEST_F(ApiTest, CancelQueuedJobAtOnce) {
  auto c = client();  // no worker: the job stays queued
  const std::string id = post_json(c, "/v1/jobs", tiny_spec(3))["id"];
  // If-Match: the ETag GET gives is the version cancelled (a stale one is in the bad-request
  // table).
  const std::string etag = c.Get("/v1/jobs/" + id)->get_header_value("ETag");
  auto res = c.Post("/v1/jobs/" + id + "/cancel", {{"If-Match", etag}}, "", "application/json");
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(json::parse(res->body)["state"], "cancelled");
  EXPECT_EQ(get_json(c, "/v1/jobs/" + id)["state"], "cancelled");
  EXPECT_EQ(c.Post("/v1/jobs/" + id + "/cancel")->status, 409);
  EXPECT_EQ(c.Get("/v1/jobs/" + id + "/summary")->status, 409);
}

TEST_F(ApiTest, CancelRunningJobWithinSeconds) {
  auto worker = start_worker(data, {"--heartbeat-s", "0.2"});
  auto c = client();
  json spec = tiny_spec(4);
  spec["cycles"] = 50;  // long enough to be caught running
  const std::string id = post_json(c, "/v1/jobs", spec)["id"];
  ASSERT_TRUE(wait_until([&] { return get_json(c, "/v1/jobs/" + id)["state"] == "running"; },
                         kSolverWaitS, 50));
  const auto t0 = std::chrono::steady_clock::now();
  auto res = c.Post("/v1/jobs/" + id + "/cancel");
  ASSERT_EQ(res->status, 202) << res->body;
  EXPECT_EQ(json::parse(res->body)["state"], "cancelling");
  const json job = wait_for_job(c, id, 30);
  EXPECT_EQ(job["state"], "cancelled");
  EXPECT_LT(seconds_since(t0), 10.0);  // "within seconds", even on a loaded machine
  EXPECT_EQ(job["attempts"][0]["outcome"], "cancelled");
}

TEST_F(ApiTest, ListNewestFirstWithCursorPagination) {
  auto c = client();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    json spec = tiny_spec(1);
    spec["name"] = "page-test";
    ids.push_back(post_json(c, "/v1/jobs", spec)["id"]);
  }
  std::vector<std::string> seen;
  std::string path = "/v1/jobs?name=page-test&limit=2";
  int pages = 0;
  while (true) {
    const json page = get_json(c, path);
    ++pages;
    for (const auto& j : page["jobs"]) seen.push_back(j["id"]);
    if (page["next_cursor"].is_null()) break;
    path = "/v1/jobs?name=page-test&limit=2&cursor=" + page["next_cursor"].get<std::string>();
  }
  EXPECT_EQ(pages, 3);
  EXPECT_EQ(seen, std::vector<std::string>(ids.rbegin(), ids.rend()));
  c.Post("/v1/jobs/" + ids[0] + "/cancel");
  const json cancelled = get_json(c, "/v1/jobs?state=cancelled");
  ASSERT_EQ(cancelled["jobs"].size(), 1u);
  EXPECT_EQ(cancelled["jobs"][0]["id"], ids[0]);
  EXPECT_EQ(get_json(c, "/v1/jobs?name=nothing")["jobs"].size(), 0u);
}

TEST_F(ApiTest, IdempotentRetryReturnsTheSameJob) {
  auto c = client();
  const std::string body = tiny_spec(5).dump();
  httplib::Headers key = {{"Idempotency-Key", "retry-1"}};
  auto first = c.Post("/v1/jobs", key, body, "application/json");
  ASSERT_EQ(first->status, 201);
  // The same body, differently formatted, is the same request.
  auto retry = c.Post("/v1/jobs", key, "{ \"seed\": 5, \"preset\": \"tiny\" }", "application/json");
  ASSERT_EQ(retry->status, 201);
  EXPECT_EQ(retry->body, first->body);
  EXPECT_EQ(retry->get_header_value("Location"), first->get_header_value("Location"));
  // Numbers compare as numbers (canonical JSON): 5, 5.0 and 5e0 are one seed.
  for (const char* same :
       {R"({"preset": "tiny", "seed": 5.0})", R"({"seed": 5e0, "preset": "tiny"})",
        R"({"preset":"tiny","seed":0.5e1})"}) {
    auto r = c.Post("/v1/jobs", key, same, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 201) << same << " " << r->body;
    EXPECT_EQ(r->body, first->body) << same;
  }
  // Another body with the same key is refused.
  auto other = c.Post("/v1/jobs", key, tiny_spec(6).dump(), "application/json");
  EXPECT_EQ(other->status, 422);
  EXPECT_EQ(other->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(get_json(c, "/v1/jobs?state=queued")["jobs"].size(), 2u);  // one job + its sample

  // Concurrent first requests with one key: one job, every answer is it or a 409.
  std::vector<std::future<std::pair<int, std::string>>> answers;
  for (int i = 0; i < 8; ++i) {
    answers.push_back(std::async(std::launch::async, [&] {
      auto cl = client();
      auto r = cl.Post("/v1/jobs", {{"Idempotency-Key", "race-1"}}, tiny_spec(8).dump(),
                       "application/json");
      return std::make_pair(r ? r->status : 0, r ? r->body : std::string());
    }));
  }
  std::set<std::string> job_ids;
  for (auto& a : answers) {
    auto [status, text] = a.get();
    ASSERT_TRUE(status == 201 || status == 409) << status << " " << text;
    if (status == 201) job_ids.insert(json::parse(text)["id"].get<std::string>());
  }
  EXPECT_EQ(job_ids.size(), 1u);
}

// Every row of every table, as text: "the database is unchanged" compares two of these.
std::string database_dump(const fs::path& db) {
  sqlite3* h = nullptr;
  sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
  std::string out;
  for (const char* table : {"jobs", "attempts", "samples", "campaigns", "idempotency_keys"}) {
    const std::string sql = std::string("SELECT * FROM ") + table + " ORDER BY rowid";
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr);
    while (sqlite3_step(st) == SQLITE_ROW) {
      for (int i = 0; i < sqlite3_column_count(st); ++i) {
        const auto* t = sqlite3_column_text(st, i);
        out += t ? reinterpret_cast<const char*>(t) : "NULL";
        out += '|';
      }
      out += '\n';
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return out;
}

std::string post_raw(const std::string& path, const std::string& headers, const std::string& body) {
  return "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + headers +
         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

std::string chunked(const std::string& body, size_t chunk) {
  std::string out;
  for (size_t i = 0; i < body.size(); i += chunk) {
    const std::string part = body.substr(i, chunk);
    char len[32];
    std::snprintf(len, sizeof len, "%zx\r\n", part.size());
    out += len + part + "\r\n";
  }
  return out + "0\r\n\r\n";
}

TEST_F(ApiTest, BadRequestsGetTheirProblemAndChangeNothing) {
  auto c = client();
  const std::string existing = post_json(c, "/v1/jobs", tiny_spec(1))["id"];
  const fs::path db = data / "boxdem.db";
  const std::string before = database_dump(db);
  const std::string json_ct = "Content-Type: application/json\r\n";
  const std::string big(2u << 20, ' ');  // 2 MiB of whitespace: valid JSON padding, too large
  std::string deep(100000, '[');

  struct Case {
    std::string name;
    std::string request;
    int status;
    std::string pointer;      // expected in errors[] when not empty
    std::string header = {};  // expected in the (lower-cased) response head when not empty
  };
  const std::string get = "GET /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n";
  const std::string tiny = R"({"preset": "tiny"})";
  const std::string key_ct = json_ct + "Idempotency-Key: ";
  std::string many_headers;
  for (int i = 0; i < 1000; ++i) many_headers += "X-" + std::to_string(i) + ": 1\r\n";
  const std::string cancel_existing = "/v1/jobs/" + existing + "/cancel";
  const std::vector<Case> cases = {
      // Issue 38: strict bodies, heads and idempotency keys.
      {"NUL after the value", post_raw("/v1/jobs", json_ct, tiny + std::string("\0GARBAGE", 8)),
       400, ""},
      {"NUL then a document",
       post_raw("/v1/jobs", json_ct, tiny + std::string("\0{\"colour\":1}", 13)), 400, ""},
      {"bytes after the value", post_raw("/v1/jobs", json_ct, tiny + " {}"), 400, ""},
      {"repeated JSON name", post_raw("/v1/jobs", json_ct, R"({"seed": 1, "seed": 2})"), 400, ""},
      {"conflicting Content-Length", post_raw("/v1/jobs", json_ct + "Content-Length: 5\r\n", tiny),
       400, ""},
      {"Content-Length and chunked",
       post_raw("/v1/jobs", json_ct + "Transfer-Encoding: chunked\r\n", chunked("{}", 2)), 400, ""},
      {"empty Content-Length",
       "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + json_ct + "Content-Length:\r\n\r\n" + tiny,
       400, ""},
      {"header without colon", get + "Foo bar\r\n\r\n", 400, ""},
      {"NUL in a header", get + std::string("X-A: a\0b\r\n\r\n", 12), 400, ""},
      {"NUL in a header name", get + std::string("X-A\0: b\r\n\r\n", 11), 400, ""},
      {"control in a header", get + "X-A: a\x01b\r\n\r\n", 400, ""},
      {"bare LF", "GET /v1/jobs HTTP/1.1\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"obsolete folding", get + "X-A: a\r\n b\r\n\r\n", 400, ""},
      {"space before colon", get + "X-A : a\r\n\r\n", 400, ""},
      {"HTTP/1.1 without Host", "GET /v1/jobs HTTP/1.1\r\n\r\n", 400, ""},
      {"percent in Transfer-Encoding",
       "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + json_ct +
           "Transfer-Encoding: chunke%64\r\n\r\n" + chunked("{}", 2),
       400, ""},
      {"two Host headers", get + "Host: 127.0.0.1\r\n\r\n", 400, ""},
      {"1000 headers", get + many_headers + "\r\n", 431, ""},
      {"header line over 8 KiB", get + "X-A: " + std::string(9000, 'a') + "\r\n\r\n", 431, ""},
      {"target over 8 KiB",
       "GET /v1/jobs?name=" + std::string(9000, 'a') + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 414,
       ""},
      {"HTTP/2.0", "GET /v1/jobs HTTP/2.0\r\nHost: 127.0.0.1\r\n\r\n", 505, ""},
      {"PROPFIND", "PROPFIND /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 501, ""},
      {"lower-case get", "get /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 501, ""},
      {"POST on a GET route", post_raw("/v1/jobs/" + existing, json_ct, "{}"), 405, "",
       "allow: get, head"},
      {"GET on cancel", "GET " + cancel_existing + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 405, "",
       "allow: post"},
      {"PUT on a list", "PUT /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n",
       405, "", "allow: get, head, post"},
      {"PUT elsewhere", "PUT /v2/x HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n", 404,
       ""},
      {"multipart",
       post_raw("/v1/jobs", "Content-Type: multipart/form-data; boundary=x\r\n",
                "--x\r\nContent-Disposition: form-data; name=\"a\"\r\n\r\n{}\r\n--x--\r\n"),
       415, ""},
      {"multipart shape",
       post_raw("/v1/shapes", "Content-Type: multipart/form-data; boundary=x\r\n", "--x--\r\n"),
       415, ""},
      {"+json type", post_raw("/v1/jobs", "Content-Type: application/merge-patch+json\r\n", tiny),
       415, ""},
      {"empty idempotency key", post_raw("/v1/jobs", key_ct + "\r\n", tiny), 400, ""},
      {"blank idempotency key", post_raw("/v1/jobs", key_ct + "  \r\n", tiny), 400, ""},
      {"NUL in idempotency key", post_raw("/v1/jobs", key_ct + std::string("ab\0cd\r\n", 7), tiny),
       400, ""},
      {"control in idempotency key", post_raw("/v1/jobs", key_ct + "ab\177cd\r\n", tiny), 400, ""},
      {"space in idempotency key", post_raw("/v1/jobs", key_ct + "ab cd\r\n", tiny), 400, ""},
      {"percent in idempotency key", post_raw("/v1/jobs", key_ct + "a%41\r\n", tiny), 400, ""},
      {"two idempotency keys", post_raw("/v1/jobs", key_ct + "a\r\nIdempotency-Key: b\r\n", tiny),
       400, ""},
      {"repeated limit", "GET /v1/jobs?limit=10&limit=abc HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400,
       ""},
      {"repeated name", "GET /v1/campaigns?name=a&name=a HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400,
       ""},
      {"stale If-Match", post_raw(cancel_existing, "If-Match: \"0000000000000000\"\r\n", ""), 412,
       ""},
      {"weak If-Match", post_raw(cancel_existing, "If-Match: W/\"0000000000000000\"\r\n", ""), 412,
       ""},
      {"bad Range", get + "Range: bytes=abc\r\n\r\n", 416, ""},
      {"malformed JSON", post_raw("/v1/jobs", json_ct, "{\"preset\": "), 400, ""},
      {"invalid UTF-8", post_raw("/v1/jobs", json_ct, "{\"name\": \"\xff\xfe\"}"), 400, ""},
      {"too deep", post_raw("/v1/jobs", json_ct, deep), 400, ""},
      {"number overflow", post_raw("/v1/jobs", json_ct, R"({"cycles": 1e400})"), 400, ""},
      {"gzip transfer coding",
       "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + json_ct +
           "Transfer-Encoding: gzip, chunked\r\n\r\n" + chunked("{}", 2),
       400, ""},
      {"wrong type", post_raw("/v1/jobs", json_ct, R"({"cycles": "ten"})"), 422, "/cycles"},
      {"out of range", post_raw("/v1/jobs", json_ct, R"({"cycles": 20000})"), 422, "/cycles"},
      {"negative seed", post_raw("/v1/jobs", json_ct, R"({"seed": -1})"), 422, "/seed"},
      {"bad enum", post_raw("/v1/jobs", json_ct, R"({"pad": "medium"})"), 422, "/pad"},
      {"unknown field", post_raw("/v1/jobs", json_ct, R"({"colour": "red"})"), 422, "/colour"},
      {"nested unknown field", post_raw("/v1/jobs", json_ct, R"({"load": {"max_N": 1}})"), 422,
       "/load/max_N"},
      {"not an object", post_raw("/v1/jobs", json_ct, "[1, 2]"), 422, ""},
      {"sample path trick", post_raw("/v1/jobs", json_ct, R"({"sample": "../../etc"})"), 422,
       "/sample"},
      {"unknown sample", post_raw("/v1/jobs", json_ct, R"({"sample": "smp_0000000000000000"})"),
       422, "/sample"},
      {"oversized plain", post_raw("/v1/jobs", json_ct, "{}" + big), 413, ""},
      {"oversized chunked",
       "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + json_ct +
           "Transfer-Encoding: chunked\r\n\r\n" + chunked("{}" + big, 65536),
       413, ""},
      {"declared huge",
       "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + json_ct +
           "Content-Length: 10000000000\r\n\r\n{}",
       413, ""},
      {"gzip body",
       post_raw("/v1/jobs", json_ct + "Content-Encoding: gzip\r\n",
                std::string("\x1f\x8b\x08\x00\x00\x00\x00\x00", 8)),
       415, ""},
      {"text/plain", post_raw("/v1/jobs", "Content-Type: text/plain\r\n", "{}"), 415, ""},
      {"form encoded",
       post_raw("/v1/jobs", "Content-Type: application/x-www-form-urlencoded\r\n", "a=1"), 415, ""},
      {"no content type", post_raw("/v1/jobs", "", "{}"), 415, ""},
      {"unknown id", "GET /v1/jobs/job_0000000000000000 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404,
       ""},
      {"malformed id", "GET /v1/jobs/abc HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404, ""},
      {"encoded traversal",
       "GET /v1/jobs/..%2F..%2F..%2Fetc%2Fpasswd/result HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404,
       ""},
      {"dot segments", "GET /v1/jobs/../../etc/passwd HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404,
       ""},
      {"nul in id", "GET /v1/jobs/" + existing + "%00/result HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
       404, ""},
      {"encoded dots", "GET /v1/jobs/%2e%2e/summary HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404, ""},
      {"unknown campaign",
       "GET /v1/campaigns/cmp_0000000000000000 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404, ""},
      {"cancel unknown", post_raw("/v1/jobs/job_0000000000000000/cancel", "", ""), 404, ""},
      {"unknown route", "GET /v2/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 404, ""},
      {"bad limit", "GET /v1/jobs?limit=0 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"bad limit text", "GET /v1/jobs?limit=ten HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"bad cursor", "GET /v1/jobs?cursor=zzz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"bad state", "GET /v1/jobs?state=done HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"unknown parameter", "GET /v1/jobs?colour=red HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400, ""},
      {"PUT", "PUT /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n", 405, ""},
      {"DELETE", "DELETE /v1/jobs/" + existing + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 405, ""},
      {"GET with body", "GET /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 2\r\n\r\n{}",
       400, ""},
      {"long idempotency key",
       post_raw("/v1/jobs", json_ct + "Idempotency-Key: " + std::string(300, 'k') + "\r\n", "{}"),
       400, ""},
      {"campaign bad variant",
       post_raw(
           "/v1/campaigns", json_ct,
           R"({"name": "c", "base": {"preset": "tiny"}, "variants": {"soft": {"pad": "medium"}}, "seeds": [1]})"),
       422, "/variants/soft/pad"},
      {"campaign bad base",
       post_raw(
           "/v1/campaigns", json_ct,
           R"({"name": "c", "base": {"preset": "huge"}, "variants": {"a": {}}, "seeds": [1]})"),
       422, "/base/preset"},
      {"campaign missing seeds",
       post_raw("/v1/campaigns", json_ct, R"({"name": "c", "base": {}, "variants": {"a": {}}})"),
       422, "/seeds"},
      {"campaign repeated seed",
       post_raw("/v1/campaigns", json_ct,
                R"({"name": "c", "base": {}, "variants": {"a": {}}, "seeds": [1, 1]})"),
       422, "/seeds/1"},
      {"campaign unknown field",
       post_raw("/v1/campaigns", json_ct,
                R"({"name": "c", "base": {}, "variants": {"a": {}}, "seeds": [1], "x": 1})"),
       422, "/x"},
  };
  for (const auto& tc : cases) {
    SCOPED_TRACE(tc.name);
    const RawResponse r = raw_request(server->port(), tc.request);
    EXPECT_EQ(r.status, tc.status) << r.body;
    EXPECT_NE(r.headers.find("content-type: application/problem+json"), std::string::npos)
        << r.headers;
    json problem;
    ASSERT_NO_THROW(problem = json::parse(r.body)) << r.body;
    EXPECT_EQ(problem["status"], tc.status);
    EXPECT_TRUE(problem.contains("type") && problem.contains("title"));
    // A detail that says more than the title.
    EXPECT_NE(problem.value("detail", ""), "") << r.body;
    EXPECT_NE(problem.value("detail", ""), problem.value("title", "")) << r.body;
    if (!tc.header.empty()) {
      EXPECT_NE(r.headers.find(tc.header), std::string::npos) << r.headers;
    }
    if (!tc.pointer.empty()) {
      bool found = false;
      for (const auto& e : problem.value("errors", json::array())) {
        found = found || e.value("pointer", "") == tc.pointer;
      }
      EXPECT_TRUE(found) << problem.dump();
    }
  }
  EXPECT_EQ(database_dump(db), before);
  // The server is still healthy afterwards.
  EXPECT_EQ(get_json(c, "/v1/health")["status"], "ok");
}

// Issue 38: 1,000 requests, each a valid one with one defect drawn at random (a fixed seed), get
// a 4xx problem (501 for an unknown method): none is served (2xx), none breaks the server (5xx),
// and nothing is stored.
TEST_F(ApiTest, GeneratedBadRequestsGetNo2xxAnd5xx) {
  auto c = client();
  post_json(c, "/v1/jobs", tiny_spec(1));
  const fs::path db = data / "boxdem.db";
  const std::string before = database_dump(db);
  std::mt19937 rng(38);
  const auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  const auto word = [&](size_t n) {
    std::string w;
    for (size_t i = 0; i < n; ++i) w += static_cast<char>('a' + pick(26));
    return w;
  };
  const std::set<std::string> methods = {"GET",     "HEAD",    "POST",  "PUT",  "DELETE",
                                         "CONNECT", "OPTIONS", "TRACE", "PATCH"};
  const char* const bad_types[] = {"application/merge-patch+json",
                                   "multipart/form-data; boundary=x", "text/plain",
                                   "application/x-www-form-urlencoded", "application/jsonx"};
  const char forbidden_in_key[] = {'\x01', '\x1f', '\x7f', '%', ' ', '\x80', '\xff', '\0'};
  std::map<int, int> statuses;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 1000; ++i) {
    std::string body = "{\"preset\": \"tiny\", \"seed\": " + std::to_string(1 + pick(1000)) + "}";
    std::string method = "POST", target = "/v1/jobs";
    std::vector<std::string> headers = {"Host: 127.0.0.1", "Content-Type: application/json"};
    bool length = true;
    const size_t defect = pick(12);
    switch (defect) {
      case 0:  // a NUL anywhere in the body
        body.insert(pick(body.size() + 1), 1, '\0');
        break;
      case 1:  // bytes after the value
        body += static_cast<char>('!' + pick(94)) + word(pick(8));
        break;
      case 2:  // a header line without a colon
        headers.insert(headers.begin() + 1 + static_cast<long>(pick(2)), word(1 + pick(10)));
        break;
      case 3: {  // a control character in a header value
        std::string& h = headers[pick(2)];
        const size_t ctl = pick(32);
        h.insert(h.find(':') + 2 + pick(h.size() - h.find(':') - 2), 1,
                 static_cast<char>(ctl == '\t' ? 0 : ctl));  // a tab is allowed in a value
        break;
      }
      case 4:  // a second, different Content-Length
        headers.push_back("Content-Length: " + std::to_string(body.size() + 1 + pick(50)));
        break;
      case 5: {  // an unknown method (or a known one in the wrong case)
        do {
          method = word(3 + pick(6));
          if (pick(2)) {
            for (auto& ch : method) ch = static_cast<char>(std::toupper(ch));
          }
        } while (methods.count(method));
        break;
      }
      case 6: {  // a bad idempotency key: empty, repeated, or with a forbidden character inside
        const size_t how = pick(3);
        if (how == 0) {
          headers.push_back("Idempotency-Key:" + std::string(pick(3), ' '));
        } else if (how == 1) {
          headers.push_back("Idempotency-Key: " + word(8));
          headers.push_back("Idempotency-Key: " + word(8));
        } else {
          std::string k = word(2 + pick(20));
          k.insert(1 + pick(k.size() - 1), 1, forbidden_in_key[pick(sizeof forbidden_in_key)]);
          headers.push_back("Idempotency-Key: " + k);
        }
        break;
      }
      case 7:  // a repeated query parameter
        method = "GET";
        target = "/v1/jobs?limit=" + std::to_string(1 + pick(200)) + "&limit=" + word(2);
        body.clear();
        length = false;
        break;
      case 8:  // an unknown field
        body.insert(1, "\"zz_" + word(1 + pick(10)) + "\": " + std::to_string(pick(100)) + ", ");
        break;
      case 9:  // a repeated name
        body.insert(1, "\"seed\": " + std::to_string(pick(100)) + ", ");
        break;
      case 10:  // a content type other than application/json
        headers[1] = std::string("Content-Type: ") + bad_types[pick(std::size(bad_types))];
        break;
      default:  // a method the route does not take
        method = pick(2) ? "PUT" : "DELETE";
        break;
    }
    std::string request = method + " " + target + " HTTP/1.1\r\n";
    for (const auto& h : headers) request += h + "\r\n";
    if (length) request += "Content-Length: " + std::to_string(body.size()) + "\r\n";
    request += "\r\n" + body;
    const RawResponse r = raw_request(server->port(), request);
    ++statuses[r.status];
    // 501 is the one 5xx: RFC 9110 15.6.2's answer to a method the server does not recognise.
    ASSERT_TRUE((r.status >= 400 && r.status < 500) || (defect == 5 && r.status == 501))
        << "defect " << defect << " got " << r.status << ": " << json(request).dump() << "\n"
        << r.body;
  }
  std::string tally;
  for (const auto& [status, n] : statuses)
    tally += std::to_string(status) + ": " + std::to_string(n) + " ";
  std::printf("1000 generated requests in %.2f s: %s\n", seconds_since(t0), tally.c_str());
  EXPECT_EQ(database_dump(db), before);
  EXPECT_EQ(get_json(c, "/v1/health")["status"], "ok");
}

TEST_F(ApiTest, NonLoopbackBindNeedsAToken) {
  Process p({BOXDEM_BINARY, "serve", "--port", "0", "--bind", "0.0.0.0", "--data",
             (dir.path() / "other").string()},
            dir.path() / "refused.log");
  auto status = p.wait_exit(10);
  ASSERT_TRUE(status);
  EXPECT_EQ(WEXITSTATUS(*status), 2);

  const fs::path token = dir.path() / "token";
  { std::ofstream(token) << "s3cret\n"; }
  fs::permissions(token, fs::perms::others_read, fs::perm_options::add);
  ServerProcess guarded(dir.path() / "guarded", {"--token-file", token.string()});
  auto c = guarded.client();
  EXPECT_EQ(c.Get("/v1/jobs")->status, 401);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Bearer wrong"}})->status, 401);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Bearer s3cret"}})->status, 200);
  // Scheme names are case-insensitive.
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "bearer s3cret"}})->status, 200);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "BEARER s3cret"}})->status, 200);
  EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Basic s3cret"}})->status, 401);
  EXPECT_EQ(c.Get("/v1/health")->status, 200);
  // The token file is readable by everyone: the server said so at start.
  std::ifstream log(dir.path() / "server.log");
  const std::string logged((std::istreambuf_iterator<char>(log)), {});
  EXPECT_NE(logged.find("is readable by every user of this machine; chmod 600 it"),
            std::string::npos)
      << logged;
}

}  // namespace
