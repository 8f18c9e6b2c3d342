#include "fast/spacecraft/window_exchange.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "fast/spacecraft/realtime.h"

namespace fast::spacecraft {

void WindowPacket::Clear() {
  window = 0;
  end = SimTime{};
  formation_size = 0;
  lookahead = SimTime{};
  long_window = SimTime{};
  local.clear();
  local_names.clear();
  requests.clear();
  messages.clear();
  nodes.clear();
}

void WindowExchange::Begin(std::vector<std::string> names, std::vector<int> local_nodes) {
  names_ = std::move(names);
  local_nodes_ = std::move(local_nodes);
  gone_.assign(names_.size(), 0);
}

std::string WindowExchange::Who(int p) const {
  const Peer& peer = peers_[static_cast<std::size_t>(p)];
  std::string sc;
  for (std::uint32_t id : peer.spacecraft)
    sc += fmt::format("{}{} '{}'", sc.empty() ? "" : ", ", id, names_[id]);
  return sc.empty() ? fmt::format("process '{}'", peer.name)
                    : fmt::format("process '{}' (spacecraft {})", peer.name, sc);
}

core::Status WindowExchange::SendTo(int p) {
  Peer& peer = peers_[static_cast<std::size_t>(p)];
  auto s = link_->Send(p, peer.out);
  if (!s.ok())
    return core::Error{
        fmt::format("lockstep window {}: sending to {}: {}", peer.out.window, Who(p), s.message())};
  ++stats_.packets_sent;
  if (peer.out.window == WindowPacket::kDone) peer.sent_done = true;
  return {};
}

void WindowExchange::Lose(int p, std::int64_t window, const std::string& reason) {
  Peer& peer = peers_[static_cast<std::size_t>(p)];
  if (peer.lost) return;
  peer.lost = true;
  PeerReport r;
  r.peer = p;
  r.process = peer.name;
  r.spacecraft = peer.spacecraft;
  r.window = window;
  r.reason = reason;
  std::string sc;
  for (std::uint32_t id : peer.spacecraft) {
    gone_[id] = 1;
    board_.SetGone(id);
    sc += fmt::format("{}{} '{}'", sc.empty() ? "" : ", ", id, names_[id]);
  }
  if (now_ns_) {
    r.true_ns = now_ns_();
    r.message = fmt::format(
        "real time: process '{}' lost at {:.3f} s ({}); its spacecraft {} are gone, the formation runs on "
        "without them",
        peer.name, static_cast<double>(r.true_ns) * 1e-9, reason, sc.empty() ? "(none)" : sc);
  } else {
    r.message = fmt::format(
        "lockstep: process '{}' lost at window {} ({}); its spacecraft {} are gone, the "
        "formation runs on without them",
        peer.name, window, reason, sc.empty() ? "(none)" : sc);
  }
  // Tell it we have stopped listening (a hung peer that wakes up then leaves instead of waiting).
  if (!peer.sent_done) {
    peer.out.Clear();
    peer.out.window = WindowPacket::kDone;
    (void)SendTo(p);
  }
  reports_.push_back(r);
  if (on_lost_)
    on_lost_(reports_.back());
  else
    std::fprintf(stderr, "%s\n", r.message.c_str());
}

bool WindowExchange::Await(int p, std::int64_t window, SimTime end, std::int64_t deadline_ns,
                           core::Status* error) {
  const std::string what = window == WindowPacket::kHello  ? std::string("the hello")
                           : window == WindowPacket::kDone ? std::string("done")
                                                           : fmt::format("window {}", window);
  for (;;) {
    // Look at least once, however late: its packet may be waiting while another peer was awaited.
    const auto got = link_->Receive(p, in_, std::max<std::int64_t>(0, deadline_ns - MonotonicNs()));
    if (got.outcome == WindowPeerLink::Outcome::kTimeout && MonotonicNs() >= deadline_ns) {
      if (window == WindowPacket::kHello) {
        *error = core::Error{fmt::format("lockstep start: no hello from {} in {:.1f} s", Who(p),
                                         static_cast<double>(timeout_ns_) * 1e-9)};
      } else {
        Lose(p, window,
             fmt::format("sent nothing for {} in {:.1f} s", what, static_cast<double>(timeout_ns_) * 1e-9));
      }
      return false;
    }
    switch (got.outcome) {
      case WindowPeerLink::Outcome::kTimeout:
        continue;
      case WindowPeerLink::Outcome::kLost:
        if (window == WindowPacket::kHello)
          *error = core::Error{fmt::format("lockstep start: {} was lost ({})", Who(p), got.why)};
        else if (window == WindowPacket::kDone)
          peers_[static_cast<std::size_t>(p)].lost = true;  // it had our done and left: not news
        else
          Lose(p, window, got.why);
        return false;
      case WindowPeerLink::Outcome::kRejected:
        *error = core::Error{
            fmt::format("lockstep {}: the packet from {} was rejected ({})", what, Who(p), got.why)};
        return false;
      case WindowPeerLink::Outcome::kPacket:
        break;
    }
    ++stats_.packets_received;
    if (in_.window == window) {
      if (window >= 0 && in_.end != end) {
        *error =
            core::Error{fmt::format("lockstep window {}: {} ended it at {} ns, this process at {} ns: the "
                                    "processes run different scenarios or durations",
                                    window, Who(p), in_.end.ns, end.ns)};
        return false;
      }
      return true;
    }
    if (in_.window == WindowPacket::kDone) {
      Peer& peer = peers_[static_cast<std::size_t>(p)];
      peer.done = true;
      if (window == WindowPacket::kHello) {
        *error = core::Error{fmt::format("lockstep start: {} left before the start", Who(p))};
        return false;
      }
      Lose(p, window, "it finished or stopped its run");
      return false;
    }
    // Its last window, or real-time traffic still in flight: we are leaving.
    if (window == WindowPacket::kDone && (in_.window >= 0 || in_.window == WindowPacket::kRealtime)) continue;
    *error = core::Error{fmt::format("lockstep {}: {} sent window {} instead", what, Who(p), in_.window)};
    return false;
  }
}

core::Status WindowExchange::Hello(SimTime* step, SimTime* window) {
  const int n = link_->peers();
  const std::size_t size = names_.size();
  peers_.assign(static_cast<std::size_t>(n), Peer{});
  for (int p = 0; p < n; ++p) peers_[static_cast<std::size_t>(p)].name = link_->PeerName(p);
  owner_.assign(size, -1);
  // Hello: who we are, what we run, what we need of the others.
  WindowPacket hello;
  hello.window = WindowPacket::kHello;
  hello.formation_size = static_cast<std::uint32_t>(size);
  hello.lookahead = *step;
  hello.long_window = *window;
  for (std::size_t i = 0; i < size; ++i)
    if (local(i)) {
      hello.local.push_back(static_cast<std::uint32_t>(i));
      hello.local_names.push_back(names_[i]);
    }
  for (std::size_t i = 0; i < size; ++i)
    if (!local(i))
      for (int k : board_.Resolved(static_cast<std::uint32_t>(i)))
        hello.requests.push_back(NodeRequest{static_cast<std::uint32_t>(i), k});
  for (int p = 0; p < n; ++p) {
    peers_[static_cast<std::size_t>(p)].out = hello;
    auto s = SendTo(p);
    if (!s.ok()) return s;
  }
  const std::int64_t deadline = MonotonicNs() + timeout_ns_;
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    core::Status error;
    if (!Await(p, WindowPacket::kHello, SimTime{}, deadline, &error)) return error;
    if (in_.formation_size != size)
      return core::Error{
          fmt::format("lockstep start: process '{}' has {} spacecraft in its formation, this "
                      "process {}",
                      peer.name, in_.formation_size, size)};
    if (in_.local.size() != in_.local_names.size())
      return core::Error{fmt::format("lockstep start: process '{}' sent a malformed hello", peer.name)};
    for (std::size_t k = 0; k < in_.local.size(); ++k) {
      const std::uint32_t id = in_.local[k];
      if (id >= size)
        return core::Error{
            fmt::format("lockstep start: process '{}' runs spacecraft {}, which this formation "
                        "does not have",
                        peer.name, id)};
      if (local(id))
        return core::Error{
            fmt::format("lockstep start: spacecraft {} '{}' is run both here and by process '{}'", id,
                        names_[id], peer.name)};
      if (owner_[id] >= 0)
        return core::Error{
            fmt::format("lockstep start: spacecraft {} '{}' is run by both process '{}' and "
                        "process '{}'",
                        id, names_[id], peers_[static_cast<std::size_t>(owner_[id])].name, peer.name)};
      if (in_.local_names[k] != names_[id])
        return core::Error{fmt::format("lockstep start: spacecraft {} is '{}' here but '{}' in process '{}'",
                                       id, names_[id], in_.local_names[k], peer.name)};
      owner_[id] = p;
      peer.spacecraft.push_back(id);
    }
    for (const NodeRequest& r : in_.requests) {
      if (r.spacecraft >= size || !local(r.spacecraft)) continue;  // not ours
      const int nodes = local_nodes_[r.spacecraft];
      if (r.node < 0 || r.node >= nodes)
        return core::Error{
            fmt::format("lockstep start: process '{}' asks for node {} of spacecraft {} '{}', "
                        "which has {} nodes",
                        peer.name, r.node, r.spacecraft, names_[r.spacecraft], nodes)};
      board_.Request(r.spacecraft, r.node);
      peer.wants.push_back(r);
    }
    *step = std::min(*step, in_.lookahead);
    *window = std::min(*window, std::max(in_.lookahead, in_.long_window));
  }
  for (std::size_t i = 0; i < size; ++i)
    if (!local(i) && owner_[i] < 0)
      return core::Error{
          fmt::format("lockstep start: no process runs spacecraft {} '{}' (remote here)", i, names_[i])};
  for (SimTime* t : {step, window}) *t = core::kTick * std::max<std::int64_t>(1, t->ns / core::kTick.ns);
  return {};
}

