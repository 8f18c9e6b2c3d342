#include "fast/spacecraft/formation.h"

#include <fmt/format.h>

#include <algorithm>
#include <climits>
#include <numeric>
#include <thread>

namespace fast::spacecraft {

const char* ModeName(Mode m) {
  return m == Mode::kLockstep ? "lockstep" : "realtime";
}

Formation::Formation(FormationOptions o) : o_(o) {}

Formation::~Formation() {
  if (exchange_.split() && started_) (void)Finish();
}

core::Status Formation::Add(std::unique_ptr<Spacecraft> sc) {
  if (started_) return core::Error{"formation: Add after Start"};
  if (sc->id() != sc_.size())
    return core::Error{
        fmt::format("formation: spacecraft '{}' has id {}, expected {}", sc->name(), sc->id(), sc_.size())};
  board_.Add(sc->id(), &sc->system());
  local_.push_back(static_cast<int>(sc_.size()));
  names_.push_back(sc->name());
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
  sc_.push_back(nullptr);
  return {};
}

core::Status Formation::Start() {
  if (started_) return core::Error{"formation: Start called twice"};
  if (o_.threads < 1) return core::Error{fmt::format("formation: threads must be >= 1 (got {})", o_.threads)};
  if (!exchange_.split() && local_.size() != sc_.size()) {
    for (std::size_t i = 0; i < sc_.size(); ++i)
      if (!sc_[i])
        return core::Error{fmt::format(
            "formation: spacecraft {} '{}' is remote but no peer link is set (SetPeerLink)", i, names_[i])};
  }
  started_ = true;
  std::vector<int> local_nodes(sc_.size(), -1);
  for (int i : local_)
    local_nodes[static_cast<std::size_t>(i)] =
        static_cast<int>(sc_[static_cast<std::size_t>(i)]->system().model().nodes().size());
  exchange_.Begin(names_, std::move(local_nodes));
  for (int i : local_) {
    auto s = sc_[static_cast<std::size_t>(i)]->Start();
    if (!s.ok()) return s;
  }
  pending_.assign(sc_.size(), {});
  has_pending_ = std::vector<std::atomic<bool>>(sc_.size());
  auto planned = Plan();
  if (!planned.ok()) return planned;
  for (int i : local_) board_.Publish(static_cast<std::uint32_t>(i));
  if (exchange_.split()) {
    auto s = PeerWindow(0, SimTime{});
    if (!s.ok()) return s;
  }
  board_.FreezeAll();
  return {};
}

core::Status Formation::Plan() {
  const std::size_t n = sc_.size();
  const auto ticks = [](SimTime p) { return std::max<std::int64_t>(1, p.ns / core::kTick.ns); };
  std::vector<Coupling> all;
  for (const Coupling& c : couplings_) {
    if (c.a >= n || c.b >= n)
      return core::Error{
          fmt::format("formation: a coupling of spacecraft {} and {} (the formation has {})", c.a, c.b, n)};
    if (c.a != c.b) all.push_back(c);
  }
  if (links_)
    for (std::uint32_t a = 0; a < n; ++a)
      for (std::uint32_t b = 0; b < n; ++b)
        if (a != b) all.push_back({a, b, links_->MinDelay(a, b)});
  // The clusters: components of the couplings below cluster_below (union-find, roots the smallest).
  std::vector<std::size_t> root(n);
  for (std::size_t i = 0; i < n; ++i) root[i] = i;
  const auto find = [&root](std::size_t i) {
    while (root[i] != i) i = root[i] = root[root[i]];
    return i;
  };
  for (const Coupling& c : all)
    if (c.period < o_.cluster_below) {
      const std::size_t x = find(c.a), y = find(c.b);
      root[std::max(x, y)] = std::min(x, y);
    }
  clusters_.clear();
  cluster_of_.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = find(i);
    if (cluster_of_[r] < 0) {
      cluster_of_[r] = static_cast<int>(clusters_.size());
      clusters_.emplace_back();
    }
    cluster_of_[i] = cluster_of_[r];
    Cluster& cl = clusters_[static_cast<std::size_t>(cluster_of_[i])];
    cl.members.push_back(static_cast<int>(i));
    if (sc_[i]) cl.local.push_back(static_cast<int>(i));
  }
  // The window: the smallest coupling between clusters; the sub-windows: the smallest within each.
  std::int64_t w = ticks(o_.max_window);
  std::vector<std::int64_t> sub(clusters_.size(), INT64_MAX);
  for (const Coupling& c : all) {
    const int x = cluster_of_[c.a], y = cluster_of_[c.b];
    if (x != y)
      w = std::min(w, ticks(c.period));
    else
      sub[static_cast<std::size_t>(x)] = std::min(sub[static_cast<std::size_t>(x)], ticks(c.period));
  }
  std::int64_t step = w;
  if (exchange_.split()) {
    for (const Cluster& cl : clusters_)
      if (!cl.local.empty() && cl.local.size() < cl.members.size()) spans_ = true;
    // A cluster across processes: this process proposes the global schedule. Every process takes
    // the smallest step and window any of them sends, so all exchange at the same boundaries.
    std::int64_t shortest = w;
    for (std::int64_t l : sub) shortest = std::min(shortest, l);
    SimTime st = core::kTick * (spans_ ? shortest : w), win = core::kTick * w;
    auto s = exchange_.Hello(&st, &win);
    if (!s.ok()) return s;
    w = win.ns / core::kTick.ns;
    step = std::min(w, st.ns / core::kTick.ns);
  }
  // Each sub-window divides the window, and the global step divides every sub-window.
  window_ = core::kTick * w;
  std::int64_t g = o_.global_window ? 0 : step;
  for (std::size_t c = 0; c < clusters_.size(); ++c) {
    std::int64_t l = std::min(w, sub[c]);
    while (w % l != 0) --l;
    clusters_[c].sub = core::kTick * l;
    g = std::gcd(g, l);
  }
  step_ = core::kTick * g;
  global_ = o_.global_window || step < w;
  tasks_.clear();
  std::vector<SimTime> subs(n);
  for (std::size_t c = 0; c < clusters_.size(); ++c) {
    if (!clusters_[c].local.empty()) tasks_.push_back(static_cast<int>(c));
    for (int i : clusters_[c].members) subs[static_cast<std::size_t>(i)] = clusters_[c].sub;
  }
  board_.SetClusters(cluster_of_, subs, window_);
  return {};
}

