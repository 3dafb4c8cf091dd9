// Crash and concurrency tests with real processes: two workers draining a queue, a worker
// killed with SIGKILL mid-run (resumed elsewhere from its checkpoint, same summary as an
// uninterrupted run), a worker stopped with SIGTERM, the server killed with SIGKILL, and a
// two-variant two-seed campaign whose statistics are recomputed here by hand.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <map>
#include <optional>
#include <set>

// Eigen before the harness: its socket headers bring <resolv.h>, whose _res macro breaks Eigen.
#include "solver/model/world.hpp"
#include "solver/run.hpp"
#include "solver/scenario/sample_file.hpp"
// (clang-format: keep this order)
#include "harness.hpp"

namespace {

using namespace boxdem::test;

struct AttemptRow {
  std::string job_id;
  std::string worker_id;
  std::string outcome;
  double started = 0;
  double ended = 0;
};

std::vector<AttemptRow> attempts_in(const fs::path& db) {
  sqlite3* h = nullptr;
  sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h,
                     "SELECT job_id, worker_id, outcome, started_at, coalesce(ended_at, 0) "
                     "FROM attempts ORDER BY started_at",
                     -1, &st, nullptr);
  std::vector<AttemptRow> out;
  while (sqlite3_step(st) == SQLITE_ROW) {
    out.push_back({reinterpret_cast<const char*>(sqlite3_column_text(st, 0)),
                   reinterpret_cast<const char*>(sqlite3_column_text(st, 1)),
                   reinterpret_cast<const char*>(sqlite3_column_text(st, 2)),
                   sqlite3_column_double(st, 3), sqlite3_column_double(st, 4)});
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

class WorkersTest : public ::testing::Test {
 protected:
  TempDir dir;
  fs::path data = dir.path() / "data";
};

TEST_F(WorkersTest, TwoWorkersDrainTwentyJobsEachRunOnce) {
  ServerProcess server(data);
  auto w1 = start_worker(data);
  auto w2 = start_worker(data);
  auto c = server.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 20; ++i) {
    json spec = tiny_spec(21);  // one shared bed: the queue, not sample preparation, is tested
    spec["name"] = "drain-" + std::to_string(i);
    ids.push_back(post_json(c, "/v1/jobs", spec)["id"]);
  }
  for (const auto& id : ids) {
    const json job = wait_for_job(c, id, kSolverWaitS);
    ASSERT_EQ(job["state"], "succeeded") << job.dump(2);
    EXPECT_EQ(job["attempt_count"], 1);
  }
  const auto attempts = attempts_in(data / "boxdem.db");
  std::map<std::string, int> per_job;
  std::set<std::string> workers;
  for (const auto& a : attempts) {
    ++per_job[a.job_id];
    workers.insert(a.worker_id);
    EXPECT_EQ(a.outcome, "succeeded");
  }
  EXPECT_EQ(per_job.size(), 21u);  // 20 box tests and their one sample
  for (const auto& [job, n] : per_job) EXPECT_EQ(n, 1) << job;
  EXPECT_EQ(workers.size(), 2u);
  // No worker ran two jobs at once either.
  for (const auto& w : workers) {
    double last_end = 0;
    for (const auto& a : attempts) {
      if (a.worker_id != w) continue;
      EXPECT_GE(a.started, last_end);
      last_end = a.ended;
    }
  }
}

TEST_F(WorkersTest, KilledWorkerIsResumedFromItsCheckpointWithTheSameSummary) {
  ServerProcess server(data);
  auto c = server.client();
  json spec = tiny_spec(31);
  spec["cycles"] = 3;
  const std::string victim = post_json(c, "/v1/jobs", spec)["id"];
  const std::vector<std::string> fast = {
      "--lease-s", "2", "--heartbeat-s", "0.2", "--checkpoint-interval-s", "0.02"};
  auto a = start_worker(data, fast);
  const fs::path ckpt_dir = data / "checkpoints" / victim;
  auto has_checkpoint = [&] {
    std::error_code ec;
    if (!fs::exists(ckpt_dir, ec)) return false;
    for (const auto& e : fs::directory_iterator(ckpt_dir, ec)) {
      if (e.path().extension() == ".ckpt") return true;
    }
    return false;
  };
  ASSERT_TRUE(wait_until(has_checkpoint, kSolverWaitS, 10)) << "no checkpoint appeared";
  a->kill(SIGKILL);
  a->wait_exit(10);
  ASSERT_NE(get_json(c, "/v1/jobs/" + victim)["state"], "succeeded")
      << "the run finished before it could be killed";

  // The reference: the same spec, never interrupted (queued behind the victim).
  const std::string reference = post_json(c, "/v1/jobs", spec)["id"];
  auto b = start_worker(data, fast);
  const json resumed = wait_for_job(c, victim, kSolverWaitS);
  ASSERT_EQ(resumed["state"], "succeeded") << resumed.dump(2);
  ASSERT_GE(resumed["attempts"].size(), 2u);
  EXPECT_EQ(resumed["attempts"][0]["outcome"], "lost");
  EXPECT_EQ(resumed["attempts"].back()["resumed_from"], resumed["attempts"][0]["id"]);
  const json ref = wait_for_job(c, reference, kSolverWaitS);
  ASSERT_EQ(ref["state"], "succeeded");
  EXPECT_EQ(ref["sample_id"], resumed["sample_id"]);
  const json s1 = get_json(c, "/v1/jobs/" + victim + "/summary");
  const json s2 = get_json(c, "/v1/jobs/" + reference + "/summary");
  EXPECT_EQ(s1["cycles"], s2["cycles"]);
}

// A worker killed while it prepares a job's bed: the next worker continues the preparation from
// its checkpoint (not from the start), and the job's summary is that of a run that never stopped.
TEST_F(WorkersTest, KilledWorkerResumesTheBedPreparationFromItsCheckpoint) {
  ServerProcess server(data);
  auto c = server.client();
  json spec = tiny_spec(43);
  // Phases of 0.3, 0.3 and 0.1 s simulated (about a second of wall time): long enough to be
  // killed in, with checkpoints every 0.02 s.
  spec["preparation"] = {{"settle", {{"max_time_s", 0.3}}},
                         {"compact", {{"max_time_s", 0.3}}},
                         {"relax", {{"max_time_s", 0.1}}}};
  const std::string job = post_json(c, "/v1/jobs", spec)["id"];
  std::string sample_job;
  const json listed = get_json(c, "/v1/jobs");
  for (const auto& j : listed["jobs"])
    if (j["kind"] == "sample") sample_job = j["id"];
  ASSERT_FALSE(sample_job.empty()) << listed.dump(2);
  const std::vector<std::string> fast = {
      "--lease-s", "2", "--heartbeat-s", "0.2", "--checkpoint-interval-s", "0.02"};
  auto a = start_worker(data, fast);
  const fs::path ckpt_dir = data / "checkpoints" / sample_job;
  // Killed once a checkpoint has been rewritten twice: within the settling at the earliest.
  std::optional<fs::file_time_type> last;
  int rewrites = 0;
  const auto rewritten_twice = [&] {
    std::error_code ec;
    if (!fs::exists(ckpt_dir, ec)) return false;
    for (const auto& e : fs::directory_iterator(ckpt_dir, ec)) {
      if (e.path().extension() != ".ckpt") continue;
      const auto t = fs::last_write_time(e.path(), ec);
      if (ec) continue;
      if (last && t != *last) ++rewrites;
      last = t;
    }
    return rewrites >= 2;
  };
  // Without preparation checkpoints the bed would be made without any: stop waiting then.
  int polls = 0;
  const auto prepared_or_rewritten = [&] {
    return rewritten_twice() ||
           (++polls % 50 == 0 && get_json(c, "/v1/jobs/" + sample_job)["state"] == "succeeded");
  };
  ASSERT_TRUE(wait_until(prepared_or_rewritten, kSolverWaitS, 5)) << "no preparation checkpoint";
  a->kill(SIGKILL);
  a->wait_exit(10);
  ASSERT_NE(get_json(c, "/v1/jobs/" + sample_job)["state"], "succeeded")
      << "the preparation finished before it could be killed";

  auto b = start_worker(data, fast);
  const json done = wait_for_job(c, job, kSolverWaitS);
  ASSERT_EQ(done["state"], "succeeded") << done.dump(2);
  const json prepared = get_json(c, "/v1/jobs/" + sample_job);
  ASSERT_EQ(prepared["state"], "succeeded");
  ASSERT_GE(prepared["attempts"].size(), 2u);
  EXPECT_EQ(prepared["attempts"][0]["outcome"], "lost");
  EXPECT_EQ(prepared["attempts"].back()["resumed_from"], prepared["attempts"][0]["id"]);
  // The bed itself says it was made in two segments: the preparation read the checkpoint, rather
  // than being handed it and starting over.
  const fs::path sample = data / "samples" / done["sample_id"].get<std::string>() /
                          (prepared["attempts"].back()["id"].get<std::string>() + ".bed");
  {
    boxdem::World w;
    const boxdem::scenario::LoadedBed made = boxdem::scenario::load_bed(sample, w);
    EXPECT_EQ(made.stats.segments, 2);
  }

  // The reference, in this process: the same spec prepared and run without a stop.
  const fs::path bed = dir.path() / "ref_bed.h5", out = dir.path() / "ref.h5";
  boxdem::RunControl rc;
  rc.threads = 1;
  ASSERT_EQ(boxdem::prepare_sample(spec, bed, rc).outcome, boxdem::RunOutcome::kCompleted);
  rc.sample_file = bed;
  const boxdem::RunResult ref = boxdem::run_box_test(spec, out, rc);
  ASSERT_EQ(ref.outcome, boxdem::RunOutcome::kCompleted);
  EXPECT_EQ(get_json(c, "/v1/jobs/" + job + "/summary")["cycles"], ref.summary["cycles"]);
}

TEST_F(WorkersTest, SigtermCheckpointsReleasesAndExits) {
  ServerProcess server(data);
  auto c = server.client();
  json spec = tiny_spec(41);
  spec["cycles"] = 50;
  const std::string id = post_json(c, "/v1/jobs", spec)["id"];
  auto a = start_worker(data, {"--heartbeat-s", "0.2"});
  ASSERT_TRUE(wait_until([&] { return get_json(c, "/v1/jobs/" + id)["state"] == "running"; },
                         kSolverWaitS, 50));
  a->kill(SIGTERM);
  auto status = a->wait_exit(30);
  ASSERT_TRUE(status) << "worker did not exit on SIGTERM";
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
  const json job = get_json(c, "/v1/jobs/" + id);
  EXPECT_EQ(job["state"], "queued");
  EXPECT_EQ(job["attempts"].back()["outcome"], "stopped");
  c.Post("/v1/jobs/" + id + "/cancel");
  EXPECT_EQ(get_json(c, "/v1/jobs/" + id)["state"], "cancelled");
}

TEST_F(WorkersTest, KilledServerKeepsEveryAcknowledgedJob) {
  std::vector<std::string> ids;
  std::string campaign;
  {
    ServerProcess server(data);
    auto c = server.client();
    for (int i = 0; i < 10; ++i) ids.push_back(post_json(c, "/v1/jobs", tiny_spec(i))["id"]);
    campaign = post_json(c, "/v1/campaigns",
                         {{"name", "k"},
                          {"base", tiny_spec()},
                          {"variants", {{"a", json::object()}}},
                          {"seeds", {1}}})["id"];
    server.process().kill(SIGKILL);
    server.process().wait_exit(10);
  }
  ServerProcess again(data);
  auto c = again.client();
  for (const auto& id : ids) EXPECT_EQ(get_json(c, "/v1/jobs/" + id)["state"], "queued");
  int box_tests = 0;
  const json restored = get_json(c, "/v1/campaigns/" + campaign);
  for (const auto& j : restored["jobs"]) {
    box_tests += j["kind"] == "box_test" ? 1 : 0;
  }
  EXPECT_EQ(box_tests, 1);
}

TEST_F(WorkersTest, TwoVariantTwoSeedCampaignAveragesLikeByHand) {
  ServerProcess server(data);
  auto w1 = start_worker(data);
  auto w2 = start_worker(data);
  auto c = server.client();
  const json request = {
      {"name", "pads"},
      {"base", {{"preset", "tiny"}}},
      // Two variants that differ in the box test, not the bed. (A pad variant is the paper's case
      // but with `tiny` a soft pad's seating currently takes about an hour.)
      {"variants", {{"no-pad", {{"pad", "none"}}}, {"low-load", {{"load", {{"max_kN", 20}}}}}}},
      {"seeds", {1, 2}}};
  const json created = post_json(c, "/v1/campaigns", request);
  const std::string id = created["id"];
  json campaign;
  ASSERT_TRUE(wait_until(
      [&] {
        campaign = get_json(c, "/v1/campaigns/" + id);
        const std::string s = campaign["state"];
        return s != "queued" && s != "running";
      },
      kSolverWaitS, 200));
  ASSERT_EQ(campaign["state"], "succeeded") << campaign.dump(2);

  // Both variants of a seed started from the same sample; different seeds did not.
  std::map<int64_t, std::set<std::string>> samples_by_seed;
  std::map<std::string, std::vector<json>> summaries;
  int box_tests = 0;
  for (const auto& j : campaign["jobs"]) {
    if (j["kind"] != "box_test") continue;
    ++box_tests;
    samples_by_seed[j["seed"].get<int64_t>()].insert(j["sample_id"].get<std::string>());
    const json job = get_json(c, "/v1/jobs/" + j["id"].get<std::string>());
    EXPECT_EQ(job["spec"]["seed"], j["seed"]);
    summaries[j["variant"]].push_back(
        get_json(c, "/v1/jobs/" + j["id"].get<std::string>() + "/summary"));
  }
  EXPECT_EQ(box_tests, 4);
  ASSERT_EQ(samples_by_seed.size(), 2u);
  EXPECT_EQ(samples_by_seed[1].size(), 1u);
  EXPECT_EQ(samples_by_seed[2].size(), 1u);
  EXPECT_NE(*samples_by_seed[1].begin(), *samples_by_seed[2].begin());

  // Mean, sample standard deviation (n - 1) and n, per variant, cycle and quantity.
  int checked = 0;
  for (const auto& [variant, sums] : summaries) {
    ASSERT_EQ(sums.size(), 2u);
    const json& results = campaign["results"][variant]["cycles"];
    const json& rows0 = sums[0]["cycles"];
    ASSERT_EQ(results.size(), rows0.size());
    for (size_t k = 0; k < rows0.size(); ++k) {
      for (const auto& [name, v0] : rows0[k].items()) {
        if (name == "cycle" || !v0.is_number()) continue;
        const double x0 = v0.get<double>();
        const double x1 = sums[1]["cycles"][k][name].get<double>();
        const double mean = (x0 + x1) / 2;
        const double sd = std::sqrt(((x0 - mean) * (x0 - mean) + (x1 - mean) * (x1 - mean)) / 1);
        const json& agg = results[k][name];
        const double tol = 1e-12 * std::max(1.0, std::fabs(mean));
        EXPECT_NEAR(agg["mean"].get<double>(), mean, tol) << variant << " " << name;
        EXPECT_NEAR(agg["std"].get<double>(), sd, 1e-12 * std::max(1.0, sd)) << name;
        EXPECT_EQ(agg["n"], 2);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 0);
}

}  // namespace
