#include "fast/sclk/sclk.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace fast::sclk {
namespace {

using core::SimTime;

Sclk Make(double drift_ppm, SimTime offset = {}, SimTime jitter = {}, std::vector<ClockStep> steps = {}) {
  SclkParams p;
  p.offset = offset;
  p.drift_ppm = drift_ppm;
  p.jitter_rms = jitter;
  p.steps = std::move(steps);
  auto c = Sclk::Create(p, devices::StreamKey{42, 3, 0});
  EXPECT_TRUE(c.ok()) << c.error().message;
  return *c;
}

TEST(Sclk, DriftAndOffsetReadExactlyTheAnalyticValueAfter1800s) {
  const Sclk c = Make(100, SimTime::Milliseconds(5));
  // 1800 s at 1 + 1e-4 is 1800.18 s of SCLK: tick 1800180 falls exactly at 1800 s.
  EXPECT_EQ(c.TickAt(SimTime::Seconds(1800)), 1800180);
  EXPECT_EQ(c.NominalTickTime(1800180).ns, SimTime::Seconds(1800).ns);
  EXPECT_EQ(c.ReadAt(SimTime::Seconds(1800)).ns, 1800185000000);
  EXPECT_EQ(c.Fine(SimTime::Seconds(1800)).ns, 1800185000000);
  // One nanosecond earlier the register still shows the previous millisecond.
  EXPECT_EQ(c.ReadAt(SimTime::Seconds(1800) - SimTime{1}).ns, 1800184000000);
  // Negative drift: -100 ppm over 1800 s is 1799.82 s.
  const Sclk slow = Make(-100);
  EXPECT_EQ(slow.ReadAt(SimTime::Seconds(1800)).ns, 1799820000000);
}

TEST(Sclk, TickTimesAreExactMultiplesOfTheDriftedPeriod) {
  const Sclk c = Make(250);
  for (std::int64_t n : {1, 7, 1000, 123457, 3600000}) {
    // floor(n ms / 1.00025)
    __extension__ typedef __int128 i128;
    const auto expect =
        static_cast<std::int64_t>(i128{n} * 1000000 * 1000000000000 / (1000000000000 + 250000000));
    EXPECT_EQ(c.NominalTickTime(n).ns, expect) << n;
    EXPECT_EQ(c.TickAt(c.TickTime(n)), n);
    EXPECT_EQ(c.TickAt(c.TickTime(n) - SimTime{1}), n - 1);
  }
}

TEST(Sclk, DialledInStepAppearsExactlyAtItsTime) {
  const SimTime at = SimTime::Seconds(600);
  const Sclk c = Make(
      0, {}, {}, {{at, SimTime::Milliseconds(250)}, {SimTime::Seconds(900), SimTime::Milliseconds(-40)}});
  EXPECT_EQ(c.ReadAt(at - SimTime{1}).ns, SimTime::Milliseconds(599999).ns);
  EXPECT_EQ(c.ReadAt(at).ns, SimTime::Milliseconds(600250).ns);
  EXPECT_EQ(c.ReadAt(SimTime::Seconds(900) - SimTime{1}).ns, SimTime::Milliseconds(900249).ns);
  EXPECT_EQ(c.ReadAt(SimTime::Seconds(900)).ns, SimTime::Milliseconds(900210).ns);
  // With drift the step shows from the first tick at or after its true time.
  const Sclk d = Make(100, {}, {}, {{SimTime::FromSeconds(10.0005), SimTime::Milliseconds(3)}});
  const std::int64_t n = d.TickAt(SimTime::FromSeconds(10.0005));
  EXPECT_EQ((d.Register(n) - SimTime::Milliseconds(n)).ns, 0);
  EXPECT_EQ((d.Register(n + 1) - SimTime::Milliseconds(n + 1)).ns, SimTime::Milliseconds(3).ns);
}

TEST(Sclk, JitterStatisticsMatchTheConfiguredRms) {
  const SimTime sigma = SimTime::Microseconds(10);
  const Sclk c = Make(50, {}, sigma);
  const int N = 200000;
  double sum = 0, sum2 = 0;
  std::int64_t prev = -1;
  for (int n = 1; n <= N; ++n) {
    const double j = static_cast<double>(c.Jitter(n).ns);
    sum += j;
    sum2 += j * j;
    ASSERT_LE(std::abs(j), 4.0 * static_cast<double>(sigma.ns) + 1);
    ASSERT_GT(c.TickTime(n).ns, prev);
    prev = c.TickTime(n).ns;
  }
  const double s = static_cast<double>(sigma.ns);
  const double mean = sum / N, rms = std::sqrt(sum2 / N - mean * mean);
  // Mean within 4 standard errors (sigma / sqrt N); rms within 4 standard errors of a sample
  // standard deviation (sigma / sqrt(2N)); clamping at 4 sigma changes the rms by 6e-5 relative.
  EXPECT_LT(std::abs(mean), 4 * s / std::sqrt(N));
  EXPECT_LT(std::abs(rms / s - 1), 4 / std::sqrt(2.0 * N));
  // Same seed, same jitter; another spacecraft, other jitter.
  SclkParams p;
  p.drift_ppm = 50;
  p.jitter_rms = sigma;
  const Sclk same = *Sclk::Create(p, devices::StreamKey{42, 3, 7});
  const Sclk other = *Sclk::Create(p, devices::StreamKey{42, 4, 0});
  EXPECT_EQ(same.Jitter(1234).ns, c.Jitter(1234).ns);
  EXPECT_NE(other.Jitter(1234).ns, c.Jitter(1234).ns);
}

TEST(Sclk, RefusesBadParametersNamingTheKey) {
  SclkParams p;
  p.drift_ppm = 2e4;
  EXPECT_EQ(Sclk::Create(p, {}).error().message, "clock: drift_ppm must be within +-10000 (got 20000)");
  p.drift_ppm = 0;
  p.jitter_rms = SimTime::Microseconds(20);
  EXPECT_EQ(Sclk::Create(p, {}).error().message,
            "clock: jitter rms must be in [0, tick/64] = [0, 15625 ns] (got 20000 ns)");
}

// The rejected member's key path is data: a caller maps it onto its own input, never the text.
TEST(Sclk, ErrorCarriesTheKeyOfTheRejectedMember) {
  SclkParams p;
  p.drift_ppm = 2e6;
  auto e = Sclk::Create(p, {});
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().key, "drift_ppm");
  EXPECT_EQ(e.error().message, "clock: drift_ppm must be within +-10000 (got 2000000)");
  EXPECT_EQ(e.error().file, "");
  EXPECT_EQ(e.error().line, 0);

