// Clean-up after kills (docs/reliability.md): a `fast run --fsw-processes` killed by SIGKILL
// mid-run takes its flight-software processes with it (native `fast fsw` and qemu-ppc: each asks
// for SIGKILL at its parent's death between fork and exec), and the next run removes the killed
// run's reflective-memory blocks (/dev/shm/fast.r<pid>.*.rmem, whose owner is dead).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/rmem/layout.h"
#include "fast/rmem/memory.h"
#include "fast/run/fsw_hosting.h"

extern char** environ;

namespace fast::run {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string Scenario(const std::string& file) {
  return std::string(FAST_SOURCE_DIR) + "/scenarios/" + file;
}

fs::path Dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("fast_kill_cleanup_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// `fast run SCENARIO --fsw-processes --duration D --out OUT`, its output in OUT.log.
pid_t StartRun(const std::string& scenario, const std::string& duration, const fs::path& out) {
  std::vector<std::string> args = {FAST_EXECUTABLE, "run",    scenario, "--fsw-processes",
                                   "--duration",    duration, "--out",  out.string()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  const std::string log = out.string() + ".log";
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  const int e = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(e, 0) << argv[0];
  return e == 0 ? pid : -1;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Live processes (zombies have an empty command line) whose command line names a block of run
// `run_pid` (--block /fast.r<run_pid>.<spacecraft>.rmem): its flight software.
std::vector<pid_t> FswOf(pid_t run_pid) {
  const std::string needle = "/fast.r" + std::to_string(run_pid) + ".";
  std::vector<pid_t> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string n = e.path().filename().string();
    if (n.empty() || !std::all_of(n.begin(), n.end(), ::isdigit)) continue;
    if (Slurp(e.path() / "cmdline").find(needle) != std::string::npos) found.push_back(std::stoi(n));
  }
  return found;
}

// Names of /dev/shm objects of run `run_pid` (fast.r<run_pid>.*.rmem), sorted.
std::vector<std::string> BlocksOf(pid_t run_pid) {
  const std::string prefix = "fast.r" + std::to_string(run_pid) + ".";
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0) found.push_back(n);
  }
  std::sort(found.begin(), found.end());
  return found;
}

// The block's FSW pid register (non-zero once the flight software's HAL has opened it).
std::uint32_t FswPidOf(const std::string& object) {
  const int fd = shm_open(("/" + object).c_str(), O_RDONLY | O_CLOEXEC, 0);
  if (fd < 0) return 0;
  std::uint8_t w[4] = {};
  const bool ok = pread(fd, w, 4, rmem::off::kFswPid) == 4;
  close(fd);
  return ok ? rmem::LoadBe32(w) : 0;
}

std::vector<std::string> Expected(pid_t run_pid) {
  std::vector<std::string> v;
  for (const char* sc : {"robot1", "robot2", "robot3"})
    v.push_back("fast.r" + std::to_string(run_pid) + "." + sc + ".rmem");
  return v;
}

// Kills a run of `scenario` (three spacecraft with flight software) by SIGKILL once all three
// programs run, then checks its flight software is gone within 2 s, its blocks are left, and a
// next run removes them.
void KillMidRun(const std::string& scenario, const std::string& name) {
  const fs::path dir = Dir(name);
  const pid_t run = StartRun(Scenario(scenario), "600", dir / "killed");
  ASSERT_GT(run, 0);
  struct Reap {
    pid_t pid;
    ~Reap() {
      if (pid > 0 && ::kill(pid, SIGKILL) == 0) ::waitpid(pid, nullptr, 0);
    }
  } reap{run};
  // Mid-run: three flight-software processes, each has opened its block.
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  for (;;) {
    const auto blocks = BlocksOf(run);
    const bool opened = blocks == Expected(run) &&
                        std::all_of(blocks.begin(), blocks.end(), [](auto& b) { return FswPidOf(b) != 0; });
    if (opened && FswOf(run).size() == 3) break;
    int st = 0;
    ASSERT_EQ(::waitpid(run, &st, WNOHANG), 0) << "the run ended early: " << Slurp(dir / "killed.log");
    ASSERT_LT(Clock::now(), deadline)
        << "flight software not running after 20 s: " << FswOf(run).size() << " processes, " << blocks.size()
        << " blocks; " << Slurp(dir / "killed.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::vector<pid_t> fsw = FswOf(run);
  ASSERT_EQ(::kill(run, SIGKILL), 0);
  int st = 0;
  ASSERT_EQ(::waitpid(run, &st, 0), run);
  ASSERT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL) << st;
  reap.pid = 0;  // reaped (never -1 or 0 to kill(): those name many processes)
  const auto killed = Clock::now();
  while (!FswOf(run).empty() && Clock::now() < killed + std::chrono::seconds(2))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(FswOf(run), std::vector<pid_t>{}) << "flight software outlived its run by 2 s";
  // SIGKILL runs no destructor: the blocks are there until a next run.
  EXPECT_EQ(BlocksOf(run), Expected(run));

  const pid_t next = StartRun(Scenario("fct.yaml"), "0.05", dir / "next");
  ASSERT_GT(next, 0);
  ASSERT_EQ(::waitpid(next, &st, 0), next);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << st << ": " << Slurp(dir / "next.log");
  EXPECT_EQ(BlocksOf(run), std::vector<std::string>{}) << "the next run left the killed run's blocks";
  EXPECT_EQ(BlocksOf(next), std::vector<std::string>{}) << "a run that ended left its blocks";
  fs::remove_all(dir);
  fs::remove(dir.string() + ".log");
}

TEST(KillCleanup, NativeFswDiesWithItsRunAndTheNextRunRemovesTheBlocks) {
  KillMidRun("fct.yaml", "native");
}

// As tests/ppc/ppc_scenario_test.cc: a build with PowerPC flight software must have qemu-ppc.
std::string PpcUnavailable() {
  if (!FAST_FSW_PPC_BUILT) return "this build has no PowerPC flight software (no powerpc-linux-gnu-gcc)";
  auto t = FindFswPpcTools({});
  if (t.ok()) return "";
  if (t.error().message.find("qemu-ppc") != std::string::npos) return t.error().message;
  ADD_FAILURE() << t.error().message;
  return "missing";
}

TEST(KillCleanup, PpcFswDiesWithItsRunAndTheNextRunRemovesTheBlocks) {
  if (const std::string why = PpcUnavailable(); !why.empty()) GTEST_SKIP() << why;
  KillMidRun("fct-ppc.yaml", "ppc");
}

// Whether `pid` is a live process (a zombie, or no such process: not).
bool Running(pid_t pid) {
  const std::string stat = Slurp("/proc/" + std::to_string(pid) + "/stat");
  const auto rp = stat.rfind(')');
  return rp != std::string::npos && rp + 2 < stat.size() && stat[rp + 2] != 'Z' && stat[rp + 2] != 'X';
}

// FswInstance's own guarantee, with a program that does not follow FAST_SUPERVISOR_PID itself
// (as qemu-ppc during its start-up): a parent killed by SIGKILL takes the process with it.
TEST(KillCleanup, AProcessStartedByFswInstanceDiesWithItsParent) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t parent = fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    close(fds[0]);
    rmem::FswLaunch l;
    l.name = "sleeper";
    l.mode = rmem::FswMode::kProcess;
    l.program = "/bin/sleep";
    l.args = {"30"};
    auto f = rmem::FswInstance::Start(l);
    const int pid = f.ok() ? (*f)->pid() : -1;
    (void)!write(fds[1], &pid, sizeof pid);
    for (;;) pause();  // until killed
  }
  close(fds[1]);
  int child = 0;
  ASSERT_EQ(read(fds[0], &child, sizeof child), static_cast<ssize_t>(sizeof child));
  close(fds[0]);
  struct Reap {
    pid_t pid;
    ~Reap() {
      if (pid > 0 && ::kill(pid, SIGKILL) == 0) ::waitpid(pid, nullptr, 0);
    }
  } reap{parent}, reap_child{child};
  ASSERT_GT(child, 0);
  EXPECT_TRUE(Running(child));
  ASSERT_EQ(::kill(parent, SIGKILL), 0);
  ASSERT_EQ(::waitpid(parent, nullptr, 0), parent);
  reap.pid = 0;
  const auto killed = Clock::now();
  while (Running(child) && Clock::now() < killed + std::chrono::seconds(2))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_FALSE(Running(child)) << "sleep (pid " << child << ") outlived its parent by 2 s";
  if (!Running(child)) reap_child.pid = 0;
}

