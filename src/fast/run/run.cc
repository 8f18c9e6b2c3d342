#include "fast/run/run.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <optional>
#include <system_error>
#include <thread>
#include <utility>

#include "fast/run/checkpoint.h"
#include "fast/run/checkpointing.h"
#include "fast/run/live_feed.h"
#include "fast/run/simulation.h"
#include "fast/telemetry/hdf5.h"
#include "fast/telemetry/stream.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {

namespace fs = std::filesystem;

scenario::FormationSpec Resolve(const scenario::FormationSpec& spec, const RunOptions& o) {
  scenario::FormationSpec r = spec;
  if (o.duration_s) r.duration_s = *o.duration_s;
  if (o.seed) r.seed = *o.seed;
  if (o.mode) r.timing.mode = *o.mode;
  if (o.timing) r.timing.timing = *o.timing;
  return r;
}

namespace {

// The local spacecraft's telemetry streamed to RUN_DIR/telemetry/<name>.csv (telemetry/stream.h).
class TelemetryOut {
 public:
  // Opens the files (their header lines on disk), CSV or HDF5 (`format`); `release`: the
  // simulation drops the rows handed over.
  core::Status Open(Simulation& sim, const fs::path& dir, const std::string& format, bool release) {
    sim_ = &sim;
    release_ = release;
    std::error_code ec;
    fs::create_directories(dir / "telemetry", ec);
    if (ec)
      return core::Error{fmt::format("{}: cannot create: {}", (dir / "telemetry").string(), ec.message())};
    std::vector<const spacecraft::Telemetry*> columns;
    for (int i : sim.local()) {
      names_.push_back(sim.formation().name_of(i));
      files_.push_back(dir / "telemetry" / (names_.back() + ".csv"));
      columns.push_back(&sim.formation().at(i).telemetry());
    }
    handed_.assign(files_.size(), 0);
    if (format == "hdf5") hdf5_ = dir / "telemetry" / "telemetry.h5";
    auto sink = hdf5_.empty() ? telemetry::OpenCsvSink(files_, columns)
                              : telemetry::OpenHdf5Sink(hdf5_, names_, columns);
    if (!sink.ok()) return sink.error();
    stream_ = telemetry::TelemetryStream::Start(std::move(*sink), columns, {});
    return {};
  }
  // Hands the rows recorded since the last call to the writer: between lockstep chunks, or after
  // the run (the spacecraft are not ticking).
  core::Status Hand() {
    const auto& local = sim_->local();
    for (std::size_t k = 0; k < local.size(); ++k) {
      const auto& t = sim_->formation().at(local[k]).telemetry();
      if (t.rows() == handed_[k]) continue;
      if (auto a = stream_->Append(k, t, handed_[k], t.rows()); !a.ok()) return a;
      handed_[k] = t.rows();
    }
    if (release_) {
      sim_->ReleaseTelemetry();
      handed_.assign(handed_.size(), 0);
    }
    return {};
  }
  core::Status Finish() { return stream_->Finish(); }
  // telemetry_sha256: the files in spacecraft order as FormatCsv feeds the digest (after Finish).
  core::Result<std::string> Digest() const {
    telemetry::Sha256 digest;
    if (!hdf5_.empty()) {
      if (auto d = telemetry::DigestHdf5File(hdf5_, names_, digest); !d.ok()) return d.error();
      return digest.HexDigest();
    }
    for (const auto& f : files_)
      if (auto d = telemetry::DigestCsvFile(f, digest); !d.ok()) return d.error();
    return digest.HexDigest();
  }

