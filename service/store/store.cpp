// The SQLite job store (see store.hpp for the state machine).
#include "service/store/store.hpp"

#include <chrono>
#include <random>
#include <regex>
#include <set>

#include "service/store/sqlite.hpp"
#include "solver/spec/job_spec.hpp"

namespace boxdem::service {

using nlohmann::json;
using sqlite::Connection;
using sqlite::Query;
using sqlite::Transaction;

namespace {

// Each entry moves the schema from version i to i + 1. Append only; never edit a shipped one.
const char* const kMigrations[] = {
    R"SQL(
CREATE TABLE samples (
  id TEXT PRIMARY KEY,
  key TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('preparing', 'ready', 'failed')),
  job_id TEXT NOT NULL,
  file_attempt_id TEXT,
  created_at REAL NOT NULL
);
-- Only one live sample per bed; a failed one may be replaced by a new preparation.
CREATE UNIQUE INDEX samples_live_key ON samples(key) WHERE state != 'failed';
CREATE TABLE campaigns (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL,
  request TEXT NOT NULL,
  created_at REAL NOT NULL
);
CREATE TABLE jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('box_test', 'sample')),
  name TEXT,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelling',
                                       'cancelled')),
  spec TEXT NOT NULL,
  campaign_id TEXT REFERENCES campaigns(id),
  variant TEXT,
  seed INTEGER,
  sample_id TEXT REFERENCES samples(id),
  progress TEXT,
  error TEXT,
  attempt_count INTEGER NOT NULL DEFAULT 0,
  infra_failures INTEGER NOT NULL DEFAULT 0,
  max_infra_failures INTEGER NOT NULL,
  lease_attempt_id TEXT,
  lease_worker_id TEXT,
  lease_expires_at REAL,
  result_attempt_id TEXT,
  summary TEXT,
  created_at REAL NOT NULL,
  updated_at REAL NOT NULL,
  started_at REAL,
  finished_at REAL
);
CREATE INDEX jobs_state ON jobs(state, seq);
CREATE INDEX jobs_campaign ON jobs(campaign_id, seq);
CREATE INDEX jobs_name ON jobs(name, seq);
CREATE INDEX jobs_sample ON jobs(sample_id, state);
CREATE UNIQUE INDEX jobs_lease ON jobs(lease_attempt_id);
CREATE TABLE attempts (
  id TEXT PRIMARY KEY,
  job_id TEXT NOT NULL REFERENCES jobs(id),
  number INTEGER NOT NULL,
  worker_id TEXT NOT NULL,
  outcome TEXT NOT NULL,
  resumed_from TEXT,
  error TEXT,
  started_at REAL NOT NULL,
  ended_at REAL
);
CREATE INDEX attempts_job ON attempts(job_id, number);
CREATE TABLE idempotency_keys (
  scope TEXT NOT NULL,
  key TEXT NOT NULL,
  fingerprint TEXT NOT NULL,
  status INTEGER NOT NULL,
  response TEXT NOT NULL,
  resource_id TEXT NOT NULL,
  created_at REAL NOT NULL,
  PRIMARY KEY (scope, key)
);
CREATE INDEX idempotency_age ON idempotency_keys(created_at);
CREATE TABLE workers (
  id TEXT PRIMARY KEY,
  host TEXT NOT NULL,
  pid INTEGER NOT NULL,
  started_at REAL NOT NULL,
  last_seen REAL NOT NULL
);
)SQL",
    // 2: attempts handed to an external executor (Slurm). A dispatch reserves an attempt id for
    // a queued job before the backend job exists; the job keeps pointing at it
    // (dispatch_attempt_id) until it ends, so that no second dispatch or local worker takes it.
    // A dispatch row lives until the backend job is known to be gone.
    R"SQL(
ALTER TABLE jobs ADD COLUMN dispatch_attempt_id TEXT;
CREATE UNIQUE INDEX jobs_dispatch ON jobs(dispatch_attempt_id);
CREATE TABLE dispatches (
  attempt_id TEXT PRIMARY KEY,
  job_id TEXT NOT NULL REFERENCES jobs(id),
  executor TEXT NOT NULL,
  external_id TEXT,
  reserved_at REAL NOT NULL,
  ended_at REAL,
  note TEXT
);
CREATE INDEX dispatches_live ON dispatches(executor, ended_at);
)SQL",
};

constexpr const char* kJobColumns =
    "id, seq, kind, name, state, spec, campaign_id, variant, seed, sample_id, progress, error, "
    "attempt_count, infra_failures, result_attempt_id, created_at, updated_at, started_at, "
    "finished_at";

std::optional<double> opt_real(const Query& q, int col) {
  if (q.is_null(col)) return std::nullopt;
  return q.real(col);
}

json parse_or_null(const std::optional<std::string>& text) {
  if (!text) return nullptr;
  return json::parse(*text);
}

JobRecord read_job(const Query& q) {
  JobRecord j;
  j.id = q.text(0);
  j.seq = q.integer(1);
  j.kind = q.text(2);
  j.name = q.opt_text(3);
  j.state = q.text(4);
  j.spec = json::parse(q.text(5));
  j.campaign_id = q.opt_text(6);
  j.variant = q.opt_text(7);
  if (!q.is_null(8)) j.seed = q.integer(8);
  j.sample_id = q.opt_text(9);
  j.progress = parse_or_null(q.opt_text(10));
  j.error = parse_or_null(q.opt_text(11));
  j.attempt_count = static_cast<int>(q.integer(12));
  j.infra_failures = static_cast<int>(q.integer(13));
  j.result_attempt_id = q.opt_text(14);
  j.created_at_s = q.real(15);
  j.updated_at_s = q.real(16);
  j.started_at_s = opt_real(q, 17);
  j.finished_at_s = opt_real(q, 18);
  return j;
}

