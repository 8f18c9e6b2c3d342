// The per-spacecraft part of a run, shared by the embedded run (run.h: every spacecraft in one
// process) and the per-process run (processes.h: `fast spacecraft`, one spacecraft of a split
// formation joined to the others over HYDRA).
//
// A Simulation builds the formation of a scenario with the spacecraft this process runs (the rest
// are remote placeholders of the split formation), their devices with the scenario's overrides and
// faults, the ISC links, the flight-software hosting and the formation samples (root body origins),
// runs it, and collects what summary.json needs of each local spacecraft as a SpacecraftPart.
// Summarize turns the parts of every spacecraft (from one process, or merged from the processes'
// part files) into the RunSummary, so both paths compute every figure with the same code.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fast/core/error.h"
#include "fast/devices/device.h"
#include "fast/hydra/pps.h"
#include "fast/run/fsw_hosting.h"
#include "fast/run/run.h"
#include "fast/scenario/scenario.h"
#include "fast/spacecraft/formation.h"
#include "fast/spacecraft/isc_links.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {

// Root body origins of one spacecraft at the formation samples (every formation_rate tick).
struct Track {
  std::vector<std::int64_t> true_ns;
  std::vector<math::Vec3> p;
};

// What the summary needs of one spacecraft, computed by the process that ran it.
struct SpacecraftPart {
  int index = -1;
  bool lost = false;  // its process was lost: nothing else here is known
  SpacecraftSummary summary;
  std::vector<telemetry::Event> events;  // faults, fsw_lost, wall, peer_lost (as seen by it)
  Track track;
  // Clock sync from its flight software's telemetry (-1: nothing reported).
  double max_offset_estimate_error_s = -1;
  std::int64_t offset_estimates = 0;
  std::vector<std::pair<std::int64_t, double>> manoeuvre_starts;  // (manoeuvre number, true start s)
  // Per telemetry row: integrator time - true time, ns (from memory, or from the CSV in a merge).
  std::vector<std::int64_t> integrator_error_ns;
};

// What the summary needs of one process (one formation, split or whole).
struct ProcessPart {
  std::string mode = "lockstep";
  double wall_s = 0;
  std::int64_t overruns = 0;
  double lateness_p99_us = 0;
  std::int64_t windows = 0;
  // The lockstep window, the exchange step (the window, or the shortest sub-window when every
  // spacecraft exchanges at it) and Formation::Schedule().
  double window_ms = 0, step_ms = 0;
  std::string schedule;
  std::int64_t isc_routed = 0, isc_dropped = 0;  // messages its exchanges routed or dropped
  std::vector<SpacecraftPart> spacecraft;        // local ones, by index
  std::vector<telemetry::Event> events;          // peer_lost: spacecraft of lost peers
};

struct SimulationOptions {
  std::vector<int> local;  // spacecraft indices this process runs, ascending; empty: all
  std::unique_ptr<spacecraft::WindowPeerLink> link;  // needed when some spacecraft is remote
  int threads = 1;
  bool realtime_fifo = true;
  std::int64_t peer_timeout_ns = 10'000'000'000;
  FswHostOptions fsw;
  // Called once the spacecraft are built, before they start (test hooks: abort at a tick).
  std::function<void(spacecraft::Formation&)> on_built;
  // Distributed real time: PPS pulses come from the head node (Spacecraft::PulseArrived), and
  // realtime_origin, called when real time starts, returns CLOCK_MONOTONIC ns of true time 0 (it
  // may block until the head node has said; 0: none came, the run fails).
  bool external_pps = false;
  std::function<std::int64_t()> realtime_origin;
};

// Where the outputs of a run have been journaled up to (Simulation::JournalChunk).
struct OutputCursor {
  std::vector<std::size_t> telemetry_rows;  // by spacecraft index
  std::vector<std::size_t> track_samples;   // by spacecraft index
  std::size_t isc_records = 0;
};

// What Collect takes from each telemetry row of a spacecraft (its flight software's clock-offset
// estimates and manoeuvre starts, its integrator time error), added up row by row, so that rows
// streamed to disk and dropped (Simulation::ReleaseTelemetry) still count.
struct RowTally {
  double max_offset_estimate_error_s = -1;
  std::int64_t offset_estimates = 0;
  std::vector<std::pair<std::int64_t, double>> manoeuvre_starts;
  double last_manoeuvre = 0;
  std::vector<std::int64_t> integrator_error_ns;
};

class Simulation {
 public:
  // Builds and starts the formation (split: exchanges the hello with every peer).
  static core::Result<std::unique_ptr<Simulation>> Build(const scenario::FormationSpec& resolved,
                                                         SimulationOptions o);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // Runs to the scenario's duration (from where a loaded state left off): lockstep in chunks whole
  // windows long (so neither progress nor stop checks move a window boundary), or real time (one
  // process only). `stop` is checked between chunks; true ends the run early and Run returns the
  // error "interrupted". `observe` (lockstep), called after every chunk of at most
  // observe_period_s, returning false ends the run there, successfully (ended_early() says when).
  // `checkpoint` (lockstep), called at the first window boundary at or after every multiple of
  // checkpoint_every (> 0) of simulated time, before the duration; its error ends the run.
  core::Status Run(const std::function<void(const Progress&)>& progress, double progress_period_s,
                   const std::function<bool()>& stop = {},
                   const std::function<bool(core::SimTime)>& observe = {}, double observe_period_s = 0.05,
                   const std::function<core::Status(core::SimTime)>& checkpoint = {},
                   core::SimTime checkpoint_every = {});

