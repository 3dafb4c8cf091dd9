// `boxdem serve` (the HTTP job service) and `boxdem worker` (runs queued jobs): their options,
// signal handling and wiring of the store, the API server, the worker and the real solver.
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "service/api/server.hpp"
#include "service/cli/commands.hpp"
#include "service/cli/log.hpp"
#include "service/data_dir.hpp"
#include "service/executor/executor.hpp"
#include "service/store/store.hpp"
#include "service/worker/attempt.hpp"
#include "service/worker/job_runner.hpp"
#include "service/worker/remote.hpp"
#include "service/worker/worker.hpp"
#include "solver/run.hpp"

namespace boxdem::cli {
namespace {

// The process's only mutable global: a signal handler can safely touch nothing but a lock-free
// atomic, and the server's watcher and the worker's loop poll it.
std::atomic<bool> g_shutdown_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_shutdown_signal(int) {
  g_shutdown_requested.store(true);
}

void install_signal_handlers() {
  struct sigaction sa = {};
  sa.sa_handler = on_shutdown_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a client hanging up must not kill the server
}

int usage_error(const std::string& command, const std::string& message) {
  Log("boxdem " + command).error(message);
  return 2;
}

// The first line of a token file, without trailing white space; nullopt if unreadable or empty.
// A token others can read is no secret: say so (it still works, so that a shared test setup
// keeps running), naming the fix.
void warn_if_readable_by_others(const std::string& path) {
  std::error_code ec;
  const auto perms = std::filesystem::status(path, ec).permissions();
  if (ec || (perms & std::filesystem::perms::others_read) == std::filesystem::perms::none) return;
  std::cerr << "boxdem: warning: the token file " << path
            << " is readable by every user of this machine; chmod 600 it\n";
}

std::optional<std::string> read_token(const std::string& path) {
  warn_if_readable_by_others(path);
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string token = ss.str();
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) {
    token.pop_back();
  }
  if (!in || token.empty()) return std::nullopt;
  return token;
}

// The worker token of the Slurm executor: read from `path`, or made (32 random bytes in hex)
// and written there readable by its owner only, when the file does not exist yet.
std::optional<std::string> worker_token(const std::filesystem::path& path) {
  if (std::filesystem::exists(path)) return read_token(path.string());
  std::ifstream random("/dev/urandom", std::ios::binary);
  unsigned char bytes[32] = {};
  random.read(reinterpret_cast<char*>(bytes), sizeof bytes);
  if (!random) return std::nullopt;
  std::string token;
  for (unsigned char b : bytes) {
    const char* hex = "0123456789abcdef";
    token += hex[b >> 4];
    token += hex[b & 15];
  }
  std::filesystem::create_directories(path.parent_path());
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return std::nullopt;
  const std::string line = token + "\n";
  const bool ok = write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  close(fd);
  if (!ok) return std::nullopt;
  return token;
}

// "a,b,c" -> {"a", "b", "c"}, empty items dropped.
std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

// The front holds a descriptor for each waiting client (thousands under a flood of slow ones);
// the default soft limit of 1024 would stop accepting long before the front's own cap.
void raise_descriptor_limit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) == 0 && r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    setrlimit(RLIMIT_NOFILE, &r);
  }
}

