// Real-time pacing of one spacecraft against the host clock (DESIGN.md section 2). A tick at true
// time t is due at wall time origin + t on CLOCK_MONOTONIC: with global timing tick n is due at
// origin + n ms, with local timing at origin + Sclk::TickTime(n) of the spacecraft's own clock
// (Spacecraft::next_true_time() is either). The pacer sleeps (absolute clock_nanosleep) to spin_ns
// before the deadline and spins the rest (realtime.h), records how late each wake was, and after
// the tick's work counts an overrun when the work ended after the next tick was due. Consecutive
// overruns are one episode (a stall, then the ticks catching up); the worst episodes are kept.
//
// It needs no Formation: a process that runs one spacecraft paces it alone,
//   TickPacer pacer(MonotonicNs() + 20'000'000 - sc.next_true_time().ns, spin_ns);
//   while (sc.next_true_time() < until) {
//     const SimTime t = sc.next_true_time();
//     pacer.Wait(t);
//     (void)sc.Tick(MonotonicNs());  // and hand over messages
//     pacer.TickDone(t, sc.next_true_time());
//   }
//   pacer.Finish();  // then lateness(), overruns(), episodes()
// The Formation's real-time mode gives each of its spacecraft one, used by the worker that runs it.
// One thread at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "fast/core/time.h"
#include "fast/spacecraft/realtime.h"

namespace fast::spacecraft {

using core::SimTime;

// Overruns (a tick whose work ended after the spacecraft's next tick was due) come in episodes:
// consecutive ticks of one spacecraft that each overran (a stall, then the ticks catching up).
struct Overrun {
  SimTime from, to;           // true times of the episode's first and last tick
  std::int64_t ticks = 0;     // how many ticks overran
  std::int64_t worst_ns = 0;  // the most any of them ended past its next tick's deadline
};

class TickPacer {
 public:
  // Episodes kept: the worst (by worst_ns).
  static constexpr std::size_t kOverrunsRecorded = 20;

  // `wall_origin_ns`: CLOCK_MONOTONIC ns of true time 0. `spin_ns`: spin this long before each
  // deadline.
  explicit TickPacer(std::int64_t wall_origin_ns, std::int64_t spin_ns = 200000)
      : origin_(wall_origin_ns), wait_(spin_ns) {}

  std::int64_t wall_origin_ns() const { return origin_; }
  // CLOCK_MONOTONIC ns at which true time t is due.
  std::int64_t Deadline(SimTime t) const { return origin_ + t.ns; }
  // Room for this many wakes, so a run does not regrow the lateness record.
  void Reserve(std::size_t wakes) { lateness_.reserve(wakes); }

  // Sleeps, then spins, until the tick at true time t is due; records and returns how late the
  // wake was (ns, >= 0; a deadline already past gives how late it was).
  std::int64_t Wait(SimTime t);
  // The work of the tick at true time t ended at now_ns; `next` is the true time of the
  // spacecraft's next tick. Counts the tick, and an overrun (true) if next was already due.
  bool TickDone(SimTime t, SimTime next, std::int64_t now_ns = MonotonicNs());
  // The end of the run: closes the episode going on and puts the kept episodes in time order.
  void Finish();

  // Each wake's lateness, ns, in order.
  const std::vector<std::int64_t>& lateness() const { return lateness_; }
  std::int64_t ticks() const { return ticks_; }
  std::int64_t overruns() const { return overruns_; }
  // The kOverrunsRecorded worst episodes (in time order after Finish).
  const std::vector<Overrun>& episodes() const { return episodes_; }

 private:
  void Close();

  std::int64_t origin_;
  Pacer wait_;
  std::vector<std::int64_t> lateness_;
  std::int64_t ticks_ = 0, overruns_ = 0;
  Overrun open_;  // the episode going on (ticks == 0: none)
  std::vector<Overrun> episodes_;
};

}  // namespace fast::spacecraft
