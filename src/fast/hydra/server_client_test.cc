// Matching, liveliness, PPS and run control through a real server and clients over loopback TCP.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/net.h"
#include "fast/hydra/server.h"

namespace fast::hydra {
namespace {

struct ImuSample {
  static constexpr std::uint32_t kTypeId = 1001;
  static constexpr const char* kTypeName = "ImuSample";
  static constexpr std::uint32_t kTypeVersion = 1;
  std::int32_t spacecraft = 0;
  std::uint32_t k = 0;
  std::array<double, 3> w_B{};
  template <typename V>
  void Fields(V& v) {
    v(spacecraft, k, w_B);
  }
  friend bool operator==(const ImuSample&, const ImuSample&) = default;
};

template <typename F>
bool WaitFor(F pred, int timeout_ms = 5000) {
  const std::int64_t deadline = MonotonicNs() + std::int64_t{timeout_ms} * 1'000'000;
  while (MonotonicNs() < deadline) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

Service Imu(std::int32_t spacecraft, std::uint32_t version = 1) {
  Service s;
  s.name = "imu";
  s.spacecraft = spacecraft;
  s.type = TypeOf<ImuSample>();
  s.type.version = version;
  s.period_ns = 10'000'000;
  s.max_payload = 256;
  return s;
}

std::unique_ptr<Server> StartServer(std::int64_t pps_ns = 0) {
  ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.pps_period_ns = pps_ns;
  auto s = Server::Start(o);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

std::unique_ptr<Client> Join(const Server& server, const std::string& name, const std::string& host = "") {
  ClientOptions o;
  o.name = name;
  o.server = server.address();
  o.host_id = host;
  o.lease_ns = 2'000'000'000;  // generous: these tests are about matching, not timing
  auto c = Client::Connect(o);
  EXPECT_TRUE(c.ok()) << c.error().message;
  return std::move(c).value();
}

// Publishes until `sub` receives a sample, then checks the sample's content.
std::optional<ImuSample> Exchange(Publisher& pub, Subscription& sub, std::int32_t sc, std::uint32_t k) {
  for (int attempt = 0; attempt < 500; ++attempt) {
    ImuSample s{sc, k, {0.1 * k, -0.2, 3.0}};
    EXPECT_TRUE(pub.PublishValue(s).ok());
    auto m = sub.Wait(10'000'000);
    if (m.ok() && m->has_value()) {
      ImuSample got;
      PacketView v{(*m)->header, (*m)->payload};
      EXPECT_TRUE(DecodeTyped(v, got).ok());
      return got;
    }
  }
  return std::nullopt;
}

bool HasEvent(const Client& c, PeerEvent::Kind kind, const std::string& peer) {
  for (auto& e : c.Events()) {
    if (e.kind == kind && e.peer == peer) {
      return true;
    }
  }
  return false;
}

TEST(Matching, ConsumerJoiningLateAndProviderJoiningLateAreBothMatched) {
  auto server = StartServer();
  auto dyn = Join(*server, "dyn1");
  auto pub = dyn->Provide(Imu(1));
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  EXPECT_EQ(pub.value()->consumer_count(), 0u);
  auto fsw = Join(*server, "fsw1");  // consumer joins after the provider
  auto sub = fsw->Consume(Imu(1));
  ASSERT_TRUE(sub.ok());
  ASSERT_TRUE(WaitFor([&] { return pub.value()->consumer_count() == 1; }));
  auto got = Exchange(*pub.value(), *sub.value(), 1, 7);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(*got, (ImuSample{1, 7, {0.7000000000000001, -0.2, 3.0}}));
  EXPECT_EQ(sub.value()->provider(), "dyn1");
  EXPECT_EQ(sub.value()->transport(), Transport::kInproc);  // same process

  // A consumer of spacecraft 2 waits until a provider for spacecraft 2 joins.
  auto sub2 = fsw->Consume(Imu(2));
  ASSERT_TRUE(sub2.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(sub2.value()->connected());
  auto dyn2 = Join(*server, "dyn2");
  auto pub2 = dyn2->Provide(Imu(2));
  ASSERT_TRUE(pub2.ok());
  ASSERT_TRUE(WaitFor([&] { return pub2.value()->consumer_count() == 1; }));
  auto got2 = Exchange(*pub2.value(), *sub2.value(), 2, 3);
  ASSERT_TRUE(got2.has_value());
  EXPECT_EQ(got2->spacecraft, 2);
  // The peer events come from the server on their own, not with the data: they may arrive after it.
  EXPECT_TRUE(WaitFor([&] { return HasEvent(*fsw, PeerEvent::Kind::kAppeared, "dyn2"); }));
  EXPECT_TRUE(WaitFor([&] { return HasEvent(*dyn2, PeerEvent::Kind::kAppeared, "fsw1"); }));
}

TEST(Matching, SeveralProvidersOfOneNameAreKeptApartBySpacecraft) {
  auto server = StartServer();
  auto dyn1 = Join(*server, "dyn1");
  auto dyn2 = Join(*server, "dyn2");
  auto p1 = dyn1->Provide(Imu(1));
  auto p2 = dyn2->Provide(Imu(2));
  ASSERT_TRUE(p1.ok() && p2.ok());
  auto fsw1 = Join(*server, "fsw1");
  auto fsw2 = Join(*server, "fsw2");
  auto mon = Join(*server, "monitor");
  auto s1 = fsw1->Consume(Imu(1));
  auto s2 = fsw2->Consume(Imu(2));
  auto m1 = mon->Consume(Imu(1));
  auto m2 = mon->Consume(Imu(2));
  ASSERT_TRUE(s1.ok() && s2.ok() && m1.ok() && m2.ok());
  ASSERT_TRUE(
      WaitFor([&] { return p1.value()->consumer_count() == 2 && p2.value()->consumer_count() == 2; }));
  const std::vector<LinkInfo> want = {
      {1, "imu@1", "dyn1", "fsw1", Transport::kInproc, true},
      {2, "imu@2", "dyn2", "fsw2", Transport::kInproc, true},
      {3, "imu@1", "dyn1", "monitor", Transport::kInproc, true},
      {4, "imu@2", "dyn2", "monitor", Transport::kInproc, true},
  };
  EXPECT_EQ(server->Links(), want);
  // One publication reaches both consumers of its spacecraft and nobody else.
  ASSERT_TRUE(p1.value()->PublishValue(ImuSample{1, 100, {}}).ok());
  ASSERT_TRUE(p2.value()->PublishValue(ImuSample{2, 200, {}}).ok());
  auto check = [](Subscription& s, std::int32_t sc, std::uint32_t k) {
    auto m = s.Wait(2'000'000'000);
    ASSERT_TRUE(m.ok() && m->has_value());
    ImuSample got;
    ASSERT_TRUE(DecodeTyped(PacketView{(*m)->header, (*m)->payload}, got).ok());
    EXPECT_EQ(got.spacecraft, sc);
    EXPECT_EQ(got.k, k);
    EXPECT_EQ((*m)->header.sequence, 0u);
    auto none = s.Poll();
    ASSERT_TRUE(none.ok());
    EXPECT_FALSE(none->has_value());
  };
  check(*s1.value(), 1, 100);
  check(*m1.value(), 1, 100);
  check(*s2.value(), 2, 200);
  check(*m2.value(), 2, 200);

  // A second provider for imu@1 is refused by name.
  auto dup = Join(*server, "dyn1b");
  auto p3 = dup->Provide(Imu(1));
  ASSERT_FALSE(p3.ok());
  EXPECT_EQ(p3.error().message, "service 'imu@1' is already provided by 'dyn1'");
}

TEST(Matching, TypeVersionMismatchIsRefusedWithAMessageToBothEnds) {
  auto server = StartServer();
  auto dyn = Join(*server, "dyn");
  auto fsw = Join(*server, "fsw");
  auto pub = dyn->Provide(Imu(1, 2));
  auto sub = fsw->Consume(Imu(1, 1));
  ASSERT_TRUE(pub.ok() && sub.ok());
  const std::string want =
      "service 'imu@1': consumer 'fsw' wants ImuSample v1 but provider 'dyn' offers ImuSample v2";
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*fsw, PeerEvent::Kind::kRefused, "dyn"); }));
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*dyn, PeerEvent::Kind::kRefused, "fsw"); }));
  for (const Client* c : {fsw.get(), dyn.get()}) {
    for (auto& e : c->Events()) {
      if (e.kind == PeerEvent::Kind::kRefused) {
        EXPECT_EQ(e.message, want);
        EXPECT_EQ(e.service, "imu@1");
      }
    }
  }
  EXPECT_TRUE(server->Links().empty());
  EXPECT_FALSE(sub.value()->connected());
  const auto log = server->Log();
  EXPECT_NE(std::find(log.begin(), log.end(), "match refused: " + want), log.end());
}

