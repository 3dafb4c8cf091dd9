// The sweeper of dead attempts' files (see sweeper.hpp).
#include "service/worker/sweeper.hpp"

#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace boxdem::service {

size_t sweep_dead_attempt_files(Store& store, const DataDir& data, double grace_s) {
  namespace fs = std::filesystem;
  std::vector<std::pair<fs::path, std::string>> files;  // path, attempt id
  std::vector<std::string> attempt_ids;
  for (const auto& [folder, prefix] : {std::pair{"results", "job"}, std::pair{"samples", "smp"}}) {
    std::error_code ec;
    for (fs::directory_iterator owner(data.root() / folder, ec), end; !ec && owner != end;
         owner.increment(ec)) {
      // Only the folders the service names, never a link out of the data directory.
      if (!owner->is_directory(ec) || owner->is_symlink(ec) ||
          !is_valid_id(owner->path().filename().string(), prefix)) {
        continue;
      }
      std::error_code ec2;
      for (fs::directory_iterator f(owner->path(), ec2), fend; !ec2 && f != fend;
           f.increment(ec2)) {
        if (!f->is_regular_file(ec2) || f->is_symlink(ec2)) continue;
        const std::string name = f->path().filename().string();
        const std::string attempt = name.substr(0, name.find('.'));
        if (!is_valid_id(attempt, "att")) continue;
        if (files.empty() || files.back().second != attempt) attempt_ids.push_back(attempt);
        files.emplace_back(f->path(), attempt);
      }
    }
  }
  if (files.empty()) return 0;
  const auto dead = store.attempts_with_dead_files(attempt_ids, now_unix_s() - grace_s);
  size_t removed = 0;
  for (const auto& [path, attempt] : files) {
    std::error_code ec;
    if (dead.count(attempt) && fs::remove(path, ec)) ++removed;
  }
  return removed;
}

}  // namespace boxdem::service
