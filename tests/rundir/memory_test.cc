// Telemetry streams to disk and leaves memory as the run goes: scenarios/fct.yaml (three robots
// with flight software, a telemetry row of about 1.3 kB per robot every 100 ms) run through
// fast::run::Run for 10 and 120 simulated minutes, each in a child process of its own, whose peak
// resident set (wait4's ru_maxrss) must stay low. Held in memory, the long run's rows alone were
// about 200 MB, and writing them at the end took more again.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "fast/run/run.h"
#include "fast/scenario/scenario.h"
#include "fast_cli.h"

namespace {

namespace fs = std::filesystem;

// The peak resident set (MB) of a child process that runs fct.yaml for `duration_s` into `out`.
double PeakRssOfARun(double duration_s, const fs::path& out) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    auto spec = fast::scenario::LoadScenario(std::string(FAST_SOURCE_DIR) + "/scenarios/fct.yaml");
    if (!spec.ok()) ::_exit(2);
    fast::run::RunOptions o;
    o.out_dir = out;
    o.duration_s = duration_s;
    auto r = fast::run::Run(*spec, o);
    if (!r.ok()) std::fprintf(stderr, "%s\n", r.error().message.c_str());
    ::_exit(r.ok() && r->ended == "completed" ? 0 : 1);
  }
  int status = 0;
  rusage ru{};
  ::wait4(pid, &status, 0, &ru);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // kB on Linux
}

TEST(RunDirMemory, ALongRunsPeakMemoryStaysFlat) {
  const fs::path d = fast::testing::FreshDir("rundir_memory_test", "fct");
  const double short_mb = PeakRssOfARun(600, d / "short");
  const double long_mb = PeakRssOfARun(7200, d / "long");
  std::printf("peak resident set: 600 s %.1f MB, 7200 s %.1f MB\n", short_mb, long_mb);
  // Measured on the 2-core VM: 600 s 12.7 MB, 7200 s 37.3 MB (what stays in memory grows by about
  // 40 bytes a telemetry row: the formation samples and integrator time errors the summary needs).
  // Rows held in memory, the 7200 s run needed over 200 MB before writing its files.
  EXPECT_LT(long_mb, 75.0);
  EXPECT_LT(long_mb - short_mb, 50.0);
  // The long run's telemetry is all on disk: the header and a row every 100 ms, the end's included.
  const std::string csv = fast::testing::Slurp(d / "long/telemetry/robot1.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 72002);
}

}  // namespace