TEST(Matching, TransportPreferencesAreHonouredOrRefused) {
  auto server = StartServer();
  auto dyn = Join(*server, "dyn", "hostA");
  auto fsw = Join(*server, "fsw", "hostA");
  Service shm = Imu(1);
  shm.transport = Transport::kShm;
  auto pub = dyn->Provide(shm);
  auto sub = fsw->Consume(Imu(1));
  ASSERT_TRUE(pub.ok() && sub.ok());
  ASSERT_TRUE(WaitFor([&] { return pub.value()->consumer_count() == 1; }));
  EXPECT_EQ(sub.value()->transport(), Transport::kShm);
  auto got = Exchange(*pub.value(), *sub.value(), 1, 5);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->k, 5u);

  // inproc asked for between two "hosts" is refused; so is a conflict of preferences.
  auto far = Join(*server, "far", "hostB");
  Service in = Imu(3);
  in.transport = Transport::kInproc;
  auto p3 = dyn->Provide(in);
  auto s3 = far->Consume(Imu(3));
  ASSERT_TRUE(p3.ok() && s3.ok());
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*far, PeerEvent::Kind::kRefused, "dyn"); }));
  EXPECT_EQ(far->Events().back().message, "service 'imu@3': inproc needs 'dyn' and 'far' in one process");
  auto conflict_pub = dyn->Provide([] {
    Service s = Imu(5);
    s.transport = Transport::kDds;
    return s;
  }());
  auto conflict_sub = fsw->Consume([] {
    Service s = Imu(5);
    s.transport = Transport::kShm;
    return s;
  }());
  ASSERT_TRUE(conflict_pub.ok() && conflict_sub.ok());
  ASSERT_TRUE(WaitFor([&] {
    for (auto& e : fsw->Events()) {
      if (e.kind == PeerEvent::Kind::kRefused && e.service == "imu@5") return true;
    }
    return false;
  }));
  for (auto& e : fsw->Events()) {
    if (e.kind == PeerEvent::Kind::kRefused && e.service == "imu@5") {
      EXPECT_EQ(e.message, "service 'imu@5': provider 'dyn' asks for dds but consumer 'fsw' asks for shm");
    }
  }
}

