#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "fast/isc/link.h"

namespace fast::isc {
namespace {

Link Make(const LinkParams& p, std::uint64_t seed = 42, std::uint32_t from = 1, std::uint32_t to = 2) {
  auto l = Link::Create(p, {seed, from, to});
  EXPECT_TRUE(l.ok()) << l.error().message;
  return *l;
}

// N messages, one every `spacing` from t = 0, `bytes` each; the decisions.
std::vector<Decision> Feed(Link& l, int n, SimTime spacing = core::kTick, std::size_t bytes = 64,
                           PositionSource* pos = nullptr) {
  std::vector<Decision> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) out.push_back(l.Route(static_cast<std::uint64_t>(i), spacing * i, bytes, pos));
  return out;
}

double Fraction(const std::vector<Decision>& d, Fate f) {
  return static_cast<double>(
             std::count_if(d.begin(), d.end(), [f](const Decision& x) { return x.fate == f; })) /
         static_cast<double>(d.size());
}

// ---- probabilistic loss ----

TEST(IscLoss, IndependentDropoutOfTenPercentOver100000Messages) {
  LinkParams p;
  p.drop_probability = 0.1;
  Link l = Make(p);
  const int n = 100000;
  const auto d = Feed(l, n);
  const double f = Fraction(d, Fate::kRandom);
  const double bound = 4 * std::sqrt(0.1 * 0.9 / n);  // 4 sigma of the binomial: 0.0038
  std::printf("[measured] independent loss %.5f over %d messages (p 0.1, 4-sigma bound %.5f)\n", f, n, bound);
  EXPECT_NEAR(f, 0.1, bound);
  EXPECT_EQ(l.stats().sent, n);
  EXPECT_EQ(l.stats().dropped_random, std::llround(f * n));
  EXPECT_EQ(l.stats().delivered + l.stats().dropped(), n);
  EXPECT_EQ(l.stats().dropped(), l.stats().dropped_random);
  // Losses are independent: P(loss | previous lost) is p as well.
  int both = 0, prev = 0;
  for (int i = 1; i < n; ++i)
    if (d[static_cast<std::size_t>(i - 1)].fate == Fate::kRandom) {
      ++prev;
      both += d[static_cast<std::size_t>(i)].fate == Fate::kRandom;
    }
  const double cond = static_cast<double>(both) / prev;
  EXPECT_NEAR(cond, 0.1, 4 * std::sqrt(0.09 / prev));
  // p = 0 and p = 1 are exact.
  p.drop_probability = 0;
  Link none = Make(p);
  EXPECT_EQ(Fraction(Feed(none, 1000), Fate::kDelivered), 1.0);
  p.drop_probability = 1;
  Link all = Make(p);
  EXPECT_EQ(Fraction(Feed(all, 1000), Fate::kRandom), 1.0);
}

// Asymptotic variance per message of the mean of a Gilbert-Elliott loss indicator: the Bernoulli
// variance plus the chain's correlation, 2 (lb - lg)^2 pi_b pi_g lambda / (1 - lambda), with
// lambda = 1 - p_gb - p_bg the chain's second eigenvalue.
double GeVariance(const GilbertElliott& g) {
  const double mu = g.StationaryLoss(), pb = g.StationaryBad(), lambda = 1 - g.p_good_bad - g.p_bad_good;
  const double dl = g.loss_bad - g.loss_good;
  return mu * (1 - mu) + 2 * dl * dl * pb * (1 - pb) * lambda / (1 - lambda);
}

TEST(IscLoss, GilbertElliottLossIsTheChainsStationaryLoss) {
  LinkParams p;
  p.gilbert_elliott = {.p_good_bad = 0.01, .p_bad_good = 0.2, .loss_good = 0.01, .loss_bad = 0.8};
  const auto& g = p.gilbert_elliott;
  Link l = Make(p);
  const int n = 1000000;
  const auto d = Feed(l, n);
  const double f = Fraction(d, Fate::kBurst);
  const double bound = 4 * std::sqrt(GeVariance(g) / n);
  const double bad =
      static_cast<double>(std::count_if(d.begin(), d.end(), [](const Decision& x) { return x.bad; })) / n;
  const double pb = g.StationaryBad(), lambda = 1 - g.p_good_bad - g.p_bad_good;
  const double bad_bound = 4 * std::sqrt(pb * (1 - pb) * (1 + lambda) / (1 - lambda) / n);
  std::printf(
      "[measured] Gilbert-Elliott loss %.5f, stationary %.5f, 4-sigma correlated bound %.5f; "
      "bad-state fraction %.5f, pi_bad %.5f +- %.5f\n",
      f, g.StationaryLoss(), bound, bad, pb, bad_bound);
  EXPECT_NEAR(f, g.StationaryLoss(), bound);
  EXPECT_NEAR(bad, pb, bad_bound);
  EXPECT_EQ(l.stats().dropped_burst, std::llround(f * n));
  // Loss given the state is the state's loss probability.
  std::int64_t in_bad = 0, lost_bad = 0;
  for (const Decision& x : d)
    if (x.bad) {
      ++in_bad;
      lost_bad += x.fate == Fate::kBurst;
    }
  EXPECT_NEAR(static_cast<double>(lost_bad) / static_cast<double>(in_bad), 0.8,
              4 * std::sqrt(0.16 / static_cast<double>(in_bad)));
}

TEST(IscLoss, GilbertElliottMeanBurstLengthIsOneOverPBadGood) {
  LinkParams p;
  p.gilbert_elliott = {.p_good_bad = 0.02, .p_bad_good = 0.25, .loss_good = 0, .loss_bad = 1};
  Link l = Make(p);
  const int n = 1000000;
  const auto d = Feed(l, n);
  // Bursts: runs of consecutive lost messages (each loss is a bad-state message here).
  std::vector<int> bursts;
  int run = 0;
  for (const Decision& x : d) {
    ASSERT_EQ(x.fate == Fate::kBurst, x.bad);
    if (x.fate == Fate::kBurst) {
      ++run;
    } else if (run > 0) {
      bursts.push_back(run);
      run = 0;
    }
  }
  double mean = 0;
  for (int b : bursts) mean += b;
  mean /= static_cast<double>(bursts.size());
  // Burst length is geometric: mean 1/q, variance (1 - q)/q^2.
  const double q = 0.25;
  const double bound = 4 * std::sqrt((1 - q) / (q * q) / static_cast<double>(bursts.size()));
  std::printf("[measured] %zu bursts, mean length %.4f (1/p_bad_good = %.1f, 4-sigma bound %.4f)\n",
              bursts.size(), mean, 1 / q, bound);
  EXPECT_NEAR(mean, p.gilbert_elliott.MeanBadRun(), bound);
  // And the share of length-1 bursts is q (geometric), within its binomial bound.
  const double ones =
      static_cast<double>(std::count(bursts.begin(), bursts.end(), 1)) / static_cast<double>(bursts.size());
  EXPECT_NEAR(ones, q, 4 * std::sqrt(q * (1 - q) / static_cast<double>(bursts.size())));
}

// ---- timed windows ----

TEST(IscWindows, DropoutWindowsDropExactlyTheMessagesSentInsideThem) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(3);
  p.dropouts = {{SimTime::Seconds(2), SimTime::Seconds(3)},
                {SimTime::FromSeconds(5.55), SimTime::FromSeconds(5.7)},  // overlaps the next
                {SimTime::FromSeconds(5.5), SimTime::FromSeconds(5.6)}};
  Link l = Make(p);
  const auto d = Feed(l, 10000);
  for (int i = 0; i < 10000; ++i) {
    const SimTime t = core::kTick * i;
    const bool inside = (t >= SimTime::Seconds(2) && t < SimTime::Seconds(3)) ||
                        (t >= SimTime::FromSeconds(5.5) && t < SimTime::FromSeconds(5.7));
    ASSERT_EQ(d[static_cast<std::size_t>(i)].fate, inside ? Fate::kWindow : Fate::kDelivered) << i;
  }
  EXPECT_EQ(l.stats().dropped_window, 1000 + 200);
  EXPECT_EQ(l.stats().delivered, 10000 - 1200);
  // Edges: the window's first instant is inside, its end is not.
  EXPECT_EQ(d[2000].fate, Fate::kWindow);
  EXPECT_EQ(d[1999].fate, Fate::kDelivered);
  EXPECT_EQ(d[3000].fate, Fate::kDelivered);
  EXPECT_EQ(d[3000].deliver.ns, SimTime::Milliseconds(3003).ns);
}