std::vector<std::string> split_words(const std::string& text) {
  std::vector<std::string> words;
  std::istringstream in(text);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

// Polls the executor until `finished`; an error in one round (squeue down, database busy) is
// logged and the next round tries again.
void run_executor(service::Executor& executor, double poll_s, const std::atomic<bool>& finished) {
  while (!finished) {
    try {
      executor.poll();
    } catch (const std::exception& e) {
      Log("boxdem serve").warning("executor: ", e.what());
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(poll_s);
    while (!finished && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

// `boxdem worker --one JOB --attempt A --server URL --token-file F --data DIR`: one dispatched
// attempt, reported through the server's internal API (the Slurm batch script's command).
int worker_one(service::RemoteAttemptConfig config, const std::string& token_file) {
  if (!service::is_valid_id(config.job_id, "job") ||
      !service::is_valid_id(config.attempt_id, "att")) {
    return usage_error("worker", "--one needs a job id and --attempt an attempt id");
  }
  if (config.server_url.empty()) return usage_error("worker", "--one needs --server URL");
  const auto token = read_token(token_file);
  if (!token) return usage_error("worker", "--one needs a readable --token-file");
  config.token = *token;
  config.shutdown = &g_shutdown_requested;
  install_signal_handlers();
  auto runner = service::make_solver_runner();
  return service::run_remote_attempt(config, *runner);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

class ServeCommand : public Command {
 public:
  explicit ServeCommand(CLI::App& app) : Command(app) {
    app.footer(
        "Prints \"boxdem serve: listening on http://ADDR:PORT\" once bound; SIGTERM or Ctrl-C\n"
        "stops it. A --bind that is not loopback requires --token-file. See service/README.md.");
    args_.integer("--port", config.port, 0, 65535, "TCP port; 0: any free port");
    args_.text("--data", data_dir, "the data folder (jobs, results, beds, shapes)", data_dir);
    args_.text("--db", db, "the SQLite database", "DATA/boxdem.db");
    args_.text("--bind", config.bind_address, "the address to listen on", config.bind_address);
    args_.text("--token-file", token_file,
               "a file whose first line is the bearer token every request but /v1/health needs");
    args_.integer("--http-threads", config.http_threads, 1, 1024, "request-processing threads");
    args_.integer("--max-body-bytes", config.max_body_bytes, 1024, kMaxInt,
                  "the largest request body");
    args_.text("--allow-host", allow_host,
               "Host header names answered besides localhost, comma-separated");
    args_.text("--shape-folder", shape_folder,
               "operator shape folders, NAME=DIR[,NAME=DIR...] (\"NAME:STONE\" in a spec)");
    args_.integer("--max-shape-bytes", config.shapes.max_bytes, 84, 64 << 20,
                  "the largest uploaded STL file");
    args_.integer("--max-shape-triangles", config.shapes.max_triangles, 4, kMaxInt,
                  "the most triangles of an uploaded mesh");
    args_.integer("--max-shape-store-bytes", config.shapes.max_store_bytes, 0, kMaxInt,
                  "all uploaded shapes together");
    args_.integer("--max-queued-jobs", config.quotas.max_queued_jobs, 1, kMaxInt,
                  "jobs queued at once; 429 beyond");
    args_.number("--max-job-cost", config.quotas.max_job_cost, 1, kInf,
                 "a job's largest cost in clump-cycles; 422 beyond");
    // At least 5 s: slow honest clients must still get their request in.
    args_.number("--header-timeout-s", config.front.header_timeout_s, 5, kInf,
                 "seconds to receive a request's head");
    args_.number("--body-timeout-s", config.front.body_timeout_s, 5, kInf,
                 "seconds to receive a request's body");
    args_.integer("--listen-backlog", config.front.backlog, 1, 65535, "listen(2)'s backlog");
    args_.integer("--max-waiting-connections", config.front.max_waiting_connections, 16, kMaxInt,
                  "connections held while their request arrives");
    args_.text("--executor", executor_name, "where jobs run: local (boxdem worker) or slurm",
               executor_name);
    args_.text("--advertise-url", advertise_url, "slurm: the URL batch jobs reach the server at",
               "http://HOST:PORT");
    args_.text("--worker-token-file", worker_token_file,
               "slurm: the batch jobs' token (made if missing)", "DATA/worker.token");
    args_.integer("--slurm-max-jobs", batch.max_in_flight, 1, kMaxInt,
                  "slurm: batch jobs submitted and not yet gone");
    args_.number("--slurm-poll-s", poll_s, 0.05, kInf, "slurm: seconds between squeue polls");
    args_.text("--sbatch-args", sbatch_args, "slurm: extra sbatch arguments, space-separated");
    args_.text("--batch-template", batch_template, "slurm: the batch script's template",
               "deploy/slurm/boxdem-attempt.sbatch, compiled in");
    args_.text("--boxdem-path", boxdem_path, "slurm: the boxdem binary batch jobs run",
               "this binary");
    args_.number("--remote-lease-s", config.remote_attempts.lease_s, 1, kInf,
                 "slurm: a batch job's lease");
    args_.number("--remote-checkpoint-interval-s", config.remote_attempts.checkpoint_interval_s, 0,
                 kInf, "slurm: simulated seconds between a batch job's checkpoints");
  }

  std::vector<std::string> errors() const override {
    std::vector<std::string> e = args_.errors();
    if (executor_name != "local" && executor_name != "slurm") {
      e.push_back("--executor: '" + executor_name + "' is neither local nor slurm");
    }
    return e;
  }

  int run() override;

 private:
  static constexpr long long kMaxInt = std::numeric_limits<long long>::max();
  service::api::ServerConfig config;
  service::BatchExecutorConfig batch;
  std::string data_dir = "boxdem-data", db, token_file, allow_host, shape_folder;
  std::string executor_name = "local", advertise_url, worker_token_file, sbatch_args;
  std::string batch_template, boxdem_path;
  double poll_s = 2;
};

int ServeCommand::run() {
  if (app().count("--token-file")) {
    config.bearer_token = read_token(token_file);
    if (!config.bearer_token) return usage_error("serve", "cannot read a token from --token-file");
  }
  // Decided on the address the name resolves to, which is the one bound: "127.evil.example"
  // may well resolve to 0.0.0.0.
  try {
    config.listen_address = service::api::resolve_listen_address(config.bind_address, config.port);
  } catch (const std::exception& e) {
    return usage_error("serve", e.what());
  }
  if (!config.listen_address->loopback && !config.bearer_token) {
    return usage_error("serve", "binding " + config.bind_address + " (" +
                                    config.listen_address->numeric +
                                    ", not loopback) requires --token-file with a bearer token");
  }
  config.allowed_hosts = split_list(allow_host);
  for (const auto& folder : split_list(shape_folder)) {
    const auto eq = folder.find('=');
    const std::string name = folder.substr(0, eq);
    const bool name_ok =
        !name.empty() && name.size() <= 32 &&
        name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") == std::string::npos;
    if (eq == std::string::npos || !name_ok ||
        !std::filesystem::is_directory(folder.substr(eq + 1))) {
      return usage_error(
          "serve",
          "--shape-folder takes NAME=DIR[,NAME=DIR...], NAME of 1-32 of a-z 0-9 _ -, "
          "DIR an existing directory");
    }
    config.shape_folders[name] = std::filesystem::absolute(folder.substr(eq + 1));
  }
  raise_descriptor_limit();
  const service::DataDir data(data_dir);
  config.data_dir = data.root();
  config.sample_key = [](const nlohmann::json& spec) { return boxdem::sample_key(spec); };
  config.remote_attempts.heartbeat_s = std::min(2.0, config.remote_attempts.lease_s / 5);
  if (executor_name == "slurm") {
    batch.token_file = worker_token_file.empty() ? data.root() / "worker.token"
                                                 : std::filesystem::path(worker_token_file);
    config.worker_token = worker_token(batch.token_file);
    if (!config.worker_token) {
      return usage_error("serve",
                         "cannot read or create the worker token " + batch.token_file.string());
    }
    batch.script_template = service::default_batch_template();
    if (app().count("--batch-template")) {
      std::ifstream in(batch_template);
      std::stringstream ss;
      ss << in.rdbuf();
      if (!in) return usage_error("serve", "cannot read --batch-template");
      batch.script_template = ss.str();
    }
    std::error_code ec;
    batch.boxdem_binary = boxdem_path.empty()
                              ? std::filesystem::read_symlink("/proc/self/exe", ec).string()
                              : boxdem_path;
  }
  install_signal_handlers();
  try {
    data.create();
    service::Store store({db.empty() ? data.default_db().string() : db});
    service::api::Server server(config, store);
    const int port = server.bind();
    std::cout << "boxdem serve: listening on http://" << config.bind_address << ":" << port
              << std::endl;
    std::unique_ptr<service::SlurmCommands> slurm;
    std::unique_ptr<service::Executor> executor = std::make_unique<service::LocalExecutor>();
    if (executor_name == "slurm") {
      // A wildcard bind is reached through this machine's name.
      const bool wildcard = config.bind_address == "0.0.0.0" || config.bind_address == "::";
      const std::string host = wildcard ? service::host_name() : config.bind_address;
      batch.server_url =
          advertise_url.empty() ? "http://" + host + ":" + std::to_string(port) : advertise_url;
      slurm = std::make_unique<service::SlurmCommands>(
          service::SlurmOptions{split_words(sbatch_args), 30});
      executor = std::make_unique<service::BatchExecutor>(
          batch, store, data, *slurm,
          [](const std::string& line) { Log("boxdem serve").info(line); });
      Log("boxdem serve").info("executor slurm, batch jobs reach the server at ", batch.server_url);
    }
    std::atomic<bool> finished{false};
    std::thread dispatcher([&] { run_executor(*executor, poll_s, finished); });
    std::thread watcher([&] {
      while (!finished) {
        if (g_shutdown_requested) server.stop();  // repeated: a stop before listen is lost
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
    server.run();
    finished = true;
    watcher.join();
    dispatcher.join();
  } catch (const std::exception& e) {
    Log("boxdem serve").error(e.what());
    return 1;
  }
  return 0;
}

class WorkerCommand : public Command {
 public:
  explicit WorkerCommand(CLI::App& app) : Command(app) {
    app.footer(
        "Runs queued jobs from the database until SIGTERM or Ctrl-C (the running attempt is\n"
        "checkpointed and requeued). With --one it runs one attempt dispatched by `boxdem serve\n"
        "--executor slurm` and reports it over HTTP (the batch script's command).");
    args_.text("--data", data_dir, "the data folder, shared with boxdem serve", data_dir);
    args_.text("--db", db, "the SQLite database", "DATA/boxdem.db");
    args_.threads(config.threads,
                  "the cores / live workers (--one: $SLURM_CPUS_PER_TASK, else the cores)");
    args_.number("--lease-s", config.lease_s, 0.5, kInf,
                 "a lease not renewed for this long is taken back");
    args_
        .number("--heartbeat-s", config.heartbeat_s, 0.05, kInf,
                "seconds between lease renewals; at most half of --lease-s")
        ->default_str("min(2, lease / 5)");
    args_.number("--checkpoint-interval-s", config.checkpoint_interval_s, 0, kInf,
                 "simulated seconds between checkpoints");
    args_.flag("--exit-when-idle", config.exit_when_idle, "exit once the queue is empty");
    args_.text("--one", remote.job_id, "--one: the job id of the attempt to run");
    args_.text("--attempt", remote.attempt_id, "--one: the attempt id");
    args_.text("--server", remote.server_url, "--one: the server's URL");
    args_.text("--token-file", token_file, "--one: the file holding the worker token");
  }

  std::vector<std::string> errors() const override {
    std::vector<std::string> e = args_.errors();
    if (e.empty() && !app().count("--one")) {
      const double heartbeat =
          app().count("--heartbeat-s") ? config.heartbeat_s : std::min(2.0, config.lease_s / 5);
      if (heartbeat * 2 > config.lease_s) {
        e.push_back("--heartbeat-s must be at most half of --lease-s");
      }
    }
    return e;
  }

  int run() override;

 private:
  service::WorkerConfig config;
  service::RemoteAttemptConfig remote;
  std::string data_dir = "boxdem-data", db, token_file;
};

int WorkerCommand::run() {
  if (app().count("--one")) {
    remote.data_dir = data_dir;
    remote.threads = config.threads;
    return worker_one(remote, token_file);
  }
  const service::DataDir data(data_dir);
  config.data_dir = data.root();
  if (!app().count("--heartbeat-s")) config.heartbeat_s = std::min(2.0, config.lease_s / 5);
  config.shutdown = &g_shutdown_requested;
  install_signal_handlers();
  try {
    data.create();
    service::Store store({db.empty() ? data.default_db().string() : db});
    auto runner = service::make_solver_runner();
    service::Worker worker(config, store, *runner);
    return worker.run();
  } catch (const std::exception& e) {
    Log("boxdem worker").error(e.what());
    return 1;
  }
}

}  // namespace

std::unique_ptr<Command> make_serve(CLI::App& app) {
  return std::make_unique<ServeCommand>(app);
}

std::unique_ptr<Command> make_worker(CLI::App& app) {
  return std::make_unique<WorkerCommand>(app);
}

}  // namespace boxdem::cli
