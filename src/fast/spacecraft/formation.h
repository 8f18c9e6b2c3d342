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
// Coupling clusters (a per-tick coupling confined to the pair that needs it). A coupling is a pair
// (a, b) and a period: a relative sensor of a on b (AddCoupling) or the link a -> b (its MinDelay).
// The rule, fixed by the couplings and options alone (never by threads or processes):
//   - a coupling shorter than cluster_below (2 ms: a per-tick coupling) joins a and b; the
//     clusters are the connected components (a spacecraft joined to none is a cluster of its own),
//     numbered by their smallest id;
//   - the formation window W is the smallest coupling between two clusters (at most max_window);
//   - a cluster's sub-window is the smallest coupling among its members, rounded down to a whole
//     number of ticks that divides W (at most W: a cluster of one runs whole windows).
// A cluster is one task on the worker pool: its members run sub-window by sub-window in id order
// and exchange among themselves at each sub-window boundary on that thread (their outboxes routed,
// messages to a cluster mate into its inbox, their board slots published: the near version).
// Messages to other clusters wait for the window end, where everything is exchanged as before and
// every board slot's far version is frozen. A relative sensor sees its cluster mates' near
// versions and everyone else's far one (relative_board.h), so the results do not depend on how the
// windows are scheduled: FormationOptions::global_window (every spacecraft exchanges at the
// shortest sub-window, on the pool, as when the whole formation took the shortest coupling) gives
// the same bits, only slower. Without couplings below cluster_below every cluster has one member,
// W is the smallest coupling and nothing differs from a formation without clusters.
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
// bit-identical results. Clusters within one process keep their sub-windows there, and the
// processes exchange once per formation window; a cluster that spans processes makes every process
// exchange at the shortest sub-window for that run (global_schedule(), Schedule() says why), as
// global_window does: the same results, one exchange with every peer per sub-window.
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
  // Couplings shorter than this join their two spacecraft in one cluster (see the top of this file).
  SimTime cluster_below = SimTime::Milliseconds(2);
  // Every spacecraft exchanges at the shortest sub-window (the schedule without clusters); the same
  // results, for comparison.
  bool global_window = false;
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

struct FormationData;

class Formation {
  // Take and put its mutable state as plain data (formation_data.h).
  friend FormationData Capture(const Formation& f);
  friend core::Status Restore(Formation& f, const FormationData& d);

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
  // Spacecraft a needs the state of b at least this often (a relative sensor of a on b): the pair
  // exchanges at least once per period. Before Start; ids of the whole formation, remote ones too.
  void AddCoupling(std::uint32_t a, std::uint32_t b, SimTime period) { couplings_.push_back({a, b, period}); }

  // Starts every spacecraft (their states set) and fixes the window and the clusters. Split:
  // exchanges the hello and window 0 with every peer (blocks until each has started).
  core::Status Start();
  // The formation window W (after Start).
  SimTime window() const { return window_; }
  // The cluster of spacecraft i (0..clusters()-1) and its sub-window.
  int cluster_of(int i) const { return cluster_of_[static_cast<std::size_t>(i)]; }
  int clusters() const { return static_cast<int>(clusters_.size()); }
  SimTime sub_window(int i) const { return clusters_[static_cast<std::size_t>(cluster_of(i))].sub; }
  // Every spacecraft exchanges at step() (global_window, or a cluster spanning processes) rather
  // than clusters at their sub-windows and the formation at window().
  bool global_schedule() const { return global_; }
  SimTime step() const { return global_ ? step_ : window_; }
  // One line: the window, the clusters of more than one spacecraft with their sub-windows, and the
  // global schedule and its reason when it is on.
  std::string Schedule() const;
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
  struct Coupling {
    std::uint32_t a, b;
    SimTime period;
  };
  struct Cluster {
    std::vector<int> members;  // ids, ascending
    std::vector<int> local;    // those run here
    SimTime sub;
    std::vector<Message> held;  // routed to other clusters, handed over at the window end
  };
  core::Status Plan();  // the clusters, the window and the sub-windows (Start)
  // Routes i's outbox at `at`: messages to a cluster mate are handed over, the others held.
  // `locked`: from a cluster's task (the links and the counts under route_mu_).
  void Route(int i, SimTime at, bool locked);
  void Hand(const Message& m, SimTime at);  // into its inbox, or its process's packet
  // The exchange at the window end `end`: every outbox and held message, every near slot, the
  // peers, then the far slots.
  core::Status EndWindow(SimTime end);
  core::Status Advance(int i, SimTime end);                    // lockstep: local spacecraft i to `end`
  core::Status RunCluster(int c, SimTime begin, SimTime end);  // one cluster's task for a window
  core::Status RunGlobal(SimTime begin, SimTime end);          // the window at step_, on the pool
  core::Status PeerWindow(std::int64_t window, SimTime end);   // split: the exchange, then delivery
  void Deliver(int i);  // real time: move pending messages into i's inbox

  FormationOptions o_;
  std::vector<std::unique_ptr<Spacecraft>> sc_;  // by id; null for a remote spacecraft
  std::vector<int> local_;                       // ids of local spacecraft, ascending
  std::vector<std::string> names_;
  RelativeBoard board_;
  std::unique_ptr<LinkModel> links_;
  std::vector<Coupling> couplings_;
  std::vector<Cluster> clusters_;
  std::vector<int> cluster_of_;  // by id
  std::vector<int> tasks_;       // clusters with a local member
  SimTime window_;
  SimTime step_;         // the global schedule's exchange step
  bool global_ = false;  // this run exchanges every step_ (forced, or a cluster spans processes)
  bool spans_ = false;   // split: some cluster spans processes (here or at a peer)
  std::mutex route_mu_;  // the LinkModel and the exchange counts, routed from cluster tasks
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