TEST(Matching, LeaverIsReportedByNameAndARestartedProviderIsMatchedAgain) {
  auto server = StartServer();
  auto fsw = Join(*server, "fsw");
  auto sub = fsw->Consume(Imu(1));
  ASSERT_TRUE(sub.ok());
  {
    auto dyn = Join(*server, "dyn");
    auto pub = dyn->Provide(Imu(1));
    ASSERT_TRUE(pub.ok());
    ASSERT_TRUE(WaitFor([&] { return pub.value()->consumer_count() == 1; }));
    ASSERT_TRUE(Exchange(*pub.value(), *sub.value(), 1, 1).has_value());
  }  // dyn leaves
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*fsw, PeerEvent::Kind::kLost, "dyn"); }));
  std::vector<std::string> lost, gone;
  for (auto& e : fsw->Events()) {
    if (e.kind == PeerEvent::Kind::kLost) {
      lost.push_back(e.service + " " + e.peer + " " + e.message + " " + e.source);
    }
  }
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*fsw, PeerEvent::Kind::kClientGone, "dyn"); }));
  for (auto& e : fsw->Events()) {
    if (e.kind == PeerEvent::Kind::kClientGone) {
      gone.push_back(e.peer + " " + e.message);
    }
  }
  // The Publisher is withdrawn first (the link goes down), then the client says goodbye.
  EXPECT_EQ(lost, std::vector<std::string>{"imu@1 dyn withdrawn server"});
  EXPECT_EQ(gone, std::vector<std::string>{"dyn left"});
  ASSERT_TRUE(WaitFor([&] { return server->Clients() == std::vector<std::string>{"fsw"}; }));
  EXPECT_FALSE(sub.value()->connected());
  EXPECT_TRUE(server->Links().empty());

  auto dyn = Join(*server, "dyn");  // restarted under the same name
  auto pub = dyn->Provide(Imu(1));
  ASSERT_TRUE(pub.ok());
  ASSERT_TRUE(WaitFor([&] { return pub.value()->consumer_count() == 1; }));
  auto got = Exchange(*pub.value(), *sub.value(), 1, 42);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->k, 42u);
}

