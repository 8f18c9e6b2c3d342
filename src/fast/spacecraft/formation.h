// Many spacecraft simulations driven together (DESIGN.md section 2).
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
//
// Lockstep across processes (a split formation): every process builds the whole formation from the
// same scenario but Adds only the spacecraft it runs; the others are AddRemote placeholders (id,
// name, model: enough for relative sensors here to resolve their nodes). A WindowPeerLink (HYDRA:
// hydra_peers.h) carries one WindowPacket to and from every other process at each window boundary:
// the messages the LinkModel (run at the sender) routed to the receiver's spacecraft and the node
// states the receiver's relative sensors asked for. The window is the same lookahead as in one
// process (the smallest over every process's couplings), so a split run gives bit-identical
// results. The protocol, in order:
//   Start:  hello (formation size, the sender's lookahead, which spacecraft it runs and their names,
//           the remote nodes its sensors resolved), then window 0 (the first node states);
//   window k = 1, 2, ...: every process runs its spacecraft to the window end, routes their outboxes,
//           sends each peer its packet for k, waits for every peer's packet for k, applies them (by
//           sender spacecraft id, then sequence) and starts window k + 1;
//   Finish: a last packet (done); each process waits for every live peer's done before leaving, so
//           nobody's last window packet is lost when the links close.
// A peer whose HYDRA link goes away (kill -9, a closed connection, a lapsed lease), that says done
// early, or that sends nothing for peer_timeout_ns is reported (PeerReport) and treated as gone:
// its spacecraft send no more messages, relative sensors on them give no output, the rest run on. A
// packet that HYDRA rejects (CRC, length) or that does not decode ends the run with an error naming
// the peer and the window, rather than waiting for a packet that will never come.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "fast/devices/relative.h"
#include "fast/spacecraft/realtime.h"
#include "fast/spacecraft/spacecraft.h"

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

// Serves relative sensors the node states of other spacecraft, as published at exchanges (only the
// nodes some sensor resolved), extrapolated in position to the time asked for (up to one window).
class RelativeBoard final : public devices::RelativeStateSource {
 public:
  void Add(std::uint32_t id, const integrate::MultibodySystem* sys);
  // A spacecraft run by another process: its node states arrive through Apply.
  void AddRemote(std::uint32_t id, const dynamics::Model* model);
  core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const override;
  bool Query(std::uint32_t spacecraft, int node, core::SimTime t, devices::RemoteNodeState* out) override;
  // Snapshots the requested nodes of one spacecraft at its current state.
  void Publish(std::uint32_t id);
  // Split formations. The nodes of `id` some sensor here resolved, in resolution order.
  std::vector<int> Resolved(std::uint32_t id) const;
  // Adds node k of `id` to those Publish snapshots (a sensor in another process asked for it).
  void Request(std::uint32_t id, int k);
  // The last published state of node k of `id` and its time; false if there is none.
  bool Read(std::uint32_t id, int k, devices::RemoteNodeState* out, SimTime* time) const;
  // Stores a node state received from the process that runs `id` (false: no such node).
  bool Apply(std::uint32_t id, int k, SimTime time, const devices::RemoteNodeState& state);
  // The spacecraft is gone (its process was lost): queries of it fail from now on.
  void SetGone(std::uint32_t id);
  void set_max_extrapolation(SimTime s) { max_extrapolation_ = s; }
  // What every slot last published (local and remote) and which spacecraft are gone; the nodes
  // resolved are the model's and are checked, not restored.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);
  long queries() const { return queries_.load(); }
  long published() const { return published_.load(); }

