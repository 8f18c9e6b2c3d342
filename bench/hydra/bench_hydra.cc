// HYDRA benchmark: one-way latency (half the ping-pong round trip, Packet encode and decode
// included) and throughput for 64 B and 1 KiB payloads over every connector, plus Cyclone's own
// `ddsperf` ping-pong in the same network namespace for the dds ratio; and the server_flood rows:
// the server's PPS and a well-behaved client's declaration round trip while 1, 5 or 20 other
// clients flood it (valid packets, as fast as they can, reconnecting when dropped) or stall (ask
// for replies and never read them).
//
//   bench_hydra [--json PATH] [--roundtrips N] [--only server_flood]
//
// Every measurement runs in fresh processes pinned to separate cores (CPU 0 pings, CPU 1 echoes);
// inproc uses two threads of one process. dds and ddsperf run in a private network namespace.
#include <fcntl.h>
#include <linux/futex.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fast/hydra/client.h"
#include "fast/hydra/connector.h"
#include "fast/hydra/net.h"
#include "fast/hydra/packet.h"
#include "fast/hydra/server.h"
#include "network_namespace.h"

namespace hy = fast::hydra;

namespace {

enum : std::uint32_t { kPing = 1, kBlast = 2, kDone = 3, kStop = 4 };

struct Case {
  std::string label;  // "shm-busy"
  hy::Transport transport;
  hy::WaitMode wait;
  std::size_t bytes;
  int roundtrips;
  int blast;
};

struct Result {
  std::string label;
  std::size_t bytes = 0;
  double p50_us = 0, p99_us = 0, p999_us = -1, msgs_per_s = 0;
  bool ok = false;
  std::string error;
};

void Pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  sched_setaffinity(0, sizeof set, &set);
}

hy::LinkSpec Spec(const std::string& name) {
  hy::LinkSpec s;
  s.name = name;
  s.max_message_bytes = 2048;
  s.depth = 256;
  s.send_timeout_ns = 10'000'000'000;
  return s;
}

