#include "fast/hydra/pps.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "fast/hydra/net.h"
#include "fast/hydra/packet.h"

namespace fast::hydra {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

timespec ToTimespec(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kSecond);
  ts.tv_nsec = static_cast<long>(ns % kSecond);
  return ts;
}

// Sleeps on CLOCK_REALTIME to spin_ns before `due`, then spins to it; false if stop was set first.
bool SleepUntilRealtime(std::int64_t due, std::int64_t spin_ns, const std::atomic<bool>& stop) {
  // Sleep in slices of at most 100 ms so Stop is seen promptly.
  for (;;) {
    if (stop.load()) return false;
    const std::int64_t now = WallNs();
    const std::int64_t wake = due - spin_ns;
    if (now >= wake) break;
    const timespec ts = ToTimespec(std::min(wake, now + 100'000'000));
    while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  while (WallNs() < due) {
    if (stop.load()) return false;
  }
  return true;
}

double Percentile(std::vector<std::int64_t> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  auto rank = static_cast<std::size_t>(p * static_cast<double>(v.size()) + 0.999999);
  rank = std::clamp<std::size_t>(rank, 1, v.size());
  return static_cast<double>(v[rank - 1]) / 1e3;
}

}  // namespace

Service PpsService(const std::string& name, std::int64_t period_ns, Transport transport) {
  Service s;
  s.name = name;
  s.spacecraft = 0;
  s.type = TypeOf<PpsPulse>();
  s.period_ns = period_ns;
  s.delivery = Delivery::kReliable;  // every pulse counts: a gap is a lost pulse, not an overwrite
  s.transport = transport;
  s.max_payload = 128;
  s.depth = 16;
  return s;
}

bool SetCurrentThreadFifo(int priority, std::string* why) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    if (why != nullptr) {
      *why = std::string("SCHED_FIFO ") + std::to_string(priority) + " not permitted (" + std::strerror(rc) +
             "): the thread runs at normal priority";
    }
    return false;
  }
  return true;
}

// ---- PpsSource ----

core::Result<std::unique_ptr<PpsSource>> PpsSource::Start(Client& client, PpsSourceOptions options) {
  if (options.period_ns <= 0) {
    return core::Error{"PPS period must be > 0 ns (got " + std::to_string(options.period_ns) + ")"};
  }
  auto pub = client.Provide(PpsService(options.service, options.period_ns, options.transport));
  if (!pub.ok()) return pub.error();
  std::unique_ptr<PpsSource> s(new PpsSource());
  s->o_ = std::move(options);
  s->pub_ = std::move(pub).value();
  s->thread_ = std::thread([p = s.get()] { p->Run(); });
  return s;
}

PpsSource::~PpsSource() {
  Stop();
}

void PpsSource::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  epoch_cv_.notify_all();
}

std::int64_t PpsSource::WaitEpoch(std::int64_t timeout_ns) const {
  std::unique_lock lock(mu_);
  epoch_cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] { return epoch_ != 0 || stop_.load(); });
  return epoch_;
}

std::vector<std::int64_t> PpsSource::send_lateness() const {
  std::lock_guard lock(mu_);
  return lateness_;
}

std::string PpsSource::setup_message() const {
  std::lock_guard lock(mu_);
  return setup_;
}

