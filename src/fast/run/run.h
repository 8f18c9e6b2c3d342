// Runs a scenario: builds one spacecraft simulation per spacecraft of a FormationSpec
// (its vehicle model, initial state, devices with the scenario's overrides and faults, clock and
// timing), drives them as a spacecraft::Formation in lockstep or real time, and writes the run
// directory: telemetry/<spacecraft>.csv (streamed as the run goes: telemetry/stream.h),
// events.jsonl, scenario.resolved.yaml and summary.json.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"
#include "fast/scenario/scenario.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {

struct Progress {
  double sim_s = 0, duration_s = 0, wall_s = 0;
  double formation_error_m = -1;  // the latest sample; < 0: no formation plan
};

// One ISC message as presented to a link (RUN_DIR/isc/<sender>.csv, one line per message:
// sent_true_ns,from,to,delivered,deliver_true_ns, spacecraft by index): when it was sent, between
// whom, and whether the link gave it a delivery time (-1: dropped).
struct IscRecord {
  std::int64_t sent_true_ns = 0;
  std::uint32_t from = 0, to = 0;
  bool delivered = false;
  std::int64_t deliver_true_ns = -1;
  bool operator==(const IscRecord&) const = default;
};
inline constexpr std::string_view kIscCsvHeader = "sent_true_ns,from,to,delivered,deliver_true_ns";
// The isc/<sender>.csv text (header line included) of the records sent by `from` (-1: every record).
std::string IscCsv(const std::vector<IscRecord>& records, int from = -1);

// What a live observer (RunOptions::observe) sees between chunks of a lockstep run.
struct LiveState {
  double sim_s = 0;                                     // simulated so far
  std::vector<const spacecraft::Telemetry*> telemetry;  // per spacecraft (null: not in this process)
  const std::vector<IscRecord>* isc = nullptr;          // every message routed so far, in routing order
};

// ---- Run directories ----
// The file that marks a directory as a FAST run directory (written by PrepareRunDir): only such a
// directory is ever cleaned.
inline constexpr std::string_view kRunDirMarker = ".fast-run";
struct RunDirPolicy {
  // A non-empty run directory is refused unless overwrite is set; then it is cleaned first, if it
  // is a FAST run directory (holds kRunDirMarker), else refused.
  bool overwrite = false;
  // Resuming in the checkpoint's own run directory: everything but checkpoints/ is cleaned.
  bool keep_checkpoints = false;
  // A directory the processes of one split run share (fast spacecraft): created if missing and
  // checked writable, never refused for what is in it, never cleaned.
  bool shared = false;
};
// Makes `dir` ready to be a run directory, before anything runs: created (with its parents) if
// missing; refused if it is not a directory, cannot be written, or (as the policy says) holds
// files; cleaned as the policy says (entries are removed without following symbolic links: a link
// is removed, never what it points to); then marked with kRunDirMarker. The error names the
// directory and says why (Error::key "--out").
core::Status PrepareRunDir(const std::filesystem::path& dir, const RunDirPolicy& policy);