bool WindowExchange::Post(const Message& m) {
  const int p = owner_[m.to];
  if (p < 0 || peers_[static_cast<std::size_t>(p)].lost) return false;
  peers_[static_cast<std::size_t>(p)].out.messages.push_back(m);
  return true;
}

core::Status WindowExchange::Window(std::int64_t window, SimTime end) {
  const int n = static_cast<int>(peers_.size());
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.lost) continue;
    peer.out.window = window;
    peer.out.end = end;
    peer.out.nodes.clear();
    for (const NodeRequest& r : peer.wants) {
      NodeSnapshot ns;
      ns.spacecraft = r.spacecraft;
      ns.node = r.node;
      if (board_.Read(r.spacecraft, r.node, &ns.state, &ns.time)) peer.out.nodes.push_back(ns);
    }
    auto s = SendTo(p);
    peer.out.messages.clear();
    if (!s.ok()) return s;
  }
  const std::int64_t deadline = MonotonicNs() + timeout_ns_;
  incoming_.clear();
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.lost) continue;
    core::Status error;
    if (!Await(p, window, end, deadline, &error)) {
      if (!error.ok()) return error;
      continue;  // lost: reported
    }
    for (const NodeSnapshot& ns : in_.nodes)
      if (ns.spacecraft < owner_.size() && owner_[ns.spacecraft] == p)
        board_.Apply(ns.spacecraft, ns.node, ns.time, ns.state);
    for (const Message& m : in_.messages)
      if (m.to < names_.size() && local(m.to) && m.from < owner_.size() && owner_[m.from] == p)
        incoming_.push_back(m);
  }
  // A fixed order (delivery order is already fixed by the inbox's (time, sender, sequence) key).
  std::sort(incoming_.begin(), incoming_.end(), [](const Message& a, const Message& b) {
    return a.from != b.from ? a.from < b.from : a.seq < b.seq;
  });
  return {};
}

