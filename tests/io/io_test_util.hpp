// Helpers shared by the io tests: a scratch directory per test and a way to run the system
// Python (Debian's /usr/bin/python3, the one that sees python3-h5py) on a script.
#pragma once
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace boxdem::io::test {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "boxdem-io-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

  // File names in the directory, sorted: to prove that nothing was left behind.
  std::vector<std::string> listing() const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(path_)) {
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  std::filesystem::path path_;
};

inline const char* kSystemPython = "/usr/bin/python3";

struct ProcessResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') {
      q += "'\\''";
    } else {
      q += c;
    }
  }
  return q + "'";
}

// Runs `script` (Python source) with the system Python and the given arguments.
inline ProcessResult run_python(const std::filesystem::path& dir, const std::string& script,
                                const std::vector<std::string>& args = {}) {
  const std::filesystem::path file = dir / "check.py";
  {
    std::ofstream out(file);
    out << script;
  }
  std::string cmd = std::string(kSystemPython) + " " + shell_quote(file.string());
  for (const auto& a : args)
    cmd.append(" ").append(shell_quote(a));  // not " " + s: GCC 12 -Wrestrict
  cmd += " 2>&1";
  ProcessResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::filesystem::remove(file);
  return r;
}

inline bool have_system_python() {
  return std::filesystem::exists(kSystemPython);
}

inline bool python_has_module(const std::filesystem::path& dir, const std::string& module) {
  if (!have_system_python()) return false;
  return run_python(dir, "import " + module + "\n").exit_code == 0;
}

}  // namespace boxdem::io::test
