// POSIX implementation of the temporary-then-rename publication in atomic.hpp.
#include "solver/io/atomic.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace boxdem::io {
namespace {

[[noreturn]] void throw_errno(int err, const std::string& what, const std::filesystem::path& p) {
  throw std::system_error(err, std::generic_category(), what + " '" + p.string() + "'");
}

// Closes a descriptor on every path out of a function; close errors that matter (after writes)
// are checked explicitly by calling close_checked() instead.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  int close_checked() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd);
  }

 private:
  int fd_;
};

std::string random_suffix() {
  // random_device per call instead of a shared engine: no global mutable state, and the cost is
  // irrelevant next to creating a file.
  std::random_device rd;
  const std::uint64_t r = (std::uint64_t{rd()} << 32) ^ rd();
  char buf[48];
  std::snprintf(buf, sizeof buf, "%lx-%016llx", static_cast<long>(::getpid()),
                static_cast<unsigned long long>(r));
  return buf;
}

}  // namespace

void fsync_path(const std::filesystem::path& path, bool directory) {
  const int flags = O_RDONLY | O_CLOEXEC | (directory ? O_DIRECTORY : 0);
  Fd fd(::open(path.c_str(), flags));
  if (fd.get() < 0) throw_errno(errno, "cannot open for fsync", path);
  // fsync through a read-only descriptor is enough on Linux: it flushes the inode, not the fd.
  if (::fsync(fd.get()) != 0) throw_errno(errno, "fsync failed for", path);
}

TempFile::TempFile(std::filesystem::path target) : target_(std::move(target)) {
  if (target_.filename().empty()) {
    throw std::system_error(std::make_error_code(std::errc::is_a_directory),
                            "atomic write target has no file name '" + target_.string() + "'");
  }
  for (int attempt = 0;; ++attempt) {
    std::filesystem::path candidate = target_;
    candidate += ".tmp-" + random_suffix();
    const int fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      temp_ = std::move(candidate);
      return;
    }
    if (errno != EEXIST || attempt >= 16) {
      throw_errno(errno, "cannot create temporary file", candidate);
    }
  }
}

TempFile::TempFile(TempFile&& other) noexcept
    : target_(std::move(other.target_)),
      temp_(std::move(other.temp_)),
      published_(other.published_) {
  other.temp_.clear();
}

TempFile::~TempFile() {
  if (!published_) discard();
}

void TempFile::discard() noexcept {
  if (temp_.empty() || published_) return;
  ::unlink(temp_.c_str());
  temp_.clear();
}

void TempFile::publish() {
  if (published_) return;
  if (temp_.empty()) {
    throw std::system_error(std::make_error_code(std::errc::no_such_file_or_directory),
                            "temporary for '" + target_.string() + "' was discarded");
  }
  fsync_path(temp_, false);
  if (::rename(temp_.c_str(), target_.c_str()) != 0) {
    throw_errno(errno, "cannot rename '" + temp_.string() + "' to", target_);
  }
  published_ = true;
  std::filesystem::path dir = target_.parent_path();
  if (dir.empty()) dir = ".";
  fsync_path(dir, true);
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return ss.str();
}

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  TempFile temp(path);
  {
    Fd fd(::open(temp.path().c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC));
    if (fd.get() < 0) throw_errno(errno, "cannot open", temp.path());
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw_errno(errno, "write failed for", temp.path());
      }
      done += static_cast<std::size_t>(n);
    }
    // A failing close can be the only report of a lost write (e.g. on NFS).
    if (fd.close_checked() != 0) throw_errno(errno, "close failed for", temp.path());
  }
  temp.publish();
}

}  // namespace boxdem::io
