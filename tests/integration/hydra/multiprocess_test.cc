// Multi-process HYDRA tests: kill -9 detection over shm (one host) and the server plus two clients
// in three network namespaces joined by veth pairs exchanging data over dds (the test creates and
// removes the namespaces; it needs root, as CI has).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/demo.h"
#include "fast/hydra/net.h"
#include "fast/hydra/server.h"

namespace fast::hydra {
namespace {

constexpr std::int64_t kMs = 1'000'000;
#if defined(__SANITIZE_THREAD__)
constexpr bool kUnderTsan = true;
#else
constexpr bool kUnderTsan = false;
#endif
constexpr const char* kTsanReason =
    "libddsc is not built with ThreadSanitizer; its internal atomics read as races";

// A child process whose stdout is collected line by line.
class Proc {
 public:
  Proc(const std::vector<std::string>& argv, const std::string& netns = "") {
    int fds[2];
    FAST_CHECK(pipe2(fds, O_CLOEXEC) == 0, "pipe");
    pid_ = fork();
    FAST_CHECK(pid_ >= 0, "fork");
    if (pid_ == 0) {
      if (!netns.empty()) {
        const int ns = open(("/var/run/netns/" + netns).c_str(), O_RDONLY | O_CLOEXEC);
        if (ns < 0 || setns(ns, CLONE_NEWNET) != 0) {
          _exit(126);
        }
      }
      dup2(fds[1], 1);
      std::vector<char*> args;
      for (auto& a : argv) {
        args.push_back(const_cast<char*>(a.c_str()));
      }
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] { ReadLoop(); });
  }
  ~Proc() {
    if (!reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    reader_.join();
    close(fd_);
  }
  pid_t pid() const { return pid_; }
  // SIGKILL; returns CLOCK_MONOTONIC just before the signal.
  std::int64_t Kill9() {
    const std::int64_t t = MonotonicNs();
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    reaped_ = true;
    return t;
  }
  // Waits for the process to exit and returns its exit code (-1 if killed by a signal).
  int Wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // Waits for the first line (from index `from`) starting with `prefix`.
  std::optional<std::string> WaitLine(const std::string& prefix, int timeout_ms, std::size_t from = 0,
                                      const std::string& contains = "") {
    std::unique_lock lock(mu_);
    std::optional<std::string> found;
    cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
      for (std::size_t i = from; i < lines_.size(); ++i) {
        if (lines_[i].rfind(prefix, 0) == 0 && lines_[i].find(contains) != std::string::npos) {
          found = lines_[i];
          return true;
        }
      }
      return eof_;
    });
    if (!found) {
      for (std::size_t i = from; i < lines_.size(); ++i) {
        if (lines_[i].rfind(prefix, 0) == 0 && lines_[i].find(contains) != std::string::npos) {
          found = lines_[i];
        }
      }
    }
    return found;
  }
  std::vector<std::string> Lines() {
    std::lock_guard lock(mu_);
    return lines_;
  }
  std::size_t LineCount() {
    std::lock_guard lock(mu_);
    return lines_.size();
  }
  std::size_t CountLines(const std::string& prefix) {
    std::lock_guard lock(mu_);
    return static_cast<std::size_t>(std::count_if(
        lines_.begin(), lines_.end(), [&](const std::string& l) { return l.rfind(prefix, 0) == 0; }));
  }

 private:
  void ReadLoop() {
    std::string partial;
    char buf[4096];
    for (;;) {
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) {
        break;
      }
      partial.append(buf, static_cast<std::size_t>(n));
      std::size_t nl;
      while ((nl = partial.find('\n')) != std::string::npos) {
        std::lock_guard lock(mu_);
        lines_.push_back(partial.substr(0, nl));
        partial.erase(0, nl + 1);
        cv_.notify_all();
      }
    }
    std::lock_guard lock(mu_);
    eof_ = true;
    cv_.notify_all();
  }
  pid_t pid_ = -1;
  int fd_ = -1;
  bool reaped_ = false;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::string> lines_;
  bool eof_ = false;
};

std::vector<std::string> Split(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) {
    out.push_back(w);
  }
  return out;
}