 private:
  Simulation* sim_ = nullptr;
  bool release_ = false;
  std::vector<std::string> names_;
  std::vector<fs::path> files_;
  fs::path hdf5_;                    // the HDF5 file ("": CSV)
  std::vector<std::size_t> handed_;  // rows of each held telemetry already handed over
  std::unique_ptr<telemetry::TelemetryStream> stream_;
};

// The run itself; `from` is the checkpoint it continues (null: from the start).
core::Result<RunSummary> RunFrom(const scenario::FormationSpec& spec, const RunOptions& o,
                                 const Checkpoint* from) {
  const bool lockstep = spec.timing.mode == scenario::TimingSpec::Mode::kLockstep;
  if (o.checkpoint_every_s > 0 && !lockstep)
    return core::Error{"checkpoints need lockstep mode (a real-time run is not repeatable)"};
  if (o.telemetry_format != "csv" && o.telemetry_format != "hdf5")
    return core::Error{fmt::format("telemetry format '{}': csv or hdf5", o.telemetry_format),
                       "--telemetry-format"};
  if (o.telemetry_format == "hdf5" && !telemetry::Hdf5Built())
    return core::Error{"--telemetry-format hdf5: this build has no HDF5 (install libhdf5-dev: scripts/setup)",
                       "--telemetry-format"};
  if (o.checkpoint_every_s < 0 || !std::isfinite(o.checkpoint_every_s))
    return core::Error{fmt::format("--checkpoint-every must be > 0 (got {})", o.checkpoint_every_s)};
  SimulationOptions so;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Lockstep hands each window (a few ticks) to the workers: for a few spacecraft the hand-over
  // costs more than a second core gives (fct.yaml's 3 ms windows: 121x on one worker, 88x on two),
  // so by default a worker per 8 spacecraft, up to one per core. Real time: one per core.
  const int lockstep_workers = std::clamp(static_cast<int>((spec.spacecraft.size() + 7) / 8), 1, cores);
  so.threads = o.threads > 0                                               ? o.threads
               : spec.timing.mode == scenario::TimingSpec::Mode::kLockstep ? lockstep_workers
                                                                           : cores;
  so.realtime_fifo = o.realtime_fifo;
  so.fsw.run_id = fmt::format("r{}", ::getpid());
  so.fsw.interfaces_dir = o.interfaces_dir;
  so.fsw.process_host = o.fsw_process_host;
  so.fsw.force_processes = o.fsw_processes;
  if (from) so.fsw.restore_images = &from->fsw_images;
  auto sim = Simulation::Build(spec, std::move(so));
  if (!sim.ok()) return sim.error();
  std::function<core::Status(core::SimTime)> checkpoint;
  std::unique_ptr<Checkpointing> checkpointing;
  if (from) {
    auto r = Restore(**sim, *from, "");
    if (!r.ok()) return r.error();
  }
  if (o.checkpoint_every_s > 0) {
    auto c = Checkpointing::Start(**sim, spec, o.out_dir / "checkpoints", "", from);
    if (!c.ok()) return c.error();
    checkpointing = std::move(*c);
    checkpoint = checkpointing->Function();
  }
  // Telemetry streams to disk as the run goes: in lockstep between chunks (a simulated second at
  // most, on this thread, while the formation waits), dropped from memory once handed over unless
  // checkpoints or a live view read it; in real time after the run.
  TelemetryOut out;
  if (auto t = out.Open(**sim, o.out_dir, o.telemetry_format, lockstep && !checkpointing && !o.observe);
      !t.ok())
    return t.error();
  core::Status out_error;  // the writer's: it ends the run
  std::function<bool()> stop = [&] {
    if (lockstep && out_error.ok()) out_error = out.Hand();
    return !out_error.ok() || (o.stop && o.stop->load());
  };
  std::function<bool(core::SimTime)> observe;
  // Real time cannot wait for its observer: it sees copies (live_feed.h) from a thread of its own.
  std::shared_ptr<RowTap> tap;
  std::thread observer;
  std::mutex observer_mu;
  std::condition_variable observer_cv;
  bool observer_done = false;
  const bool realtime = spec.timing.mode != scenario::TimingSpec::Mode::kLockstep;
  if (o.observe && realtime) {
    tap = RowTap::Attach((*sim)->formation());
    observer = std::thread([&, s = sim->get()] {
      LiveMirror m;
      m.telemetry = tap->Columns();
      for (bool last = false; !last;) {
        {
          std::unique_lock lock(observer_mu);
          observer_cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return observer_done; });
          last = observer_done;  // once more, for the rows of the end
        }
        tap->Drain(m.telemetry);
        s->IscSince(m.isc.size(), &m.isc);
        if (!o.observe(m.State())) {
          s->EndEarly();
          return;
        }
      }
    });
  }
  auto join_observer = [&] {
    if (!observer.joinable()) return;
    {
      std::lock_guard lock(observer_mu);
      observer_done = true;
    }
    observer_cv.notify_all();
    observer.join();
  };
  if (o.observe && !realtime)
    observe = [&o, s = sim->get()](core::SimTime at) {
      LiveState st;
      st.sim_s = at.seconds();
      auto& f = s->formation();
      for (int i = 0; i < f.size(); ++i)
        st.telemetry.push_back(f.is_local(i) ? &f.at(i).telemetry() : nullptr);
      st.isc = &s->isc_records();
      return o.observe(st);
    };
  auto ran = (*sim)->Run(o.progress, o.progress_period_s, stop, observe, o.observe_period_s, checkpoint,
                         core::SimTime::FromSeconds(o.checkpoint_every_s));
  join_observer();
  if (checkpointing) {
    auto f = checkpointing->Finish();  // the last checkpoint on disk
    if (ran.ok() && !f.ok()) return f.error();
  }
  if (!out_error.ok()) return out_error.error();
  // Ctrl-C (SIGINT, SIGTERM): the run directory holds the run up to where it stopped.
  const bool interrupted = !ran.ok() && ran.message() == "interrupted" && o.stop && o.stop->load();
  if (!ran.ok() && !interrupted) return ran.error();
  if (auto h = out.Hand(); !h.ok()) return h.error();
  if (auto f = out.Finish(); !f.ok()) return f.error();
  auto digest = out.Digest();
  if (!digest.ok()) return digest.error();
  auto wi = (*sim)->WriteIsc(o.out_dir);
  if (!wi.ok()) return wi.error();
  telemetry::EventLog events;
  RunSummary sum = Summarize(spec, {(*sim)->Collect()}, &events);
  sum.telemetry_sha256 = *digest;
  if (interrupted) {
    const core::SimTime end = (*sim)->formation().now();
    sum.ended = "interrupted";
    sum.duration_s = static_cast<double>(end.ns) / 1e9;  // the nearest double to the whole ms
    sum.realtime_factor = sum.wall_s > 0 ? sum.duration_s / sum.wall_s : 0;
    events.Add({end.ns, "", "interrupted",
                fmt::format("{{\"at_s\": {}, \"duration_s\": {}}}", telemetry::JsonNumber(sum.duration_s),
                            telemetry::JsonNumber(spec.duration_s))});
  }
  if (const core::SimTime end = (*sim)->ended_early(); end.ns >= 0) {  // stopped by its observer
    sum.ended = "stopped";
    sum.duration_s = end.seconds();
    sum.realtime_factor = sum.wall_s > 0 ? sum.duration_s / sum.wall_s : 0;
    events.Add({end.ns, "", "stopped",
                fmt::format("{{\"at_s\": {}, \"duration_s\": {}}}", telemetry::JsonNumber(end.seconds()),
                            telemetry::JsonNumber(spec.duration_s))});
  }
  auto files = WriteRunFiles(o.out_dir, spec, sum, events);
  if (!files.ok()) return files.error();
  return sum;
}

}  // namespace

