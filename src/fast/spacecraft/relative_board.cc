#include "fast/spacecraft/relative_board.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>

namespace fast::spacecraft {

void RelativeBoard::Add(std::uint32_t id, const integrate::MultibodySystem* sys) {
  auto s = std::make_unique<Slot>();
  s->id = id;
  s->sys = sys;
  s->model = &sys->model();
  slots_.push_back(std::move(s));
  readers_.push_back(std::make_unique<Reader>(*this, id));
}

void RelativeBoard::AddRemote(std::uint32_t id, const dynamics::Model* model) {
  auto s = std::make_unique<Slot>();
  s->id = id;
  s->sys = nullptr;
  s->model = model;
  slots_.push_back(std::move(s));
  readers_.push_back(std::make_unique<Reader>(*this, id));
}

devices::RelativeStateSource* RelativeBoard::For(std::uint32_t reader) {
  for (std::size_t k = 0; k < slots_.size(); ++k)
    if (slots_[k]->id == reader) return readers_[k].get();
  FAST_CHECK(false, "RelativeBoard::For a spacecraft not on the board");
  return nullptr;
}

void RelativeBoard::SetClusters(std::vector<int> cluster_of, const std::vector<SimTime>& sub_windows,
                                SimTime window) {
  for (const auto& s : slots_) {
    std::lock_guard lock(s->mu);
    if (s->id < cluster_of.size()) s->cluster = cluster_of[s->id];
    if (s->id < sub_windows.size()) s->near_limit = sub_windows[s->id] + core::kTick;
  }
  far_limit_ = window + core::kTick;
}

void RelativeBoard::FreezeAll() {
  for (const auto& s : slots_) {
    std::lock_guard lock(s->mu);
    s->far = s->near;
  }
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
  auto& states = s->near.states;
  if (states.size() < static_cast<std::size_t>(sys.model().nodes().size()))
    states.resize(static_cast<std::size_t>(sys.model().nodes().size()));
  for (int k : s->nodes) {
    auto& st = states[static_cast<std::size_t>(k)];
    st.T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), k);
    st.v_W = dynamics::NodeVelocity(sys.model(), sys.workspace(), sys.state(), k, dynamics::Frame::kInertial);
  }
  s->near.time = sys.time();
  ++published_;
}

void RelativeBoard::Save(core::StateWriter& w) const {
  w.Tag("BORD", "");
  w.Put<std::uint64_t>(slots_.size());
  for (const auto& s : slots_) {
    std::lock_guard lock(s->mu);
    w.Put(s->id);
    w.Put<std::uint8_t>(s->gone ? 1 : 0);
    w.PutVector(s->nodes);
    for (const Version* v : {&s->near, &s->far}) {
      w.Put(v->time);
      w.Put<std::uint64_t>(v->states.size());
      for (const auto& st : v->states) {
        w.PutDoubles(st.T_WN.R.data(), 9);
        w.PutDoubles(st.T_WN.p.data(), 3);
        w.PutDoubles(st.v_W.data(), 3);
      }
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
    std::vector<int> nodes;
    r.GetVector(nodes);
    // Split formations add nodes that peers asked for at Start; the order is resolution order.
    if (r.ok() && nodes != s->nodes) {
      r.Fail(fmt::format("relative board: spacecraft {} resolves other nodes than when saved", s->id));
      return;
    }
    for (Version* v : {&s->near, &s->far}) {
      r.Get(v->time);
      const auto n = r.Get<std::uint64_t>();
      if (!r.ok() || n > s->model->nodes().size()) {
        r.Fail(fmt::format("relative board: spacecraft {}: {} node states for {} nodes", s->id, n,
                           s->model->nodes().size()));
        return;
      }
      v->states.resize(static_cast<std::size_t>(n));
      for (auto& st : v->states) {
        r.GetDoubles(st.T_WN.R.data(), 9);
        r.GetDoubles(st.T_WN.p.data(), 3);
        r.GetDoubles(st.v_W.data(), 3);
      }
    }
  }
}

bool RelativeBoard::Query(std::uint32_t spacecraft, int node, core::SimTime t,
                          devices::RemoteNodeState* out) {
  return QueryAs(-1, spacecraft, node, t, out);
}

bool RelativeBoard::Reader::Query(std::uint32_t spacecraft, int node, SimTime t,
                                  devices::RemoteNodeState* out) {
  // The reader's cluster is set before the run and never changes during it.
  SimTime age;
  const bool ok = board_.QueryAs(board_.Find(id_)->cluster, spacecraft, node, t, out, &age);
  ++use_.queries;
  if (!ok) {
    ++use_.unavailable;
  } else {
    use_.age_max_ns = std::max(use_.age_max_ns, std::abs(age.ns));
    use_.age_sum_ns += static_cast<double>(age.ns);
  }
  return ok;
}

RelativeBoard::Use RelativeBoard::use(std::uint32_t reader) const {
  for (std::size_t k = 0; k < slots_.size(); ++k)
    if (slots_[k]->id == reader) return readers_[k]->use();
  return {};
}

bool RelativeBoard::QueryAs(int reader_cluster, std::uint32_t spacecraft, int node, SimTime t,
                            devices::RemoteNodeState* out, SimTime* age) {
  ++queries_;
  Slot* s = Find(spacecraft);
  if (!s) return false;
  std::lock_guard lock(s->mu);
  const bool latest = latest_.load(std::memory_order_relaxed);
  const bool near = latest || (reader_cluster >= 0 && reader_cluster == s->cluster);
  const Version& v = near ? s->near : s->far;
  if (s->gone || v.time.ns < 0 || static_cast<std::size_t>(node) >= v.states.size()) return false;
  const SimTime gap = t - v.time;
  // Real time: the freshest state is used, however a reader running late (its first ticks catching
  // up after the start: tens of ms measured) or transport put it against the query time, up to
  // kRealtimeLimit; the age at use is reported.
  const SimTime limit = latest ? kRealtimeLimit : near ? s->near_limit : far_limit_;
  if (std::abs(gap.ns) > limit.ns) return false;
  *out = v.states[static_cast<std::size_t>(node)];
  out->T_WN.p += out->v_W * gap.seconds();
  if (age) *age = gap;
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
  if (s->near.time.ns < 0 || k < 0 || static_cast<std::size_t>(k) >= s->near.states.size()) return false;
  *out = s->near.states[static_cast<std::size_t>(k)];
  *time = s->near.time;
  return true;
}

bool RelativeBoard::Apply(std::uint32_t id, int k, SimTime time, const devices::RemoteNodeState& state) {
  Slot* s = Find(id);
  if (!s || k < 0 || k >= static_cast<int>(s->model->nodes().size())) return false;
  std::lock_guard lock(s->mu);
  auto& near = s->near;
  if (near.states.size() < s->model->nodes().size()) near.states.resize(s->model->nodes().size());
  near.states[static_cast<std::size_t>(k)] = state;
  near.time = time;
  return true;
}

void RelativeBoard::SetGone(std::uint32_t id) {
  Slot* s = Find(id);
  if (!s) return;
  std::lock_guard lock(s->mu);
  s->gone = true;
}

}  // namespace fast::spacecraft
