// The exchange at window boundaries of a lockstep formation split over processes (DESIGN.md
// section 2). Every process builds the whole formation from the same scenario but runs only some of
// its spacecraft; the others are placeholders there (Formation::AddRemote). A WindowPeerLink (HYDRA:
// hydra_peers.h) carries one WindowPacket to and from every other process at each window boundary:
// the messages the LinkModel (run at the sender) routed to the receiver's spacecraft and the node
// states the receiver's relative sensors asked for. The window is the same lookahead as in one
// process (the smallest over every process's couplings), so a split run gives bit-identical
// results. With coupling clusters (formation.h) the processes exchange once per formation window
// when every cluster lies within one process, and at the shortest sub-window (the step) otherwise:
// each proposes a step in its hello and all take the smallest, so they agree. The protocol, in
// order:
//   Start:  hello (formation size, the sender's step and formation window, which spacecraft it runs
//           and their names, the remote nodes its sensors resolved), then window 0 (the first node
//           states);
//   window k = 1, 2, ...: every process runs its spacecraft to the window end, routes their outboxes,
//           sends each peer its packet for k, waits for every peer's packet for k, applies them (by
//           sender spacecraft id, then sequence) and starts window k + 1;
//   Finish: a last packet (done); each process waits for every live peer's done before leaving, so
//           nobody's last window packet is lost when the links close.
// A peer whose link goes away (kill -9, a closed connection, a lapsed lease), that says done early,
// or that sends nothing for peer_timeout_ns is reported (PeerReport) and treated as gone: its
// spacecraft send no more messages, relative sensors on them give no output, the rest run on. A
// packet that the link rejects (CRC, length) or that does not decode ends the run with an error
// naming the peer and the window, rather than waiting for a packet that will never come.
//
// WindowExchange is this process's side of the protocol: the table of peers (who runs what, what
// each asked for, its packet being filled, whether it is lost) and the spacecraft gone with them.
// The Formation holds one, posts the messages its spacecraft route to remote ones and calls it at
// each window boundary; node states go to and come from the Formation's RelativeBoard. Called from
// the thread that runs the Formation only.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/devices/relative.h"
#include "fast/spacecraft/relative_board.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::spacecraft {

// What a formation's exchanges counted: those at window ends in one process (messages routed,
// dropped, or due in a window already run) and, split, those with the peers.
struct ExchangeStats {
  std::int64_t windows = 0;
  std::int64_t routed = 0, dropped = 0, late = 0;
  // Split formations: packets to and from peers (hello, window 0, one per window, done), and the
  // messages among them.
  std::int64_t packets_sent = 0, packets_received = 0;
  std::int64_t remote_sent = 0, remote_received = 0;
};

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
  static constexpr std::int64_t kRealtime = -3;  // real time: messages or node states as they happen
  std::int64_t window = 0;                       // kHello, kDone, 0 (first node states) or k (after window k)
  SimTime end;                                   // true time the window ended (both ends must agree)
  // kHello only
  std::uint32_t formation_size = 0;
  SimTime lookahead;    // the exchange step the sender proposes: its window, or its shortest
                        // sub-window when one of its clusters spans processes
  SimTime long_window;  // the formation window the sender's couplings allow (not above lookahead:
                        // taken as lookahead)
  std::vector<std::uint32_t> local;      // spacecraft the sender runs
  std::vector<std::string> local_names;  // their names
  std::vector<NodeRequest> requests;     // nodes of others the sender's sensors resolved
  // windows
  std::vector<Message> messages;    // routed to the receiver's spacecraft, by (from, seq)
  std::vector<NodeSnapshot> nodes;  // the receiver asked for these
  void Clear();                     // keeps capacity
};

// One process's side of the exchange with the other processes of a split formation (the transport;
// WindowExchange runs the protocol). Peers are numbered 0..peers()-1 in the link's own order. Called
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
  std::int64_t window = 0;                // the window it was awaited for (real time: -1)
  std::int64_t true_ns = -1;              // real time: this process's true time when it was noticed
  std::string reason;
  std::string message;  // one line naming the process, its spacecraft, the window and the reason
};

class WindowExchange {
 public:
  // `board` and `stats` are the formation's: node states are read from and applied to the board,
  // packets and remote messages are counted in stats. Both must outlive the exchange.
  WindowExchange(RelativeBoard& board, ExchangeStats& stats, std::int64_t peer_timeout_ns)
      : board_(board), stats_(stats), timeout_ns_(peer_timeout_ns) {}
  WindowExchange(const WindowExchange&) = delete;
  WindowExchange& operator=(const WindowExchange&) = delete;

  // Splits the formation over processes (before Begin). Without a link the formation is whole and
  // only Begin, gone and Save/Load are called.
  void SetLink(std::unique_ptr<WindowPeerLink> link) { link_ = std::move(link); }
  bool split() const { return link_ != nullptr; }
  const WindowPeerLink* link() const { return link_.get(); }
  void OnPeerLost(std::function<void(const PeerReport&)> f) { on_lost_ = std::move(f); }
  const std::vector<PeerReport>& reports() const { return reports_; }

