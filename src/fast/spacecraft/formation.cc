#include "fast/spacecraft/formation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <limits>

namespace fast::spacecraft {

const char* ModeName(Mode m) {
  return m == Mode::kLockstep ? "lockstep" : "realtime";
}

// ---- RelativeBoard ----

void RelativeBoard::Add(std::uint32_t id, const integrate::MultibodySystem* sys) {
  auto s = std::make_unique<Slot>();
  s->id = id;
  s->sys = sys;
  s->model = &sys->model();
  slots_.push_back(std::move(s));
}

void RelativeBoard::AddRemote(std::uint32_t id, const dynamics::Model* model) {
  auto s = std::make_unique<Slot>();
  s->id = id;
  s->sys = nullptr;
  s->model = model;
  slots_.push_back(std::move(s));
}

RelativeBoard::Slot* RelativeBoard::Find(std::uint32_t id) const {
  for (const auto& s : slots_)
    if (s->id == id) return s.get();
  return nullptr;
}

core::Result<int> RelativeBoard::ResolveNode(std::uint32_t spacecraft, const std::string& node) const {
  Slot* s = Find(spacecraft);
  if (!s) return core::Error{fmt::format("spacecraft {} is not in the formation", spacecraft)};
  const int k = s->model->FindNode(node);
  if (k < 0) return core::Error{fmt::format("'{}' is not a node of spacecraft {}", node, spacecraft)};
  std::lock_guard lock(s->mu);
  if (std::find(s->nodes.begin(), s->nodes.end(), k) == s->nodes.end()) s->nodes.push_back(k);
  return k;
}

void RelativeBoard::Publish(std::uint32_t id) {
  Slot* s = Find(id);
  if (!s || !s->sys) return;
  std::lock_guard lock(s->mu);
  if (s->nodes.empty()) return;
  const auto& sys = *s->sys;
  if (s->states.size() < static_cast<std::size_t>(sys.model().nodes().size()))
    s->states.resize(static_cast<std::size_t>(sys.model().nodes().size()));
  for (int k : s->nodes) {
    auto& st = s->states[static_cast<std::size_t>(k)];
    st.T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), k);
    st.v_W = dynamics::NodeVelocity(sys.model(), sys.workspace(), sys.state(), k, dynamics::Frame::kInertial);
  }
  s->time = sys.time();
  ++published_;
}

void RelativeBoard::Save(core::StateWriter& w) const {
  w.Tag("BORD", "");
  w.Put<std::uint64_t>(slots_.size());
  for (const auto& s : slots_) {
    std::lock_guard lock(s->mu);
    w.Put(s->id);
    w.Put<std::uint8_t>(s->gone ? 1 : 0);
    w.Put(s->time);
    w.PutVector(s->nodes);
    w.Put<std::uint64_t>(s->states.size());
    for (const auto& st : s->states) {
      w.PutDoubles(st.T_WN.R.data(), 9);
      w.PutDoubles(st.T_WN.p.data(), 3);
      w.PutDoubles(st.v_W.data(), 3);
    }
  }
}

void RelativeBoard::Load(core::StateReader& r) {
  if (!r.Expect("BORD", "")) return;
  if (r.Get<std::uint64_t>() != slots_.size()) {
    r.Fail(
        fmt::format("relative board: another number of spacecraft than the formation's {}", slots_.size()));
    return;
  }
  for (const auto& s : slots_) {
    std::lock_guard lock(s->mu);
    if (r.Get<std::uint32_t>() != s->id) {
      r.Fail(fmt::format("relative board: spacecraft {} out of order", s->id));
      return;
    }
    s->gone = r.Get<std::uint8_t>() != 0;
    r.Get(s->time);
    std::vector<int> nodes;
    r.GetVector(nodes);
    // Split formations add nodes that peers asked for at Start; the order is resolution order.
    if (r.ok() && nodes != s->nodes) {
      r.Fail(fmt::format("relative board: spacecraft {} resolves other nodes than when saved", s->id));
      return;
    }
    const auto n = r.Get<std::uint64_t>();
    if (!r.ok() || n > s->model->nodes().size()) {
      r.Fail(fmt::format("relative board: spacecraft {}: {} node states for {} nodes", s->id, n,
                         s->model->nodes().size()));
      return;
    }
    s->states.resize(static_cast<std::size_t>(n));
    for (auto& st : s->states) {
      r.GetDoubles(st.T_WN.R.data(), 9);
      r.GetDoubles(st.T_WN.p.data(), 3);
      r.GetDoubles(st.v_W.data(), 3);
    }
  }
}