core::Status WindowExchange::Finish() {
  const int n = static_cast<int>(peers_.size());
  core::Status first;
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.sent_done) continue;
    peer.out.Clear();
    peer.out.window = WindowPacket::kDone;
    if (auto s = SendTo(p); !s.ok() && first.ok()) first = s;
  }
  const std::int64_t deadline = MonotonicNs() + timeout_ns_;
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.lost || peer.done) continue;
    core::Status error;
    if (Await(p, WindowPacket::kDone, SimTime{}, deadline, &error)) {
      peer.done = true;
      peer.lost = true;  // nothing more from it
    } else if (!error.ok() && first.ok()) {
      first = error;
    }
  }
  return first;
}

void WindowExchange::Save(core::StateWriter& w) const {
  w.PutVector(gone_);
  std::vector<std::uint8_t> lost;
  for (const auto& p : peers_) lost.push_back(p.lost ? 1 : 0);
  w.PutVector(lost);
}

bool WindowExchange::Load(core::StateReader& r) {
  std::vector<char> gone;
  r.GetVector(gone);
  std::vector<std::uint8_t> lost;
  r.GetVector(lost);
  if (gone.size() != gone_.size() || lost.size() != peers_.size()) {
    if (r.ok()) r.Fail("formation: saved with other spacecraft or peer processes");
    return false;
  }
  gone_ = gone;
  for (std::size_t p = 0; p < peers_.size(); ++p) peers_[p].lost = lost[p] != 0;
  return true;
}

