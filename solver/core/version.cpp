#include "solver/core/version.hpp"

#include "boxdem_git_version.hpp"  // generated at build time (cmake/git_version.cmake)

namespace boxdem {
std::string version_string() {
  return std::string(BOXDEM_VERSION) + " (" + BOXDEM_GIT_VERSION + ")";
}
}  // namespace boxdem