std::optional<JobRecord> load_job(Connection& c, const std::string& id) {
  Query q(c.prepare(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?"));
  q.bind(id);
  if (!q.step()) return std::nullopt;
  return read_job(q);
}

std::vector<AttemptRecord> load_attempts(Connection& c, const std::string& job_id) {
  Query q(
      c.prepare("SELECT id, number, worker_id, outcome, resumed_from, error, started_at, ended_at "
                "FROM attempts WHERE job_id = ? ORDER BY number"));
  q.bind(job_id);
  std::vector<AttemptRecord> out;
  while (q.step()) {
    AttemptRecord a;
    a.id = q.text(0);
    a.number = static_cast<int>(q.integer(1));
    a.worker_id = q.text(2);
    a.outcome = q.text(3);
    a.resumed_from = q.opt_text(4);
    a.error = q.opt_text(5);
    a.started_at_s = q.real(6);
    a.ended_at_s = opt_real(q, 7);
    out.push_back(std::move(a));
  }
  return out;
}

void end_attempt(Connection& c, const std::string& attempt_id, const std::string& outcome,
                 const std::optional<std::string>& error, double now) {
  Query q(c.prepare("UPDATE attempts SET outcome = ?, error = ?, ended_at = ? WHERE id = ?"));
  q.bind(outcome).bind(error).bind(now).bind(attempt_id).run();
}

// Moves a job to a terminal or queued state and drops its lease. The caller's transaction
// makes the move and its consequences one unit.
void set_state(Connection& c, const std::string& job_id, const std::string& state,
               const std::optional<std::string>& error_json, double now) {
  const bool terminal = state != "queued";
  Query q(
      c.prepare("UPDATE jobs SET state = ?, error = coalesce(?, error), lease_attempt_id = NULL, "
                "lease_worker_id = NULL, lease_expires_at = NULL, dispatch_attempt_id = NULL, "
                "updated_at = ?, "
                "finished_at = CASE WHEN ? THEN ? ELSE finished_at END WHERE id = ?"));
  q.bind(state).bind(error_json).bind(now).bind(terminal ? 1 : 0).bind(now).bind(job_id).run();
}

// A sample that will never be ready takes its waiting box tests with it.
void fail_sample(Connection& c, const std::string& sample_id, const std::string& why, double now) {
  {
    Query q(c.prepare("UPDATE samples SET state = 'failed' WHERE id = ? AND state != 'ready'"));
    q.bind(sample_id).run();
  }
  const std::string error =
      json{{"type", "sample"}, {"message", "sample " + sample_id + " " + why}}.dump();
  Query q(
      c.prepare("UPDATE jobs SET state = 'failed', error = ?, updated_at = ?, finished_at = ?, "
                "dispatch_attempt_id = NULL "
                "WHERE sample_id = ? AND kind = 'box_test' AND state = 'queued'"));
  q.bind(error).bind(now).bind(now).bind(sample_id).run();
}

// After a job reaches `state`, the consequences for the sample it prepares, if it is one.
void after_terminal(Connection& c, const std::string& job_id, const std::string& state,
                    double now) {
  Query q(c.prepare("SELECT kind, sample_id FROM jobs WHERE id = ?"));
  q.bind(job_id);
  if (!q.step() || q.text(0) != "sample" || q.is_null(1)) return;
  const std::string sample_id = q.text(1);
  if (state == "failed") fail_sample(c, sample_id, "could not be prepared", now);
  if (state == "cancelled") fail_sample(c, sample_id, "preparation was cancelled", now);
}

struct LeasedJob {
  std::string job_id;
  std::string state;
  int infra_failures = 0;
  int max_infra_failures = 0;
};

std::optional<LeasedJob> leased_job(Connection& c, const std::string& attempt_id) {
  Query q(
      c.prepare("SELECT id, state, infra_failures, max_infra_failures FROM jobs "
                "WHERE lease_attempt_id = ? AND state IN ('running', 'cancelling')"));
  q.bind(attempt_id);
  if (!q.step()) return std::nullopt;
  return LeasedJob{q.text(0), q.text(1), static_cast<int>(q.integer(2)),
                   static_cast<int>(q.integer(3))};
}

// An attempt ended without finishing (lost lease, crash): count it, requeue or give up.
void infrastructure_failure(Connection& c, const LeasedJob& job, const std::string& attempt_id,
                            const std::string& outcome, const std::string& message, double now) {
  end_attempt(c, attempt_id, outcome, message, now);
  if (job.state == "cancelling") {
    set_state(c, job.job_id, "cancelled", std::nullopt, now);
    after_terminal(c, job.job_id, "cancelled", now);
    return;
  }
  const int failures = job.infra_failures + 1;
  {
    Query q(c.prepare("UPDATE jobs SET infra_failures = ? WHERE id = ?"));
    q.bind(failures).bind(job.job_id).run();
  }
  if (failures >= job.max_infra_failures) {
    const std::string error = json{
        {"type", "infrastructure"},
        {"message", "gave up after " + std::to_string(failures) + " failed attempts; last: " +
                        message}}.dump();
    set_state(c, job.job_id, "failed", error, now);
    after_terminal(c, job.job_id, "failed", now);
  } else {
    set_state(c, job.job_id, "queued", std::nullopt, now);
  }
}

// Finds the live sample for `key`, or creates it with the job that prepares it.
std::string find_or_create_sample(Connection& c, const NewJob& job,
                                  const std::optional<std::string>& campaign_id, int max_failures,
                                  double now) {
  {
    Query q(c.prepare("SELECT id FROM samples WHERE key = ? AND state != 'failed'"));
    q.bind(job.sample_key);
    if (q.step()) return q.text(0);
  }
  const std::string sample_id = new_id("smp");
  const std::string job_id = new_id("job");
  {
    Query q(c.prepare(
        "INSERT INTO samples (id, key, state, job_id, created_at) VALUES (?, ?, 'preparing', ?, "
        "?)"));
    q.bind(sample_id).bind(job.sample_key).bind(job_id).bind(now).run();
  }
  json spec = job.spec;
  spec.erase("sample");
  Query q(
      c.prepare("INSERT INTO jobs (id, kind, name, state, spec, campaign_id, seed, sample_id, "
                "max_infra_failures, created_at, updated_at) "
                "VALUES (?, 'sample', ?, 'queued', ?, ?, ?, ?, ?, ?, ?)"));
  q.bind(job_id).bind("sample preparation").bind(spec.dump()).bind(campaign_id);
  if (job.seed) {
    q.bind(*job.seed);
  } else {
    q.bind_null();
  }
  q.bind(sample_id).bind(max_failures).bind(now).bind(now).run();
  return sample_id;
}

// Names the first setting in which a sample's key differs from the job's (key pointers: the
// bed's settings are under /bed).
std::string sample_mismatch(const std::string& stored_key, const NewJob& job) {
  std::string detail = "was prepared for another bed";
  try {
    if (const auto d = json_difference(json::parse(stored_key), json::parse(job.sample_key))) {
      detail += ": its " + d->pointers.front() + " is " + (d->have.empty() ? "unset" : d->have) +
                ", this spec's " + (d->want.empty() ? "unset" : d->want) + " (" +
                std::to_string(d->pointers.size()) + " settings differ)";
    }
  } catch (const json::exception&) {
    // Keys that are not JSON (a test's stand-in) are only told apart.
  }
  return detail;
}

std::string insert_box_test(Connection& c, const NewJob& job,
                            const std::optional<std::string>& campaign_id, int max_failures,
                            double now) {
  std::string sample_id;
  if (job.sample_id) {
    Query q(c.prepare("SELECT id, key FROM samples WHERE id = ? AND state != 'failed'"));
    q.bind(*job.sample_id);
    if (!q.step()) throw UnknownSampleError("names no usable sample");
    // A job on another bed's sample would record its own seed and preparation beside stones
    // that came from others; the runner refuses it too, but only once a worker has it.
    if (q.text(1) != job.sample_key) throw UnknownSampleError(sample_mismatch(q.text(1), job));
    sample_id = *job.sample_id;
  } else {
    sample_id = find_or_create_sample(c, job, campaign_id, max_failures, now);
  }
  const std::string id = new_id("job");
  Query q(c.prepare(
      "INSERT INTO jobs (id, kind, name, state, spec, campaign_id, variant, seed, sample_id, "
      "max_infra_failures, created_at, updated_at) "
      "VALUES (?, 'box_test', ?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?)"));
  q.bind(id).bind(job.name).bind(job.spec.dump()).bind(campaign_id).bind(job.variant);
  if (job.seed) {
    q.bind(*job.seed);
  } else {
    q.bind_null();
  }
  q.bind(sample_id).bind(max_failures).bind(now).bind(now).run();
  return id;
}

std::optional<StoredResponse> lookup_key(Connection& c, const IdempotencyKey& key) {
  Query q(
      c.prepare("SELECT fingerprint, status, response, resource_id FROM idempotency_keys "
                "WHERE scope = ? AND key = ?"));
  q.bind(key.scope).bind(key.key);
  if (!q.step()) return std::nullopt;
  StoredResponse r;
  const std::string stored = q.text(0);
  r.same_body = stored == key.fingerprint ||
                (!key.legacy_fingerprint.empty() && stored == key.legacy_fingerprint);
  r.status = static_cast<int>(q.integer(1));
  r.body = q.text(2);
  r.resource_id = q.text(3);
  return r;
}

void store_key(Connection& c, const IdempotencyKey& key, int status, const std::string& body,
               const std::string& resource_id, double now) {
  Query q(c.prepare(
      "INSERT INTO idempotency_keys (scope, key, fingerprint, status, response, resource_id, "
      "created_at) VALUES (?, ?, ?, ?, ?, ?, ?)"));
  q.bind(key.scope).bind(key.key).bind(key.fingerprint).bind(status).bind(body).bind(resource_id);
  q.bind(now).run();
}

// A campaign with its box tests and the preparations of the beds they use, whichever submission
// created those (a bed may be shared with other campaigns and standalone jobs).
std::optional<CampaignRecord> load_campaign(Connection& c, const std::string& id,
                                            bool with_summaries) {
  CampaignRecord r;
  {
    Query q(c.prepare("SELECT id, name, request, created_at, seq FROM campaigns WHERE id = ?"));
    q.bind(id);
    if (!q.step()) return std::nullopt;
    r.id = q.text(0);
    r.name = q.text(1);
    r.request = json::parse(q.text(2));
    r.created_at_s = q.real(3);
    r.seq = q.integer(4);
  }
  Query q(c.prepare(std::string("SELECT ") + kJobColumns +
                    ", CASE WHEN ?2 THEN summary END FROM jobs WHERE campaign_id = ?1 OR "
                    "(kind = 'sample' AND sample_id IN (SELECT sample_id FROM jobs "
                    "WHERE campaign_id = ?1 AND kind = 'box_test')) ORDER BY seq"));
  q.bind(id).bind(with_summaries ? 1 : 0);
  while (q.step()) {
    r.jobs.push_back(read_job(q));
    r.job_summaries.push_back(parse_or_null(q.opt_text(19)));
  }
  return r;
}

// Cancels one job as POST /v1/jobs/{id}/cancel does: a queued job at once, a running one by
// request to its worker.
CancelOutcome cancel_one(Connection& c, const std::string& id, const std::string& state,
                         double now) {
  if (state == "queued") {
    set_state(c, id, "cancelled", std::nullopt, now);
    after_terminal(c, id, "cancelled", now);
    return CancelOutcome::kCancelled;
  }
  if (state == "running") {
    Query q(c.prepare("UPDATE jobs SET state = 'cancelling', updated_at = ? WHERE id = ?"));
    q.bind(now).bind(id).run();
    return CancelOutcome::kCancelling;
  }
  return state == "cancelling" ? CancelOutcome::kAlreadyCancelling : CancelOutcome::kFinished;
}

// A bed no live box test waits for any more is not worth preparing: its preparation is
// cancelled. A running one is also marked failed at once, so that a later submission with the
// same bed prepares a fresh sample instead of attaching to a preparation that is stopping (and
// would take its new waiter down with it).
void release_unwanted_sample(Connection& c, const std::string& sample_id, double now) {
  {
    Query q(
        c.prepare("SELECT 1 FROM jobs WHERE sample_id = ? AND kind = 'box_test' "
                  "AND state IN ('queued', 'running', 'cancelling') LIMIT 1"));
    q.bind(sample_id);
    if (q.step()) return;
  }
  std::string prep_id;
  std::string prep_state;
  {
    Query q(
        c.prepare("SELECT j.id, j.state FROM samples s JOIN jobs j ON j.id = s.job_id "
                  "WHERE s.id = ? AND s.state = 'preparing'"));
    q.bind(sample_id);
    if (!q.step()) return;
    prep_id = q.text(0);
    prep_state = q.text(1);
  }
  if (cancel_one(c, prep_id, prep_state, now) == CancelOutcome::kCancelling) {
    Query q(c.prepare("UPDATE samples SET state = 'failed' WHERE id = ? AND state = 'preparing'"));
    q.bind(sample_id).run();
  }
}

// Reads the RETURNING row of a claiming UPDATE (id, kind, spec, sample_id, attempt_count).
void read_claimed(const Query& q, Claim& claim) {
  claim.job_id = q.text(0);
  claim.kind = q.text(1);
  claim.spec = json::parse(q.text(2));
  claim.sample_id = q.opt_text(3);
  claim.attempt_number = static_cast<int>(q.integer(4));
}

// Records the attempt that now holds a claimed job's lease and gathers what its runner needs:
// the earlier attempts (for a checkpoint to resume from) and whose file holds the sample.
void open_attempt(Connection& c, Claim& claim, const std::string& attempt_id,
                  const std::string& worker_id, double now) {
  claim.attempt_id = attempt_id;
  {
    Query q(c.prepare("SELECT id FROM attempts WHERE job_id = ? ORDER BY number DESC"));
    q.bind(claim.job_id);
    while (q.step()) claim.earlier_attempt_ids.push_back(q.text(0));
  }
  {
    Query q(
        c.prepare("INSERT INTO attempts (id, job_id, number, worker_id, outcome, started_at) "
                  "VALUES (?, ?, ?, ?, 'running', ?)"));
    q.bind(attempt_id).bind(claim.job_id).bind(claim.attempt_number).bind(worker_id).bind(now);
    q.run();
  }
  if (claim.kind == "box_test" && claim.sample_id) {
    Query q(c.prepare("SELECT file_attempt_id FROM samples WHERE id = ?"));
    q.bind(*claim.sample_id);
    if (q.step()) claim.sample_file_attempt_id = q.opt_text(0);
  }
  Query q(c.prepare("UPDATE workers SET last_seen = ? WHERE id = ?"));
  q.bind(now).bind(worker_id).run();
}

// Moves the oldest runnable queued job that also meets `which` (a condition on `j`; ?1 is the
// attempt id, ?5 `job_id` when given) to running under a new attempt holding its lease.
std::optional<Claim> take_job(Connection& c, const std::string& which,
                              const std::string& attempt_id, const std::string& worker_id,
                              double lease_s, const std::optional<std::string>& job_id) {
  const double now = now_unix_s();
  Claim claim;
  {
    Query q(c.prepare(
        "UPDATE jobs SET state = 'running', lease_attempt_id = ?1, lease_worker_id = ?2, "
        "lease_expires_at = ?3, attempt_count = attempt_count + 1, "
        "started_at = coalesce(started_at, ?4), updated_at = ?4 "
        "WHERE seq = (SELECT j.seq FROM jobs j LEFT JOIN samples s ON s.id = j.sample_id "
        "             WHERE j.state = 'queued' AND (j.kind = 'sample' OR s.state = 'ready') "
        "               AND " +
        which +
        "             ORDER BY j.seq LIMIT 1) "
        "RETURNING id, kind, spec, sample_id, attempt_count"));
    q.bind(attempt_id).bind(worker_id).bind(now + lease_s).bind(now);
    if (job_id) q.bind(*job_id);
    if (!q.step()) return std::nullopt;
    read_claimed(q, claim);
    q.run();
  }
  open_attempt(c, claim, attempt_id, worker_id, now);
  return claim;
}

}  // namespace

double now_unix_s() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

std::string new_id(const std::string& prefix) {
  // random_device reads the kernel's entropy pool: ids are unguessable and never collide in
  // practice, across processes, without coordination.
  std::random_device rd;
  const uint64_t v = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = prefix + "_";
  for (int shift = 60; shift >= 0; shift -= 4) out += kHex[(v >> shift) & 0xF];
  return out;
}

bool is_valid_id(const std::string& id, const std::string& prefix) {
  if (id.size() != prefix.size() + 17 || id.compare(0, prefix.size(), prefix) != 0 ||
      id[prefix.size()] != '_') {
    return false;
  }
  for (size_t i = prefix.size() + 1; i < id.size(); ++i) {
    const char ch = id[i];
    if (!((ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'))) return false;
  }
  return true;
}

// A pooled connection, returned to the pool when it goes out of scope. A connection is used by
// one thread at a time; SQLite's own locking coordinates them and other processes.
class Store::Lease {
 public:
  Lease(Store& s, std::unique_ptr<Connection> c) : store_(s), c_(std::move(c)) {}
  ~Lease() {
    if (!c_) return;
    if (!sqlite3_get_autocommit(c_->raw())) return;  // a broken connection is dropped
    std::lock_guard lock(store_.pool_mutex_);
    store_.idle_.push_back(std::move(c_));
  }
  Lease(Lease&& o) noexcept : store_(o.store_), c_(std::move(o.c_)) {}
  Connection& operator*() { return *c_; }
  Connection* operator->() { return c_.get(); }

 private:
  Store& store_;
  std::unique_ptr<Connection> c_;
};

Store::Store(Options options) : options_(std::move(options)) {
  auto c = open();
  migrate(*c);
  idle_.push_back(std::move(c));
}

Store::~Store() = default;

std::unique_ptr<Connection> Store::open() {
  return std::make_unique<Connection>(options_.db_path, options_.busy_timeout_ms);
}

Store::Lease Store::connection() {
  {
    std::lock_guard lock(pool_mutex_);
    if (!idle_.empty()) {
      auto c = std::move(idle_.back());
      idle_.pop_back();
      return Lease(*this, std::move(c));
    }
  }
  return Lease(*this, open());
}

void Store::migrate(Connection& c) {
  // EXCLUSIVE: a server and workers starting together serialize here; the second one re-reads
  // user_version inside the lock and finds nothing left to do.
  Transaction tx(c, Transaction::Mode::kExclusive);
  int64_t version = 0;
  {
    Query q(c.prepare("PRAGMA user_version"));
    if (q.step()) version = q.integer(0);
  }
  const int64_t target = static_cast<int64_t>(std::size(kMigrations));
  if (version > target) {
    throw std::runtime_error("database schema version " + std::to_string(version) +
                             " is newer than this boxdem (" + std::to_string(target) + ")");
  }
  for (int64_t v = version; v < target; ++v) c.exec(kMigrations[v]);
  if (version != target) c.exec("PRAGMA user_version = " + std::to_string(target));
  tx.commit();
}

int Store::schema_version() {
  auto c = connection();
  Query q(c->prepare("PRAGMA user_version"));
  return q.step() ? static_cast<int>(q.integer(0)) : 0;
}

bool Store::ping() {
  try {
    auto c = connection();
    Query q(c->prepare("SELECT 1"));
    return q.step();
  } catch (const std::exception&) {
    return false;
  }
}

std::optional<StoredResponse> Store::find_idempotency(const IdempotencyKey& key) {
  auto c = connection();
  return lookup_key(*c, key);
}

Store::Created Store::create_job(const NewJob& job, const std::optional<IdempotencyKey>& key,
                                 const RenderJob& render) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  if (key) {
    if (auto earlier = lookup_key(*c, *key)) return {earlier->resource_id, earlier, {}};
  }
  const double now = now_unix_s();
  const std::string id = insert_box_test(*c, job, std::nullopt, options_.max_infra_failures, now);
  auto record = load_job(*c, id);
  std::string body = render(*record);
  if (key) store_key(*c, *key, 201, body, id, now);
  tx.commit();
  return {id, std::nullopt, std::move(body)};
}

Store::Created Store::create_campaign(const std::string& name, const json& request,
                                      const std::vector<NewJob>& jobs,
                                      const std::optional<IdempotencyKey>& key,
                                      const RenderCampaign& render) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  if (key) {
    if (auto earlier = lookup_key(*c, *key)) return {earlier->resource_id, earlier, {}};
  }
  const double now = now_unix_s();
  const std::string id = new_id("cmp");
  {
    Query q(
        c->prepare("INSERT INTO campaigns (id, name, request, created_at) VALUES (?, ?, ?, ?)"));
    q.bind(id).bind(name).bind(request.dump()).bind(now).run();
  }
  for (const auto& job : jobs) insert_box_test(*c, job, id, options_.max_infra_failures, now);
  std::string body = render(*load_campaign(*c, id, true));
  if (key) store_key(*c, *key, 201, body, id, now);
  tx.commit();
  return {id, std::nullopt, std::move(body)};
}

std::optional<JobRecord> Store::get_job(const std::string& id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);  // job and attempts from one snapshot
  auto job = load_job(*c, id);
  if (job) job->attempts = load_attempts(*c, id);
  return job;
}

std::vector<JobRecord> Store::list_jobs(const JobFilter& f) {
  auto c = connection();
  // One statement with optional filters (NULL disables each) keeps the SQL static and prepared.
  Query q(c->prepare(std::string("SELECT ") + kJobColumns +
                     " FROM jobs WHERE (?1 IS NULL OR state = ?1) AND (?2 IS NULL OR "
                     "campaign_id = ?2) AND (?3 IS NULL OR name = ?3) AND (?4 IS NULL OR seq < "
                     "?4) ORDER BY seq DESC LIMIT ?5"));
  q.bind(f.state).bind(f.campaign_id).bind(f.name);
  if (f.before_seq) {
    q.bind(*f.before_seq);
  } else {
    q.bind_null();
  }
  q.bind(f.limit);
  std::vector<JobRecord> out;
  while (q.step()) out.push_back(read_job(q));
  return out;
}

CancelOutcome Store::cancel_job(const std::string& id,
                                const std::function<bool(const JobRecord&)>& precondition) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  auto job = load_job(*c, id);
  if (!job) return CancelOutcome::kNotFound;
  if (precondition) {
    job->attempts = load_attempts(*c, id);  // the job as get_job gives it
    if (!precondition(*job)) return CancelOutcome::kPreconditionFailed;
  }
  const double now = now_unix_s();
  const CancelOutcome outcome = cancel_one(*c, id, job->state, now);
  if (job->kind == "box_test" && job->sample_id) release_unwanted_sample(*c, *job->sample_id, now);
  tx.commit();
  return outcome;
}

