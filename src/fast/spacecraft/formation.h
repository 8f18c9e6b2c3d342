// Many spacecraft simulations driven together (issue 4, DESIGN.md section 2).
//
// Lockstep: virtual time, as fast as the machine allows. Spacecraft run independently through a
// window of true time and exchange at its end: messages (routed by the LinkModel) and the node
// states relative sensors need (RelativeBoard). The window is the lookahead the couplings allow:
// no longer than the smallest link delay (a message sent in a window is never due before the next
// one) or the shortest relative-sensing period, and at most max_window; never one tick by default.
// Within a window a pool of worker threads takes spacecraft in any order; exchanges happen on one
// thread in spacecraft order; so thread count and scheduling do not change results.
//
// Real time: each worker thread paces its spacecraft by CLOCK_MONOTONIC. Global timing: every
// spacecraft ticks at wall start + n ms (one time signal). Local timing: each spacecraft ticks when
// its own SCLK does (wall start + Sclk::TickTime(n)). Exchanges go through locks as they happen.
// Wake lateness and overruns (a tick whose work ends after its next tick was due) are counted.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "fast/devices/relative.h"
#include "fast/spacecraft/realtime.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::spacecraft {

// Decides what happens to a message between spacecraft (issue 6 adds delay models, jitter and
// dropouts). Must be deterministic (seeded streams, true time) for lockstep.
class LinkModel {
 public:
  virtual ~LinkModel() = default;
  // Sets m.deliver_true; false drops the message.
  virtual bool Route(Message& m) = 0;
  // The smallest delay the link from -> to can give (bounds the lookahead window).
  virtual SimTime MinDelay(std::uint32_t from, std::uint32_t to) const = 0;
};

// Every message delivered after a fixed delay.
class FixedDelayLinks final : public LinkModel {
 public:
  explicit FixedDelayLinks(SimTime delay) : delay_(delay) {}
  bool Route(Message& m) override {
    m.deliver_true = m.sent_true + delay_;
    return true;
  }
  SimTime MinDelay(std::uint32_t, std::uint32_t) const override { return delay_; }

 private:
  SimTime delay_;
};

// Serves relative sensors the node states of other spacecraft, as published at exchanges (only the
// nodes some sensor resolved), extrapolated in position to the time asked for (up to one window).
class RelativeBoard final : public devices::RelativeStateSource {
 public:
  void Add(std::uint32_t id, const integrate::MultibodySystem* sys);
  core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const override;
  bool Query(std::uint32_t spacecraft, int node, core::SimTime t, devices::RemoteNodeState* out) override;
  // Snapshots the requested nodes of one spacecraft at its current state.
  void Publish(std::uint32_t id);
  void set_max_extrapolation(SimTime s) { max_extrapolation_ = s; }
  long queries() const { return queries_.load(); }
  long published() const { return published_.load(); }

 private:
  struct Slot {
    std::uint32_t id;
    const integrate::MultibodySystem* sys;
    mutable std::vector<int> nodes;  // resolved by sensors
    std::vector<devices::RemoteNodeState> states;
    SimTime time{-1};
    mutable std::mutex mu;
  };
  Slot* Find(std::uint32_t id) const;
  std::vector<std::unique_ptr<Slot>> slots_;
  SimTime max_extrapolation_ = SimTime::Milliseconds(100);
  std::atomic<long> queries_{0}, published_{0};
};

enum class Mode { kLockstep, kRealtime };
const char* ModeName(Mode m);

struct FormationOptions {
  int threads = 1;                                  // worker threads, >= 1
  SimTime max_window = SimTime::Milliseconds(100);  // lockstep lookahead cap
  // Real time
  std::int64_t spin_ns = 200000;  // spin this long before each deadline
  bool lock_memory = true;
  bool fifo = true;
  int fifo_priority = 80;
};

struct RealtimeReport {
  LatenessStats lateness;  // over every wake of every worker
  std::int64_t overruns = 0;
  std::int64_t ticks = 0;
  double wall_s = 0;
  RealtimeSetup setup;
};

struct ExchangeStats {
  std::int64_t windows = 0;
  std::int64_t routed = 0, dropped = 0, late = 0;
};

class Formation {
 public:
  explicit Formation(FormationOptions o = {});
  ~Formation();
  Formation(const Formation&) = delete;
  Formation& operator=(const Formation&) = delete;

  // Spacecraft ids must be 0..n-1 in the order added.
  core::Status Add(std::unique_ptr<Spacecraft> sc);
  Spacecraft& at(int i) { return *sc_[i]; }
  int size() const { return static_cast<int>(sc_.size()); }
  RelativeBoard& board() { return board_; }
  void SetLinks(std::unique_ptr<LinkModel> links) { links_ = std::move(links); }
  // A coupling that needs an exchange at least this often (a relative-sensing period).
  void AddCoupling(SimTime period) { couplings_.push_back(period); }

  // Starts every spacecraft (their states set) and fixes the window.
  core::Status Start();
  SimTime window() const { return window_; }
  // Lockstep to true time `until` (every tick with true time < until).
  core::Status RunLockstep(SimTime until);
  // Real time to `until`, paced from now.
  core::Status RunRealtime(SimTime until, RealtimeReport* report);
  const ExchangeStats& exchange_stats() const { return xs_; }
  // CLOCK_MONOTONIC ns of true time 0 in the last real-time run: tick deadlines are this + true time.
  std::int64_t wall_origin_ns() const { return wall_origin_ns_; }

 private:
  void Exchange(int i);  // route i's outbox, publish i's board slot
  void Deliver(int i);   // real time: move pending messages into i's inbox
  void Work(int worker);
  void RunWindow(SimTime end);

  FormationOptions o_;
  std::vector<std::unique_ptr<Spacecraft>> sc_;
  RelativeBoard board_;
  std::unique_ptr<LinkModel> links_;
  std::vector<SimTime> couplings_;
  SimTime window_;
  SimTime now_;
  std::int64_t wall_origin_ns_ = 0;
  bool started_ = false;
  ExchangeStats xs_;
  // Real-time message hand-over
  std::mutex post_mu_;
  std::vector<std::vector<Message>> pending_;
  std::vector<std::atomic<bool>> has_pending_;
  // Lockstep pool
  std::vector<std::thread> pool_;
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  std::uint64_t generation_ = 0;
  int busy_ = 0;
  bool quit_ = false;
  SimTime window_end_;
  std::atomic<int> next_{0};
  std::vector<core::Status> errors_;
};

}  // namespace fast::spacecraft
