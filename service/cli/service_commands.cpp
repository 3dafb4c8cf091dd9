// `boxdem serve` and `boxdem worker` (see service_commands.hpp): argument parsing, signal
// handling and wiring of the store, the API server, the worker and the real solver.
#include "service/cli/service_commands.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "service/api/server.hpp"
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

struct Args {
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
};

// Parses "--name value" pairs and bare "--flag"s; returns an error message or "".
std::string parse_args(int argc, char** argv, const std::map<std::string, bool>& known, Args& out) {
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto it = known.find(a);
    if (it == known.end()) return "unknown option " + a;
    if (!it->second) {
      out.flags[a] = true;
      continue;
    }
    if (i + 1 >= argc) return a + " needs a value";
    out.values[a] = argv[++i];
  }
  return "";
}

bool parse_number(const std::string& text, double& out) {
  try {
    size_t used = 0;
    out = std::stod(text, &used);
    return used == text.size();
  } catch (const std::exception&) {
    return false;
  }
}

std::string value_or(const Args& a, const std::string& k, const std::string& d) {
  auto it = a.values.find(k);
  return it == a.values.end() ? d : it->second;
}

int usage_error(const std::string& command, const std::string& message) {
  std::cerr << "boxdem " << command << ": " << message << "\n";
  return 2;
}

// A numeric option with its lower bound.
struct NumberOption {
  const char* name;
  double* target;
  double min;
};

