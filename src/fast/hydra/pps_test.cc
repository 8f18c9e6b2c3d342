// The head node's PPS over HYDRA: a real server, a source and two listeners on shm.
#include "fast/hydra/pps.h"

#include <gtest/gtest.h>

#include <thread>

#include "fast/hydra/net.h"
#include "fast/hydra/server.h"

namespace fast::hydra {
namespace {

std::unique_ptr<Client> Join(const Server& server, const std::string& name) {
  ClientOptions o;
  o.name = name;
  o.server = server.address();
  o.lease_ns = 2'000'000'000;
  auto c = Client::Connect(o);
  EXPECT_TRUE(c.ok()) << c.error().message;
  return std::move(c).value();
}

PpsArrival At(std::uint64_t m, std::int64_t arrival_offset_ns) {
  PpsArrival a;
  a.pulse.count = m;
  a.pulse.epoch_realtime_ns = 1'000'000'000'000;
  a.pulse.period_ns = 1'000'000'000;
  a.pulse.due_realtime_ns = a.pulse.epoch_realtime_ns + static_cast<std::int64_t>(m) * a.pulse.period_ns;
  a.arrival_realtime_ns = a.pulse.due_realtime_ns + arrival_offset_ns;
  return a;
}

TEST(PpsStats, CountsGapsAsLostAndMeasuresLatencyAndJitterByNearestRank) {
  // Pulses 0, 1, 2, 5, 6 with latencies 10, 30, 20, 40, 10 us: 2 lost (3 and 4).
  const std::vector<PpsArrival> a = {At(0, 10'000), At(1, 30'000), At(2, 20'000), At(5, 40'000),
                                     At(6, 10'000)};
  const PpsStats s = SummarisePps(a, 1'000'000'000);
  EXPECT_EQ(s.received, 5);
  EXPECT_EQ(s.lost, 2);
  EXPECT_DOUBLE_EQ(s.latency_p50_us, 20);  // sorted 10 10 20 30 40: rank 3
  EXPECT_DOUBLE_EQ(s.latency_p99_us, 40);
  EXPECT_DOUBLE_EQ(s.latency_max_us, 40);
  // Interval errors: |+20|, |-10|, |+20| (over a 3-period gap), |-30| us.
  EXPECT_DOUBLE_EQ(s.jitter_p50_us, 20);
  EXPECT_DOUBLE_EQ(s.jitter_max_us, 30);
}

TEST(Pps, PulsesArriveOnShmOnWholePeriodsFromAWholeSecondEpochAndALostPulseIsCounted) {
  ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;  // only the Service pulse
  auto server = Server::Start(so);
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto head = Join(**server, "head");
  auto a = Join(**server, "a");
  auto b = Join(**server, "b");

  constexpr std::int64_t kPeriod = 50'000'000;
  PpsListenerOptions lo;
  lo.period_ns = kPeriod;
  lo.transport = Transport::kShm;
  std::atomic<int> seen_a{0};
  auto la = PpsListener::Start(*a, lo, [&](const PpsArrival&) { seen_a.fetch_add(1); });
  ASSERT_TRUE(la.ok()) << la.error().message;
  auto lb = PpsListener::Start(*b, lo, {});
  ASSERT_TRUE(lb.ok()) << lb.error().message;

  PpsSourceOptions po;
  po.period_ns = kPeriod;
  po.transport = Transport::kShm;
  po.consumers = 2;
  po.lead_ns = 100'000'000;
  po.skip_count = 3;
  auto src = PpsSource::Start(*head, po);
  ASSERT_TRUE(src.ok()) << src.error().message;
  const std::int64_t epoch = (*src)->WaitEpoch(10'000'000'000);
  ASSERT_NE(epoch, 0) << "no epoch: the listeners' links did not come up";
  EXPECT_EQ(epoch % 1'000'000'000, 0);

  const std::int64_t give_up = MonotonicNs() + 10'000'000'000;
  while (((*la)->stats().received < 9 || (*lb)->stats().received < 9) && MonotonicNs() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  (*src)->Stop();
  for (auto* l : {la->get(), lb->get()}) {
    const auto arr = l->arrivals();
    ASSERT_GE(arr.size(), 9u);
    // 0, 1, 2, then 4 (3 was skipped), 5, ...
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const std::uint64_t want = i < 3 ? i : i + 1;
      EXPECT_EQ(arr[i].pulse.count, want);
      EXPECT_EQ(arr[i].pulse.epoch_realtime_ns, epoch);
      EXPECT_EQ(arr[i].pulse.due_realtime_ns, epoch + static_cast<std::int64_t>(want) * kPeriod);
      // Sent no earlier than due, received after it was sent (one host: one realtime clock; the
      // mono-to-realtime conversion is good to a few microseconds), in order. How late is not
      // asserted: on two loaded cores a wake can be tens of milliseconds late.
      EXPECT_GE(arr[i].pulse.sent_realtime_ns, arr[i].pulse.due_realtime_ns);
      EXPECT_GE(arr[i].arrival_realtime_ns, arr[i].pulse.sent_realtime_ns - 50'000);
      if (i > 0) {
        EXPECT_GT(arr[i].arrival_mono_ns, arr[i - 1].arrival_mono_ns);
      }
    }
    const PpsStats s = l->stats();
    EXPECT_EQ(s.lost, 1);
    EXPECT_GT(s.latency_max_us, 0);
    EXPECT_TRUE(l->connected());
  }
  EXPECT_EQ(seen_a.load(), static_cast<int>((*la)->arrivals().size()));
  EXPECT_EQ((*src)->send_lateness().size(), (*src)->sent());
}

}  // namespace
}  // namespace fast::hydra
