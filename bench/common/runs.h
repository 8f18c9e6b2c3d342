// What the benchmarks that run `fast run` share: a monotonic clock, a median, a field of a
// summary.json, and running a command to its end.
#pragma once

#include <spawn.h>
#include <sys/wait.h>
#include <time.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

extern char** environ;

namespace fast::bench {

inline double Now() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The number after "key": in a summary.json.
inline bool Field(const std::string& json, const std::string& key, double* out) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return false;
  *out = std::strtod(json.c_str() + at + key.size() + 4, nullptr);
  return true;
}

// Runs argv[0] with argv and waits: its exit status, 128 + the signal that ended it, or -1.
inline int Spawn(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, a[0], nullptr, nullptr, a.data(), environ) != 0) return -1;
  int st = 0;
  if (waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

}  // namespace fast::bench