std::optional<CampaignCancel> Store::cancel_campaign(
    const std::string& id, const std::function<bool(const CampaignRecord&)>& precondition) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  {
    Query q(c->prepare("SELECT 1 FROM campaigns WHERE id = ?"));
    q.bind(id);
    if (!q.step()) return std::nullopt;
  }
  if (precondition) {
    const auto campaign = load_campaign(*c, id, true);  // as get_campaign gives it
    if (!campaign) return std::nullopt;
    if (!precondition(*campaign)) return CampaignCancel{0, 0, true};
  }
  struct Live {
    std::string id, state;
    std::optional<std::string> sample_id;
  };
  std::vector<Live> live;
  {
    Query q(
        c->prepare("SELECT id, state, sample_id FROM jobs WHERE campaign_id = ? AND "
                   "kind = 'box_test' AND state IN ('queued', 'running', 'cancelling') "
                   "ORDER BY seq"));
    q.bind(id);
    while (q.step()) live.push_back({q.text(0), q.text(1), q.opt_text(2)});
  }
  const double now = now_unix_s();
  CampaignCancel out;
  std::set<std::string> samples;
  for (const auto& job : live) {
    const CancelOutcome o = cancel_one(*c, job.id, job.state, now);
    out.cancelled += o == CancelOutcome::kCancelled ? 1 : 0;
    out.cancelling += o == CancelOutcome::kCancelled ? 0 : 1;
    if (job.sample_id) samples.insert(*job.sample_id);
  }
  // Only once every box test is cancelled can a bed be seen as unwanted.
  for (const auto& sample : samples) release_unwanted_sample(*c, sample, now);
  tx.commit();
  return out;
}

