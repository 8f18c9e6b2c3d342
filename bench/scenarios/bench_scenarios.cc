// The ready scenarios run whole: `fast run` (the real command, as a user runs it) on each
// configuration below, `--repeats N` times (median quoted), reading realtime_factor and wall_s from
// the run's summary.json. Configurations whose scenario file is not in this tree are skipped, and
// one that fails is reported with its exit status and fails the benchmark.
//
//   bench_scenarios [--json PATH] [--repeats N] [--only SUBSTRING] [--duration S]
//
// Rows: {"scenario", "mode", "realtime_factor", "wall_s", "simulated_s", "runs", "realtime_factors"}.
// The run's own figure: simulated seconds over the wall time of the run itself (load, set-up and
// writing the run directory excluded; `fast run`'s summary measures it), and the process's whole
// wall time beside it.
#include <fmt/format.h>
#include <spawn.h>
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
};

using fast::bench::Field;
using fast::bench::Median;
using fast::bench::Now;
using fast::bench::Spawn;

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
    double simulated = 0;
    for (int r = 0; r < repeats; ++r) {
      const fs::path dir = tmp / fmt::format("{}-{}-{}", c.scenario, c.mode, r);
      std::vector<std::string> cmd = {FAST_EXECUTABLE, "run", file.string(), "--out", dir.string()};
      if (duration > 0) cmd.insert(cmd.end(), {"--duration", fmt::format("{}", duration)});
      cmd.insert(cmd.end(), c.args.begin(), c.args.end());
      const double t0 = Now();
      const int rc = Spawn(cmd);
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
      std::printf("%-40s run %d: %.1f s simulated in %.2f s (%.1fx real time; process %.2f s)\n",
                  label.c_str(), r + 1, simulated, run_wall, factor, wall);
      factors.push_back(factor);
      walls.push_back(run_wall);
      fs::remove_all(dir);
    }
    if (factors.empty()) continue;
    std::string all;
    for (std::size_t k = 0; k < factors.size(); ++k)
      all += fmt::format("{}{:.2f}", k ? ", " : "", factors[k]);
    out += fmt::format(
        "{}  {{\"scenario\": \"{}\", \"mode\": \"{}\", \"realtime_factor\": {:.2f}, \"wall_s\": {:.3f}, "
        "\"simulated_s\": {}, \"runs\": {}, \"realtime_factors\": [{}]}}",
        first ? "" : ",\n", c.scenario, c.mode, Median(factors), Median(walls), simulated, factors.size(),
        all);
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
