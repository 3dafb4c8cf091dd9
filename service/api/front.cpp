// The connection front (see front.hpp): one epoll thread accepts and reads request heads under a
// deadline; pool threads run cpp-httplib's request processing on requests that have arrived.
#include "service/api/front.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include "service/api/representation.hpp"

namespace boxdem::service::api {

namespace {

using Clock = std::chrono::steady_clock;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

int millis_until(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 60'000));
}

void name_of(const sockaddr_storage& a, std::string& ip, int& port) {
  char host[NI_MAXHOST] = "";
  char serv[NI_MAXSERV] = "";
  if (getnameinfo(reinterpret_cast<const sockaddr*>(&a), sizeof a, host, sizeof host, serv,
                  sizeof serv, NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(serv);
  }
}

// One client connection, owned by the front while it waits and by one pool thread while a request
// is processed; never by both.
struct Connection {
  int fd = -1;
  uint64_t key = 0;    // in the epoll set and the waiting map: unlike fd numbers, never reused
  std::string buffer;  // bytes received and not yet consumed, from `pos` on
  size_t pos = 0;
  std::string peer_ip, local_ip;
  int peer_port = 0, local_port = 0;
  bool request_started = false;     // a byte of the current request has arrived
  bool blocked = false;             // its body would stream, and enough bodies stream already
  bool holds_stream_slot = false;   // its request's body is being read by a pool thread
  Clock::time_point request_start;  // when it did
  Clock::time_point deadline;       // of the current wait in the front
  Clock::time_point waiting_since;  // for eviction: the longest waiting goes first
  int served = 0;

  ~Connection() {
    if (fd >= 0) ::close(fd);
  }
  size_t pending() const { return buffer.size() - pos; }
  void compact() {
    buffer.erase(0, pos);
    pos = 0;
  }
};

// Where the head of the buffered request ends (after its empty line), or npos. cpp-httplib ends a
// head at the first line that is exactly CRLF, i.e. at "\n\r\n" (or a request starting with CRLF).
size_t head_end(const std::string& b, size_t from) {
  if (b.compare(from, 2, "\r\n") == 0) return from + 2;
  const auto at = b.find("\n\r\n", from);
  return at == std::string::npos ? at : at + 3;
}

// What the front refuses in a request head before cpp-httplib parses it. The library skips a
// header line without a colon or without CRLF, drops a header whose value is empty, cuts a value
// at a NUL (its getters return C strings) and takes the first of repeated headers, so without
// these checks two parsers (a proxy's and this one) could read one request differently.
struct HeadProblem {
  int status = 400;
  const char* reason = "Bad Request";
  const char* slug = "bad-request-head";
  std::string detail;
};

bool is_tchar(unsigned char ch) {
  // strchr finds the terminator for a NUL: never a token character.
  return std::isalnum(ch) || (ch != 0 && std::strchr("!#$%&'*+-.^_`|~", ch) != nullptr);
}

// A header's name as the detail may quote it: printable ASCII only, at most 40 characters.
std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char ch : text.substr(0, 40)) {
    out += ch >= 0x20 && ch < 0x7f ? static_cast<char>(ch) : '?';
  }
  return "\"" + out + (text.size() > 40 ? "...\"" : "\"");
}

// Headers the server reads one value of: a repeat would be ignored by the library, so it is
// refused (Content-Length is checked separately: equal repeats are allowed, RFC 9110 8.6).
constexpr const char* kSingletonHeaders[] = {
    "host",          "transfer-encoding", "content-type", "content-encoding", "authorization",
    "if-none-match", "if-match",          "expect",       "idempotency-key"};
// The methods RFC 9110 defines (and PATCH). Names are case-sensitive: "get" is unknown.
constexpr const char* kKnownMethods[] = {"GET",     "HEAD",    "POST",  "PUT",  "DELETE",
                                         "CONNECT", "OPTIONS", "TRACE", "PATCH"};
constexpr size_t kMaxHeaderFields = 100;
constexpr size_t kMaxTargetBytes = 8192;      // cpp-httplib's CPPHTTPLIB_REQUEST_URI_MAX_LENGTH
constexpr size_t kMaxHeaderLineBytes = 8192;  // its CPPHTTPLIB_HEADER_MAX_LENGTH, CRLF included

std::optional<HeadProblem> head_problem(const std::string& b, size_t from, size_t end) {
  const auto bad = [](std::string detail) {
    return HeadProblem{400, "Bad Request", "bad-request-head", std::move(detail)};
  };
  const std::string head = b.substr(from, end - from);
  // Every line ends with CRLF; a lone CR or LF is a line end another parser may see differently.
  for (size_t i = 0; i < head.size(); ++i) {
    if (head[i] == '\r' && (i + 1 >= head.size() || head[i + 1] != '\n')) {
      return bad("the request head contains a CR not followed by LF");
    }
    if (head[i] == '\n' && (i == 0 || head[i - 1] != '\r')) {
      return bad("a line of the request head ends with a bare LF instead of CRLF");
    }
  }
  const size_t line_end = head.find("\r\n");
  const std::string line = head.substr(0, line_end);
  if (line.empty()) return bad("the request line is empty");
  const size_t sp1 = line.find(' ');
  const size_t sp2 = sp1 == std::string::npos ? sp1 : line.find(' ', sp1 + 1);
  if (sp2 == std::string::npos || line.find(' ', sp2 + 1) != std::string::npos || sp1 == 0 ||
      sp2 == sp1 + 1) {
    return bad("the request line must be METHOD SP TARGET SP HTTP/1.1, single spaces");
  }
  const std::string method = line.substr(0, sp1);
  const std::string target = line.substr(sp1 + 1, sp2 - sp1 - 1);
  const std::string version = line.substr(sp2 + 1);
  for (unsigned char ch : method) {
    if (!is_tchar(ch)) return bad("the method " + printable(method) + " is not a token");
  }
  bool known = false;
  for (const char* m : kKnownMethods) known = known || method == m;
  if (!known) {
    return HeadProblem{501, "Not Implemented", "method-not-implemented",
                       "the method " + printable(method) +
                           " is not implemented (method names are case-sensitive; this API uses "
                           "GET, HEAD and POST)"};
  }
  if (target.size() > kMaxTargetBytes) {
    return HeadProblem{414, "URI Too Long", "uri-too-long",
                       "the request target is " + std::to_string(target.size()) +
                           " bytes; at most " + std::to_string(kMaxTargetBytes) + " are accepted"};
  }
  for (unsigned char ch : target) {
    if (ch <= 0x20 || ch >= 0x7f) {
      return bad(
          "the request target contains a control, space or non-ASCII byte (percent-encode "
          "it)");
    }
  }
  if (version != "HTTP/1.1" && version != "HTTP/1.0") {
    if (version.size() == 8 && version.rfind("HTTP/", 0) == 0) {
      return HeadProblem{505, "HTTP Version Not Supported", "http-version",
                         "HTTP/1.0 and HTTP/1.1 are supported, not " + printable(version)};
    }
    return bad("the request line must end with HTTP/1.1, not " + printable(version));
  }
  size_t fields = 0;
  std::vector<std::string> lengths;
  std::vector<std::string> seen_singletons;
  bool chunked = false;
  size_t at = line_end + 2;
  while (at + 2 <= head.size()) {
    const size_t stop = head.find("\r\n", at);
    const std::string field = head.substr(at, stop - at);
    at = stop + 2;
    if (field.empty()) break;  // the blank line that ends the head
    if (++fields > kMaxHeaderFields) {
      return HeadProblem{431, "Request Header Fields Too Large", "too-many-headers",
                         "more than " + std::to_string(kMaxHeaderFields) + " header fields"};
    }
    if (field.size() + 2 > kMaxHeaderLineBytes) {
      return HeadProblem{431, "Request Header Fields Too Large", "header-too-large",
                         "a header line exceeds " + std::to_string(kMaxHeaderLineBytes) + " bytes"};
    }
    if (field[0] == ' ' || field[0] == '\t') {
      return bad(
          "obsolete line folding (a header line starting with a space or tab) is not "
          "accepted");
    }
    const size_t colon = field.find(':');
    if (colon == std::string::npos) {
      return bad("the header line " + printable(field) + " has no colon");
    }
    std::string name = field.substr(0, colon);
    for (unsigned char ch : name) {
      if (!is_tchar(ch)) {
        return bad("the header name " + printable(name) +
                   " is not a token (no space is allowed before the colon)");
      }
    }
    if (name.empty()) return bad("a header line has no name before its colon");
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    std::string value = field.substr(colon + 1);
    const auto v0 = value.find_first_not_of(" \t");
    value = v0 == std::string::npos ? "" : value.substr(v0, value.find_last_not_of(" \t") - v0 + 1);
    for (unsigned char ch : value) {
      if (ch == 0) return bad("the header " + printable(name) + " contains a NUL byte");
      if ((ch < 0x20 && ch != '\t') || ch == 0x7f) {
        return bad("the header " + printable(name) + " contains a control character");
      }
    }
    // The library percent-decodes header values: "chunke%64" would be chunked to it and not to a
    // proxy. No value of these has a reason to hold a '%' (a token68 has none).
    if (value.find('%') != std::string::npos &&
        (name == "host" || name == "content-length" || name == "transfer-encoding" ||
         name == "content-type" || name == "content-encoding" || name == "authorization")) {
      return bad("the header " + printable(name) +
                 " contains a '%', which this server would read percent-decoded");
    }
    for (const char* single : kSingletonHeaders) {
      if (name != single) continue;
      if (std::find(seen_singletons.begin(), seen_singletons.end(), name) !=
          seen_singletons.end()) {
        return bad("the header " + printable(name) + " is sent more than once; send it once");
      }
      seen_singletons.push_back(name);
    }
    if (name == "content-length") {
      if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos) {
        return bad("Content-Length must be a decimal number of bytes, not " + printable(value));
      }
      lengths.push_back(value.substr(std::min(value.find_first_not_of('0'), value.size() - 1)));
      if (lengths.back() != lengths.front()) {
        return bad("conflicting Content-Length headers (" + lengths.front() + " and " +
                   lengths.back() + ")");
      }
    } else if (name == "transfer-encoding") {
      if (value.empty()) return bad("Transfer-Encoding is empty");
      chunked = true;
    } else if (name == "idempotency-key") {
      // 1-255 visible ASCII characters. The library percent-decodes header values, so "%41"
      // would arrive as "A" and two keys would collide: '%' is refused too.
      if (value.empty()) {
        return bad("Idempotency-Key is empty; it must be 1-255 visible ASCII characters");
      }
      if (value.size() > 255) {
        return bad("Idempotency-Key is " + std::to_string(value.size()) +
                   " characters long; at most 255 are accepted");
      }
      for (unsigned char ch : value) {
        if (ch < 0x21 || ch > 0x7e || ch == '%') {
          return bad("Idempotency-Key must be 1-255 visible ASCII characters other than '%'");
        }
      }
    }
  }
  // RFC 9112 3.2: a server MUST answer 400 to an HTTP/1.1 request without Host (1.0 has none).
  if (version == "HTTP/1.1" &&
      std::find(seen_singletons.begin(), seen_singletons.end(), "host") == seen_singletons.end()) {
    return bad("an HTTP/1.1 request needs a Host header");
  }
  if (chunked && !lengths.empty()) {
    return bad("both Transfer-Encoding and Content-Length are sent; send one of them");
  }
  return std::nullopt;
}