std::optional<std::pair<std::string, json>> Store::get_summary(const std::string& id) {
  auto c = connection();
  Query q(c->prepare("SELECT state, summary FROM jobs WHERE id = ?"));
  q.bind(id);
  if (!q.step()) return std::nullopt;
  return std::make_pair(q.text(0), parse_or_null(q.opt_text(1)));
}

std::optional<CampaignRecord> Store::get_campaign(const std::string& id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);
  return load_campaign(*c, id, true);
}

std::vector<CampaignRecord> Store::list_campaigns(const CampaignFilter& f) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);  // the page and its jobs from one snapshot
  std::vector<std::string> ids;
  {
    Query q(
        c->prepare("SELECT id FROM campaigns WHERE (?1 IS NULL OR name = ?1) AND "
                   "(?2 IS NULL OR seq < ?2) ORDER BY seq DESC LIMIT ?3"));
    q.bind(f.name);
    if (f.before_seq) {
      q.bind(*f.before_seq);
    } else {
      q.bind_null();
    }
    q.bind(f.limit);
    while (q.step()) ids.push_back(q.text(0));
  }
  std::vector<CampaignRecord> out;
  for (const auto& id : ids) {
    if (auto r = load_campaign(*c, id, false)) out.push_back(std::move(*r));
  }
  return out;
}

