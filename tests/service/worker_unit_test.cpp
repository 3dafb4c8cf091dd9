// The worker's control logic in-process, against a real SQLite store, with a scripted JobRunner
// test double standing in for the solver (the end-to-end tests use the real solver): error
// classification, retries, progress forwarding, and fencing after a lost lease.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>

#include "harness.hpp"
#include "service/data_dir.hpp"
#include "service/store/store.hpp"
#include "service/worker/worker.hpp"
#include "solver/core/error.hpp"

namespace {

using namespace boxdem::service;
using boxdem::RunControl;
using boxdem::RunOutcome;
using boxdem::RunProgress;
using boxdem::RunResult;
using boxdem::test::TempDir;
using nlohmann::json;

// Runs a script per call: each entry decides what the n-th box test run does.
class ScriptedRunner : public JobRunner {
 public:
  std::vector<std::function<RunResult(const std::filesystem::path&, const RunControl&)>> script;
  int calls = 0;
  RunResult run_box_test(const json&, const std::filesystem::path& out,
                         const RunControl& control) override {
    return script.at(static_cast<size_t>(calls++))(out, control);
  }
  RunResult prepare_sample(const json&, const std::filesystem::path& out,
                           const RunControl&) override {
    std::ofstream(out) << "bed";
    return {RunOutcome::kCompleted, out, {}};
  }
  json read_summary(const std::filesystem::path&) override { return json::object(); }
};

RunResult complete(const std::filesystem::path& out) {
  std::ofstream(out) << "result";
  return {RunOutcome::kCompleted, out, {{"cycles", {{{"cycle", 1}, {"x", 1.5}}}}}};
}

class WorkerUnitTest : public ::testing::Test {
 protected:
  TempDir dir;
  std::string db = (dir.path() / "w.db").string();
  Store store{Store::Options{db, 10000, 3}};
  ScriptedRunner runner;
  WorkerConfig config() {
    WorkerConfig c;
    c.data_dir = dir.path() / "data";
    c.threads = 1;
    c.lease_s = 2;
    c.heartbeat_s = 0.05;
    c.exit_when_idle = true;
    return c;
  }
  std::string submit() {
    NewJob j;
    j.spec = {{"preset", "tiny"}};
    j.sample_key = "k";
    return store.create_job(j, std::nullopt, [](const JobRecord& r) { return r.id; }).id;
  }
  // Runs a job whose solver reports `p` once, and gives the progress the job then holds.
  json progress_reaching_the_job(const RunProgress& p) {
    const std::string id = submit();
    json seen;
    runner.script = {[&](const auto& out, const RunControl& c) {
      c.on_progress(p);
      boxdem::test::wait_until(
          [&] {
            seen = store.get_job(id)->progress;
            return !seen.is_null();
          },
          5, 20);
      return complete(out);
    }};
    Worker(config(), store, runner).run();
    return seen;
  }
};

TEST_F(WorkerUnitTest, SuccessPublishesTheResultAndDropsCheckpoints) {
  const std::string id = submit();
  runner.script = {[](const auto& out, const RunControl& c) {
    std::ofstream(c.checkpoint_path) << "ckpt";
    return complete(out);
  }};
  Worker(config(), store, runner).run();
  auto job = store.get_job(id);
  EXPECT_EQ(job->state, "succeeded");
  const DataDir data(dir.path() / "data");
  EXPECT_TRUE(std::filesystem::exists(data.result_file(id, *job->result_attempt_id)));
  EXPECT_FALSE(std::filesystem::exists(data.checkpoint_dir(id)));
  EXPECT_EQ(store.get_summary(id)->second["cycles"][0]["x"], 1.5);
}

TEST_F(WorkerUnitTest, SpecAndSolverErrorsFailAtOnce) {
  const std::string a = submit();
  const std::string b = submit();
  runner.script = {[](const auto&, const RunControl&) -> RunResult {
                     throw boxdem::SpecError("/pad/layers", "too many layers for the box");
                   },
                   [](const auto&, const RunControl&) -> RunResult {
                     throw boxdem::SolverError("time step collapsed");
                   }};
  Worker(config(), store, runner).run();
  auto ja = store.get_job(a);
  EXPECT_EQ(ja->state, "failed");
  EXPECT_EQ(ja->error["type"], "spec");
  EXPECT_EQ(ja->error["pointer"], "/pad/layers");
  EXPECT_EQ(ja->attempts.size(), 1u);
  EXPECT_EQ(store.get_job(b)->error["type"], "solver");
}

TEST_F(WorkerUnitTest, InfrastructureErrorsAreRetriedWithResume) {
  const std::string id = submit();
  bool resumed = false;
  runner.script = {[](const auto&, const RunControl& c) -> RunResult {
                     std::ofstream(c.checkpoint_path) << "half way";
                     throw std::runtime_error("disk hiccup");
                   },
                   [&](const auto& out, const RunControl& c) {
                     std::ifstream in(c.checkpoint_path);
                     std::string text;
                     std::getline(in, text);
                     resumed = c.resume && text == "half way";
                     return complete(out);
                   }};
  Worker(config(), store, runner).run();
  auto job = store.get_job(id);
  EXPECT_EQ(job->state, "succeeded");
  ASSERT_EQ(job->attempts.size(), 2u);
  EXPECT_EQ(job->attempts[0].outcome, "error");
  EXPECT_EQ(job->attempts[1].resumed_from, job->attempts[0].id);
  EXPECT_TRUE(resumed);
}

TEST_F(WorkerUnitTest, ProgressReachesTheJob) {
  RunProgress p;
  p.phase = "loading";
  p.cycle = 2;
  p.cycles_total = 3;
  p.percent = 60;
  p.dt_s = 3e-7;
  p.broken_bonds = 4;
  p.bond_utilisation = 0.25;
  const json seen = progress_reaching_the_job(p);
  EXPECT_EQ(seen["phase"], "loading");
  EXPECT_EQ(seen["cycle"], 2);
  EXPECT_TRUE(seen["eta_s"].is_null());  // unknown ETA is null, not -1
  EXPECT_EQ(seen["dt_s"], 3e-7);
  EXPECT_EQ(seen["broken_bonds"], 4);
  EXPECT_EQ(seen["bond_utilisation"], 0.25);
  EXPECT_TRUE(seen["stage"].is_null());  // only a preparation has stages
  EXPECT_TRUE(seen["mean_force_ratio"].is_null());
}

TEST_F(WorkerUnitTest, APreparationsStageAndMeasuresReachTheJob) {
  RunProgress p;
  p.phase = "preparing";
  p.stage = "compact";
  p.mean_force_ratio = 2.5e-2;
  p.mean_speed_m_per_s = 4e-3;
  const json seen = progress_reaching_the_job(p);
  EXPECT_EQ(seen["phase"], "preparing");
  EXPECT_EQ(seen["stage"], "compact");
  EXPECT_EQ(seen["mean_force_ratio"], 2.5e-2);
  EXPECT_EQ(seen["mean_speed_m_per_s"], 4e-3);
}

TEST_F(WorkerUnitTest, ALostLeaseIsAbandonedWithoutWriting) {
  const std::string id = submit();
  std::string thief = new_id("att");
  runner.script = {[&](const auto& out, const RunControl& c) {
    // Another worker takes the job over (as after an expired lease) while this one runs.
    sqlite3* h = nullptr;
    sqlite3_open(db.c_str(), &h);
    sqlite3_busy_timeout(h, 5000);
    const std::string sql =
        "UPDATE jobs SET lease_attempt_id = '" + thief + "' WHERE id = '" + id + "'";
    sqlite3_exec(h, sql.c_str(), nullptr, nullptr, nullptr);
    sqlite3_close(h);
    const bool noticed = boxdem::test::wait_until([&] { return c.cancel->load(); }, 5, 10);
    EXPECT_TRUE(noticed) << "the heartbeat did not notice the lost lease";
    return complete(out);  // finishing anyway must not publish
  }};
  Worker(config(), store, runner).run();
  auto job = store.get_job(id);
  EXPECT_EQ(job->state, "running");  // still the thief's
  EXPECT_FALSE(job->result_attempt_id);
  EXPECT_TRUE(store.get_summary(id)->second.is_null());
  const DataDir data(dir.path() / "data");
  EXPECT_FALSE(std::filesystem::exists(data.result_file(id, job->attempts[0].id)));
}

}  // namespace
