#include "fast/spacecraft/realtime.h"

#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>

namespace fast::spacecraft {

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

RealtimeSetup LockMemory() {
  static std::once_flag once;
  static RealtimeSetup result;
  std::call_once(once, [] {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      result.memory_locked = true;
    } else {
      result.messages.push_back(fmt::format(
          "realtime: mlockall failed ({}): page faults may add latency; run as root or raise RLIMIT_MEMLOCK",
          std::strerror(errno)));
    }
  });
  return result;
}

bool SetThreadFifo(int priority, std::string* message) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc == 0) return true;
  if (message)
    *message = fmt::format(
        "realtime: SCHED_FIFO priority {} refused ({}): running under the normal scheduler; run as root or "
        "grant CAP_SYS_NICE",
        priority, std::strerror(rc));
  return false;
}

std::int64_t Pacer::WaitUntil(std::int64_t deadline_ns) const {
  std::int64_t now = MonotonicNs();
  if (deadline_ns - now > spin_ns_) {
    const std::int64_t wake = deadline_ns - spin_ns_;
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(wake / 1000000000);
    ts.tv_nsec = static_cast<long>(wake % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    now = MonotonicNs();
  }
  while (now < deadline_ns) now = MonotonicNs();
  return now - deadline_ns;
}

LatenessStats Summarise(std::vector<std::int64_t> v) {
  LatenessStats s;
  s.count = static_cast<std::int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double p) {
    const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return static_cast<double>(v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)]) * 1e-3;
  };
  s.p50_us = rank(0.5);
  s.p99_us = rank(0.99);
  s.p999_us = rank(0.999);
  s.max_us = static_cast<double>(v.back()) * 1e-3;
  return s;
}

}  // namespace fast::spacecraft