std::optional<SampleRecord> Store::get_sample(const std::string& id) {
  auto c = connection();
  Query q(c->prepare("SELECT id, state, job_id, file_attempt_id FROM samples WHERE id = ?"));
  q.bind(id);
  if (!q.step()) return std::nullopt;
  return SampleRecord{q.text(0), q.text(1), q.text(2), q.opt_text(3)};
}

int64_t Store::unfinished_box_tests() {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);
  Query q(c->prepare(
      "SELECT count(*) FROM jobs WHERE kind = 'box_test' AND state IN ('queued', 'running', "
      "'cancelling')"));
  return q.step() ? q.integer(0) : 0;
}

Metrics Store::metrics() {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);
  Metrics m;
  const double now = now_unix_s();
  {
    Query q(c->prepare("SELECT state, count(*) FROM jobs GROUP BY state"));
    while (q.step()) m.jobs_by_state.emplace_back(q.text(0), q.integer(1));
  }
  {
    Query q(c->prepare("SELECT min(created_at) FROM jobs WHERE state = 'queued'"));
    if (q.step() && !q.is_null(0)) m.oldest_queued_age_s = now - q.real(0);
  }
  {
    Query q(
        c->prepare("SELECT count(*), coalesce(sum(finished_at - started_at), 0) FROM jobs "
                   "WHERE state = 'succeeded' AND started_at IS NOT NULL"));
    if (q.step()) {
      m.finished_jobs = q.integer(0);
      m.finished_run_time_s = q.real(1);
    }
  }
  {
    Query q(c->prepare("SELECT count(*) FROM workers WHERE last_seen > ?"));
    q.bind(now - 60.0);
    if (q.step()) m.live_workers = q.integer(0);
  }
  return m;
}