  p.drift_ppm = 0;
  p.jitter_rms = SimTime::Microseconds(20);
  EXPECT_EQ(Sclk::Create(p, {}).error().key, "jitter_rms");

  p.jitter_rms = {};
  p.steps = {{SimTime::Seconds(1), SimTime::Milliseconds(1)}, {SimTime{-5}, SimTime::Milliseconds(1)}};
  e = Sclk::Create(p, {});
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().key, "steps[1].at");
  EXPECT_EQ(e.error().message, "clock: steps.at must be >= 0 (got -5 ns)");

  p.steps.clear();
  p.tick = SimTime{0};
  EXPECT_EQ(Sclk::Create(p, {}).error().key, "tick");
}

// Integrator time against true time at every tick of a 30-minute run of one clock; `pps` applies
// the pulses at each whole true second as an executive does (at the first tick at or after it).
double MaxIntegratorError(const Sclk& c, bool pps, SimTime horizon) {
  PpsDiscipline d(SimTime::Seconds(1));
  d.Start(c.Register(0));
  std::int64_t next_pulse = 1;
  double worst = 0;
  for (std::int64_t n = 0;; ++n) {
    const SimTime t = c.TickTime(n);
    if (t > horizon) break;
    while (pps && SimTime::Seconds(next_pulse) <= t) {
      d.OnPulse(next_pulse, c.Fine(SimTime::Seconds(next_pulse)));
      ++next_pulse;
    }
    worst = std::max(worst, std::abs((d.IntegratorTime(c.Register(n)) - t).seconds()));
  }
  return worst;
}

TEST(PpsDiscipline, KeepsIntegratorTimeOnTrueTimeWhateverTheDrift) {
  const SimTime horizon = SimTime::Seconds(1800);
  for (double ppm : {-100.0, 0.0, 100.0}) {
    const Sclk c = Make(ppm, SimTime::Milliseconds(5), SimTime::Microseconds(2));
    // With PPS: bounded by the jitter (4 sigma = 8 us) plus the first second's uncorrected drift.
    EXPECT_LT(MaxIntegratorError(c, true, horizon), 1e-4 + 8.1e-6) << ppm;
    // Without: integrator time is elapsed SCLK time, n ms at tick n, which falls at n ms / (1 + d):
    // at true time T the integrator is d T ahead (plus the jitter).
    const double d = ppm * 1e-6;
    EXPECT_NEAR(MaxIntegratorError(c, false, horizon), 1800 * std::abs(d), 1e-9 + 8.1e-6) << ppm;
  }
}

TEST(PpsDiscipline, AClockStepReanchorsWithoutCorruptingTheRate) {
  const Sclk c = Make(100, {}, {}, {{SimTime::FromSeconds(100.5), SimTime::Milliseconds(50)}});
  PpsDiscipline d(SimTime::Seconds(1));
  d.Start(c.Register(0));
  for (int m = 1; m <= 200; ++m) {
    d.OnPulse(m, c.Fine(SimTime::Seconds(m)));
    if (m >= 2) {
      EXPECT_NEAR(d.rate_estimate(), 1.0001, 1e-12) << m;
    }
  }
  EXPECT_EQ(d.steps_detected(), 1);
  const std::int64_t n = c.TickAt(SimTime::FromSeconds(150.25));
  EXPECT_LT(std::abs((d.IntegratorTime(c.Register(n)) - c.TickTime(n)).seconds()), 1e-6);
  // The offset estimate at the last pulse is the true SCLK offset there.
  EXPECT_NEAR(d.offset_estimate_s(), (c.Fine(SimTime::Seconds(200)) - SimTime::Seconds(200)).seconds(),
              1e-12);
}

