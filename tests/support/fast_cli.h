// Test support (tests/support, never installed) for tests that run the `fast` executable as a user
// does: a fresh directory per test under the temporary directory, whole-file reads and writes, and
// one command run through the shell with its exit code, its log (stdout and stderr) and its wall
// time. The test target defines FAST_EXECUTABLE (the built binary's path).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

namespace fast::testing {

// `<tmp>/<prefix>_<pid>/<name>`, removed if it exists; its parent created.
inline std::filesystem::path FreshDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d.parent_path());
  return d;
}

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline void Spit(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

struct Ran {
  int code = -1;  // exit status, or 128 + the signal that ended it
  std::string log;
  double wall_s = 0;
};

// Runs `env FAST_EXECUTABLE args` with stdout and stderr to `log`.
inline Ran RunFast(const std::string& args, const std::filesystem::path& log, const std::string& env = "") {
  const std::string cmd =
      env + " " + std::string(FAST_EXECUTABLE) + " " + args + " > " + log.string() + " 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(cmd.c_str());
  Ran r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  r.log = Slurp(log);
  return r;
}

// Shared-memory objects a run of `fast run --processes` leaves if it does not clean up: its
// reflective-memory blocks (/dev/shm/fast.p<pid>...) and HYDRA rings (/dev/shm/fast-hydra-...).
inline int RunShmObjects() {
  int n = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("fast.p", 0) == 0 || f.rfind("fast-hydra-", 0) == 0) ++n;
  }
  return n;
}

}  // namespace fast::testing