int64_t Store::purge_idempotency_before(double unix_s) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  Query q(c->prepare("DELETE FROM idempotency_keys WHERE created_at < ?"));
  q.bind(unix_s).run();
  const int64_t n = c->changes();
  tx.commit();
  return n;
}

std::set<std::string> Store::attempts_with_dead_files(const std::vector<std::string>& attempt_ids,
                                                      double ended_before) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);
  std::set<std::string> dead;
  for (const auto& id : attempt_ids) {
    Query q(
        c->prepare("SELECT 1 FROM attempts a JOIN jobs j ON j.id = a.job_id "
                   "WHERE a.id = ? AND a.outcome != 'running' AND a.ended_at < ? "
                   "AND j.result_attempt_id IS NOT a.id AND j.lease_attempt_id IS NOT a.id "
                   "AND NOT EXISTS (SELECT 1 FROM samples s WHERE s.file_attempt_id = a.id) "
                   "AND NOT EXISTS (SELECT 1 FROM dispatches d WHERE d.attempt_id = a.id "
                   "                AND (d.ended_at IS NULL OR d.ended_at >= ?))"));
    q.bind(id).bind(ended_before).bind(ended_before);
    if (q.step()) dead.insert(id);
  }
  return dead;
}

void Store::register_worker(const std::string& worker_id, const std::string& host, int64_t pid) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  Query q(c->prepare(
      "INSERT INTO workers (id, host, pid, started_at, last_seen) VALUES (?, ?, ?, ?, ?) "
      "ON CONFLICT (id) DO UPDATE SET last_seen = excluded.last_seen"));
  q.bind(worker_id).bind(host).bind(pid).bind(now).bind(now).run();
  tx.commit();
}

void Store::unregister_worker(const std::string& worker_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  Query q(c->prepare("DELETE FROM workers WHERE id = ?"));
  q.bind(worker_id).run();
  tx.commit();
}

int64_t Store::live_workers_on_host(const std::string& host, double seen_within_s) {
  auto c = connection();
  Query q(c->prepare("SELECT count(*) FROM workers WHERE host = ? AND last_seen > ?"));
  q.bind(host).bind(now_unix_s() - seen_within_s);
  return q.step() ? q.integer(0) : 0;
}

