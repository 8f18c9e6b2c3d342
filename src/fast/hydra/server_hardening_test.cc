// The HYDRA server against careless and hostile clients: floods, clients that never read, many
// declarations, oversized packets, too many connections or services, clients without the run token.
// Each bound is asserted by the exact count and message the server gives; PPS gaps and round trips
// are asserted only against what the old, blocking server did (a second or more), the figures
// themselves are bench_hydra's server_flood rows.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/net.h"
#include "fast/hydra/server.h"

namespace fast::hydra {
namespace {

struct Sample {
  static constexpr std::uint32_t kTypeId = 2001;
  static constexpr const char* kTypeName = "Sample";
  static constexpr std::uint32_t kTypeVersion = 1;
  std::uint32_t k = 0;
  template <typename V>
  void Fields(V& v) {
    v(k);
  }
};

template <typename F>
bool WaitFor(F pred, int timeout_ms = 10000) {
  const std::int64_t deadline = MonotonicNs() + std::int64_t{timeout_ms} * 1'000'000;
  while (MonotonicNs() < deadline) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

Service Svc(const std::string& name, std::int32_t spacecraft = 1) {
  Service s;
  s.name = name;
  s.spacecraft = spacecraft;
  s.type = TypeOf<Sample>();
  s.max_payload = 8;
  s.depth = 1;
  s.transport = Transport::kInproc;
  return s;
}

std::unique_ptr<Server> Start(ServerOptions o) {
  o.listen = "127.0.0.1:0";
  auto s = Server::Start(std::move(o));
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

std::unique_ptr<Client> Join(const Server& server, const std::string& name, bool with_token = true) {
  ClientOptions o;
  o.name = name;
  o.server = server.address();
  o.lease_ns = 5'000'000'000;
  if (with_token) {
    o.token = server.token();
  } else {
    o.look_for_token = false;  // nor the in-process server's, the environment's or a file's
  }
  auto c = Client::Connect(o);
  EXPECT_TRUE(c.ok()) << c.error().message;
  return std::move(c).value();
}

bool InLog(const Server& s, const std::string& line) {
  auto log = s.Log();
  return std::find(log.begin(), log.end(), line) != log.end();
}

// A hand-made control connection: it says what a test wants and reads only when told to.
class Raw {
 public:
  explicit Raw(const Server& s, int rcvbuf = 0) {
    fd_ = UniqueFd(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (rcvbuf > 0) {  // before connect, so the window is small from the start
      setsockopt(fd_.get(), SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    }
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(s.port());
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    FAST_CHECK(connect(fd_.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) == 0, "connect");
  }
  int fd() const { return fd_.get(); }
  template <typename T>
  core::Status Send(const T& m) {
    return WriteAll(fd_.get(), EncodeControl(m, ++seq_));
  }
  core::Status Hello(const std::string& name, const std::string& token) {
    msg::Hello h;
    h.name = name;
    h.pid = static_cast<std::uint32_t>(getpid());
    h.host_id = HostIdentity();
    h.lease_ns = 60'000'000'000;  // it never sends a heartbeat
    h.token = token;
    return Send(h);
  }
  // The payload of the next packet of `type` (others are skipped), or nullopt after 5 s or a close.
  std::optional<std::vector<std::byte>> Receive(std::uint32_t type) {
    std::vector<std::byte> buf(4096);
    const std::int64_t deadline = MonotonicNs() + 5'000'000'000;
    while (MonotonicNs() < deadline) {
      auto next = frames_.Next();
      if (!next.ok()) {
        return std::nullopt;
      }
      if (next->has_value()) {
        if ((*next)->header.type_id == type) {
          return std::vector<std::byte>((*next)->payload.begin(), (*next)->payload.end());
        }
        continue;
      }
      const ssize_t n = recv(fd_.get(), buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0) {
        frames_.Append(std::span(buf).first(static_cast<std::size_t>(n)));
      } else if (n == 0) {
        return std::nullopt;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return std::nullopt;
  }
  template <typename T>
  std::optional<T> ReceiveAs() {
    auto bytes = Receive(T::kTypeId);
    if (!bytes) {
      return std::nullopt;
    }
    T m;
    PacketHeader h;
    h.type_id = T::kTypeId;
    if (!DecodeTyped(PacketView{h, *bytes}, m).ok()) {
      return std::nullopt;
    }
    return m;
  }

 private:
  UniqueFd fd_;
  std::uint64_t seq_ = 0;
  FrameAssembler frames_;
};

// Records when each PPS arrives at a well-behaved client. The record is shared with the callback,
// which the client's thread may still be running when the test ends.
class PpsClock {
 public:
  explicit PpsClock(Client& c) : s_(std::make_shared<State>()) {
    c.OnPps([s = s_](std::uint64_t, std::int64_t) {
      std::lock_guard lock(s->mu);
      s->at.push_back(MonotonicNs());
    });
  }
  std::size_t count() const {
    std::lock_guard lock(s_->mu);
    return s_->at.size();
  }
  // The longest gap between pulses that arrived after `from` (the first such pulse counts from it).
  std::int64_t MaxGapSince(std::int64_t from) const {
    std::lock_guard lock(s_->mu);
    std::int64_t prev = from, gap = 0;
    for (std::int64_t t : s_->at) {
      if (t < from) {
        continue;
      }
      gap = std::max(gap, t - prev);
      prev = t;
    }
    return std::max(gap, MonotonicNs() - prev);
  }

 private:
  struct State {
    std::mutex mu;
    std::vector<std::int64_t> at;
  };
  std::shared_ptr<State> s_;
};

constexpr std::int64_t kPpsPeriod = 10'000'000;
// The old server stalled a second or more (it waited up to 1 s on each client that did not read,
// and handled a burst in quadratic time); a working one keeps the 10 ms period give or take
// scheduling. 300 ms keeps sanitizer builds on a loaded machine well clear of both.
constexpr std::int64_t kGapBound = 300'000'000;

std::vector<std::byte> Heartbeats(std::size_t bytes) {
  std::vector<std::byte> out;
  const auto one = EncodeControl(msg::Heartbeat{}, 1);
  while (out.size() < bytes) {
    out.insert(out.end(), one.begin(), one.end());
  }
  return out;
}

TEST(ServerHardening, BurstOfManyMegabytesIsDroppedAndCountedWhileThePpsKeepsItsPeriod) {
  ServerOptions o;
  o.pps_period_ns = kPpsPeriod;
  auto server = Start(o);
  auto watcher = Join(*server, "watcher");
  PpsClock clock(*watcher);
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= 3; }));
  Raw flooder(*server);
  ASSERT_TRUE(flooder.Hello("flooder", server->token()).ok());
  ASSERT_TRUE(flooder.ReceiveAs<msg::Welcome>());
  const std::int64_t from = MonotonicNs();
  const auto burst = Heartbeats(6'600'000);  // 6.6 MB of valid packets in one go
  // The socket buffers may take it all; the server drops the connection once it is over the budget.
  (void)WriteAll(flooder.fd(), burst);
  ASSERT_TRUE(WaitFor([&] { return server->stats().dropped_flooding == 1; }));
  EXPECT_TRUE(InLog(*server,
                    "client 'flooder' lost: flooding: more than 1048576 bytes at once or 524288 bytes/s "
                    "(max_input_burst_bytes, max_input_bytes_per_s)"));
  const ServerStats st = server->stats();
  EXPECT_LE(st.input_high_water, o.max_input_buffer_bytes);
  EXPECT_EQ(st.dropped_oversized + st.dropped_corrupt + st.dropped_slow, 0u);
  // Pulses kept coming during the flood; and a well-behaved client is still served.
  const std::size_t seen = clock.count();
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= seen + 3; }));
  EXPECT_LT(clock.MaxGapSince(from), kGapBound);
  auto pub = watcher->Provide(Svc("after"));
  EXPECT_TRUE(pub.ok()) << pub.error().message;
  EXPECT_EQ(server->Clients(), (std::vector<std::string>{"watcher"}));
}

TEST(ServerHardening, ContinuousSenderIsDroppedAndTheServerKeepsServing) {
  ServerOptions o;
  o.pps_period_ns = kPpsPeriod;
  auto server = Start(o);
  auto watcher = Join(*server, "watcher");
  PpsClock clock(*watcher);
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= 3; }));
  Raw flooder(*server);
  ASSERT_TRUE(flooder.Hello("sender", server->token()).ok());
  ASSERT_TRUE(flooder.ReceiveAs<msg::Welcome>());
  const std::int64_t from = MonotonicNs();
  std::atomic<std::uint64_t> sent{0};
  std::atomic<bool> refused{false};
  std::thread t([&] {
    const auto chunk = Heartbeats(64 * 1024);
    const std::int64_t give_up = MonotonicNs() + 30'000'000'000;
    while (MonotonicNs() < give_up) {
      if (!WriteAll(flooder.fd(), chunk).ok()) {
        refused = true;  // the server closed the connection
        return;
      }
      sent += chunk.size();
    }
  });
  t.join();
  EXPECT_TRUE(refused.load());
  EXPECT_GE(sent.load(), o.max_input_burst_bytes - o.max_input_buffer_bytes);
  EXPECT_EQ(server->stats().dropped_flooding, 1u);
  EXPECT_TRUE(InLog(*server,
                    "client 'sender' lost: flooding: more than 1048576 bytes at once or 524288 bytes/s "
                    "(max_input_burst_bytes, max_input_bytes_per_s)"));
  EXPECT_LE(server->stats().input_high_water, o.max_input_buffer_bytes);
  const std::size_t seen = clock.count();
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= seen + 3; }));
  EXPECT_LT(clock.MaxGapSince(from), kGapBound);
  auto pub = watcher->Provide(Svc("after"));
  EXPECT_TRUE(pub.ok()) << pub.error().message;
}