// How the body of a buffered request is to be read.
struct BodyPlan {
  // Read by the handler from the socket: chunked, larger than the prebuffer, awaited with
  // "Expect: 100-continue" (the client would stall), or a length cpp-httplib is left to judge.
  bool streams = false;
  size_t length = 0;  // otherwise the bytes after the head, all in the buffer before dispatch
};

BodyPlan body_plan(const std::string& b, size_t from, size_t end, size_t cap) {
  BodyPlan plan;
  int lengths = 0;
  size_t line = b.find('\n', from);
  while (line != std::string::npos && line + 1 < end) {
    const size_t start = line + 1;
    const size_t stop = std::min(b.find('\n', start), end);
    std::string header = b.substr(start, stop - start);
    for (auto& ch : header) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    line = stop;
    if (header.rfind("transfer-encoding:", 0) == 0 || header.rfind("expect:", 0) == 0) {
      plan.streams = true;
    } else if (header.rfind("content-length:", 0) == 0) {
      ++lengths;
      const auto b0 = header.find_first_not_of(" \t", 15);
      const auto e0 = header.find_last_not_of(" \t\r");
      const std::string digits =
          b0 == std::string::npos || e0 < b0 ? "" : header.substr(b0, e0 - b0 + 1);
      if (digits.empty() || digits.size() > 12 ||
          digits.find_first_not_of("0123456789") != std::string::npos) {
        plan.streams = true;
      } else {
        plan.length = std::stoull(digits);
      }
    }
  }
  if (lengths > 1 || plan.length > cap) plan.streams = true;
  if (plan.streams) plan.length = 0;
  return plan;
}

