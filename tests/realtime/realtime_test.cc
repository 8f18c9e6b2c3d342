// Distributed real time as a user runs it: `fast run SCENARIO --mode realtime --processes`, one
// `fast spacecraft` process per spacecraft paced by this host's clock from the head node's PPS
// epoch, ISC and relative-sensor states between the processes as they happen, the head node's pulses
// over HYDRA (shm on one host). The figures asserted are those summary.json reports: every tick of
// every spacecraft counted and paced, the pulses received and none lost, the formation held and the
// clocks estimated as in lockstep; a spacecraft process killed with SIGKILL is reported at once and
// the others finish on time. These tests run alone (RUN_SERIAL): real time on two cores shared with
// other tests would measure the other tests.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "fast_cli.h"
#include "network_namespace.h"

namespace {

namespace fs = std::filesystem;

fs::path Dir(const std::string& name) {
  return fast::testing::FreshDir("realtime_test", name);
}
using fast::testing::Ran;
using fast::testing::Slurp;
Ran Fast(const std::string& args, const fs::path& log, const std::string& env = "") {
  return fast::testing::RunFast(args, log, env);
}

const std::string kFct = std::string(FAST_SCENARIOS) + "/fct.yaml";

int LeftoverShm() {
  return fast::testing::RunShmObjects();
}

TEST(RealtimeProcesses, FctWithFlightSoftwareProcessesHoldsTheFormationOnTheWallClock) {
  const fs::path out = Dir("fct");
  const int shm_before = LeftoverShm();
  const Ran r = Fast(
      "run " + kFct + " --mode realtime --processes --fsw-processes --duration 150 --out " + out.string(),
      out.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(s["mode"].as<std::string>(), "realtime");
  EXPECT_EQ(s["timing"].as<std::string>(), "local");
  // 150 s of the wall clock (from the PPS epoch), not less.
  EXPECT_GE(s["wall_s"].as<double>(), 149.0);
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    EXPECT_FALSE(sc["lost"].as<bool>()) << name;
    const YAML::Node rt = sc["realtime"];
    ASSERT_TRUE(rt.IsMap()) << name << ": no real-time figures";
    // Every tick paced and counted: one wake per tick.
    EXPECT_EQ(rt["wakes"].as<std::int64_t>(), sc["ticks"].as<std::int64_t>()) << name;
    EXPECT_GT(sc["ticks"].as<std::int64_t>(), 149000) << name;
    EXPECT_GE(rt["lateness_max_us"].as<double>(), rt["lateness_p99_us"].as<double>()) << name;
    const YAML::Node pps = rt["pps"];
    ASSERT_TRUE(pps.IsMap()) << name << ": no PPS figures";
    // Pulses 0..150 are sent; the first arrives before the run starts, the last may come after it.
    EXPECT_GE(pps["received"].as<std::int64_t>(), 149) << name;
    EXPECT_EQ(pps["lost"].as<std::int64_t>(), 0) << name;
    EXPECT_GT(pps["latency_p50_us"].as<double>(), 0) << name;
    EXPECT_GE(pps["latency_max_us"].as<double>(), pps["latency_p99_us"].as<double>()) << name;
  }
  ASSERT_TRUE(s["pps"].IsMap());
  EXPECT_EQ(s["pps"]["lost"].as<std::int64_t>(), 0);
  // The formation and the clocks as the flight software holds them in lockstep.
  EXPECT_LT(s["formation"]["rms_error_m"].as<double>(), 5e-3);
  EXPECT_GT(s["clock_sync"]["offset_estimates"].as<std::int64_t>(), 0);
  EXPECT_LT(s["clock_sync"]["max_offset_estimate_error_s"].as<double>(), 5e-4);
  // The end table shows the real-time figures.
  EXPECT_NE(r.log.find("wake lateness p50/p99/max us"), std::string::npos) << r.log;
  EXPECT_NE(r.log.find("latency p50/p99/max us"), std::string::npos) << r.log;
  EXPECT_EQ(LeftoverShm(), shm_before);
}

TEST(RealtimeProcesses, AKilledSpacecraftProcessIsReportedAtOnceAndTheOthersFinishOnTime) {
  const fs::path out = Dir("kill");
  const Ran r = Fast("run " + kFct + " --mode realtime --processes --duration 12 --out " + out.string(),
                     out.string() + ".log", "FAST_TEST_ABORT_SPACECRAFT=robot2:5000");
  ASSERT_EQ(r.code, 0) << r.log;
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  bool robot2_lost = false;
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    if (name == "robot2") {
      robot2_lost = sc["lost"].as<bool>();
      continue;
    }
    EXPECT_FALSE(sc["lost"].as<bool>()) << name;
    EXPECT_GT(sc["ticks"].as<std::int64_t>(), 11900) << name;
    EXPECT_EQ(sc["realtime"]["wakes"].as<std::int64_t>(), sc["ticks"].as<std::int64_t>()) << name;
  }
  EXPECT_TRUE(robot2_lost);
  // The others saw it go within 300 ms of its last tick (5 s), on their own clocks.
  std::ifstream events(out / "events.jsonl");
  std::string line;
  int reports = 0;
  while (std::getline(events, line)) {
    const YAML::Node e = YAML::Load(line);
    if (e["kind"].as<std::string>() != "peer_lost") continue;
    ++reports;
    const double t = static_cast<double>(e["true_ns"].as<std::int64_t>()) * 1e-9;
    EXPECT_GE(t, 4.99) << line;
    EXPECT_LE(t, 5.3) << line;
  }
  EXPECT_GE(reports, 1);
  // They kept their pace: the run took its 12 s (and the start-up), not the peer timeout's 10 s more.
  EXPECT_LT(s["wall_s"].as<double>(), 13.0);
}

