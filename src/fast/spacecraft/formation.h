// Many spacecraft simulations driven together (DESIGN.md section 2). The Formation is the
// scheduler; it composes small parts, each in its own file:
//   relative_board.h   RelativeBoard: the node states relative sensors need of other spacecraft,
//                      published at exchanges (the one coupling besides messages).
//   worker_pool.h      WorkerPool: run f(i) for i in [0, n) on k threads and wait; the lockstep
//                      windows of the spacecraft run on it.
//   pacer.h            TickPacer: real-time pacing of one spacecraft against the host clock, with
//                      its wake lateness and overrun episodes (realtime.h below it: the sleep and
//                      spin, mlockall, SCHED_FIFO). Usable alone by a process that runs one spacecraft.
//   window_exchange.h  WindowExchange: this process's side of a formation split over processes (the
//                      window packets, the peer table, lost peers, the done handshake).
// What stays here is the schedule: which spacecraft run when, and the exchanges between them.
//
// Lockstep: virtual time, as fast as the machine allows. Spacecraft run independently through a
// window of true time and exchange at its end: messages (routed by the LinkModel) and the node
// states relative sensors need (RelativeBoard). The window is the lookahead the couplings allow:
// no longer than the smallest link delay (a message sent in a window is never due before the next
// one) or the shortest relative-sensing period, and at most max_window; never one tick by default.
// Within a window the worker pool takes spacecraft in any order; exchanges happen on one thread in
// spacecraft order; so thread count and scheduling do not change results.
//
// Real time: each worker thread paces its spacecraft by CLOCK_MONOTONIC (a TickPacer each). Global
// timing: every spacecraft ticks at wall start + n ms (one time signal). Local timing: each
// spacecraft ticks when its own SCLK does (wall start + Sclk::TickTime(n)). Exchanges go through
// locks as they happen. Wake lateness and overruns (a tick whose work ends after its next tick was
// due) are counted.
//
// Lockstep across processes (a split formation): every process builds the whole formation from the
// same scenario but Adds only the spacecraft it runs; the others are AddRemote placeholders (id,
// name, model: enough for relative sensors here to resolve their nodes). At Start and at each
// window boundary the WindowExchange swaps one packet with every other process (window_exchange.h
// has the protocol); the window is the smallest lookahead over every process, so a split run gives
// bit-identical results.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fast/spacecraft/pacer.h"
#include "fast/spacecraft/realtime.h"
#include "fast/spacecraft/relative_board.h"
#include "fast/spacecraft/spacecraft.h"
#include "fast/spacecraft/window_exchange.h"
#include "fast/spacecraft/worker_pool.h"

namespace fast::spacecraft {

// Decides what happens to a message between spacecraft (delay, jitter and dropouts: isc_links.h). Must be
// deterministic (seeded streams, true time) for lockstep.
class LinkModel {
 public:
  virtual ~LinkModel() = default;
  // Sets m.deliver_true; false drops the message.
  virtual bool Route(Message& m) = 0;
  // The smallest delay the link from -> to can give (bounds the lookahead window).
  virtual SimTime MinDelay(std::uint32_t from, std::uint32_t to) const = 0;
  // What routing has changed (the links' queues, rate counters, statistics); none by default.
  virtual void Save(core::StateWriter& w) const { (void)w; }
  virtual void Load(core::StateReader& r) { (void)r; }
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

enum class Mode { kLockstep, kRealtime };
const char* ModeName(Mode m);

struct FormationOptions {
  int threads = 1;                                  // worker threads, >= 1
  SimTime max_window = SimTime::Milliseconds(100);  // lockstep lookahead cap
  // Split formations: a peer that sends nothing for this long (wall clock) while it is awaited is
  // reported and treated as gone.
  std::int64_t peer_timeout_ns = 10'000'000'000;
  // Real time
  std::int64_t spin_ns = 200000;  // spin this long before each deadline
  bool lock_memory = true;
  bool fifo = true;
  int fifo_priority = 80;
  // CLOCK_MONOTONIC ns of true time 0 for RunRealtime, asked for when it starts (it may block until
  // known: a split formation's processes take it from the head node's PPS epoch); 0 or unset: 20 ms
  // from then. A time already past is caught up with (the first ticks overrun).
  std::function<std::int64_t()> wall_origin = {};
};

struct RealtimeReport {
  LatenessStats lateness;  // over every wake of every worker
  std::int64_t overruns = 0;
  // Per spacecraft (index as at()): its overruns, and its kOverrunsRecorded worst episodes (by
  // worst_ns; in time order).
  static constexpr std::size_t kOverrunsRecorded = TickPacer::kOverrunsRecorded;
  std::vector<std::int64_t> spacecraft_overruns;
  std::vector<std::vector<Overrun>> overrun_episodes;
  std::vector<LatenessStats> spacecraft_lateness;  // of each spacecraft's wakes (empty for a remote one)
  // Split: messages and node-state packets received from other processes, and the transport
  // latency of the messages (arrival at this process against their sending, true time).
  std::int64_t remote_messages = 0, remote_node_packets = 0;
  LatenessStats remote_message_latency;
  std::int64_t ticks = 0;
  double wall_s = 0;
  RealtimeSetup setup;
};

class Formation {
 public:
  explicit Formation(FormationOptions o = {});
  ~Formation();
  Formation(const Formation&) = delete;
  Formation& operator=(const Formation&) = delete;