 private:
  struct Slot {
    std::uint32_t id;
    const integrate::MultibodySystem* sys;  // null for a remote spacecraft
    const dynamics::Model* model;
    bool gone = false;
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
  // Split formations: a peer that sends nothing for this long (wall clock) while it is awaited is
  // reported and treated as gone.
  std::int64_t peer_timeout_ns = 10'000'000'000;
  // Real time
  std::int64_t spin_ns = 200000;  // spin this long before each deadline
  bool lock_memory = true;
  bool fifo = true;
  int fifo_priority = 80;
};

// Overruns (a tick whose work ended after the spacecraft's next tick was due) come in episodes:
// consecutive ticks of one spacecraft that each overran (a stall, then the ticks catching up).
struct Overrun {
  SimTime from, to;           // true times of the episode's first and last tick
  std::int64_t ticks = 0;     // how many ticks overran
  std::int64_t worst_ns = 0;  // the most any of them ended past its next tick's deadline
};

struct RealtimeReport {
  LatenessStats lateness;  // over every wake of every worker
  std::int64_t overruns = 0;
  // Per spacecraft (index as at()): its overruns, and its kOverrunsRecorded worst episodes (by
  // worst_ns; in time order).
  static constexpr std::size_t kOverrunsRecorded = 20;
  std::vector<std::int64_t> spacecraft_overruns;
  std::vector<std::vector<Overrun>> overrun_episodes;
  std::int64_t ticks = 0;
  double wall_s = 0;
  RealtimeSetup setup;
};

struct ExchangeStats {
  std::int64_t windows = 0;
  std::int64_t routed = 0, dropped = 0, late = 0;
  // Split formations: packets to and from peers (hello, window 0, one per window, done), and the
  // messages among them.
  std::int64_t packets_sent = 0, packets_received = 0;
  std::int64_t remote_sent = 0, remote_received = 0;
};

// ---- split formations ----

// A node state in a window packet: what RelativeBoard::Publish took at the end of a window.
struct NodeSnapshot {
  std::uint32_t spacecraft = 0;
  std::int32_t node = 0;
  SimTime time;  // integrator time of the state
  devices::RemoteNodeState state;
};
struct NodeRequest {
  std::uint32_t spacecraft = 0;
  std::int32_t node = 0;
};

// What one process sends another: a hello and window 0 at Start, one packet per window, a done at
// Finish (see the top of this file).
struct WindowPacket {
  static constexpr std::int64_t kHello = -1;
  static constexpr std::int64_t kDone = -2;
  std::int64_t window = 0;  // kHello, kDone, 0 (first node states) or k (after window k)
  SimTime end;              // true time the window ended (both ends must agree)
  // kHello only
  std::uint32_t formation_size = 0;
  SimTime lookahead;                     // the window the sender's couplings allow
  std::vector<std::uint32_t> local;      // spacecraft the sender runs
  std::vector<std::string> local_names;  // their names
  std::vector<NodeRequest> requests;     // nodes of others the sender's sensors resolved
  // windows
  std::vector<Message> messages;    // routed to the receiver's spacecraft, by (from, seq)
  std::vector<NodeSnapshot> nodes;  // the receiver asked for these
  void Clear();                     // keeps capacity
};

// One process's side of the exchange with the other processes of a split formation (the transport;
// the Formation runs the protocol). Peers are numbered 0..peers()-1 in the link's own order. Called
// from the thread that runs the Formation only.
class WindowPeerLink {
 public:
  enum class Outcome { kPacket, kTimeout, kLost, kRejected };
  struct Received {
    Outcome outcome = Outcome::kTimeout;
    std::string why;  // kLost: how it was noticed; kRejected: the reason
  };
  virtual ~WindowPeerLink() = default;
  virtual int peers() const = 0;
  virtual std::string PeerName(int peer) const = 0;  // in reports
  // Sends one packet. An error ends the run (a lost peer is not an error: the packet goes nowhere).
  virtual core::Status Send(int peer, const WindowPacket& p) = 0;
  // Waits up to timeout_ns for the next packet from `peer`; kLost once the peer is known gone;
  // kRejected when a packet from it was rejected or does not decode (it is not retried).
  virtual Received Receive(int peer, WindowPacket& p, std::int64_t timeout_ns) = 0;
  // One line on the transport, for logs ("... 'lockstep-1' over shm ...").
  virtual std::string Describe() const { return {}; }
};

// A peer process lost during a run.
struct PeerReport {
  int peer = -1;
  std::string process;                    // the link's name for it
  std::vector<std::uint32_t> spacecraft;  // now gone
  std::int64_t window = 0;                // the window it was awaited for
  std::string reason;
  std::string message;  // one line naming the process, its spacecraft, the window and the reason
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
  void SetPeerLink(std::unique_ptr<WindowPeerLink> link) { link_ = std::move(link); }
  // A local spacecraft (at() of a remote one is a broken invariant).
  Spacecraft& at(int i) {
    FAST_CHECK(sc_[static_cast<std::size_t>(i)] != nullptr, "Formation::at of a remote spacecraft");
    return *sc_[static_cast<std::size_t>(i)];
  }
  int size() const { return static_cast<int>(sc_.size()); }
  bool is_local(int i) const { return sc_[static_cast<std::size_t>(i)] != nullptr; }
  const std::string& name_of(int i) const { return names_[static_cast<std::size_t>(i)]; }
  // A remote spacecraft whose process was lost.
  bool gone(int i) const { return gone_[static_cast<std::size_t>(i)] != 0; }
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
  // Real time to `until`, paced from now.
  core::Status RunRealtime(SimTime until, RealtimeReport* report);
  const ExchangeStats& exchange_stats() const { return xs_; }
  // Split: says done to every peer and waits (peer_timeout_ns at most) for each live peer's done.
  // The destructor calls it; call it yourself to see its error. Nothing runs after it.
  core::Status Finish();
  // Split: peers lost so far. Each is also passed to the OnPeerLost callback (default: one line on
  // stderr).
  const std::vector<PeerReport>& peer_reports() const { return reports_; }
  void OnPeerLost(std::function<void(const PeerReport&)> f) { on_lost_ = std::move(f); }
  const WindowPeerLink* peer_link() const { return link_.get(); }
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
  void Exchange(int i);  // route i's outbox, publish i's board slot
  void Deliver(int i);   // real time: move pending messages into i's inbox
  void Work(int worker);
  void RunWindow(SimTime end);
  // Split formations
  struct Peer {
    std::string name;
    bool lost = false, sent_done = false, done = false;
    std::vector<std::uint32_t> spacecraft;  // it runs
    std::vector<NodeRequest> wants;         // of ours
    WindowPacket out;
  };
  core::Status StartPeers(SimTime* lookahead);
  core::Status SendTo(int p);
  // Sends every live peer its packet for `window` and applies theirs.
  core::Status PeerExchange(std::int64_t window, SimTime end);
  // Waits for `window` from peer p into in_ (true) or reports why not (false: lost, or *error set).
  bool Await(int p, std::int64_t window, SimTime end, std::int64_t deadline_ns, core::Status* error);
  void Lose(int p, std::int64_t window, const std::string& reason);
  std::string Who(int p) const;  // "process 'x' (spacecraft 1 'sc1', ...)"

  FormationOptions o_;
  std::vector<std::unique_ptr<Spacecraft>> sc_;  // by id; null for a remote spacecraft
  std::vector<int> local_;                       // ids of local spacecraft, ascending
  std::vector<std::string> names_;
  std::vector<char> gone_;
  std::unique_ptr<WindowPeerLink> link_;
  std::vector<Peer> peers_;
  std::vector<int> owner_;  // by spacecraft id: the peer that runs it, -1 here
  WindowPacket in_;
  std::vector<Message> incoming_;
  std::vector<PeerReport> reports_;
  std::function<void(const PeerReport&)> on_lost_;
  bool finished_ = false;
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