// ---- Real time across processes ----

core::Status WindowExchange::StartRealtime(std::function<void(const Message&)> deliver,
                                           std::function<std::int64_t()> now_ns, RealtimeOptions o) {
  if (!link_) return {};
  deliver_ = std::move(deliver);
  now_ns_ = std::move(now_ns);
  rt_ = o;
  rt_stop_ = false;
  const int n = static_cast<int>(peers_.size());
  for (int p = 0; p < n; ++p)
    if (!peers_[static_cast<std::size_t>(p)].lost) receivers_.emplace_back([this, p] { Receiver(p); });
  return {};
}

void WindowExchange::Receiver(int p) {
  if (rt_.fifo) {
    std::string why;
    (void)SetThreadFifo(rt_.fifo_priority, &why);  // the pacer's report says whether FIFO was granted
  }
  WindowPacket in;
  while (!rt_stop_.load()) {
    const auto got = link_->Receive(p, in, 20'000'000);
    if (got.outcome == WindowPeerLink::Outcome::kTimeout) continue;
    std::lock_guard lock(rt_mu_);
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (got.outcome == WindowPeerLink::Outcome::kLost) {
      Lose(p, -1, got.why);
      return;
    }
    if (got.outcome == WindowPeerLink::Outcome::kRejected) {
      Lose(p, -1, "a packet was rejected: " + got.why);
      return;
    }
    ++stats_.packets_received;
    if (in.window == WindowPacket::kDone) {
      // It has finished its run (or was stopped): its spacecraft send nothing more.
      peer.done = true;
      peer.lost = true;
      for (std::uint32_t id : peer.spacecraft) board_.SetGone(id);
      return;
    }
    if (in.window != WindowPacket::kRealtime) continue;  // window 0 of its start: nothing new
    const std::int64_t now = now_ns_ ? now_ns_() : 0;
    for (const NodeSnapshot& ns : in.nodes)
      if (ns.spacecraft < owner_.size() && owner_[ns.spacecraft] == p) {
        board_.Apply(ns.spacecraft, ns.node, ns.time, ns.state);
        ++rt_counts_.nodes;
      }
    for (const Message& m : in.messages)
      if (m.to < names_.size() && local(m.to) && m.from < owner_.size() && owner_[m.from] == p) {
        ++stats_.remote_received;
        ++rt_counts_.messages;
        if (rt_counts_.message_latency_ns.size() < (1u << 20))
          rt_counts_.message_latency_ns.push_back(now - m.sent_true.ns);
        deliver_(m);
      }
  }
}

bool WindowExchange::SendMessage(const Message& m) {
  std::lock_guard lock(rt_mu_);
  const int p = owner_[m.to];
  if (p < 0 || peers_[static_cast<std::size_t>(p)].lost) return false;
  rt_out_.Clear();
  rt_out_.window = WindowPacket::kRealtime;
  rt_out_.end = m.sent_true;
  rt_out_.messages.push_back(m);
  if (auto s = link_->Send(p, rt_out_); !s.ok()) {
    Lose(p, -1, "sending: " + s.message());
    return false;
  }
  ++stats_.packets_sent;
  ++stats_.remote_sent;
  return true;
}

void WindowExchange::SendNodes(std::uint32_t id) {
  if (!link_) return;
  std::lock_guard lock(rt_mu_);
  const int n = static_cast<int>(peers_.size());
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.lost) continue;
    rt_out_.Clear();
    rt_out_.window = WindowPacket::kRealtime;
    for (const NodeRequest& r : peer.wants) {
      if (r.spacecraft != id) continue;
      NodeSnapshot ns;
      ns.spacecraft = r.spacecraft;
      ns.node = r.node;
      if (board_.Read(r.spacecraft, r.node, &ns.state, &ns.time)) rt_out_.nodes.push_back(ns);
    }
    if (rt_out_.nodes.empty()) continue;
    rt_out_.end = rt_out_.nodes.front().time;
    if (auto s = link_->Send(p, rt_out_); !s.ok()) {
      Lose(p, -1, "sending: " + s.message());
      continue;
    }
    ++stats_.packets_sent;
  }
}

void WindowExchange::StopRealtime() {
  rt_stop_ = true;
  for (auto& t : receivers_) t.join();
  receivers_.clear();
}

WindowExchange::RealtimeCounts WindowExchange::realtime_counts() const {
  std::lock_guard lock(rt_mu_);
  return rt_counts_;
}

}  // namespace fast::spacecraft