// Several hosts' way, on this one: `fast server --pps-run` is the head node, each `fast spacecraft
// --mode realtime` is started by hand (as `fast launch` writes them), `fast merge` joins the parts.
TEST(RealtimeProcesses, SpacecraftStartedByHandRunInRealTimeFromTheServersPps) {
  const fs::path out = Dir("byhand");
  const std::string fast = FAST_EXECUTABLE;
  const std::string server = "127.0.0.1:" + std::to_string(20000 + ::getpid() % 20000);
  std::string script = "set -u; \"" + fast + "\" server --listen " + server +
                       " --pps-period-ms 0 --pps-run byhand --pps-consumers 3 & s=$!; pids=();";
  for (const char* name : {"robot1", "robot2", "robot3"})
    script += " \"" + fast + "\" spacecraft " + kFct + " --name " + name + " --server " + server +
              " --run byhand --mode realtime --duration 8 --out " + out.string() + " & pids+=($!);";
  script += " st=0; for p in \"${pids[@]}\"; do wait $p || st=1; done; kill $s; wait $s; exit $st";
  const fs::path sh = out.string() + ".sh";
  std::ofstream(sh) << script << "\n";
  const Ran r = Fast("merge " + out.string(), out.string() + ".merge.log",
                     "bash " + sh.string() + " > " + out.string() + ".log 2>&1 &&");
  ASSERT_EQ(r.code, 0) << Slurp(out.string() + ".log") << r.log;
  EXPECT_NE(Slurp(out.string() + ".log").find("head node: PPS of run 'byhand' from epoch"),
            std::string::npos);
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(s["mode"].as<std::string>(), "realtime");
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    EXPECT_FALSE(sc["lost"].as<bool>()) << name;
    EXPECT_GT(sc["ticks"].as<std::int64_t>(), 7900) << name;
    ASSERT_TRUE(sc["realtime"]["pps"].IsMap()) << name;
    EXPECT_GE(sc["realtime"]["pps"]["received"].as<std::int64_t>(), 7) << name;
    EXPECT_EQ(sc["realtime"]["pps"]["lost"].as<std::int64_t>(), 0) << name;
  }
}

