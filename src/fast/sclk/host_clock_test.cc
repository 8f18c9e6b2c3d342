#include "fast/sclk/host_clock.h"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <thread>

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

}  // namespace
}  // namespace fast::sclk
