// The ready scenarios run whole: `fast run` (the real command, as a user runs it) on each
// configuration below, `--repeats N` times (median quoted), reading realtime_factor and wall_s from
// the run's summary.json. Configurations whose scenario file is not in this tree are skipped, and
// one that fails is reported with its exit status and fails the benchmark.
//
//   bench_scenarios [--json PATH] [--repeats N] [--only SUBSTRING] [--duration S]
//
// Rows: {"scenario", "mode", "realtime_factor", "wall_s", "simulated_s", "runs", "realtime_factors",
// "peak_rss_mb"}. The run's own figure: simulated seconds over the wall time of the run itself
// (load, set-up and writing the run directory excluded; `fast run`'s summary measures it), and the
// process's whole wall time beside it. peak_rss_mb: the largest resident set of the `fast run`
// process over the repeats (wait4's ru_maxrss: the run and the report.html it writes after).
// A row with its own duration (fct.yaml for 10 hours) takes no --duration; its peak_rss_mb target
// (under 200 MB) is checked and a miss fails the benchmark.
#include <fmt/format.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common/runs.h"

namespace {

namespace fs = std::filesystem;

struct Config {
  std::string scenario;  // under scenarios/
  std::string mode;      // row label
  std::vector<std::string> args;
  double duration_s = 0;       // > 0: this duration whatever --duration says
  double max_peak_rss_mb = 0;  // > 0: the target
};

// Spawn, and the child's peak resident set (MB) through wait4.
int SpawnMeasured(const std::vector<std::string>& argv, double* peak_rss_mb) {
  std::vector<char*> a;
  for (const auto& x : argv) a.push_back(const_cast<char*>(x.c_str()));
  a.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, a[0], nullptr, nullptr, a.data(), environ) != 0) return -1;
  int st = 0;
  rusage ru{};
  if (wait4(pid, &st, 0, &ru) != pid) return -1;
  *peak_rss_mb = static_cast<double>(ru.ru_maxrss) / 1024.0;  // kB on Linux
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

using fast::bench::Field;
using fast::bench::Median;
using fast::bench::Now;

}  // namespace

int main(int argc, char** argv) {
  std::string json_path, only;
  int repeats = 1;
  double duration = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "bench_scenarios: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--json") {
      json_path = value();
    } else if (a == "--repeats") {
      repeats = std::max(1, std::atoi(value().c_str()));
    } else if (a == "--only") {
      only = value();
    } else if (a == "--duration") {
      duration = std::atof(value().c_str());
    } else {
      std::cerr << "bench_scenarios: unknown option " << a
                << "\nusage: bench_scenarios [--json PATH] [--repeats N] [--only SUBSTRING] [--duration S]\n";
      return 2;
    }
  }
  const std::vector<Config> configs = {
      {"fct.yaml", "embedded-lockstep", {}},
      // Ten hours of fct.yaml: telemetry streams to disk, so memory stays flat (about 6-7 min here).
      {"fct.yaml", "embedded-lockstep-10h", {}, 36000, 200},
      {"fct.yaml", "processes-lockstep", {"--processes"}},
      {"formation5.yaml", "embedded-lockstep", {}},
      // fct.yaml with every robot's flight software from the PowerPC build under qemu-ppc.
      {"fct-ppc.yaml", "embedded-ppc", {}},
  };
  const fs::path tmp = fs::temp_directory_path() / fmt::format("fast_bench_scenarios_{}", ::getpid());
  std::string out = "[\n";
  bool first = true;
  int status = 0;
  for (const auto& c : configs) {
    const fs::path file = fs::path(FAST_SOURCE_DIR) / "scenarios" / c.scenario;
    const std::string label = c.scenario + " " + c.mode;
    if (!only.empty() && label.find(only) == std::string::npos) continue;
    if (!fs::exists(file)) {
      std::printf("%-40s skipped (no %s)\n", label.c_str(), file.c_str());
      continue;
    }
    std::vector<double> factors, walls;
    double peak_rss_mb = 0;
    double simulated = 0;
    for (int r = 0; r < repeats; ++r) {
      const fs::path dir = tmp / fmt::format("{}-{}-{}", c.scenario, c.mode, r);
      std::vector<std::string> cmd = {FAST_EXECUTABLE, "run", file.string(), "--out", dir.string()};
      if (c.duration_s > 0 || duration > 0)
        cmd.insert(cmd.end(), {"--duration", fmt::format("{}", c.duration_s > 0 ? c.duration_s : duration)});
      cmd.insert(cmd.end(), c.args.begin(), c.args.end());
      const double t0 = Now();
      double rss = 0;
      const int rc = SpawnMeasured(cmd, &rss);
      peak_rss_mb = std::max(peak_rss_mb, rss);
      const double wall = Now() - t0;
      std::ifstream in(dir / "summary.json");
      std::stringstream ss;
      ss << in.rdbuf();
      double factor = 0, run_wall = 0;
      if (rc != 0 || !Field(ss.str(), "realtime_factor", &factor) || !Field(ss.str(), "wall_s", &run_wall) ||
          !Field(ss.str(), "duration_s", &simulated)) {
        std::printf("%-40s FAILED (exit status %d)\n", label.c_str(), rc);
        status = 1;
        factors.clear();
        break;
      }
      std::printf(
          "%-40s run %d: %.1f s simulated in %.2f s (%.1fx real time; process %.2f s, peak RSS %.1f MB)\n",
          label.c_str(), r + 1, simulated, run_wall, factor, wall, rss);
      factors.push_back(factor);
      walls.push_back(run_wall);
      fs::remove_all(dir);
    }
    if (factors.empty()) continue;
    if (c.max_peak_rss_mb > 0) {
      const bool met = peak_rss_mb < c.max_peak_rss_mb;
      std::printf("%-40s target peak RSS < %.0f MB: %s (%.1f MB)\n", label.c_str(), c.max_peak_rss_mb,
                  met ? "met" : "MISSED", peak_rss_mb);
      if (!met) status = 1;
    }
    std::string all;
    for (std::size_t k = 0; k < factors.size(); ++k)
      all += fmt::format("{}{:.2f}", k ? ", " : "", factors[k]);
    out += fmt::format(
        "{}  {{\"scenario\": \"{}\", \"mode\": \"{}\", \"realtime_factor\": {:.2f}, \"wall_s\": {:.3f}, "
        "\"simulated_s\": {}, \"runs\": {}, \"realtime_factors\": [{}], \"peak_rss_mb\": {:.1f}}}",
        first ? "" : ",\n", c.scenario, c.mode, Median(factors), Median(walls), simulated, factors.size(),
        all, peak_rss_mb);
    first = false;
  }
  out += "\n]\n";
  fs::remove_all(tmp);
  std::printf("%s", out.c_str());
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out;
  }
  return status;
}