TEST(Matching, PollIntoDeliversHeaderAndPayloadWithoutAllocating) {
  auto server = StartServer();
  auto dyn = Join(*server, "dyn");
  auto fsw = Join(*server, "fsw");
  auto pub = dyn->Provide(Imu(1));
  auto sub = fsw->Consume(Imu(1));
  ASSERT_TRUE(pub.ok() && sub.ok());
  ASSERT_TRUE(WaitFor([&] { return pub.value()->consumer_count() == 1; }));
  for (std::uint32_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(
        pub.value()->PublishValue(ImuSample{1, k, {1.0, 2.0, 3.0}}, PublishTags{100 + k, 200 + k}).ok());
  }
  std::array<std::byte, 256> payload{};
  PacketHeader h;
  for (std::uint32_t k = 0; k < 3; ++k) {
    auto n = sub.value()->PollInto(h, payload);
    ASSERT_TRUE(n.ok() && n->has_value()) << k;
    EXPECT_EQ(**n, 32u);  // i32 + u32 + 3 doubles
    EXPECT_EQ(h.sequence, k);
    EXPECT_EQ(h.sclk_ns, 100 + k);
    EXPECT_EQ(h.true_time_ns, 200 + k);
    EXPECT_EQ(h.type_id, ImuSample::kTypeId);
    ImuSample got;
    ASSERT_TRUE(DecodeTyped(PacketView{h, std::span(payload).first(**n)}, got).ok());
    EXPECT_EQ(got, (ImuSample{1, k, {1.0, 2.0, 3.0}}));
  }
  auto none = sub.value()->PollInto(h, payload);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  ASSERT_TRUE(pub.value()->PublishValue(ImuSample{1, 9, {}}).ok());
  std::array<std::byte, 8> small{};
  auto too_small = sub.value()->PollInto(h, small);
  ASSERT_FALSE(too_small.ok());
  EXPECT_EQ(too_small.error().message, "imu@1: payload of 32 bytes does not fit the 8 byte buffer");
  EXPECT_EQ(sub.value()->counters().accepted, 4u);
  EXPECT_EQ(sub.value()->counters().rejected_total(), 0u);
}

