// A scenario run as one process per spacecraft: `fast spacecraft` runs one spacecraft of
// the scenario (its vehicle, devices, clock and flight software, hosted as in the embedded run) as
// its process's part of a split formation (spacecraft/formation.h) joined to the other processes
// over HYDRA (spacecraft/hydra_peers.h: shm on one host, dds between hosts), in lockstep; `fast run
// --processes` starts a HYDRA server and one such process per spacecraft on this host, exactly as
// they are started by hand on several hosts, and merges their outputs into one run directory with
// the summary and telemetry digest of the embedded run.
//
// What a spacecraft process writes into its directory (several processes may share one):
//   telemetry/<name>.csv           its telemetry, as the embedded run writes it
//   parts/<name>.json              its part of the summary (figures, events, the process's windows)
//   parts/<name>.samples.csv       its root body origin at the formation samples (true_ns,x,y,z)
//   scenario.resolved.yaml         the scenario as run (the same from every process)
// (`fast run --processes` also keeps what each process printed in logs/<name>.log.)
// MergeRun reads every part of a directory and writes summary.json and events.jsonl: the digest is
// over the telemetry files in spacecraft order, wall-clock column left out, as in the embedded run.
// A spacecraft without a part (its process was killed) or reported lost by the others is marked
// lost; the others' peer_lost events say when it went.
//
// Real time (the scenario's mode, or --mode realtime): `fast run --processes` is the head node (a
// PpsSource, hydra/pps.h, on its server); each spacecraft process listens for the pulses once it
// is built, takes true time 0 from their epoch on its own clock, latches its SCLK at each pulse's
// arrival, and paces its spacecraft (Formation::RunRealtime, split: messages and node states as
// they happen). Checkpoints are lockstep only.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "fast/core/error.h"
#include "fast/run/checkpoint.h"
#include "fast/run/run.h"
#include "fast/scenario/scenario.h"

namespace fast::run {

struct SpacecraftProcessOptions {
  std::string name;                       // the spacecraft this process runs
  std::string server = "127.0.0.1:7400";  // HYDRA server, host:port
  // Prefix of the HYDRA client and Service names ([A-Za-z0-9_.-]) and, made of [A-Za-z0-9_-], of
  // the reflective-memory blocks (/fast.<run>.<spacecraft>.rmem). "": from the scenario's name.
  std::string run;
  std::string host_id;  // "": this host (boot id and network namespace); tests emulate others
  std::int64_t connect_timeout_ns = 30'000'000'000;  // for every other process to join
  std::int64_t peer_timeout_ns = 10'000'000'000;     // a peer silent this long is lost
  // Machine-readable progress on stdout: "progress SIM_S SAMPLES TRUE_NS X Y Z" every
  // progress_period_s (the last formation sample), for `fast run --processes`.
  bool progress_lines = false;
  // Publishes its telemetry rows and ISC records for a live view (live_feed.h: ViewFeed), as
  // `fast run --processes --view` asks.
  bool view_feed = false;
  // Test hook: the process kills itself (SIGKILL, as kill -9) when its spacecraft reaches this tick.
  std::int64_t abort_at_tick = -1;
};

// Runs one spacecraft of `spec` (with `o`'s overrides; o.out_dir is its directory) and writes its
// files; o.stop (SIGINT, SIGTERM) ends it at its next chunk, telling the peers. Returns its part of
// the summary (this spacecraft's figures, the digest of its telemetry file alone).
// With `from` (its own checkpoint of a split run's checkpoint directory), `spec` is the checkpoint's
// scenario (o's overrides unset) and the process continues from it; o.checkpoint_every_s > 0 makes
// it write checkpoints (checkpoint.h: RUN_DIR/checkpoints/tNNNms/NAME.ckpt, NAME.journal).
core::Result<RunSummary> RunSpacecraft(const scenario::FormationSpec& spec, const RunOptions& o,
                                       const SpacecraftProcessOptions& p, const Checkpoint* from = nullptr);

// Merges the parts in `dir` (see the top) into summary.json and events.jsonl. `spec`: the resolved
// scenario; null: dir/scenario.resolved.yaml.
core::Result<RunSummary> MergeRun(const std::filesystem::path& dir,
                                  const scenario::FormationSpec* spec = nullptr);

struct ProcessesOptions {
  std::string executable;     // the fast binary (`EXE spacecraft ...`)
  std::string scenario_file;  // the scenario's file (each process gets RUN_DIR/scenario.resolved.yaml)
  // Resuming: a split run's checkpoint directory (RUN_DIR/checkpoints/tNNNms/, one NAME.ckpt per
  // spacecraft); each process is started with its own file. `spec` is then its scenario.
  std::filesystem::path resume;
};

// The checkpoint of a split run at one time: the scenario of its files (each checked) and every
// spacecraft's file, or a refusal naming what is missing.
core::Result<scenario::FormationSpec> OpenSplitCheckpoint(const std::filesystem::path& dir,
                                                          const scenario::FormationSpec* expect = nullptr);

// `fast run --processes`: a HYDRA server on loopback (a free port) in this process, one `fast
// spacecraft` process per spacecraft (each given the scenario as resolved here, written first to
// RUN_DIR/scenario.resolved.yaml, so no process resolves it again), each in its own process group (Ctrl-C
// reaches this process, which forwards it), told to die with this one; waits for them, stops whatever is left
// of them and (if this process is a child subreaper, as `fast run` makes itself) of their flight-software
// processes, removes the run's shared-memory objects and merges. o's
// progress gets the slowest process's simulated time and the formation error. o.stop (SIGINT,
// SIGTERM) is forwarded to every process as SIGTERM; each stops at its next chunk (a process still
// running 10 s later is killed) and the run ends with the error "interrupted".
core::Result<RunSummary> RunProcesses(const scenario::FormationSpec& spec, const RunOptions& o,
                                      const ProcessesOptions& p);

// The environment variable that names a supervising process (`fast run --processes`, `fast
// spacecraft` for its flight software): a `fast spacecraft` or `fast fsw` process whose parent is
// that pid asks the kernel to signal it when the parent dies (SIGTERM; SIGKILL for `fast fsw`) and
// leaves at once if the parent is already gone.
inline constexpr const char* kSupervisorEnv = "FAST_SUPERVISOR_PID";
// Call first thing in a supervised process; `sig` is the signal to get when the parent dies.
// Returns false if the supervisor is already gone (leave).
bool FollowSupervisor(int sig);

}  // namespace fast::run
