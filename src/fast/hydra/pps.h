// The head node's pulse-per-second as a HYDRA Service (paper Sections II, IV.B).
//
// A PpsSource is a real-time thread of the head node (`fast run --processes`, `fast server`) that
// publishes one PpsPulse per period on the Service "<name>@0": pulse m is due at
//   epoch + m * period   (CLOCK_REALTIME ns)
// and is sent when the thread wakes for it (absolute clock_nanosleep to a little before, then a
// spin). The epoch is the run's true time 0: it is chosen once every expected consumer's link is up
// (the next whole second at least `lead_ns` ahead), and pulse 0, sent at the epoch, tells every
// spacecraft process when true time 0 was. The transport is whatever the server picks (shm on one
// host, dds across hosts), so each consumer sees the latency the transport really has.
//
// A PpsListener is the receiving side (a spacecraft's ISC component): a thread, at a real-time
// priority when permitted, that takes each pulse off the transport, stamps its arrival, counts the
// pulses lost (gaps in the count) and hands the arrival to a callback (the spacecraft latches its
// SCLK from it). Latency is arrival minus due time, both CLOCK_REALTIME: on one host that is the
// transport's and the source's wake latency; across hosts it includes the hosts' clock offset (NTP
// keeps it near a millisecond, which is the paper's situation too).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/client.h"
#include "fast/hydra/service.h"

namespace fast::hydra {

struct PpsPulse {
  static constexpr std::uint32_t kTypeId = 0x50505301u;  // "PPS", 1
  static constexpr const char* kTypeName = "PpsPulse";
  static constexpr std::uint32_t kTypeVersion = 1;
  std::uint64_t count = 0;             // m: 0 at the epoch, then 1, 2, ...
  std::int64_t epoch_realtime_ns = 0;  // CLOCK_REALTIME of pulse 0 (true time 0)
  std::int64_t period_ns = 0;
  std::int64_t due_realtime_ns = 0;   // epoch + m * period
  std::int64_t sent_realtime_ns = 0;  // when the source published it
  template <typename V>
  void Fields(V& v) {
    v(count, epoch_realtime_ns, period_ns, due_realtime_ns, sent_realtime_ns);
  }
};

// The Service the pulses travel on: "<name>@0", latest value, one small packet per period.
Service PpsService(const std::string& name, std::int64_t period_ns, Transport transport = Transport::kAuto);

// The SCHED_FIFO attempt of a real-time thread (the calling one); false with why when not permitted.
bool SetCurrentThreadFifo(int priority, std::string* why);

struct PpsSourceOptions {
  std::string service = "pps";  // Service name ([A-Za-z0-9_.-])
  std::int64_t period_ns = 1'000'000'000;
  Transport transport = Transport::kAuto;
  // The epoch is chosen when this many consumers are linked (0: at once), waiting at most
  // consumers_timeout_ns (then the run starts with those there are).
  std::size_t consumers = 0;
  std::int64_t consumers_timeout_ns = 30'000'000'000;
  std::int64_t lead_ns = 500'000'000;  // the epoch is at least this far ahead when chosen
  std::int64_t spin_ns = 200'000;      // spin this long before each due time
  bool fifo = true;
  int fifo_priority = 85;
  // Test hook: the pulse with this count is not sent (a lost pulse); -1: none.
  std::int64_t skip_count = -1;
};

class PpsSource {
 public:
  // Declares the Service on `client` (which must outlive the source) and starts the thread.
  static core::Result<std::unique_ptr<PpsSource>> Start(Client& client, PpsSourceOptions options);
  ~PpsSource();  // stops the thread
  PpsSource(const PpsSource&) = delete;
  PpsSource& operator=(const PpsSource&) = delete;

  // Blocks until the epoch is chosen (or timeout_ns passes: 0 then). CLOCK_REALTIME ns.
  std::int64_t WaitEpoch(std::int64_t timeout_ns) const;
  std::uint64_t sent() const { return sent_.load(); }
  // How late the source woke for each pulse it sent (ns, in order).
  std::vector<std::int64_t> send_lateness() const;
  // Why SCHED_FIFO was not set (empty when it was, or was not asked for).
  std::string setup_message() const;
  void Stop();

 private:
  PpsSource() = default;
  void Run();
  PpsSourceOptions o_;
  std::shared_ptr<Publisher> pub_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> sent_{0};
  mutable std::mutex mu_;
  mutable std::condition_variable epoch_cv_;
  std::int64_t epoch_ = 0;
  std::vector<std::int64_t> lateness_;
  std::string setup_;
};

// One pulse as a listener received it.
struct PpsArrival {
  PpsPulse pulse;
  std::int64_t arrival_realtime_ns = 0;
  std::int64_t arrival_mono_ns = 0;
  std::int64_t latency_ns() const { return arrival_realtime_ns - pulse.due_realtime_ns; }
};

// Percentiles (nearest rank) in microseconds.
struct PpsStats {
  std::int64_t received = 0;
  std::int64_t lost = 0;  // counts skipped between received pulses
  double latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;
  // |arrival interval - period| between consecutive received pulses.
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;
};

struct PpsListenerOptions {
  std::string service = "pps";
  std::int64_t period_ns = 1'000'000'000;
  Transport transport = Transport::kAuto;
  bool fifo = true;
  int fifo_priority = 85;  // above the dynamics' (80): the ISC application's place in the paper
};

class PpsListener {
 public:
  using Callback = std::function<void(const PpsArrival&)>;
  // Consumes the Service on `client` (which must outlive the listener); `on_pulse` runs on the
  // listener's thread for each pulse, in order (keep it short).
  static core::Result<std::unique_ptr<PpsListener>> Start(Client& client, PpsListenerOptions options,
                                                          Callback on_pulse);
  ~PpsListener();
  PpsListener(const PpsListener&) = delete;
  PpsListener& operator=(const PpsListener&) = delete;

  PpsStats stats() const;
  // Every pulse received, in order (the first kMaxArrivals: 12 days of 1 s pulses).
  static constexpr std::size_t kMaxArrivals = 1 << 20;
  std::vector<PpsArrival> arrivals() const;
  bool connected() const;
  std::string setup_message() const;
  void Stop();

 private:
  PpsListener() = default;
  void Run();
  PpsListenerOptions o_;
  std::shared_ptr<Subscription> sub_;
  Callback cb_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<PpsArrival> arrivals_;
  std::int64_t lost_ = 0;
  std::string setup_;
};

// Summarises arrivals (exposed for tests): counts, lost pulses from gaps, latency and jitter.
PpsStats SummarisePps(const std::vector<PpsArrival>& arrivals, std::int64_t period_ns);

}  // namespace fast::hydra