core::Result<RunSummary> Run(const scenario::FormationSpec& in, const RunOptions& o) {
  return RunFrom(Resolve(in, o), o, nullptr);
}

core::Result<RunSummary> Resume(const fs::path& file, const RunOptions& in,
                                const scenario::FormationSpec* expect) {
  if (in.duration_s || in.seed || in.mode || in.timing)
    return RefusedCheckpoint(
        "a resumed run is the checkpoint's: duration, seed, mode and timing cannot change");
  if (fs::is_directory(file))
    return RefusedCheckpoint(
        fmt::format("{}: the checkpoint of a split run (one file per spacecraft process): "
                    "resume it with --processes",
                    file.string()));
  auto p = OpenCheckpoint(file, expect);
  if (!p.ok()) return p.error();
  if (!p->process.empty())
    return RefusedCheckpoint(
        fmt::format("checkpoint {}: written by the process of spacecraft '{}' of a split run: "
                    "resume its directory {} with --processes",
                    file.string(), p->process, file.parent_path().string()));
  RunOptions o = in;
  if (o.out_dir.empty()) o.out_dir = file.parent_path().parent_path();
  if (o.prepare_out)
    if (auto d = PrepareRunDir(o.out_dir, *o.prepare_out); !d.ok()) return d.error();
  return RunFrom(p->spec, o, &p->checkpoint);
}