void PpsSource::Run() {
  std::string why;
  if (o_.fifo && !SetCurrentThreadFifo(o_.fifo_priority, &why)) {
    std::lock_guard lock(mu_);
    setup_ = "PPS source: " + why;
  }
  // Wait for the consumers (links up), then fix the epoch on a whole second.
  const std::int64_t give_up = MonotonicNs() + o_.consumers_timeout_ns;
  while (!stop_.load() && pub_->consumer_count() < o_.consumers && MonotonicNs() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (stop_.load()) return;
  const std::int64_t earliest = WallNs() + o_.lead_ns;
  const std::int64_t epoch = (earliest / kSecond + 1) * kSecond;
  {
    std::lock_guard lock(mu_);
    epoch_ = epoch;
  }
  epoch_cv_.notify_all();
  for (std::uint64_t m = 0;; ++m) {
    const std::int64_t due = epoch + static_cast<std::int64_t>(m) * o_.period_ns;
    if (!SleepUntilRealtime(due, o_.spin_ns, stop_)) return;
    if (static_cast<std::int64_t>(m) == o_.skip_count) continue;
    PpsPulse p;
    p.count = m;
    p.epoch_realtime_ns = epoch;
    p.period_ns = o_.period_ns;
    p.due_realtime_ns = due;
    p.sent_realtime_ns = WallNs();
    // A consumer that went away is reported by HYDRA liveliness, not here: the pulse goes on.
    (void)pub_->PublishValue(p);
    sent_.fetch_add(1);
    std::lock_guard lock(mu_);
    if (lateness_.size() < PpsListener::kMaxArrivals) lateness_.push_back(p.sent_realtime_ns - due);
  }
}

// ---- PpsListener ----

core::Result<std::unique_ptr<PpsListener>> PpsListener::Start(Client& client, PpsListenerOptions options,
                                                              Callback on_pulse) {
  auto sub = client.Consume(PpsService(options.service, options.period_ns, options.transport));
  if (!sub.ok()) return sub.error();
  std::unique_ptr<PpsListener> l(new PpsListener());
  l->o_ = std::move(options);
  l->sub_ = std::move(sub).value();
  l->cb_ = std::move(on_pulse);
  l->thread_ = std::thread([p = l.get()] { p->Run(); });
  return l;
}

PpsListener::~PpsListener() {
  Stop();
}

void PpsListener::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

bool PpsListener::connected() const {
  return sub_->connected();
}

std::string PpsListener::setup_message() const {
  std::lock_guard lock(mu_);
  return setup_;
}

void PpsListener::Run() {
  std::string why;
  if (o_.fifo && !SetCurrentThreadFifo(o_.fifo_priority, &why)) {
    std::lock_guard lock(mu_);
    setup_ = "PPS listener: " + why;
  }
  while (!stop_.load()) {
    auto m = sub_->Wait(50'000'000);
    if (!m.ok() || !m->has_value()) continue;
    // The arrival on the realtime clock: the transport's receive stamp moved by the clocks' offset now.
    const std::int64_t offset = WallNs() - MonotonicNs();
    PpsArrival a;
    a.arrival_mono_ns = (*m)->received_mono_ns;
    a.arrival_realtime_ns = a.arrival_mono_ns + offset;
    PacketView v{(*m)->header, (*m)->payload};
    if (!DecodeTyped(v, a.pulse).ok()) continue;  // counted by the subscription as corrupt
    {
      std::lock_guard lock(mu_);
      if (arrivals_.size() < kMaxArrivals) arrivals_.push_back(a);
    }
    if (cb_) cb_(a);
  }
}

std::vector<PpsArrival> PpsListener::arrivals() const {
  std::lock_guard lock(mu_);
  return arrivals_;
}

PpsStats PpsListener::stats() const {
  return SummarisePps(arrivals(), o_.period_ns);
}

PpsStats SummarisePps(const std::vector<PpsArrival>& arrivals, std::int64_t period_ns) {
  PpsStats s;
  s.received = static_cast<std::int64_t>(arrivals.size());
  std::vector<std::int64_t> latency, jitter;
  latency.reserve(arrivals.size());
  for (std::size_t i = 0; i < arrivals.size(); ++i) {
    latency.push_back(arrivals[i].latency_ns());
    if (i == 0) continue;
    const auto gap = static_cast<std::int64_t>(arrivals[i].pulse.count - arrivals[i - 1].pulse.count);
    if (gap > 1) s.lost += gap - 1;
    if (gap >= 1) {
      const std::int64_t interval = arrivals[i].arrival_realtime_ns - arrivals[i - 1].arrival_realtime_ns;
      jitter.push_back(std::abs(interval - gap * period_ns));
    }
  }
  s.latency_p50_us = Percentile(latency, 0.50);
  s.latency_p99_us = Percentile(latency, 0.99);
  s.latency_max_us = Percentile(latency, 1.0);
  s.jitter_p50_us = Percentile(jitter, 0.50);
  s.jitter_p99_us = Percentile(jitter, 0.99);
  s.jitter_max_us = Percentile(jitter, 1.0);
  return s;
}

}  // namespace fast::hydra