struct RunOptions {
  std::filesystem::path out_dir;  // created if missing
  std::optional<double> duration_s;
  std::optional<std::uint64_t> seed;
  std::optional<scenario::TimingSpec::Mode> mode;
  std::optional<scenario::TimingSpec::Timing> timing;
  int threads =
      0;  // worker threads; 0: lockstep one per 8 spacecraft (up to one per core), real time one per core
  bool realtime_fifo = true;
  // Flight software: an executable that hosts a program as `EXE fsw PROGRAM ARGS...` (the `fast`
  // binary), needed for `fsw.host: process` and fsw_processes; every program as a process.
  std::string fsw_process_host;
  bool fsw_processes = false;
  std::filesystem::path interfaces_dir;  // "": interfaces/ beside the vehicle files, else the build's
  // Called about every progress_period_s of simulated time (and at the end) from the running thread.
  std::function<void(const Progress&)> progress;
  double progress_period_s = 10;
  // Set (e.g. by SIGINT): the run stops at its next chunk (1 s of simulated time at most), stops
  // its flight software and removes its blocks. Run and Resume then write the run directory with
  // what ran (summary ended "interrupted", duration_s where it stopped, an "interrupted" event) and
  // return it; RunProcesses returns the error "interrupted".
  const std::atomic<bool>* stop = nullptr;
  // Live observation (fast run --view; lockstep only): called from the running thread after every
  // chunk of at most observe_period_s simulated seconds, while the formation waits (chunks are whole
  // windows, so results do not change). It may block: a paused run waits in it. False ends the run
  // there as if that were its duration: the run directory is written with what ran (summary
  // duration_s says how far it got; events.jsonl has a "stopped" event).
  std::function<bool(const LiveState&)> observe;
  double observe_period_s = 0.05;
  // > 0 (lockstep only): a checkpoint into out_dir/checkpoints/ at the first window boundary at or
  // after every multiple of this many simulated seconds (checkpoint.h).
  double checkpoint_every_s = 0;
  // "csv" (telemetry/<spacecraft>.csv) or "hdf5" (telemetry/telemetry.h5, a dataset per spacecraft:
  // telemetry/hdf5.h; Run and Resume only, the build must have HDF5). telemetry_sha256 is the same.
  std::string telemetry_format = "csv";
  // Set: Resume prepares out_dir with this policy (PrepareRunDir) once the checkpoint is accepted,
  // so a refused checkpoint touches no directory.
  std::optional<RunDirPolicy> prepare_out;
};

// What real time measured of one spacecraft (present only in real time).
struct RealtimeFigures {
  bool present = false;
  // Its worker's wakes for its ticks: how late each was (percentiles, microseconds).
  std::int64_t wakes = 0;
  double lateness_p50_us = 0, lateness_p99_us = 0, lateness_max_us = 0;
  // Distributed real time: the head node's pulses as its process received them (hydra/pps.h):
  // arrival minus due time, |interval - period|, pulses missing between those received, and the
  // integrator-time error against the head node at each pulse latched (Spacecraft::pps_errors).
  bool pps = false;
  std::int64_t pps_received = 0, pps_lost = 0;
  double pps_latency_p50_us = 0, pps_latency_p99_us = 0, pps_latency_max_us = 0;
  double pps_jitter_p99_us = 0;
  double pps_integrator_error_p99_us = 0, pps_integrator_error_max_us = 0;
  // Distributed real time: ISC messages its process received from other processes, and their
  // transport latency (arrival against sending, true time on this host's clock; -1: none).
  std::int64_t isc_received = 0;
  double isc_latency_p50_us = -1, isc_latency_p99_us = -1, isc_latency_max_us = -1;
  // An SCLK on its host's clock (`clock.source: host`): the timebase, the host's NTP state as read
  // at the start (never set) and the frequency error removed (ppm; 0: uncompensated).
  bool host_clock = false;
  std::string host_timebase;
  bool ntp_read = false, ntp_synchronised = false;
  double ntp_frequency_ppm = 0, ntp_estimated_error_us = 0, ntp_compensation_ppm = 0;
};

struct SpacecraftSummary {
  std::string name;
  double propellant_used_kg = 0;
  std::int64_t overruns = 0;  // ticks that missed their real-time deadline (the formation's, per worker)
  std::int64_t fsw_missed_interrupts = 0;
  bool fsw = false;         // has flight software
  double max_radius_m = 0;  // farthest from the inertial z axis (the room's centre)
  bool reached_wall = false;
  std::int64_t ticks = 0;
  std::int64_t interrupts = 0;
  std::int64_t messages_sent = 0, messages_delivered = 0;
  // Its process was lost during the run (a split run: killed, hung, stopped early); the figures
  // above are then what is known of it (zeros when it wrote nothing).
  bool lost = false;
  RealtimeFigures realtime;
  // Its relative sensors' reads of other spacecraft (spacecraft::RelativeBoard::Use): queries, the
  // samples lost for want of a state, and the age at use of the states served (query time less
  // the state's own time). No queries: none of it is written.
  std::int64_t relative_queries = 0, relative_lost = 0;
  double relative_age_mean_ms = 0, relative_age_max_ms = 0;
};
// `{"queries", "lost", "age_mean_ms", "age_max_ms"}`, or null without queries.
std::string RelativeJson(const SpacecraftSummary& s);

