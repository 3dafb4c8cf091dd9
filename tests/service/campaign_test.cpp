// Campaigns without running the solver: the statistics (mean, sd, 90 % CI, per-seed values,
// invalid runs left out), the campaign's state and counts from its jobs, the store's cancel of a
// campaign and of the bed preparations nobody waits for any more, and the list, cancel and
// validation of the HTTP API on a server with no worker (every job stays queued).
#include <gtest/gtest.h>

#include <cmath>

#include "harness.hpp"
#include "service/api/representation.hpp"
#include "service/campaign/aggregate.hpp"
#include "service/store/store.hpp"

namespace {

using namespace boxdem::service;
using boxdem::service::api::campaign_json;
using boxdem::service::api::CampaignView;
using boxdem::test::TempDir;
using nlohmann::json;

// ----- arithmetic ------------------------------------------------------------------------------

TEST(CampaignMath, MergePatchThenSeed) {
  const json base = {
      {"preset", "tiny"}, {"pad", "soft"}, {"load", {{"max_kN", 40}, {"min_kN", 3}}}};
  const json spec = campaign_job_spec(base, {{"pad", nullptr}, {"load", {{"max_kN", 20}}}}, 9);
  EXPECT_EQ(spec,
            json({{"preset", "tiny"}, {"load", {{"max_kN", 20}, {"min_kN", 3}}}, {"seed", 9}}));
}

// Published two-sided 90 % factors (e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.2).
TEST(CampaignMath, StudentTQuantilesMatchTheTables) {
  EXPECT_NEAR(student_t_95(1), 6.314, 5e-4);
  EXPECT_NEAR(student_t_95(2), 2.920, 5e-4);
  EXPECT_NEAR(student_t_95(4), 2.132, 5e-4);
  EXPECT_NEAR(student_t_95(10), 1.812, 5e-4);
  EXPECT_NEAR(student_t_95(30), 1.697, 5e-4);
  // Beyond the table: the expansion, not the normal 1.645.
  EXPECT_NEAR(student_t_95(31), 1.6955, 1e-4);
  EXPECT_NEAR(student_t_95(40), 1.684, 5e-4);
  EXPECT_NEAR(student_t_95(60), 1.671, 5e-4);
  EXPECT_NEAR(student_t_95(99), 1.6604, 1e-4);
  EXPECT_NEAR(student_t_95(1000000), 1.644854, 1e-5);
  EXPECT_THROW(student_t_95(0), std::invalid_argument);
  for (int df = 1; df < 200; ++df) EXPECT_GT(student_t_95(df), student_t_95(df + 1)) << df;
}

TEST(CampaignMath, MeanSampleStdCiAndValuesBySeed) {
  const json a = {{"cycles", {{{"cycle", 1}, {"s", 1.0}}, {{"cycle", 2}, {"s", 2.0}, {"k", 5.0}}}}};
  const json b = {{"cycles", {{{"cycle", 1}, {"s", 3.0}}, {{"cycle", 2}, {"s", 6.0}}}}};
  const json out = aggregate_cycles({{"1", a}, {"2", b}});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0]["cycle"], 1);
  EXPECT_DOUBLE_EQ(out[0]["s"]["mean"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(out[0]["s"]["std"].get<double>(), std::sqrt(2.0));  // n - 1 in the divisor
  EXPECT_EQ(out[0]["s"]["n"], 2);
  // t_{0.95,1} s / sqrt(n) = 6.313752 sqrt(2) / sqrt(2)
  EXPECT_NEAR(out[0]["s"]["ci90"].get<double>(), 6.313752, 1e-6);
  EXPECT_EQ(out[0]["s"]["by_seed"], json({{"1", 1.0}, {"2", 3.0}}));
  EXPECT_EQ(out[1]["k"]["n"], 1);
  EXPECT_TRUE(out[1]["k"]["std"].is_null());
  EXPECT_TRUE(out[1]["k"]["ci90"].is_null());
  EXPECT_EQ(out[1]["k"]["by_seed"], json({{"1", 5.0}}));

  // Five values 1..5: mean 3, s = sqrt(2.5), half-width 2.131847 s / sqrt(5).
  std::vector<LabelledSummary> five;
  for (int i = 1; i <= 5; ++i) {
    five.push_back({std::to_string(i), {{"cycles", {{{"cycle", 1}, {"s", double(i)}}}}}});
  }
  const json s5 = aggregate_cycles(five)[0]["s"];
  EXPECT_DOUBLE_EQ(s5["mean"].get<double>(), 3.0);
  EXPECT_NEAR(s5["ci90"].get<double>(), 2.131847 * std::sqrt(2.5) / std::sqrt(5.0), 1e-9);
}

// ----- state, counts and statistics from job records --------------------------------------

JobRecord job(const std::string& id, const std::string& kind, const std::string& state,
              std::optional<int64_t> seed, const std::string& variant = "a") {
  JobRecord j;
  j.id = id;
  j.kind = kind;
  j.state = state;
  j.seed = seed;
  if (kind == "box_test") j.variant = variant;
  j.sample_id = "smp_" + std::to_string(seed.value_or(0));
  if (state != "queued" && !(kind == "box_test" && state == "cancelled")) j.started_at_s = 200;
  return j;
}

CampaignRecord campaign_of(const std::vector<std::string>& box_states,
                           const std::string& prep_state = "succeeded") {
  CampaignRecord c;
  c.id = "cmp_0123456789abcdef";
  c.name = "c";
  c.created_at_s = 100;
  c.jobs.push_back(job("job_prep", "sample", prep_state, 1));
  c.job_summaries.push_back(nullptr);
  for (size_t i = 0; i < box_states.size(); ++i) {
    c.jobs.push_back(job("job_" + std::to_string(i), "box_test", box_states[i], 1));
    c.job_summaries.push_back(box_states[i] == "succeeded"
                                  ? json{{"cycles", json::array()}, {"valid", true}}
                                  : json(nullptr));
  }
  return c;
}

std::string state_of(const std::vector<std::string>& box_states,
                     const std::string& prep_state = "succeeded") {
  return campaign_json(campaign_of(box_states, prep_state))["state"];
}

TEST(CampaignState, FromItsJobs) {
  const std::string q = "queued", r = "running", s = "succeeded", f = "failed", x = "cancelled",
                    xc = "cancelling";
  EXPECT_EQ(state_of({q, q}, q), "queued");
  EXPECT_EQ(state_of({q, q}, r), "running");  // its bed is being prepared
  EXPECT_EQ(state_of({q, q}, s), "running");  // prepared for it (started after it was created)
  EXPECT_EQ(state_of({x, q}, q), "queued");   // a cancel of a queued job starts nothing
  EXPECT_EQ(state_of({r, q}), "running");
  EXPECT_EQ(state_of({s, q}), "running");
  EXPECT_EQ(state_of({s, xc}), "running");
  EXPECT_EQ(state_of({s, s}), "succeeded");
  EXPECT_EQ(state_of({s, s, x, x, x, x}), "partial");  // issue 36: said "cancelled"
  EXPECT_EQ(state_of({s, f}), "partial");
  EXPECT_EQ(state_of({f, f}), "failed");
  EXPECT_EQ(state_of({f, x}), "failed");
  EXPECT_EQ(state_of({x, x}), "cancelled");

  // A bed prepared before the campaign existed is not work of the campaign's.
  CampaignRecord old_bed = campaign_of({q, q});
  old_bed.jobs[0].started_at_s = 50;
  EXPECT_EQ(campaign_json(old_bed)["state"], "queued");
}

TEST(CampaignState, CountsBoxTestsAndPreparationsApart) {
  CampaignRecord c = campaign_of({"queued", "queued", "running"}, "succeeded");
  c.jobs.push_back(job("job_prep2", "sample", "running", 2));
  c.job_summaries.push_back(nullptr);
  const json out = campaign_json(c);
  EXPECT_EQ(out["counts"], json({{"queued", 2},
                                 {"running", 1},
                                 {"succeeded", 0},
                                 {"failed", 0},
                                 {"cancelling", 0},
                                 {"cancelled", 0}}));
  EXPECT_EQ(out["preparations"]["succeeded"], 1);
  EXPECT_EQ(out["preparations"]["running"], 1);
  EXPECT_EQ(out["preparations"]["queued"], 0);
  EXPECT_EQ(out["links"]["cancel"], "/v1/campaigns/" + c.id + "/cancel");
  EXPECT_EQ(out["jobs"].size(), 5u);
}

json summary(double s, std::optional<bool> valid, json reasons = json::array()) {
  json out = {{"cycles", {{{"cycle", 1}, {"s", s}}}}};
  if (valid) {
    out["valid"] = *valid;
    out["invalid_reasons"] = std::move(reasons);
  }
  return out;
}

TEST(CampaignStatistics, InvalidRunsAreListedAndLeftOutUnlessAskedFor) {
  CampaignRecord c;
  c.id = "cmp_0123456789abcdef";
  c.name = "c";
  const auto add = [&](const std::string& state, int64_t seed, json sum) {
    c.jobs.push_back(job("job_" + std::to_string(seed), "box_test", state, seed, "soft"));
    c.job_summaries.push_back(std::move(sum));
  };
  add("succeeded", 1, summary(1.0, true));
  add("succeeded", 2, summary(3.0, true));
  add("succeeded", 3, summary(50.0, false, {"cycle 2: pad bypassed"}));
  add("succeeded", 4, summary(2.0, std::nullopt));  // a summary older than the definition
  add("cancelled", 5, nullptr);

  const json v = campaign_json(c)["results"]["soft"];
  EXPECT_EQ(v["jobs"], 5);
  EXPECT_EQ(v["jobs_succeeded"], 4);
  EXPECT_EQ(v["jobs_invalid"], 1);
  EXPECT_EQ(v["jobs_included"], 3);
  ASSERT_EQ(v["runs"].size(), 5u);
  EXPECT_EQ(v["runs"][2], json({{"job_id", "job_3"},
                                {"seed", 3},
                                {"state", "succeeded"},
                                {"valid", false},
                                {"invalid_reasons", {"cycle 2: pad bypassed"}},
                                {"included", false}}));
  EXPECT_TRUE(v["runs"][3]["valid"].is_null());
  EXPECT_TRUE(v["runs"][3]["included"]);
  EXPECT_TRUE(v["runs"][4]["invalid_reasons"].is_null());
  EXPECT_FALSE(v["runs"][4]["included"]);
  const json& s = v["cycles"][0]["s"];
  EXPECT_EQ(s["n"], 3);
  EXPECT_DOUBLE_EQ(s["mean"].get<double>(), 2.0);
  EXPECT_EQ(s["by_seed"], json({{"1", 1.0}, {"2", 3.0}, {"4", 2.0}}));

  const json all = campaign_json(c, CampaignView{true});
  EXPECT_TRUE(all["include_invalid"]);
  EXPECT_EQ(all["results"]["soft"]["jobs_included"], 4);
  EXPECT_EQ(all["results"]["soft"]["cycles"][0]["s"]["n"], 4);
  EXPECT_DOUBLE_EQ(all["results"]["soft"]["cycles"][0]["s"]["mean"].get<double>(), 14.0);
}

// ----- the store: cancels and shared beds -------------------------------------------------

NewJob job_for(int seed, const std::string& variant = "a") {
  NewJob j;
  j.spec = {{"preset", "tiny"}, {"seed", seed}};
  j.sample_key = json{{"seed", seed}}.dump();
  j.seed = seed;
  j.variant = variant;
  return j;
}

std::string render_job(const JobRecord& r) {
  return r.id;
}

std::string render_campaign(const CampaignRecord& r) {
  return r.id;
}

class CampaignStoreTest : public ::testing::Test {
 protected:
  TempDir dir;
  Store store{Store::Options{(dir.path() / "test.db").string(), 10000, 2}};

  std::string campaign(const std::string& name, const std::vector<int>& seeds) {
    std::vector<NewJob> jobs;
    for (int s : seeds) jobs.push_back(job_for(s));
    return store.create_campaign(name, json::object(), jobs, std::nullopt, render_campaign).id;
  }
  std::string standalone(int seed) {
    NewJob j = job_for(seed);
    j.variant.reset();
    return store.create_job(j, std::nullopt, render_job).id;
  }
  std::string sample_of(const std::string& job_id) { return *store.get_job(job_id)->sample_id; }
  std::string prep_state(const std::string& sample_id) {
    return store.get_job(store.get_sample(sample_id)->job_id)->state;
  }
  // The ids of a campaign's box tests.
  std::vector<std::string> box_tests(const std::string& id) {
    std::vector<std::string> out;
    const auto record = store.get_campaign(id);
    for (const auto& j : record->jobs) {
      if (j.kind == "box_test") out.push_back(j.id);
    }
    return out;
  }
};

TEST_F(CampaignStoreTest, CancellingTheLastWaiterCancelsTheBedPreparation) {
  const std::string a = standalone(1), b = standalone(1);
  const std::string sample = sample_of(a);
  ASSERT_EQ(sample_of(b), sample);
  EXPECT_EQ(store.cancel_job(a), CancelOutcome::kCancelled);
  EXPECT_EQ(prep_state(sample), "queued");  // b still waits for it
  EXPECT_EQ(store.cancel_job(b), CancelOutcome::kCancelled);
  EXPECT_EQ(prep_state(sample), "cancelled");
  EXPECT_EQ(store.get_sample(sample)->state, "failed");
  // The same bed again is prepared afresh.
  const std::string c = standalone(1);
  EXPECT_NE(sample_of(c), sample);
  EXPECT_EQ(prep_state(sample_of(c)), "queued");
  EXPECT_EQ(store.get_job(c)->state, "queued");
}

TEST_F(CampaignStoreTest, ARunningPreparationNobodyWaitsForStopsWithoutTakingNewcomers) {
  const std::string a = standalone(1);
  const std::string sample = sample_of(a);
  auto prep = store.claim("w1", 30);
  ASSERT_TRUE(prep);
  ASSERT_EQ(prep->kind, "sample");
  EXPECT_EQ(store.cancel_job(a), CancelOutcome::kCancelled);
  EXPECT_EQ(prep_state(sample), "cancelling");
  EXPECT_TRUE(store.heartbeat(prep->attempt_id, 30, std::nullopt).cancel_requested);
  // Submitted while it stops: a new preparation, so that its end cannot fail this job.
  const std::string b = standalone(1);
  EXPECT_NE(sample_of(b), sample);
  store.finish_cancelled(prep->attempt_id);
  EXPECT_EQ(prep_state(sample), "cancelled");
  EXPECT_EQ(store.get_job(b)->state, "queued");
  EXPECT_EQ(prep_state(sample_of(b)), "queued");
}

TEST_F(CampaignStoreTest, CancelCoversEveryLiveJobAndSparesBedsOthersWaitFor) {
  const std::string first = campaign("first", {1, 2});
  const std::string second = campaign("second", {1});  // shares seed 1's bed with `first`
  const std::string alone = standalone(2);             // shares seed 2's bed
  const auto tests = box_tests(first);
  ASSERT_EQ(tests.size(), 2u);
  const std::string bed1 = sample_of(tests[0]), bed2 = sample_of(tests[1]);
  EXPECT_EQ(sample_of(box_tests(second)[0]), bed1);

  // The second campaign lists and counts the preparation the first one created.
  const auto second_record = store.get_campaign(second);
  ASSERT_EQ(second_record->jobs.size(), 2u);
  EXPECT_EQ(second_record->jobs[0].kind, "sample");
  EXPECT_EQ(second_record->jobs[0].campaign_id, first);

  // One of the first campaign's jobs runs: it is asked to stop; the other is cancelled.
  // (Its bed must be ready first: claim takes the preparation, then the box test.)
  auto p = store.claim("w1", 30);
  ASSERT_TRUE(p && p->kind == "sample");
  store.publish_sample(p->attempt_id);
  auto running = store.claim("w1", 30);
  ASSERT_TRUE(running);
  ASSERT_EQ(running->job_id, tests[0]);

  const auto out = store.cancel_campaign(first);
  ASSERT_TRUE(out);
  EXPECT_EQ(out->cancelled, 1);
  EXPECT_EQ(out->cancelling, 1);
  EXPECT_EQ(store.get_job(tests[0])->state, "cancelling");
  EXPECT_EQ(store.get_job(tests[1])->state, "cancelled");
  EXPECT_EQ(store.get_sample(bed1)->state, "ready");  // prepared, and kept
  EXPECT_EQ(prep_state(bed2), "queued");              // the standalone job waits for it
  EXPECT_EQ(store.get_job(box_tests(second)[0])->state, "queued");

  // Idempotent: nothing new to cancel.
  const auto again = store.cancel_campaign(first);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->cancelled, 0);
  EXPECT_EQ(again->cancelling, 1);
  store.finish_cancelled(running->attempt_id);
  EXPECT_EQ(store.cancel_campaign(first)->cancelling, 0);
  EXPECT_EQ(campaign_json(*store.get_campaign(first))["state"], "cancelled");

  EXPECT_EQ(store.cancel_job(alone), CancelOutcome::kCancelled);
  EXPECT_EQ(prep_state(bed2), "cancelled");
  EXPECT_FALSE(store.cancel_campaign("cmp_0000000000000000"));
}

