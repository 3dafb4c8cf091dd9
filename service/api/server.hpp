// The HTTP/JSON API (/v1) over the store: routes, request hygiene (size, encoding, content
// type, auth), validation against the embedded schemas, problem+json errors, pagination,
// idempotency keys, ETags, metrics, the internal API of remote attempts (worker token), and the
// server's background lease reaper.
#pragma once
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "service/api/front.hpp"
#include "service/api/net.hpp"
#include "service/shape_store.hpp"
#include "service/store/store.hpp"

namespace boxdem::service::api {

struct ServerConfig {
  std::string bind_address = "127.0.0.1";
  int port = 8080;  // 0: any free port (read it back from bind())
  // The address bind_address resolved to, when the caller resolved it already (to decide about
  // the token from the address that is then bound); resolved by bind() otherwise.
  std::optional<ListenAddress> listen_address;
  // Without a token, Host headers besides localhost, 127.0.0.1 and [::1] (with the port or
  // without) that the server answers; others get 421 (DNS rebinding reaches nothing).
  std::vector<std::string> allowed_hosts;
  // When set, every request but GET /v1/health needs "Authorization: Bearer <token>".
  std::optional<std::string> bearer_token;
  size_t max_body_bytes = 1 << 20;
  int http_threads = 64;  // request processing; waiting connections hold none (front.hpp)
  FrontLimits front;      // its `threads` is set from http_threads
  ShapeLimits shapes;
  // Operator-published shape folders: "FOLDER:NAME" in a spec is FOLDER's NAME.stl, imported
  // into the store at submission.
  std::map<std::string, std::filesystem::path> shape_folders;
  // Limits on what clients may queue (global: the service has one user token). A job's cost is
  // its cycles times its bed's estimated clump count (see job_cost in server.cpp).
  struct Quotas {
    int64_t max_queued_jobs = 1000;  // queued at once; 429 beyond
    double max_job_cost = 500'000;   // clump-cycles; 422 beyond
  } quotas;
  std::filesystem::path data_dir;
  // The canonical JSON that determines a spec's prepared bed (boxdem::sample_key in
  // production); may throw boxdem::SpecError for a spec the solver rejects.
  std::function<nlohmann::json(const nlohmann::json&)> sample_key;
  // The internal API through which attempts run by an external executor (Slurm batch jobs)
  // start, renew their lease and report (/v1/internal/attempts/{attempt}/...). Enabled when
  // set; those requests must carry this token, and the users' token is not accepted there.
  std::optional<std::string> worker_token;
  // Handed to each such attempt when it starts, so that the server alone sets its lease.
  struct RemoteAttempts {
    double lease_s = 60.0;
    double heartbeat_s = 2.0;
    double checkpoint_interval_s = 0.1;  // simulated seconds
    double progress_interval_s = 1.0;
  } remote_attempts;
  double reap_interval_s = 1.0;
  double idempotency_retention_s = 48 * 3600.0;  // at least the promised 24 h
  // The files of an attempt that will never be read (killed before publishing, fenced, stopped)
  // are removed this long after it ended and its batch job, if any, is gone (worker/sweeper.hpp):
  // long enough for a worker that has not yet seen its lease lost to stop writing.
  double dead_file_grace_s = 600.0;
  double sweep_interval_s = 60.0;
};

class Server {
 public:
  Server(ServerConfig config, Store& store);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds the listening socket; returns the port (useful with port 0). Throws on failure.
  int bind();
  // Serves until stop(); also runs the lease reaper.
  void run();
  // Safe from any thread; returns once the server has stopped accepting.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The estimated cost of a job (cycles x estimated clumps of its bed) from its spec and sample key.
double job_cost(const nlohmann::json& spec, const nlohmann::json& sample_key);

// A JSON document as text in one canonical form, so that equal documents compare equal as text
// (the fingerprint of an idempotent request): object keys sorted, no whitespace, strings in
// UTF-8, and a number that is an integral value written as an integer (1, 1.0 and 1e0 are one
// number, as in RFC 8785, where every number is a double); -0 is 0.
std::string canonical_json(const nlohmann::json& document);

}  // namespace boxdem::service::api
