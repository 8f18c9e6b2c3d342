#include "fast/run/run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "fast/run/fsw_hosting.h"

namespace fast::run {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

scenario::FormationSpec Load(const std::string& file = "two_robots.yaml") {
  auto s = scenario::LoadScenario(std::string(FAST_RUN_TESTDATA) + "/" + file);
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
  EXPECT_LT(r->max_integrator_time_error_s, 80e-6 + 8e-6 + 1e-9);
  EXPECT_GT(r->max_integrator_time_error_s, 0.0);
  // No flight software: no offset estimates, no synchronised events (null in the summary).
  EXPECT_EQ(r->max_offset_estimate_error_s, -1.0);
  EXPECT_EQ(r->offset_estimates, 0);
  // The 50 ms link (less its 4-sigma jitter bound of 8 ms: 42 ms) bounds the lockstep window below
  // the 100 ms relative-sensing period: 4 s / 42 ms = 95.2, so 96 exchanges.
  EXPECT_EQ(r->windows, 96);
  EXPECT_EQ(r->window_ms, 42);
  EXPECT_EQ(r->step_ms, 42);
  EXPECT_EQ(r->schedule, "lockstep window 42 ms");  // no coupling cluster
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

// The formation error against the plan, computed here from the plan's definition (scenario.h) for
// robots whose motion is known exactly: robot1 and robot2 at rest, robot3 rolling at 0.2 m/s,
// while the plan rotates the formation by 90 degrees over [2, 4) s.
TEST(Run, FormationErrorAndTheWallAgainstTheirDefinitions) {
  const auto spec = Load("formation.yaml");
  const RunOptions o = Opts(Dir("formation"), 2);
  auto r = fast::run::Run(spec, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_TRUE(r->formation);
  double sq = 0, mx = 0, last = 0;
  int n = 0;
  for (int tick = 1000; tick < 5000; tick += 100) {  // 10 Hz samples from settling_s = 1 s
    const double t = tick * 1e-3;
    const double tau = std::clamp((t - 2.0) / 2.0, 0.0, 1.0);
    const double th = 0.5 * (1 - std::cos(std::numbers::pi * tau)) * std::numbers::pi / 2;
    const double c = std::cos(th), s = std::sin(th);
    const double e2x = -1.97 + 2 * c, e2y = 0.04 + 2 * s;               // robot2 - robot1, against the plan
    const double e3x = -1 + c - 2 * s, e3y = -2 - 0.2 * t + s + 2 * c;  // robot3 - robot1
    const double e = std::sqrt((e2x * e2x + e2y * e2y + e3x * e3x + e3y * e3y) / 2);
    sq += e * e;
    mx = std::max(mx, e);
    last = e;
    ++n;
  }
  EXPECT_EQ(r->formation_samples, n);
  EXPECT_NEAR(r->formation_rms_error_m, std::sqrt(sq / n), 1e-9);
  EXPECT_NEAR(r->formation_max_error_m, mx, 1e-9);
  EXPECT_NEAR(r->formation_final_error_m, last, 1e-9);
  // robot3 reaches 2.45 m at 2.25 s: the first 10 Hz sample at or past it is 2.3 s.
  EXPECT_TRUE(r->spacecraft[2].reached_wall);
  EXPECT_FALSE(r->spacecraft[0].reached_wall);
  EXPECT_NEAR(r->spacecraft[2].max_radius_m, 2 + 0.2 * 4.9, 1e-9);
  const std::string ev = Slurp(o.out_dir / "events.jsonl");
  EXPECT_NE(ev.find("{\"t_s\": 2.3, \"true_ns\": 2300000000, \"spacecraft\": \"robot3\", \"kind\": \"wall\""),
            std::string::npos)
      << ev;
  const std::string summary = Slurp(o.out_dir / "summary.json");
  EXPECT_NE(summary.find("\"formation\": {\"rms_error_m\": "), std::string::npos) << summary;
  auto back = scenario::LoadScenario((o.out_dir / "scenario.resolved.yaml").string());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == spec);
  fs::remove_all(o.out_dir);
}

// The command line a hosted program gets: the run's own options, the plan, then the parameters.
TEST(Run, FlightSoftwareArgumentsFromTheScenario) {
  auto spec = Load("formation.yaml");
  spec.spacecraft[1].fsw.rate_dividers["attitude"] = 50;
  auto a = FswArguments(spec, 1, "/fast.r1.robot2.rmem", "fct_robot");
  ASSERT_TRUE(a.ok()) << a.error().message;
  const std::vector<std::string> want = {"--block",     "/fast.r1.robot2.rmem",
                                         "--interface", "fct_robot",
                                         "--id",        "1",
                                         "--count",     "3",
                                         "--rti-hz",    "100",
                                         "--leader",    "0",
                                         "--centre",    "0,0,0",
                                         "--slot",      "0:1,0,0",
                                         "--slot",      "1:-1,0,0",
                                         "--slot",      "2:0,-2,0",
                                         "--manoeuvre", "rotate:2:2:90",
                                         "--rate",      "attitude:20"};
  EXPECT_EQ(*a, want);
  auto h = Load("rate_damping.yaml");
  auto b = FswArguments(h, 0, "/x", "fct_robot");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(std::vector<std::string>(b->end() - 4, b->end()),
            (std::vector<std::string>{"--interface", "fct_robot", "--gain", "30"}));
}

// Rate damping hosted as a thread and as a process (`fast fsw`): the platform's rates decay as
// the closed loop predicts, and both hostings give the same telemetry bit for bit.
TEST(Run, HostedFlightSoftwareClosesTheLoopTheSameAsThreadOrProcess) {
  const auto spec = Load("rate_damping.yaml");
  RunOptions t = Opts(Dir("fsw_thread"), 2);
  RunOptions p = Opts(Dir("fsw_process"), 2);
  p.fsw_process_host = FAST_EXECUTABLE;
  p.fsw_processes = true;
  auto rt = fast::run::Run(spec, t);
  ASSERT_TRUE(rt.ok()) << rt.error().message;
  auto rp = fast::run::Run(spec, p);
  ASSERT_TRUE(rp.ok()) << rp.error().message;
  EXPECT_EQ(rt->telemetry_sha256, rp->telemetry_sha256);
  EXPECT_TRUE(rt->spacecraft[0].fsw);
  EXPECT_FALSE(rt->spacecraft[1].fsw);
  EXPECT_EQ(rt->spacecraft[0].fsw_missed_interrupts, 0);
  EXPECT_EQ(rt->spacecraft[0].interrupts, 301);
  // The platform's yaw rate (bearing u[2], the last speed) against exp(-K t / I_zz): the wheels
  // give -K w on the body; I_zz of the platform about the bearing plus the wheels' carriage.
  const std::string csv = Slurp(t.out_dir / "telemetry/robot1.csv");
  std::istringstream in(csv);
  std::string header, line, last;
  std::getline(in, header);
  while (std::getline(in, line)) last = line;
  std::vector<std::string> cols, vals;
  for (std::istringstream h(header); std::getline(h, line, ',');) cols.push_back(line);
  for (std::istringstream v(last); std::getline(v, line, ',');) vals.push_back(line);
  ASSERT_EQ(cols.size(), vals.size());
  // u columns: floor (3), lift (1), bearing (3): the bearing's yaw rate is u6.
  const auto at = std::find(cols.begin(), cols.end(), "u6");
  ASSERT_NE(at, cols.end());
  const double w_end = std::stod(vals[static_cast<std::size_t>(at - cols.begin())]);
  EXPECT_GT(w_end, 0.0);
  EXPECT_LT(w_end, 0.02 * 0.5);  // at least halved in 3 s by K = 30 N m s/rad
  for (const auto& d : {t.out_dir, p.out_dir}) fs::remove_all(d);
}

}  // namespace
}  // namespace fast::run