TEST_F(CampaignStoreTest, ListsNewestFirstWithACursorAndAName) {
  const std::string a = campaign("x", {1}), b = campaign("y", {2}), c = campaign("x", {3});
  CampaignFilter f;
  f.limit = 2;
  const auto page = store.list_campaigns(f);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].id, c);
  EXPECT_EQ(page[1].id, b);
  EXPECT_TRUE(page[0].job_summaries[0].is_null());
  f.before_seq = page[1].seq;
  const auto rest = store.list_campaigns(f);
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].id, a);
  CampaignFilter named;
  named.name = "x";
  const auto xs = store.list_campaigns(named);
  ASSERT_EQ(xs.size(), 2u);
  EXPECT_EQ(xs[0].id, c);
  EXPECT_EQ(xs[1].id, a);
}

// ----- the HTTP API (no worker) -----------------------------------------------------------

using boxdem::test::get_json;
using boxdem::test::post_json;
using boxdem::test::ServerProcess;
using boxdem::test::tiny_spec;

class CampaignApiTest : public ::testing::Test {
 protected:
  TempDir dir;
  ServerProcess server{dir.path() / "data"};
  httplib::Client c = server.client();

  json submit(const std::string& name, const json& seeds) {
    return post_json(c, "/v1/campaigns",
                     {{"name", name},
                      {"base", {{"preset", "tiny"}}},
                      {"variants", {{"a", json::object()}, {"b", {{"load", {{"max_kN", 20}}}}}}},
                      {"seeds", seeds}});
  }
  json problem(const httplib::Result& res, int status) {
    EXPECT_TRUE(res);
    if (!res) return nullptr;
    EXPECT_EQ(res->status, status) << res->body;
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
    return json::parse(res->body);
  }
};

