// `boxdem serve --executor slurm` end to end with real processes, the fake Slurm commands
// starting each batch script at once: jobs run as batch jobs through `boxdem worker --one` and
// the internal API; a batch job killed with SIGKILL mid-run becomes a lost attempt and a new
// one resumes from its checkpoint with the summary of an uninterrupted run; a cancel during a
// run ends the batch job; the internal API takes the worker token only.
#include <gtest/gtest.h>

#include "fake_slurm.hpp"
#include "harness.hpp"
#include "service/worker/exit_record.hpp"

namespace {

using namespace boxdem::test;

class SlurmExecutorTest : public ::testing::Test {
 protected:
  TempDir dir;
  fs::path data = dir.path() / "data";
  FakeSlurm slurm{dir.path() / "slurm", true};
  std::vector<std::string> serve_args = {"--executor",
                                         "slurm",
                                         "--slurm-poll-s",
                                         "0.2",
                                         "--remote-lease-s",
                                         "3",
                                         "--remote-checkpoint-interval-s",
                                         "0.02"};

  bool has_checkpoint(const std::string& job) const {
    std::error_code ec;
    const fs::path ckpt_dir = data / "checkpoints" / job;
    if (!fs::exists(ckpt_dir, ec)) return false;
    for (const auto& e : fs::directory_iterator(ckpt_dir, ec)) {
      if (e.path().extension() == ".ckpt") return true;
    }
    return false;
  }
  std::optional<boxdem::service::ExitRecord> exit_record(const json& job, size_t attempt) const {
    return boxdem::service::read_exit_record(
        data / "batch" / job["id"].get<std::string>() /
        (job["attempts"][attempt]["id"].get<std::string>() + ".exit.json"));
  }
};

TEST_F(SlurmExecutorTest, AKilledBatchJobIsResumedByANewAttemptWithTheSameSummary) {
  ServerProcess server(data, serve_args);
  auto c = server.client();
  json spec = tiny_spec(31);
  spec["cycles"] = 3;
  const std::string victim = post_json(c, "/v1/jobs", spec)["id"];
  ASSERT_TRUE(wait_until([&] { return has_checkpoint(victim); }, kSolverWaitS, 10))
      << "no checkpoint appeared";
  slurm.kill_all();  // the node dies: no report, no exit record
  ASSERT_NE(get_json(c, "/v1/jobs/" + victim)["state"], "succeeded")
      << "the run finished before it could be killed";

  const std::string reference = post_json(c, "/v1/jobs", spec)["id"];
  const json resumed = wait_for_job(c, victim, kSolverWaitS);
  ASSERT_EQ(resumed["state"], "succeeded") << resumed.dump(2);
  ASSERT_GE(resumed["attempts"].size(), 2u);
  EXPECT_EQ(resumed["attempts"][0]["outcome"], "lost");
  EXPECT_NE(resumed["attempts"][0]["error"].get<std::string>().find("without an exit record"),
            std::string::npos)
      << resumed["attempts"][0].dump();
  EXPECT_EQ(resumed["attempts"].back()["resumed_from"], resumed["attempts"][0]["id"]);
  // The wrapper writes its exit record after its report reached the server (the record says
  // whether it did), so the job can read as succeeded a moment before the record exists.
  const size_t last = resumed["attempts"].size() - 1;
  ASSERT_TRUE(wait_until([&] { return exit_record(resumed, last).has_value(); }, 30))
      << "no exit record from the resuming attempt";
  const auto record = exit_record(resumed, last);
  ASSERT_TRUE(record);
  EXPECT_EQ(record->outcome, "succeeded");
  EXPECT_TRUE(record->reported);
  EXPECT_FALSE(record->batch_job_id.empty());

  const json ref = wait_for_job(c, reference, kSolverWaitS);
  ASSERT_EQ(ref["state"], "succeeded");
  EXPECT_EQ(ref["attempts"].size(), 1u);
  EXPECT_EQ(get_json(c, "/v1/jobs/" + victim + "/summary")["cycles"],
            get_json(c, "/v1/jobs/" + reference + "/summary")["cycles"]);
  EXPECT_TRUE(wait_until([&] { return slurm.running() == 0; }, 30)) << "batch jobs left behind";
}

TEST_F(SlurmExecutorTest, CancelDuringARunEndsTheBatchJob) {
  ServerProcess server(data, serve_args);
  auto c = server.client();
  json spec = tiny_spec(41);
  spec["cycles"] = 50;
  const std::string id = post_json(c, "/v1/jobs", spec)["id"];
  ASSERT_TRUE(wait_until([&] { return has_checkpoint(id); }, kSolverWaitS, 20));
  auto res = c.Post("/v1/jobs/" + id + "/cancel", "", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 202);
  const json job = wait_for_job(c, id, 60);
  EXPECT_EQ(job["state"], "cancelled");
  EXPECT_TRUE(wait_until([&] { return slurm.running() == 0; }, 30)) << "the batch job lives on";
  const auto record = exit_record(job, job["attempts"].size() - 1);
  ASSERT_TRUE(record);
  EXPECT_EQ(record->outcome, "cancelled");
}

TEST_F(SlurmExecutorTest, TheInternalApiTakesTheWorkerTokenOnly) {
  ServerProcess server(data, serve_args);
  auto c = server.client();
  const std::string path = "/v1/internal/attempts/att_0123456789abcdef/heartbeat";
  auto res = c.Post(path, "{}", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  const std::string token = read_text(data / "worker.token");
  ASSERT_EQ(token.size(), 65u) << "32 random bytes in hex and a newline";
  EXPECT_EQ(fs::status(data / "worker.token").permissions() & fs::perms::group_read,
            fs::perms::none);
  httplib::Headers auth = {{"Authorization", "Bearer " + token.substr(0, 64)}};
  res = c.Post(path, auth, "{}", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body)["lease_held"], false);
  res = c.Post("/v1/internal/attempts/att_0123456789abcdef/start", auth,
               R"({"job_id": "job_0123456789abcdef", "worker_id": "wrk_0123456789abcdef"})",
               "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 409) << res->body;
  res = c.Post("/v1/internal/attempts/att_0123456789abcdef/start", auth, R"({"job_id": 5})",
               "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 422);
}

TEST(LocalExecutorServer, HasNoInternalApi) {
  TempDir dir;
  ServerProcess server(dir.path() / "data");
  auto c = server.client();
  auto res = c.Post("/v1/internal/attempts/att_0123456789abcdef/start", "{}", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
}

}  // namespace