int Store::reap_expired_leases() {
  auto c = connection();
  std::vector<std::pair<std::string, std::string>> expired;  // job id, attempt id
  {
    Query q(c->prepare(
        "SELECT id, lease_attempt_id FROM jobs WHERE state IN ('running', 'cancelling') AND "
        "lease_expires_at < ?"));
    q.bind(now_unix_s());
    while (q.step()) expired.emplace_back(q.text(0), q.text(1));
  }
  int reaped = 0;
  for (const auto& [job_id, attempt_id] : expired) {
    Transaction tx(*c, Transaction::Mode::kWrite);
    const double now = now_unix_s();
    // Re-read under the write lock: the holder may have renewed or finished meanwhile.
    std::string worker;
    {
      Query q(
          c->prepare("SELECT lease_worker_id FROM jobs WHERE id = ? AND lease_attempt_id = ? AND "
                     "lease_expires_at < ?"));
      q.bind(job_id).bind(attempt_id).bind(now);
      if (!q.step()) continue;
      worker = q.text(0);
    }
    auto job = leased_job(*c, attempt_id);
    if (!job) continue;
    infrastructure_failure(*c, *job, attempt_id, "lost", "lease of worker " + worker + " expired",
                           now);
    tx.commit();
    ++reaped;
  }
  return reaped;
}

std::optional<Claim> Store::claim(const std::string& worker_id, double lease_s) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  // A job reserved for an external executor (dispatch_attempt_id) is not for local workers.
  auto claim = take_job(*c, "j.dispatch_attempt_id IS NULL", new_id("att"), worker_id, lease_s,
                        std::nullopt);
  if (claim) tx.commit();
  return claim;
}

std::vector<Dispatch> Store::reserve_dispatches(const std::string& executor, int max_new) {
  std::vector<Dispatch> out;
  if (max_new <= 0) return out;
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  {
    Query q(
        c->prepare("SELECT j.id, j.kind FROM jobs j LEFT JOIN samples s ON s.id = j.sample_id "
                   "WHERE j.state = 'queued' AND j.dispatch_attempt_id IS NULL "
                   "  AND (j.kind = 'sample' OR s.state = 'ready') ORDER BY j.seq LIMIT ?"));
    q.bind(max_new);
    while (q.step()) {
      Dispatch d;
      d.attempt_id = new_id("att");
      d.job_id = q.text(0);
      d.kind = q.text(1);
      d.reserved_at_s = now;
      d.job_state = "queued";
      d.is_current = true;
      out.push_back(std::move(d));
    }
  }
  for (const auto& d : out) {
    {
      Query q(c->prepare("UPDATE jobs SET dispatch_attempt_id = ? WHERE id = ?"));
      q.bind(d.attempt_id).bind(d.job_id).run();
    }
    Query q(
        c->prepare("INSERT INTO dispatches (attempt_id, job_id, executor, reserved_at) "
                   "VALUES (?, ?, ?, ?)"));
    q.bind(d.attempt_id).bind(d.job_id).bind(executor).bind(now).run();
  }
  tx.commit();
  return out;
}

void Store::set_dispatch_external_id(const std::string& attempt_id,
                                     const std::string& external_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  Query q(c->prepare("UPDATE dispatches SET external_id = ? WHERE attempt_id = ?"));
  q.bind(external_id).bind(attempt_id).run();
  tx.commit();
}

std::vector<Dispatch> Store::live_dispatches(const std::string& executor) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kRead);
  Query q(
      c->prepare("SELECT d.attempt_id, d.job_id, j.kind, d.external_id, d.reserved_at, j.state, "
                 "       coalesce(j.dispatch_attempt_id = d.attempt_id, 0), "
                 "       coalesce(j.lease_attempt_id = d.attempt_id, 0) "
                 "FROM dispatches d JOIN jobs j ON j.id = d.job_id "
                 "WHERE d.executor = ? AND d.ended_at IS NULL ORDER BY d.reserved_at"));
  q.bind(executor);
  std::vector<Dispatch> out;
  while (q.step()) {
    Dispatch d;
    d.attempt_id = q.text(0);
    d.job_id = q.text(1);
    d.kind = q.text(2);
    d.external_id = q.opt_text(3);
    d.reserved_at_s = q.real(4);
    d.job_state = q.text(5);
    d.is_current = q.integer(6) != 0;
    d.holds_lease = q.integer(7) != 0;
    out.push_back(std::move(d));
  }
  return out;
}

void Store::end_dispatch(const std::string& attempt_id, const std::string& note,
                         bool count_failure) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  if (auto job = leased_job(*c, attempt_id)) {
    // It started and never reported its end: the backend lost it (node failure, kill).
    infrastructure_failure(*c, *job, attempt_id, "lost", note, now);
  } else {
    Query q(
        c->prepare("SELECT id, infra_failures, max_infra_failures FROM jobs "
                   "WHERE dispatch_attempt_id = ? AND state = 'queued'"));
    q.bind(attempt_id);
    if (q.step()) {
      // Never started: the job may be dispatched again; counted unless the backend never
      // accepted it, so that a node setup that always fails cannot loop for ever.
      const std::string job_id = q.text(0);
      const int failures = static_cast<int>(q.integer(1)) + (count_failure ? 1 : 0);
      const int max_failures = static_cast<int>(q.integer(2));
      q.run();
      {
        Query u(c->prepare(
            "UPDATE jobs SET dispatch_attempt_id = NULL, infra_failures = ?, updated_at = ? "
            "WHERE id = ?"));
        u.bind(failures).bind(now).bind(job_id).run();
      }
      if (count_failure && failures >= max_failures) {
        const std::string error = json{
            {"type", "infrastructure"},
            {"message", "gave up after " + std::to_string(failures) + " failed attempts; last: " +
                            note}}.dump();
        set_state(*c, job_id, "failed", error, now);
        after_terminal(*c, job_id, "failed", now);
      }
    }
  }
  Query q(c->prepare(
      "UPDATE dispatches SET ended_at = ?, note = ? WHERE attempt_id = ? AND ended_at IS NULL"));
  q.bind(now).bind(note).bind(attempt_id).run();
  tx.commit();
}