TEST_F(CampaignApiTest, ASeedInAVariantIsRefusedNamingIt) {
  const json request = {{"name", "s"},
                        {"base", {{"preset", "tiny"}}},
                        {"variants", {{"soft", {{"seed", 7}}}, {"a/b", {{"seed", 8}}}}},
                        {"seeds", {1, 2}}};
  const json p = problem(c.Post("/v1/campaigns", request.dump(), "application/json"), 422);
  ASSERT_EQ(p["errors"].size(), 2u) << p.dump();
  EXPECT_EQ(p["errors"][0]["pointer"], "/variants/a~1b/seed");
  EXPECT_EQ(p["errors"][1]["pointer"], "/variants/soft/seed");
  EXPECT_EQ(get_json(c, "/v1/campaigns")["campaigns"].size(), 0u);
  EXPECT_EQ(get_json(c, "/v1/jobs")["jobs"].size(), 0u);
}

TEST_F(CampaignApiTest, CancelIsIdempotentAndSparesABedAStandaloneJobWaitsFor) {
  const json created = submit("pads", {1, 2});
  const std::string id = created["id"];
  EXPECT_EQ(created["state"], "queued");
  EXPECT_EQ(created["counts"]["queued"], 4);
  EXPECT_EQ(created["preparations"]["queued"], 2);
  const std::string alone = post_json(c, "/v1/jobs", tiny_spec(1))["id"];

  // If-Match (issue 38): a stale ETag changes nothing (412), the one GET gives cancels.
  problem(c.Post("/v1/campaigns/" + id + "/cancel", {{"If-Match", "\"0000000000000000\""}}, "",
                 "application/json"),
          412);
  EXPECT_EQ(get_json(c, "/v1/campaigns/" + id)["state"], "queued");
  const std::string etag = c.Get("/v1/campaigns/" + id)->get_header_value("ETag");
  auto res =
      c.Post("/v1/campaigns/" + id + "/cancel", {{"If-Match", etag}}, "", "application/json");
  ASSERT_EQ(res->status, 200) << res->body;
  const json cancelled = json::parse(res->body);
  EXPECT_EQ(cancelled["state"], "cancelled");
  EXPECT_EQ(cancelled["counts"]["cancelled"], 4);
  EXPECT_EQ(cancelled["preparations"]["cancelled"], 1);  // seed 2's
  EXPECT_EQ(cancelled["preparations"]["queued"], 1);     // seed 1's: the standalone job waits
  auto again = c.Post("/v1/campaigns/" + id + "/cancel");
  ASSERT_EQ(again->status, 200);
  EXPECT_EQ(json::parse(again->body)["counts"], cancelled["counts"]);

  ASSERT_EQ(c.Post("/v1/jobs/" + alone + "/cancel")->status, 200);
  EXPECT_EQ(get_json(c, "/v1/campaigns/" + id)["preparations"]["cancelled"], 2);

  problem(c.Post("/v1/campaigns/cmp_0000000000000000/cancel"), 404);
  problem(c.Post("/v1/campaigns/nonsense/cancel"), 404);
}