  // Checkpoints (between lockstep windows). The state: the formation (Formation::Save), the flight
  // software's bridges and events, the lost peers' events and how many outputs there are so far.
  void Save(core::StateWriter& w) const;
  // Into a simulation built from the same resolved scenario with the same local spacecraft, the
  // checkpoint's flight-software images and, first, its journal (LoadJournalChunk).
  core::Status Load(core::StateReader& r);
  // The flight-software blocks' images (FswHost::SaveImages).
  std::vector<std::vector<std::uint8_t>> SaveFswImages() const;
  // The outputs since `cursor` (telemetry rows, formation samples, ISC records) as one journal
  // chunk; the cursor moves to now.
  std::vector<std::uint8_t> JournalChunk(OutputCursor& cursor) const;
  // Appends a chunk's outputs (a resumed run reads the journal's chunks in order).
  core::Status LoadJournalChunk(std::span<const std::uint8_t> chunk);
  // A cursor at the outputs held now.
  OutputCursor Cursor() const;
  // When an observer ended the run before its duration (-1: it ran to its end).
  core::SimTime ended_early() const { return ended_early_; }
  // Every ISC message the local spacecraft presented to a link, in routing order.
  const std::vector<IscRecord>& isc_records() const { return isc_; }
  // From any thread while the run goes: appends the records from index `from` on to `out`.
  void IscSince(std::size_t from, std::vector<IscRecord>* out) const;
  // From any thread while a real-time run goes: the run ends at its spacecraft's next ticks, as if
  // that were its duration (ended_early() says when), rather than "interrupted".
  void EndEarly() { end_early_.store(true); }
  // isc/<name>.csv of every local spacecraft that sent on a link (its messages as presented).
  core::Status WriteIsc(const std::filesystem::path& dir) const;
  // Stops the flight software and, split, says done to the peers. Run calls it.
  core::Status Finish();
  // The parts of the local spacecraft (after Run).
  ProcessPart Collect() const;
  // Distributed real time: the head node's pulses as this process received them, for Collect.
  void SetPpsStats(const hydra::PpsStats& stats, const std::string& setup_message);
  // Drops the telemetry rows every local spacecraft holds (once they are streamed to disk), having
  // tallied what Collect needs of them, so a long run's memory stays flat. Between lockstep chunks;
  // not with checkpoints or a live view, which read the rows held.
  void ReleaseTelemetry();
  // Writes telemetry/<name>.csv of every local spacecraft, in index order, feeding `digest`.
  core::Status WriteTelemetry(const std::filesystem::path& dir, telemetry::Sha256* digest) const;

  spacecraft::Formation& formation() { return *f_; }
  const Track& track(int i) const { return tracks_.at(static_cast<std::size_t>(i)); }
  const std::vector<int>& local() const { return local_; }
  // The latest formation error (progress line); < 0 if none.
  double LatestFormationError() const;

 private:
  Simulation() = default;
  scenario::FormationSpec spec_;
  std::unique_ptr<spacecraft::BoardPositions> positions_;  // light time of the links (outlives f_)
  std::unique_ptr<spacecraft::Formation> f_;
  std::vector<int> local_;
  std::vector<std::vector<std::shared_ptr<devices::Device>>> created_;
  std::vector<std::vector<double>> propellant0_;
  std::unique_ptr<FswHost> host_;
  std::vector<RowTally> tallies_;  // by spacecraft index: what Collect needs of the rows dropped
  std::vector<Track> tracks_;
  std::vector<telemetry::Event> lost_events_;
  std::vector<IscRecord> isc_;  // written by the links' Route (exchange thread, or under its lock)
  mutable std::mutex isc_mu_;   // and under this one, for IscSince
  std::atomic<bool> end_early_{false};
  core::SimTime ended_early_{-1};
  bool has_links_ = false;
  bool finished_ = false;
  std::string mode_ = "lockstep";
  double wall_s_ = 0;
  std::int64_t overruns_ = 0;
  std::vector<std::int64_t> spacecraft_overruns_;                   // real time, per spacecraft
  std::vector<std::vector<spacecraft::Overrun>> overrun_episodes_;  // the worst episodes (events)
  double lateness_p99_us_ = 0;
  std::vector<spacecraft::LatenessStats> spacecraft_lateness_;  // real time, per spacecraft
  double realtime_wall_s_ = 0;
  std::int64_t remote_messages_ = 0;          // split real time: from other processes
  spacecraft::LatenessStats remote_latency_;  // their transport latency
  bool has_pps_ = false;
  hydra::PpsStats pps_stats_;
};

// The summary from the processes' parts (a spacecraft no part holds, or held as lost, is lost) and
// the event log (every part's events; one peer_lost per lost spacecraft, the first reported).
// telemetry_sha256 is left to the caller.
RunSummary Summarize(const scenario::FormationSpec& spec, const std::vector<ProcessPart>& processes,
                     telemetry::EventLog* events);

// Every spacecraft's simulated clock, from the (loaded, so checked) scenario (Sclk::Fine needs no
// state).
std::vector<sclk::Sclk> ScenarioClocks(const scenario::FormationSpec& spec);

}  // namespace fast::run
