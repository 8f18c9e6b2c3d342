// The FCT formation flight software's pieces without a simulator (fsw/apps/fct_formation): the
// clock-offset estimator against synthetic round trips (including the delay bursts the scenario
// schema cannot express), the formation reference against its definition, and the command line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "fct_formation.h"

namespace {

constexpr std::int64_t kSec = 1'000'000'000;

// Two clocks against true time t (ns): the leader reads t, the peer off + (1 + drift) t (+ steps).
struct Link {
  double drift = 0;                     // peer's rate against the leader's
  std::int64_t off = 0;                 // peer - leader at t = 0
  std::int64_t step_at = -1, step = 0;  // the peer's clock jumps by `step` from true time step_at
  double delay_ms = 1, jitter_ms = 0.1, drop = 0;
  // one-way delay bursts: [from, to) of send time, ms added
  std::vector<std::pair<std::int64_t, std::int64_t>> bursts;
  double burst_ms = 100;

  std::int64_t Peer(std::int64_t t) const {
    return off + t + static_cast<std::int64_t>(std::llround(drift * static_cast<double>(t))) +
           (step_at >= 0 && t >= step_at ? step : 0);
  }
  // True time at which the peer reads r (no step in between in these tests).
  std::int64_t PeerInverse(std::int64_t r) const {
    const std::int64_t s = step_at >= 0 && r >= Peer(step_at) ? step : 0;
    return static_cast<std::int64_t>(std::llround(static_cast<double>(r - off - s) / (1 + drift)));
  }
  std::int64_t Delay(std::int64_t sent, std::mt19937_64& g) const {
    std::normal_distribution<double> n(0, jitter_ms);
    double j;
    do j = n(g);
    while (std::abs(j) > 4 * jitter_ms);
    double d = delay_ms + j;
    for (const auto& [a, b] : bursts)
      if (sent >= a && sent < b) d += burst_ms;
    return static_cast<std::int64_t>(std::llround(d * 1e6));
  }
};

struct SyncRun {
  double max_err_after_valid_ns = 0;  // |estimate - truth| at every 50 ms after the estimate is valid
  double max_err_at_syncs_ns = 0;     // at each burst after the first
  std::int64_t first_valid_ns = -1;
  fct_clock clk;
};

// The flight software's schedule: bursts of 16 round trips 0.125 s apart at 0, 5, 10 s and every
// 20 s; the peer replies at its next 20 Hz interrupt (its SCLK register at that tick is the reply's
// time tag t3). Checks the estimate every 50 ms of true time.
SyncRun Simulate(const Link& L, double seconds, unsigned seed) {
  SyncRun r;
  fct_clock_init(&r.clk, 900, 4, 1'500'000, 20, 80'000);  // the program's defaults
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::int64_t> pings;
  for (int b = 0;; ++b) {
    const std::int64_t start = b == 0 ? 0 : b == 1 ? 5 * kSec : b == 2 ? 10 * kSec : (b - 2) * 20 * kSec;
    if (start > static_cast<std::int64_t>(seconds * 1e9)) break;
    for (int k = 0; k < 16; ++k) pings.push_back(start + k * kSec / 8);
  }
  struct Arrival {
    std::int64_t t4, t1, t2, t3;
  };
  std::vector<Arrival> arrivals;
  for (std::int64_t t1 : pings) {
    if (u(g) < L.drop) continue;
    const std::int64_t t_arrive = t1 + L.Delay(t1, g);
    const std::int64_t t2 = L.Peer(t_arrive);
    // next 50 ms tick of the peer's register (offset + n ms, n % 50 == 0)
    const std::int64_t period = 50'000'000;
    std::int64_t n = (t2 - L.off) / period;
    if (L.off + n * period < t2) ++n;
    const std::int64_t t3 = L.off + n * period;
    const std::int64_t t_send = L.PeerInverse(t3);
    if (u(g) < L.drop) continue;
    const std::int64_t t4 = t_send + L.Delay(t_send, g);
    arrivals.push_back({t4, t1, t2, t3});
  }
  std::sort(arrivals.begin(), arrivals.end(), [](const Arrival& a, const Arrival& b) { return a.t4 < b.t4; });
  std::size_t next = 0;
  for (std::int64_t t = 0; t <= static_cast<std::int64_t>(seconds * 1e9); t += 50'000'000) {
    while (next < arrivals.size() && arrivals[next].t4 <= t) {
      const auto& a = arrivals[next++];
      fct_clock_add(&r.clk, a.t1, a.t2, a.t3, a.t4);
    }
    if (!r.clk.valid) continue;
    if (r.first_valid_ns < 0) r.first_valid_ns = t;
    const double err = std::abs(static_cast<double>(fct_clock_offset(&r.clk, t) - (L.Peer(t) - t)));
    r.max_err_after_valid_ns = std::max(r.max_err_after_valid_ns, err);
    if (t >= 20 * kSec && t % (20 * kSec) == 0) r.max_err_at_syncs_ns = std::max(r.max_err_at_syncs_ns, err);
  }
  return r;
}

TEST(FctClock, TenMillisecondOffsetOneMillisecondLinkWithin200us) {
  Link L;
  L.off = 10'000'000;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const SyncRun r = Simulate(L, 1800, seed);
    EXPECT_LT(r.max_err_after_valid_ns, 200'000) << "seed " << seed;
    EXPECT_GE(r.first_valid_ns, 5 * kSec);   // a rate needs the second burst at least
    EXPECT_LE(r.first_valid_ns, 12 * kSec);  // and the third brings the error down
    EXPECT_EQ(r.clk.rejected, 0u);
    if (seed == 1)
      std::printf("[measured] 10 ms offset, 1 +- 0.1 ms: worst %.1f us after valid, %.1f us at syncs\n",
                  r.max_err_after_valid_ns * 1e-3, r.max_err_at_syncs_ns * 1e-3);
  }
}

TEST(FctClock, DriftDropoutsAndDelayBurstsWithinHalfAMillisecond) {
  // 160 ppm between the clocks (-80 and +80), 20 % of the messages lost each way, 5 +- 0.5 ms, and
  // +100 ms on every message sent inside three 30 s windows.
  Link L;
  L.off = -20'000'000;
  L.drift = 160e-6;
  L.delay_ms = 5;
  L.jitter_ms = 0.5;
  L.drop = 0.2;
  L.bursts = {{200 * kSec, 230 * kSec}, {605 * kSec, 640 * kSec}, {1100 * kSec, 1130 * kSec}};
  double worst = 0;
  std::uint32_t rejected = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const SyncRun r = Simulate(L, 1800, seed);
    EXPECT_LT(r.max_err_after_valid_ns, 500'000) << "seed " << seed;
    worst = std::max(worst, r.max_err_after_valid_ns);
    rejected += r.clk.rejected;
  }
  EXPECT_GT(rejected, 0u) << "the bursts' round trips are gated out";
  std::printf(
      "[measured] 160 ppm, 20%% loss, 100 ms delay bursts: worst %.1f us over 20 seeds, %u rejected\n",
      worst * 1e-3, rejected);
}

TEST(FctClock, ADelayBurstAtTheStartIsForgottenOnceBetterRoundTripsCome) {
  // The first three bursts (0, 5, 10 s) all 100 ms slow one way: the line they make is 50 ms off;
  // the first fast round trip (20 s) restarts it.
  Link L;
  L.off = 10'000'000;
  L.delay_ms = 5;
  L.jitter_ms = 0.5;
  L.bursts = {{0, 12 * kSec}};
  const SyncRun r = Simulate(L, 400, 5);
  EXPECT_GT(r.clk.rejected, 0u);
  EXPECT_LT(r.max_err_after_valid_ns, 500'000);
  EXPECT_GT(r.first_valid_ns, 20 * kSec);
}

TEST(FctClock, AClockStepIsFollowedWithinTwoBursts) {
  Link L;
  L.off = 3'000'000;
  L.drift = 20e-6;
  L.step = 5'000'000;
  L.step_at = 305 * kSec;  // between the bursts at 300 s and 320 s
  const SyncRun r = Simulate(L, 400, 3);
  EXPECT_EQ(r.clk.steps, 1u);
  EXPECT_LT(
      std::abs(static_cast<double>(fct_clock_offset(&r.clk, 400 * kSec) - (L.Peer(400 * kSec) - 400 * kSec))),
      200'000);
}

// ---- The formation reference ----
fct_config Config(std::vector<std::string> args) {
  args.insert(args.begin(), "fct_formation");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  fct_config c;
  char err[256];
  EXPECT_EQ(fct_parse_args(static_cast<int>(argv.size()), argv.data(), &c, err, sizeof err), 0) << err;
  return c;
}

const std::vector<std::string> kBase = {"--block",     "/b",
                                        "--interface", "fct_robot",
                                        "--id",        "1",
                                        "--count",     "3",
                                        "--rti-hz",    "20",
                                        "--leader",    "0",
                                        "--centre",    "0.5,-0.25,0",
                                        "--slot",      "0:1.5,0,0",
                                        "--slot",      "1:-0.75,1.299,0",
                                        "--slot",      "2:-0.75,-1.299,0"};

TEST(FctReference, RotationThenReconfigurationFollowTheDefinition) {
  auto args = kBase;
  for (const char* m : {"rotate:300:200:60", "reconfigure:900:200:2,0,0,0,0,0,-2,0,0"}) {
    args.push_back("--manoeuvre");
    args.push_back(m);
  }
  const fct_config c = Config(args);
  const std::int64_t start[2] = {300 * kSec, 900 * kSec};
  const unsigned char known[2] = {1, 1};
  auto ref = [&](double t) {
    fct_ref r;
    fct_reference(&c, 1, start, known, static_cast<std::int64_t>(std::llround(t * 1e9)), &r);
    return r;
  };
  auto expect = [&](double t, double& x, double& y) {
    const double pi = std::numbers::pi;
    auto s = [&](double at) {
      const double tau = std::clamp((t - at) / 200, 0.0, 1.0);
      return (1 - std::cos(pi * tau)) / 2;
    };
    const double th = 60 * pi / 180 * s(300);
    const double sx = -0.75 + (0 + 0.75) * s(900), sy = 1.299 + (0 - 1.299) * s(900);
    x = 0.5 + std::cos(th) * sx - std::sin(th) * sy;
    y = -0.25 + std::sin(th) * sx + std::cos(th) * sy;
  };
  for (double t : {0.0, 299.0, 300.0, 350.5, 400.0, 499.99, 600.0, 900.0, 950.0, 1000.0, 1100.0, 1500.0}) {
    double x, y;
    expect(t, x, y);
    const fct_ref r = ref(t);
    EXPECT_NEAR(r.pos[0], x, 1e-12) << t;
    EXPECT_NEAR(r.pos[1], y, 1e-12) << t;
    // derivatives against central differences
    const double h = 1e-3;
    const fct_ref a = ref(t - h), b = ref(t + h);
    if (t != 300.0 && t != 900.0 && t != 1100.0 && t != 500.0) {
      EXPECT_NEAR(r.vel[0], (b.pos[0] - a.pos[0]) / (2 * h), 1e-7) << t;
      EXPECT_NEAR(r.vel[1], (b.pos[1] - a.pos[1]) / (2 * h), 1e-7) << t;
      EXPECT_NEAR(r.acc[0], (b.vel[0] - a.vel[0]) / (2 * h), 1e-8) << t;
      EXPECT_NEAR(r.acc[1], (b.vel[1] - a.vel[1]) / (2 * h), 1e-8) << t;
    }
  }
  EXPECT_EQ(ref(299).started, 0);
  EXPECT_EQ(ref(400).started, 1);
  EXPECT_EQ(ref(400).active, 1);
  EXPECT_EQ(ref(600).active, 0);
  EXPECT_EQ(ref(1500).started, 2);
  EXPECT_EQ(ref(1500).last, 1);
  // A follower that never heard of the rotation holds it out, without a jump at the reconfiguration.
  const unsigned char only_second[2] = {0, 1};
  fct_ref r;
  fct_reference(&c, 1, start, only_second, 400 * kSec, &r);
  EXPECT_NEAR(r.pos[0], 0.5 - 0.75, 1e-12);
  EXPECT_NEAR(r.pos[1], -0.25 + 1.299, 1e-12);
}

TEST(FctArgs, StrictCommandLine) {
  auto bad = [](std::vector<std::string> args, const std::string& want) {
    args.insert(args.begin(), "fct_formation");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    fct_config c;
    char err[256];
    EXPECT_EQ(fct_parse_args(static_cast<int>(argv.size()), argv.data(), &c, err, sizeof err), 2);
    EXPECT_EQ(std::string(err), want);
  };
  auto with = [](std::vector<std::string> extra) {
    auto a = kBase;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  bad(with({"--kp", "3"}), "--kp: unknown option");
  bad(with({"--sync-period-s"}), "--sync-period-s: missing value");
  bad(with({"--sync-period-s", "20s"}), "--sync-period-s: expected a number in [1, 3600]");
  bad(with({"--manoeuvre", "spin:1:2:3"}), "--manoeuvre: unknown kind (expected rotate or reconfigure)");
  bad(with({"--manoeuvre", "reconfigure:1:2:1,0,0"}), "--manoeuvre: manoeuvre 1: 1 triples for 3 robots");
  bad(with({"--manoeuvre", "rotate:10:20:5", "--manoeuvre", "rotate:25:5:5"}),
      "--manoeuvre: manoeuvre 2 starts before manoeuvre 1 ends (in time order, no overlap)");
  bad(with({"--slot", "1:0,0,0"}), "--slot: slot given twice for one robot");
  bad(with({"--interface", "tpf"}), "--interface: only fct_robot is supported");
  // tuning keys from scenario parameters may use underscores
  const fct_config c = Config(with({"--pos_bandwidth", "0.2", "--rate", "control:20"}));
  EXPECT_EQ(c.pos_bandwidth, 0.2);
}

}  // namespace
