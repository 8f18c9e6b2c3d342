#include "fast/run/run.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace fast::run {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

scenario::FormationSpec Load() {
  auto s = scenario::LoadScenario(std::string(FAST_RUN_TESTDATA) + "/two_robots.yaml");
  EXPECT_TRUE(s.ok()) << s.error().message;
  return *s;
}

RunOptions Opts(const fs::path& dir, int threads, std::optional<std::uint64_t> seed = std::nullopt) {
  RunOptions o;
  o.out_dir = dir;
  o.threads = threads;
  o.seed = seed;
  return o;
}

fs::path Dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fast_run_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TEST(Run, SameScenarioAndSeedGiveTheSameDigestOnAnyThreadCount) {
  const auto spec = Load();
  const RunOptions a = Opts(Dir("a"), 1), b = Opts(Dir("b"), 2);
  auto ra = fast::run::Run(spec, a), rb = fast::run::Run(spec, b);
  ASSERT_TRUE(ra.ok()) << ra.error().message;
  ASSERT_TRUE(rb.ok()) << rb.error().message;
  EXPECT_EQ(ra->telemetry_sha256.size(), 64u);
  EXPECT_EQ(ra->telemetry_sha256, rb->telemetry_sha256);
  // The digest is of the files as written, wall column aside: the CSVs are byte-identical too.
  for (const char* f :
       {"telemetry/robot1.csv", "telemetry/robot2.csv", "events.jsonl", "scenario.resolved.yaml"})
    EXPECT_EQ(Slurp(a.out_dir / f), Slurp(b.out_dir / f)) << f;
  // Another seed: other noise, other digest.
  const RunOptions c = Opts(Dir("c"), 2, 12);
  auto rc = fast::run::Run(spec, c);
  ASSERT_TRUE(rc.ok());
  EXPECT_NE(rc->telemetry_sha256, ra->telemetry_sha256);
  EXPECT_EQ(rc->seed, 12u);
  for (const auto& d : {a.out_dir, b.out_dir, c.out_dir}) fs::remove_all(d);
}

TEST(Run, WritesTheRunDirectory) {
  const auto spec = Load();
  const RunOptions o = Opts(Dir("dir"), 2);
  auto r = fast::run::Run(spec, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  // Local clocks: tick n falls at n ms / (1 + d), so in 4 s robot1 (+80 ppm) runs ticks 0..4000 and
  // robot2 (-60 ppm) 0..3999; a row every 10th tick: a header and 401 rows for robot1.
  const std::string csv = Slurp(o.out_dir / "telemetry/robot1.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 401);
  EXPECT_EQ(csv.rfind("tick,true_ns,sclk_ns,integ_ns,wall_ns,", 0), 0u);
  EXPECT_EQ(r->spacecraft[0].ticks, 4001);  // ticks 0..4000 fall before 4 s at +80 ppm (4000.32)
  EXPECT_EQ(r->spacecraft[1].ticks, 4000);  // 0..3999 at -60 ppm (3999.76)
  EXPECT_EQ(r->spacecraft[0].interrupts, 401);
  // PPS keeps both time frames within the first second's uncorrected drift plus jitter.
  EXPECT_LT(r->max_offset_estimate_error_s, 80e-6 + 8e-6 + 1e-9);
  EXPECT_GT(r->max_offset_estimate_error_s, 0.0);
  // The 50 ms link (less its 4-sigma jitter bound of 8 ms: 42 ms) bounds the lockstep window below
  // the 100 ms relative-sensing period: 4 s / 42 ms = 95.2, so 96 exchanges.
  EXPECT_EQ(r->windows, 96);
  // The fault's start and end, at its times, in the event log.
  EXPECT_EQ(Slurp(o.out_dir / "events.jsonl"),
            "{\"t_s\": 1.5, \"true_ns\": 1500000000, \"spacecraft\": \"robot1\", \"kind\": \"fault_start\", "
            "\"detail\": {\"device\": \"gyro\", \"fault\": \"bias_step\"}}\n"
            "{\"t_s\": 3, \"true_ns\": 3000000000, \"spacecraft\": \"robot1\", \"kind\": \"fault_end\", "
            "\"detail\": {\"device\": \"gyro\", \"fault\": \"bias_step\"}}\n");
  const std::string summary = Slurp(o.out_dir / "summary.json");
  EXPECT_NE(summary.find("\"telemetry_sha256\": \"" + r->telemetry_sha256 + "\""), std::string::npos);
  EXPECT_NE(summary.find("\"mode\": \"lockstep\""), std::string::npos);
  // The resolved scenario reads back to the spec that ran.
  auto back = scenario::LoadScenario((o.out_dir / "scenario.resolved.yaml").string());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == spec);
  fs::remove_all(o.out_dir);
}

}  // namespace
}  // namespace fast::run
