// Lockstep across processes: the coupled formation of spacecraft_test split over processes
// joined by HYDRA gives bit-identical telemetry to one process; a killed, hung or corrupting peer is
// reported and never hangs the others.
//
// The test binary is also the spacecraft process: `spacecraft_xproc_test --xproc-child ...` (see
// ChildMain) is started with posix_spawn (fork + exec, safe in a process with threads) by the tests,
// which run one HYDRA server in their own process. Everything stays on 127.0.0.1.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/net.h"
#include "fast/hydra/server.h"
#include "fast/spacecraft/hydra_peers.h"
#include "test_formation.h"

extern char** environ;

namespace fast::spacecraft {
namespace {

using testing::Build;
using testing::Split;
using testing::Wired;

constexpr int kSpacecraft = 3;

// ---- the spacecraft process ----

struct ChildArgs {
  std::string server, run = "lockstep", out;
  int process = 0, processes = 1, n = kSpacecraft;
  Timing timing = Timing::kGlobal;
  double seconds = 20, chunk = 0.5, stall_at = -1;
  std::int64_t peer_timeout_ms = 10000;
  bool pair = false;   // the 1 kHz pair of spacecraft 0 and 1 (testing::Pair)
  bool block = false;  // process p runs a contiguous block of spacecraft, not every p-th
};

// Telemetry of the local spacecraft, for the parent to compare: per spacecraft its id, then the
// time columns, the values and the delivery hashes, each as a count and the raw words.
template <typename T>
void PutVector(std::ofstream& f, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  f.write(reinterpret_cast<const char*>(&n), sizeof n);
  f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}
template <typename T>
bool GetVector(std::ifstream& f, std::vector<T>& v) {
  std::uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&n), sizeof n)) return false;
  v.resize(n);
  return static_cast<bool>(
      f.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T))));
}

int ChildMain(const ChildArgs& a) {
  HydraPeerOptions ho;
  ho.server = a.server;
  ho.run = a.run;
  ho.process = a.process;
  ho.processes = a.processes;
  auto link = ConnectHydraPeers(ho);
  if (!link.ok()) {
    std::printf("error %s\n", link.error().message.c_str());
    return 3;
  }
  std::printf("link %s\n", (*link)->Describe().c_str());
  Split split;
  for (int i = 0; i < a.n; ++i)
    if ((a.block ? i * a.processes / a.n : i % a.processes) == a.process) split.local.push_back(i);
  split.link = std::move(link).value();
  split.peer_timeout_ns = a.peer_timeout_ms * 1'000'000;
  const testing::Pair pair;
  Wired w = Build(a.n, 1, a.timing, &split, a.pair ? &pair : nullptr);
  if (!w.start.ok()) {
    std::printf("error %s\n", w.start.message().c_str());
    return 3;
  }
  std::printf("schedule %s\n", w.f->Schedule().c_str());
  w.f->OnPeerLost([](const PeerReport& r) {
    std::printf("lost %s\nlost_at_ns %lld\n", r.message.c_str(), static_cast<long long>(MonotonicNs()));
    std::fflush(stdout);
  });
  const std::int64_t t0 = MonotonicNs();
  for (double t = a.chunk; t < a.seconds + 1e-9; t += a.chunk) {
    auto s = w.f->RunLockstep(SimTime::FromSeconds(t));
    if (!s.ok()) {
      std::printf("error %s\n", s.message().c_str());
      return 4;
    }
    std::printf("progress %.3f %lld\n", t, static_cast<long long>(w.f->exchange_stats().windows));
    std::fflush(stdout);
    if (a.stall_at >= 0 && t >= a.stall_at - 1e-9) {
      std::printf("stalled\n");
      std::fflush(stdout);
      for (;;) pause();  // the HYDRA client's threads keep its lease alive: a hung simulation
    }
  }
  const double wall = static_cast<double>(MonotonicNs() - t0) * 1e-9;
  auto fin = w.f->Finish();
  const ExchangeStats& xs = w.f->exchange_stats();
  std::printf("finished %s\n", fin.ok() ? "ok" : fin.message().c_str());
  std::printf(
      "stats windows %lld packets_sent %lld packets_received %lld remote_sent %lld remote_received %lld "
      "late %lld wall_s %.6f\n",
      static_cast<long long>(xs.windows), static_cast<long long>(xs.packets_sent),
      static_cast<long long>(xs.packets_received), static_cast<long long>(xs.remote_sent),
      static_cast<long long>(xs.remote_received), static_cast<long long>(xs.late), wall);
  std::ofstream f(a.out, std::ios::binary);
  for (int i : split.local) {
    const Spacecraft& sc = w.f->at(i);
    std::printf("spacecraft %d ticks %lld rel_tick %lld\n", i, static_cast<long long>(sc.next_tick()),
                static_cast<long long>(w.rel[static_cast<std::size_t>(i)]->sample().tick));
    const std::uint32_t id = static_cast<std::uint32_t>(i);
    f.write(reinterpret_cast<const char*>(&id), sizeof id);
    PutVector(f, sc.telemetry().times);
    PutVector(f, sc.telemetry().values);
    PutVector(f, w.received[static_cast<std::size_t>(i)]);
  }
  std::fflush(stdout);
  return f ? 0 : 5;
}