bool RelativeBoard::Query(std::uint32_t spacecraft, int node, core::SimTime t,
                          devices::RemoteNodeState* out) {
  ++queries_;
  Slot* s = Find(spacecraft);
  if (!s) return false;
  std::lock_guard lock(s->mu);
  if (s->gone || s->time.ns < 0 || static_cast<std::size_t>(node) >= s->states.size()) return false;
  const SimTime gap = t - s->time;
  if (std::abs(gap.ns) > max_extrapolation_.ns) return false;
  *out = s->states[static_cast<std::size_t>(node)];
  out->T_WN.p += out->v_W * gap.seconds();
  return true;
}

std::vector<int> RelativeBoard::Resolved(std::uint32_t id) const {
  Slot* s = Find(id);
  if (!s) return {};
  std::lock_guard lock(s->mu);
  return s->nodes;
}

void RelativeBoard::Request(std::uint32_t id, int k) {
  Slot* s = Find(id);
  if (!s || k < 0 || k >= static_cast<int>(s->model->nodes().size())) return;
  std::lock_guard lock(s->mu);
  if (std::find(s->nodes.begin(), s->nodes.end(), k) == s->nodes.end()) s->nodes.push_back(k);
}

bool RelativeBoard::Read(std::uint32_t id, int k, devices::RemoteNodeState* out, SimTime* time) const {
  Slot* s = Find(id);
  if (!s) return false;
  std::lock_guard lock(s->mu);
  if (s->time.ns < 0 || k < 0 || static_cast<std::size_t>(k) >= s->states.size()) return false;
  *out = s->states[static_cast<std::size_t>(k)];
  *time = s->time;
  return true;
}

bool RelativeBoard::Apply(std::uint32_t id, int k, SimTime time, const devices::RemoteNodeState& state) {
  Slot* s = Find(id);
  if (!s || k < 0 || k >= static_cast<int>(s->model->nodes().size())) return false;
  std::lock_guard lock(s->mu);
  if (s->states.size() < s->model->nodes().size()) s->states.resize(s->model->nodes().size());
  s->states[static_cast<std::size_t>(k)] = state;
  s->time = time;
  return true;
}

void RelativeBoard::SetGone(std::uint32_t id) {
  Slot* s = Find(id);
  if (!s) return;
  std::lock_guard lock(s->mu);
  s->gone = true;
}

void WindowPacket::Clear() {
  window = 0;
  end = SimTime{};
  formation_size = 0;
  lookahead = SimTime{};
  local.clear();
  local_names.clear();
  requests.clear();
  messages.clear();
  nodes.clear();
}

// ---- Formation ----

Formation::Formation(FormationOptions o) : o_(o) {}

Formation::~Formation() {
  if (link_ && started_) (void)Finish();
  {
    std::lock_guard lock(mu_);
    quit_ = true;
  }
  cv_.notify_all();
  for (auto& t : pool_) t.join();
}

core::Status Formation::Add(std::unique_ptr<Spacecraft> sc) {
  if (started_) return core::Error{"formation: Add after Start"};
  if (sc->id() != sc_.size())
    return core::Error{
        fmt::format("formation: spacecraft '{}' has id {}, expected {}", sc->name(), sc->id(), sc_.size())};
  board_.Add(sc->id(), &sc->system());
  local_.push_back(static_cast<int>(sc_.size()));
  names_.push_back(sc->name());
  gone_.push_back(0);
  sc_.push_back(std::move(sc));
  return {};
}

