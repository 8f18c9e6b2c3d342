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

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

fs::path Dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("realtime_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Ran {
  int code = -1;
  std::string log;
  double wall_s = 0;
};

Ran Fast(const std::string& args, const fs::path& log, const std::string& env = "") {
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

const std::string kFct = std::string(FAST_SCENARIOS) + "/fct.yaml";

// No shared-memory object of a run is left behind.
int LeftoverShm() {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("fast.p", 0) == 0 || f.rfind("fast-hydra-", 0) == 0) ++n;
  }
  return n;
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

}  // namespace