TEST(ServerHardening, OversizedPacketIsDroppedAndCounted) {
  auto server = Start({});
  Raw big(*server);
  // A header that announces a 1 MiB payload: dropped on the header, before any of it is buffered.
  PacketHeader h;
  std::vector<std::byte> bytes;
  ASSERT_TRUE(EncodePacket(h, std::vector<std::byte>(16), bytes).ok());
  const std::uint32_t length = 1u << 20;
  for (int i = 0; i < 4; ++i) {
    bytes[12 + i] = static_cast<std::byte>((length >> (8 * i)) & 0xFF);
  }
  ASSERT_TRUE(WriteAll(big.fd(), bytes).ok());
  ASSERT_TRUE(WaitFor([&] { return server->stats().dropped_oversized == 1; }));
  EXPECT_TRUE(InLog(*server,
                    "connection dropped before hello: packet of 1048620 bytes above the limit of 65580 "
                    "(max_frame_bytes)"));
  EXPECT_EQ(big.Receive(msg::kWelcome), std::nullopt);  // closed
}

TEST(ServerHardening, FiveClientsThatNeverReadAreDroppedWithoutStallingThePps) {
  ServerOptions o;
  o.pps_period_ns = kPpsPeriod;
  o.max_input_burst_bytes = 8 * 1024 * 1024;  // out of the way: this is about the output bound
  auto server = Start(o);
  auto watcher = Join(*server, "watcher");
  PpsClock clock(*watcher);
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= 3; }));
  // Each stalled client asks for many replies (declarations refused for want of the token) and
  // reads none of them, with a small receive window.
  std::vector<std::byte> requests;
  std::uint64_t seq = 1;
  while (requests.size() < 3'500'000) {
    const auto one = EncodeControl(msg::Declare{static_cast<std::uint32_t>(seq), Svc("stall")}, seq);
    ++seq;
    requests.insert(requests.end(), one.begin(), one.end());
  }
  std::vector<std::unique_ptr<Raw>> stalled;
  for (int k = 0; k < 5; ++k) {
    stalled.push_back(std::make_unique<Raw>(*server, 4096));
    ASSERT_TRUE(stalled.back()->Hello(fmt::format("stall-{}", k), "").ok());
  }
  const std::int64_t from = MonotonicNs();
  std::vector<std::thread> senders;
  for (auto& r : stalled) {
    senders.emplace_back([&r, &requests] { (void)WriteAll(r->fd(), requests); });
  }
  // Meanwhile a well-behaved client keeps declaring and withdrawing: each is a round trip.
  std::int64_t worst_round_trip = 0;
  int round_trips = 0;
  while (server->stats().dropped_slow < 5 && MonotonicNs() - from < 20'000'000'000) {
    const std::int64_t t0 = MonotonicNs();
    auto pub = watcher->Provide(Svc(fmt::format("rt{}", round_trips)));
    ASSERT_TRUE(pub.ok()) << pub.error().message;
    worst_round_trip = std::max(worst_round_trip, MonotonicNs() - t0);
    ++round_trips;
  }
  for (auto& t : senders) {
    t.join();
  }
  EXPECT_EQ(server->stats().dropped_slow, 5u);
  for (int k = 0; k < 5; ++k) {
    bool found = false;
    for (auto& l : server->Log()) {
      found = found || l.rfind(fmt::format("client 'stall-{}' lost: not reading: ", k), 0) == 0;
    }
    EXPECT_TRUE(found) << "stall-" << k;
  }
  EXPECT_LE(server->stats().output_high_water, o.max_output_queue_bytes);
  EXPECT_GT(round_trips, 0);
  EXPECT_LT(worst_round_trip, kGapBound);
  const std::size_t seen = clock.count();
  ASSERT_TRUE(WaitFor([&] { return clock.count() >= seen + 3; }));
  EXPECT_LT(clock.MaxGapSince(from), kGapBound);
  EXPECT_EQ(server->Clients(), (std::vector<std::string>{"watcher"}));
}