// ---- delay bursts ----

TEST(IscDelayBursts, BurstsAddTheirExtraToMessagesSentInsideAndFifoHoldsTheNextOnes) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(5);
  p.delay_bursts = {{SimTime::Seconds(2), SimTime::Seconds(3), SimTime::Milliseconds(100)},
                    {SimTime::FromSeconds(2.5), SimTime::FromSeconds(2.6), SimTime::Milliseconds(20)}};
  Link l = Make(p);
  const auto d = Feed(l, 4000);  // one message per 1 ms tick
  SimTime last{std::numeric_limits<std::int64_t>::min()};
  for (int i = 0; i < 4000; ++i) {
    const SimTime t = core::kTick * i;
    SimTime extra{};
    if (t >= SimTime::Seconds(2) && t < SimTime::Seconds(3)) extra += SimTime::Milliseconds(100);
    if (t >= SimTime::FromSeconds(2.5) && t < SimTime::FromSeconds(2.6)) extra += SimTime::Milliseconds(20);
    const auto& x = d[static_cast<std::size_t>(i)];
    ASSERT_EQ(x.fate, Fate::kDelivered) << i;
    ASSERT_EQ(x.burst.ns, extra.ns) << i;
    // FIFO: a message drawn earlier than the last delivery is held to it.
    const SimTime drawn = t + p.delay + extra;
    ASSERT_EQ(x.held, drawn < last) << i;
    last = std::max(last, drawn);
    ASSERT_EQ(x.deliver.ns, last.ns) << i;
  }
  // After the burst, messages sent in [3.000, 3.098] s are held behind the last one sent inside it
  // (sent 2.999 s, delivered 3.104 s); after the overlap, [2.600, 2.618] s behind 2.599 + 0.125 s.
  EXPECT_EQ(d[3000].deliver.ns, SimTime::Milliseconds(3104).ns);
  EXPECT_EQ(d[3098].deliver.ns, SimTime::Milliseconds(3104).ns);
  EXPECT_FALSE(d[3099].held);
  EXPECT_EQ(d[3099].deliver.ns, SimTime::Milliseconds(3104).ns);
  EXPECT_EQ(d[3100].deliver.ns, SimTime::Milliseconds(3105).ns);
  // Inside the overlap of the two bursts, the 20 ms one adds to the 100 ms one; at its end the link
  // holds messages behind the last 125 ms one the same way.
  EXPECT_EQ(d[2550].deliver.ns, SimTime::Milliseconds(2550 + 125).ns);
  EXPECT_EQ(d[2600].deliver.ns, SimTime::Milliseconds(2599 + 125).ns);
  EXPECT_EQ(l.stats().latency_max.ns, SimTime::Milliseconds(125).ns);
  EXPECT_EQ(l.stats().latency_min.ns, SimTime::Milliseconds(5).ns);
  EXPECT_EQ(l.MinDelay().ns, SimTime::Milliseconds(5).ns);  // bursts only lengthen the delay
  EXPECT_EQ(l.stats().held, 99 + 19);
}

// ---- delay and jitter ----

TEST(IscDelay, FixedDelayIsExact) {
  LinkParams p;
  p.delay = SimTime::Microseconds(1234) + SimTime{5};
  Link l = Make(p);
  const auto d = Feed(l, 5000, SimTime::Microseconds(333));
  for (int i = 0; i < 5000; ++i)
    ASSERT_EQ(d[static_cast<std::size_t>(i)].deliver.ns, 333000LL * i + 1234005) << i;
  EXPECT_EQ(l.stats().latency_min.ns, 1234005);
  EXPECT_EQ(l.stats().latency_max.ns, 1234005);
  EXPECT_EQ(l.MinDelay().ns, 1234005);
}

// rms of a standard normal truncated to [-k, k].
double TruncatedRms(double k) {
  const double phi = std::exp(-k * k / 2) / std::sqrt(2 * std::numbers::pi);
  return std::sqrt(1 - 2 * k * phi / std::erf(k / std::sqrt(2.0)));
}

TEST(IscDelay, GaussianJitterHasTheConfiguredMeanRmsAndBound) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(1);
  p.jitter = SimTime::Microseconds(100);
  Link l = Make(p);
  const int n = 100000;
  const auto d = Feed(l, n);  // 1 ms apart > 8 sigma: FIFO never binds
  double sum = 0, sq = 0, maxabs = 0;
  int beyond2 = 0;
  for (const Decision& x : d) {
    ASSERT_EQ(x.fate, Fate::kDelivered);
    ASSERT_FALSE(x.held);
    const double j = static_cast<double>(x.jitter.ns);
    sum += j;
    sq += j * j;
    maxabs = std::max(maxabs, std::abs(j));
    beyond2 += std::abs(j) > 200000;
  }
  const double sigma = 100000, mean = sum / n, rms = std::sqrt(sq / n - mean * mean);
  const double expect_rms = sigma * TruncatedRms(4);  // 0.99946 sigma
  std::printf(
      "[measured] Gaussian jitter over %d messages: mean %.1f ns (bound %.0f), rms %.1f ns "
      "(expected %.1f, bound %.0f), max |j| %.0f ns (bound %.0f)\n",
      n, mean, 4 * sigma / std::sqrt(n), rms, expect_rms, 4 * sigma / std::sqrt(2.0 * n), maxabs, 4 * sigma);
  EXPECT_NEAR(mean, 0, 4 * sigma / std::sqrt(n));
  EXPECT_NEAR(rms, expect_rms, 4 * sigma / std::sqrt(2.0 * n));
  EXPECT_LE(maxabs, 4 * sigma);
  EXPECT_GT(maxabs, 3.5 * sigma);  // the tails are there
  // The shape: P(|z| > 2) = 4.55% for a normal.
  const double p2 = std::erfc(2 / std::sqrt(2.0));
  EXPECT_NEAR(static_cast<double>(beyond2) / n, p2, 4 * std::sqrt(p2 * (1 - p2) / n));
  // The link's statistics agree, and latency = delay + jitter to the ns.
  EXPECT_NEAR(l.stats().latency_mean_s(), 1e-3 + mean * 1e-9, 1e-12);
  EXPECT_NEAR(l.stats().latency_rms_about_mean_s(), rms * 1e-9, 1e-12);
  for (int i = 0; i < n; ++i)
    ASSERT_EQ(d[static_cast<std::size_t>(i)].deliver.ns,
              1000000LL * i + 1000000 + d[static_cast<std::size_t>(i)].jitter.ns);
  EXPECT_EQ(l.MinDelay().ns, 1000000 - 400000);
  EXPECT_GE(l.stats().latency_min, l.MinDelay());
}