std::optional<Claim> Store::start_dispatched(const std::string& job_id,
                                             const std::string& attempt_id,
                                             const std::string& worker_id, double lease_s) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  // Only the job's current dispatch may start, once, and only while the job is runnable:
  // a cancelled, requeued or re-dispatched job refuses a late or duplicate batch job.
  auto claim = take_job(*c, "j.dispatch_attempt_id = ?1 AND j.id = ?5", attempt_id, worker_id,
                        lease_s, job_id);
  if (claim) tx.commit();
  return claim;
}

void Store::set_resumed_from(const std::string& attempt_id, const std::string& from_attempt_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  Query q(c->prepare("UPDATE attempts SET resumed_from = ? WHERE id = ?"));
  q.bind(from_attempt_id).bind(attempt_id).run();
  tx.commit();
}

HeartbeatReply Store::heartbeat(const std::string& attempt_id, double lease_s,
                                const std::optional<json>& progress) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  HeartbeatReply reply;
  std::string worker;
  {
    Query q(
        c->prepare("UPDATE jobs SET lease_expires_at = ?1, progress = coalesce(?2, progress), "
                   "updated_at = CASE WHEN ?2 IS NULL THEN updated_at ELSE ?3 END "
                   "WHERE lease_attempt_id = ?4 AND state IN ('running', 'cancelling') "
                   "RETURNING state, lease_worker_id"));
    q.bind(now + lease_s);
    if (progress) {
      q.bind(progress->dump());
    } else {
      q.bind_null();
    }
    q.bind(now).bind(attempt_id);
    if (q.step()) {
      reply.lease_held = true;
      reply.cancel_requested = q.text(0) == "cancelling";
      worker = q.text(1);
      q.run();
    }
  }
  if (!worker.empty()) {
    Query q(c->prepare("UPDATE workers SET last_seen = ? WHERE id = ?"));
    q.bind(now).bind(worker).run();
  }
  tx.commit();
  return reply;
}

PublishOutcome Store::publish_box_test(const std::string& attempt_id, const json& summary,
                                       const json& final_progress) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return PublishOutcome::kLeaseLost;
  if (job->state == "cancelling") {
    end_attempt(*c, attempt_id, "cancelled", std::nullopt, now);
    set_state(*c, job->job_id, "cancelled", std::nullopt, now);
    tx.commit();
    return PublishOutcome::kCancelled;
  }
  {
    Query q(c->prepare(
        "UPDATE jobs SET result_attempt_id = ?, summary = ?, progress = ? WHERE id = ?"));
    q.bind(attempt_id).bind(summary.dump()).bind(final_progress.dump()).bind(job->job_id).run();
  }
  end_attempt(*c, attempt_id, "succeeded", std::nullopt, now);
  set_state(*c, job->job_id, "succeeded", std::nullopt, now);
  tx.commit();
  return PublishOutcome::kPublished;
}

PublishOutcome Store::publish_sample(const std::string& attempt_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return PublishOutcome::kLeaseLost;
  if (job->state == "cancelling") {
    end_attempt(*c, attempt_id, "cancelled", std::nullopt, now);
    set_state(*c, job->job_id, "cancelled", std::nullopt, now);
    after_terminal(*c, job->job_id, "cancelled", now);
    tx.commit();
    return PublishOutcome::kCancelled;
  }
  {
    Query q(
        c->prepare("UPDATE samples SET state = 'ready', file_attempt_id = ? "
                   "WHERE id = (SELECT sample_id FROM jobs WHERE id = ?)"));
    q.bind(attempt_id).bind(job->job_id).run();
  }
  {
    Query q(c->prepare("UPDATE jobs SET result_attempt_id = ? WHERE id = ?"));
    q.bind(attempt_id).bind(job->job_id).run();
  }
  end_attempt(*c, attempt_id, "succeeded", std::nullopt, now);
  set_state(*c, job->job_id, "succeeded", std::nullopt, now);
  tx.commit();
  return PublishOutcome::kPublished;
}

void Store::release_stopped(const std::string& attempt_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return;
  end_attempt(*c, attempt_id, "stopped", std::nullopt, now);
  const std::string next = job->state == "cancelling" ? "cancelled" : "queued";
  set_state(*c, job->job_id, next, std::nullopt, now);
  after_terminal(*c, job->job_id, next, now);
  tx.commit();
}

void Store::finish_cancelled(const std::string& attempt_id) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return;
  end_attempt(*c, attempt_id, "cancelled", std::nullopt, now);
  set_state(*c, job->job_id, "cancelled", std::nullopt, now);
  after_terminal(*c, job->job_id, "cancelled", now);
  tx.commit();
}

void Store::fail_deterministic(const std::string& attempt_id, const json& error) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return;
  end_attempt(*c, attempt_id, "failed", error.value("message", std::string()), now);
  set_state(*c, job->job_id, "failed", error.dump(), now);
  after_terminal(*c, job->job_id, "failed", now);
  tx.commit();
}

void Store::fail_infrastructure(const std::string& attempt_id, const std::string& message) {
  auto c = connection();
  Transaction tx(*c, Transaction::Mode::kWrite);
  const double now = now_unix_s();
  auto job = leased_job(*c, attempt_id);
  if (!job) return;
  infrastructure_failure(*c, *job, attempt_id, "error", message, now);
  tx.commit();
}

std::optional<Store::AttemptStatus> Store::attempt_status(const std::string& attempt_id) {
  auto c = connection();
  Query q(c->prepare(
      "SELECT a.job_id, j.kind, a.outcome FROM attempts a JOIN jobs j ON j.id = a.job_id "
      "WHERE a.id = ?"));
  q.bind(attempt_id);
  if (!q.step()) return std::nullopt;
  return AttemptStatus{q.text(0), q.text(1), q.text(2)};
}

}  // namespace boxdem::service