  // Spacecraft ids must be 0..n-1 in the order added (local and remote together).
  core::Status Add(std::unique_ptr<Spacecraft> sc);
  // A spacecraft run by another process (a split formation); `model` must outlive the formation.
  core::Status AddRemote(std::uint32_t id, std::string name, const dynamics::Model& model);
  // Splits the formation over processes (before Start; needed if any spacecraft is remote).
  void SetPeerLink(std::unique_ptr<WindowPeerLink> link) { exchange_.SetLink(std::move(link)); }
  // A local spacecraft (at() of a remote one is a broken invariant).
  Spacecraft& at(int i) {
    FAST_CHECK(sc_[static_cast<std::size_t>(i)] != nullptr, "Formation::at of a remote spacecraft");
    return *sc_[static_cast<std::size_t>(i)];
  }
  int size() const { return static_cast<int>(sc_.size()); }
  bool is_local(int i) const { return sc_[static_cast<std::size_t>(i)] != nullptr; }
  const std::string& name_of(int i) const { return names_[static_cast<std::size_t>(i)]; }
  // A remote spacecraft whose process was lost.
  bool gone(int i) const { return exchange_.gone(i); }
  RelativeBoard& board() { return board_; }
  void SetLinks(std::unique_ptr<LinkModel> links) { links_ = std::move(links); }
  // A coupling that needs an exchange at least this often (a relative-sensing period).
  void AddCoupling(SimTime period) { couplings_.push_back(period); }

  // Starts every spacecraft (their states set) and fixes the window. Split: exchanges the hello and
  // window 0 with every peer (blocks until each has started).
  core::Status Start();
  SimTime window() const { return window_; }
  // Lockstep to true time `until` (every tick with true time < until).
  core::Status RunLockstep(SimTime until);
  // Real time to `until`, paced from the wall origin (FormationOptions::wall_origin). `stop`, asked
  // after every tick, true ends the run there (the error "interrupted"). Split over processes:
  // messages and node states travel as they happen (WindowExchange's real-time part); Finish says
  // done to the peers afterwards as in lockstep.
  core::Status RunRealtime(SimTime until, RealtimeReport* report, const std::function<bool()>& stop = {});
  const ExchangeStats& exchange_stats() const { return xs_; }
  // Split: says done to every peer and waits (peer_timeout_ns at most) for each live peer's done.
  // The destructor calls it; call it yourself to see its error. Nothing runs after it.
  core::Status Finish();
  // Split: peers lost so far. Each is also passed to the OnPeerLost callback (default: one line on
  // stderr).
  const std::vector<PeerReport>& peer_reports() const { return exchange_.reports(); }
  void OnPeerLost(std::function<void(const PeerReport&)> f) { exchange_.OnPeerLost(std::move(f)); }
  const WindowPeerLink* peer_link() const { return exchange_.link(); }
  // Lockstep, between windows (after Start, before Finish): the formation's time and exchange
  // counts, the relative board, the lost peers, and every local spacecraft (Spacecraft::Save).
  // Load reads it into a formation built and started from the same scenario with the same local
  // spacecraft; RunLockstep then continues from the saved time. The links (LinkModel::Save) are
  // saved with it.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);
  SimTime now() const { return now_; }
  // CLOCK_MONOTONIC ns of true time 0 in the last real-time run: tick deadlines are this + true time.
  std::int64_t wall_origin_ns() const { return wall_origin_ns_; }

 private:
  void Exchange(int i, SimTime end);  // route i's outbox (window ending at `end`), publish i's board slot
  core::Status Advance(int k, SimTime end);  // lockstep: local spacecraft k through the window
  core::Status PeerWindow(std::int64_t window, SimTime end);  // split: the exchange, then delivery
  void Deliver(int i);  // real time: move pending messages into i's inbox

  FormationOptions o_;
  std::vector<std::unique_ptr<Spacecraft>> sc_;  // by id; null for a remote spacecraft
  std::vector<int> local_;                       // ids of local spacecraft, ascending
  std::vector<std::string> names_;
  RelativeBoard board_;
  std::unique_ptr<LinkModel> links_;
  std::vector<SimTime> couplings_;
  SimTime window_;
  SimTime now_;
  std::int64_t wall_origin_ns_ = 0;
  bool started_ = false;
  bool finished_ = false;
  ExchangeStats xs_;
  WindowExchange exchange_{board_, xs_, o_.peer_timeout_ns};
  // Real-time message hand-over
  std::mutex post_mu_;
  std::vector<std::vector<Message>> pending_;
  std::vector<std::atomic<bool>> has_pending_;
  WorkerPool pool_{o_.threads};  // lockstep
};

}  // namespace fast::spacecraft