TEST(IscDelay, UniformJitterHasTheConfiguredMeanRmsAndBound) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(2);
  p.jitter_shape = JitterShape::kUniform;
  p.jitter = SimTime::Microseconds(300);
  Link l = Make(p);
  const int n = 100000;
  const auto d = Feed(l, n);
  double sum = 0, sq = 0, lo = 0, hi = 0;
  for (const Decision& x : d) {
    const double j = static_cast<double>(x.jitter.ns);
    sum += j;
    sq += j * j;
    lo = std::min(lo, j);
    hi = std::max(hi, j);
  }
  const double b = 300000, mean = sum / n, rms = std::sqrt(sq / n - mean * mean), s = b / std::sqrt(3.0);
  // var(j^2) = 4 b^4 / 45; the rms's sd is sd(j^2) / (2 s sqrt(n)).
  const double rms_bound = 4 * std::sqrt(4.0 / 45) * b * b / (2 * s * std::sqrt(n));
  std::printf(
      "[measured] uniform jitter: mean %.1f ns (bound %.0f), rms %.1f ns (b/sqrt3 %.1f, bound %.0f), "
      "range [%.0f, %.0f]\n",
      mean, 4 * s / std::sqrt(n), rms, s, rms_bound, lo, hi);
  EXPECT_NEAR(mean, 0, 4 * s / std::sqrt(n));
  EXPECT_NEAR(rms, s, rms_bound);
  EXPECT_GE(lo, -b);
  EXPECT_LE(hi, b);
  EXPECT_LT(lo, -0.999 * b);
  EXPECT_GT(hi, 0.999 * b);
  EXPECT_EQ(l.MinDelay().ns, 2000000 - 300000);
}

TEST(IscDelay, JitterLargerThanTheDelayNeverDeliversBeforeTheSend) {
  LinkParams p;
  p.delay = SimTime::Microseconds(100);
  p.jitter = SimTime::Microseconds(100);  // bound 400 us > delay
  Link l = Make(p);
  const auto d = Feed(l, 20000);
  for (const Decision& x : d) ASSERT_GE(x.jitter.ns, -100000);
  EXPECT_EQ(l.MinDelay().ns, 0);
  EXPECT_GE(l.stats().latency_min.ns, 0);
  EXPECT_LE(l.stats().latency_max.ns, 500000);
}

TEST(IscDelay, FifoHoldsOnALinkUnlessReorderIsAllowed) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(1);
  p.jitter = SimTime::Microseconds(200);
  Link fifo = Make(p);
  const auto d = Feed(fifo, 20000, SimTime::Microseconds(10));  // 10 us apart, jitter 200 us
  for (std::size_t i = 1; i < d.size(); ++i) ASSERT_LE(d[i - 1].deliver, d[i].deliver) << i;
  EXPECT_GT(fifo.stats().held, 1000);
  EXPECT_GE(fifo.stats().latency_min, fifo.MinDelay());
  std::printf("[measured] FIFO: %lld of 20000 messages held behind an earlier one\n",
              static_cast<long long>(fifo.stats().held));
  p.allow_reorder = true;
  Link any = Make(p);
  const auto e = Feed(any, 20000, SimTime::Microseconds(10));
  int inversions = 0;
  for (std::size_t i = 1; i < e.size(); ++i) inversions += e[i].deliver < e[i - 1].deliver;
  EXPECT_GT(inversions, 1000);
  EXPECT_EQ(any.stats().held, 0);
  // Same draws: without holds the two links agree.
  for (std::size_t i = 0; i < d.size(); ++i) {
    ASSERT_EQ(d[i].jitter, e[i].jitter);
    if (!d[i].held) {
      ASSERT_EQ(d[i].deliver, e[i].deliver);
    }
  }
}

TEST(IscDelay, LateCountsDeliveriesSlowerThanLateAfter) {
  LinkParams p;
  p.delay = SimTime::Milliseconds(1);
  p.jitter = SimTime::Microseconds(100);
  p.late_after = SimTime::Microseconds(1150);
  Link l = Make(p);
  const auto d = Feed(l, 50000);
  // 1 ms apart: no holds, so latency > 1.15 ms is jitter > 150 us.
  const auto late = std::count_if(d.begin(), d.end(),
                                  [](const Decision& x) { return x.jitter > SimTime::Microseconds(150); });
  EXPECT_EQ(l.stats().late, late);
  EXPECT_EQ(std::count_if(d.begin(), d.end(), [](const Decision& x) { return x.late; }), late);
  const double p15 = std::erfc(1.5 / std::sqrt(2.0)) / 2;
  EXPECT_NEAR(static_cast<double>(late) / 50000, p15, 4 * std::sqrt(p15 * (1 - p15) / 50000));
}

// ---- light time ----

struct Positions final : PositionSource {
  bool Position(std::uint32_t id, SimTime t, Eigen::Vector3d* p) override {
    if (id == 9) return false;
    if (id == 1) *p = Eigen::Vector3d(0, 0, 0);
    if (id == 2) *p = Eigen::Vector3d(1000.0 + 7.0 * t.seconds(), 250.0, -30.0);
    if (id == 3) *p = Eigen::Vector3d(0, 299792.458, 0);
    return true;
  }
};

TEST(IscDelay, LightTimeIsRangeOverCToTheNanosecond) {
  Positions pos;
  LinkParams p;
  p.delay = SimTime::Microseconds(50);
  p.light_time = true;
  p.min_range_m = 900;
  Link l = Make(p, 42, 1, 2);
  const auto d = Feed(l, 2000, SimTime::Milliseconds(5), 64, &pos);
  for (int i = 0; i < 2000; ++i) {
    const double t = 0.005 * i;
    const double range = std::sqrt(std::pow(1000.0 + 7.0 * t, 2) + 250.0 * 250.0 + 30.0 * 30.0);
    const std::int64_t lt = std::llround(range / 299792458.0 * 1e9);
    ASSERT_EQ(d[static_cast<std::size_t>(i)].light_time.ns, lt) << i;
    ASSERT_EQ(d[static_cast<std::size_t>(i)].deliver.ns, 5000000LL * i + 50000 + lt) << i;
  }
  EXPECT_EQ(d[0].light_time.ns, 3440);  // 1031.21 m
  // MinDelay: delay + floor(900 m / c) = 50 us + 3002 ns.
  EXPECT_EQ(l.MinDelay().ns, 50000 + 3002);
  // 299 792.458 m is exactly 1 ms.
  Link one = Make(p, 42, 1, 3);
  EXPECT_EQ(one.Route(0, SimTime::Seconds(1), 8, &pos).deliver.ns, SimTime::Seconds(1).ns + 1050000);
  // No position: the lower bound, counted.
  Link unknown = Make(p, 42, 1, 9);
  EXPECT_EQ(unknown.Route(0, {}, 8, &pos).light_time.ns, 3002);
  EXPECT_EQ(unknown.Route(1, {}, 8, nullptr).light_time.ns, 3002);
  EXPECT_EQ(unknown.stats().light_time_unknown, 2);
}

