#include "fast/spacecraft/pacer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace fast::spacecraft {
namespace {

constexpr std::int64_t kMs = 1'000'000;

void Busy(std::int64_t ns) {
  const std::int64_t until = MonotonicNs() + ns;
  while (MonotonicNs() < until) {
  }
}

// Paces `ticks` ticks of 1 ms global timing (tick n due at origin + n ms) on the host clock,
// stalling `stall_ns` in the work of tick `stall_at`.
TickPacer Pace(int ticks, int stall_at = -1, std::int64_t stall_ns = 0) {
  TickPacer pacer(MonotonicNs() + 5 * kMs);
  pacer.Reserve(static_cast<std::size_t>(ticks));
  for (int n = 0; n < ticks; ++n) {
    const SimTime t = SimTime::Milliseconds(n);
    const std::int64_t late = pacer.Wait(t);
    const std::int64_t woke = MonotonicNs();
    // Never early, and the lateness recorded is the one returned.
    EXPECT_GE(woke, pacer.Deadline(t)) << n;
    EXPECT_GE(late, 0) << n;
    EXPECT_EQ(pacer.lateness().back(), late) << n;
    if (n == stall_at) Busy(stall_ns);
    pacer.TickDone(t, SimTime::Milliseconds(n + 1));
  }
  pacer.Finish();
  return pacer;
}

TEST(TickPacer, DeadlinesAreTheWallOriginPlusTrueTime) {
  const TickPacer pacer(123'000'000'000);
  EXPECT_EQ(pacer.wall_origin_ns(), 123'000'000'000);
  EXPECT_EQ(pacer.Deadline(SimTime::Milliseconds(7)), 123'007'000'000);
  EXPECT_EQ(pacer.Deadline(SimTime{}), 123'000'000'000);
}

TEST(TickPacer, PacesEveryTickOnTheHostClockAndRecordsEachWake) {
  const std::int64_t start = MonotonicNs();
  const TickPacer pacer = Pace(200);
  EXPECT_EQ(pacer.lateness().size(), 200u);
  EXPECT_EQ(pacer.ticks(), 200);
  // Tick 199 is due 5 ms + 199 ms after the start: the run cannot have ended sooner.
  EXPECT_GE(MonotonicNs() - start, 204 * kMs);
  // Overruns are not for this test to predict (a loaded machine has some), but while fewer than
  // kOverrunsRecorded episodes are kept, none was dropped: they account for every overrun.
  std::int64_t in_episodes = 0;
  for (const Overrun& o : pacer.episodes()) in_episodes += o.ticks;
  if (pacer.episodes().size() < TickPacer::kOverrunsRecorded) {
    EXPECT_EQ(pacer.overruns(), in_episodes);
  }
}

TEST(TickPacer, AStallInTheWorkOverrunsItsTickAndTheTicksCatchingUp) {
  // 5 ms of work in tick 100: it ends 4 ms or more after tick 101 was due, and ticks 101, 102 and
  // 103, woken late, end after their next ticks were due too, however loaded the machine is.
  const TickPacer pacer = Pace(200, 100, 5 * kMs);
  EXPECT_EQ(pacer.ticks(), 200);
  EXPECT_EQ(pacer.lateness().size(), 200u);
  EXPECT_GE(pacer.overruns(), 4);
  const auto& e = pacer.episodes();
  const auto stall = std::find_if(e.begin(), e.end(), [](const Overrun& o) {
    return o.from <= SimTime::Milliseconds(100) && SimTime::Milliseconds(100) <= o.to;
  });
  ASSERT_NE(stall, e.end());
  EXPECT_GE(stall->ticks, 4);
  EXPECT_GE(stall->to, SimTime::Milliseconds(103));
  EXPECT_GE(stall->worst_ns, 4 * kMs);
  EXPECT_TRUE(
      std::is_sorted(e.begin(), e.end(), [](const Overrun& a, const Overrun& b) { return a.from < b.from; }));
}

// The same accounting on a clock of our own (TickDone takes the time the work ended): exact.
TEST(TickPacer, AnOverrunEpisodeIsTheStalledTickAndEveryTickThatEndsPastItsNextDeadline) {
  const std::int64_t origin = 1'000 * kMs;
  TickPacer pacer(origin);
  std::int64_t clock = origin;
  for (int n = 0; n < 200; ++n) {
    const SimTime t = SimTime::Milliseconds(n);
    clock = std::max(clock, pacer.Deadline(t));  // the wake
    if (n == 100) clock += 5 * kMs;              // the stall
    clock += 10'000;                             // 10 us of work
    pacer.TickDone(t, SimTime::Milliseconds(n + 1), clock);
  }
  pacer.Finish();
  // Tick 100 ends at 105.01 ms, 4.01 ms past tick 101's deadline; 101..104, woken late, end at
  // 105.02..105.05 ms, each past its next deadline (104 by 50 us); tick 105 ends at 105.06, before
  // 106.
  EXPECT_EQ(pacer.ticks(), 200);
  EXPECT_EQ(pacer.overruns(), 5);
  ASSERT_EQ(pacer.episodes().size(), 1u);
  const Overrun& o = pacer.episodes()[0];
  EXPECT_EQ(o.from, SimTime::Milliseconds(100));
  EXPECT_EQ(o.to, SimTime::Milliseconds(104));
  EXPECT_EQ(o.ticks, 5);
  EXPECT_EQ(o.worst_ns, 4 * kMs + 10'000);
  EXPECT_TRUE(pacer.lateness().empty());  // no Wait
}

TEST(TickPacer, KeepsTheWorstEpisodesInTimeOrder) {
  // 30 one-tick episodes 10 ticks apart, the one at tick 10 k overrunning by (k * 7 % 30 + 1) us.
  const std::size_t episodes = TickPacer::kOverrunsRecorded + 10;
  TickPacer pacer(0);
  std::vector<std::int64_t> worst;
  for (std::size_t k = 0; k < episodes; ++k) {
    for (int j = 0; j < 10; ++j) {
      const SimTime t = SimTime::Milliseconds(static_cast<std::int64_t>(k) * 10 + j);
      const SimTime next = t + SimTime::Milliseconds(1);
      const std::int64_t over = j == 0 ? static_cast<std::int64_t>(k * 7 % episodes + 1) * 1000 : -1000;
      if (j == 0) worst.push_back(over);
      EXPECT_EQ(pacer.TickDone(t, next, next.ns + over), over > 0);
    }
  }
  pacer.Finish();
  EXPECT_EQ(pacer.overruns(), static_cast<std::int64_t>(episodes));
  ASSERT_EQ(pacer.episodes().size(), TickPacer::kOverrunsRecorded);
  std::vector<std::int64_t> kept_worst;
  SimTime last{-1};
  for (const Overrun& o : pacer.episodes()) {
    EXPECT_EQ(o.ticks, 1);
    EXPECT_EQ(o.from, o.to);
    EXPECT_GT(o.from, last);  // time order
    last = o.from;
    EXPECT_EQ(o.worst_ns, worst[static_cast<std::size_t>(o.from.ns / (10 * kMs))]);
    kept_worst.push_back(o.worst_ns);
  }
  std::sort(kept_worst.begin(), kept_worst.end());
  std::sort(worst.begin(), worst.end());
  EXPECT_EQ(kept_worst, std::vector<std::int64_t>(worst.end() - TickPacer::kOverrunsRecorded, worst.end()));
}

}  // namespace
}  // namespace fast::spacecraft