TEST_F(CampaignApiTest, ListPagesLikeTheJobsList) {
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) ids.push_back(submit("l", {i})["id"]);
  const json first = get_json(c, "/v1/campaigns?limit=2");
  ASSERT_EQ(first["campaigns"].size(), 2u);
  EXPECT_EQ(first["campaigns"][0]["id"], ids[2]);
  EXPECT_EQ(first["campaigns"][1]["id"], ids[1]);
  const json& item = first["campaigns"][0];
  EXPECT_EQ(item["state"], "queued");
  EXPECT_EQ(item["variants"], json({"a", "b"}));
  EXPECT_EQ(item["seeds"], json({2}));
  EXPECT_EQ(item["counts"]["queued"], 2);
  EXPECT_EQ(item["preparations"]["queued"], 1);
  EXPECT_FALSE(item.contains("results"));
  ASSERT_TRUE(first["next_cursor"].is_string());
  const json last =
      get_json(c, "/v1/campaigns?limit=2&cursor=" + first["next_cursor"].get<std::string>());
  ASSERT_EQ(last["campaigns"].size(), 1u);
  EXPECT_EQ(last["campaigns"][0]["id"], ids[0]);
  EXPECT_TRUE(last["next_cursor"].is_null());
  EXPECT_EQ(get_json(c, "/v1/campaigns?name=none")["campaigns"].size(), 0u);

  for (const char* bad : {"/v1/campaigns?limit=0", "/v1/campaigns?limit=201",
                          "/v1/campaigns?cursor=zzz", "/v1/campaigns?colour=red"}) {
    SCOPED_TRACE(bad);
    problem(c.Get(bad), 400);
  }
  const json p = problem(c.Get("/v1/campaigns/" + ids[0] + "?include_invalid=yes"), 400);
  EXPECT_EQ(p["errors"][0]["parameter"], "include_invalid");
  EXPECT_TRUE(get_json(c, "/v1/campaigns/" + ids[0] + "?include_invalid=true")["include_invalid"]);
}

}  // namespace