// Sets each given option's target; returns an error message or "".
std::string parse_numbers(Args& args, std::initializer_list<NumberOption> options) {
  for (const NumberOption& o : options) {
    if (!args.values.count(o.name)) continue;
    double number = 0;
    if (!parse_number(args.values[o.name], number) || number < o.min) {
      return std::string(o.name) + " must be a number >= " + std::to_string(o.min);
    }
    *o.target = number;
  }
  return "";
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
      std::cerr << "boxdem serve: executor: " << e.what() << std::endl;
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(poll_s);
    while (!finished && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

// `boxdem worker --one JOB --attempt A --server URL --token-file F --data DIR`: one dispatched
// attempt, reported through the server's internal API (the Slurm batch script's command).
int worker_one(Args& args) {
  service::RemoteAttemptConfig config;
  config.job_id = args.values["--one"];
  config.attempt_id = value_or(args, "--attempt", "");
  config.server_url = value_or(args, "--server", "");
  if (!service::is_valid_id(config.job_id, "job") ||
      !service::is_valid_id(config.attempt_id, "att")) {
    return usage_error("worker", "--one needs a job id and --attempt an attempt id");
  }
  if (config.server_url.empty()) return usage_error("worker", "--one needs --server URL");
  const auto token = read_token(value_or(args, "--token-file", ""));
  if (!token) return usage_error("worker", "--one needs a readable --token-file");
  config.token = *token;
  config.data_dir = value_or(args, "--data", "boxdem-data");
  double threads = 0;
  const std::string bad_number = parse_numbers(args, {{"--threads", &threads, 0}});
  if (!bad_number.empty()) return usage_error("worker", bad_number);
  config.threads = static_cast<int>(threads);
  config.shutdown = &g_shutdown_requested;
  install_signal_handlers();
  auto runner = service::make_solver_runner();
  return service::run_remote_attempt(config, *runner);
}

}  // namespace

int cmd_serve(int argc, char** argv) {
  Args args;
  const std::string err = parse_args(argc, argv,
                                     {{"--port", true},
                                      {"--data", true},
                                      {"--db", true},
                                      {"--bind", true},
                                      {"--token-file", true},
                                      {"--http-threads", true},
                                      {"--max-body-bytes", true},
                                      {"--executor", true},
                                      {"--advertise-url", true},
                                      {"--worker-token-file", true},
                                      {"--slurm-max-jobs", true},
                                      {"--slurm-poll-s", true},
                                      {"--sbatch-args", true},
                                      {"--batch-template", true},
                                      {"--boxdem-path", true},
                                      {"--remote-lease-s", true},
                                      {"--remote-checkpoint-interval-s", true},
                                      {"--allow-host", true},
                                      {"--shape-folder", true},
                                      {"--max-shape-bytes", true},
                                      {"--max-shape-triangles", true},
                                      {"--max-shape-store-bytes", true},
                                      {"--max-queued-jobs", true},
                                      {"--max-job-cost", true},
                                      {"--header-timeout-s", true},
                                      {"--body-timeout-s", true},
                                      {"--listen-backlog", true},
                                      {"--max-waiting-connections", true}},
                                     args);
  if (!err.empty()) return usage_error("serve", err);
  service::api::ServerConfig config;
  config.bind_address = value_or(args, "--bind", "127.0.0.1");
  double number = 0;
  if (!parse_number(value_or(args, "--port", "8080"), number) || number < 0 || number > 65535) {
    return usage_error("serve", "--port must be 0-65535");
  }
  config.port = static_cast<int>(number);
  if (args.values.count("--http-threads")) {
    if (!parse_number(args.values["--http-threads"], number) || number < 1 || number > 1024) {
      return usage_error("serve", "--http-threads must be 1-1024");
    }
    config.http_threads = static_cast<int>(number);
  }
  if (args.values.count("--max-body-bytes")) {
    if (!parse_number(args.values["--max-body-bytes"], number) || number < 1024) {
      return usage_error("serve", "--max-body-bytes must be at least 1024");
    }
    config.max_body_bytes = static_cast<size_t>(number);
  }
  if (args.values.count("--token-file")) {
    config.bearer_token = read_token(args.values["--token-file"]);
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
  config.allowed_hosts = split_list(value_or(args, "--allow-host", ""));
  for (const auto& folder : split_list(value_or(args, "--shape-folder", ""))) {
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
  {
    double shape_bytes = static_cast<double>(config.shapes.max_bytes);
    double shape_triangles = static_cast<double>(config.shapes.max_triangles);
    double store_bytes = static_cast<double>(config.shapes.max_store_bytes);
    double queued = static_cast<double>(config.quotas.max_queued_jobs);
    double backlog = config.front.backlog;
    double waiting = static_cast<double>(config.front.max_waiting_connections);
    const std::string bad =
        parse_numbers(args, {{"--max-shape-bytes", &shape_bytes, 84},
                             {"--max-shape-triangles", &shape_triangles, 4},
                             {"--max-shape-store-bytes", &store_bytes, 0},
                             {"--max-queued-jobs", &queued, 1},
                             {"--max-job-cost", &config.quotas.max_job_cost, 1},
                             // At least 5 s: slow honest clients must still get their request in.
                             {"--header-timeout-s", &config.front.header_timeout_s, 5},
                             {"--body-timeout-s", &config.front.body_timeout_s, 5},
                             {"--listen-backlog", &backlog, 1},
                             {"--max-waiting-connections", &waiting, 16}});
    if (!bad.empty()) return usage_error("serve", bad);
    if (shape_bytes > (64 << 20))
      return usage_error("serve", "--max-shape-bytes must be <= 64 MiB");
    config.shapes.max_bytes = static_cast<size_t>(shape_bytes);
    config.shapes.max_triangles = static_cast<size_t>(shape_triangles);
    config.shapes.max_store_bytes = static_cast<size_t>(store_bytes);
    config.quotas.max_queued_jobs = static_cast<int64_t>(queued);
    config.front.backlog = static_cast<int>(std::min(backlog, 65535.0));
    config.front.max_waiting_connections = static_cast<size_t>(waiting);
  }
  raise_descriptor_limit();
  const service::DataDir data(value_or(args, "--data", "boxdem-data"));
  config.data_dir = data.root();
  config.sample_key = [](const nlohmann::json& spec) { return boxdem::sample_key(spec); };
  const std::string executor_name = value_or(args, "--executor", "local");
  if (executor_name != "local" && executor_name != "slurm") {
    return usage_error("serve", "--executor must be local or slurm");
  }
  service::BatchExecutorConfig batch;
  double poll_s = 2;
  double max_jobs = batch.max_in_flight;
  const std::string bad_number = parse_numbers(
      args, {{"--slurm-max-jobs", &max_jobs, 1},
             {"--slurm-poll-s", &poll_s, 0.05},
             {"--remote-lease-s", &config.remote_attempts.lease_s, 1},
             {"--remote-checkpoint-interval-s", &config.remote_attempts.checkpoint_interval_s, 0}});
  if (!bad_number.empty()) return usage_error("serve", bad_number);
  batch.max_in_flight = static_cast<int>(max_jobs);
  config.remote_attempts.heartbeat_s = std::min(2.0, config.remote_attempts.lease_s / 5);
  if (executor_name == "slurm") {
    batch.token_file =
        value_or(args, "--worker-token-file", (data.root() / "worker.token").string());
    config.worker_token = worker_token(batch.token_file);
    if (!config.worker_token) {
      return usage_error("serve",
                         "cannot read or create the worker token " + batch.token_file.string());
    }
    batch.script_template = service::default_batch_template();
    if (args.values.count("--batch-template")) {
      std::ifstream in(args.values["--batch-template"]);
      std::stringstream ss;
      ss << in.rdbuf();
      if (!in) return usage_error("serve", "cannot read --batch-template");
      batch.script_template = ss.str();
    }
    std::error_code ec;
    batch.boxdem_binary = value_or(args, "--boxdem-path",
                                   std::filesystem::read_symlink("/proc/self/exe", ec).string());
  }
  install_signal_handlers();
  try {
    data.create();
    service::Store store({value_or(args, "--db", data.default_db().string())});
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
          value_or(args, "--advertise-url", "http://" + host + ":" + std::to_string(port));
      slurm = std::make_unique<service::SlurmCommands>(
          service::SlurmOptions{split_words(value_or(args, "--sbatch-args", "")), 30});
      executor = std::make_unique<service::BatchExecutor>(
          batch, store, data, *slurm,
          [](const std::string& line) { std::cerr << "boxdem serve: " << line << std::endl; });
      std::cerr << "boxdem serve: executor slurm, batch jobs reach the server at "
                << batch.server_url << std::endl;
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
    std::cerr << "boxdem serve: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int cmd_worker(int argc, char** argv) {
  Args args;
  const std::string err = parse_args(argc, argv,
                                     {{"--data", true},
                                      {"--db", true},
                                      {"--threads", true},
                                      {"--lease-s", true},
                                      {"--heartbeat-s", true},
                                      {"--checkpoint-interval-s", true},
                                      {"--exit-when-idle", false},
                                      {"--one", true},
                                      {"--attempt", true},
                                      {"--server", true},
                                      {"--token-file", true}},
                                     args);
  if (!err.empty()) return usage_error("worker", err);
  if (args.values.count("--one")) return worker_one(args);
  service::WorkerConfig config;
  const service::DataDir data(value_or(args, "--data", "boxdem-data"));
  config.data_dir = data.root();
  double threads = 0;
  const std::string bad_number =
      parse_numbers(args, {{"--threads", &threads, 0},
                           {"--lease-s", &config.lease_s, 0.5},
                           {"--heartbeat-s", &config.heartbeat_s, 0.05},
                           {"--checkpoint-interval-s", &config.checkpoint_interval_s, 0}});
  if (!bad_number.empty()) return usage_error("worker", bad_number);
  config.threads = static_cast<int>(threads);
  if (!args.values.count("--heartbeat-s")) config.heartbeat_s = std::min(2.0, config.lease_s / 5);
  if (config.heartbeat_s * 2 > config.lease_s) {
    return usage_error("worker", "--heartbeat-s must be at most half of --lease-s");
  }
  config.exit_when_idle = args.flags.count("--exit-when-idle") > 0;
  config.shutdown = &g_shutdown_requested;
  install_signal_handlers();
  try {
    data.create();
    service::Store store({value_or(args, "--db", data.default_db().string())});
    auto runner = service::make_solver_runner();
    service::Worker worker(config, store, *runner);
    return worker.run();
  } catch (const std::exception& e) {
    std::cerr << "boxdem worker: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace boxdem::cli