core::Status Formation::AddRemote(std::uint32_t id, std::string name, const dynamics::Model& model) {
  if (started_) return core::Error{"formation: AddRemote after Start"};
  if (id != sc_.size())
    return core::Error{
        fmt::format("formation: remote spacecraft '{}' has id {}, expected {}", name, id, sc_.size())};
  board_.AddRemote(id, &model);
  names_.push_back(std::move(name));
  gone_.push_back(0);
  sc_.push_back(nullptr);
  return {};
}

core::Status Formation::Start() {
  if (started_) return core::Error{"formation: Start called twice"};
  if (o_.threads < 1) return core::Error{fmt::format("formation: threads must be >= 1 (got {})", o_.threads)};
  if (!link_ && local_.size() != sc_.size()) {
    for (std::size_t i = 0; i < sc_.size(); ++i)
      if (!sc_[i])
        return core::Error{fmt::format(
            "formation: spacecraft {} '{}' is remote but no peer link is set (SetPeerLink)", i, names_[i])};
  }
  started_ = true;
  for (int i : local_) {
    auto s = sc_[static_cast<std::size_t>(i)]->Start();
    if (!s.ok()) return s;
  }
  // The lookahead: the smallest coupling, a whole number of ticks, at least one.
  SimTime w = o_.max_window;
  for (SimTime c : couplings_) w = std::min(w, c);
  if (links_)
    for (std::size_t a = 0; a < sc_.size(); ++a)
      for (std::size_t b = 0; b < sc_.size(); ++b)
        if (a != b)
          w = std::min(w, links_->MinDelay(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)));
  window_ = core::kTick * std::max<std::int64_t>(1, w.ns / core::kTick.ns);
  pending_.assign(sc_.size(), {});
  has_pending_ = std::vector<std::atomic<bool>>(sc_.size());
  errors_.assign(sc_.size(), core::Status{});
  if (link_) {
    // Every process takes the smallest lookahead any of them allows: the window of one process.
    auto s = StartPeers(&window_);
    if (!s.ok()) return s;
  }
  board_.set_max_extrapolation(window_ + core::kTick);
  for (int i : local_) board_.Publish(static_cast<std::uint32_t>(i));
  if (link_) return PeerExchange(0, SimTime{});
  return {};
}

void Formation::Exchange(int i) {
  Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
  for (Message& m : sc.outbox()) {
    if (m.to >= sc_.size() || m.to == sc.id() || !links_ || !links_->Route(m)) {
      ++xs_.dropped;
      continue;
    }
    Spacecraft* dst = sc_[m.to].get();
    if (!dst) {  // run by a peer: into its packet for this window, unless it is gone
      const int p = owner_[m.to];
      if (p < 0 || peers_[static_cast<std::size_t>(p)].lost) {
        ++xs_.dropped;
        continue;
      }
      ++xs_.routed;
      ++xs_.remote_sent;
      if (m.deliver_true < window_end_) ++xs_.late;
      peers_[static_cast<std::size_t>(p)].out.messages.push_back(m);
      continue;
    }
    ++xs_.routed;
    if (m.deliver_true < window_end_) ++xs_.late;  // due in a window already run: the lookahead was too long
    dst->Receive(m);
  }
  sc.outbox().clear();
  board_.Publish(sc.id());
}

// ---- lockstep ----

void Formation::Work(int worker) {
  (void)worker;
  const int n = static_cast<int>(local_.size());
  for (;;) {
    const int k = next_.fetch_add(1);
    if (k >= n) return;
    const int i = local_[static_cast<std::size_t>(k)];
    Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
    while (sc.next_true_time() < window_end_) {
      auto s = sc.Tick(0);
      if (!s.ok()) {
        errors_[static_cast<std::size_t>(i)] = s;
        break;
      }
    }
  }
}