std::string Formation::Schedule() const {
  const auto ms = [](SimTime t) { return fmt::format("{:g} ms", static_cast<double>(t.ns) * 1e-6); };
  std::string out = "lockstep window " + ms(window_);
  for (const Cluster& cl : clusters_) {
    if (cl.members.size() < 2) continue;
    std::string names;
    for (int i : cl.members) names += (names.empty() ? "" : ", ") + names_[static_cast<std::size_t>(i)];
    out += fmt::format("; cluster {{{}}}: {} sub-windows", names, ms(cl.sub));
  }
  if (global_)
    out += fmt::format("; every spacecraft exchanges every {} ({})", ms(step_),
                       o_.global_window ? "global_window" : "a cluster spans processes");
  return out;
}

void Formation::Hand(const Message& m, SimTime at) {
  Spacecraft* dst = sc_[m.to].get();
  if (!dst) {  // run by a peer: into its packet for this exchange, unless it is gone
    if (!exchange_.Post(m)) {
      ++xs_.dropped;
      return;
    }
    ++xs_.remote_sent;
  }
  ++xs_.routed;
  if (m.deliver_true < at) ++xs_.late;  // due in a window already run: the lookahead was too long
  if (dst) dst->Receive(m);
}

void Formation::Route(int i, SimTime at, bool locked) {
  Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
  if (sc.outbox().empty()) return;
  std::unique_lock lock(route_mu_, std::defer_lock);
  if (locked) lock.lock();
  Cluster& cl = clusters_[static_cast<std::size_t>(cluster_of(i))];
  for (Message& m : sc.outbox()) {
    if (m.to >= sc_.size() || m.to == sc.id() || !links_ || !links_->Route(m)) {
      ++xs_.dropped;
      continue;
    }
    if (cluster_of_[m.to] == cluster_of(i))
      Hand(m, at);
    else
      cl.held.push_back(m);
  }
  sc.outbox().clear();
}