template <typename F>
bool WaitFor(F pred, int timeout_ms) {
  const std::int64_t deadline = MonotonicNs() + timeout_ms * kMs;
  while (MonotonicNs() < deadline) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

Service DemoSvc(std::int32_t sc) {
  Service s;
  s.name = "demo";
  s.spacecraft = sc;
  s.type = TypeOf<DemoSample>();
  s.max_payload = 256;
  return s;
}

// Receives `n` samples and checks their content and that k counts up by one.
void ExpectValidStream(Subscription& sub, std::int32_t sc, int n, std::uint64_t* first_k = nullptr) {
  std::optional<std::uint64_t> last;
  for (int i = 0; i < n; ++i) {
    auto m = sub.Wait(3000 * kMs);
    ASSERT_TRUE(m.ok() && m->has_value()) << "sample " << i;
    DemoSample s;
    ASSERT_TRUE(DecodeTyped(PacketView{(*m)->header, (*m)->payload}, s).ok());
    EXPECT_EQ(s.spacecraft, sc);
    EXPECT_EQ(s.value[0], static_cast<double>(s.k));
    EXPECT_EQ((*m)->header.sequence, s.k);
    if (last) {
      EXPECT_EQ(s.k, *last + 1);
    } else if (first_k) {
      *first_k = s.k;
    }
    last = s.k;
  }
}

TEST(MultiProcess, KillMinus9OverShmIsNoticedWithin50msAndTheRestartedClientIsRematched) {
  std::mutex log_mu;
  std::vector<std::pair<std::int64_t, std::string>> log;
  ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  so.log = [&](const std::string& line) {
    std::lock_guard lock(log_mu);
    log.emplace_back(MonotonicNs(), line);
  };
  auto server = Server::Start(so);
  ASSERT_TRUE(server.ok()) << server.error().message;
  const std::string addr = server.value()->address();

  ClientOptions co;
  co.name = "fsw";
  co.server = addr;
  auto fsw = Client::Connect(co);
  ASSERT_TRUE(fsw.ok());
  auto sub1 = fsw.value()->Consume(DemoSvc(1));
  auto sub2 = fsw.value()->Consume(DemoSvc(2));
  ASSERT_TRUE(sub1.ok() && sub2.ok());

  auto provider = [&](const std::string& name, int sc) {
    return std::make_unique<Proc>(
        std::vector<std::string>{HYDRA_PEER, "hydra-demo", "provide", "--server", addr, "--name", name,
                                 "--spacecraft", std::to_string(sc), "--rate-hz", "500", "--quiet"});
  };
  auto dyn = provider("dyn", 1);
  auto dyn2 = provider("dyn2", 2);
  ASSERT_TRUE(WaitFor([&] { return sub1.value()->connected() && sub2.value()->connected(); }, 10000));
  EXPECT_EQ(sub1.value()->transport(), Transport::kShm);  // another process on this host
  EXPECT_EQ(sub1.value()->provider(), "dyn");
  ExpectValidStream(*sub1.value(), 1, 50);
  ExpectValidStream(*sub2.value(), 2, 50);

  const std::int64_t t_kill = dyn->Kill9();
  ASSERT_TRUE(WaitFor(
      [&] {
        for (auto& e : fsw.value()->Events()) {
          if (e.kind == PeerEvent::Kind::kLost && e.peer == "dyn") return true;
        }
        return false;
      },
      2000));
  for (auto& e : fsw.value()->Events()) {
    if (e.kind == PeerEvent::Kind::kLost && e.peer == "dyn") {
      EXPECT_EQ(e.service, "demo@1");
      EXPECT_EQ(e.message, "connection closed");
      EXPECT_LT(e.mono_ns - t_kill, 50 * kMs)
          << "peer noticed after " << (e.mono_ns - t_kill) / 1000 << " us";
      std::printf("[measured] shm: kill -9 noticed by the peer after %lld us\n",
                  static_cast<long long>((e.mono_ns - t_kill) / 1000));
      break;
    }
  }
  {
    std::lock_guard lock(log_mu);
    auto it = std::find_if(log.begin(), log.end(),
                           [](auto& l) { return l.second == "client 'dyn' lost: connection closed"; });
    ASSERT_NE(it, log.end());
    EXPECT_LT(it->first - t_kill, 50 * kMs)
        << "server noticed after " << (it->first - t_kill) / 1000 << " us";
    std::printf("[measured] shm: kill -9 noticed by the server after %lld us\n",
                static_cast<long long>((it->first - t_kill) / 1000));
  }
  // The rest keep running.
  ExpectValidStream(*sub2.value(), 2, 50);
  EXPECT_FALSE(sub1.value()->connected());

  // A restarted client under the same name is matched again and its stream starts over.
  auto again = provider("dyn", 1);
  ASSERT_TRUE(WaitFor([&] { return sub1.value()->connected(); }, 10000));
  std::uint64_t first_k = 99;
  ExpectValidStream(*sub1.value(), 1, 20, &first_k);
  EXPECT_EQ(first_k, 0u);
  EXPECT_EQ(sub1.value()->counters().rejected_total(), 0u);
}

TEST(Commands, HydraCtlBroadcastsRunControlAndBadArgumentsAreRefused) {
  ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  auto server = Server::Start(so);
  ASSERT_TRUE(server.ok());
  const std::string addr = server.value()->address();
  ClientOptions co;
  co.name = "watcher";
  co.server = addr;
  auto watcher = Client::Connect(co);
  ASSERT_TRUE(watcher.ok());
  std::mutex mu;
  std::vector<std::string> seen;
  watcher.value()->OnRunControl([&](RunState st, const std::string& by) {
    std::lock_guard lock(mu);
    seen.push_back(std::string(ToString(st)) + " " + by.substr(0, 10));
  });
  for (const char* cmd : {"start", "pause", "stop"}) {
    Proc ctl({HYDRA_PEER, "hydra-ctl", cmd, "--server", addr});
    auto line = ctl.WaitLine("run state", 10000);
    ASSERT_TRUE(line) << cmd;
    EXPECT_EQ(*line, std::string("run state ") + std::string(ToString(ParseRunCommand(cmd).value())));
  }
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard lock(mu);
        return seen.size() == 3;
      },
      5000));
  {
    std::lock_guard lock(mu);
    EXPECT_EQ(seen,
              (std::vector<std::string>{"running hydra-ctl-", "paused hydra-ctl-", "stopped hydra-ctl-"}));
  }
  // A bad transport is refused with exit code 2 before anything connects.
  Proc bad({HYDRA_PEER, "hydra-demo", "consume", "--name", "x", "--server", addr, "--transport",
            "carrier-pigeon"});
  EXPECT_EQ(bad.Wait(), 2);
  EXPECT_EQ(server.value()->Clients(), std::vector<std::string>{"watcher"});
}