void Formation::RunWindow(SimTime end) {
  window_end_ = end;
  next_.store(0);
  const int helpers = std::min(o_.threads, static_cast<int>(local_.size())) - 1;
  if (helpers > 0) {
    while (static_cast<int>(pool_.size()) < o_.threads - 1) {
      const int w = static_cast<int>(pool_.size()) + 1;
      pool_.emplace_back([this, w] {
        std::uint64_t seen = 0;
        for (;;) {
          std::unique_lock lock(mu_);
          cv_.wait(lock, [&] { return quit_ || generation_ != seen; });
          if (quit_) return;
          seen = generation_;
          lock.unlock();
          Work(w);
          lock.lock();
          if (--busy_ == 0) done_cv_.notify_one();
        }
      });
    }
    {
      std::lock_guard lock(mu_);
      busy_ = static_cast<int>(pool_.size());
      ++generation_;
    }
    cv_.notify_all();
  }
  Work(0);
  if (helpers > 0) {
    std::unique_lock lock(mu_);
    done_cv_.wait(lock, [&] { return busy_ == 0; });
  }
}

void Formation::Save(core::StateWriter& w) const {
  FAST_CHECK(started_ && !finished_, "Formation::Save outside a run");
  w.Tag("FORM", "");
  w.Put<std::uint64_t>(sc_.size());
  w.Put(now_);
  w.Put(window_);
  w.Put(xs_);
  w.PutVector(gone_);
  std::vector<std::uint8_t> lost;
  for (const auto& p : peers_) lost.push_back(p.lost ? 1 : 0);
  w.PutVector(lost);
  board_.Save(w);
  w.Put<std::uint8_t>(links_ ? 1 : 0);
  if (links_) links_->Save(w);
  for (int i : local_) sc_[static_cast<std::size_t>(i)]->Save(w);
}

void Formation::Load(core::StateReader& r) {
  FAST_CHECK(started_ && !finished_, "Formation::Load outside a run");
  if (!r.Expect("FORM", "")) return;
  if (r.Get<std::uint64_t>() != sc_.size()) {
    r.Fail(fmt::format("formation: saved with another number of spacecraft than {}", sc_.size()));
    return;
  }
  r.Get(now_);
  const auto window = r.Get<SimTime>();
  if (r.ok() && window != window_) {
    r.Fail(fmt::format("formation: saved with a {} ns window, this one's is {} ns", window.ns, window_.ns));
    return;
  }
  r.Get(xs_);
  std::vector<char> gone;
  r.GetVector(gone);
  std::vector<std::uint8_t> lost;
  r.GetVector(lost);
  if (r.ok() && (gone.size() != gone_.size() || lost.size() != peers_.size())) {
    r.Fail("formation: saved with other spacecraft or peer processes");
    return;
  }
  gone_ = gone;
  for (std::size_t p = 0; p < peers_.size(); ++p) peers_[p].lost = lost[p] != 0;
  board_.Load(r);
  if ((r.Get<std::uint8_t>() != 0) != (links_ != nullptr)) {
    r.Fail("formation: saved with other ISC links");
    return;
  }
  if (links_) links_->Load(r);
  for (int i : local_) sc_[static_cast<std::size_t>(i)]->Load(r);
}

core::Status Formation::RunLockstep(SimTime until) {
  if (!started_) return core::Error{"formation: RunLockstep before Start"};
  if (finished_) return core::Error{"formation: RunLockstep after Finish"};
  while (now_ < until) {
    const SimTime end = std::min(until, now_ + window_);
    RunWindow(end);
    for (const auto& e : errors_)
      if (!e.ok()) return e;
    for (int i : local_) Exchange(i);
    ++xs_.windows;
    if (link_) {
      auto s = PeerExchange(xs_.windows, end);
      if (!s.ok()) return s;
    }
    now_ = end;
  }
  return {};
}

// ---- split formations ----

std::string Formation::Who(int p) const {
  const Peer& peer = peers_[static_cast<std::size_t>(p)];
  std::string sc;
  for (std::uint32_t id : peer.spacecraft)
    sc += fmt::format("{}{} '{}'", sc.empty() ? "" : ", ", id, names_[id]);
  return sc.empty() ? fmt::format("process '{}'", peer.name)
                    : fmt::format("process '{}' (spacecraft {})", peer.name, sc);
}