// ---- lockstep ----

core::Status Formation::Advance(int i, SimTime end) {
  Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
  while (sc.next_true_time() < end) {
    auto s = sc.Tick(0);
    if (!s.ok()) return s;
  }
  return {};
}

core::Status Formation::RunCluster(int c, SimTime begin, SimTime end) {
  Cluster& cl = clusters_[static_cast<std::size_t>(c)];
  for (SimTime t = begin; t < end;) {
    const SimTime next = std::min(end, t + cl.sub);
    for (int i : cl.local) {
      auto s = Advance(i, next);
      if (!s.ok()) return s;
    }
    if (next < end) {  // the window end is the formation's exchange
      for (int i : cl.local) Route(i, next, true);
      for (int i : cl.local) board_.Publish(static_cast<std::uint32_t>(i));
    }
    t = next;
  }
  return {};
}

core::Status Formation::RunGlobal(SimTime begin, SimTime end) {
  for (SimTime t = begin; t < end;) {
    const SimTime next = std::min(end, t + step_);
    auto s = pool_.Run(static_cast<int>(local_.size()),
                       [this, next](int k) { return Advance(local_[static_cast<std::size_t>(k)], next); });
    if (!s.ok()) return s;
    if (next < end) {
      // The clusters whose sub-window ends here exchange, as their tasks would.
      const auto due = [&](int i) { return (next - begin).ns % sub_window(i).ns == 0; };
      for (int i : local_)
        if (due(i)) Route(i, next, false);
      for (int i : local_)
        if (due(i)) board_.Publish(static_cast<std::uint32_t>(i));
      ++xs_.windows;
      if (exchange_.split()) {
        s = PeerWindow(xs_.windows, next);
        if (!s.ok()) return s;
      }
    }
    t = next;
  }
  return {};
}

core::Status Formation::EndWindow(SimTime end) {
  for (int i : local_) Route(i, end, false);
  for (Cluster& cl : clusters_) {
    for (const Message& m : cl.held) Hand(m, end);
    cl.held.clear();
  }
  for (int i : local_) board_.Publish(static_cast<std::uint32_t>(i));
  ++xs_.windows;
  if (exchange_.split()) {
    auto s = PeerWindow(xs_.windows, end);
    if (!s.ok()) return s;
  }
  board_.FreezeAll();
  return {};
}

core::Status Formation::RunLockstep(SimTime until) {
  if (!started_) return core::Error{"formation: RunLockstep before Start"};
  if (finished_) return core::Error{"formation: RunLockstep after Finish"};
  for (int i : local_)
    if (sc_[static_cast<std::size_t>(i)]->host_timeline() != nullptr)
      return core::Error{fmt::format("spacecraft '{}': a clock on its host runs only in real time",
                                     names_[static_cast<std::size_t>(i)]),
                         "clock.source"};
  while (now_ < until) {
    const SimTime begin = now_, end = std::min(until, now_ + window_);
    // Every cluster through the window, in any order on any thread: each touches only its members'
    // state (and reads the board's far versions, frozen before the window, and its own near ones).
    auto s = global_ ? RunGlobal(begin, end)
                     : pool_.Run(static_cast<int>(tasks_.size()), [this, begin, end](int k) {
                         return RunCluster(tasks_[static_cast<std::size_t>(k)], begin, end);
                       });
    if (!s.ok()) return s;
    s = EndWindow(end);
    if (!s.ok()) return s;
    now_ = end;
  }
  return {};
}

core::Status Formation::PeerWindow(std::int64_t window, SimTime end) {
  auto s = exchange_.Window(window, end);
  if (!s.ok()) return s;
  for (const Message& m : exchange_.incoming()) {
    ++xs_.remote_received;
    sc_[m.to]->Receive(m);
  }
  return {};
}

core::Status Formation::Finish() {
  if (!exchange_.split() || !started_ || finished_) return {};
  finished_ = true;
  return exchange_.Finish();
}

