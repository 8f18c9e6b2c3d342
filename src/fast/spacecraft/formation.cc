#include "fast/spacecraft/formation.h"

#include <fmt/format.h>

#include <algorithm>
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
  const int k = s->sys->model().FindNode(node);
  if (k < 0) return core::Error{fmt::format("'{}' is not a node of spacecraft {}", node, spacecraft)};
  std::lock_guard lock(s->mu);
  if (std::find(s->nodes.begin(), s->nodes.end(), k) == s->nodes.end()) s->nodes.push_back(k);
  return k;
}

void RelativeBoard::Publish(std::uint32_t id) {
  Slot* s = Find(id);
  if (!s) return;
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

bool RelativeBoard::Query(std::uint32_t spacecraft, int node, core::SimTime t,
                          devices::RemoteNodeState* out) {
  ++queries_;
  Slot* s = Find(spacecraft);
  if (!s) return false;
  std::lock_guard lock(s->mu);
  if (s->time.ns < 0 || static_cast<std::size_t>(node) >= s->states.size()) return false;
  const SimTime gap = t - s->time;
  if (std::abs(gap.ns) > max_extrapolation_.ns) return false;
  *out = s->states[static_cast<std::size_t>(node)];
  out->T_WN.p += out->v_W * gap.seconds();
  return true;
}

// ---- Formation ----

Formation::Formation(FormationOptions o) : o_(o) {}

Formation::~Formation() {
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
  sc_.push_back(std::move(sc));
  return {};
}

core::Status Formation::Start() {
  if (started_) return core::Error{"formation: Start called twice"};
  if (o_.threads < 1) return core::Error{fmt::format("formation: threads must be >= 1 (got {})", o_.threads)};
  started_ = true;
  for (auto& sc : sc_) {
    auto s = sc->Start();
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
  board_.set_max_extrapolation(window_ + core::kTick);
  for (std::size_t i = 0; i < sc_.size(); ++i) board_.Publish(static_cast<std::uint32_t>(i));
  pending_.assign(sc_.size(), {});
  has_pending_ = std::vector<std::atomic<bool>>(sc_.size());
  errors_.assign(sc_.size(), core::Status{});
  return {};
}

void Formation::Exchange(int i) {
  Spacecraft& sc = *sc_[static_cast<std::size_t>(i)];
  for (Message& m : sc.outbox()) {
    if (m.to >= sc_.size() || m.to == sc.id() || !links_ || !links_->Route(m)) {
      ++xs_.dropped;
      continue;
    }
    ++xs_.routed;
    Spacecraft& dst = *sc_[m.to];
    if (m.deliver_true < window_end_) ++xs_.late;  // due in a window already run: the lookahead was too long
    dst.Receive(m);
  }
  sc.outbox().clear();
  board_.Publish(sc.id());
}

// ---- lockstep ----

void Formation::Work(int worker) {
  (void)worker;
  for (;;) {
    const int i = next_.fetch_add(1);
    if (i >= size()) return;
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
  const int helpers = std::min(o_.threads, size()) - 1;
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

core::Status Formation::RunLockstep(SimTime until) {
  if (!started_) return core::Error{"formation: RunLockstep before Start"};
  while (now_ < until) {
    const SimTime end = std::min(until, now_ + window_);
    RunWindow(end);
    for (const auto& e : errors_)
      if (!e.ok()) return e;
    for (int i = 0; i < size(); ++i) Exchange(i);
    ++xs_.windows;
    now_ = end;
  }
  return {};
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
  RealtimeReport rep;
  if (o_.lock_memory) rep.setup = LockMemory();
  const int workers = std::max(1, std::min(o_.threads, size()));
  const std::int64_t wall0 = MonotonicNs() + 20000000 - now_.ns;  // 20 ms to get going
  wall_origin_ns_ = wall0;
  std::vector<std::vector<std::int64_t>> lateness(static_cast<std::size_t>(workers));
  std::vector<std::int64_t> overruns(static_cast<std::size_t>(workers), 0), ticks(overruns);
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
      if (MonotonicNs() > wall0 + sc.next_true_time().ns) ++overruns[static_cast<std::size_t>(w)];
    }
  };
  const std::int64_t start = MonotonicNs();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) threads.emplace_back(worker, w);
  for (auto& t : threads) t.join();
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