// The bytes of a connection as cpp-httplib reads them: the front's buffer first, then the socket,
// each read bounded by the read timeout and the request's deadline.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(Connection& c, const FrontLimits& limits, Clock::time_point deadline)
      : c_(c), limits_(limits), deadline_(deadline) {}

  bool is_readable() const override { return c_.pending() > 0 || wait(POLLIN, read_wait()); }
  bool is_writable() const override { return wait(POLLOUT, seconds(limits_.write_timeout_s)); }

  ssize_t read(char* ptr, size_t size) override {
    if (c_.pending() == 0 && !fill()) return -1;
    const size_t n = std::min(size, c_.pending());
    std::memcpy(ptr, c_.buffer.data() + c_.pos, n);
    c_.pos += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    note_head(ptr, size);
    size_t sent = 0;
    while (sent < size) {
      const ssize_t n = ::send(c_.fd, ptr + sent, size - sent, MSG_NOSIGNAL);
      if (n > 0) {
        sent += static_cast<size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!wait(POLLOUT, seconds(limits_.write_timeout_s))) return -1;
      } else {
        return -1;
      }
    }
    return static_cast<ssize_t>(sent);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = c_.peer_ip;
    port = c_.peer_port;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = c_.local_ip;
    port = c_.local_port;
  }
  socket_t socket() const override { return c_.fd; }

  // Whether the response said "Connection: close" (a handler that left a body unread asks for
  // it): the connection must then end, or the unread bytes would be taken for a request.
  bool response_closes() const { return closes_; }

 private:
  // The library writes a response's head before its body; only the head is looked at.
  void note_head(const char* ptr, size_t size) {
    if (head_done_) return;
    head_.append(ptr, std::min(size, size_t{64 * 1024}));
    const auto end = head_.find("\r\n\r\n");
    if (end == std::string::npos && head_.size() < 64 * 1024) return;
    std::string h = head_.substr(0, end);
    for (auto& ch : h) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    closes_ = h.find("\r\nconnection: close\r\n") != std::string::npos ||
              (h.size() >= 19 && h.compare(h.size() - 19, 19, "\r\nconnection: close") == 0);
    head_done_ = true;
    head_.clear();
  }

  Clock::duration read_wait() const {
    return std::min(seconds(limits_.read_timeout_s), deadline_ - Clock::now());
  }
  bool wait(short events, Clock::duration d) const {
    if (d <= Clock::duration::zero()) return false;
    pollfd p{c_.fd, events, 0};
    const int ms = static_cast<int>(std::chrono::ceil<std::chrono::milliseconds>(d).count());
    int r = 0;
    do {
      r = ::poll(&p, 1, ms);
    } while (r < 0 && errno == EINTR);
    return r > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
  }
  bool fill() {
    c_.compact();
    while (true) {
      if (!wait(POLLIN, read_wait())) return false;
      char chunk[16 * 1024];
      const ssize_t n = ::recv(c_.fd, chunk, sizeof chunk, 0);
      if (n > 0) {
        c_.buffer.append(chunk, static_cast<size_t>(n));
        return true;
      }
      if (n == 0) return false;
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return false;
    }
  }

  Connection& c_;
  const FrontLimits& limits_;
  Clock::time_point deadline_;
  std::string head_;
  bool head_done_ = false;
  bool closes_ = false;
};