TEST(ServerHardening, TenThousandDeclarationsAreMatchedOneToOne) {
  ServerOptions o;
  o.pps_period_ns = 0;
  o.max_services_per_client = 6000;
  auto server = Start(o);
  auto prov = Join(*server, "prov");
  auto cons = Join(*server, "cons");
  constexpr int kN = 5000;
  std::vector<std::shared_ptr<Publisher>> pubs;
  std::vector<std::shared_ptr<Subscription>> subs;
  // Half the consumers come before their provider, half after.
  for (int i = 0; i < kN / 2; ++i) {
    auto s = cons->Consume(Svc(fmt::format("svc{}", i)));
    ASSERT_TRUE(s.ok()) << s.error().message;
    subs.push_back(*s);
  }
  for (int i = 0; i < kN; ++i) {
    auto p = prov->Provide(Svc(fmt::format("svc{}", i)));
    ASSERT_TRUE(p.ok()) << p.error().message;
    pubs.push_back(*p);
  }
  for (int i = kN / 2; i < kN; ++i) {
    auto s = cons->Consume(Svc(fmt::format("svc{}", i)));
    ASSERT_TRUE(s.ok()) << s.error().message;
    subs.push_back(*s);
  }
  // A second provider of a key is refused; a consumer of another version is refused a match.
  auto other = Join(*server, "other");
  auto dup = other->Provide(Svc("svc1"));
  ASSERT_FALSE(dup.ok());
  EXPECT_EQ(dup.error().message, "service 'svc1@1' is already provided by 'prov'");
  Service v2 = Svc("svc0");
  v2.type.version = 2;
  auto wrong = other->Consume(v2);
  ASSERT_TRUE(wrong.ok());
  ASSERT_TRUE(WaitFor(
      [&] {
        auto links = server->Links();
        return links.size() == kN && std::all_of(links.begin(), links.end(), [](auto& l) { return l.up; });
      },
      60000));
  std::set<std::string> keys;
  for (const LinkInfo& l : server->Links()) {
    EXPECT_EQ(l.provider, "prov");
    EXPECT_EQ(l.consumer, "cons");
    EXPECT_EQ(l.transport, Transport::kInproc);
    keys.insert(l.service);
  }
  EXPECT_EQ(keys.size(), std::size_t{kN});
  EXPECT_TRUE(keys.count("svc0@1") && keys.count("svc4999@1"));
  EXPECT_EQ(server->stats().services, std::size_t{2 * kN + 1});
  EXPECT_TRUE(InLog(*server,
                    "match refused: service 'svc0@1': consumer 'other' wants Sample v2 but provider 'prov' "
                    "offers Sample v1"));
  // Data flows on a link declared late and on one declared early.
  for (int i : {0, kN - 1}) {
    ASSERT_TRUE(WaitFor([&] { return pubs[i]->consumer_count() == 1; }));
    ASSERT_TRUE(pubs[i]->PublishValue(Sample{static_cast<std::uint32_t>(i)}).ok());
    auto m = subs[i]->Wait(2'000'000'000);
    ASSERT_TRUE(m.ok() && m->has_value());
    EXPECT_EQ((*m)->header.type_id, Sample::kTypeId);
  }
  // Withdrawing a provider takes its link down; a new provider of the key is matched again.
  pubs[7].reset();
  ASSERT_TRUE(WaitFor([&] { return server->Links().size() == kN - 1; }));
  auto again = other->Provide(Svc("svc7"));
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_TRUE(WaitFor([&] { return server->Links().size() == kN; }));
}

// The hello of control protocol 1, before the run token.
struct HelloV1 {
  static constexpr std::uint32_t kTypeId = msg::kHello;
  std::uint16_t protocol = 1;
  std::string name = "old";
  std::uint32_t pid = 0;
  std::string host_id;
  std::int64_t lease_ns = kDefaultLeaseNs;
  template <typename V>
  void Fields(V& v) {
    v(protocol, name, pid, host_id, lease_ns);
  }
};

TEST(ServerHardening, WithoutTheTokenAClientMayListenButNotDeclareOrControl) {
  ServerOptions o;
  o.pps_period_ns = kPpsPeriod;
  o.runtime_token_file = false;  // so a Client without a token finds none
  auto server = Start(o);
  EXPECT_EQ(server->token().size(), kTokenChars);
  EXPECT_EQ(server->runtime_token_path(), "");
  server->SetRunState(RunState::kRunning);
  auto owner = Join(*server, "dyn1");
  auto pub = owner->Provide(Svc("imu"));
  ASSERT_TRUE(pub.ok()) << pub.error().message;

  const std::string help =
      "the run token: give the client FAST_HYDRA_TOKEN, or FAST_HYDRA_TOKEN_FILE naming the file `fast "
      "server --token-file` wrote";
  // A hand-made client without a token: welcomed, hears the PPS, is refused the rest.
  Raw intruder(*server);
  ASSERT_TRUE(intruder.Hello("intruder", "").ok());
  auto welcome = intruder.ReceiveAs<msg::Welcome>();
  ASSERT_TRUE(welcome);
  EXPECT_EQ(welcome->run_state, RunState::kRunning);
  ASSERT_TRUE(intruder.ReceiveAs<msg::Pps>());
  Service take = Svc("imu");
  ASSERT_TRUE(intruder.Send(msg::Declare{9, take}).ok());
  auto declared = intruder.ReceiveAs<msg::Declared>();
  ASSERT_TRUE(declared);
  EXPECT_EQ(declared->request_id, 9u);
  EXPECT_EQ(declared->service_id, 0u);
  EXPECT_EQ(declared->message, "declaring 'imu@1' needs " + help);
  ASSERT_TRUE(intruder.Send(msg::RunControlRequest{RunState::kStopped}).ok());
  auto refused = intruder.ReceiveAs<msg::Refused>();
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->message, "run control (stopped) needs " + help);
  EXPECT_EQ(server->run_state(), RunState::kRunning);
  EXPECT_EQ(server->stats().refused_unauthenticated, 2u);
  EXPECT_TRUE(InLog(*server, "client 'intruder' joined (pid " + std::to_string(getpid()) +
                                 ") without the run token: it may listen, not declare or control"));

  // A client of the protocol before the token is told so.
  Raw old(*server);
  ASSERT_TRUE(old.Send(HelloV1{}).ok());
  auto old_no = old.ReceiveAs<msg::Refused>();
  ASSERT_TRUE(old_no);
  EXPECT_EQ(old_no->message, "client speaks protocol 1, server speaks 2");

  // A wrong token is refused at the hello.
  Raw guesser(*server);
  ASSERT_TRUE(guesser.Hello("guesser", std::string(kTokenChars, '0')).ok());
  auto no = guesser.ReceiveAs<msg::Refused>();
  ASSERT_TRUE(no);
  EXPECT_EQ(no->message, "wrong run token (it is not this server's; " + help + ")");
  EXPECT_EQ(server->stats().refused_bad_token, 1u);

  // The client library without a token: the same refusals.
  auto listener = Join(*server, "listener", false);
  auto p = listener->Provide(Svc("imu", 2));
  ASSERT_FALSE(p.ok()) << ::testing::PrintToString(server->Log());
  EXPECT_EQ(p.error().message, "declaring 'imu@2' needs " + help);
  ASSERT_TRUE(listener->RequestRunControl(RunState::kPaused).ok());
  ASSERT_TRUE(WaitFor([&] {
    for (auto& e : listener->Events()) {
      if (e.kind == PeerEvent::Kind::kRefused && e.message == "run control (paused) needs " + help) {
        return true;
      }
    }
    return false;
  }));
  EXPECT_EQ(server->run_state(), RunState::kRunning);
  EXPECT_EQ(server->stats().refused_unauthenticated, 4u);

  // A listener's name does not keep it from a client with the token.
  auto real = Join(*server, "listener");
  ASSERT_TRUE(WaitFor([&] {
    return InLog(*server,
                 "client 'listener' lost: its name was taken by a client with "
                 "the run token");
  }));
  EXPECT_EQ(server->Clients(), (std::vector<std::string>{"dyn1", "intruder", "listener"}));
  EXPECT_TRUE(real->Provide(Svc("imu", 2)).ok());
}