// `fast server` under a flood of reconnecting clients still ends at once on SIGTERM (the old
// server spun on a client that never stopped sending and never looked at the stop flag), and
// hydra-ctl needs the run token that --token-file wrote.
TEST(Commands, ServerEndsOnSigtermUnderFloodAndHydraCtlNeedsTheRunToken) {
  const std::string dir = ::testing::TempDir() + "hydra_sigterm_" + std::to_string(getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  const std::string token_file = dir + "/token";
  Proc server(
      {HYDRA_PEER, "server", "--listen", "127.0.0.1:0", "--pps-period-ms", "10", "--token-file", token_file});
  ASSERT_TRUE(server.WaitLine("ready", 10000));
  auto listening = server.WaitLine("", 1000, 0, "server listening on 127.0.0.1:");
  ASSERT_TRUE(listening);
  const std::string addr = listening->substr(listening->find("127.0.0.1:"));
  auto token = ReadTokenFile(token_file);
  ASSERT_TRUE(token.ok()) << token.error().message;
  EXPECT_EQ(token->size(), kTokenChars);

  Proc good({HYDRA_PEER, "hydra-ctl", "start", "--server", addr, "--token-file", token_file});
  auto line = good.WaitLine("run state", 10000);
  ASSERT_TRUE(line);
  EXPECT_EQ(*line, "run state running");
  EXPECT_EQ(good.Wait(), 0);
  // Without --token-file, from the file the server wrote for this user on this host.
  Proc local({HYDRA_PEER, "hydra-ctl", "pause", "--server", addr});
  line = local.WaitLine("run state", 10000);
  ASSERT_TRUE(line);
  EXPECT_EQ(*line, "run state paused");
  EXPECT_EQ(local.Wait(), 0);
  const std::string wrong_file = dir + "/wrong";
  ASSERT_TRUE(WriteTokenFile(wrong_file, std::string(kTokenChars, 'f')).ok());
  Proc wrong({HYDRA_PEER, "hydra-ctl", "stop", "--server", addr, "--token-file", wrong_file});
  EXPECT_EQ(wrong.Wait(), 1);  // refused at the hello
  EXPECT_TRUE(server.WaitLine("", 5000, 0, "refused client 'hydra-ctl-"));

  std::atomic<bool> stop{false};
  std::atomic<int> floods{0};
  std::thread flooder([&] {
    auto where = ParseHostPort(addr, 0);
    std::vector<std::byte> burst;
    const auto one = EncodeControl(msg::Heartbeat{}, 1);
    while (burst.size() < 1'000'000) burst.insert(burst.end(), one.begin(), one.end());
    while (!stop.load()) {
      auto fd = ConnectTcp(*where, 200 * kMs);
      if (!fd.ok()) return;  // the server is gone
      msg::Hello h;
      h.name = "flood";
      h.token = *token;
      h.lease_ns = 60'000 * kMs;
      (void)WriteAll(fd->get(), EncodeControl(h, 1));
      while (!stop.load() && WriteAll(fd->get(), burst).ok()) {
      }
      ++floods;
    }
  });
  ASSERT_TRUE(WaitFor([&] { return floods.load() >= 3; }, 10000));
  kill(server.pid(), SIGTERM);
  // A watchdog: a server that does not end within 10 s is killed, and the test fails.
  std::atomic<bool> ended{false};
  std::thread watchdog([&] {
    if (!WaitFor([&] { return ended.load(); }, 10000)) kill(server.pid(), SIGKILL);
  });
  const int code = server.Wait();
  ended = true;
  stop = true;
  watchdog.join();
  flooder.join();
  EXPECT_EQ(code, 0);
  EXPECT_FALSE(std::ifstream(token_file).good());  // removed at stop
  (void)std::system(("rm -rf " + dir).c_str());
}

// Three network namespaces: S (server, bridge br0), A (provider) and B (consumer), joined by veth
// pairs to the bridge in S.
class Namespaces {
 public:
  Namespaces() {
    const std::string id = std::to_string(getpid());
    s_ = "fhs" + id;
    a_ = "fha" + id;
    b_ = "fhb" + id;
    const std::string script =
        "set -e\n"
        "for n in " +
        s_ + " " + a_ + " " + b_ +
        "; do ip netns add $n; ip -n $n link set lo up; done\n"
        "ip -n " +
        s_ +
        " link add br0 type bridge mcast_snooping 0\n"
        "ip -n " +
        s_ +
        " addr add 10.77.0.1/24 dev br0\n"
        "ip -n " +
        s_ +
        " link set br0 up\n"
        "i=2; for n in " +
        a_ + " " + b_ +
        "; do\n"
        "  ip -n " +
        s_ +
        " link add p$i type veth peer name eth0 netns $n\n"
        "  ip -n " +
        s_ +
        " link set p$i master br0 up\n"
        "  ip -n $n addr add 10.77.0.$i/24 dev eth0\n"
        "  ip -n $n link set eth0 up\n"
        "  ip -n $n route add 224.0.0.0/4 dev eth0\n"
        "  i=$((i+1))\n"
        "done\n";
    ok_ = std::system(("bash -c '" + script + "' >/dev/null 2>&1").c_str()) == 0;
  }
  ~Namespaces() {
    for (auto& n : {s_, a_, b_}) {
      (void)std::system(("ip netns del " + n + " 2>/dev/null").c_str());
    }
  }
  bool ok() const { return ok_; }
  const std::string& s() const { return s_; }
  const std::string& a() const { return a_; }
  const std::string& b() const { return b_; }

 private:
  std::string s_, a_, b_;
  bool ok_ = false;
};

std::int64_t FirstField(const std::string& line, std::size_t index) {
  return std::stoll(Split(line).at(index));
}

TEST(MultiHost, ServerAndTwoClientsInThreeNamespacesExchangeOverDdsAndNoticeKill9Within300ms) {
  if (kUnderTsan) {
    GTEST_SKIP() << kTsanReason;
  }
  if (geteuid() != 0) {
    GTEST_SKIP() << "needs root to create network namespaces";
  }
  Namespaces ns;
  ASSERT_TRUE(ns.ok()) << "could not create the namespaces and veth pairs";
  const std::string addr = "10.77.0.1:7400";
  Proc server({HYDRA_PEER, "server", "--listen", addr, "--pps-period-ms", "100"}, ns.s());
  ASSERT_TRUE(server.WaitLine("ready", 5000));
  auto provider = [&] {
    return std::make_unique<Proc>(
        std::vector<std::string>{HYDRA_PEER, "hydra-demo", "provide", "--server", addr, "--name", "dyn",
                                 "--rate-hz", "200", "--quiet"},
        ns.a());
  };
  auto dyn = provider();
  Proc fsw({HYDRA_PEER, "hydra-demo", "consume", "--server", addr, "--name", "fsw"}, ns.b());
  auto appeared = fsw.WaitLine("event", 15000);
  ASSERT_TRUE(appeared) << "no link event from the consumer";
  auto f = Split(*appeared);
  ASSERT_GE(f.size(), 7u);
  EXPECT_EQ(f[2], "appeared");
  EXPECT_EQ(f[3], "demo@1");
  EXPECT_EQ(f[4], "dyn");
  EXPECT_EQ(f[5], "dds");  // different network namespaces are different hosts

  // 100 samples arrive, each valid, k counting up by one.
  ASSERT_TRUE(WaitFor([&] { return fsw.CountLines("data ") >= 100; }, 15000));
  std::vector<std::string> data;
  for (auto& l : fsw.Lines()) {
    if (l.rfind("data ", 0) == 0) {
      data.push_back(l);
    }
  }
  ASSERT_GE(data.size(), 100u);
  for (std::size_t i = 0; i < data.size(); ++i) {
    auto d = Split(data[i]);
    ASSERT_EQ(d.size(), 6u);
    EXPECT_EQ(d[5], "1") << data[i];
    if (i > 0) {
      EXPECT_EQ(std::stoull(d[3]), std::stoull(Split(data[i - 1])[3]) + 1) << data[i];
    }
  }

  const std::size_t before = fsw.LineCount();
  const std::int64_t t_kill = dyn->Kill9();
  auto lost = fsw.WaitLine("event", 3000, before, " lost ");
  ASSERT_TRUE(lost);
  auto lf = Split(*lost);
  EXPECT_EQ(lf[2], "lost");
  EXPECT_EQ(lf[4], "dyn");
  EXPECT_LT(FirstField(*lost, 1) - t_kill, 300 * kMs) << *lost;
  std::printf("[measured] dds: kill -9 noticed by the peer after %lld us\n",
              static_cast<long long>((FirstField(*lost, 1) - t_kill) / 1000));
  ASSERT_TRUE(WaitFor(
      [&] {
        for (auto& l : server.Lines()) {
          if (l.find("client 'dyn' lost:") != std::string::npos) return true;
        }
        return false;
      },
      3000));
  for (auto& l : server.Lines()) {
    if (l.find("client 'dyn' lost:") != std::string::npos) {
      EXPECT_LT(FirstField(l, 0) - t_kill, 300 * kMs) << l;
      std::printf("[measured] dds: kill -9 noticed by the server after %lld us\n",
                  static_cast<long long>((FirstField(l, 0) - t_kill) / 1000));
      break;
    }
  }

  // Restarted, it is matched again over dds and its stream starts at k = 0.
  const std::size_t mark = fsw.LineCount();
  auto dyn2 = provider();
  auto back = fsw.WaitLine("event", 15000, mark, " appeared ");
  ASSERT_TRUE(back);
  EXPECT_EQ(Split(*back)[2], "appeared");
  auto first = fsw.WaitLine("data", 15000, mark);
  ASSERT_TRUE(first);
  EXPECT_EQ(Split(*first)[3], "0");
  EXPECT_EQ(Split(*first)[5], "1");
}

TEST(MultiHost, DdsLivelinessLeaseNoticesAKilledWriterWithin300ms) {
  if (kUnderTsan) {
    GTEST_SKIP() << kTsanReason;
  }
  if (geteuid() != 0) {
    GTEST_SKIP() << "needs root to create network namespaces";
  }
  Namespaces ns;
  ASSERT_TRUE(ns.ok());
  const std::string link = "lease" + std::to_string(getpid());
  Proc reader({HYDRA_PEER, "dds-reader", link}, ns.b());
  ASSERT_TRUE(reader.WaitLine("ready", 10000));
  Proc writer({HYDRA_PEER, "dds-writer", link}, ns.a());
  ASSERT_TRUE(writer.WaitLine("ready", 15000));
  ASSERT_TRUE(WaitFor([&] { return reader.CountLines("data ") > 10; }, 10000));
  EXPECT_FALSE(reader.WaitLine("writer-lost", 0));
  const std::int64_t t_kill = writer.Kill9();
  auto lost = reader.WaitLine("writer-lost", 3000);
  ASSERT_TRUE(lost);
  const std::int64_t dt = FirstField(*lost, 1) - t_kill;
  EXPECT_LT(dt, 300 * kMs) << "lease noticed after " << dt / 1000 << " us";
  EXPECT_GT(dt, 100 * kMs) << "faster than a 200 ms lease allows: not the lease that noticed";
  std::printf("[measured] dds liveliness lease (200 ms): killed writer noticed after %lld us\n",
              static_cast<long long>(dt / 1000));
}

}  // namespace
}  // namespace fast::hydra