void Formation::Save(core::StateWriter& w) const {
  FAST_CHECK(started_ && !finished_, "Formation::Save outside a run");
  w.Tag("FORM", "");
  w.Put<std::uint64_t>(sc_.size());
  w.Put(now_);
  w.Put(window_);
  w.Put(xs_);
  exchange_.Save(w);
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
  if (!exchange_.Load(r)) return;
  board_.Load(r);
  if ((r.Get<std::uint8_t>() != 0) != (links_ != nullptr)) {
    r.Fail("formation: saved with other ISC links");
    return;
  }
  if (links_) links_->Load(r);
  for (int i : local_) sc_[static_cast<std::size_t>(i)]->Load(r);
}

// ---- real time ----

void Formation::Deliver(int i) {
  if (!has_pending_[static_cast<std::size_t>(i)].load(std::memory_order_acquire)) return;
  std::lock_guard lock(post_mu_);
  Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
  for (const Message& m : pending_[static_cast<std::size_t>(i)]) {
    // Its modelled delivery time has passed already (the transport took longer): delivered now, late.
    if (m.deliver_true < sc.next_true_time()) ++xs_.late;
    sc.Receive(m);
  }
  pending_[static_cast<std::size_t>(i)].clear();
  has_pending_[static_cast<std::size_t>(i)].store(false, std::memory_order_release);
}

