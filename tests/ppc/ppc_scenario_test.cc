// Flight software on the flight processor through the run layer: `fsw: {arch: ppc}`
// starts the program from the PowerPC build of fsw/ (<build>/fsw/ppc/fsw-ppc) under qemu-ppc, with
// the same command line as the native program (FswArguments), as a process of its own.
//   - rate damping (src/fast/run/testdata/rate_damping.yaml) on PowerPC closes the loop with the
//     native thread's telemetry, bit for bit;
//   - the FCT formation holds with the leader on PowerPC and two native followers
//     (fct_one_ppc.yaml: 300 s, one rotation), the same digest as all native;
//   - a PowerPC flight-software process killed mid-run: fsw_lost in events.jsonl, the run goes on;
//   - scenarios/fct-ppc.yaml (fct.yaml with every robot on PowerPC) gives fct.yaml's
//     telemetry_sha256 (the first kPpcFctSeconds = 60 s here; FAST_PPC_FCT_S sets another length,
//     e.g. 1800 for the whole run).
// No FSW process is left behind and the blocks are gone after each run.
#include <dirent.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fast/run/fsw_hosting.h"
#include "fast/run/run.h"

namespace {

namespace fs = std::filesystem;
using fast::run::RunOptions;
using fast::run::RunSummary;
using fast::scenario::FormationSpec;
using fast::scenario::FswSpec;

constexpr double kPpcFctSeconds = 60;

// "" when the tests can run; else why they skip. Fails (not skips) when the build made the
// PowerPC flight software but it is missing.
std::string Unavailable() {
  if (!FAST_FSW_PPC_BUILT) return "this build has no PowerPC flight software (no powerpc-linux-gnu-gcc)";
  auto t = fast::run::FindFswPpcTools({});
  if (t.ok()) return "";
  if (t.error().message.find("qemu-ppc") != std::string::npos) return t.error().message;
  ADD_FAILURE() << t.error().message;
  return "missing";
}

#define SKIP_WITHOUT_PPC()                                                        \
  do {                                                                            \
    if (const std::string why = Unavailable(); !why.empty()) GTEST_SKIP() << why; \
  } while (0)

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

fs::path Dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fast_ppc_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

FormationSpec Load(const std::string& file) {
  auto s = fast::scenario::LoadScenario(file);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return s.ok() ? *s : FormationSpec{};
}

void SetArch(FormationSpec& s, FswSpec::Arch a) {
  for (auto& sc : s.spacecraft)
    if (!sc.fsw.program.empty()) sc.fsw.arch = a;
}

// Our child processes whose command line mentions `what` (the run's FSW processes).
std::vector<int> Children(const std::string& what) {
  std::vector<int> pids;
  DIR* d = ::opendir("/proc");
  if (d == nullptr) return pids;
  while (dirent* e = ::readdir(d)) {
    const int pid = std::atoi(e->d_name);
    if (pid <= 0) continue;
    const std::string stat = Slurp(fs::path("/proc") / e->d_name / "stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    std::string state;
    int ppid = 0;
    rest >> state >> ppid;
    if (ppid != ::getpid() || state == "Z") continue;
    std::string cmd = Slurp(fs::path("/proc") / e->d_name / "cmdline");
    for (char& c : cmd)
      if (c == '\0') c = ' ';
    if (cmd.find(what) != std::string::npos) pids.push_back(pid);
  }
  ::closedir(d);
  return pids;
}

// Blocks of this process's runs (/fast.r<pid>.<spacecraft>.rmem) left in /dev/shm.
std::vector<std::string> Blocks() {
  std::vector<std::string> left;
  const std::string prefix = "fast.r" + std::to_string(::getpid()) + ".";
  for (const auto& e : fs::directory_iterator("/dev/shm"))
    if (e.path().filename().string().rfind(prefix, 0) == 0) left.push_back(e.path().filename());
  return left;
}

RunSummary RunIt(const FormationSpec& spec, const fs::path& out, double duration_s = 0,
                 std::function<void(const fast::run::Progress&)> progress = {}) {
  RunOptions o;
  o.out_dir = out;
  o.threads = 1;
  if (duration_s > 0) o.duration_s = duration_s;
  if (progress) {
    o.progress = std::move(progress);
    o.progress_period_s = 0.5;
  }
  auto r = fast::run::Run(spec, o);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  EXPECT_TRUE(Children("fsw-ppc").empty()) << "a PowerPC FSW process outlived the run";
  EXPECT_TRUE(Blocks().empty()) << "a block outlived the run";
  return r.ok() ? *r : RunSummary{};
}

void Print(const char* what, const RunSummary& s) {
  std::printf("[measured] %s: %.0f s in %.2f s (%.1fx real time), telemetry_sha256 %s\n", what, s.duration_s,
              s.wall_s, s.realtime_factor, s.telemetry_sha256.c_str());
}

TEST(PpcScenario, RateDampingOnPowerPcGivesTheNativeTelemetryBitForBit) {
  SKIP_WITHOUT_PPC();
  FormationSpec spec = Load(FAST_RUN_TESTDATA "/rate_damping.yaml");
  const fs::path nd = Dir("rd_native"), pd = Dir("rd_ppc");
  const RunSummary n = RunIt(spec, nd);
  SetArch(spec, FswSpec::Arch::kPpc);
  const RunSummary p = RunIt(spec, pd);
  Print("rate_damping.yaml native", n);
  Print("rate_damping.yaml ppc", p);
  ASSERT_EQ(p.spacecraft.size(), 2u);
  EXPECT_TRUE(p.spacecraft[0].fsw);
  EXPECT_EQ(p.spacecraft[0].interrupts, 301);
  EXPECT_EQ(p.spacecraft[0].fsw_missed_interrupts, 0);
  EXPECT_FALSE(p.telemetry_sha256.empty());
  EXPECT_EQ(p.telemetry_sha256, n.telemetry_sha256);
  EXPECT_EQ(Slurp(pd / "scenario.resolved.yaml").find("arch: ppc") != std::string::npos, true);
  for (const auto& d : {nd, pd}) fs::remove_all(d);
}

TEST(PpcScenario, FormationHoldsWithTheLeaderOnPowerPcAndTwoNativeFollowers) {
  SKIP_WITHOUT_PPC();
  FormationSpec spec = Load(PPC_TESTDATA "/fct_one_ppc.yaml");
  ASSERT_EQ(spec.spacecraft.size(), 3u);
  ASSERT_EQ(spec.spacecraft[0].fsw.arch, FswSpec::Arch::kPpc);
  const fs::path pd = Dir("fct1"), nd = Dir("fct1_native");
  const RunSummary s = RunIt(spec, pd);
  Print("fct_one_ppc.yaml (robot1 on PowerPC)", s);
  std::printf(
      "[measured]   formation rms %.4f max %.4f m, clock estimates within %.1f us, starts within %.1f us\n",
      s.formation_rms_error_m, s.formation_max_error_m, s.max_offset_estimate_error_s * 1e6,
      s.event_skew_s * 1e6);
  ASSERT_TRUE(s.formation);
  EXPECT_LT(s.formation_rms_error_m, 0.05);  // the target of tests/fct
  EXPECT_LT(s.formation_max_error_m, 0.01);
  EXPECT_GT(s.formation_samples, 0);
  ASSERT_EQ(s.spacecraft.size(), 3u);
  for (const auto& sc : s.spacecraft) {
    EXPECT_TRUE(sc.fsw) << sc.name;
    EXPECT_EQ(sc.fsw_missed_interrupts, 0) << sc.name;
    EXPECT_FALSE(sc.reached_wall) << sc.name;
    EXPECT_GT(sc.messages_sent, 0) << sc.name;
  }
  // The rotation started on all three at one true time: the leader's command and the clock
  // estimates crossed between the PowerPC and native flight software.
  EXPECT_EQ(s.synchronised_events, 1);
  EXPECT_GE(s.event_skew_s, 0);
  EXPECT_LT(s.event_skew_s, 2e-3);
  EXPECT_GT(s.offset_estimates, 0);
  EXPECT_LT(s.max_offset_estimate_error_s, 0.5e-3);
  // The same scenario with the leader native: the same telemetry.
  SetArch(spec, FswSpec::Arch::kNative);
  const RunSummary n = RunIt(spec, nd);
  Print("fct_one_ppc.yaml all native", n);
  EXPECT_EQ(s.telemetry_sha256, n.telemetry_sha256);
  for (const auto& d : {pd, nd}) fs::remove_all(d);
}

TEST(PpcScenario, AKilledPowerPcFlightSoftwareProcessIsReportedAndTheRunGoesOn) {
  SKIP_WITHOUT_PPC();
  FormationSpec spec = Load(FAST_RUN_TESTDATA "/rate_damping.yaml");
  SetArch(spec, FswSpec::Arch::kPpc);
  const fs::path d = Dir("kill");
  int killed = 0;
  const RunSummary s = RunIt(spec, d, 0, [&](const fast::run::Progress& p) {
    if (p.sim_s < 1.0 || killed != 0) return;
    for (int pid : Children("fsw-ppc")) {
      ::kill(pid, SIGKILL);
      killed = pid;
    }
  });
  ASSERT_NE(killed, 0) << "no PowerPC FSW process found to kill";
  EXPECT_EQ(s.duration_s, 3);
  ASSERT_EQ(s.spacecraft.size(), 2u);
  EXPECT_GT(s.spacecraft[0].fsw_missed_interrupts, 150);  // killed at 1 s of 3, 100 RTIs a second
  const std::string events = Slurp(d / "events.jsonl");
  const auto at = events.find("fsw_lost");
  ASSERT_NE(at, std::string::npos) << events;
  const std::string line =
      events.substr(events.rfind('\n', at) + 1, events.find('\n', at) - events.rfind('\n', at) - 1);
  EXPECT_NE(line.find("flight software 'rate_damping' lost"), std::string::npos) << line;
  EXPECT_NE(line.find("the program ended: killed by signal 9"), std::string::npos) << line;
  EXPECT_NE(line.find("robot1"), std::string::npos) << line;
  std::printf("[measured] killed PowerPC FSW (pid %d): %s\n", killed, line.c_str());
  fs::remove_all(d);
}

// scenarios/fct-ppc.yaml is scenarios/fct.yaml but for `arch: ppc` on every robot (its name and
// description aside).
TEST(PpcScenario, FctPpcYamlIsFctYamlWithEveryRobotOnPowerPc) {
  FormationSpec ppc = Load(FAST_SCENARIOS "/fct-ppc.yaml");
  const FormationSpec native = Load(FAST_SCENARIOS "/fct.yaml");
  ASSERT_EQ(ppc.spacecraft.size(), 3u);
  for (const auto& sc : ppc.spacecraft) EXPECT_EQ(sc.fsw.arch, FswSpec::Arch::kPpc) << sc.name;
  SetArch(ppc, FswSpec::Arch::kNative);
  ppc.name = native.name;
  ppc.description = native.description;
  ppc.file = native.file;
  EXPECT_TRUE(ppc == native) << "scenarios/fct-ppc.yaml has drifted from scenarios/fct.yaml";
}

TEST(PpcScenario, FctWithEveryRobotOnPowerPcGivesTheNativeTelemetrySha256) {
  SKIP_WITHOUT_PPC();
  double seconds = kPpcFctSeconds;
  if (const char* v = std::getenv("FAST_PPC_FCT_S")) seconds = std::atof(v);
  const FormationSpec native = Load(FAST_SCENARIOS "/fct.yaml");
  const FormationSpec ppc = Load(FAST_SCENARIOS "/fct-ppc.yaml");
  ASSERT_EQ(native.timing.mode, fast::scenario::TimingSpec::Mode::kLockstep);
  const fs::path nd = Dir("fct_native"), pd = Dir("fct_ppc");
  const RunSummary n = RunIt(native, nd, seconds);
  const RunSummary p = RunIt(ppc, pd, seconds);
  Print("fct.yaml native", n);
  Print("fct.yaml ppc", p);
  for (const auto& sc : p.spacecraft) EXPECT_EQ(sc.fsw_missed_interrupts, 0) << sc.name;
  EXPECT_FALSE(p.telemetry_sha256.empty());
  EXPECT_EQ(p.telemetry_sha256, n.telemetry_sha256);
  if (p.telemetry_sha256 != n.telemetry_sha256) {
    // Where they part: the first differing line of each robot's telemetry.
    for (const char* r : {"robot1", "robot2", "robot3"}) {
      std::ifstream a(nd / "telemetry" / (std::string(r) + ".csv")),
          b(pd / "telemetry" / (std::string(r) + ".csv"));
      std::string la, lb;
      for (int row = 0; std::getline(a, la) && std::getline(b, lb); ++row)
        if (la != lb) {
          ADD_FAILURE() << r << " row " << row << ":\n native " << la << "\n ppc    " << lb;
          break;
        }
    }
  }
  for (const auto& d : {nd, pd}) fs::remove_all(d);
}

}  // namespace