// fct.yaml with robot3's SCLK on this host's CLOCK_REALTIME and +50 ppm dialled in (robot1 and
// robot2 keep their synthetic oscillators), robot1 and robot3 sensing each other with their relative
// sensors (10 Hz), written beside the run with absolute vehicle paths.
fs::path HostClockScenario(const fs::path& dir) {
  std::string text = Slurp(kFct);
  const std::string vehicles = "../vehicles/", absolute = std::string(FAST_SCENARIOS) + "/../vehicles/";
  for (auto at = text.find(vehicles); at != std::string::npos; at = text.find(vehicles, at + absolute.size()))
    text.replace(at, vehicles.size(), absolute);
  const std::string robot1 = "clock: {offset_ms: 1.5, drift_ppm: 5, jitter_us: 1}";
  const std::string robot3 = "clock: {offset_ms: 4.2, drift_ppm: 20, jitter_us: 1}";
  const auto at1 = text.find(robot1);
  if (at1 == std::string::npos) return {};
  text.replace(at1, robot1.size(),
               robot1 + "\n    devices: {relative_sensor: {enabled: true, target_spacecraft: robot3}}");
  const auto at3 = text.find(robot3);
  if (at3 == std::string::npos) return {};
  text.replace(at3, robot3.size(),
               "clock: {offset_ms: 4.2, drift_ppm: 50, jitter_us: 1, source: host, timebase: realtime}\n"
               "    devices: {relative_sensor: {enabled: true, target_spacecraft: robot1}}");
  fs::create_directories(dir);
  const fs::path p = dir / "fct-host-clock.yaml";
  fast::testing::Spit(p, text);
  return p;
}

// The farthest a relative sensor's state was from its query time: a process whose first ticks run
// late reads its peer's state from up to that far ahead (measured: 27 ms at most in five runs).
constexpr double kRelativeAgeMaxMs = 60;

TEST(RealtimeProcesses, AClockOnItsHostTicksAtItsDialledRateAndReportsTheHostsNtpState) {
  const fs::path out = Dir("hostclock");
  const fs::path scenario = HostClockScenario(out.string() + ".in");
  ASSERT_FALSE(scenario.empty()) << "fct.yaml's robot3 clock line changed";
  // Lockstep's time is virtual: a host clock there is refused, naming the key.
  const Ran refused = Fast("run " + scenario.string() + " --duration 1 --out " + out.string() + ".lockstep",
                           out.string() + ".l.log");
  EXPECT_NE(refused.code, 0);
  EXPECT_NE(refused.log.find("spacecraft 'robot3': a clock with source: host runs only in real time"),
            std::string::npos)
      << refused.log;
  const Ran r =
      Fast("run " + scenario.string() + " --mode realtime --processes --duration 8 --out " + out.string(),
           out.string() + ".log");
  ASSERT_EQ(r.code, 0) << r.log;
  EXPECT_NE(
      r.log.find("spacecraft 'robot3': SCLK on the host's CLOCK_REALTIME, +50 ppm dialled in; host clock: "),
      std::string::npos)
      << r.log;
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    // Relative sensing between processes on clocks 45 ppm apart loses no sample, and the states
    // used are as old as their transport and publication make them.
    const YAML::Node rel = sc["relative"];
    if (name == "robot2") {
      EXPECT_TRUE(rel.IsNull()) << name;
    } else {
      ASSERT_TRUE(rel.IsMap()) << name;
      EXPECT_GE(rel["queries"].as<std::int64_t>(), 79) << name;
      EXPECT_EQ(rel["lost"].as<std::int64_t>(), 0) << name;
      EXPECT_LT(rel["age_max_ms"].as<double>(), kRelativeAgeMaxMs) << name;
    }
    const YAML::Node clock = sc["realtime"]["clock"];
    if (name != "robot3") {
      EXPECT_TRUE(clock.IsNull()) << name;
      continue;
    }
    ASSERT_TRUE(clock.IsMap()) << "robot3: no host clock figures";
    EXPECT_EQ(clock["source"].as<std::string>(), "host");
    EXPECT_EQ(clock["timebase"].as<std::string>(), "realtime");
    EXPECT_TRUE(clock["ntp"]["read"].as<bool>());  // ntp_adjtime with no modes needs no privilege
    EXPECT_EQ(clock["compensation_ppm"].as<double>(), 0.0);
  }
  // Robot3's ticks fall where CLOCK_REALTIME, at +50 ppm, reaches each register value: true time
  // (sclk - offset) / (1 + 50e-6) within the clock's 1 us jitter (4 sigma) and the reads of
  // CLOCK_REALTIME against CLOCK_MONOTONIC (measured: 3.3 us at most). Without the dialled-in rate the last
  // row would be 400 us off.
  std::ifstream csv(out / "telemetry" / "robot3.csv");
  std::string line;
  std::getline(csv, line);
  ASSERT_EQ(line.rfind("tick,true_ns,sclk_ns,integ_ns,wall_ns,", 0), 0u) << line;
  std::int64_t rows = 0;
  double worst_us = 0, last_true_s = 0;
  while (std::getline(csv, line)) {
    std::stringstream ls(line);
    std::string tick, true_ns, sclk_ns;
    std::getline(ls, tick, ',');
    std::getline(ls, true_ns, ',');
    std::getline(ls, sclk_ns, ',');
    const double t = std::stod(true_ns), sclk = std::stod(sclk_ns);
    worst_us = std::max(worst_us, std::abs(t - (sclk - 4.2e6) / (1 + 50e-6)) * 1e-3);
    last_true_s = t * 1e-9;
    ++rows;
  }
  EXPECT_GE(rows, 80);  // fct.yaml records 10 rows a second
  EXPECT_GT(last_true_s, 7.9);
  EXPECT_LT(worst_us, 30.0);
  RecordProperty("worst_us", std::to_string(worst_us));
}