std::string short_response(int status, const char* reason, const char* slug,
                           const std::string& detail) {
  const std::string body = Problem{status, slug, reason, detail}.to_json().dump();
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: application/problem+json\r\nConnection: close\r\n" +
         (status == 503 ? "Retry-After: 1\r\n" : "") +
         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace

struct Front::Impl {
  HttpEngine& http;
  FrontLimits limits;
  FrontResponseCounter count;
  int listen_fd = -1;
  int epoll_fd = -1;
  int wake_fd = -1;
  std::atomic<bool> stopping{false};
  std::unique_ptr<httplib::ThreadPool> pool;
  // Requests whose bodies pool threads read from the socket; at most half the threads, so that
  // slow bodies cannot take the threads from requests that have arrived whole.
  std::atomic<int> streaming{0};
  int max_streaming() const { return std::max(1, limits.threads / 2); }

  // epoll keys of the event fd and the listener; connections count on from 2.
  static constexpr uint64_t kWakeKey = 0;
  static constexpr uint64_t kListenKey = 1;

  // Front thread only.
  uint64_t next_key = 2;
  std::unordered_map<uint64_t, std::shared_ptr<Connection>> waiting;
  std::atomic<size_t> waiting_count{0};  // waiting.size(), for other threads
  size_t prebuffered = 0;                // bytes buffered by the waiting connections
  bool accept_paused = false;
  Clock::time_point accept_resume;

  // Handed back by pool threads after a keep-alive response.
  std::mutex returned_mutex;
  std::vector<std::shared_ptr<Connection>> returned;

  Impl(HttpEngine& h, FrontLimits l, FrontResponseCounter c)
      : http(h), limits(l), count(std::move(c)) {
    epoll_fd = epoll_create1(EPOLL_CLOEXEC);
    wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (epoll_fd < 0 || wake_fd < 0) throw std::runtime_error("cannot create the event loop");
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = kWakeKey;
    epoll_ctl(epoll_fd, EPOLL_CTL_ADD, wake_fd, &ev);
  }
  ~Impl() {
    waiting.clear();
    if (listen_fd >= 0) ::close(listen_fd);
    ::close(wake_fd);
    ::close(epoll_fd);
  }

  void wake() {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd, &one, sizeof one);
  }

  // ----- front thread ---------------------------------------------------------------------

  void watch(const std::shared_ptr<Connection>& c) {
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLRDHUP;
    ev.data.u64 = c->key;
    epoll_ctl(epoll_fd, EPOLL_CTL_ADD, c->fd, &ev);
    c->waiting_since = Clock::now();
    prebuffered += c->pending();
    waiting.emplace(c->key, c);
    waiting_count = waiting.size();
  }

  // Stops watching; the connection closes when its last owner lets go.
  std::shared_ptr<Connection> unwatch(uint64_t key) {
    auto it = waiting.find(key);
    if (it == waiting.end()) return nullptr;
    auto c = std::move(it->second);
    waiting.erase(it);
    waiting_count = waiting.size();
    epoll_ctl(epoll_fd, EPOLL_CTL_DEL, c->fd, nullptr);
    prebuffered -= c->pending();
    return c;
  }

  void answer_and_close(uint64_t key, int status, const char* reason, const char* slug,
                        const std::string& detail) {
    auto c = unwatch(key);
    if (!c) return;
    const std::string r = short_response(status, reason, slug, detail);
    // Best effort: the socket is non-blocking, and a client that does not read loses the answer.
    [[maybe_unused]] const ssize_t n = ::send(c->fd, r.data(), r.size(), MSG_NOSIGNAL);
    ::shutdown(c->fd, SHUT_WR);
    if (count) count(status);
  }

  void set_listener_events(uint32_t events) {
    epoll_event ev{};
    ev.events = events;
    ev.data.u64 = kListenKey;
    epoll_ctl(epoll_fd, EPOLL_CTL_MOD, listen_fd, &ev);
  }

  void evict_longest_waiting() {
    auto oldest = waiting.end();
    for (auto it = waiting.begin(); it != waiting.end(); ++it) {
      if (oldest == waiting.end() || it->second->waiting_since < oldest->second->waiting_since) {
        oldest = it;
      }
    }
    if (oldest != waiting.end()) {
      answer_and_close(oldest->first, 503, "Service Unavailable", "too-many-connections",
                       "too many connections are waiting; retry");
    }
  }

  void accept_all() {
    while (true) {
      sockaddr_storage peer{};
      socklen_t len = sizeof peer;
      const int fd = accept4(listen_fd, reinterpret_cast<sockaddr*>(&peer), &len,
                             SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EINTR || errno == ECONNABORTED) continue;
        if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
          // Out of descriptors: stop accepting for a moment instead of spinning; the deadlines
          // free descriptors meanwhile.
          accept_paused = true;
          accept_resume = Clock::now() + std::chrono::milliseconds(100);
          set_listener_events(0);
        }
        return;
      }
      if (waiting.size() >= limits.max_waiting_connections) evict_longest_waiting();
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      auto c = std::make_shared<Connection>();
      c->fd = fd;
      c->key = next_key++;
      name_of(peer, c->peer_ip, c->peer_port);
      sockaddr_storage local{};
      socklen_t llen = sizeof local;
      if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &llen) == 0) {
        name_of(local, c->local_ip, c->local_port);
      }
      c->deadline = Clock::now() + seconds(limits.connect_timeout_s);
      watch(c);
    }
  }

  // Reads what a waiting connection has sent; dispatches it once its request has arrived.
  void on_readable(uint64_t key) {
    auto it = waiting.find(key);
    if (it == waiting.end()) return;
    Connection& c = *it->second;
    const int fd = c.fd;
    char chunk[16 * 1024];
    while (true) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n == 0) {
        // A client may half-close after sending its request: serve what has arrived whole.
        if (readiness(c) == Readiness::kWaiting) {
          unwatch(key);
        } else {
          try_dispatch(key);
        }
        return;
      }
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) break;
        unwatch(key);
        return;
      }
      if (!c.request_started) {
        c.request_started = true;
        c.request_start = Clock::now();
        c.deadline = c.request_start + seconds(limits.header_timeout_s);
      }
      c.buffer.append(chunk, static_cast<size_t>(n));
      prebuffered += static_cast<size_t>(n);
      if (readiness(c) != Readiness::kWaiting ||
          c.pending() > limits.max_head_bytes + limits.prebuffer_body_bytes) {
        break;
      }
    }
    const size_t end = head_end(c.buffer, c.pos);
    if (end == std::string::npos) {
      if (c.pending() > limits.max_head_bytes) {
        answer_and_close(key, 431, "Request Header Fields Too Large", "head-too-large",
                         "the request line and headers exceed " +
                             std::to_string(limits.max_head_bytes) + " bytes");
      }
      return;
    }
    if (end - c.pos > limits.max_head_bytes) {
      answer_and_close(key, 431, "Request Header Fields Too Large", "head-too-large",
                       "the request line and headers exceed " +
                           std::to_string(limits.max_head_bytes) + " bytes");
      return;
    }
    try_dispatch(key);
  }

  enum class Readiness { kWaiting, kComplete, kStreams };

  // Whether the buffered request may go to a thread: its head has arrived, and so has its body
  // when that is small enough to hold here (kComplete); or its body is for the handler to read
  // (kStreams).
  Readiness readiness(const Connection& c) const {
    const size_t end = head_end(c.buffer, c.pos);
    if (end == std::string::npos) return Readiness::kWaiting;
    const BodyPlan plan = body_plan(c.buffer, c.pos, end, limits.prebuffer_body_bytes);
    if (!plan.streams && c.buffer.size() >= end + plan.length) return Readiness::kComplete;
    if (!plan.streams && prebuffered <= limits.prebuffer_total_bytes) return Readiness::kWaiting;
    return Readiness::kStreams;
  }

  // Hands a waiting connection to the pool if its request may go now. One whose body would
  // stream while enough do waits, unread (the client's TCP window fills), until one ends or its
  // deadline passes.
  void try_dispatch(uint64_t key) {
    Connection& c = *waiting.at(key);
    const Readiness r = readiness(c);
    if (r == Readiness::kWaiting) return;
    if (r == Readiness::kStreams) {
      if (streaming >= max_streaming()) {
        if (!c.blocked) {
          c.blocked = true;
          epoll_event ev{};
          ev.events = EPOLLRDHUP;
          ev.data.u64 = key;
          epoll_ctl(epoll_fd, EPOLL_CTL_MOD, c.fd, &ev);
        }
        return;
      }
      ++streaming;
      c.holds_stream_slot = true;
    }
    c.blocked = false;
    dispatch(key);
  }

  void dispatch_blocked() {
    std::vector<uint64_t> blocked;
    for (const auto& [key, c] : waiting) {
      if (c->blocked) blocked.push_back(key);
    }
    for (uint64_t key : blocked) {
      if (streaming >= max_streaming()) return;
      try_dispatch(key);
    }
  }

  void dispatch(uint64_t key) {
    auto c = unwatch(key);
    if (!c) return;
    pool->enqueue([this, c] { serve(c); });
  }

  // Closes what missed its deadline, and resumes accepting after a pause.
  void sweep() {
    const auto now = Clock::now();
    std::vector<uint64_t> late;
    for (const auto& [key, c] : waiting) {
      if (c->deadline <= now) late.push_back(key);
    }
    for (uint64_t key : late) {
      if (waiting.at(key)->blocked) {
        answer_and_close(key, 503, "Service Unavailable", "too-many-bodies",
                         "too many request bodies are being received at once; retry");
      } else if (waiting.at(key)->request_started) {
        answer_and_close(key, 408, "Request Timeout", "request-timeout",
                         "the request did not arrive within " +
                             std::to_string(static_cast<int>(limits.header_timeout_s)) + " s");
      } else {
        unwatch(key);  // idle: no request begun, nothing to answer
      }
    }
    dispatch_blocked();
    if (accept_paused && now >= accept_resume) {
      accept_paused = false;
      set_listener_events(EPOLLIN);
    }
  }

  void take_returned() {
    uint64_t n = 0;
    [[maybe_unused]] const ssize_t r = ::read(wake_fd, &n, sizeof n);
    std::vector<std::shared_ptr<Connection>> back;
    {
      std::lock_guard lock(returned_mutex);
      back.swap(returned);
    }
    for (auto& c : back) {
      if (waiting.size() >= limits.max_waiting_connections) evict_longest_waiting();
      watch(c);
      try_dispatch(c->key);
    }
    dispatch_blocked();
  }

  void loop() {
    std::vector<epoll_event> events(256);
    auto next_sweep = Clock::now();
    while (!stopping) {
      const int n = epoll_wait(epoll_fd, events.data(), static_cast<int>(events.size()),
                               std::max(1, millis_until(next_sweep)));
      for (int i = 0; i < n; ++i) {
        const uint64_t key = events[i].data.u64;
        if (key == kWakeKey) {
          take_returned();
        } else if (key == kListenKey) {
          accept_all();
        } else if (events[i].events & EPOLLIN) {
          on_readable(key);  // reads what is left, then sees the hang-up
        } else {
          unwatch(key);
        }
      }
      if (Clock::now() >= next_sweep) {
        sweep();
        next_sweep = Clock::now() + std::chrono::milliseconds(100);
      }
    }
  }

  // ----- pool threads ---------------------------------------------------------------------

  // Answers a head the front refuses and ends the connection: what follows it cannot be framed.
  void refuse(Connection& c, ConnectionStream& stream, const HeadProblem& p) {
    if (c.holds_stream_slot) {
      c.holds_stream_slot = false;
      --streaming;
      wake();
    }
    const std::string r = short_response(p.status, p.reason, p.slug, p.detail);
    stream.write(r.data(), r.size());
    ::shutdown(c.fd, SHUT_WR);
    // Read what has already arrived, so that closing does not reset the connection (and lose the
    // answer) over unread bytes; never wait for more.
    char sink[16 * 1024];
    for (int i = 0; i < 64 && ::recv(c.fd, sink, sizeof sink, MSG_DONTWAIT) > 0; ++i) {
    }
    if (count) count(p.status);
  }

  void serve(std::shared_ptr<Connection> c) {
    while (true) {
      const auto deadline = c->request_start + seconds(limits.body_timeout_s);
      ConnectionStream stream(*c, limits, deadline);
      if (const size_t end = head_end(c->buffer, c->pos); end != std::string::npos) {
        if (const auto bad = head_problem(c->buffer, c->pos, end)) {
          refuse(*c, stream, *bad);
          return;
        }
      }
      const bool last = stopping || ++c->served >= limits.keep_alive_max_count;
      bool closed = false;
      const bool ok = http.serve_request(stream, last, closed);
      if (c->holds_stream_slot) {
        c->holds_stream_slot = false;
        --streaming;
        wake();  // a connection may be waiting for the slot
      }
      if (!ok || closed || stream.response_closes() || last || stopping) return;
      c->compact();
      c->request_started = c->pending() > 0;
      c->request_start = Clock::now();
      // A pipelined request that has arrived whole is served on this thread at once.
      if (c->request_started && head_end(c->buffer, 0) != std::string::npos) continue;
      c->deadline = c->request_started ? c->request_start + seconds(limits.header_timeout_s)
                                       : Clock::now() + seconds(limits.keep_alive_s);
      {
        std::lock_guard lock(returned_mutex);
        if (stopping) return;
        returned.push_back(std::move(c));
      }
      wake();
      return;
    }
  }
};

