// Crash-safe publication of files: everything is written under a unique temporary name beside the
// target and renamed over it only once it is complete and on disk. A reader (or a worker that
// resumes after a crash) therefore sees either the previous file or the new one, never a torn one.
// This file owns the POSIX side of that pattern; AtomicFile in h5.hpp builds HDF5 files on it.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace boxdem::io {

// A reserved temporary file `DIR/NAME.tmp-<pid>-<random>` beside `target`, removed on destruction
// unless publish() succeeded. The name is reserved with O_EXCL, so two writers (threads or
// processes) aiming at the same target never share a temporary.
class TempFile {
 public:
  explicit TempFile(std::filesystem::path target);
  TempFile(TempFile&& other) noexcept;
  TempFile& operator=(TempFile&&) = delete;
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile();

  const std::filesystem::path& path() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  bool published() const { return published_; }

  // fsyncs the temporary, renames it to the target (replacing any old one) and fsyncs the
  // directory so that the rename itself survives a power loss. The caller must have closed every
  // handle that still buffers data for the temporary. Throws std::system_error.
  void publish();

  // Removes the temporary now (idempotent, never throws).
  void discard() noexcept;

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool published_ = false;
};

// Writes `bytes` to `path` through a TempFile: the old content, if any, stays until the new one is
// complete. For small non-HDF5 files (XDMF sidecars, JSON summaries). Throws std::system_error.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// The whole content of `path`, as written by write_file_atomically (checkpoints). Throws
// std::runtime_error naming the path when it cannot be read.
std::string read_file(const std::filesystem::path& path);

// fsync of a file or directory by path. Throws std::system_error naming the path.
void fsync_path(const std::filesystem::path& path, bool directory);

}  // namespace boxdem::io
