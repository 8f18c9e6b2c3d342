#include "fast/spacecraft/isc_links.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "fast/scenario/scenario.h"
#include "free_body.h"

namespace fast::spacecraft {
namespace {

using dynamics::Transform;
using dynamics::Vec3;

const dynamics::Model& Bus() {
  static const dynamics::Model m =
      devices::testing::FreeBody(50, Vec3(5, 6, 7), {{"center", Transform::Identity()}});
  return m;
}

// Initial positions and velocities: free bodies drift, so ranges (and light times) change.
Vec3 P0(int i) {
  return Vec3(30000.0 * i, 1000.0 * i * i, -500.0);
}
Vec3 V0(int i) {
  return Vec3(0, 40.0 * (i - 1), 15.0 * i);
}

struct Received {
  std::uint32_t from;
  std::uint64_t seq;
  std::int64_t send_tick, sent_true, sent_sclk, deliver_true, tick, true_time;
  bool operator==(const Received&) const = default;
};

struct IscRun {
  std::unique_ptr<BoardPositions> positions;  // outlives the formation's links
  std::unique_ptr<Formation> f;
  IscLinks* links = nullptr;
  std::vector<std::vector<Received>> received;
};

// Three spacecraft; each sends to both others every other tick until 2.9 s; the links are those of
// the issue: jitter, light time, windows, loss of both kinds, a rate limit. With `radio`, links with
// a data rate instead: 0 <-> 1 TPF-I's 2.0 Mbps UHF link (20 ms, 1 ms jitter), the others a
// 9600 bps link with 34 bytes of framing and a 200-byte queue, far below the traffic.
IscRun Build(int threads, std::uint64_t seed, bool radio = false) {
  IscRun r;
  r.f = std::make_unique<Formation>(FormationOptions{.threads = threads});
  r.received.resize(3);
  for (std::uint32_t i = 0; i < 3; ++i) {
    SpacecraftOptions o;
    o.name = "sc" + std::to_string(i);
    o.id = i;
    o.seed = seed;
    o.clock.offset = SimTime::Milliseconds(5 * i + 1);
    o.clock.drift_ppm = 40.0 * i - 40;
    o.integrator.method = "rk4";
    auto sc = Spacecraft::Create(Bus(), o);
    EXPECT_TRUE(sc.ok()) << sc.error().message;
    dynamics::State s = dynamics::State::Zero(Bus());
    s.q.segment<3>(4) = P0(static_cast<int>(i));
    s.u.segment<3>(3) = V0(static_cast<int>(i));
    (*sc)->system().SetState(s);
    EXPECT_TRUE(r.f->Add(std::move(*sc)).ok());
  }
  auto positions = BoardPositions::Create(r.f->board(), {"center", "center", "center"});
  EXPECT_TRUE(positions.ok()) << positions.error().message;
  isc::Network net(3, seed);
  if (radio) {
    isc::LinkParams uhf;
    uhf.delay = SimTime::Milliseconds(20);
    uhf.jitter = SimTime::Milliseconds(1);
    uhf.data_rate_bps = 2'000'000;
    isc::LinkParams slow;
    slow.delay = SimTime::Milliseconds(10);
    slow.drop_probability = 0.05;
    slow.data_rate_bps = 9600;
    slow.frame_overhead_bytes = 34;
    slow.queue_bytes = 200;
    for (auto [a, b] : {std::pair{0u, 1u}, {1u, 0u}}) EXPECT_TRUE(net.Add(a, b, uhf).ok());
    for (auto [a, b] : {std::pair{0u, 2u}, {2u, 0u}, {1u, 2u}, {2u, 1u}})
      EXPECT_TRUE(net.Add(a, b, slow).ok());
  }
  isc::LinkParams exact;  // 0 -> 1: fixed delay and light time only
  exact.delay = SimTime::Milliseconds(20);
  exact.light_time = true;
  exact.min_range_m = 25000;
  if (!radio) {
    EXPECT_TRUE(net.Add(0, 1, exact).ok());
  }
  isc::LinkParams bursty;  // 1 -> 0
  bursty.delay = SimTime::Milliseconds(15);
  bursty.jitter = SimTime::Milliseconds(1);  // bound 4 ms: MinDelay 11 ms, the window
  bursty.gilbert_elliott = {.p_good_bad = 0.05, .p_bad_good = 0.3, .loss_good = 0, .loss_bad = 0.9};
  if (!radio) {
    EXPECT_TRUE(net.Add(1, 0, bursty).ok());
  }
  isc::LinkParams lossy;  // the others
  lossy.delay = SimTime::Milliseconds(25);
  lossy.jitter = SimTime::Milliseconds(2);
  lossy.light_time = true;
  lossy.drop_probability = 0.1;
  lossy.dropouts = {{SimTime::Seconds(1), SimTime::FromSeconds(1.5)}};
  lossy.max_rate_hz = 300;
  for (auto [a, b] : {std::pair{0u, 2u}, {2u, 0u}, {1u, 2u}, {2u, 1u}})
    if (!radio) {
      EXPECT_TRUE(net.Add(a, b, lossy).ok());
    }
  net.set_positions(positions->get());
  auto links = std::make_unique<IscLinks>(std::move(net));
  r.links = links.get();
  r.f->SetLinks(std::move(links));
  r.positions = std::move(*positions);
  for (int i = 0; i < 3; ++i) {
    Spacecraft& sc = r.f->at(i);
    sc.On(Phase::kInterrupt, [](TickContext& c) {
      if (c.tick % 2 != 0 || c.true_time >= SimTime::FromSeconds(2.9)) return;
      const std::int64_t payload[2] = {c.tick, c.sclk.ns};
      for (std::uint32_t to = 0; to < 3; ++to)
        if (to != c.sc.id()) c.sc.Send(to, payload, sizeof payload);
    });
    auto& rec = r.received[static_cast<std::size_t>(i)];
    sc.On(Phase::kDeliver, [&rec](TickContext& c) {
      const Message& m = c.sc.delivering();
      std::int64_t payload[2];
      std::memcpy(payload, m.data.data(), sizeof payload);
      rec.push_back({m.from, m.seq, payload[0], m.sent_true.ns, m.sent_sclk.ns, m.deliver_true.ns, c.tick,
                     c.true_time.ns});
      EXPECT_EQ(m.sent_sclk.ns, payload[1]);  // the time tag is the sender's register at sending
    });
  }
  EXPECT_TRUE(r.f->Start().ok());
  return r;
}

TEST(IscLinks, FormationInLockstepIsBitIdenticalOnOneAndTwoThreads) {
  IscRun one = Build(1, 11), two = Build(2, 11), other = Build(2, 12);
  for (IscRun* r : {&one, &two, &other}) ASSERT_TRUE(r->f->RunLockstep(SimTime::Seconds(3)).ok());
  // The lookahead is the smallest MinDelay: 15 ms - 4 ms on 1 -> 0.
  EXPECT_EQ(one.f->window().ns, SimTime::Milliseconds(11).ns);
  EXPECT_EQ(one.links->MinDelay(0, 1).ns, SimTime::Milliseconds(20).ns + 83391);  // + floor(25 km / c)
  EXPECT_EQ(one.f->exchange_stats().late, 0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(one.received[static_cast<std::size_t>(i)], two.received[static_cast<std::size_t>(i)]) << i;
    EXPECT_NE(one.received[static_cast<std::size_t>(i)], other.received[static_cast<std::size_t>(i)]) << i;
  }
  for (std::uint32_t a = 0; a < 3; ++a)
    for (std::uint32_t b = 0; b < 3; ++b) {
      if (a == b) continue;
      const isc::LinkStats s1 = one.links->stats(a, b), s2 = two.links->stats(a, b);
      EXPECT_EQ(s1.sent, 1450);  // every other tick for 2.9 s
      EXPECT_EQ(s1.delivered, s2.delivered);
      EXPECT_EQ(s1.dropped_burst, s2.dropped_burst);
      EXPECT_EQ(s1.latency_sum_ns, s2.latency_sum_ns);
      // Everything delivered arrived (sending stopped 100 ms before the end), in FIFO order.
      std::int64_t got = 0, last_seq = -1, last_deliver = 0;
      for (const Received& m : one.received[b]) {
        if (m.from != a) continue;
        ++got;
        EXPECT_GT(static_cast<std::int64_t>(m.seq), last_seq);
        EXPECT_GE(m.deliver_true, last_deliver);
        last_seq = static_cast<std::int64_t>(m.seq);
        last_deliver = m.deliver_true;
      }
      EXPECT_EQ(got, s1.delivered) << a << " -> " << b;
    }
  std::printf("[measured] %s", one.links->Report({"sc0", "sc1", "sc2"}).c_str());
  const isc::LinkStats lossy = one.links->stats(0, 2), bursty = one.links->stats(1, 0);
  EXPECT_GT(lossy.dropped_window, 0);
  EXPECT_GT(lossy.dropped_random, 0);
  EXPECT_GT(lossy.dropped_rate, 0);
  EXPECT_GT(bursty.dropped_burst, 0);
  EXPECT_EQ(one.links->stats(0, 1).dropped(), 0);

  for (int b = 0; b < 3; ++b)
    for (const Received& m : one.received[static_cast<std::size_t>(b)]) {
      // Delivered at the first tick at or after its delivery time (global timing: ticks every ms).
      ASSERT_GE(m.true_time, m.deliver_true);
      ASSERT_LT(m.true_time - m.deliver_true, core::kTick.ns);
      ASSERT_EQ(m.sent_true, m.send_tick * core::kTick.ns);
      // The time tag is the sender's SCLK register at the sending tick.
      ASSERT_EQ(m.sent_sclk, one.f->at(static_cast<int>(m.from)).clock().Register(m.send_tick).ns);
      ASSERT_GE(m.deliver_true - m.sent_true, one.links->MinDelay(m.from, static_cast<std::uint32_t>(b)).ns);
      // The window drops what 0 -> 2, 2 -> 0, 1 -> 2 and 2 -> 1 send inside [1, 1.5) s.
      if (m.from == 2 || b == 2) {
        ASSERT_FALSE(m.sent_true >= 1000000000 && m.sent_true < 1500000000);
      }
      if (m.from == 0 && b == 1) {
        // Light time on the exact link: range / c between the two at sending, to the ns (the board
        // extrapolates the drifting bodies exactly up to rounding).
        const double t = static_cast<double>(m.sent_true) * 1e-9;
        const double range = ((P0(1) + V0(1) * t) - (P0(0) + V0(0) * t)).norm();
        const auto lt = std::llround(range / isc::kSpeedOfLight_m_s * 1e9);
        ASSERT_NEAR(static_cast<double>(m.deliver_true - m.sent_true - 20000000), static_cast<double>(lt),
                    1.0)
            << m.seq;
      }
    }
}

TEST(IscLinks, DataRateLinksInLockstepAreBitIdenticalOnOneAndTwoThreads) {
  IscRun one = Build(1, 11, true), two = Build(2, 11, true);
  for (IscRun* r : {&one, &two}) ASSERT_TRUE(r->f->RunLockstep(SimTime::Seconds(3)).ok());
  // MinDelay adds the air time of a 1-byte message: 2 Mbps, 8 bits: 4 us; 9600 bps, 35 bytes:
  // 29.1667 ms, up to the ns. The window is the smallest, 20 - 4 + 0.004 ms, in whole ticks.
  EXPECT_EQ(one.links->MinDelay(0, 1).ns, 16'004'000);
  EXPECT_EQ(one.links->MinDelay(0, 2).ns, 10'000'000 + 29'166'667);
  EXPECT_EQ(one.f->window().ns, SimTime::Milliseconds(16).ns);
  EXPECT_EQ(one.f->exchange_stats().late, 0);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(one.received[static_cast<std::size_t>(i)], two.received[static_cast<std::size_t>(i)]) << i;
  for (std::uint32_t a = 0; a < 3; ++a)
    for (std::uint32_t b = 0; b < 3; ++b) {
      if (a == b) continue;
      const isc::LinkStats s1 = one.links->stats(a, b), s2 = two.links->stats(a, b);
      EXPECT_EQ(0, std::memcmp(&s1, &s2, sizeof s1)) << a << " -> " << b;
      EXPECT_EQ(s1.sent, 1450);
      const bool uhf = a + b == 1;
      // 16-byte messages every 2 ms: 64 us each at 2 Mbps (no backlog, latency 20 ms + 64 us +
      // jitter); at 9600 bps 41.7 ms each with framing, so the 200-byte queue holds 12 and the rest
      // are dropped at the send.
      EXPECT_EQ(s1.dropped_queue > 0, !uhf) << a << " -> " << b;
      if (uhf) {
        EXPECT_GE(s1.latency_min.ns, 20'000'000 + 64'000 - 4'000'000);
        EXPECT_EQ(s1.delivered, 1450);
      } else {
        // One message per 41.667 ms leaves the air: 2.9 s / 41.667 ms and the 12 queued pass.
        EXPECT_NEAR(static_cast<double>(s1.sent - s1.dropped_queue), 2.9 / (400.0 / 9600) + 12, 2);
      }
    }
  std::printf("[measured] %s", one.links->Report({"sc0", "sc1", "sc2"}).c_str());
  for (int b = 0; b < 3; ++b) {
    std::int64_t last_deliver[3] = {0, 0, 0};  // per sender: FIFO
    for (const Received& m : one.received[static_cast<std::size_t>(b)]) {
      ASSERT_GE(m.true_time, m.deliver_true);
      ASSERT_LT(m.true_time - m.deliver_true, core::kTick.ns);
      ASSERT_GE(m.deliver_true - m.sent_true, one.links->MinDelay(m.from, static_cast<std::uint32_t>(b)).ns);
      ASSERT_GE(m.deliver_true, last_deliver[m.from]);
      last_deliver[m.from] = m.deliver_true;
    }
  }
}

TEST(IscLinks, FromScenarioExpandsAllAndConvertsUnits) {
  scenario::FormationSpec spec;
  spec.seed = 3;
  for (const char* n : {"alpha", "beta", "gamma"}) {
    scenario::SpacecraftSpec s;
    s.name = n;
    s.id = static_cast<std::uint32_t>(spec.spacecraft.size());
    spec.spacecraft.push_back(std::move(s));
  }
  scenario::IscLinkSpec all;
  all.from = "alpha";
  all.to = "all";
  all.delay_ms = 5;
  all.jitter_ms = 0.25;
  spec.isc.push_back(all);
  scenario::IscLinkSpec one;
  one.from = "beta";
  one.to = "alpha";
  one.delay_ms = 100;
  one.dropouts = {{2, 3}};
  one.delay_bursts = {{100, 102.5, 100}, {300, 301, 0.25}};
  one.drop_probability = 0.2;
  one.gilbert_elliott = {.p_good_bad = 0.01, .p_bad_good = 0.3, .loss_good = 0, .loss_bad = 0.9};
  one.max_bytes = 256;
  one.max_rate_hz = 50;
  spec.isc.push_back(one);
  auto links = IscLinks::FromScenario(spec);
  ASSERT_TRUE(links.ok()) << links.error().message;
  const isc::Network& n = (*links)->network();
  ASSERT_NE(n.Find(0, 1), nullptr);
  ASSERT_NE(n.Find(0, 2), nullptr);
  ASSERT_NE(n.Find(1, 0), nullptr);
  EXPECT_EQ(n.Find(2, 0), nullptr);
  EXPECT_EQ(n.Find(1, 2), nullptr);
  EXPECT_EQ(n.run_seed(), 3u);
  const isc::LinkParams& a = n.Find(0, 2)->params();
  EXPECT_EQ(a.delay.ns, 5000000);
  EXPECT_EQ(a.jitter.ns, 250000);
  EXPECT_EQ(a.JitterBound().ns, 1000000);
  EXPECT_EQ((*links)->MinDelay(0, 2).ns, 4000000);
  EXPECT_EQ((*links)->MinDelay(2, 0), isc::kNever);
  const isc::LinkParams& b = n.Find(1, 0)->params();
  ASSERT_EQ(b.dropouts.size(), 1u);
  EXPECT_EQ(b.dropouts[0].from.ns, 2000000000);
  EXPECT_EQ(b.dropouts[0].to.ns, 3000000000);
  ASSERT_EQ(b.delay_bursts.size(), 2u);
  EXPECT_EQ(b.delay_bursts[0].from.ns, 100'000'000'000);
  EXPECT_EQ(b.delay_bursts[0].to.ns, 102'500'000'000);
  EXPECT_EQ(b.delay_bursts[0].extra.ns, 100'000'000);
  EXPECT_EQ(b.delay_bursts[1].extra.ns, 250'000);
  EXPECT_EQ((*links)->MinDelay(1, 0).ns, 100'000'000);  // bursts only lengthen the delay
  EXPECT_EQ(b.drop_probability, 0.2);
  EXPECT_EQ(b.gilbert_elliott.loss_bad, 0.9);
  EXPECT_EQ(b.max_bytes, 256);
  EXPECT_EQ(b.max_rate_hz, 50);
  // A message on a pair without a link is dropped.
  Message m;
  m.from = 2;
  m.to = 1;
  EXPECT_FALSE((*links)->Route(m));
  EXPECT_EQ((*links)->network().unlinked(), 1);
  // Light time needs positions.
  spec.isc[0].light_time = true;
  auto refused = IscLinks::FromScenario(spec);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, "isc[0] alpha -> beta: light_time needs spacecraft positions");
}

}  // namespace
}  // namespace fast::spacecraft