Front::Front(HttpEngine& http, FrontLimits limits, FrontResponseCounter count)
    : impl_(std::make_unique<Impl>(http, limits, std::move(count))) {}

Front::~Front() {
  stop();
}

int Front::bind(const sockaddr* address, socklen_t length) {
  Impl& m = *impl_;
  const int fd = ::socket(address->sa_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, address, length) != 0 || ::listen(fd, m.limits.backlog) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(why);
  }
  sockaddr_storage bound{};
  socklen_t blen = sizeof bound;
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &blen);
  std::string ip;
  int port = 0;
  name_of(bound, ip, port);
  if (m.listen_fd >= 0) ::close(m.listen_fd);
  m.listen_fd = fd;
  return port;
}

void Front::run() {
  Impl& m = *impl_;
  if (m.listen_fd < 0) throw std::runtime_error("the front is not bound");
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.u64 = Impl::kListenKey;
  epoll_ctl(m.epoll_fd, EPOLL_CTL_ADD, m.listen_fd, &ev);
  m.pool = std::make_unique<httplib::ThreadPool>(static_cast<size_t>(m.limits.threads));
  m.http.set_serving(m.listen_fd);
  m.loop();
  m.http.set_serving(INVALID_SOCKET);
  // Stop accepting, drop the waiting connections, let the requests in progress finish.
  ::close(m.listen_fd);
  m.listen_fd = -1;
  m.waiting.clear();
  m.pool->shutdown();
  std::lock_guard lock(m.returned_mutex);
  m.returned.clear();
}

size_t Front::waiting_connections() const {
  return impl_->waiting_count;
}

int Front::streaming_requests() const {
  return impl_->streaming;
}

void Front::stop() {
  impl_->stopping = true;
  impl_->wake();
}

}  // namespace boxdem::service::api
