// The relative-state board of a formation (DESIGN.md section 2): the node states of every
// spacecraft that some relative sensor resolved, as published at exchanges, served to the sensors
// of the others extrapolated in position to the time they ask for. In a split formation the states
// of spacecraft run by other processes arrive here through the window exchange
// (window_exchange.h). Each spacecraft's slot has its own lock: workers publish and query at once.
//
// Each slot holds two versions (formation.h has the clusters): the near one, published at every
// exchange of the spacecraft's cluster (its sub-windows), and the far one, the near one as it was at
// the last formation window boundary (Freeze). A reader in the target's cluster sees the near
// version, every other reader the far one; so what a sensor sees follows from the couplings, never
// from the schedule (a cluster's members publish while the rest of the formation runs its window).
// Readers name themselves through For(reader); the board's own Query (a sensor given the board
// itself, light-time positions) is a reader in no cluster. In real time (set_latest) every reader
// sees the near version, as it is published.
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
  // What one reader's sensors got from the board: queries, those unavailable (no state within the
  // extrapolation limit, or the target gone: the sample is lost), and the age at use of the states
  // served (query time less the state's time; negative when the state is newer: the mean is of the
  // signed ages, the max of their magnitudes), ns.
  struct Use {
    std::int64_t queries = 0, unavailable = 0;
    std::int64_t age_max_ns = 0;
    double age_sum_ns = 0;
    double age_mean_ns() const {
      const std::int64_t served = queries - unavailable;
      return served > 0 ? age_sum_ns / static_cast<double>(served) : 0.0;
    }
  };
  void Add(std::uint32_t id, const integrate::MultibodySystem* sys);
  // A spacecraft run by another process: its node states arrive through Apply.
  void AddRemote(std::uint32_t id, const dynamics::Model* model);
  core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const override;
  // As a reader in no cluster: the far version.
  bool Query(std::uint32_t spacecraft, int node, core::SimTime t, devices::RemoteNodeState* out) override;
  // The source for the relative sensors of spacecraft `reader` (added already; lives as long as the
  // board): the near version of its cluster mates, the far version of the others.
  devices::RelativeStateSource* For(std::uint32_t reader);
  // What reader's sensors got through For(reader) so far (read after the run, or from its thread).
  Use use(std::uint32_t reader) const;
  // The clusters (Formation::Start): by spacecraft id its cluster and its cluster's sub-window; a
  // near state extrapolates over one sub-window and a tick at most, a far one over `window` and a
  // tick. Before it every reader is in a cluster of its own with 100 ms windows.
  void SetClusters(std::vector<int> cluster_of, const std::vector<SimTime>& sub_windows, SimTime window);
  // Snapshots the requested nodes of one spacecraft at its current state (the near version).
  void Publish(std::uint32_t id);
  // Every slot's far version becomes its near one (a formation window boundary).
  void FreezeAll();
  // Real time: every reader sees the near version, the freshest state, up to kRealtimeLimit from
  // its query time (further: the target has stalled, the sample is lost).
  static constexpr SimTime kRealtimeLimit = SimTime::Seconds(1);
  // Real time: every reader sees the near version.
  void set_latest(bool latest) { latest_ = latest; }
  // Split formations. The nodes of `id` some sensor here resolved, in resolution order.
  std::vector<int> Resolved(std::uint32_t id) const;
  // Adds node k of `id` to those Publish snapshots (a sensor in another process asked for it).
  void Request(std::uint32_t id, int k);
  // The last published (near) state of node k of `id` and its time; false if there is none.
  bool Read(std::uint32_t id, int k, devices::RemoteNodeState* out, SimTime* time) const;
  // Stores a node state received from the process that runs `id` as its near version (false: no
  // such node).
  bool Apply(std::uint32_t id, int k, SimTime time, const devices::RemoteNodeState& state);
  // The spacecraft is gone (its process was lost): queries of it fail from now on.
  void SetGone(std::uint32_t id);
  // What every slot last published (local and remote) and which spacecraft are gone; the nodes
  // resolved are the model's and are checked, not restored.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);
  long queries() const { return queries_.load(); }
  long published() const { return published_.load(); }

 private:
  struct Version {
    std::vector<devices::RemoteNodeState> states;
    SimTime time{-1};
  };
  struct Slot {
    std::uint32_t id;
    const integrate::MultibodySystem* sys;  // null for a remote spacecraft
    const dynamics::Model* model;
    bool gone = false;
    mutable std::vector<int> nodes;  // resolved by sensors
    Version near, far;
    int cluster = -1;                             // -1: none yet
    SimTime near_limit{100'000'000 + 1'000'000};  // how far the near version extrapolates
    mutable std::mutex mu;
  };
  // The source For(id) gives: queries as spacecraft id.
  class Reader final : public devices::RelativeStateSource {
   public:
    Reader(RelativeBoard& board, std::uint32_t id) : board_(board), id_(id) {}
    core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const override {
      return board_.ResolveNode(spacecraft, node);
    }
    bool Query(std::uint32_t spacecraft, int node, SimTime t, devices::RemoteNodeState* out) override;
    const Use& use() const { return use_; }

   private:
    RelativeBoard& board_;
    std::uint32_t id_;
    Use use_;  // touched only by the reader's own thread
  };
  Slot* Find(std::uint32_t id) const;
  bool QueryAs(int reader_cluster, std::uint32_t spacecraft, int node, SimTime t,
               devices::RemoteNodeState* out, SimTime* age = nullptr);
  std::vector<std::unique_ptr<Slot>> slots_;
  std::vector<std::unique_ptr<Reader>> readers_;  // by slot
  SimTime far_limit_ = SimTime::Milliseconds(101);
  std::atomic<bool> latest_{false};
  std::atomic<long> queries_{0}, published_{0};
};

}  // namespace fast::spacecraft