core::Status Formation::SendTo(int p) {
  Peer& peer = peers_[static_cast<std::size_t>(p)];
  auto s = link_->Send(p, peer.out);
  if (!s.ok())
    return core::Error{
        fmt::format("lockstep window {}: sending to {}: {}", peer.out.window, Who(p), s.message())};
  ++xs_.packets_sent;
  if (peer.out.window == WindowPacket::kDone) peer.sent_done = true;
  return {};
}

void Formation::Lose(int p, std::int64_t window, const std::string& reason) {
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
  r.message = fmt::format(
      "lockstep: process '{}' lost at window {} ({}); its spacecraft {} are gone, the "
      "formation runs on without them",
      peer.name, window, reason, sc.empty() ? "(none)" : sc);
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

bool Formation::Await(int p, std::int64_t window, SimTime end, std::int64_t deadline_ns,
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
                                         static_cast<double>(o_.peer_timeout_ns) * 1e-9)};
      } else {
        Lose(p, window,
             fmt::format("sent nothing for {} in {:.1f} s", what,
                         static_cast<double>(o_.peer_timeout_ns) * 1e-9));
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
    ++xs_.packets_received;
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
    if (window == WindowPacket::kDone && in_.window >= 0) continue;  // its last window; we are leaving
    *error = core::Error{fmt::format("lockstep {}: {} sent window {} instead", what, Who(p), in_.window)};
    return false;
  }
}

core::Status Formation::StartPeers(SimTime* lookahead) {
  const int n = link_->peers();
  peers_.assign(static_cast<std::size_t>(n), Peer{});
  for (int p = 0; p < n; ++p) peers_[static_cast<std::size_t>(p)].name = link_->PeerName(p);
  owner_.assign(sc_.size(), -1);
  // Hello: who we are, what we run, what we need of the others.
  WindowPacket hello;
  hello.window = WindowPacket::kHello;
  hello.formation_size = static_cast<std::uint32_t>(sc_.size());
  hello.lookahead = *lookahead;
  for (int i : local_) {
    hello.local.push_back(static_cast<std::uint32_t>(i));
    hello.local_names.push_back(names_[static_cast<std::size_t>(i)]);
  }
  for (std::size_t i = 0; i < sc_.size(); ++i)
    if (!sc_[i])
      for (int k : board_.Resolved(static_cast<std::uint32_t>(i)))
        hello.requests.push_back(NodeRequest{static_cast<std::uint32_t>(i), k});
  for (int p = 0; p < n; ++p) {
    peers_[static_cast<std::size_t>(p)].out = hello;
    auto s = SendTo(p);
    if (!s.ok()) return s;
  }
  const std::int64_t deadline = MonotonicNs() + o_.peer_timeout_ns;
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    core::Status error;
    if (!Await(p, WindowPacket::kHello, SimTime{}, deadline, &error)) return error;
    if (in_.formation_size != sc_.size())
      return core::Error{
          fmt::format("lockstep start: process '{}' has {} spacecraft in its formation, this "
                      "process {}",
                      peer.name, in_.formation_size, sc_.size())};
    if (in_.local.size() != in_.local_names.size())
      return core::Error{fmt::format("lockstep start: process '{}' sent a malformed hello", peer.name)};
    for (std::size_t k = 0; k < in_.local.size(); ++k) {
      const std::uint32_t id = in_.local[k];
      if (id >= sc_.size())
        return core::Error{
            fmt::format("lockstep start: process '{}' runs spacecraft {}, which this formation "
                        "does not have",
                        peer.name, id)};
      if (sc_[id])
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
      if (r.spacecraft >= sc_.size() || !sc_[r.spacecraft]) continue;  // not ours
      const int nodes = static_cast<int>(sc_[r.spacecraft]->system().model().nodes().size());
      if (r.node < 0 || r.node >= nodes)
        return core::Error{
            fmt::format("lockstep start: process '{}' asks for node {} of spacecraft {} '{}', "
                        "which has {} nodes",
                        peer.name, r.node, r.spacecraft, names_[r.spacecraft], nodes)};
      board_.Request(r.spacecraft, r.node);
      peer.wants.push_back(r);
    }
    *lookahead = std::min(*lookahead, in_.lookahead);
  }
  for (std::size_t i = 0; i < sc_.size(); ++i)
    if (!sc_[i] && owner_[i] < 0)
      return core::Error{
          fmt::format("lockstep start: no process runs spacecraft {} '{}' (remote here)", i, names_[i])};
  *lookahead = core::kTick * std::max<std::int64_t>(1, lookahead->ns / core::kTick.ns);
  return {};
}