// Opens a reader, retrying while the writer end does not exist yet.
fast::core::Result<std::unique_ptr<hy::LinkReader>> OpenReaderRetry(hy::Connector& c, const hy::LinkSpec& s,
                                                                    hy::WaitMode w) {
  const std::int64_t deadline = hy::MonotonicNs() + 10'000'000'000;
  for (;;) {
    auto r = c.OpenReader(s, w);
    if (r.ok() || hy::MonotonicNs() > deadline) {
      return r;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

std::vector<std::byte> Encode(std::uint32_t type, std::uint64_t seq, std::size_t bytes) {
  std::vector<std::byte> payload(bytes, std::byte{0x5a});
  hy::PacketHeader h;
  h.type_id = type;
  h.sequence = seq;
  std::vector<std::byte> out;
  (void)hy::EncodePacket(h, payload, out);
  return out;
}

// Receives one valid packet; 0 type on timeout or error.
std::uint32_t ReceiveOne(hy::LinkReader& r, std::vector<std::byte>& buf, hy::PacketDecoder& dec,
                         std::int64_t timeout_ns) {
  const std::int64_t deadline = hy::MonotonicNs() + timeout_ns;
  for (;;) {
    auto n = r.Receive(buf, 100'000'000);
    if (!n.ok()) {
      return 0;
    }
    if (*n > 0) {
      hy::Decoded d = dec.Decode(std::span(buf).first(*n));
      if (d.ok()) {
        return d.packet.header.type_id;
      }
    }
    if (hy::MonotonicNs() > deadline) {
      return 0;
    }
  }
}

std::string Fail(const std::string& what) {
  return "error " + what;
}

int EchoMain(const Case& c, const std::string& base) {
  auto conn = hy::GetConnector(c.transport);
  auto pong = conn.value()->OpenWriter(Spec(base + "-pong"));
  if (!pong.ok()) {
    return 2;
  }
  auto ping = OpenReaderRetry(*conn.value(), Spec(base + "-ping"), c.wait);
  if (!ping.ok()) {
    return 3;
  }
  if (!pong.value()->WaitForReader(10'000'000'000).ok()) {
    return 4;
  }
  std::vector<std::byte> buf(2048);
  hy::PacketDecoder dec;
  int blasted = 0;
  const auto done = Encode(kDone, 0, c.bytes);
  for (;;) {
    auto n = ping.value()->Receive(buf, 1'000'000'000);
    if (!n.ok()) {
      return 5;
    }
    if (*n == 0) {
      continue;
    }
    hy::Decoded d = dec.Decode(std::span(buf).first(*n));
    if (!d.ok()) {
      return 6;
    }
    switch (d.packet.header.type_id) {
      case kPing:
        if (!pong.value()->Send(std::span(buf).first(*n)).ok()) {
          return 7;
        }
        break;
      case kBlast:
        if (++blasted == c.blast) {
          if (!pong.value()->Send(done).ok()) {
            return 8;
          }
        }
        break;
      case kStop:
        return 0;
      default:
        return 9;
    }
  }
}

std::string PingMain(const Case& c, const std::string& base) {
  auto conn = hy::GetConnector(c.transport);
  auto ping = conn.value()->OpenWriter(Spec(base + "-ping"));
  if (!ping.ok()) {
    return Fail(ping.error().message);
  }
  auto pong = OpenReaderRetry(*conn.value(), Spec(base + "-pong"), c.wait);
  if (!pong.ok()) {
    return Fail(pong.error().message);
  }
  if (auto st = ping.value()->WaitForReader(10'000'000'000); !st.ok()) {
    return Fail(st.message());
  }
  std::vector<std::byte> buf(2048);
  hy::PacketDecoder dec;
  const int warmup = std::max(200, c.roundtrips / 10);
  std::vector<std::int64_t> rtt;
  rtt.reserve(static_cast<std::size_t>(c.roundtrips));
  for (int i = 0; i < warmup + c.roundtrips; ++i) {
    const std::int64_t t0 = hy::MonotonicNs();
    const auto pkt = Encode(kPing, static_cast<std::uint64_t>(i), c.bytes);
    if (auto st = ping.value()->Send(pkt); !st.ok()) {
      return Fail(st.message());
    }
    if (ReceiveOne(*pong.value(), buf, dec, 10'000'000'000) != kPing) {
      return Fail("no pong");
    }
    const std::int64_t t1 = hy::MonotonicNs();
    if (i >= warmup) {
      rtt.push_back(t1 - t0);
    }
  }
  const std::int64_t b0 = hy::MonotonicNs();
  for (int i = 0; i < c.blast; ++i) {
    const auto pkt = Encode(kBlast, static_cast<std::uint64_t>(i), c.bytes);
    if (auto st = ping.value()->Send(pkt); !st.ok()) {
      return Fail(st.message());
    }
  }
  if (ReceiveOne(*pong.value(), buf, dec, 30'000'000'000) != kDone) {
    return Fail("no blast acknowledgement");
  }
  const std::int64_t b1 = hy::MonotonicNs();
  (void)ping.value()->Send(Encode(kStop, 0, c.bytes));
  std::sort(rtt.begin(), rtt.end());
  auto pct = [&](double q) {
    const auto idx = std::min(rtt.size() - 1, static_cast<std::size_t>(q * static_cast<double>(rtt.size())));
    return static_cast<double>(rtt[idx]) / 2.0 / 1000.0;  // one way, in microseconds
  };
  std::ostringstream out;
  out << "ok " << pct(0.5) << ' ' << pct(0.99) << ' ' << pct(0.999) << ' '
      << static_cast<double>(c.blast) * 1e9 / static_cast<double>(b1 - b0);
  // Give the echo side a moment to take the stop message before the writer disappears.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return out.str();
}

Result Parse(const Case& c, const std::string& line) {
  Result r;
  r.label = c.label;
  r.bytes = c.bytes;
  std::istringstream in(line);
  std::string tag;
  in >> tag;
  if (tag != "ok") {
    r.error = line.empty() ? "child failed" : line;
    return r;
  }
  in >> r.p50_us >> r.p99_us >> r.p999_us >> r.msgs_per_s;
  r.ok = static_cast<bool>(in);
  return r;
}

std::string ReadAll(int fd) {
  std::string s;
  char buf[512];
  for (;;) {
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) {
      break;
    }
    s.append(buf, static_cast<std::size_t>(n));
  }
  while (!s.empty() && (s.back() == '\n')) {
    s.pop_back();
  }
  return s;
}

Result RunCase(const Case& c, int index) {
  const std::string base = "bench-" + std::to_string(getpid()) + "-" + std::to_string(index);
  int fds[2];
  if (pipe(fds) != 0) {
    return Result{c.label, c.bytes, 0, 0, -1, 0, false, "pipe"};
  }
  if (c.transport == hy::Transport::kInproc) {
    const pid_t p = fork();
    if (p == 0) {
      close(fds[0]);
      alarm(120);
      std::thread echo([&] {
        Pin(1);
        EchoMain(c, base);
      });
      Pin(0);
      const std::string s = PingMain(c, base) + "\n";
      echo.join();
      (void)!write(fds[1], s.data(), s.size());
      _exit(0);
    }
    close(fds[1]);
    const std::string line = ReadAll(fds[0]);
    close(fds[0]);
    waitpid(p, nullptr, 0);
    return Parse(c, line);
  }
  const pid_t echo = fork();
  if (echo == 0) {
    close(fds[0]);
    close(fds[1]);
    alarm(120);
    Pin(1);
    _exit(EchoMain(c, base));
  }
  const pid_t pinger = fork();
  if (pinger == 0) {
    close(fds[0]);
    alarm(120);
    Pin(0);
    const std::string s = PingMain(c, base) + "\n";
    (void)!write(fds[1], s.data(), s.size());
    _exit(0);
  }
  close(fds[1]);
  const std::string line = ReadAll(fds[0]);
  close(fds[0]);
  waitpid(pinger, nullptr, 0);
  int status = 0;
  // The echo side exits on the stop message; do not wait forever if it was lost.
  for (int i = 0; i < 200 && waitpid(echo, &status, WNOHANG) == 0; ++i) {
    usleep(10000);
  }
  kill(echo, SIGKILL);
  waitpid(echo, nullptr, 0);
  return Parse(c, line);
}

// Runs `ddsperf ping size S waitset` against `ddsperf pong waitset` and returns the median of its
// per-second percentiles (ddsperf records half the round trip, as we do).
Result RunDdsperf(std::size_t bytes) {
  Result r;
  r.label = "ddsperf";
  r.bytes = bytes;
  auto run = [](const std::string& server_cmd, const std::string& client_cmd) {
    const std::string cmd = "(" + server_cmd + " >/dev/null 2>&1 &); sleep 0.3; " + client_cmd + " 2>&1";
    std::string out;
    FILE* f = popen(cmd.c_str(), "r");
    if (!f) {
      return out;
    }
    char buf[1024];
    while (fgets(buf, sizeof buf, f)) {
      out += buf;
    }
    pclose(f);
    return out;
  };
  const std::string size = std::to_string(bytes);
  const std::string pp = run("taskset -c 1 ddsperf -D 5 pong waitset",
                             "taskset -c 0 ddsperf -D 4 ping size " + size + " waitset");
  std::vector<double> p50, p99;
  std::istringstream in(pp);
  for (std::string line; std::getline(in, line);) {
    auto at50 = line.find(" 50% ");
    auto at99 = line.find(" 99% ");
    if (at50 == std::string::npos || at99 == std::string::npos) {
      continue;
    }
    // ddsperf already reports half the round trip.
    p50.push_back(std::stod(line.substr(at50 + 5)));
    p99.push_back(std::stod(line.substr(at99 + 5)));
  }
  if (p50.empty()) {
    r.error = "no ddsperf ping output";
    return r;
  }
  std::sort(p50.begin(), p50.end());
  std::sort(p99.begin(), p99.end());
  r.p50_us = p50[p50.size() / 2];
  r.p99_us = p99[p99.size() / 2];
  r.ok = true;
  return r;
}

// ddsperf sub prints "rate X kS/s" per second; returns the median interval rate in messages/s.
double DdsperfThroughput(std::size_t bytes) {
  const std::string size = std::to_string(bytes);
  const std::string cmd = "(taskset -c 0 ddsperf -D 3 pub size " + size +
                          " >/dev/null 2>&1 &); taskset -c 1 ddsperf -D 4 sub waitset 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) {
    return 0;
  }
  std::vector<double> rates;
  char buf[1024];
  while (fgets(buf, sizeof buf, f)) {
    std::string line(buf);
    auto at = line.find(" rate ");
    if (at == std::string::npos) {
      continue;
    }
    const double v = std::stod(line.substr(at + 6));
    const bool kilo = line.find("kS/s", at) != std::string::npos && line.find("kS/s", at) < line.find('(');
    if (v > 0) {
      rates.push_back(kilo ? v * 1000 : v);
    }
  }
  pclose(f);
  if (rates.empty()) {
    return 0;
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
}

// The floor under shm-block: a bare futex ping-pong between two processes on separate cores, no
// ring and no packet. Reported as connector "futex-raw" (bytes 0) so the shm-block row can be read
// against what waking a sleeping vCPU costs on this machine today.
Result RawFutexFloor(int roundtrips) {
  Result r;
  r.label = "futex-raw";
  void* mem = mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (mem == MAP_FAILED) {
    r.error = "mmap";
    return r;
  }
  auto* ping = new (mem) std::atomic<std::uint32_t>(0);
  auto* pong = new (static_cast<std::byte*>(mem) + 128) std::atomic<std::uint32_t>(0);
  auto wait = [](std::atomic<std::uint32_t>* w, std::uint32_t target) {
    for (std::uint32_t v; (v = w->load()) < target;) {
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(w), FUTEX_WAIT, v, nullptr, nullptr, 0);
    }
  };
  auto wake = [](std::atomic<std::uint32_t>* w, std::uint32_t v) {
    w->store(v);
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(w), FUTEX_WAKE, 1, nullptr, nullptr, 0);
  };
  const auto n = static_cast<std::uint32_t>(roundtrips);
  const pid_t child = fork();
  if (child == 0) {
    alarm(60);
    Pin(1);
    for (std::uint32_t i = 1; i <= n; ++i) {
      wait(ping, i);
      wake(pong, i);
    }
    _exit(0);
  }
  Pin(0);
  std::vector<std::int64_t> rtt;
  for (std::uint32_t i = 1; i <= n; ++i) {
    const std::int64_t t0 = hy::MonotonicNs();
    wake(ping, i);
    wait(pong, i);
    rtt.push_back(hy::MonotonicNs() - t0);
  }
  waitpid(child, nullptr, 0);
  munmap(mem, 4096);
  std::sort(rtt.begin(), rtt.end());
  auto pct = [&](double q) {
    return static_cast<double>(
               rtt[std::min(rtt.size() - 1, static_cast<std::size_t>(q * static_cast<double>(rtt.size())))]) /
           2000.0;
  };
  r.p50_us = pct(0.5);
  r.p99_us = pct(0.99);
  r.p999_us = pct(0.999);
  r.ok = true;
  return r;
}

// ---- server_flood ----

struct FloodRow {
  std::string mode;                       // idle, flood or stall
  int clients = 0;                        // misbehaving clients
  double pps_gap_ms = 0;                  // largest |interval - period| between PPS arrivals at the watcher
  double rtt_p50_us = 0, rtt_max_us = 0;  // Provide() of the well-behaved client
  double rtt_ratio = 0;                   // p50 over the idle p50
  std::uint64_t dropped = 0;              // misbehaving connections the server dropped
  bool ok = false;
  std::string error;
};

// The misbehaving clients, in a child process on the other CPU: `n` threads, each connecting,
// saying hello (with the token: the worst case) and then flooding or stalling until dropped, then
// again, until the parent kills the process.
[[noreturn]] void Misbehave(std::uint16_t port, const std::string& token, const std::string& mode, int n) {
  Pin(1);
  std::vector<std::thread> ts;
  for (int k = 0; k < n; ++k) {
    ts.emplace_back([=] {
      std::vector<std::byte> burst;
      std::uint64_t seq = 1;
      while (burst.size() < 256 * 1024) {
        std::vector<std::byte> one;
        if (mode == "flood") {
          one = hy::EncodeControl(hy::msg::Heartbeat{}, seq);
        } else {
          hy::Service s;
          s.name = "x";
          s.type = hy::DataType{"T", 1, 1};
          s.max_payload = 0;  // invalid: refused with a message, which is never read
          one = hy::EncodeControl(hy::msg::Declare{static_cast<std::uint32_t>(seq), s}, seq);
        }
        ++seq;
        burst.insert(burst.end(), one.begin(), one.end());
      }
      for (int round = 0;; ++round) {
        hy::UniqueFd fd(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
        if (mode == "stall") {
          int small = 4096;
          setsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
        }
        sockaddr_in sa{};
        sa.sin_family = AF_INET;
        sa.sin_port = htons(port);
        sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (connect(fd.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
          continue;
        }
        hy::msg::Hello h;
        h.name = mode + std::to_string(k) + "-" + std::to_string(round);
        h.lease_ns = 60'000'000'000;
        h.token = token;
        if (!hy::WriteAll(fd.get(), hy::EncodeControl(h, 1)).ok()) continue;
        while (hy::WriteAll(fd.get(), burst).ok()) {
        }
      }
    });
  }
  for (auto& t : ts) t.join();
  _exit(0);
}

FloodRow MeasureServer(hy::Server& server, hy::Client& watcher, const std::string& mode, int n,
                       std::int64_t period_ns, std::int64_t duration_ns) {
  FloodRow row;
  row.mode = mode;
  row.clients = n;
  pid_t child = -1;
  const std::uint64_t dropped0 = server.stats().dropped_flooding + server.stats().dropped_slow;
  if (n > 0) {
    child = fork();
    if (child == 0) Misbehave(server.port(), server.token(), mode, n);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the misbehaviour under way
  }
  std::mutex mu;
  std::vector<std::int64_t> pps;
  watcher.OnPps([&](std::uint64_t, std::int64_t) {
    std::lock_guard lock(mu);
    pps.push_back(hy::MonotonicNs());
  });
  std::vector<std::int64_t> rtt;
  const std::int64_t end = hy::MonotonicNs() + duration_ns;
  for (int i = 0; hy::MonotonicNs() < end; ++i) {
    hy::Service s;
    s.name = "rt" + std::to_string(i);
    s.type = hy::DataType{"T", 1, 1};
    const std::int64_t t0 = hy::MonotonicNs();
    auto p = watcher.Provide(s);
    if (!p.ok()) {
      row.error = p.error().message;
      break;
    }
    rtt.push_back(hy::MonotonicNs() - t0);
    // One round trip every 2 ms: a well-behaved client, far inside the server's input budget.
    std::this_thread::sleep_until(
        std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0 + 2'000'000)));
  }
  watcher.OnPps({});
  if (child > 0) {
    kill(child, SIGKILL);
    waitpid(child, nullptr, 0);
  }
  row.dropped = server.stats().dropped_flooding + server.stats().dropped_slow - dropped0;
  std::lock_guard lock(mu);
  if (pps.size() < 3 || rtt.empty()) {
    if (row.error.empty()) row.error = "no PPS or no round trip";
    return row;
  }
  std::int64_t gap = 0;
  for (std::size_t i = 1; i < pps.size(); ++i) gap = std::max(gap, std::abs(pps[i] - pps[i - 1] - period_ns));
  gap = std::max(gap, hy::MonotonicNs() - pps.back() - period_ns);
  std::sort(rtt.begin(), rtt.end());
  row.pps_gap_ms = static_cast<double>(gap) / 1e6;
  row.rtt_p50_us = static_cast<double>(rtt[rtt.size() / 2]) / 1e3;
  row.rtt_max_us = static_cast<double>(rtt.back()) / 1e3;
  row.ok = row.error.empty();
  return row;
}

std::vector<FloodRow> RunServerFlood() {
  Pin(0);
  constexpr std::int64_t kPeriod = 10'000'000;
  hy::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = kPeriod;
  so.runtime_token_file = false;
  auto server = hy::Server::Start(so);
  std::vector<FloodRow> rows;
  if (!server.ok()) {
    FloodRow r;
    r.error = server.error().message;
    rows.push_back(r);
    return rows;
  }
  hy::ClientOptions co;
  co.name = "watcher";
  co.server = (*server)->address();
  co.token = (*server)->token();
  co.lease_ns = 5'000'000'000;
  auto watcher = hy::Client::Connect(co);
  if (!watcher.ok()) {
    FloodRow r;
    r.error = watcher.error().message;
    rows.push_back(r);
    return rows;
  }
  rows.push_back(MeasureServer(**server, **watcher, "idle", 0, kPeriod, 2'000'000'000));
  const double idle = rows.back().rtt_p50_us;
  for (const char* mode : {"flood", "stall"}) {
    for (int n : {1, 5, 20}) {
      rows.push_back(MeasureServer(**server, **watcher, mode, n, kPeriod, 2'000'000'000));
      rows.back().rtt_ratio = idle > 0 ? rows.back().rtt_p50_us / idle : 0;
    }
  }
  rows.front().rtt_ratio = 1;
  cpu_set_t all;
  CPU_ZERO(&all);
  for (int c = 0; c < CPU_SETSIZE; ++c) CPU_SET(c, &all);
  sched_setaffinity(0, sizeof all, &all);
  return rows;
}

std::string FloodJson(const FloodRow& r) {
  char line[512];
  std::snprintf(
      line, sizeof line,
      "  {\"connector\": \"server_flood\", \"mode\": \"%s\", \"clients\": %d, \"pps_gap_ms\": %.3f, "
      "\"rtt_p50_us\": %.1f, \"rtt_max_us\": %.1f, \"rtt_ratio\": %.2f, \"dropped\": %llu}",
      r.mode.c_str(), r.clients, r.pps_gap_ms, r.rtt_p50_us, r.rtt_max_us, r.rtt_ratio,
      static_cast<unsigned long long>(r.dropped));
  return line;
}

void PrintFlood(const std::vector<FloodRow>& rows) {
  std::printf("%-12s %-6s %7s %10s %11s %11s %9s %8s\n", "row", "mode", "clients", "pps_gap_ms", "rtt_p50_us",
              "rtt_max_us", "rtt_ratio", "dropped");
  for (const auto& r : rows) {
    if (!r.ok) {
      std::printf("%-12s %-6s %7d  FAILED: %s\n", "server_flood", r.mode.c_str(), r.clients, r.error.c_str());
      continue;
    }
    std::printf("%-12s %-6s %7d %10.3f %11.1f %11.1f %9.2f %8llu\n", "server_flood", r.mode.c_str(),
                r.clients, r.pps_gap_ms, r.rtt_p50_us, r.rtt_max_us, r.rtt_ratio,
                static_cast<unsigned long long>(r.dropped));
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string json;
  std::string only;
  int roundtrips = 20000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else if (a == "--roundtrips" && i + 1 < argc) {
      roundtrips = std::stoi(argv[++i]);
    } else if (a == "--only" && i + 1 < argc && std::string(argv[i + 1]) == "server_flood") {
      only = argv[++i];
    } else {
      std::cerr << "usage: bench_hydra [--json PATH] [--roundtrips N] [--only server_flood]\n";
      return 2;
    }
  }
  // The server rows first: the DDS rows below move this process into a network namespace.
  const std::vector<FloodRow> flood = RunServerFlood();
  PrintFlood(flood);
  bool flood_ok = std::all_of(flood.begin(), flood.end(), [](const FloodRow& r) { return r.ok; });
  if (only == "server_flood") {
    if (!json.empty()) {
      std::ofstream f(json);
      f << "[\n";
      for (std::size_t i = 0; i < flood.size(); ++i) f << (i ? ",\n" : "") << FloodJson(flood[i]);
      f << "\n]\n";
      if (!f) {
        std::cerr << "cannot write " << json << '\n';
        return 1;
      }
    }
    return flood_ok ? 0 : 1;
  }
  std::vector<Case> cases;
  for (std::size_t bytes : {std::size_t{64}, std::size_t{1024}}) {
    cases.push_back({"inproc", hy::Transport::kInproc, hy::WaitMode::kBusyPoll, bytes, roundtrips, 200000});
    cases.push_back({"shm-busy", hy::Transport::kShm, hy::WaitMode::kBusyPoll, bytes, roundtrips, 200000});
    cases.push_back(
        {"shm-block", hy::Transport::kShm, hy::WaitMode::kBlocking, bytes, roundtrips / 4, 200000});
  }
  std::vector<Result> results;
  int index = 0;
  for (const auto& c : cases) {
    results.push_back(RunCase(c, index++));
  }
  results.push_back(RawFutexFloor(roundtrips / 4));

  // DDS binds every address: measure it, and ddsperf, in a private network namespace.
  const std::string why = hy::testing::EnterPrivateNetworkNamespace();
  if (why.empty()) {
    for (std::size_t bytes : {std::size_t{64}, std::size_t{1024}}) {
      Case c{"dds", hy::Transport::kDds, hy::WaitMode::kBlocking, bytes, roundtrips / 4, 50000};
      results.push_back(RunCase(c, index++));
      Result ref = RunDdsperf(bytes);
      ref.msgs_per_s = DdsperfThroughput(bytes);
      results.push_back(ref);
    }
  } else {
    std::cerr << "dds and ddsperf skipped: " << why << '\n';
  }

  std::ostringstream js;
  js << "[\n";
  bool first = true;
  for (const auto& r : flood) {
    js << (first ? "" : ",\n") << FloodJson(r);
    first = false;
  }
  std::printf("%-10s %6s %9s %9s %9s %12s\n", "connector", "bytes", "p50_us", "p99_us", "p999_us",
              "msgs_per_s");
  for (const auto& r : results) {
    if (!r.ok) {
      std::printf("%-10s %6zu  FAILED: %s\n", r.label.c_str(), r.bytes, r.error.c_str());
      continue;
    }
    std::printf("%-10s %6zu %9.3f %9.3f %9.3f %12.0f\n", r.label.c_str(), r.bytes, r.p50_us, r.p99_us,
                r.p999_us, r.msgs_per_s);
    char line[512];
    std::snprintf(
        line, sizeof line,
        "  {\"connector\": \"%s\", \"bytes\": %zu, \"p50_us\": %.3f, \"p99_us\": %.3f, \"p999_us\": %s, "
        "\"msgs_per_s\": %.0f}",
        r.label.c_str(), r.bytes, r.p50_us, r.p99_us,
        r.p999_us < 0 ? "null" : std::to_string(r.p999_us).c_str(), r.msgs_per_s);
    js << (first ? "" : ",\n") << line;
    first = false;
  }
  js << "\n]\n";
  for (std::size_t bytes : {std::size_t{64}, std::size_t{1024}}) {
    const Result* d = nullptr;
    const Result* p = nullptr;
    for (const auto& r : results) {
      if (r.ok && r.bytes == bytes && r.label == "dds") {
        d = &r;
      }
      if (r.ok && r.bytes == bytes && r.label == "ddsperf") {
        p = &r;
      }
    }
    if (d && p && p->p50_us > 0) {
      std::printf("dds/ddsperf p50 ratio at %zu B: %.2f\n", bytes, d->p50_us / p->p50_us);
    }
  }
  if (!json.empty()) {
    std::ofstream f(json);
    f << js.str();
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  bool all = flood_ok;
  for (const auto& r : results) {
    all = all && r.ok;
  }
  return all ? 0 : 1;
}