// The sweep itself: a dead owner's block goes; a live owner's and one that is not ours stay.
TEST(KillCleanup, ReclaimRemovesOnlyDeadOwnersBlocksOfOurFormat) {
  const std::string tag = "kc" + std::to_string(::getpid());
  const std::string dead = "/fast." + tag + ".dead.rmem", live = "/fast." + tag + ".live.rmem",
                    foreign = "/fast." + tag + ".foreign.rmem";
  auto loaded = rmem::LoadInterface(std::string(FAST_SOURCE_DIR) + "/interfaces/test_rig.yaml");
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const rmem::Layout& layout = *loaded;
  const pid_t child = fork();
  if (child == 0) {
    auto m = rmem::ReflectiveMemory::Create(layout, dead);
    if (m.ok()) (void)m->release();  // no destructor: as after SIGKILL
    _exit(m.ok() ? 0 : 1);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(child, &st, 0), child);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  const int fd = shm_open(foreign.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 8192), 0);  // all zero: no magic
  close(fd);
  auto mine = rmem::ReflectiveMemory::Create(layout, live);
  ASSERT_TRUE(mine.ok()) << mine.error().message;
  // Create swept already: the dead owner's block is gone, the others are there.
  struct stat sb {};
  EXPECT_NE(stat(("/dev/shm" + dead).c_str(), &sb), 0);
  EXPECT_EQ(stat(("/dev/shm" + live).c_str(), &sb), 0);
  EXPECT_EQ(stat(("/dev/shm" + foreign).c_str(), &sb), 0);
  for (const auto& r : rmem::ReclaimStaleBlocks()) {
    EXPECT_NE(r.name, live);
    EXPECT_NE(r.name, foreign);
  }
  EXPECT_EQ(stat(("/dev/shm" + live).c_str(), &sb), 0);
  EXPECT_EQ(stat(("/dev/shm" + foreign).c_str(), &sb), 0);
  shm_unlink(foreign.c_str());
}

}  // namespace
}  // namespace fast::run