core::Status Formation::PeerExchange(std::int64_t window, SimTime end) {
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
  const std::int64_t deadline = MonotonicNs() + o_.peer_timeout_ns;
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
      if (m.to < sc_.size() && sc_[m.to] && m.from < owner_.size() && owner_[m.from] == p)
        incoming_.push_back(m);
  }
  // A fixed order (delivery order is already fixed by the inbox's (time, sender, sequence) key).
  std::sort(incoming_.begin(), incoming_.end(), [](const Message& a, const Message& b) {
    return a.from != b.from ? a.from < b.from : a.seq < b.seq;
  });
  for (const Message& m : incoming_) {
    ++xs_.remote_received;
    sc_[m.to]->Receive(m);
  }
  return {};
}

core::Status Formation::Finish() {
  if (!link_ || !started_ || finished_) return {};
  finished_ = true;
  const int n = static_cast<int>(peers_.size());
  core::Status first;
  for (int p = 0; p < n; ++p) {
    Peer& peer = peers_[static_cast<std::size_t>(p)];
    if (peer.sent_done) continue;
    peer.out.Clear();
    peer.out.window = WindowPacket::kDone;
    if (auto s = SendTo(p); !s.ok() && first.ok()) first = s;
  }
  const std::int64_t deadline = MonotonicNs() + o_.peer_timeout_ns;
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

// ---- real time ----

void Formation::Deliver(int i) {
  if (!has_pending_[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) return;
  std::lock_guard lock(post_mu_);
  for (const Message& m : pending_[static_cast<std::size_t>(i)]) sc_[static_cast<std::size_t>(i)]->Receive(m);
  pending_[static_cast<std::size_t>(i)].clear();
  has_pending_[static_cast<std::size_t>(i)].store(false, std::memory_order_release);
}

core::Status Formation::RunRealtime(SimTime until, RealtimeReport* report) {
  if (!started_) return core::Error{"formation: RunRealtime before Start"};
  if (link_) return core::Error{"formation: real time across processes is not supported (lockstep only)"};
  RealtimeReport rep;
  if (o_.lock_memory) rep.setup = LockMemory();
  const int workers = std::max(1, std::min(o_.threads, size()));
  const std::int64_t wall0 = MonotonicNs() + 20000000 - now_.ns;  // 20 ms to get going
  wall_origin_ns_ = wall0;
  std::vector<std::vector<std::int64_t>> lateness(static_cast<std::size_t>(workers));
  std::vector<std::int64_t> overruns(static_cast<std::size_t>(workers), 0), ticks(overruns);
  // Each spacecraft is ticked by one worker only: these need no lock.
  rep.spacecraft_overruns.assign(sc_.size(), 0);
  rep.overrun_episodes.assign(sc_.size(), {});
  std::vector<Overrun> open(sc_.size());  // the episode going on (ticks == 0: none)
  auto close = [&](std::size_t i) {
    Overrun& e = open[i];
    if (e.ticks == 0) return;
    auto& kept = rep.overrun_episodes[i];
    if (kept.size() < RealtimeReport::kOverrunsRecorded) {
      kept.push_back(e);
    } else {
      auto least = std::min_element(kept.begin(), kept.end(), [](const Overrun& a, const Overrun& b) {
        return a.worst_ns < b.worst_ns;
      });
      if (least->worst_ns < e.worst_ns) {
        kept.erase(least);
        kept.push_back(e);
      }
    }
    e = {};
  };
  std::vector<std::string> fifo_msg(static_cast<std::size_t>(workers));
  std::vector<char> fifo_ok(static_cast<std::size_t>(workers), 0);
  const std::int64_t window_ticks = window_.ns / core::kTick.ns;
  auto worker = [&](int w) {
    if (o_.fifo)
      fifo_ok[static_cast<std::size_t>(w)] =
          SetThreadFifo(o_.fifo_priority, &fifo_msg[static_cast<std::size_t>(w)]);
    std::vector<int> mine;
    for (int i = w; i < size(); i += workers) mine.push_back(i);
    auto& late = lateness[static_cast<std::size_t>(w)];
    late.reserve(static_cast<std::size_t>((until - now_).ns / core::kTick.ns + 16) * mine.size());
    const Pacer pacer(o_.spin_ns);
    for (;;) {
      int pick = -1;
      for (int i : mine)
        if (pick < 0 || sc_[static_cast<std::size_t>(i)]->next_true_time() <
                            sc_[static_cast<std::size_t>(pick)]->next_true_time())
          pick = i;
      Spacecraft& sc = *sc_[static_cast<std::size_t>(pick)];
      const SimTime t = sc.next_true_time();
      if (t >= until) return;
      const std::int64_t deadline = wall0 + t.ns;
      late.push_back(pacer.WaitUntil(deadline));
      Deliver(pick);
      auto s = sc.Tick(MonotonicNs());
      if (!s.ok()) {
        errors_[static_cast<std::size_t>(pick)] = s;
        return;
      }
      ++ticks[static_cast<std::size_t>(w)];
      if (!sc.outbox().empty() || sc.next_tick() % window_ticks == 0) {
        std::lock_guard lock(post_mu_);
        for (Message& m : sc.outbox()) {
          if (m.to >= sc_.size() || m.to == sc.id() || !links_ || !links_->Route(m)) {
            ++xs_.dropped;
            continue;
          }
          ++xs_.routed;
          pending_[m.to].push_back(m);
          has_pending_[m.to].store(true, std::memory_order_release);
        }
        sc.outbox().clear();
        board_.Publish(sc.id());
      }
      const std::int64_t over = MonotonicNs() - (wall0 + sc.next_true_time().ns);
      const auto ip = static_cast<std::size_t>(pick);
      if (over > 0) {
        ++overruns[static_cast<std::size_t>(w)];
        ++rep.spacecraft_overruns[ip];
        Overrun& e = open[ip];
        if (e.ticks == 0) e.from = t;
        e.to = t;
        ++e.ticks;
        e.worst_ns = std::max(e.worst_ns, over);
      } else {
        close(ip);
      }
    }
  };
  const std::int64_t start = MonotonicNs();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) threads.emplace_back(worker, w);
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < sc_.size(); ++i) {
    close(i);
    std::sort(rep.overrun_episodes[i].begin(), rep.overrun_episodes[i].end(),
              [](const Overrun& a, const Overrun& b) { return a.from < b.from; });
  }
  rep.wall_s = static_cast<double>(MonotonicNs() - start) * 1e-9;
  std::vector<std::int64_t> all;
  for (auto& l : lateness) all.insert(all.end(), l.begin(), l.end());
  rep.lateness = Summarise(std::move(all));
  for (int w = 0; w < workers; ++w) {
    rep.overruns += overruns[static_cast<std::size_t>(w)];
    rep.ticks += ticks[static_cast<std::size_t>(w)];
  }
  rep.setup.fifo = o_.fifo && std::all_of(fifo_ok.begin(), fifo_ok.end(), [](char c) { return c != 0; });
  for (const auto& m : fifo_msg)
    if (!m.empty()) {
      rep.setup.messages.push_back(m);
      break;
    }
  now_ = until;
  if (report) *report = rep;
  for (const auto& e : errors_)
    if (!e.ok()) return e;
  return {};
}

}  // namespace fast::spacecraft
