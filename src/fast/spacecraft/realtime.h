// Pacing by the wall clock on stock Linux (DESIGN.md section 2): absolute clock_nanosleep on
// CLOCK_MONOTONIC to a little before each deadline, then a spin for the rest; mlockall and SCHED_FIFO
// when permitted (a clear message when not). No hard real-time claim: lateness is measured and
// reported as percentiles, overruns are counted.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace fast::spacecraft {

std::int64_t MonotonicNs();

struct RealtimeSetup {
  bool memory_locked = false;
  bool fifo = false;
  std::vector<std::string> messages;  // what could not be done and why
};
// Locks memory (MCL_CURRENT | MCL_FUTURE) once per process; repeat calls report the first result.
RealtimeSetup LockMemory();
// Puts the calling thread under SCHED_FIFO at `priority`; false with a message if not permitted.
bool SetThreadFifo(int priority, std::string* message);

class Pacer {
 public:
  explicit Pacer(std::int64_t spin_ns = 200000) : spin_ns_(spin_ns) {}
  // Sleeps, then spins, until deadline (CLOCK_MONOTONIC ns); returns the lateness of the wake, ns
  // (>= 0; a deadline already past returns how late it was).
  std::int64_t WaitUntil(std::int64_t deadline_ns) const;

 private:
  std::int64_t spin_ns_;
};

// Percentiles of a sample (nearest rank on a sorted copy), microseconds.
struct LatenessStats {
  std::int64_t count = 0;
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
};
LatenessStats Summarise(std::vector<std::int64_t> lateness_ns);

}  // namespace fast::spacecraft