// ---- the parent ----

std::string SelfPath() {
  return std::filesystem::read_symlink("/proc/self/exe").string();
}

class TempDir {
 public:
  TempDir() {
    char t[] = "/tmp/fast_xproc_XXXXXX";
    FAST_CHECK(mkdtemp(t) != nullptr, "mkdtemp");
    path_ = t;
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// A spacecraft process; stdout goes to a file.
class Child {
 public:
  Child(const ChildArgs& a, const std::string& stdout_path) : stdout_(stdout_path) {
    std::vector<std::string> args = {SelfPath(),
                                     "--xproc-child",
                                     "--server",
                                     a.server,
                                     "--run",
                                     a.run,
                                     "--process",
                                     std::to_string(a.process),
                                     "--processes",
                                     std::to_string(a.processes),
                                     "--spacecraft",
                                     std::to_string(a.n),
                                     "--timing",
                                     TimingName(a.timing),
                                     "--seconds",
                                     fmt::format("{}", a.seconds),
                                     "--chunk",
                                     fmt::format("{}", a.chunk),
                                     "--stall-at",
                                     fmt::format("{}", a.stall_at),
                                     "--peer-timeout-ms",
                                     std::to_string(a.peer_timeout_ms),
                                     "--pair",
                                     a.pair ? "1" : "0",
                                     "--block",
                                     a.block ? "1" : "0",
                                     "--out",
                                     a.out};
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, stdout_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    FAST_CHECK(posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) == 0, "posix_spawn");
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (pid_ > 0) Kill();
  }
  // Exit code, or -signal.
  int Wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  }
  void Kill() {
    kill(pid_, SIGKILL);
    Wait();
  }
  std::vector<std::string> Lines() const {
    std::ifstream f(stdout_);
    std::vector<std::string> out;
    for (std::string l; std::getline(f, l);) out.push_back(l);
    return out;
  }
  // The first line starting with `prefix` ("" if none).
  std::string Line(const std::string& prefix) const {
    for (const auto& l : Lines())
      if (l.rfind(prefix, 0) == 0) return l;
    return {};
  }
  bool WaitLine(const std::string& prefix, int timeout_ms) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < end) {
      if (!Line(prefix).empty()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  }
  std::string Dump() const {
    std::string s;
    for (const auto& l : Lines()) s += "  | " + l + "\n";
    return s;
  }

 private:
  std::string stdout_;
  pid_t pid_ = -1;
};