// A hand-written provider that speaks the control protocol itself and then sends corrupt packets
// down its link: the consumer rejects and counts each by reason and still gets the valid ones.
TEST(Matching, CorruptPacketsOnALinkAreRejectedAndCountedByTheSubscription) {
  auto server = StartServer();
  auto fsw = Join(*server, "fsw");
  auto sub = fsw->Consume(Imu(1));
  ASSERT_TRUE(sub.ok());

  auto where = ParseHostPort(server->address(), 0);
  auto fd = ConnectTcp(*where, 1'000'000'000);
  ASSERT_TRUE(fd.ok());
  FrameAssembler frames;
  std::uint64_t seq = 0;
  auto send = [&](const auto& m) { ASSERT_TRUE(WriteAll(fd->get(), EncodeControl(m, ++seq)).ok()); };
  auto receive = [&](std::uint32_t type) -> std::optional<std::vector<std::byte>> {
    std::vector<std::byte> buf(4096);
    const std::int64_t deadline = MonotonicNs() + 5'000'000'000;
    while (MonotonicNs() < deadline) {
      auto next = frames.Next();
      if (!next.ok()) {
        return std::nullopt;
      }
      if (next->has_value()) {
        if ((*next)->header.type_id == type) {
          return std::vector<std::byte>((*next)->payload.begin(), (*next)->payload.end());
        }
        continue;
      }
      const ssize_t n = recv(fd->get(), buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0) {
        frames.Append(std::span(buf).first(static_cast<std::size_t>(n)));
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return std::nullopt;
  };
  msg::Hello h;
  h.name = "rogue";
  h.pid = static_cast<std::uint32_t>(getpid());
  h.host_id = HostIdentity();
  h.lease_ns = 2'000'000'000;
  h.token = server->token();  // a hand-made client with the run token may declare
  send(h);
  ASSERT_TRUE(receive(msg::kWelcome));
  Service svc = Imu(1);
  send(msg::Declare{1, svc});
  ASSERT_TRUE(receive(msg::kDeclared));
  auto ow_bytes = receive(msg::kOpenWriter);
  ASSERT_TRUE(ow_bytes);
  msg::OpenWriter ow;
  PacketHeader oh;
  oh.type_id = msg::kOpenWriter;
  ASSERT_TRUE(DecodeTyped(PacketView{oh, *ow_bytes}, ow).ok());
  EXPECT_EQ(ow.transport, Transport::kInproc);
  EXPECT_EQ(ow.peer, "fsw");
  auto writer = GetConnector(ow.transport).value()->OpenWriter(ow.spec);
  ASSERT_TRUE(writer.ok());
  msg::WriterReady wr;
  wr.link_id = ow.link_id;
  send(wr);
  ASSERT_TRUE(receive(msg::kLinkUp));
  ASSERT_TRUE(WaitFor([&] { return sub.value()->connected(); }));

  std::vector<std::byte> good;
  PacketHeader ph;
  ph.type_id = ImuSample::kTypeId;
  ASSERT_TRUE(EncodeTyped(ImuSample{1, 5, {}}, ph, good).ok());
  auto flip = [&](std::size_t byte) {
    auto b = good;
    b[byte] ^= std::byte{0x10};
    return b;
  };
  std::vector<std::byte> other_type;
  PacketHeader oth;
  oth.type_id = 4242;
  ASSERT_TRUE(
      EncodePacket(oth, std::span(good).subspan(kHeaderBytes, good.size() - kPacketOverhead), other_type)
          .ok());
  const std::vector<std::vector<std::byte>> sent = {
      std::vector<std::byte>(good.begin(), good.begin() + 20),  // truncated
      flip(0),                                                  // bad magic
      flip(4),                                                  // wrong version
      flip(30),                                                 // bad CRC (header)
      flip(45),                                                 // bad CRC (payload)
      other_type,                                               // wrong type
      good,
  };
  for (auto& m : sent) {
    ASSERT_TRUE(writer.value()->Send(m).ok());
  }
  auto m = sub.value()->Wait(2'000'000'000);
  ASSERT_TRUE(m.ok() && m->has_value());
  ImuSample got;
  ASSERT_TRUE(DecodeTyped(PacketView{(*m)->header, (*m)->payload}, got).ok());
  EXPECT_EQ(got.k, 5u);
  const PacketCounters c = sub.value()->counters();
  EXPECT_EQ(c.accepted, 1u);
  EXPECT_EQ(c.count(RejectReason::kTruncated), 1u);
  EXPECT_EQ(c.count(RejectReason::kBadMagic), 1u);
  EXPECT_EQ(c.count(RejectReason::kWrongVersion), 1u);
  EXPECT_EQ(c.count(RejectReason::kBadCrc), 2u);
  EXPECT_EQ(c.count(RejectReason::kWrongType), 1u);
  EXPECT_EQ(c.rejected_total(), 6u);
}

// The snippet in README.md (HYDRA section), as written there (plus a server on a free port).
struct DocImuSample {  // plain data: fields in wire order
  static constexpr std::uint32_t kTypeId = 1001;
  static constexpr const char* kTypeName = "ImuSample";
  static constexpr std::uint32_t kTypeVersion = 1;
  std::uint32_t k = 0;
  std::array<double, 3> w_B{};  // rad/s
  template <typename V>
  void Fields(V& v) {
    v(k, w_B);
  }
};

TEST(Docs, TheReadmeSnippetRuns) {
  auto server = StartServer();
  const std::int64_t sclk = 5, t = 6;
  fast::hydra::Service imu;
  imu.name = "imu";
  imu.spacecraft = 1;
  imu.type = fast::hydra::TypeOf<DocImuSample>();
  fast::hydra::ClientOptions options;
  options.name = "dyn1";
  options.server = server->address();  // default "127.0.0.1:7400"
  auto dyn = fast::hydra::Client::Connect(options).value();
  auto pub = dyn->Provide(imu).value();
  options.name = "fsw1";
  auto fsw = fast::hydra::Client::Connect(options).value();
  std::atomic<int> got{0};
  auto sub = fsw->Consume(imu, fast::hydra::WaitMode::kBlocking,
                          [&](const fast::hydra::Message& m) {
                            DocImuSample s;
                            if (DecodeTyped(PacketView{m.header, m.payload}, s).ok() && s.k == 7 &&
                                m.header.sclk_ns == 5) {
                              ++got;
                            }
                          })
                 .value();
  fsw->OnPeer([](const fast::hydra::PeerEvent& e) { std::puts(Describe(e).c_str()); });
  ASSERT_TRUE(WaitFor([&] { return pub->consumer_count() == 1; }));
  ASSERT_TRUE(pub->PublishValue(DocImuSample{7, {0.1, 0.0, 0.0}}, {sclk, t}).ok());
  ASSERT_TRUE(WaitFor([&] { return got.load() == 1; }));
}

TEST(Server, RefusesADuplicateNameAndInvalidServices) {
  auto server = StartServer();
  auto a = Join(*server, "same");
  ClientOptions o;
  o.name = "same";
  o.server = server->address();
  auto b = Client::Connect(o);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().message, "server refused: client name 'same' is already connected");
  Service bad = Imu(1);
  bad.name = "imu/1";
  auto p = a->Provide(bad);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().message, "service 'imu/1': name has the character '/' (allowed: A-Z a-z 0-9 _ - .)");
}

TEST(Server, BroadcastsPpsAndRunControlAndTellsLateJoinersTheState) {
  auto server = StartServer(20'000'000);  // 20 ms PPS period for the test
  auto a = Join(*server, "a");
  auto b = Join(*server, "b");
  std::atomic<std::uint64_t> last_pps{0};
  a->OnPps([&](std::uint64_t count, std::int64_t) { last_pps = count; });
  ASSERT_TRUE(WaitFor([&] { return last_pps.load() >= 3 && b->pps_count() >= 3; }));
  std::mutex mu;
  std::vector<std::pair<RunState, std::string>> seen;
  b->OnRunControl([&](RunState s, const std::string& by) {
    std::lock_guard lock(mu);
    seen.emplace_back(s, by);
  });
  EXPECT_EQ(a->run_state(), RunState::kStopped);
  ASSERT_TRUE(a->RequestRunControl(RunState::kRunning).ok());
  ASSERT_TRUE(
      WaitFor([&] { return b->run_state() == RunState::kRunning && a->run_state() == RunState::kRunning; }));
  server->SetRunState(RunState::kPaused);
  ASSERT_TRUE(WaitFor([&] { return b->run_state() == RunState::kPaused; }));
  {
    std::lock_guard lock(mu);
    const std::vector<std::pair<RunState, std::string>> want = {{RunState::kRunning, "a"},
                                                                {RunState::kPaused, "server"}};
    EXPECT_EQ(seen, want);
  }
  auto late = Join(*server, "late");
  EXPECT_EQ(late->run_state(), RunState::kPaused);
  EXPECT_EQ(server->run_state(), RunState::kPaused);
}

TEST(Server, DropsASilentClientAfterItsLeaseAndSurvivesGarbage) {
  auto server = StartServer();
  auto watcher = Join(*server, "watcher");
  // A hand-made client that says hello with a 50 ms lease and then never speaks again.
  auto where = ParseHostPort(server->address(), 0);
  ASSERT_TRUE(where.ok());
  auto fd = ConnectTcp(*where, 1'000'000'000);
  ASSERT_TRUE(fd.ok());
  msg::Hello h;
  h.name = "mute";
  h.lease_ns = 50'000'000;
  ASSERT_TRUE(WriteAll(fd->get(), EncodeControl(h, 1)).ok());
  ASSERT_TRUE(WaitFor([&] { return HasEvent(*watcher, PeerEvent::Kind::kClientGone, "mute"); }));
  for (auto& e : watcher->Events()) {
    if (e.peer == "mute") {
      EXPECT_EQ(e.message.rfind("silent for ", 0), 0u) << e.message;
    }
  }
  // Garbage on another connection is rejected and logged; the server keeps serving.
  auto junk = ConnectTcp(*where, 1'000'000'000);
  ASSERT_TRUE(junk.ok());
  std::vector<std::byte> garbage(64, std::byte{0x5a});
  ASSERT_TRUE(WriteAll(junk->get(), garbage).ok());
  const std::string want =
      "connection dropped before hello: corrupt control stream: bad-magic: magic 0x5a5a5a5a, expected "
      "0x44594846";
  ASSERT_TRUE(WaitFor([&] {
    auto log = server->Log();
    return std::find(log.begin(), log.end(), want) != log.end();
  }));
  auto after = Join(*server, "after");
  EXPECT_EQ(server->Clients(), (std::vector<std::string>{"after", "watcher"}));
}

}  // namespace
}  // namespace fast::hydra