// ---- limits ----

TEST(IscLimits, SizeLimitIsExact) {
  LinkParams p;
  p.max_bytes = 100;
  Link l = Make(p);
  EXPECT_EQ(l.Route(0, {}, 100, nullptr).fate, Fate::kDelivered);
  EXPECT_EQ(l.Route(1, {}, 101, nullptr).fate, Fate::kSize);
  EXPECT_EQ(l.Route(2, {}, 1, nullptr).fate, Fate::kDelivered);
  EXPECT_EQ(l.Route(3, {}, 512, nullptr).fate, Fate::kSize);
  EXPECT_EQ(l.stats().dropped_size, 2);
  EXPECT_EQ(l.stats().delivered, 2);
}

TEST(IscLimits, RateLimitIsASlidingWindowAndExact) {
  LinkParams p;
  p.max_rate_hz = 10;
  {
    Link l = Make(p);
    const auto d = Feed(l, 3500);  // 1 kHz for 3.5 s: 10 in each second pass
    for (int i = 0; i < 3500; ++i)
      ASSERT_EQ(d[static_cast<std::size_t>(i)].fate, i % 1000 < 10 ? Fate::kDelivered : Fate::kRate) << i;
    EXPECT_EQ(l.stats().delivered, 40);
    EXPECT_EQ(l.stats().dropped_rate, 3460);
  }
  {
    // Sliding, not per calendar second: 10 at 0.500..0.509 s; at 1.2 s the window (0.2, 1.2] is
    // full; at 1.500 s the first of them has left it.
    Link l = Make(p);
    std::uint64_t seq = 0;
    for (int i = 0; i < 10; ++i)
      EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(500 + i), 8, nullptr).fate, Fate::kDelivered);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1200), 8, nullptr).fate, Fate::kRate);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1500) - SimTime{1}, 8, nullptr).fate, Fate::kRate);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1500), 8, nullptr).fate, Fate::kDelivered);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1500), 8, nullptr).fate, Fate::kRate);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1501), 8, nullptr).fate, Fate::kDelivered);
    // A refused (too large) message does not use the rate.
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1502), 100000, nullptr).fate, Fate::kSize);
    EXPECT_EQ(l.Route(seq++, SimTime::Milliseconds(1502), 8, nullptr).fate, Fate::kDelivered);
  }
  {
    // A fractional rate: 2.5 Hz is 2 messages in any 0.8 s.
    p.max_rate_hz = 2.5;
    Link l = Make(p);
    const auto d = Feed(l, 2000);
    std::vector<int> passed;
    for (int i = 0; i < 2000; ++i)
      if (d[static_cast<std::size_t>(i)].fate == Fate::kDelivered) passed.push_back(i);
    EXPECT_EQ(passed, (std::vector<int>{0, 1, 800, 801, 1600, 1601}));
  }
}

// ---- data rate ----

LinkParams Radio(std::int64_t rate_bps, SimTime delay, std::int64_t queue_bytes = 0, int overhead = 0) {
  LinkParams p;
  p.delay = delay;
  p.data_rate_bps = rate_bps;
  p.queue_bytes = queue_bytes;
  p.frame_overhead_bytes = overhead;
  return p;
}

// Saves `from` and loads it into `into`, which reads every byte.
template <typename T>
void Transfer(const T& from, T& into) {
  core::StateWriter w;
  from.Save(w);
  core::StateReader r(w.bytes());
  into.Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
}