// A discipline saved after pulse 5 and loaded into a new one maps every SCLK reading after pulses
// 6..12 as the uninterrupted one (a drifting, jittered clock with a step at 8.5 s), and ends with
// the same state.
TEST(PpsDiscipline, AResumedDisciplineContinuesBitForBit) {
  const Sclk c = Make(80, SimTime::Milliseconds(5), SimTime::Nanoseconds(900),
                      {{SimTime::Seconds(3) + SimTime::Milliseconds(500), SimTime::Milliseconds(2)},
                       {SimTime::Seconds(8) + SimTime::Milliseconds(500), SimTime::Milliseconds(-3)}});
  PpsDiscipline a(SimTime::Seconds(1)), b(SimTime::Seconds(1));
  a.Start(c.Register(0));
  for (std::int64_t m = 1; m <= 5; ++m) a.OnPulse(m, c.Fine(SimTime::Seconds(m)));
  ASSERT_EQ(a.steps_detected(), 1);  // the step at 3.5 s is behind the checkpoint
  core::StateWriter w;
  a.Save(w);
  core::StateReader r(w.bytes());
  b.Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
  for (std::int64_t m = 6; m <= 12; ++m) {
    for (PpsDiscipline* d : {&a, &b}) d->OnPulse(m, c.Fine(SimTime::Seconds(m)));
    for (std::int64_t n = 0; n < 1000; n += 7) {
      const SimTime sclk = c.Register(c.TickAt(SimTime::Seconds(m)) + n);
      EXPECT_EQ(a.IntegratorTime(sclk), b.IntegratorTime(sclk)) << "pulse " << m << ", tick +" << n;
    }
    EXPECT_EQ(a.rate_estimate(), b.rate_estimate());
    EXPECT_EQ(a.offset_estimate_s(), b.offset_estimate_s());
  }
  EXPECT_EQ(a.pulses(), 12);
  EXPECT_EQ(b.pulses(), 12);
  EXPECT_EQ(b.steps_detected(), 2);
  core::StateWriter wa, wb;
  a.Save(wa);
  b.Save(wb);
  EXPECT_EQ(wa.bytes(), wb.bytes());
}

TEST(PpsDiscipline, CorruptCheckpointsFailWithTheirMessage) {
  PpsDiscipline a(SimTime::Seconds(1));
  a.Start(SimTime::Milliseconds(5));
  a.OnPulse(1, SimTime::Milliseconds(1005) + SimTime::Microseconds(80));
  core::StateWriter w;
  a.Save(w);
  {
    PpsDiscipline b(SimTime::Seconds(1));
    core::StateReader r(std::span<const std::uint8_t>(w.bytes().data(), w.size() - 1));
    b.Load(r);
    EXPECT_EQ(r.error(), fmt::format("truncated: 8 bytes needed at byte {}, 7 left", w.size() - 8));
  }
  {
    // The rate's denominator (after the tag, 12 bytes, and three 8-byte values) zeroed.
    auto bytes = w.bytes();
    std::fill(bytes.begin() + 12 + 24, bytes.begin() + 12 + 32, std::uint8_t{0});
    PpsDiscipline b(SimTime::Seconds(1));
    core::StateReader r(bytes);
    b.Load(r);
    EXPECT_EQ(r.error(), "pps discipline: rate 1000000000 / 0 is not a positive fraction");
  }
}

// The state as plain data: a discipline given another's PpsState maps every reading as it does,
// the copy is independent of the source, and a rate that is not a positive fraction is refused.
TEST(PpsDiscipline, ACopyOfTheStateContinuesAndABadRateIsRefused) {
  const Sclk c = Make(-40, SimTime::Milliseconds(2), SimTime::Nanoseconds(500), {});
  PpsDiscipline a(SimTime::Seconds(1)), b(SimTime::Seconds(1));
  a.Start(c.Register(0));
  for (std::int64_t m = 1; m <= 3; ++m) a.OnPulse(m, c.Fine(SimTime::Seconds(m)));
  PpsState s = a.state();
  ASSERT_TRUE(b.set_state(s).ok());
  s.num = 7;  // a copy: the source is unchanged
  EXPECT_NE(a.state().num, 7);
  for (std::int64_t m = 4; m <= 6; ++m) {
    for (PpsDiscipline* d : {&a, &b}) d->OnPulse(m, c.Fine(SimTime::Seconds(m)));
    const SimTime sclk = c.Register(c.TickAt(SimTime::Seconds(m)) + 321);
    EXPECT_EQ(a.IntegratorTime(sclk), b.IntegratorTime(sclk));
  }
  PpsState bad = a.state();
  bad.den = -1;
  EXPECT_EQ(b.set_state(bad).message(),
            fmt::format("pps discipline: rate {} / -1 is not a positive fraction", bad.num));
  EXPECT_EQ(b.state().den, a.state().den);
}

}  // namespace
}  // namespace fast::sclk
