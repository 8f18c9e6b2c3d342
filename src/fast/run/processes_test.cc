// `fast run --processes` and `fast spacecraft` (processes.h): one process per spacecraft joined by
// HYDRA gives the run directory of the embedded run (the same telemetry digest, summary and event
// log but for the wall-clock figures); a killed spacecraft process is reported and the others
// finish; Ctrl-C stops every process; nothing is left running and no shared-memory object of the
// run is left after any of them. The last test runs the server and two spacecraft processes in two
// network namespaces joined by a bridge (dds between them); it needs root.
#include "fast/run/processes.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "fast/run/run.h"
#include "network_namespace.h"

extern char** environ;

namespace fast::run {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string Testdata(const std::string& file) {
  return std::string(FAST_RUN_TESTDATA) + "/" + file;
}

scenario::FormationSpec Load(const std::string& file) {
  auto s = scenario::LoadScenario(Testdata(file));
  EXPECT_TRUE(s.ok()) << s.error().message;
  return *s;
}

fs::path Dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("fast_processes_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

// summary.json without the lines that hold wall-clock figures.
std::string WithoutWall(const std::string& summary) {
  std::istringstream in(summary);
  std::string out;
  for (std::string l; std::getline(in, l);)
    if (l.find("\"wall_s\"") == std::string::npos && l.find("\"realtime_factor\"") == std::string::npos)
      out += l + "\n";
  return out;
}

// A process with its stdout and stderr in files.
class Proc {
 public:
  Proc(std::vector<std::string> args, const fs::path& log, std::vector<std::string> extra_env = {})
      : log_(log) {
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    env_ = std::move(extra_env);
    for (char** e = environ; *e; ++e) env_.emplace_back(*e);
    for (auto& e : env_) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    EXPECT_EQ(posix_spawnp(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data()), 0);
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Proc() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      Wait(5000);
    }
  }
  pid_t pid() const { return pid_; }
  // Exit code, 128 + signal, or -1 on timeout.
  int Wait(int timeout_ms) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (pid_ > 0) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -1;
  }
  std::string Log() const { return Slurp(log_); }

 private:
  fs::path log_;
  std::vector<std::string> env_;
  pid_t pid_ = -1;
};

// Processes whose command line contains `marker`.
std::vector<std::string> ProcessesWith(const std::string& marker) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string pid = e.path().filename().string();
    if (pid.empty() || !std::all_of(pid.begin(), pid.end(), ::isdigit)) continue;
    std::string cmd = Slurp(e.path() / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find(marker) != std::string::npos && std::stol(pid) != ::getpid())
      found.push_back(pid + ": " + cmd);
  }
  return found;
}

// Shared-memory objects of the run of `fast run` process `pid` (reflective memory and HYDRA rings).
std::vector<std::string> ShmOf(pid_t pid) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("fast.p" + std::to_string(pid) + ".", 0) == 0 ||
        n.rfind("fast-hydra-" + std::to_string(pid) + "-", 0) == 0)
      found.push_back(n);
  }
  return found;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "  " + x + "\n";
  return s;
}