  // The formation, at its Start: by spacecraft id, its name and, for one run here, its number of
  // nodes (-1: run by another process).
  void Begin(std::vector<std::string> names, std::vector<int> local_nodes);
  // Split: the hello with every peer (blocks until each has sent its own): who runs what, the nodes
  // each wants of ours. *step (the exchange step this process proposes) and *window (its formation
  // window) become the smallest any process sends, in whole ticks: every process then exchanges at
  // the same step and freezes the far board at the same window boundaries.
  core::Status Hello(SimTime* step, SimTime* window);
  // Puts a message routed to a remote spacecraft into the packet for its process; false if that
  // process is lost (the message is dropped).
  bool Post(const Message& m);
  // Window `window` ended at `end`: sends every live peer its packet for it (the messages posted,
  // the node states it asked for, as the board has them) and applies theirs: node states to the
  // board, messages to incoming().
  core::Status Window(std::int64_t window, SimTime end);
  // The messages to this process's spacecraft of the last Window, by sender id then sequence.
  const std::vector<Message>& incoming() const { return incoming_; }
  // Says done to every peer and waits (peer_timeout_ns at most) for each live peer's done.
  core::Status Finish();

  // ---- Real time across processes ----
  // No windows: a message routed to a remote spacecraft goes to its process at once (SendMessage,
  // one packet of window kRealtime), node states the peers asked for go out whenever the board
  // publishes them (SendNodes), and one receive thread per peer (above the dynamics' priority when
  // permitted: the paper's ISC application) takes packets off the link as they come: messages to
  // `deliver`, node states to the board. A peer whose link closes is lost (reported, its spacecraft
  // gone); a peer's done ends its thread. `now_ns` gives this process's true time for reports. The
  // sends may come from any thread (serialised here).
  struct RealtimeOptions {
    bool fifo = true;
    int fifo_priority = 85;
  };
  core::Status StartRealtime(std::function<void(const Message&)> deliver,
                             std::function<std::int64_t()> now_ns, RealtimeOptions o);
  // False: the owner process is lost (the message is dropped).
  bool SendMessage(const Message& m);
  // The node states of spacecraft `id` (local) that peers asked for, as the board has them now.
  void SendNodes(std::uint32_t id);
  // Joins the receive threads (before Finish). Messages received and their transport latency
  // (receive time against the sender's send time, both this host's clock) are counted.
  void StopRealtime();
  struct RealtimeCounts {
    std::int64_t messages = 0, nodes = 0;
    std::vector<std::int64_t> message_latency_ns;  // per message received: true arrival - sent_true
  };
  RealtimeCounts realtime_counts() const;

  // A remote spacecraft whose process was lost.
  bool gone(int i) const {
    return static_cast<std::size_t>(i) < gone_.size() && gone_[static_cast<std::size_t>(i)] != 0;
  }
  // Which spacecraft are gone and which peers lost (the formation's checkpoint); Load is false,
  // with r failed, when they do not fit this formation.
  void Save(core::StateWriter& w) const;
  bool Load(core::StateReader& r);

 private:
  struct Peer {
    std::string name;
    bool lost = false, sent_done = false, done = false;
    std::vector<std::uint32_t> spacecraft;  // it runs
    std::vector<NodeRequest> wants;         // of ours
    WindowPacket out;
  };
  bool local(std::size_t id) const { return local_nodes_[id] >= 0; }
  core::Status SendTo(int p);
  // Waits for `window` from peer p into in_ (true) or reports why not (false: lost, or *error set).
  bool Await(int p, std::int64_t window, SimTime end, std::int64_t deadline_ns, core::Status* error);
  void Lose(int p, std::int64_t window, const std::string& reason);
  std::string Who(int p) const;  // "process 'x' (spacecraft 1 'sc1', ...)"

  RelativeBoard& board_;
  ExchangeStats& stats_;
  std::int64_t timeout_ns_;
  std::unique_ptr<WindowPeerLink> link_;
  std::vector<std::string> names_;  // by spacecraft id
  std::vector<int> local_nodes_;    // by spacecraft id: its nodes if run here, -1 if not
  std::vector<char> gone_;          // by spacecraft id
  std::vector<Peer> peers_;
  std::vector<int> owner_;  // by spacecraft id: the peer that runs it, -1 here
  WindowPacket in_;
  std::vector<Message> incoming_;
  std::vector<PeerReport> reports_;
  std::function<void(const PeerReport&)> on_lost_;
  // Real time
  void Receiver(int p);
  std::function<void(const Message&)> deliver_;
  std::function<std::int64_t()> now_ns_;
  RealtimeOptions rt_;
  std::vector<std::thread> receivers_;
  std::atomic<bool> rt_stop_{false};
  mutable std::mutex rt_mu_;  // peers_' lost/done, gone_, reports_, the link's sends, counts
  WindowPacket rt_out_;
  RealtimeCounts rt_counts_;
};

}  // namespace fast::spacecraft