core::Status PrepareRunDir(const fs::path& dir, const RunDirPolicy& policy) {
  auto fail = [&](const std::string& why) {
    return core::Error{fmt::format("run directory {}: {}", dir.string(), why), "--out"};
  };
  if (dir.empty()) return fail("no directory given");
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);  // follows a link: the run directory may be one
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) return fail("exists and is not a directory");
  } else {
    fs::create_directories(dir, ec);
    if (ec) return fail(fmt::format("cannot create: {}", ec.message()));
  }
  std::vector<fs::path> entries;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
    if (it->path().filename() != kRunDirMarker) entries.push_back(it->path());
  if (ec) return fail(fmt::format("cannot list: {}", ec.message()));
  const bool marked = fs::is_regular_file(fs::symlink_status(dir / kRunDirMarker, ec));
  if (!policy.shared) {
    std::vector<fs::path> doomed;
    for (const auto& e : entries)
      if (!(policy.keep_checkpoints && e.filename() == "checkpoints")) doomed.push_back(e);
    if (!doomed.empty()) {
      if (!policy.overwrite && !policy.keep_checkpoints)
        return fail(
            "exists and is not empty (another run's files would mix with this one's): give --overwrite "
            "to replace it, or another --out");
      if (!marked && !(policy.keep_checkpoints && fs::is_directory(dir / "checkpoints", ec)))
        return fail(fmt::format(
            "not a FAST run directory (no {} file): not cleaned; remove it yourself or give another --out",
            kRunDirMarker));
      for (const auto& e : doomed) {
        fs::remove_all(e, ec);  // a symbolic link is removed, never followed
        if (ec) return fail(fmt::format("cannot remove {}: {}", e.filename().string(), ec.message()));
      }
    }
  }
  // Writing the marker (through a temporary file and a rename) is also the check that the
  // directory can be written.
  auto w =
      telemetry::WriteFile(dir / kRunDirMarker, "FAST run directory: fast run may clean it (--overwrite)\n");
  if (!w.ok()) return fail(fmt::format("cannot be written: {}", w.message()));
  return {};
}

core::Status WriteRunFiles(const fs::path& dir, const scenario::FormationSpec& spec, const RunSummary& sum,
                           const telemetry::EventLog& events) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return core::Error{fmt::format("{}: cannot create: {}", dir.string(), ec.message())};
  for (const auto& [path, text] :
       {std::pair{dir / "scenario.resolved.yaml", scenario::WriteResolved(spec)},
        std::pair{dir / "events.jsonl", events.Jsonl()}, std::pair{dir / "summary.json", SummaryJson(sum)}}) {
    auto w = telemetry::WriteFile(path, text);
    if (!w.ok()) return w;
  }
  return {};
}

std::string IscCsv(const std::vector<IscRecord>& records, int from) {
  std::string out = std::string(kIscCsvHeader) + "\n";
  for (const auto& r : records)
    if (from < 0 || static_cast<int>(r.from) == from)
      out += fmt::format("{},{},{},{},{}\n", r.sent_true_ns, r.from, r.to, r.delivered ? 1 : 0,
                         r.deliver_true_ns);
  return out;
}

