#include "fast/sclk/host_clock.h"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

namespace fast::sclk {
namespace {

std::int64_t Monotonic() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

TEST(HostClock, ReadsTheHostClockTimesOnePlusDriftPlusOffsetWithinTheReadJitter) {
  HostClockParams p;
  p.offset = core::SimTime::Milliseconds(7);
  p.drift_ppm = 50;
  auto c = HostClock::Create(p, ReadNtp());
  ASSERT_TRUE(c.ok()) << c.error().message;
  const std::int64_t before_start = Monotonic();
  c->Start();
  const std::int64_t after_start = Monotonic();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // Bracket one read between two reads of CLOCK_MONOTONIC: the register must lie between what the
  // formula gives for the earliest and the latest host time it can have been read at.
  std::int64_t worst_ns = 0;
  for (int k = 0; k < 50; ++k) {
    const std::int64_t h1 = Monotonic();
    const core::SimTime r = c->Read();
    const std::int64_t h2 = Monotonic();
    const double lo = 7e6 + static_cast<double>(h1 - after_start) * (1 + 50e-6);
    const double hi = 7e6 + static_cast<double>(h2 - before_start) * (1 + 50e-6);
    EXPECT_GE(static_cast<double>(r.ns), lo - 1);
    EXPECT_LE(static_cast<double>(r.ns), hi + 1);
    worst_ns = std::max(worst_ns, (h2 - h1) + (after_start - before_start));
  }
  // +50 ppm over 200 ms is 10 us: far above the bracket, so a clock without the drift fails.
  const std::int64_t h = Monotonic();
  const double no_drift = 7e6 + static_cast<double>(h - c->origin_ns());
  EXPECT_GT(static_cast<double>(c->At(h).ns) - no_drift, 9000.0);
  RecordProperty("bracket_ns", static_cast<int>(std::min<std::int64_t>(worst_ns, 1'000'000'000)));
  EXPECT_DOUBLE_EQ(c->rate(), 1 + 50e-6);
}

TEST(HostClock, NtpStateIsReadAndDescribedAndCompensationNeedsTheRawClock) {
  const NtpState s = ReadNtp();
  EXPECT_TRUE(s.read);  // ntp_adjtime with no modes needs no privilege
  const std::string d = s.Describe();
  if (s.synchronised) {
    EXPECT_NE(d.find("NTP-synchronised, frequency correction"), std::string::npos) << d;
  } else {
    EXPECT_NE(d.find("not NTP-synchronised"), std::string::npos) << d;
    EXPECT_NE(d.find("uncompensated"), std::string::npos) << d;
  }
  HostClockParams p;
  p.ntp_compensation = true;
  auto refused = HostClock::Create(p, s);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().key, "ntp_compensation");
  EXPECT_EQ(
      refused.error().message,
      "ntp_compensation needs timebase monotonic_raw: the kernel already slews CLOCK_MONOTONIC by NTP's "
      "frequency correction");
  // On the raw clock the rate removes NTP's correction when the host is synchronised.
  p.timebase = HostTimebase::kMonotonicRaw;
  NtpState synced;
  synced.read = synced.synchronised = true;
  synced.frequency_ppm = -12.5;
  auto c = HostClock::Create(p, synced);
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(c->rate(), 1 - 12.5e-6);
  synced.synchronised = false;
  EXPECT_DOUBLE_EQ(HostClock::Create(p, synced)->rate(), 1.0);
}

// An Sclk and a host clock with the same dialled-in offset and drift, as a spacecraft builds them.
struct OnHost {
  Sclk sclk;
  HostTimeline timeline;
};
OnHost MakeOnHost(HostTimebase timebase, double drift_ppm, std::vector<ClockStep> steps = {}) {
  SclkParams sp;
  sp.offset = core::SimTime::Milliseconds(7);
  sp.drift_ppm = drift_ppm;
  sp.steps = std::move(steps);
  auto sclk = Sclk::Create(sp, devices::StreamKey{1, 2, 0});
  FAST_CHECK(sclk.ok(), "test clock");
  HostClockParams hp;
  hp.timebase = timebase;
  hp.offset = sp.offset;
  hp.drift_ppm = drift_ppm;
  auto host = HostClock::Create(hp, ReadNtp());
  FAST_CHECK(host.ok(), "test host clock");
  return OnHost{*sclk, HostTimeline(*host, *sclk)};
}

TEST(HostTimeline, OnTheMonotonicClockTickNFallsAtNTicksOverTheRateExactly) {
  OnHost c = MakeOnHost(HostTimebase::kMonotonic, 50);
  EXPECT_EQ(c.timeline.TickTime(0).ns, 0);
  c.timeline.Anchor(Monotonic());
  for (std::int64_t n : {1LL, 1000LL, 3600000LL, 86400000LL}) {
    const double want = static_cast<double>(n) * 1e6 / (1 + 50e-6);
    EXPECT_NEAR(static_cast<double>(c.timeline.TickTime(n).ns), want, 1.0) << n;
    // The synthetic oscillator with the same drift ticks at the same true times (real time's true
    // time is CLOCK_MONOTONIC less the origin).
    EXPECT_LE(std::abs(c.timeline.TickTime(n).ns - c.sclk.NominalTickTime(n).ns), 1) << n;
    // A latch at the tick reads the tick's register to the nanosecond.
    EXPECT_LE(std::abs(c.timeline.Fine(c.timeline.TickTime(n)).ns - c.sclk.Register(n).ns), 1) << n;
  }
}

TEST(HostTimeline, OnTheRealtimeClockTicksAndLatchesFollowThatClock) {
  OnHost c =
      MakeOnHost(HostTimebase::kRealtime, -20, {{core::SimTime::Seconds(2), core::SimTime::Milliseconds(3)}});
  const std::int64_t origin = Monotonic();
  c.timeline.Anchor(origin);
  // The register's host reading at true time 0 is CLOCK_REALTIME at the origin: H0 - origin is
  // CLOCK_REALTIME - CLOCK_MONOTONIC, read between two monotonic reads.
  timespec rt{};
  const std::int64_t m1 = Monotonic();
  clock_gettime(CLOCK_REALTIME, &rt);
  const std::int64_t m2 = Monotonic();
  const std::int64_t realtime_minus_mono =
      static_cast<std::int64_t>(rt.tv_sec) * 1'000'000'000 + rt.tv_nsec - (m1 + m2) / 2;
  EXPECT_NEAR(static_cast<double>(c.timeline.host().origin_ns() - origin - realtime_minus_mono), 0.0,
              static_cast<double>(m2 - m1) + 20000.0);
  for (std::int64_t n : {1LL, 1000LL, 3600000LL}) {
    const double want = static_cast<double>(n) * 1e6 / (1 - 20e-6);
    // Unless the host clock is stepped meanwhile, within the reads' bracket (tens of us at most).
    EXPECT_NEAR(static_cast<double>(c.timeline.TickTime(n).ns), want, 20000.0) << n;
    // Round trip: a latch at tick n's time reads the register of tick n (the steps included).
    EXPECT_NEAR(static_cast<double>(c.timeline.Fine(c.timeline.TickTime(n)).ns),
                static_cast<double>(c.sclk.Register(n).ns), 20000.0)
        << n;
  }
  // The dialled-in step is on top of the host's reading.
  EXPECT_NEAR(
      static_cast<double>(
          (c.timeline.Fine(core::SimTime::Seconds(3)) - c.timeline.Fine(core::SimTime::Seconds(1))).ns),
      2e9 * (1 - 20e-6) + 3e6, 40000.0);
}

}  // namespace
}  // namespace fast::sclk