std::unique_ptr<hydra::Server> StartServer() {
  hydra::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.pps_period_ns = 0;
  auto s = hydra::Server::Start(o);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

// A named number from a "stats ..." line.
std::int64_t Stat(const std::string& line, const std::string& key) {
  std::istringstream in(line);
  for (std::string w; in >> w;)
    if (w == key && in >> w) return std::stoll(w);
  return -1;
}
double StatD(const std::string& line, const std::string& key) {
  std::istringstream in(line);
  for (std::string w; in >> w;)
    if (w == key && in >> w) return std::stod(w);
  return -1;
}

// Compares the telemetry a child wrote with spacecraft of a single-process run; returns how many
// spacecraft it held.
int ExpectSameAsChild(const Wired& one, const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  int count = 0;
  for (std::uint32_t id; f.read(reinterpret_cast<char*>(&id), sizeof id);) {
    std::vector<std::int64_t> times;
    std::vector<double> values;
    std::vector<std::uint64_t> received;
    EXPECT_TRUE(GetVector(f, times) && GetVector(f, values) && GetVector(f, received)) << path;
    const Telemetry& t = one.f->at(static_cast<int>(id)).telemetry();
    EXPECT_EQ(values.size(), t.values.size()) << id;
    EXPECT_EQ(times.size(), t.times.size()) << id;
    if (values.size() != t.values.size() || times.size() != t.times.size()) return -1;
    EXPECT_EQ(std::memcmp(values.data(), t.values.data(), values.size() * sizeof(double)), 0) << id;
    bool same_times = true;
    for (std::size_t r = 0; r < t.rows(); ++r)
      for (int c = 0; c < 4; ++c) same_times = same_times && times[r * 5 + c] == t.times[r * 5 + c];
    EXPECT_TRUE(same_times) << id;  // wall_ns aside
    EXPECT_EQ(received, one.received[id]) << id;
    ++count;
  }
  return count;
}

// (a) Three processes, one spacecraft each, against the same formation in one process.
TEST(Xproc, ThreeProcessesGiveTheTelemetryOfOneBitForBit) {
  auto server = StartServer();
  for (Timing timing : {Timing::kGlobal, Timing::kLocal}) {
    SCOPED_TRACE(TimingName(timing));
    TempDir dir;
    const double seconds = 20;
    Wired one = Build(kSpacecraft, 1, timing);
    const std::int64_t t0 = MonotonicNs();
    ASSERT_TRUE(one.f->RunLockstep(SimTime::FromSeconds(seconds)).ok());
    const double one_wall = static_cast<double>(MonotonicNs() - t0) * 1e-9;
    std::vector<std::unique_ptr<Child>> kids;
    for (int p = 0; p < 3; ++p) {
      ChildArgs a;
      a.server = server->address();
      a.run = fmt::format("x3{}", TimingName(timing));
      a.process = p;
      a.processes = 3;
      a.timing = timing;
      a.seconds = seconds;
      a.out = dir / fmt::format("telemetry{}", p);
      kids.push_back(std::make_unique<Child>(a, dir / fmt::format("stdout{}", p)));
    }
    double worst_wall = 0;
    for (int p = 0; p < 3; ++p) {
      Child& c = *kids[static_cast<std::size_t>(p)];
      ASSERT_EQ(c.Wait(), 0) << c.Dump();
      EXPECT_EQ(c.Line("finished"), "finished ok") << c.Dump();
      EXPECT_NE(c.Line("link").find("over shm"), std::string::npos) << c.Dump();  // processes on one host
      EXPECT_EQ(c.Line("lost"), "") << c.Dump();
      const std::string stats = c.Line("stats");
      // One exchange per window: 20 s / 20 ms = 1000 windows; to each of 2 peers a hello, window 0,
      // one packet per window and a done (a peer's done may go unread: it leaves once it has ours).
      EXPECT_EQ(Stat(stats, "windows"), 1000) << stats;
      EXPECT_EQ(Stat(stats, "packets_sent"), 2 * (1000 + 3)) << stats;
      EXPECT_GE(Stat(stats, "packets_received"), 2 * (1000 + 2)) << stats;
      EXPECT_LE(Stat(stats, "packets_received"), 2 * (1000 + 3)) << stats;
      EXPECT_GT(Stat(stats, "remote_received"), 1500) << stats;
      EXPECT_EQ(Stat(stats, "late"), 0) << stats;
      worst_wall = std::max(worst_wall, StatD(stats, "wall_s"));
      EXPECT_EQ(ExpectSameAsChild(one, dir / fmt::format("telemetry{}", p)), 1);
    }
    std::printf(
        "[measured] %s timing, 3 spacecraft, %.0f s: one process %.3f s (%.0fx real time); 3 "
        "processes %.3f s (%.0fx real time, %.0f windows/s)\n",
        TimingName(timing), seconds, one_wall, seconds / one_wall, worst_wall, seconds / worst_wall,
        1000 / worst_wall);
  }
}

// A 1 kHz pair (spacecraft 0 and 1, one cluster) among four spacecraft on two processes. Kept in
// one process, the processes exchange once per 20 ms window and the pair runs 1 ms sub-windows
// there; split across the processes, every process exchanges every 1 ms for the run and says so.
// Either way the telemetry is that of one process with per-pair windows.
TEST(Xproc, APairInOneProcessKeepsTheLongWindowAPairAcrossProcessesExchangesEveryTick) {
  auto server = StartServer();
  const int n = 4;
  const double seconds = 4;
  const testing::Pair pair;
  Wired one = Build(n, 1, Timing::kLocal, nullptr, &pair);
  ASSERT_TRUE(one.f->RunLockstep(SimTime::FromSeconds(seconds)).ok());
  for (bool block : {true, false}) {
    SCOPED_TRACE(block ? "the pair in one process" : "the pair across processes");
    TempDir dir;
    std::vector<std::unique_ptr<Child>> kids;
    for (int p = 0; p < 2; ++p) {
      ChildArgs a;
      a.server = server->address();
      a.run = fmt::format("pair{}", block ? "block" : "mod");
      a.process = p;
      a.processes = 2;
      a.n = n;
      a.timing = Timing::kLocal;
      a.seconds = seconds;
      a.pair = true;
      a.block = block;
      a.out = dir / fmt::format("telemetry{}", p);
      kids.push_back(std::make_unique<Child>(a, dir / fmt::format("stdout{}", p)));
    }
    for (int p = 0; p < 2; ++p) {
      Child& c = *kids[static_cast<std::size_t>(p)];
      ASSERT_EQ(c.Wait(), 0) << c.Dump();
      EXPECT_EQ(c.Line("finished"), "finished ok") << c.Dump();
      const std::string stats = c.Line("stats");
      if (block) {
        EXPECT_EQ(c.Line("schedule"), "schedule lockstep window 20 ms; cluster {sc0, sc1}: 1 ms sub-windows");
        EXPECT_EQ(Stat(stats, "windows"), 200) << stats;
      } else {
        EXPECT_EQ(c.Line("schedule"),
                  "schedule lockstep window 20 ms; cluster {sc0, sc1}: 1 ms sub-windows; every spacecraft "
                  "exchanges every 1 ms (a cluster spans processes)");
        EXPECT_EQ(Stat(stats, "windows"), 4000) << stats;
      }
      EXPECT_EQ(Stat(stats, "late"), 0) << stats;
      EXPECT_EQ(ExpectSameAsChild(one, dir / fmt::format("telemetry{}", p)), 2);
    }
  }
}

// The same split within one process (three formations on three threads): HYDRA picks inproc.
TEST(Xproc, ThreeFormationsInOneProcessOverInprocAreBitIdenticalToo) {
  auto server = StartServer();
  Wired one = Build(kSpacecraft, 1, Timing::kGlobal);
  ASSERT_TRUE(one.f->RunLockstep(SimTime::Seconds(5)).ok());
  std::vector<Wired> parts(3);
  std::vector<std::string> described(3);
  std::vector<std::thread> threads;
  for (int p = 0; p < 3; ++p)
    threads.emplace_back([&, p] {
      HydraPeerOptions ho;
      ho.server = server->address();
      ho.run = "inproc";
      ho.process = p;
      ho.processes = 3;
      auto link = ConnectHydraPeers(ho);
      ASSERT_TRUE(link.ok()) << link.error().message;
      described[static_cast<std::size_t>(p)] = (*link)->Describe();
      Split split;
      split.local = {p};
      split.link = std::move(link).value();
      Wired& w = parts[static_cast<std::size_t>(p)];
      w = Build(kSpacecraft, 1, Timing::kGlobal, &split);
      ASSERT_TRUE(w.start.ok());
      ASSERT_TRUE(w.f->RunLockstep(SimTime::Seconds(5)).ok());
      ASSERT_TRUE(w.f->Finish().ok());
    });
  for (auto& t : threads) t.join();
  for (int p = 0; p < 3; ++p) {
    const Wired& w = parts[static_cast<std::size_t>(p)];
    ASSERT_TRUE(w.f);
    EXPECT_NE(described[static_cast<std::size_t>(p)].find("over inproc"), std::string::npos);
    const Telemetry& x = w.f->at(p).telemetry();
    const Telemetry& y = one.f->at(p).telemetry();
    ASSERT_EQ(x.values.size(), y.values.size());
    EXPECT_EQ(std::memcmp(x.values.data(), y.values.data(), x.values.size() * sizeof(double)), 0) << p;
    EXPECT_EQ(w.received[static_cast<std::size_t>(p)], one.received[static_cast<std::size_t>(p)]) << p;
    EXPECT_EQ(w.f->exchange_stats().windows, 250);
    EXPECT_FALSE(w.f->is_local((p + 1) % 3));
  }
}

// (b) Two processes; the one running spacecraft 1 is killed with SIGKILL mid-run.
TEST(Xproc, AKilledPeerIsReportedAndTheOtherFinishesItsRun) {
  auto server = StartServer();
  TempDir dir;
  std::vector<std::unique_ptr<Child>> kids;
  for (int p = 0; p < 2; ++p) {
    ChildArgs a;
    a.server = server->address();
    a.run = "kill";
    a.process = p;
    a.processes = 2;
    a.n = 2;
    a.seconds = 6;
    a.stall_at = p == 1 ? 2.0 : -1;  // spacecraft 1's process stops after 2 s, then is killed
    a.out = dir / fmt::format("telemetry{}", p);
    kids.push_back(std::make_unique<Child>(a, dir / fmt::format("stdout{}", p)));
  }
  Child& survivor = *kids[0];
  Child& victim = *kids[1];
  ASSERT_TRUE(victim.WaitLine("stalled", 15000)) << victim.Dump();
  const std::int64_t t_kill = MonotonicNs();  // CLOCK_MONOTONIC: one clock for every process
  victim.Kill();
  ASSERT_EQ(survivor.Wait(), 0) << survivor.Dump();
  const double after = static_cast<double>(MonotonicNs() - t_kill) * 1e-9;
  const double noticed = static_cast<double>(Stat(survivor.Line("lost_at_ns"), "lost_at_ns") - t_kill) * 1e-9;
  EXPECT_LT(noticed, 1.0) << survivor.Dump();  // HYDRA sees a killed client over shm in a few ms
  // 2 s at 20 ms windows: windows 1..100 ran together; the survivor awaited 101 when the peer died.
  const std::string lost = survivor.Line("lost");
  EXPECT_EQ(lost.rfind("lost lockstep: process 'kill-1' lost at window 101 (", 0), 0u) << survivor.Dump();
  EXPECT_NE(lost.find("its spacecraft 1 'sc1' are gone, the formation runs on without them"),
            std::string::npos)
      << lost;
  EXPECT_EQ(survivor.Line("finished"), "finished ok") << survivor.Dump();
  // It ran all 6 s; its relative sensor on spacecraft 1 read nothing after the loss.
  const std::string sc0 = survivor.Line("spacecraft 0");
  EXPECT_EQ(Stat(sc0, "ticks"), 6000) << sc0;
  EXPECT_LT(Stat(sc0, "rel_tick"), 2100) << sc0;
  EXPECT_GE(Stat(sc0, "rel_tick"), 1900) << sc0;
  EXPECT_EQ(Stat(survivor.Line("stats"), "windows"), 300);
  std::printf(
      "[measured] kill -9: %s; reported %.1f ms after the kill, the survivor finished %.3f s after it\n",
      lost.c_str(), noticed * 1e3, after);
}

// A peer whose simulation hangs while its HYDRA client stays alive is reported after the timeout.
TEST(Xproc, AHungPeerIsReportedAfterThePeerTimeout) {
  auto server = StartServer();
  TempDir dir;
  std::vector<std::unique_ptr<Child>> kids;
  for (int p = 0; p < 2; ++p) {
    ChildArgs a;
    a.server = server->address();
    a.run = "hang";
    a.process = p;
    a.processes = 2;
    a.n = 2;
    a.seconds = 4;
    a.stall_at = p == 1 ? 1.0 : -1;
    a.peer_timeout_ms = 500;
    a.out = dir / fmt::format("telemetry{}", p);
    kids.push_back(std::make_unique<Child>(a, dir / fmt::format("stdout{}", p)));
  }
  Child& survivor = *kids[0];
  ASSERT_EQ(survivor.Wait(), 0) << survivor.Dump();
  EXPECT_EQ(survivor.Line("lost"),
            "lost lockstep: process 'hang-1' lost at window 51 (sent nothing for window 51 in 0.5 s); its "
            "spacecraft 1 'sc1' are gone, the formation runs on without them")
      << survivor.Dump();
  EXPECT_EQ(survivor.Line("finished"), "finished ok");
  EXPECT_EQ(Stat(survivor.Line("spacecraft 0"), "ticks"), 4000);
  EXPECT_FALSE(kids[1]->Line("stalled").empty());
}

// A process that sends a corrupt window packet: HYDRA rejects it (CRC) and the receiver stops with
// an error naming the peer and the window instead of waiting for a packet that never comes. The
// peer here is hand-made: a HYDRA client for its consumer end, and a raw control connection whose
// provider end writes the packets itself, so that one can be corrupted after its CRC.
TEST(Xproc, ARejectedPacketEndsTheRunWithTheWindowAndThePeer) {
  auto server = StartServer();
  // Process 0: a real formation with spacecraft 0 (spacecraft 1 remote).
  core::Status run_error, finish_error;
  std::thread p0([&] {
    HydraPeerOptions ho;
    ho.server = server->address();
    ho.run = "bad";
    ho.process = 0;
    ho.processes = 2;
    auto link = ConnectHydraPeers(ho);
    ASSERT_TRUE(link.ok()) << link.error().message;
    Split split;
    split.local = {0};
    split.link = std::move(link).value();
    Wired w = Build(2, 1, Timing::kGlobal, &split);
    ASSERT_TRUE(w.start.ok());
    run_error = w.f->RunLockstep(SimTime::Seconds(1));
    finish_error = w.f->Finish();
  });
  // Process 1, by hand. Its consumer end:
  hydra::ClientOptions co;
  co.name = "bad-1";
  co.server = server->address();
  auto client = hydra::Client::Connect(co);
  ASSERT_TRUE(client.ok()) << client.error().message;
  hydra::Service in;
  in.name = "bad.to1";
  in.spacecraft = 0;
  in.type = hydra::DataType{"LockstepWindow", 1, kWindowPacketTypeId};
  in.max_payload = 256 * 1024;
  in.depth = 4;
  auto sub = (*client)->Consume(in);
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  // Its provider end, over a raw control connection.
  auto where = hydra::ParseHostPort(server->address(), 0);
  auto fd = hydra::ConnectTcp(*where, 1'000'000'000);
  ASSERT_TRUE(fd.ok());
  hydra::FrameAssembler frames;
  std::uint64_t seq = 0;
  auto send = [&](const auto& m) { return hydra::WriteAll(fd->get(), hydra::EncodeControl(m, ++seq)).ok(); };
  auto receive = [&](std::uint32_t type) -> std::optional<std::vector<std::byte>> {
    std::vector<std::byte> buf(4096);
    const std::int64_t deadline = MonotonicNs() + 5'000'000'000;
    while (MonotonicNs() < deadline) {
      auto next = frames.Next();
      if (!next.ok()) return std::nullopt;
      if (next->has_value()) {
        if ((*next)->header.type_id == type)
          return std::vector<std::byte>((*next)->payload.begin(), (*next)->payload.end());
        continue;
      }
      const ssize_t n = recv(fd->get(), buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0)
        frames.Append(std::span(buf).first(static_cast<std::size_t>(n)));
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return std::nullopt;
  };
  hydra::msg::Hello h;
  h.name = "bad-1-raw";
  h.pid = static_cast<std::uint32_t>(getpid());
  h.host_id = hydra::HostIdentity();
  h.lease_ns = 2'000'000'000;
  h.token = server->token();  // the run token: a hand-made client needs it to declare
  ASSERT_TRUE(send(h));
  ASSERT_TRUE(receive(hydra::msg::kWelcome));
  hydra::Service out = in;
  out.name = "bad.to0";
  out.spacecraft = 1;
  ASSERT_TRUE(send(hydra::msg::Declare{1, out}));
  ASSERT_TRUE(receive(hydra::msg::kDeclared));
  auto ow_bytes = receive(hydra::msg::kOpenWriter);
  ASSERT_TRUE(ow_bytes);
  hydra::msg::OpenWriter ow;
  hydra::PacketHeader oh;
  oh.type_id = hydra::msg::kOpenWriter;
  ASSERT_TRUE(hydra::DecodeTyped(hydra::PacketView{oh, *ow_bytes}, ow).ok());
  auto writer = hydra::GetConnector(ow.transport).value()->OpenWriter(ow.spec);
  ASSERT_TRUE(writer.ok());
  hydra::msg::WriterReady wr;
  wr.link_id = ow.link_id;
  ASSERT_TRUE(send(wr));
  ASSERT_TRUE(receive(hydra::msg::kLinkUp));

  std::uint64_t packet_seq = 0;
  auto reply = [&](const WindowPacket& p, bool corrupt) {
    std::vector<std::byte> payload, packet;
    EncodeWindowPayload(p, payload);
    hydra::PacketHeader ph;
    ph.type_id = kWindowPacketTypeId;
    ph.sequence = packet_seq++;
    ph.true_time_ns = p.end.ns;
    ASSERT_TRUE(hydra::EncodePacket(ph, payload, packet).ok());
    if (corrupt) packet[hydra::kHeaderBytes + 3] ^= std::byte{0x40};  // a bit of the payload, after the CRC
    ASSERT_TRUE((*writer)->Send(packet).ok());
  };
  auto next = [&](WindowPacket& p) {
    auto m = (*sub)->Wait(5'000'000'000);
    ASSERT_TRUE(m.ok() && m->has_value());
    ASSERT_TRUE(DecodeWindowPayload((*m)->payload, p).ok());
  };
  WindowPacket got, mine;
  next(got);
  ASSERT_EQ(got.window, WindowPacket::kHello);
  EXPECT_EQ(got.local, std::vector<std::uint32_t>{0});
  mine.window = WindowPacket::kHello;
  mine.formation_size = 2;
  mine.lookahead = SimTime::Milliseconds(20);
  mine.local = {1};
  mine.local_names = {"sc1"};
  reply(mine, false);
  for (std::int64_t k = 0; k <= 3; ++k) {
    next(got);
    ASSERT_EQ(got.window, k);
    mine.Clear();
    mine.window = k;
    mine.end = SimTime::Milliseconds(20 * k);
    reply(mine, k == 3);
  }
  // Process 0 stops at window 3 and, leaving, says done.
  next(got);
  EXPECT_EQ(got.window, WindowPacket::kDone);
  mine.Clear();
  mine.window = WindowPacket::kDone;
  reply(mine, false);
  p0.join();
  EXPECT_EQ(run_error.message(),
            "lockstep window 3: the packet from process 'bad-1' (spacecraft 1 'sc1') was rejected (HYDRA "
            "rejected 1 "
            "packet bad-crc)");
  EXPECT_TRUE(finish_error.ok()) << finish_error.message();
}

}  // namespace
}  // namespace fast::spacecraft

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--xproc-child") {
    fast::spacecraft::ChildArgs a;
    for (int i = 2; i + 1 < argc; i += 2) {
      const std::string k = argv[i], v = argv[i + 1];
      if (k == "--server")
        a.server = v;
      else if (k == "--run")
        a.run = v;
      else if (k == "--process")
        a.process = std::stoi(v);
      else if (k == "--processes")
        a.processes = std::stoi(v);
      else if (k == "--spacecraft")
        a.n = std::stoi(v);
      else if (k == "--timing")
        a.timing = v == "local" ? fast::spacecraft::Timing::kLocal : fast::spacecraft::Timing::kGlobal;
      else if (k == "--seconds")
        a.seconds = std::stod(v);
      else if (k == "--chunk")
        a.chunk = std::stod(v);
      else if (k == "--stall-at")
        a.stall_at = std::stod(v);
      else if (k == "--peer-timeout-ms")
        a.peer_timeout_ms = std::stoll(v);
      else if (k == "--out")
        a.out = v;
      else if (k == "--pair")
        a.pair = v == "1";
      else if (k == "--block")
        a.block = v == "1";
    }
    return fast::spacecraft::ChildMain(a);
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