std::string RealtimeJson(const RealtimeFigures& r) {
  using telemetry::JsonNumber;
  if (!r.present) return "null";
  const std::string pps =
      r.pps ? fmt::format(
                  "{{\"received\": {}, \"lost\": {}, \"latency_p50_us\": {}, \"latency_p99_us\": {}, "
                  "\"latency_max_us\": {}, \"jitter_p99_us\": {}, \"integrator_error_p99_us\": {}, "
                  "\"integrator_error_max_us\": {}}}",
                  r.pps_received, r.pps_lost, JsonNumber(r.pps_latency_p50_us),
                  JsonNumber(r.pps_latency_p99_us), JsonNumber(r.pps_latency_max_us),
                  JsonNumber(r.pps_jitter_p99_us), JsonNumber(r.pps_integrator_error_p99_us),
                  JsonNumber(r.pps_integrator_error_max_us))
            : std::string("null");
  auto opt = [](double v) { return v < 0 ? std::string("null") : JsonNumber(v); };
  const std::string isc = r.pps ? fmt::format(
                                      "{{\"received\": {}, \"latency_p50_us\": {}, \"latency_p99_us\": {}, "
                                      "\"latency_max_us\": {}}}",
                                      r.isc_received, opt(r.isc_latency_p50_us), opt(r.isc_latency_p99_us),
                                      opt(r.isc_latency_max_us))
                                : std::string("null");
  const std::string clock =
      r.host_clock
          ? fmt::format(
                "{{\"source\": \"host\", \"timebase\": {}, \"ntp\": {{\"read\": {}, \"synchronised\": {}, "
                "\"frequency_ppm\": {}, \"estimated_error_us\": {}}}, \"compensation_ppm\": {}}}",
                telemetry::JsonString(r.host_timebase), r.ntp_read, r.ntp_synchronised,
                JsonNumber(r.ntp_frequency_ppm), JsonNumber(r.ntp_estimated_error_us),
                JsonNumber(r.ntp_compensation_ppm))
          : std::string("null");
  return fmt::format(
      "{{\"wakes\": {}, \"lateness_p50_us\": {}, \"lateness_p99_us\": {}, \"lateness_max_us\": {}, \"pps\": "
      "{}, \"isc\": {}, \"clock\": {}}}",
      r.wakes, JsonNumber(r.lateness_p50_us), JsonNumber(r.lateness_p99_us), JsonNumber(r.lateness_max_us),
      pps, isc, clock);
}

std::string RelativeJson(const SpacecraftSummary& s) {
  if (s.relative_queries == 0) return "null";
  return fmt::format(R"({{"queries": {}, "lost": {}, "age_mean_ms": {}, "age_max_ms": {}}})",
                     s.relative_queries, s.relative_lost, telemetry::JsonNumber(s.relative_age_mean_ms),
                     telemetry::JsonNumber(s.relative_age_max_ms));
}