// ceil(k * bits * 1e9 / rate): the end of k back-to-back messages of `bits` each, in ns.
std::int64_t AirNs(std::int64_t k, std::int64_t bits, std::int64_t rate) {
  return (k * bits * 1'000'000'000 + rate - 1) / rate;
}

TEST(IscDataRate, ABurstLeavesTheTransmitterOneAirTimeApart) {
  // TPF-I's UHF link: 2.0 Mbps; 100-byte messages are 400 us on the air.
  const SimTime sent = SimTime::Seconds(1), delay = SimTime::Milliseconds(20);
  Link l = Make(Radio(2'000'000, delay));
  for (std::uint64_t k = 0; k < 25; ++k) {
    const Decision d = l.Route(k, sent, 100, nullptr);
    ASSERT_EQ(d.fate, Fate::kDelivered);
    ASSERT_EQ(d.deliver.ns, (sent + delay).ns + static_cast<std::int64_t>(k + 1) * 400'000) << k;
    ASSERT_EQ(d.transmitted.ns, sent.ns + static_cast<std::int64_t>(k + 1) * 400'000) << k;
    ASSERT_FALSE(d.held);
  }
  EXPECT_EQ(l.stats().latency_min.ns, (delay + SimTime::Microseconds(400)).ns);
  EXPECT_EQ(l.stats().latency_max.ns, (delay + SimTime::Microseconds(25 * 400)).ns);
  // A rate that does not divide: 802.11g's 54 Mbps with 34 bytes of framing, 100-byte messages
  // (1072 bits, 19851.85 ns). The transmitter's clock is exact: message k ends at
  // ceil((k + 1) * 1072e9 / 54e6), not (k + 1) ceil(...).
  Link g = Make(Radio(54'000'000, delay, 0, 34));
  for (std::uint64_t k = 0; k < 1000; ++k)
    ASSERT_EQ(g.Route(k, sent, 100, nullptr).deliver.ns,
              (sent + delay).ns + AirNs(static_cast<std::int64_t>(k) + 1, 1072, 54'000'000))
        << k;
  EXPECT_EQ(AirNs(1000, 1072, 54'000'000), 19'851'852);  // 1000 x 19851.85 ns, not 1000 x 19852
}

TEST(IscDataRate, AnIdleTransmitterStartsAtTheSendAndABusyOneWhenItFrees) {
  const SimTime delay = SimTime::Milliseconds(5);
  Link l = Make(Radio(54'000'000, delay));
  std::uint64_t seq = 0;
  for (int k = 0; k < 3; ++k) l.Route(seq++, SimTime::Seconds(1), 100, nullptr);  // ends at 1 s + 44444.4 ns
  // Sent while the third is on the air: starts at its exact end.
  const SimTime busy = SimTime::Seconds(1) + SimTime{30'000};
  EXPECT_EQ(l.Route(seq++, busy, 100, nullptr).transmitted.ns,
            SimTime::Seconds(1).ns + AirNs(4, 800, 54'000'000));
  // After an idle gap the spacing starts again at the send, remainder and all.
  const SimTime idle = SimTime::Seconds(2);
  for (std::int64_t k = 0; k < 3; ++k) {
    const Decision d = l.Route(seq++, idle, 100, nullptr);
    EXPECT_EQ(d.transmitted.ns, idle.ns + AirNs(k + 1, 800, 54'000'000)) << k;
    EXPECT_EQ(d.deliver.ns, d.transmitted.ns + delay.ns) << k;
  }
  // Freed exactly at the send (2 Mbps, 100 bytes: 400 us): starts there.
  Link m = Make(Radio(2'000'000, {}));
  EXPECT_EQ(m.Route(0, {}, 100, nullptr).transmitted.ns, 400'000);
  EXPECT_EQ(m.Route(1, SimTime{400'000}, 100, nullptr).transmitted.ns, 800'000);
  EXPECT_EQ(m.Route(2, SimTime{900'000}, 100, nullptr).transmitted.ns, 1'300'000);
  // An empty message is sent as one byte: 4 us at 2 Mbps.
  EXPECT_EQ(m.Route(3, SimTime::Seconds(1), 0, nullptr).transmitted.ns, SimTime::Seconds(1).ns + 4'000);
}

TEST(IscDataRate, TheQueueDropsExactlyWhatDoesNotFit) {
  // 2 Mbps, 100-byte messages (400 us each), a 350-byte queue: of 10 sent at once, 3 fit.
  Link l = Make(Radio(2'000'000, SimTime::Milliseconds(20), 350));
  std::uint64_t seq = 0;
  std::vector<Fate> fates;
  for (int k = 0; k < 10; ++k) fates.push_back(l.Route(seq++, {}, 100, nullptr).fate);
  std::vector<Fate> want(10, Fate::kQueue);
  want[0] = want[1] = want[2] = Fate::kDelivered;
  EXPECT_EQ(fates, want);
  EXPECT_EQ(l.stats().dropped_queue, 7);
  EXPECT_EQ(l.stats().dropped(), 7);
  EXPECT_EQ(l.state().queued_bytes, 300);
  // At 400 us the first has left the air: 200 bytes + 100 fit; at 500 us 300 + 100 do not; at
  // 800 us the second has left: 200 + 150 fit exactly, 200 + 151 do not.
  EXPECT_EQ(l.Route(seq++, SimTime{400'000}, 100, nullptr).transmitted.ns, 1'600'000);
  EXPECT_EQ(l.Route(seq++, SimTime{500'000}, 100, nullptr).fate, Fate::kQueue);
  EXPECT_EQ(l.Route(seq++, SimTime{799'999}, 100, nullptr).fate, Fate::kQueue);
  EXPECT_EQ(l.Route(seq++, SimTime{800'000}, 151, nullptr).fate, Fate::kQueue);         // 200 + 151 > 350
  EXPECT_EQ(l.Route(seq++, SimTime{800'000}, 150, nullptr).transmitted.ns, 2'200'000);  // 350 fit
  EXPECT_EQ(l.stats().dropped_queue, 10);
  // A queue-dropped message uses no rate slot and never reached the air; a message larger than the
  // queue is dropped even when the transmitter is idle.
  EXPECT_EQ(l.Route(seq++, SimTime::Seconds(1), 351, nullptr).fate, Fate::kQueue);
  EXPECT_EQ(l.Route(seq++, SimTime::Seconds(1), 350, nullptr).transmitted.ns,
            SimTime::Seconds(1).ns + 1'400'000);
  EXPECT_EQ(l.stats().dropped_queue, 11);
  EXPECT_EQ(l.stats().delivered, 6);
  EXPECT_EQ(l.stats().sent, 17);

  // Loss after the queue: lost messages were on the air and still delay the next ones.
  LinkParams p = Radio(2'000'000, {}, 1000);
  p.dropouts = {{SimTime{0}, SimTime{1}}};
  Link w = Make(p);
  EXPECT_EQ(w.Route(0, {}, 100, nullptr).fate, Fate::kWindow);
  EXPECT_EQ(w.Route(1, SimTime{1}, 100, nullptr).transmitted.ns, 800'000);
  EXPECT_EQ(w.state().queued_bytes, 200);
  // The rate limiter acts before the queue: a rate-dropped message takes no queue space.
  p = Radio(2'000'000, {}, 100);
  p.max_rate_hz = 1;
  Link r = Make(p);
  EXPECT_EQ(r.Route(0, {}, 100, nullptr).fate, Fate::kDelivered);
  EXPECT_EQ(r.Route(1, {}, 100, nullptr).fate, Fate::kRate);
  EXPECT_EQ(r.stats().dropped_queue, 0);
}

TEST(IscDataRate, AQueueRingGrowsPastItsFirstSizeInOrder) {
  // 1-byte messages at 8 bps (1 s each), a 1000-byte queue: the ring starts at 256 and doubles.
  Link l = Make(Radio(8, {}, 1000));
  for (std::uint64_t k = 0; k < 1200; ++k) {
    const Decision d = l.Route(k, {}, 1, nullptr);
    ASSERT_EQ(d.fate, k < 1000 ? Fate::kDelivered : Fate::kQueue) << k;
    if (k < 1000) {
      ASSERT_EQ(d.transmitted.ns, SimTime::Seconds(static_cast<std::int64_t>(k) + 1).ns) << k;
    }
  }
  EXPECT_EQ(l.state().queue_count, 1000u);
  // At 600.5 s, 600 have left: 600 fit again, and they queue behind the 1000th (ends 1000 s).
  for (std::uint64_t k = 0; k < 601; ++k) {
    const Decision d = l.Route(1200 + k, SimTime::FromSeconds(600.5), 1, nullptr);
    ASSERT_EQ(d.fate, k < 600 ? Fate::kDelivered : Fate::kQueue) << k;
    if (k < 600) {
      ASSERT_EQ(d.transmitted.ns, SimTime::Seconds(1001 + static_cast<std::int64_t>(k)).ns) << k;
    }
  }
}

TEST(IscDataRate, MinDelayBoundsEveryMessageOfARandomMix) {
  std::uint64_t x = 20240917;
  auto next = [&x] {  // splitmix64
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  auto pick = [&](std::int64_t n) {
    return static_cast<std::int64_t>(next() % static_cast<std::uint64_t>(n));
  };
  std::int64_t delivered = 0, tight = 0;
  for (int link = 0; link < 200; ++link) {
    LinkParams p;
    const std::int64_t rates[] = {1200, 9600, 2'000'000, 11'000'000, 54'000'000, 1'000'000'007};
    p.data_rate_bps = rates[pick(6)];
    p.frame_overhead_bytes = static_cast<int>(pick(3) == 0 ? 0 : pick(80));
    p.queue_bytes = pick(2) == 0 ? 0 : 1 + pick(4000);
    p.delay = SimTime{pick(3) == 0 ? 0 : pick(30'000'000)};
    p.jitter_shape = pick(2) == 0 ? JitterShape::kGaussian : JitterShape::kUniform;
    p.jitter = SimTime{pick(2) == 0 ? 0 : pick(5'000'000)};
    p.allow_reorder = pick(2) == 0;
    p.drop_probability = 0.05;
    Link l = Make(p, static_cast<std::uint64_t>(link));
    const SimTime bound = l.MinDelay();
    SimTime t{};
    for (std::uint64_t k = 0; k < 500; ++k) {
      if (pick(3) != 0) t += SimTime{pick(4) == 0 ? pick(1'000'000'000) : pick(2'000'000)};  // else a burst
      const Decision d = l.Route(k, t, static_cast<std::size_t>(pick(5) == 0 ? pick(2) : pick(513)), nullptr);
      if (d.fate != Fate::kDelivered) continue;
      ++delivered;
      ASSERT_GE((d.deliver - t).ns, bound.ns) << "link " << link << " message " << k;
      tight += (d.deliver - t) == bound;
    }
  }
  EXPECT_GT(delivered, 30000);
  EXPECT_GT(tight, 0);  // reached: an idle 1-byte (or empty) message with the smallest jitter
  // The bound itself: delay - jitter bound + the air time of 1 byte + overhead, rounded up.
  LinkParams p = Radio(54'000'000, SimTime::Milliseconds(5), 0, 34);
  p.jitter = SimTime::Microseconds(500);  // bound 2 ms
  EXPECT_EQ(Make(p).MinDelay().ns, 3'000'000 + AirNs(1, 8 * 35, 54'000'000));
  EXPECT_EQ(AirNs(1, 8 * 35, 54'000'000), 5186);  // 5185.19 ns, up
}

// An unlimited rate (the default) gives the decisions the link gave before it had a data rate: the
// digest of the checkpoint test's traffic, recorded from the model without one.
std::uint64_t Digest(const std::vector<Decision>& ds) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](std::int64_t v) {
    for (int i = 0; i < 8; ++i)
      h = (h ^ ((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff)) * 1099511628211ull;
  };
  for (const Decision& d : ds) {
    mix(static_cast<std::int64_t>(d.fate));
    mix(d.deliver.ns);
    mix(d.light_time.ns);
    mix(d.burst.ns);
    mix(d.jitter.ns);
    mix(d.held + 2 * d.bad + 4 * d.late);
  }
  return h;
}

// ---- determinism ----

LinkParams Busy() {
  LinkParams p;
  p.delay = SimTime::Milliseconds(10);
  p.jitter = SimTime::Microseconds(500);
  p.drop_probability = 0.05;
  p.gilbert_elliott = {.p_good_bad = 0.05, .p_bad_good = 0.3, .loss_good = 0.01, .loss_bad = 0.7};
  return p;
}

bool Same(const std::vector<Decision>& a, const std::vector<Decision>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].fate != b[i].fate || a[i].deliver != b[i].deliver || a[i].bad != b[i].bad) return false;
  return true;
}

TEST(IscDeterminism, SameSeedSameDecisionsOtherSeedOtherDecisions) {
  Link a = Make(Busy(), 7), b = Make(Busy(), 7), c = Make(Busy(), 8), other_link = Make(Busy(), 7, 2, 1);
  const auto da = Feed(a, 20000), db = Feed(b, 20000), dc = Feed(c, 20000), dl = Feed(other_link, 20000);
  EXPECT_TRUE(Same(da, db));
  EXPECT_FALSE(Same(da, dc));
  EXPECT_FALSE(Same(da, dl));  // the reverse link has its own stream
  int differ = 0;
  for (std::size_t i = 0; i < da.size(); ++i)
    differ += da[i].fate != dc[i].fate || da[i].deliver != dc[i].deliver;
  EXPECT_GT(differ, 15000);  // jitter differs on nearly every message
}

TEST(IscDeterminism, ALinksDecisionsDependOnItsOwnMessagesNotOnOtherTraffic) {
  // Sender 0 talks to 1 and 2, interleaved two ways; the sender's sequence numbers of the messages
  // to 1 are the same in both. Link 0 -> 1 decides them identically.
  Network x(3, 5), y(3, 5);
  for (Network* n : {&x, &y}) {
    ASSERT_TRUE(n->Add(0, 1, Busy()).ok());
    ASSERT_TRUE(n->Add(0, 2, Busy()).ok());
  }
  std::vector<Decision> to1_x, to1_y;
  for (std::uint64_t s = 0; s < 30000; ++s) {
    const SimTime t = core::kTick * static_cast<std::int64_t>(s);
    if (s % 3 == 0)
      to1_x.push_back(x.Route(0, 1, s, t, 8));
    else
      x.Route(0, 2, s, t, 8);
  }
  for (std::uint64_t s = 0; s < 30000; ++s) {
    const SimTime t = core::kTick * static_cast<std::int64_t>(s);
    if (s % 3 == 0)
      to1_y.push_back(y.Route(0, 1, s, t, 8));
    else if (s % 3 == 1)
      y.Route(0, 2, s, t, 8);  // a third of the other traffic is never sent
  }
  EXPECT_TRUE(Same(to1_x, to1_y));
  EXPECT_EQ(x.Find(0, 1)->stats().sent, 10000);
}

TEST(IscDeterminism, RestoredStateContinuesIdentically) {
  Link a = Make(Busy());
  const auto first = Feed(a, 5000);
  const LinkState saved = a.state();
  std::vector<Decision> cont, again;
  for (std::uint64_t s = 5000; s < 10000; ++s)
    cont.push_back(a.Route(s, core::kTick * static_cast<std::int64_t>(s), 8, nullptr));
  a.set_state(saved);
  for (std::uint64_t s = 5000; s < 10000; ++s)
    again.push_back(a.Route(s, core::kTick * static_cast<std::int64_t>(s), 8, nullptr));
  EXPECT_TRUE(Same(cont, again));
  EXPECT_EQ(a.stats().sent, 10000);
}

// ---- network and validation ----

TEST(IscNetwork, LinksPerOrderedPairMinDelayAndTotals) {
  Network n(3, 1);
  LinkParams p;
  p.delay = SimTime::Milliseconds(20);
  p.jitter = SimTime::Milliseconds(2);  // bound 8 ms
  ASSERT_TRUE(n.Add(0, 1, p).ok());
  p.delay = SimTime::Milliseconds(5);
  p.jitter = {};
  ASSERT_TRUE(n.Add(1, 0, p).ok());
  EXPECT_EQ(n.MinDelay(0, 1).ns, SimTime::Milliseconds(12).ns);
  EXPECT_EQ(n.MinDelay(1, 0).ns, SimTime::Milliseconds(5).ns);
  EXPECT_EQ(n.MinDelay(0, 2), kNever);
  EXPECT_EQ(n.Route(0, 2, 0, {}, 8).fate, Fate::kNoLink);
  EXPECT_EQ(n.Route(0, 1, 1, {}, 8).fate, Fate::kDelivered);
  EXPECT_EQ(n.Route(1, 0, 0, {}, 8).fate, Fate::kDelivered);
  EXPECT_EQ(n.unlinked(), 1);
  EXPECT_EQ(n.Total().delivered, 2);
  EXPECT_EQ(n.Add(0, 1, p).message(), "isc link 0 -> 1: given twice");
  EXPECT_EQ(n.Add(0, 3, p).message(), "isc link 0 -> 3: spacecraft ids must be below 3");
}

TEST(IscNetwork, BadParametersAreRefusedNamingTheKey) {
  auto err = [](LinkParams p, std::uint32_t to = 1) {
    auto l = Link::Create(p, {1, 0, to});
    return l.ok() ? std::string("ok") : l.error().message;
  };
  LinkParams p;
  EXPECT_EQ(err(p), "ok");
  EXPECT_EQ(err(p, 0), "isc link 0 -> 0: a link joins two different spacecraft");
  p.drop_probability = 1.5;
  EXPECT_EQ(err(p), "isc link 0 -> 1: drop_probability must be in [0, 1] (got 1.5)");
  p = {};
  p.gilbert_elliott.loss_bad = -0.1;
  EXPECT_EQ(err(p), "isc link 0 -> 1: gilbert_elliott.loss_bad must be in [0, 1] (got -0.1)");
  p = {};
  p.delay = SimTime{-1};
  EXPECT_EQ(err(p), "isc link 0 -> 1: delay must be >= 0 (got -1 ns)");
  p = {};
  p.max_bytes = 0;
  EXPECT_EQ(err(p), "isc link 0 -> 1: max_bytes must be >= 1 (got 0)");
  p = {};
  p.max_rate_hz = -2;
  EXPECT_EQ(err(p), "isc link 0 -> 1: max_rate_hz must be in [0, 1e5] (got -2)");
  p = {};
  p.dropouts = {{SimTime::Seconds(2), SimTime::Seconds(1)}};
  EXPECT_EQ(err(p), "isc link 0 -> 1: dropouts[0] ends before it starts (1000000000 ns < 2000000000 ns)");
  p = {};
  p.delay_bursts = {{SimTime::Seconds(1), SimTime::Seconds(2), SimTime{-5}}};
  EXPECT_EQ(err(p), "isc link 0 -> 1: delay_bursts[0]: extra must be >= 0 (got -5 ns)");
  p.delay_bursts = {{SimTime::Seconds(1), SimTime::Seconds(2), SimTime{5}},
                    {SimTime::Seconds(2), SimTime::Seconds(1), SimTime{5}}};
  EXPECT_EQ(err(p), "isc link 0 -> 1: delay_bursts[1] ends before it starts (1000000000 ns < 2000000000 ns)");
  p = {};
  p.data_rate_bps = -1;
  EXPECT_EQ(err(p), "isc link 0 -> 1: data_rate_bps must be in [0, 1e12] (got -1)");
  p.data_rate_bps = 2'000'000'000'000;
  EXPECT_EQ(err(p), "isc link 0 -> 1: data_rate_bps must be in [0, 1e12] (got 2000000000000)");
  p.data_rate_bps = 2'000'000;
  p.frame_overhead_bytes = -3;
  EXPECT_EQ(err(p), "isc link 0 -> 1: frame_overhead_bytes must be in [0, 65536] (got -3)");
  p.frame_overhead_bytes = 65537;
  EXPECT_EQ(err(p), "isc link 0 -> 1: frame_overhead_bytes must be in [0, 65536] (got 65537)");
  p.frame_overhead_bytes = 34;
  p.queue_bytes = -1;
  EXPECT_EQ(err(p), "isc link 0 -> 1: queue_bytes must be >= 0 (got -1)");
  p.queue_bytes = 4096;
  EXPECT_EQ(err(p), "ok");
  p.data_rate_bps = 0;
  EXPECT_EQ(
      err(p),
      "isc link 0 -> 1: frame_overhead_bytes needs a data_rate_bps (without one nothing is on the air or "
      "waits)");
  p.frame_overhead_bytes = 0;
  EXPECT_EQ(
      err(p),
      "isc link 0 -> 1: queue_bytes needs a data_rate_bps (without one nothing is on the air or waits)");
  // The key is the member, for a caller to map onto its own names.
  auto key = [](LinkParams q) {
    auto l = Link::Create(q, {1, 0, 1});
    return l.ok() ? std::string("ok") : l.error().key;
  };
  EXPECT_EQ(key(p), "queue_bytes");
  p.delay_bursts = {{SimTime::Seconds(1), SimTime::Seconds(2), SimTime{-5}}};
  EXPECT_EQ(key(p), "delay_bursts[0].extra");
  p = {};
  p.gilbert_elliott.p_bad_good = 2;
  EXPECT_EQ(key(p), "gilbert_elliott.p_bad_good");
  p = {};
  p.data_rate_bps = 1;
  p.max_bytes = 200'000;
  EXPECT_EQ(
      err(p),
      "isc link 0 -> 1: data_rate_bps 1 is too low: a message of max_bytes (200000) would be on the air for "
      "1.6e+06 s (at most 1e6 s)");
  EXPECT_EQ(key(p), "data_rate_bps");
}

// ---- checkpoints ----

struct Moving final : PositionSource {
  bool Position(std::uint32_t id, SimTime t, Eigen::Vector3d* p) override {
    *p = Eigen::Vector3d(4e5 * id + 3e3 * t.seconds(), -1e5 * id, 2e4);
    return id != 2 || t < SimTime::Seconds(4);  // spacecraft 2's position is lost at 4 s
  }
};

// Three spacecraft: 0 -> 1 busy (loss, bursts, rate limit, dropout, delay burst, light time, late),
// 1 -> 0 FIFO with jitter wider than the delay and a rate limit below the traffic, 0 -> 2
// reordering with light time and a data rate; no links 1 -> 2, 2 -> 0, 2 -> 1.
// 0 -> 2 has a data rate below its traffic and a bounded queue (0: neither).
void AddLinks(Network& n, double rate_0_1 = 300, std::int64_t data_rate_0_2 = 200'003,
              std::int64_t queue_0_2 = 2000) {
  LinkParams p = Busy();
  p.max_rate_hz = rate_0_1;
  p.dropouts = {{SimTime::FromSeconds(2.0), SimTime::FromSeconds(2.3)}};
  p.delay_bursts = {{SimTime::FromSeconds(2.4), SimTime::FromSeconds(2.6), SimTime::Milliseconds(50)}};
  p.late_after = SimTime::Milliseconds(12);
  p.light_time = true;
  p.max_bytes = 200;
  ASSERT_TRUE(n.Add(0, 1, p).ok());
  p = {};
  p.delay = SimTime::Milliseconds(2);
  p.jitter_shape = JitterShape::kUniform;
  p.jitter = SimTime::Milliseconds(5);
  p.max_rate_hz = 400;
  ASSERT_TRUE(n.Add(1, 0, p).ok());
  p = Busy();
  p.allow_reorder = true;
  p.light_time = true;
  p.min_range_m = 1e5;
  p.data_rate_bps = data_rate_0_2;
  p.queue_bytes = data_rate_0_2 > 0 ? queue_0_2 : 0;
  ASSERT_TRUE(n.Add(0, 2, p).ok());
}

// Every sender sends to every other every millisecond in [from, to) ms (sizes vary past 0 -> 1's
// limit); sequence numbers are per sender.
void Traffic(Network& n, std::int64_t from, std::int64_t to, std::vector<Decision>& out) {
  for (std::int64_t k = from; k < to; ++k)
    for (std::uint32_t s = 0; s < 3; ++s)
      for (std::uint32_t d = 0; d < 3; ++d)
        if (s != d)
          out.push_back(n.Route(s, d, static_cast<std::uint64_t>(k * 3 + d), core::kTick * k,
                                static_cast<std::size_t>(40 + (k * 7 + d) % 200)));
}

bool Identical(const std::vector<Decision>& a, const std::vector<Decision>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Decision &x = a[i], &y = b[i];
    if (x.fate != y.fate || x.deliver != y.deliver || x.light_time != y.light_time || x.burst != y.burst ||
        x.jitter != y.jitter || x.held != y.held || x.bad != y.bad || x.late != y.late ||
        x.transmitted != y.transmitted)
      return false;
  }
  return true;
}

TEST(IscDataRate, AnUnlimitedRateDecidesAsALinkWithoutOne) {
  Moving pos;
  Network n(3, 77);
  AddLinks(n, 300, 0);
  n.set_positions(&pos);
  std::vector<Decision> d;
  Traffic(n, 0, 5000, d);
  // Recorded from the link model before it had a data rate, on the same traffic.
  EXPECT_EQ(Digest(d), 0xd4208bd5f72f0d92ull);
  EXPECT_EQ(n.Total().delivered, 7301);
  EXPECT_EQ(n.Total().dropped(), 7699);
  EXPECT_EQ(n.Total().held, 1091);
  EXPECT_EQ(n.Total().dropped_queue, 0);
  for (std::size_t i = 0; i < d.size(); i += 6) {  // message k of sender 0 to 1 is sent at k ms
    if (d[i].fate == Fate::kDelivered) {
      ASSERT_EQ(d[i].transmitted.ns, core::kTick.ns * static_cast<std::int64_t>(i / 6));
    }
  }
}

// A link saved in the middle of a burst (transmitter busy, queue full, remainder off a whole ns)
// and loaded into a new one continues with the same decisions; the state's bytes agree after.
TEST(IscDataRate, ALinkSavedMidBurstContinuesIdentically) {
  LinkParams p = Radio(54'000'007, SimTime::Milliseconds(5), 3000, 34);
  p.jitter = SimTime::Microseconds(200);
  p.drop_probability = 0.1;
  Link a = Make(p), b = Make(p);
  std::uint64_t seq = 0;
  auto burst = [&seq](Link& l, SimTime t, int n, std::vector<Decision>& out) {
    for (int k = 0; k < n; ++k)
      out.push_back(l.Route(seq++, t, static_cast<std::size_t>(60 + 37 * k % 400), nullptr));
  };
  std::vector<Decision> before, da, db;
  burst(a, SimTime::Seconds(1), 40, before);
  ASSERT_GT(a.stats().dropped_queue, 0);
  ASSERT_GT(a.state().queue_count, 1u);
  ASSERT_GT(a.state().tx_free_rem, 0);
  ASSERT_NO_FATAL_FAILURE(Transfer(a, b));
  const std::uint64_t resume = seq;
  // The state's bytes after a burst while the first is still on the air (the transmitter carries
  // its remainder on), then after a burst when it is idle again.
  std::vector<std::vector<std::uint8_t>> bytes[2];
  for (Link* l : {&a, &b}) {
    seq = resume;
    auto& out = l == &a ? da : db;
    for (SimTime t : {SimTime::Seconds(1) + SimTime::Microseconds(150), SimTime::Seconds(2)}) {
      burst(*l, t, 30, out);
      core::StateWriter after;
      l->Save(after);
      bytes[l == &a ? 0 : 1].push_back(after.bytes());
    }
  }
  EXPECT_TRUE(Identical(da, db));
  EXPECT_EQ(0, std::memcmp(&a.stats(), &b.stats(), sizeof(LinkStats)));
  EXPECT_EQ(bytes[0], bytes[1]);
}

// A network saved at 2.5 s (inside a burst window's aftermath, rate limiters full) and loaded into
// a new one gives every later message the same fate and delivery time, and the same totals.
TEST(IscCheckpoint, AResumedNetworkRoutesBitForBit) {
  Moving pos;
  Network a(3, 77), b(3, 77);
  AddLinks(a);
  AddLinks(b);
  a.set_positions(&pos);
  b.set_positions(&pos);
  std::vector<Decision> before, da, db;
  Traffic(a, 0, 2500, before);
  ASSERT_GT(a.Find(0, 1)->stats().dropped_rate, 0);
  ASSERT_GT(a.Find(1, 0)->stats().held, 0);
  // 0 -> 2 mid-burst: its queue full, its transmitter busy beyond the save, off a whole ns.
  ASSERT_GT(a.Find(0, 2)->stats().dropped_queue, 0);
  ASSERT_GT(a.Find(0, 2)->state().queue_count, 1u);
  ASSERT_GT(a.Find(0, 2)->state().tx_free, core::kTick * 2500);
  ASSERT_NO_FATAL_FAILURE(Transfer(a, b));
  Traffic(a, 2500, 5000, da);
  Traffic(b, 2500, 5000, db);
  EXPECT_TRUE(Identical(da, db));
  for (auto [from, to] : {std::pair{0u, 1u}, std::pair{1u, 0u}, std::pair{0u, 2u}}) {
    const LinkStats &x = a.Find(from, to)->stats(), &y = b.Find(from, to)->stats();
    EXPECT_EQ(0, std::memcmp(&x, &y, sizeof x)) << from << " -> " << to;
  }
  EXPECT_EQ(b.unlinked(), 3 * 5000);  // 1 -> 2, 2 -> 0 and 2 -> 1 have no link
  EXPECT_GT(b.Find(0, 2)->stats().light_time_unknown, 0);
  core::StateWriter wa, wb;
  a.Save(wa);
  b.Save(wb);
  EXPECT_EQ(wa.bytes(), wb.bytes());
}

TEST(IscCheckpoint, CorruptCheckpointsFailWithTheirMessage) {
  Network a(3, 77);
  AddLinks(a);
  std::vector<Decision> d;
  Traffic(a, 0, 100, d);
  core::StateWriter w;
  a.Save(w);
  {
    Network b(3, 77);
    AddLinks(b);
    core::StateReader r(std::span<const std::uint8_t>(w.bytes().data(), w.size() - 1));
    b.Load(r);
    EXPECT_EQ(r.error(), fmt::format("truncated: {} bytes needed at byte {}, {} left", sizeof(LinkStats),
                                     w.size() - sizeof(LinkStats), sizeof(LinkStats) - 1));
  }
  {
    Network b(3, 77);  // no 0 -> 2
    LinkParams p;
    ASSERT_TRUE(b.Add(0, 1, p).ok());
    ASSERT_TRUE(b.Add(1, 0, p).ok());
    core::StateReader r(w.bytes());
    b.Load(r);
    EXPECT_EQ(r.error(), "isc network: 3 links in the checkpoint where the formation has 2");
  }
  {
    Network b(3, 77);
    AddLinks(b, 200);
    core::StateReader r(w.bytes());
    b.Load(r);
    EXPECT_EQ(r.error(), "isc link 0->1: rate limiter: 300 elements where the model has 200");
  }
  {
    // 0 -> 2's queue holds more than a smaller queue can; without a data rate, its transmitter
    // state is refused too.
    const LinkState& q = a.Find(0, 2)->state();
    ASSERT_GT(q.queued_bytes, 100);
    Network b(3, 77);
    AddLinks(b, 300, 200'003, 100);
    core::StateReader r(w.bytes());
    b.Load(r);
    EXPECT_EQ(r.error(),
              fmt::format("isc link 0->2: a transmit queue of {} bytes where the link holds at most 100",
                          q.queued_bytes));
    ASSERT_GT(q.tx_free_rem, 0);
    Network c(3, 77);
    AddLinks(c, 300, 0);
    core::StateReader rc(w.bytes());
    c.Load(rc);
    EXPECT_EQ(rc.error(),
              fmt::format("isc link 0->2: transmitter remainder {} out of [0, 0)", q.tx_free_rem));
  }
  {
    // The links added in another order: the first link's tag (after the network's tag, 12 bytes,
    // the link count and the unlinked count) names another pair.
    Network b(3, 77);
    LinkParams p;
    ASSERT_TRUE(b.Add(1, 0, p).ok());
    ASSERT_TRUE(b.Add(0, 1, p).ok());
    ASSERT_TRUE(b.Add(0, 2, p).ok());
    core::StateReader r(w.bytes());
    b.Load(r);
    EXPECT_EQ(r.error(), "at byte 28: found part 'LINK' 0->1, expected 'LINK' 1->0");
  }
}

}  // namespace
}  // namespace fast::isc
