// The relative-state board of a formation (DESIGN.md section 2): the node states of every
// spacecraft that some relative sensor resolved, as published at the last exchange, served to the
// sensors of the others extrapolated in position to the time they ask for. In a split formation the
// states of spacecraft run by other processes arrive here through the window exchange
// (window_exchange.h). Each spacecraft's slot has its own lock: workers publish and query at once.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/devices/relative.h"
#include "fast/integrate/multibody_system.h"

namespace fast::spacecraft {

using core::SimTime;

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

}  // namespace fast::spacecraft