TEST(ServerHardening, TokenFilesAreOwnerOnlyAndRemovedAtStop) {
  const std::string dir = ::testing::TempDir() + "hydra_token_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string file = dir + "/token";
  std::string token, runtime;
  std::uint16_t port = 0;
  {
    ServerOptions o;
    o.token_file = file;
    auto server = Start(o);
    token = server->token();
    runtime = server->runtime_token_path();
    port = server->port();
    for (const std::string& f : {file, runtime}) {
      ASSERT_FALSE(f.empty());
      struct stat st {};
      ASSERT_EQ(stat(f.c_str(), &st), 0) << f;
      EXPECT_EQ(st.st_mode & 07777, 0600u) << f;
      auto read = ReadTokenFile(f);
      ASSERT_TRUE(read.ok()) << read.error().message;
      EXPECT_EQ(*read, token);
    }
    std::ifstream in(file);
    std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(content, token + "\n");
    // A client in this process finds its server's token without being told (one in another
    // process finds the runtime file: Commands.ServerEndsOnSigtermUnderFloodAndHydraCtlNeedsTheRunToken).
    EXPECT_EQ(InProcessToken("127.0.0.1", server->port()), token);
    ClientOptions co;
    co.name = "local";
    co.server = server->address();
    auto c = Client::Connect(co);
    ASSERT_TRUE(c.ok());
    EXPECT_TRUE((*c)->Provide(Svc("imu")).ok());
  }
  EXPECT_FALSE(std::filesystem::exists(file));
  EXPECT_FALSE(std::filesystem::exists(runtime));
  EXPECT_EQ(InProcessToken("127.0.0.1", port), "");
  // A token file others can read is not trusted.
  const std::string loose = dir + "/loose";
  ASSERT_TRUE(WriteTokenFile(loose, "abc").ok());
  ASSERT_EQ(chmod(loose.c_str(), 0644), 0);
  auto r = ReadTokenFile(loose);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message,
            "token file " + loose + ": mode 0644: others may read or write it (chmod 600)");
  EXPECT_EQ(r.error().file, loose);
  std::filesystem::remove_all(dir);
}