// Three hosts as the paper's testbed had them, here three network namespaces joined by a bridge:
// the head node (`fast server --pps-run`) on host 0 with robot1, robot2 on host 1, robot3 on host 2;
// the pulses and the ISC messages cross between them over DDS.
TEST(RealtimeProcesses, ThreeHostsInNetworkNamespacesRunInRealTimeOverDds) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces (ip netns add)";
  fast::testing::NamespaceHosts hosts(3);
  ASSERT_TRUE(hosts.ok()) << "could not make three network namespaces and their bridge: " << hosts.why();
  const fs::path out = Dir("hosts");
  const std::string fast = FAST_EXECUTABLE;
  const std::string server = hosts.address(0) + ":7400";
  std::string script = "set -u; ip netns exec " + hosts.name(0) + " \"" + fast + "\" server --listen " +
                       server + " --pps-period-ms 0 --pps-run hosts --pps-consumers 3 & s=$!; pids=();";
  const char* names[3] = {"robot1", "robot2", "robot3"};
  for (int k = 0; k < 3; ++k)
    script += " ip netns exec " + hosts.name(k) + " \"" + fast + "\" spacecraft " + kFct + " --name " +
              names[k] + " --server " + server + " --run hosts --mode realtime --duration 10 --out " +
              out.string() + " > " + out.string() + "." + names[k] + ".log 2>&1 & pids+=($!);";
  script += " st=0; for p in \"${pids[@]}\"; do wait $p || st=1; done; kill $s; wait $s; exit $st";
  const fs::path sh = out.string() + ".sh";
  std::ofstream(sh) << script << "\n";
  const Ran r = Fast("merge " + out.string(), out.string() + ".merge.log",
                     "bash " + sh.string() + " > " + out.string() + ".log 2>&1 &&");
  ASSERT_EQ(r.code, 0) << Slurp(out.string() + ".log") << Slurp(out.string() + ".robot1.log")
                       << Slurp(out.string() + ".robot2.log") << Slurp(out.string() + ".robot3.log") << r.log;
  for (const char* name : names) {
    const std::string log = Slurp(out.string() + "." + name + ".log");
    EXPECT_NE(log.find("over dds"), std::string::npos) << name << ":\n" << log;
  }
  const YAML::Node s = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(s["mode"].as<std::string>(), "realtime");
  for (const auto& sc : s["spacecraft"]) {
    const std::string name = sc["name"].as<std::string>();
    EXPECT_FALSE(sc["lost"].as<bool>()) << name;
    EXPECT_GT(sc["ticks"].as<std::int64_t>(), 9900) << name;
    const YAML::Node rt = sc["realtime"];
    EXPECT_EQ(rt["wakes"].as<std::int64_t>(), sc["ticks"].as<std::int64_t>()) << name;
    ASSERT_TRUE(rt["pps"].IsMap()) << name;
    EXPECT_GE(rt["pps"]["received"].as<std::int64_t>(), 9) << name;
    EXPECT_EQ(rt["pps"]["lost"].as<std::int64_t>(), 0) << name;
    EXPECT_GT(rt["pps"]["latency_p50_us"].as<double>(), 0) << name;
    // ISC from the other hosts, with its transport latency measured.
    EXPECT_GT(rt["isc"]["received"].as<std::int64_t>(), 0) << name;
    EXPECT_GT(rt["isc"]["latency_p50_us"].as<double>(), 0) << name;
  }
  RecordProperty("robot2_pps_latency_p50_us",
                 s["spacecraft"][1]["realtime"]["pps"]["latency_p50_us"].as<std::string>());
}

}  // namespace