std::string SummaryJson(const RunSummary& s) {
  using telemetry::JsonNumber;
  using telemetry::JsonString;
  auto opt = [](double v) { return v < 0 ? std::string("null") : JsonNumber(v); };
  std::string sc;
  for (std::size_t i = 0; i < s.spacecraft.size(); ++i) {
    const auto& x = s.spacecraft[i];
    sc += fmt::format(
        "    {{\"name\": {}, \"propellant_used_kg\": {}, \"overruns\": {}, \"fsw\": {}, "
        "\"fsw_missed_interrupts\": {}, \"ticks\": {}, \"interrupts\": {}, \"messages_sent\": {}, "
        "\"messages_delivered\": {}, \"max_radius_m\": {}, \"reached_wall\": {}, \"lost\": {}, "
        "\"relative\": {}, \"realtime\": {}}}{}\n",
        JsonString(x.name), JsonNumber(x.propellant_used_kg), x.overruns, x.fsw ? "true" : "false",
        x.fsw_missed_interrupts, x.ticks, x.interrupts, x.messages_sent, x.messages_delivered,
        JsonNumber(x.max_radius_m), x.reached_wall ? "true" : "false", x.lost ? "true" : "false",
        RelativeJson(x), RealtimeJson(x.realtime), i + 1 < s.spacecraft.size() ? "," : "");
  }
  // The head node's pulses over every spacecraft: the worst of each figure, the lost ones summed.
  std::string pps = "null";
  {
    RealtimeFigures w;
    for (const auto& x : s.spacecraft) {
      const RealtimeFigures& r = x.realtime;
      if (!r.pps) continue;
      w.pps = true;
      w.pps_received = w.pps_received == 0 ? r.pps_received : std::min(w.pps_received, r.pps_received);
      w.pps_lost += r.pps_lost;
      w.pps_latency_p50_us = std::max(w.pps_latency_p50_us, r.pps_latency_p50_us);
      w.pps_latency_p99_us = std::max(w.pps_latency_p99_us, r.pps_latency_p99_us);
      w.pps_latency_max_us = std::max(w.pps_latency_max_us, r.pps_latency_max_us);
      w.pps_jitter_p99_us = std::max(w.pps_jitter_p99_us, r.pps_jitter_p99_us);
      w.pps_integrator_error_p99_us = std::max(w.pps_integrator_error_p99_us, r.pps_integrator_error_p99_us);
      w.pps_integrator_error_max_us = std::max(w.pps_integrator_error_max_us, r.pps_integrator_error_max_us);
      w.isc_latency_p99_us = std::max(w.isc_latency_p99_us, r.isc_latency_p99_us);
    }
    if (w.pps)
      pps = fmt::format(
          "{{\"received_min\": {}, \"lost\": {}, \"latency_p50_us\": {}, \"latency_p99_us\": {}, "
          "\"latency_max_us\": {}, \"jitter_p99_us\": {}, \"integrator_error_p99_us\": {}, "
          "\"integrator_error_max_us\": {}, \"isc_latency_p99_us\": {}}}",
          w.pps_received, w.pps_lost, JsonNumber(w.pps_latency_p50_us), JsonNumber(w.pps_latency_p99_us),
          JsonNumber(w.pps_latency_max_us), JsonNumber(w.pps_jitter_p99_us),
          JsonNumber(w.pps_integrator_error_p99_us), JsonNumber(w.pps_integrator_error_max_us),
          opt(w.isc_latency_p99_us));
  }
  const std::string formation =
      s.formation ? fmt::format(
                        "{{\"rms_error_m\": {}, \"max_error_m\": {}, \"final_error_m\": {}, "
                        "\"settling_s\": {}, \"samples\": {}}}",
                        JsonNumber(s.formation_rms_error_m), JsonNumber(s.formation_max_error_m),
                        JsonNumber(s.formation_final_error_m), JsonNumber(s.settling_s), s.formation_samples)
                  : std::string("null");
  return fmt::format(
      "{{\n  \"scenario\": {},\n  \"seed\": {},\n  \"mode\": {},\n  \"timing\": {},\n  \"ended\": {},\n"
      "  \"duration_s\": {},\n"
      "  \"wall_s\": {},\n  \"realtime_factor\": {},\n  \"overruns\": {},\n  \"lateness_p99_us\": {},\n"
      "  \"spacecraft\": [\n{}  ],\n  \"formation\": {},\n"
      "  \"isc\": {{\"sent\": {}, \"delivered\": {}, \"dropped\": {}}},\n"
      "  \"clock_sync\": {{\"max_offset_estimate_error_s\": {}, \"offset_estimates\": {}, \"event_skew_s\": "
      "{}, "
      "\"synchronised_events\": {}, \"max_integrator_time_error_s\": {}, \"integrator_time_spread_s\": "
      "{}}},\n"
      "  \"pps\": {},\n  \"windows\": {},\n  \"window_ms\": {},\n  \"step_ms\": {},\n  \"schedule\": {},\n"
      "  \"telemetry_sha256\": {}\n}}\n",
      JsonString(s.scenario), s.seed, JsonString(s.mode), JsonString(s.timing), JsonString(s.ended),
      JsonNumber(s.duration_s), JsonNumber(s.wall_s), JsonNumber(s.realtime_factor), s.overruns,
      JsonNumber(s.lateness_p99_us), sc, formation, s.isc_sent, s.isc_delivered, s.isc_dropped,
      opt(s.max_offset_estimate_error_s), s.offset_estimates, opt(s.event_skew_s), s.synchronised_events,
      JsonNumber(s.max_integrator_time_error_s), JsonNumber(s.integrator_time_spread_s), pps, s.windows,
      JsonNumber(s.window_ms), JsonNumber(s.step_ms), JsonString(s.schedule), JsonString(s.telemetry_sha256));
}

}  // namespace fast::run