TEST(ServerHardening, ConnectionsAndServicesOverTheLimitsAreRefusedWithAMessage) {
  ServerOptions o;
  o.max_clients = 3;
  o.max_services_per_client = 2;
  auto server = Start(o);
  auto a = Join(*server, "a");
  auto one = a->Provide(Svc("one"));
  auto two = a->Provide(Svc("two"));
  ASSERT_TRUE(one.ok() && two.ok());
  auto third = a->Provide(Svc("three"));
  ASSERT_FALSE(third.ok());
  EXPECT_EQ(third.error().message,
            "client 'a' holds 2 services, the limit (max_services_per_client; fast server "
            "--max-services-per-client)");
  EXPECT_EQ(server->stats().refused_service_limit, 1u);
  Raw b(*server), c(*server);
  Raw d(*server);  // the fourth connection (the server accepts in the order they came)
  auto refused = d.ReceiveAs<msg::Refused>();
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->message, "server full: 3 connections (max_clients; fast server --max-clients)");
  EXPECT_EQ(server->stats().refused_full, 1u);
  // Options that contradict each other are refused at start, by name.
  ServerOptions bad;
  bad.listen = "127.0.0.1:0";
  bad.max_input_buffer_bytes = 1000;
  auto s = Server::Start(bad);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().key, "max_input_buffer_bytes");
  EXPECT_EQ(s.error().message, "max_input_buffer_bytes 1000 below twice max_frame_bytes (131160)");
}