// What every test checks after a `fast run --processes`: nothing of it is left.
void ExpectNothingLeft(pid_t run_pid, const fs::path& out) {
  // Processes reaped by their parents may take a moment to leave /proc.
  std::vector<std::string> left;
  for (int i = 0; i < 100; ++i) {
    left = ProcessesWith(out.string());
    auto fsw = ProcessesWith("/fast.p" + std::to_string(run_pid) + ".");
    left.insert(left.end(), fsw.begin(), fsw.end());
    if (left.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(left.empty()) << "still running:\n" << Join(left);
  EXPECT_TRUE(ShmOf(run_pid).empty()) << "left in /dev/shm:\n" << Join(ShmOf(run_pid));
}

struct Outcome {
  int code = -1;
  pid_t pid = -1;
  std::string log;
  double wall_s = 0;
};

Outcome FastRunProcesses(const std::string& scenario, const fs::path& out, std::vector<std::string> more = {},
                         std::vector<std::string> env = {}) {
  std::vector<std::string> args = {FAST_EXECUTABLE, "run",   Testdata(scenario),
                                   "--processes",   "--out", out.string()};
  args.insert(args.end(), more.begin(), more.end());
  const auto t0 = std::chrono::steady_clock::now();
  Proc p(args, out.string() + ".log", std::move(env));
  Outcome o;
  o.pid = p.pid();
  o.code = p.Wait(60000);
  o.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.log = p.Log();
  return o;
}

// The run directory of --processes against the embedded one: every file the same but the
// summary's wall-clock figures (telemetry in lockstep records wall_ns 0: byte-identical).
void ExpectSameRunDirectory(const scenario::FormationSpec& spec, const fs::path& a, const fs::path& b) {
  EXPECT_EQ(WithoutWall(Slurp(a / "summary.json")), WithoutWall(Slurp(b / "summary.json")));
  for (const char* f : {"events.jsonl", "scenario.resolved.yaml"}) EXPECT_EQ(Slurp(a / f), Slurp(b / f)) << f;
  for (const auto& s : spec.spacecraft) {
    const std::string csv = "telemetry/" + s.name + ".csv";
    EXPECT_FALSE(Slurp(a / csv).empty()) << csv;
    EXPECT_EQ(Slurp(a / csv), Slurp(b / csv)) << csv;
  }
}

TEST(Processes, TwoRobotsOneProcessEachGiveTheEmbeddedRunDirectory) {
  const auto spec = Load("two_robots.yaml");
  RunOptions eo;
  eo.out_dir = Dir("two_embedded");
  eo.threads = 1;
  const auto t0 = std::chrono::steady_clock::now();
  auto embedded = fast::run::Run(spec, eo);
  const double embedded_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(embedded.ok()) << embedded.error().message;
  const fs::path out = Dir("two_processes");
  const Outcome o = FastRunProcesses("two_robots.yaml", out);
  ASSERT_EQ(o.code, 0) << o.log;
  EXPECT_NE(o.log.find("telemetry_sha256 " + embedded->telemetry_sha256), std::string::npos) << o.log;
  EXPECT_NE(Slurp(out / "summary.json").find("\"telemetry_sha256\": \"" + embedded->telemetry_sha256 + "\""),
            std::string::npos);
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  // Each process ran one spacecraft over shm (one host) and wrote its part.
  const std::string log = Slurp(out / "logs/robot1.log");
  EXPECT_NE(log.find("spacecraft 'robot1': process 0 of 2 "), std::string::npos) << log;
  EXPECT_NE(log.find("over shm"), std::string::npos) << log;
  EXPECT_NE(log.find("spacecraft 'robot1' of two-robots seed 11: 4001 ticks"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(out / "parts/robot2.json"));
  ExpectNothingLeft(o.pid, out);
  std::printf(
      "[measured] two_robots (4 s): embedded %.3f s wall (simulation %.3f s); --processes %.3f s wall "
      "in all (simulation %.3f s, the slowest process)\n",
      embedded_wall, embedded->wall_s, o.wall_s, Slurp(out / "summary.json").empty() ? 0.0 : [&] {
        const std::string s = Slurp(out / "summary.json");
        const auto at = s.find("\"wall_s\": ");
        return at == std::string::npos ? 0.0 : std::stod(s.substr(at + 10));
      }());
  for (const auto& d : {eo.out_dir, out}) fs::remove_all(d);
}

TEST(Processes, FlightSoftwareAsProcessesGivesTheEmbeddedRunDirectory) {
  const auto spec = Load("rate_damping.yaml");
  RunOptions eo;
  eo.out_dir = Dir("fsw_embedded");
  eo.threads = 1;
  auto embedded = fast::run::Run(spec, eo);  // flight software as a thread
  ASSERT_TRUE(embedded.ok()) << embedded.error().message;
  const fs::path out = Dir("fsw_processes");
  const Outcome o = FastRunProcesses("rate_damping.yaml", out, {"--fsw-processes"});
  ASSERT_EQ(o.code, 0) << o.log;
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  EXPECT_NE(Slurp(out / "summary.json").find("\"telemetry_sha256\": \"" + embedded->telemetry_sha256 + "\""),
            std::string::npos);
  ExpectNothingLeft(o.pid, out);
  for (const auto& d : {eo.out_dir, out}) fs::remove_all(d);
}

TEST(Processes, TheSeedDecidesTheDigestAsInTheEmbeddedRun) {
  const auto spec = Load("two_robots.yaml");
  RunOptions eo;
  eo.out_dir = Dir("seed_embedded");
  eo.seed = 12;
  auto embedded = fast::run::Run(spec, eo);
  ASSERT_TRUE(embedded.ok()) << embedded.error().message;
  const fs::path out = Dir("seed_processes");
  const Outcome o = FastRunProcesses("two_robots.yaml", out, {"--seed", "12"});
  ASSERT_EQ(o.code, 0) << o.log;
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  // The scenario's own seed (11) gives another digest.
  RunOptions other;
  other.out_dir = Dir("seed_other");
  auto eleven = fast::run::Run(spec, other);
  ASSERT_TRUE(eleven.ok());
  EXPECT_NE(eleven->telemetry_sha256, embedded->telemetry_sha256);
  ExpectNothingLeft(o.pid, out);
  for (const auto& d : {eo.out_dir, out, other.out_dir}) fs::remove_all(d);
}

// robot1's process (with its flight software as a process of its own) kills itself (SIGKILL) at
// tick 1500: robot2's process reports it and finishes; the run's summary marks robot1 lost.
TEST(Processes, AKilledSpacecraftProcessIsReportedAndTheOtherFinishes) {
  const fs::path out = Dir("killed");
  const Outcome o = FastRunProcesses("rate_damping.yaml", out, {"--fsw-processes"},
                                     {"FAST_TEST_ABORT_SPACECRAFT=robot1:1500"});
  ASSERT_EQ(o.code, 0) << o.log;
  EXPECT_NE(o.log.find("spacecraft process 'robot1'"), std::string::npos) << o.log;
  EXPECT_NE(o.log.find("killed by signal 9"), std::string::npos) << o.log;
  const std::string summary = Slurp(out / "summary.json");
  EXPECT_NE(summary.find("{\"name\": \"robot1\", \"propellant_used_kg\": 0, \"overruns\": 0, \"fsw\": true"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"reached_wall\": false, \"lost\": true, \"relative\": null, \"realtime\": null}"),
            std::string::npos)
      << summary;
  // robot2 ran all 3 s.
  EXPECT_NE(summary.find("{\"name\": \"robot2\", \"propellant_used_kg\": 0, \"overruns\": 0, \"fsw\": false, "
                         "\"fsw_missed_interrupts\": 0, \"ticks\": 3000,"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"reached_wall\": false, \"lost\": false, \"relative\": null, \"realtime\": null}"),
            std::string::npos)
      << summary;
  const std::string events = Slurp(out / "events.jsonl");
  EXPECT_NE(events.find("\"spacecraft\": \"robot1\", \"kind\": \"peer_lost\""), std::string::npos) << events;
  EXPECT_NE(events.find("\"reported_by\": \"robot2\""), std::string::npos) << events;
  EXPECT_EQ(std::count(events.begin(), events.end(), '\n'), 1) << events;
  // Lost at its 1.5 s, within a window (100 ms) or so.
  const auto at = events.find("\"t_s\": ");
  ASSERT_NE(at, std::string::npos);
  const double t = std::stod(events.substr(at + 7));
  EXPECT_GE(t, 1.5);
  EXPECT_LE(t, 1.7);
  EXPECT_TRUE(fs::exists(out / "telemetry/robot2.csv"));
  EXPECT_FALSE(fs::exists(out / "telemetry/robot1.csv"));
  ExpectNothingLeft(o.pid, out);
  fs::remove_all(out);
}

// SIGINT to `fast run --processes` (as Ctrl-C on a terminal, where only it gets it: the spacecraft
// processes have their own process groups) is forwarded; every process stops and cleans up.
// Ctrl-C of `fast run --processes --fsw-processes` (with `extra` arguments) once everything runs:
// exit 130, "interrupted", no summary, no process and no shared-memory block left.
void ExpectCtrlCStopsEverything(const std::string& name, const std::vector<std::string>& extra) {
  const fs::path out = Dir(name);
  std::vector<std::string> args = {FAST_EXECUTABLE,
                                   "run",
                                   Testdata("rate_damping.yaml"),
                                   "--processes",
                                   "--fsw-processes",
                                   "--duration",
                                   "600",
                                   "--out",
                                   out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  Proc p(args, out.string() + ".log");
  // Wait for the flight-software process: then everything has started.
  const std::string block = "/fast.p" + std::to_string(p.pid()) + ".robot1.rmem";
  bool up = false;
  for (int i = 0; i < 1000 && !up; ++i) {
    up = !ProcessesWith(block).empty();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(up) << p.Log();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(ShmOf(p.pid()).empty());  // the block is there while it runs
  const pid_t pid = p.pid();
  ::kill(pid, SIGINT);
  const int code = p.Wait(20000);
  EXPECT_EQ(code, 130) << p.Log();
  EXPECT_NE(p.Log().find("fast run: interrupted"), std::string::npos) << p.Log();
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  ExpectNothingLeft(pid, out);
  fs::remove_all(out);
}

TEST(Processes, CtrlCStopsEveryProcessAndRemovesTheBlocks) {
  ExpectCtrlCStopsEverything("interrupted", {});
}

// The same in real time: the spacecraft processes pace themselves from the head node's PPS epoch
// and are stopped mid-run by the head node.
TEST(Processes, CtrlCInRealTimeStopsEveryProcessAndRemovesTheBlocks) {
  ExpectCtrlCStopsEverything("interrupted_realtime", {"--mode", "realtime"});
}

// A free loopback port (the kernel's pick, released for a script's server); 0 if none.
int FreeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

// `fast launch` for this host alone: the script starts the server and the processes and merges.
TEST(Processes, ALaunchScriptForThisHostGivesTheEmbeddedRunDirectory) {
  const auto spec = Load("two_robots.yaml");
  RunOptions eo;
  eo.out_dir = Dir("launch_embedded");
  ASSERT_TRUE(fast::run::Run(spec, eo).ok());
  const int port = FreeLoopbackPort();
  ASSERT_GT(port, 0);
  const fs::path out = Dir("launch");
  const fs::path script = out.string() + ".sh";
  Proc gen({FAST_EXECUTABLE, "launch", Testdata("two_robots.yaml"), "--server",
            "127.0.0.1:" + std::to_string(port), "--out", out.string(), "--run",
            "launch" + std::to_string(::getpid())},
           script);
  ASSERT_EQ(gen.Wait(10000), 0) << gen.Log();
  Proc run({"bash", script.string()}, out.string() + ".log");
  ASSERT_EQ(run.Wait(40000), 0) << run.Log() << "\nscript:\n" << Slurp(script);
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  EXPECT_TRUE(ProcessesWith(out.string()).empty()) << Join(ProcessesWith(out.string()));
  for (const auto& d : {eo.out_dir, out}) fs::remove_all(d);
  for (const auto& f : {script, fs::path(out.string() + ".log")}) fs::remove(f);
}

// `fast launch` for other hosts: each `fast spacecraft` goes through ssh and gets the server's run
// token on ssh's standard input, never on a command line. Here `ssh` runs the command on this host
// (a stand-in first on PATH that logs its arguments) and `rsync` has nothing to gather.
TEST(Processes, ALaunchScriptGivesOtherHostsTheRunTokenThroughSshsInput) {
  const auto spec = Load("two_robots.yaml");
  RunOptions eo;
  eo.out_dir = Dir("launch_ssh_embedded");
  ASSERT_TRUE(fast::run::Run(spec, eo).ok());
  const int port = FreeLoopbackPort();
  ASSERT_GT(port, 0);
  const fs::path out = Dir("launch_ssh");
  const fs::path bin = Dir("launch_ssh_bin");
  fs::create_directories(bin);
  const fs::path ssh_log = bin / "ssh.log";
  {
    std::ofstream f(bin / "ssh");
    // As on another host: none of this host's environment or token files.
    f << "#!/bin/sh\nprintf '%s\\n' \"$*\" >> " << ssh_log.string()
      << "\nshift\nunset FAST_HYDRA_TOKEN FAST_HYDRA_TOKEN_FILE\nexport XDG_RUNTIME_DIR="
      << (bin / "other-host").string() << "\nexec bash -c \"$*\"\n";
  }
  { std::ofstream(bin / "rsync") << "#!/bin/sh\nexit 0\n"; }
  fs::permissions(bin / "ssh", fs::perms::owner_all);
  fs::permissions(bin / "rsync", fs::perms::owner_all);
  const fs::path script = out.string() + ".sh";
  Proc gen({FAST_EXECUTABLE, "launch", Testdata("two_robots.yaml"), "--server",
            "127.0.0.1:" + std::to_string(port), "--out", out.string(), "--run",
            "launchssh" + std::to_string(::getpid()), "--hosts", "hostA,hostB"},
           script);
  ASSERT_EQ(gen.Wait(10000), 0) << gen.Log();
  Proc run(
      {"bash", "-c", "PATH=" + bin.string() + ":$PATH FAST=" FAST_EXECUTABLE " exec bash " + script.string()},
      out.string() + ".log");
  ASSERT_EQ(run.Wait(40000), 0) << run.Log() << "\nscript:\n" << Slurp(script);
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  // Both spacecraft went through ssh, and no ssh command line held the token.
  const std::string calls = Slurp(ssh_log);
  EXPECT_NE(calls.find("hostA "), std::string::npos) << calls;
  EXPECT_NE(calls.find("hostB "), std::string::npos) << calls;
  EXPECT_EQ(calls.find("FAST_HYDRA_TOKEN="), std::string::npos) << calls;
  EXPECT_NE(calls.find("read -r FAST_HYDRA_TOKEN"), std::string::npos) << calls;
  EXPECT_TRUE(ProcessesWith(out.string()).empty()) << Join(ProcessesWith(out.string()));
  for (const auto& d : {eo.out_dir, out, bin}) fs::remove_all(d);
  for (const auto& f : {script, fs::path(out.string() + ".log")}) fs::remove(f);
}

// ---- several hosts: network namespaces ----

TEST(Processes, TwoHostsInNetworkNamespacesOverDdsGiveTheEmbeddedDigest) {
#if defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "libddsc is not built with ThreadSanitizer; its internal atomics read as races";
#endif
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces (ip netns add)";
  if (std::system("ip netns list >/dev/null 2>&1") != 0) GTEST_SKIP() << "no ip command with netns support";
  fast::testing::NamespaceHosts ns(2);
  if (!ns.ok())
    GTEST_SKIP() << "could not create the network namespaces and the veth pair (not permitted here?): "
                 << ns.why();
  const auto spec = Load("two_robots.yaml");
  RunOptions eo;
  eo.out_dir = Dir("hosts_embedded");
  auto embedded = fast::run::Run(spec, eo);
  ASSERT_TRUE(embedded.ok()) << embedded.error().message;

  // Host 0: the HYDRA server and robot1; host 1: robot2. One directory on the shared file system
  // stands for the copies a user gathers from the hosts.
  const fs::path out = Dir("hosts");
  fs::create_directories(out);
  const std::string server = ns.address(0) + ":7400";
  Proc srv({"ip", "netns", "exec", ns.name(0), FAST_EXECUTABLE, "server", "--listen", server,
            "--pps-period-ms", "0"},
           out.string() + ".server.log");
  bool ready = false;
  for (int i = 0; i < 500 && !ready; ++i) {
    ready = Slurp(out.string() + ".server.log").find("ready") != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(ready) << Slurp(out.string() + ".server.log");
  auto spacecraft = [&](const std::string& netns, const std::string& name) {
    return std::make_unique<Proc>(
        std::vector<std::string>{"ip", "netns", "exec", netns, FAST_EXECUTABLE, "spacecraft",
                                 Testdata("two_robots.yaml"), "--name", name, "--server", server, "--out",
                                 out.string(), "--run", "hosts"},
        out.string() + "." + name + ".log");
  };
  auto a = spacecraft(ns.name(0), "robot1");
  auto b = spacecraft(ns.name(1), "robot2");
  const int ca = a->Wait(50000), cb = b->Wait(50000);
  ASSERT_EQ(ca, 0) << a->Log();
  ASSERT_EQ(cb, 0) << b->Log();
  EXPECT_NE(a->Log().find("over dds"), std::string::npos) << a->Log();
  EXPECT_NE(b->Log().find("over dds"), std::string::npos) << b->Log();
  ::kill(srv.pid(), SIGTERM);
  EXPECT_EQ(srv.Wait(5000), 0);
  auto merged = MergeRun(out);
  ASSERT_TRUE(merged.ok()) << merged.error().message;
  EXPECT_EQ(merged->telemetry_sha256, embedded->telemetry_sha256);
  ExpectSameRunDirectory(spec, eo.out_dir, out);
  for (const auto& d : {eo.out_dir, out}) fs::remove_all(d);
  for (const char* l : {".server.log", ".robot1.log", ".robot2.log"}) fs::remove(out.string() + l);
}

}  // namespace
}  // namespace fast::run
