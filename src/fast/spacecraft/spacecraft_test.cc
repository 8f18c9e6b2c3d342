#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "fast/spacecraft/formation.h"
#include "free_body.h"
#include "test_formation.h"

namespace fast::spacecraft {
namespace {

using dynamics::Vec3;
using testing::Build;
using testing::Bus;
using testing::ExpectSame;
using testing::Make;
using testing::Options;
using testing::Wired;

// ---- clocks through the executive ----

TEST(Executive, SclkRegisterReadsTheAnalyticValueAndRtiCountsAreExact) {
  auto o = Options(0, Timing::kLocal, 100);
  o.clock.offset = SimTime::Milliseconds(5);
  o.rti_divider = 4;
  o.telemetry_divider = 1000;
  o.integrator.method = "euler";
  auto sc = Make(o);
  ASSERT_TRUE(sc->Start().ok());
  while (sc->next_true_time() < SimTime::Seconds(10)) ASSERT_TRUE(sc->Tick().ok());
  // At +100 ppm tick n falls at n ms / 1.0001: ticks 0..10000 fall before 10 s (tick 10001 exactly at
  // it), so 10001 ticks ran and the RTI, every 4th tick from 0, was raised 2501 times.
  EXPECT_EQ(sc->next_tick(), 10001);
  EXPECT_EQ(sc->interrupts(), 2501);
  const auto& t = sc->telemetry();
  ASSERT_EQ(t.time_columns[2], "sclk_ns");
  // Row k is tick 1000 k: register 5 ms + 1000 k ms; tick 10000 at true 10000 ms / 1.0001.
  const std::size_t last = t.rows() - 1;
  EXPECT_EQ(t.times[last * 5 + 0], 10000);
  EXPECT_EQ(t.times[last * 5 + 2], SimTime::Milliseconds(10005).ns);
  EXPECT_EQ(t.times[last * 5 + 1], 9999000099);
}

double MaxIntegratorError(double ppm, bool pps, double* final_offset) {
  auto o = Options(0, Timing::kLocal, ppm);
  o.pps = pps;
  o.telemetry_divider = 1000000;
  o.integrator.method = "euler";
  o.clock.jitter_rms = SimTime::Microseconds(5);
  auto sc = Make(o);
  double worst = 0;
  sc->On(Phase::kSensorsWritten, [&](TickContext& c) {
    worst = std::max(worst, std::abs((c.integ_time - c.true_time).seconds()));
    *final_offset = (c.integ_time - c.true_time).seconds();
  });
  EXPECT_TRUE(sc->Start().ok());
  while (sc->next_true_time() < SimTime::Seconds(1800)) {
    auto s = sc->Tick();
    if (!s.ok()) return 1e9;
  }
  return worst;
}

TEST(Executive, PpsKeepsIntegratorTimesWithin1msOverThirtyMinutes) {
  for (double ppm : {-100.0, 0.0, 100.0}) {
    double fin = 0;
    const double with = MaxIntegratorError(ppm, true, &fin);
    // Bound: the first second integrates uncorrected (100 us at 100 ppm) plus 4 sigma of jitter.
    EXPECT_LT(with, 1e-3) << ppm;
    EXPECT_LT(with, 100e-6 + 20e-6 + 1e-9) << ppm;
    const double without = MaxIntegratorError(ppm, false, &fin);
    // Integrator time is elapsed SCLK time: ahead of true time by drift * t (180 ms at 100 ppm).
    EXPECT_NEAR(fin, 1800 * ppm * 1e-6, 20e-6 + 1e-6) << ppm;
    EXPECT_NEAR(without, 1800 * std::abs(ppm) * 1e-6, 20e-6 + 1e-6) << ppm;
  }
}

// ---- event order ----

// Integrator time at every tick of 5.5 s of a local-timing spacecraft at `ppm`, with ideal pulses
// (external = false) or with pulses handed over by PulseArrived at m s + late_ns (m in `pulses`).
std::vector<std::int64_t> IntegratorTimes(double ppm, bool external, std::int64_t late_ns,
                                          const std::vector<std::int64_t>& pulses, Spacecraft** keep,
                                          std::unique_ptr<Spacecraft>* owner) {
  auto o = Options(0, Timing::kLocal, ppm);
  o.external_pps = external;
  o.telemetry_divider = 1000000;
  o.integrator.method = "euler";
  *owner = Make(o);
  Spacecraft& sc = **owner;
  *keep = &sc;
  std::vector<std::int64_t> integ;
  sc.On(Phase::kSensorsWritten, [&](TickContext& c) { integ.push_back(c.integ_time.ns); });
  EXPECT_TRUE(sc.Start().ok());
  std::size_t next = 0;
  while (sc.next_true_time() < SimTime::Milliseconds(5500)) {
    // A pulse is handed over as soon as the tick before its arrival has run (as a listener thread
    // would, some time before the spacecraft's next tick).
    while (next < pulses.size() && SimTime::Seconds(pulses[next]) + SimTime{late_ns} <= sc.next_true_time()) {
      sc.PulseArrived(pulses[next], SimTime::Seconds(pulses[next]) + SimTime{late_ns});
      ++next;
    }
    EXPECT_TRUE(sc.Tick().ok());
  }
  return integ;
}

TEST(Executive, ExternalPulsesAtTheirTrueTimesDisciplineExactlyAsIdealOnes) {
  Spacecraft *a = nullptr, *b = nullptr;
  std::unique_ptr<Spacecraft> oa, ob;
  const auto ideal = IntegratorTimes(150, false, 0, {}, &a, &oa);
  const auto external = IntegratorTimes(150, true, 0, {1, 2, 3, 4, 5}, &b, &ob);
  EXPECT_EQ(ideal, external);
  EXPECT_EQ(b->pps().pulses(), 5);
  // Before pulse 1 the integrator integrated SCLK time one for one: +150 ppm over 1 s is 150 us.
  ASSERT_EQ(b->pps_errors().size(), 5u);
  EXPECT_EQ(b->pps_errors()[0], 150000);
  for (std::size_t m = 1; m < 5; ++m) EXPECT_EQ(b->pps_errors()[m], 0) << "pulse " << m + 1;
}

TEST(Executive, ALatePulseIsAStepALostOneHoldsTheRate) {
  Spacecraft* sc = nullptr;
  std::unique_ptr<Spacecraft> owner;
  // No drift; every pulse arrives 3 ms late; pulse 3 never arrives.
  IntegratorTimes(0, true, 3'000'000, {1, 2, 4, 5}, &sc, &owner);
  EXPECT_EQ(sc->pps().pulses(), 4);
  // Pulse 1 is latched 3 ms late: 3 ms more SCLK than a period (a step over the 1e-3 rate limit),
  // so it re-anchors at the rate 1; from then on each latch is a whole period after the last.
  EXPECT_EQ(sc->pps().steps_detected(), 1);
  EXPECT_DOUBLE_EQ(sc->pps().rate_estimate(), 1.0);
  const std::vector<std::int64_t> want = {3'000'000, 0, 0, 0};
  EXPECT_EQ(sc->pps_errors(), want);
}

// The paper's example (Section IV.B): an SCLK that advances 2.0 s between pulses integrates 0.5 s per
// SCLK second, so its dynamics stay on the true time of a spacecraft whose clock advances 1.0 s.
TEST(Executive, AClockAdvancingTwoSecondsPerPulseIntegratesHalfASecondPerSclkSecond) {
  auto o = Options(0, Timing::kLocal, 1e6);  // +100 %: 2 SCLK seconds per true second
  o.clock.max_drift_ppm = 1e6;
  o.pps_max_rate_error = 1.5;  // the first interval is off the period by 100 %: drift, not a step
  o.telemetry_divider = 1000000;
  o.integrator.method = "euler";
  auto sc = Make(o);
  std::vector<std::pair<std::int64_t, std::int64_t>> at;  // (sclk, integ) at every tick
  sc->On(Phase::kSensorsWritten, [&](TickContext& c) { at.emplace_back(c.sclk.ns, c.integ_time.ns); });
  ASSERT_TRUE(sc->Start().ok());
  while (sc->next_true_time() < SimTime::Seconds(6)) ASSERT_TRUE(sc->Tick().ok());
  // 2000 ticks per true second.
  EXPECT_EQ(sc->next_tick(), 12000);
  EXPECT_EQ(sc->pps().steps_detected(), 0);
  EXPECT_DOUBLE_EQ(sc->pps().rate_estimate(), 2.0);
  // Before pulse 1 no rate is known and SCLK time is integrated one for one: at pulse 1 (true 1 s,
  // SCLK 2 s) the integrator is at 2 s, and it holds there until true time catches up (2 s, tick 4000).
  EXPECT_EQ(at[2000].second, 2'000'000'000);
  EXPECT_EQ(at[3999].second, 2'000'000'000);
  // From then on each SCLK second of ticks integrates 0.5 s, exactly, and integrator time is true time.
  for (std::size_t k = 4000; k + 1000 < at.size(); k += 250) {
    ASSERT_EQ(at[k + 1000].first - at[k].first, 1'000'000'000) << k;
    EXPECT_EQ(at[k + 1000].second - at[k].second, 500'000'000) << "tick " << k;
    EXPECT_EQ(at[k].second, at[k].first / 2) << "tick " << k;  // SCLK 2 t: integ t
  }
}

TEST(Executive, TheDriftLimitIsASettingAndItsMessageSaysWhich) {
  auto o = Options(0, Timing::kLocal, 2e4);
  auto refused = Spacecraft::Create(Bus(), o);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, "spacecraft 'sc0': clock: drift_ppm must be within +-10000 (got 20000)");
  o.clock.max_drift_ppm = 3e4;
  EXPECT_TRUE(Spacecraft::Create(Bus(), o).ok());
  o.clock.drift_ppm = -1e6;
  o.clock.max_drift_ppm = 2e6;
  auto stopped = Spacecraft::Create(Bus(), o);
  ASSERT_FALSE(stopped.ok());
  EXPECT_NE(stopped.error().message.find("must be > -1e6"), std::string::npos) << stopped.error().message;
}

TEST(Executive, EventsAtEqualTimesFollowTheDocumentedOrder) {
  auto o = Options(0, Timing::kGlobal);
  o.rti_divider = 2;
  o.telemetry_divider = 1;
  auto sc = Make(o);
  std::vector<std::string> log;
  sc->On(Phase::kDeliver, [&](TickContext& c) {
    log.push_back(
        fmt::format("{} deliver from {} seq {}", c.tick, c.sc.delivering().from, c.sc.delivering().seq));
  });
  sc->On(Phase::kSensorsWritten, [&](TickContext& c) { log.push_back(fmt::format("{} sensors", c.tick)); });
  sc->On(Phase::kInterrupt, [&](TickContext& c) { log.push_back(fmt::format("{} interrupt", c.tick)); });
  sc->On(Phase::kCommands, [&](TickContext& c) { log.push_back(fmt::format("{} commands", c.tick)); });
  sc->On(Phase::kAfterAdvance, [&](TickContext& c) {
    log.push_back(fmt::format("{} advanced to {} ns", c.tick, c.integ_time.ns));
  });
  ASSERT_TRUE(sc->Start().ok());
  // Three messages due at tick 1 (1 ms), received out of order; one due at 1.5 ms shows at tick 2.
  auto msg = [](std::uint32_t from, std::uint64_t seq, std::int64_t due_us) {
    Message m;
    m.from = from;
    m.seq = seq;
    m.deliver_true = SimTime::Microseconds(due_us);
    return m;
  };
  sc->Receive(msg(2, 0, 1000));
  sc->Receive(msg(1, 5, 1000));
  sc->Receive(msg(1, 4, 1000));
  sc->Receive(msg(0, 9, 1500));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(sc->Tick().ok());
  const std::vector<std::string> expect = {"0 sensors",
                                           "0 interrupt",
                                           "0 commands",
                                           "0 advanced to 1000000 ns",
                                           "1 deliver from 1 seq 4",
                                           "1 deliver from 1 seq 5",
                                           "1 deliver from 2 seq 0",
                                           "1 sensors",
                                           "1 commands",
                                           "1 advanced to 2000000 ns",
                                           "2 deliver from 0 seq 9",
                                           "2 sensors",
                                           "2 interrupt",
                                           "2 commands",
                                           "2 advanced to 3000000 ns"};
  EXPECT_EQ(log, expect);
  EXPECT_EQ(sc->telemetry().rows(), 3u);
}

TEST(Lockstep, BitIdenticalOnOneAndTwoThreadsAndAcrossRuns) {
  for (Timing timing : {Timing::kGlobal, Timing::kLocal}) {
    Wired one = Build(3, 1, timing), two = Build(3, 2, timing), again = Build(3, 2, timing);
    for (Wired* w : {&one, &two, &again}) ASSERT_TRUE(w->f->RunLockstep(SimTime::Seconds(20)).ok());
    ExpectSame(one, two);
    ExpectSame(two, again);
    // The formation did something: thrusters fired, messages flowed, relative sensors read.
    const Telemetry& t = one.f->at(0).telemetry();
    const auto col = [&](const std::string& name) {
      return static_cast<std::size_t>(std::find(t.columns.begin(), t.columns.end(), name) -
                                      t.columns.begin());
    };
    const std::size_t prop = col("thr0.propellant_kg"), rng = col("rel.range_m");
    ASSERT_LT(prop, t.columns.size());
    const std::size_t last = t.rows() - 1;
    EXPECT_LT(t.values[last * t.columns.size() + prop] +
                  t.values[last * t.columns.size() + col("thr1.propellant_kg")],
              6.0);
    EXPECT_GT(t.values[last * t.columns.size() + rng], 5.0);
    EXPECT_GT(one.received[1].size(), 1500u);
    EXPECT_EQ(one.f->exchange_stats().late, 0);
  }
}

// Under local timing a fast clock's ticks run ahead of true time; relative sensors ask for their
// target at their integrator time (true time, by the PPS), so none of their samples is lost however
// far the tick count has run ahead (here 2000 ppm: 400 ms ahead after 200 s, four times the
// board's extrapolation limit; asked at the tick count, every sample after about 50 s was lost).
TEST(Lockstep, RelativeSensorsOnADriftingClockLoseNoSample) {
  Formation f;
  const double ppm[2] = {2000, -2000};
  std::shared_ptr<devices::RelativeSensor> rel;
  for (std::uint32_t i = 0; i < 2; ++i) {
    auto o = Options(i, Timing::kLocal, ppm[i]);
    o.integrator.method = "euler";
    o.telemetry_divider = 1000000;
    o.pps_max_rate_error = 1e-2;  // 2000 ppm is drift, not a step each second
    ASSERT_TRUE(f.Add(Make(o, Vec3(10.0 * i, 0, 0))).ok());
  }
  devices::RelativeSensorParams rp;
  rp.config = {"rel", "px", 3, 0, 7, {100, 0}};
  rp.target_spacecraft = 1;
  rp.target_node = "center";
  rel = f.at(0).AddDevice(*devices::RelativeSensor::Create(Bus(), rp, &f.board()));
  f.AddCoupling(0, 1, SimTime::Milliseconds(100));
  std::int64_t due = 0, got = 0;
  f.at(0).On(Phase::kSensorsWritten, [&](TickContext& c) {
    if (c.tick % 100 != 0) return;
    ++due;
    if (rel->sample().tick == c.tick) ++got;
  });
  ASSERT_TRUE(f.Start().ok());
  ASSERT_TRUE(f.RunLockstep(SimTime::Seconds(200)).ok());
  EXPECT_GT(due, 2000);
  EXPECT_EQ(got, due);
  // And the range is the true one (10 m apart at rest, sensed from node px 0.5 m along x).
  EXPECT_NEAR(rel->sample().range_m, 9.5, 1e-9);
}

TEST(Lockstep, WindowIsTheLookaheadTheCouplingsAllowNotOneTick) {
  Wired w = Build(3, 2, Timing::kGlobal);
  // 20 ms link delay < 100 ms relative-sensing period.
  EXPECT_EQ(w.f->window().ns, SimTime::Milliseconds(20).ns);
  ASSERT_TRUE(w.f->RunLockstep(SimTime::Seconds(2)).ok());
  EXPECT_EQ(w.f->exchange_stats().windows, 100);
  // A different seed gives other telemetry.
  Wired a = Build(1, 1, Timing::kGlobal);
  ASSERT_TRUE(a.f->RunLockstep(SimTime::Seconds(1)).ok());
  auto o = Options(0, Timing::kGlobal);
  o.seed = 8;
  Formation f;
  ASSERT_TRUE(f.Add(Make(o)).ok());
  devices::ImuParams ip;
  ip.config = {"imu", "imu", 1, 0, 8, {10, 0}};
  ip.gyro.noise.arw_deg_per_rth = 0.01;
  auto imu = f.at(0).AddDevice(*devices::Imu::Create(Bus(), ip));
  ASSERT_TRUE(f.Start().ok());
  ASSERT_TRUE(f.RunLockstep(SimTime::Seconds(1)).ok());
  EXPECT_NE(imu->sample().rate_rad_s[0], 0.0);
}

TEST(Realtime, PacesTicksByTheWallClockAndCountsThem) {
  for (Timing timing : {Timing::kGlobal, Timing::kLocal}) {
    FormationOptions fo;
    fo.threads = 2;
    fo.fifo = false;  // tests stay polite to the machine
    fo.lock_memory = false;
    Formation f(fo);
    for (int i = 0; i < 3; ++i) {
      auto o = Options(static_cast<std::uint32_t>(i), timing, (i - 1) * 5000.0);
      o.telemetry_divider = 1;
      ASSERT_TRUE(f.Add(Make(o)).ok());
    }
    ASSERT_TRUE(f.Start().ok());
    RealtimeReport rep;
    ASSERT_TRUE(f.RunRealtime(SimTime::Milliseconds(300), &rep).ok());
    // Pacing: the run cannot end before 300 ms of wall time; every tick ran.
    EXPECT_GE(rep.wall_s, 0.3);
    std::int64_t ticks = 0;
    for (int i = 0; i < 3; ++i) {
      const auto& sc = f.at(i);
      ticks += sc.next_tick();
      // No tick ran before its deadline: the wall origin plus its true time (its own SCLK's in local).
      const Telemetry& t = sc.telemetry();
      for (std::size_t r = 0; r < t.rows(); ++r)
        ASSERT_GE(t.times[r * 5 + 4] - f.wall_origin_ns(), t.times[r * 5 + 1]) << r;
    }
    EXPECT_EQ(rep.ticks, ticks);
    EXPECT_EQ(rep.lateness.count, ticks);
    if (timing == Timing::kLocal) {
      // Each clock ticked on its own time: +5000 ppm ticks 0..301 before 300 ms, -5000 ppm 0..298.
      EXPECT_EQ(f.at(2).next_tick(), 302);
      EXPECT_EQ(f.at(0).next_tick(), 299);
    }
  }
}

// A device whose sample takes `stall` of wall time every `period` ticks from tick `from`: ticks
// that overrun.
class Stall : public devices::Device {
 public:
  Stall(int period, std::int64_t from, std::int64_t stall_ns)
      : Device(
            {.name = "stall", .node = "", .device_id = 99, .rate = {.divider = period, .phase = period - 1}},
            -1),
        from_(from),
        stall_ns_(stall_ns) {}
  bool Sample(const integrate::MultibodySystem&, std::int64_t tick) override {
    if (tick < from_) return true;
    const std::int64_t until = MonotonicNs() + stall_ns_;
    while (MonotonicNs() < until) {
    }
    return true;
  }
  core::Status ScheduleFault(const devices::Fault&) override { return core::Error{"stall: no faults"}; }

 private:
  std::int64_t from_, stall_ns_;
};

TEST(Realtime, OverrunsAreCountedForTheSpacecraftWhoseTickOverran) {
  FormationOptions fo;
  fo.threads = 3;  // one worker each: a stall delays no one else
  fo.fifo = false;
  fo.lock_memory = false;
  Formation f(fo);
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(f.Add(Make(Options(static_cast<std::uint32_t>(i), Timing::kGlobal))).ok());
  // Spacecraft 1 stalls 30 ms at ticks 199 and 299: each such tick and the ~29 after it, catching
  // up, end after their next tick was due.
  f.at(1).AddDevice(std::make_shared<Stall>(100, 150, 30'000'000));
  ASSERT_TRUE(f.Start().ok());
  RealtimeReport warm;  // the first 100 ms take the start's page faults and thread start-up
  ASSERT_TRUE(f.RunRealtime(SimTime::Milliseconds(100), &warm).ok());
  RealtimeReport rep;
  ASSERT_TRUE(f.RunRealtime(SimTime::Milliseconds(400), &rep).ok());
  ASSERT_EQ(rep.spacecraft_overruns.size(), 3u);
  ASSERT_EQ(rep.overrun_episodes.size(), 3u);
  EXPECT_EQ(rep.spacecraft_overruns[0] + rep.spacecraft_overruns[1] + rep.spacecraft_overruns[2],
            rep.overruns);
  EXPECT_GE(rep.spacecraft_overruns[1], 2 * 25);
  // Both stalls are among its worst episodes: each 29 ms past the next tick's deadline at least,
  // and the ticks after it catching up.
  int stalls = 0;
  std::int64_t ticks = 0;
  for (const Overrun& o : rep.overrun_episodes[1]) {
    ticks += o.ticks;
    for (int k : {199, 299})
      if (o.from <= SimTime::Milliseconds(k) && SimTime::Milliseconds(k) <= o.to) {
        ++stalls;
        EXPECT_GE(o.worst_ns, 29'000'000);
        EXPECT_GE(o.ticks, 25);
      }
  }
  EXPECT_LE(ticks, rep.spacecraft_overruns[1]);
  EXPECT_LE(rep.overrun_episodes[1].size(), RealtimeReport::kOverrunsRecorded);
  for (std::size_t k = 1; k < rep.overrun_episodes[1].size(); ++k)
    EXPECT_LT(rep.overrun_episodes[1][k - 1].to, rep.overrun_episodes[1][k].from);
  const bool stall = stalls == 2;
  EXPECT_TRUE(stall);
}

}  // namespace
}  // namespace fast::spacecraft