struct RunSummary {
  std::string scenario;
  std::uint64_t seed = 0;
  std::string mode, timing;
  // How the run ended: "completed" (its duration), "stopped" (by its observer) or "interrupted"
  // (RunOptions::stop: SIGINT, SIGTERM); duration_s is then the simulated time it ended at.
  std::string ended = "completed";
  double duration_s = 0;
  double wall_s = 0;
  double realtime_factor = 0;
  std::vector<SpacecraftSummary> spacecraft;
  std::int64_t overruns = 0;  // real time: every worker's
  double lateness_p99_us = 0;
  // ISC: messages the spacecraft sent, those the links gave a delivery time, and those dropped (by
  // a link, for want of one, or addressed to a lost spacecraft).
  std::int64_t isc_sent = 0, isc_delivered = 0, isc_dropped = 0;
  // Formation error (a scenario with a formation plan): at each formation sample, the RMS over the
  // spacecraft other than the leader of |(p_i - p_L) - (ref_i - ref_L)| (root body origins against
  // the plan's reference in true time); RMS and max over the samples from settling_s, and the last.
  bool formation = false;
  double settling_s = 0;
  double formation_rms_error_m = 0, formation_max_error_m = 0, formation_final_error_m = 0;
  std::int64_t formation_samples = 0;
  // Clock sync. Flight software that reports clock-offset estimates (telemetry fsw.status.
  // clock_offset_K with bit K of fsw.status.clock_valid: SCLK_K - own SCLK, ns): the largest
  // |estimate - truth| over the rows where it is valid (truth from the simulated clocks); and the
  // largest spread in true time of the starts of one manoeuvre across spacecraft
  // (fsw.status.manoeuvre_sclk_ns when fsw.status.manoeuvres counts it, turned into true time
  // through each spacecraft's clock). -1: nothing reported.
  double max_offset_estimate_error_s = -1;
  std::int64_t offset_estimates = 0;
  double event_skew_s = -1;
  std::int64_t synchronised_events = 0;
  // Each spacecraft's own time frame: the largest |integrator time - true time| over every
  // telemetry row (PPS disciplines it), and the largest spread of that error across spacecraft.
  double max_integrator_time_error_s = 0;
  double integrator_time_spread_s = 0;
  std::int64_t windows = 0;  // lockstep exchanges
  // The lockstep window, the exchange step and the schedule line (ProcessPart's).
  double window_ms = 0, step_ms = 0;
  std::string schedule;
  std::string telemetry_sha256;
};

// The scenario with the options' overrides applied (what scenario.resolved.yaml holds).
scenario::FormationSpec Resolve(const scenario::FormationSpec& spec, const RunOptions& o);
core::Result<RunSummary> Run(const scenario::FormationSpec& spec, const RunOptions& o);
// Continues the run a checkpoint was taken of (its own resolved scenario; the options' duration,
// seed, mode and timing must be unset) to its end: the same outputs as the uninterrupted run.
// out_dir "" means the checkpoint's run directory (the parent of its checkpoints/). `expect`, when
// given, is a scenario the checkpoint must be of. Refusals (checkpoint.h) touch no file.
core::Result<RunSummary> Resume(const std::filesystem::path& checkpoint, const RunOptions& o,
                                const scenario::FormationSpec* expect = nullptr);
// A refused checkpoint's error begins with kRefusedCheckpoint (checkpointing.h): `fast run` exits 2.
std::string SummaryJson(const RunSummary& s);
// One spacecraft's real-time figures as a JSON object ("null" when not present), as summary.json
// and the parts of a split run hold them.
std::string RealtimeJson(const RealtimeFigures& r);
// scenario.resolved.yaml, events.jsonl and summary.json of a run directory (created if missing),
// each through a temporary file and a rename, summary.json last.
core::Status WriteRunFiles(const std::filesystem::path& dir, const scenario::FormationSpec& spec,
                           const RunSummary& sum, const telemetry::EventLog& events);

}  // namespace fast::run