core::Status Formation::RunRealtime(SimTime until, RealtimeReport* report,
                                    const std::function<bool()>& stop) {
  if (!started_) return core::Error{"formation: RunRealtime before Start"};
  RealtimeReport rep;
  if (o_.lock_memory) rep.setup = LockMemory();
  const int workers = std::max(1, std::min(o_.threads, static_cast<int>(local_.size())));
  std::int64_t origin = o_.wall_origin ? o_.wall_origin() : 0;
  if (o_.wall_origin && origin == 0)
    return core::Error{
        "formation: real time cannot start: the wall origin (the head node's PPS epoch) never came"};
  if (origin == 0) origin = MonotonicNs() + 20000000;  // 20 ms to get going
  const std::int64_t wall0 = origin - now_.ns;
  const SimTime begin = now_;
  wall_origin_ns_ = wall0;
  for (int i : local_) sc_[static_cast<std::size_t>(i)]->SetWallOrigin(wall0);
  const bool split = exchange_.split();
  if (split) {
    auto s = exchange_.StartRealtime(
        [this](const Message& m) {
          std::lock_guard lock(post_mu_);
          pending_[m.to].push_back(m);
          has_pending_[m.to].store(true, std::memory_order_release);
        },
        [wall0] { return MonotonicNs() - wall0; }, {o_.fifo, o_.fifo_priority + 5});
    if (!s.ok()) return s;
  }
  // One pacer and one error per spacecraft, each used by the one worker that ticks it.
  std::vector<TickPacer> pacers(sc_.size(), TickPacer(wall0, o_.spin_ns));
  for (int i : local_)
    pacers[static_cast<std::size_t>(i)].Reserve(
        static_cast<std::size_t>((until - now_).ns / core::kTick.ns + 16));
  std::vector<core::Status> errors(sc_.size());
  std::vector<std::string> fifo_msg(static_cast<std::size_t>(workers));
  std::vector<char> fifo_ok(static_cast<std::size_t>(workers), 0);
  std::atomic<bool> stopped{false};
  // Each spacecraft publishes its board slot once per sub-window of its cluster (real time reads
  // the latest version: no window boundary freezes the far ones).
  std::vector<std::int64_t> publish_ticks(sc_.size());
  for (std::size_t i = 0; i < sc_.size(); ++i)
    publish_ticks[i] = sub_window(static_cast<int>(i)).ns / core::kTick.ns;
  board_.set_latest(true);
  auto worker = [&](int w) {
    if (o_.fifo)
      fifo_ok[static_cast<std::size_t>(w)] =
          SetThreadFifo(o_.fifo_priority, &fifo_msg[static_cast<std::size_t>(w)]);
    std::vector<int> mine;
    for (std::size_t k = static_cast<std::size_t>(w); k < local_.size();
         k += static_cast<std::size_t>(workers))
      mine.push_back(local_[k]);
    std::vector<Message> remote;
    for (;;) {
      int pick = -1;
      for (int i : mine)
        if (pick < 0 || sc_[static_cast<std::size_t>(i)]->next_true_time() <
                            sc_[static_cast<std::size_t>(pick)]->next_true_time())
          pick = i;
      Spacecraft& sc = *sc_[static_cast<std::size_t>(pick)];
      TickPacer& pacer = pacers[static_cast<std::size_t>(pick)];
      const SimTime t = sc.next_true_time();
      if (t >= until || stopped.load(std::memory_order_relaxed)) return;
      pacer.Wait(t);
      Deliver(pick);
      auto s = sc.Tick(MonotonicNs());
      if (!s.ok()) {
        errors[static_cast<std::size_t>(pick)] = s;
        stopped = true;
        return;
      }
      const bool publish = sc.next_tick() % publish_ticks[static_cast<std::size_t>(pick)] == 0;
      if (!sc.outbox().empty() || publish) {
        remote.clear();
        {
          std::lock_guard lock(post_mu_);
          for (Message& m : sc.outbox()) {
            if (m.to >= sc_.size() || m.to == sc.id() || !links_ || !links_->Route(m)) {
              ++xs_.dropped;
              continue;
            }
            ++xs_.routed;
            if (sc_[m.to] == nullptr) {
              remote.push_back(m);  // to its process, outside this lock
              continue;
            }
            pending_[m.to].push_back(m);
            has_pending_[m.to].store(true, std::memory_order_release);
          }
          sc.outbox().clear();
          if (publish) board_.Publish(sc.id());
        }
        for (const Message& m : remote)
          if (!exchange_.SendMessage(m)) {
            std::lock_guard lock(post_mu_);
            ++xs_.dropped;
          }
        if (split && publish) exchange_.SendNodes(sc.id());
      }
      pacer.TickDone(t, sc.next_true_time(), MonotonicNs());
      if (stop && stop()) stopped = true;
    }
  };
  const std::int64_t start = MonotonicNs();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) threads.emplace_back(worker, w);
  for (auto& t : threads) t.join();
  board_.set_latest(false);
  // The run covers [start, until): it ends when `until` is due, not when the last tick's work did.
  if (!stopped.load()) (void)Pacer(o_.spin_ns).WaitUntil(wall0 + until.ns);
  if (split) {
    exchange_.StopRealtime();
    const auto c = exchange_.realtime_counts();
    rep.remote_messages = c.messages;
    rep.remote_node_packets = c.nodes;
    rep.remote_message_latency = Summarise(c.message_latency_ns);
  }
  // Wall seconds from the first tick's deadline (the origin) to the end.
  rep.wall_s = static_cast<double>(MonotonicNs() - std::max(start, wall0 + begin.ns)) * 1e-9;
  std::vector<std::int64_t> all;
  rep.spacecraft_lateness.resize(sc_.size());
  for (std::size_t i = 0; i < pacers.size(); ++i) {
    TickPacer& p = pacers[i];
    p.Finish();
    all.insert(all.end(), p.lateness().begin(), p.lateness().end());
    rep.overruns += p.overruns();
    rep.ticks += p.ticks();
    rep.spacecraft_overruns.push_back(p.overruns());
    rep.overrun_episodes.push_back(p.episodes());
    if (sc_[i] != nullptr) rep.spacecraft_lateness[i] = Summarise(p.lateness());
  }
  rep.lateness = Summarise(std::move(all));
  rep.setup.fifo = o_.fifo && std::all_of(fifo_ok.begin(), fifo_ok.end(), [](char c) { return c != 0; });
  for (const auto& m : fifo_msg)
    if (!m.empty()) {
      rep.setup.messages.push_back(m);
      break;
    }
  // Where the run got to: every local spacecraft's next tick is at or past it.
  SimTime reached = until;
  for (int i : local_) reached = std::min(reached, sc_[static_cast<std::size_t>(i)]->next_true_time());
  now_ = reached;
  if (report) *report = rep;
  for (const auto& e : errors)
    if (!e.ok()) return e;
  if (stopped.load() && reached < until) return core::Error{"interrupted"};
  return {};
}

}  // namespace fast::spacecraft