TEST(ServerHardening, LogKeepsTheMostRecentLinesAndCountsTheRest) {
  ServerOptions o;
  o.log_lines = 10;
  std::atomic<int> lines{0};
  o.log = [&](const std::string&) { ++lines; };
  auto server = Start(o);
  for (int i = 0; i < 20; ++i) {
    auto c = Join(*server, fmt::format("c{}", i));
  }
  ASSERT_TRUE(WaitFor([&] { return server->Clients().empty(); }));
  const auto log = server->Log();
  ASSERT_EQ(log.size(), 10u);
  EXPECT_EQ(server->stats().log_lines_dropped, static_cast<std::uint64_t>(lines.load()) - 10);
  EXPECT_EQ(log.back(), "client 'c19' lost: left");
}

// The core alone: a stream of many packets in one piece is handled whole, and what a client may
// leave buffered is bounded whatever it sends.
TEST(ServerHardening, CoreHandlesAStreamPieceByPieceWithBoundedBuffers) {
  ServerOptions o;
  o.token = "t";
  o.pps_period_ns = 0;
  ServerCore core(o);
  const std::uint32_t id = core.Open(1);
  std::vector<std::byte> stream;
  msg::Hello h;
  h.name = "x";
  h.token = "t";
  auto hello = EncodeControl(h, 1);
  stream.insert(stream.end(), hello.begin(), hello.end());
  for (std::uint32_t i = 0; i < 2000; ++i) {
    auto d = EncodeControl(msg::Declare{i, Svc(fmt::format("s{}", i))}, i + 2);
    stream.insert(stream.end(), d.begin(), d.end());
  }
  std::size_t fed = 0;
  std::int64_t now = 2;
  std::vector<std::byte> out;
  while (fed < stream.size()) {
    const std::size_t n = std::min({core.Room(id), stream.size() - fed, std::size_t{7777}});
    ASSERT_GT(n, 0u);
    core.Receive(id, std::span(stream).subspan(fed, n), ++now);
    fed += n;
    auto o2 = core.Output(id);
    out.insert(out.end(), o2.begin(), o2.end());
    core.Sent(id, o2.size());
  }
  EXPECT_EQ(core.stats().services, std::size_t{1024});  // max_services_per_client
  EXPECT_EQ(core.stats().refused_service_limit, 2000u - 1024u);
  EXPECT_LE(core.stats().input_high_water, o.max_input_buffer_bytes);
  FrameAssembler frames;
  frames.Append(out);
  std::size_t declared = 0;
  for (;;) {
    auto next = frames.Next();
    ASSERT_TRUE(next.ok());
    if (!next->has_value()) {
      break;
    }
    declared += (*next)->header.type_id == msg::kDeclared ? 1 : 0;
  }
  EXPECT_EQ(declared, 2000u);
}

}  // namespace
}  // namespace fast::hydra
