#include "run_command.h"

#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fast/run/checkpointing.h"
#include "fast/run/processes.h"
#include "fast/run/run.h"
#include "fast/view/live.h"
#include "fast/view/report.h"

namespace fast::apps {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnStop(int /*sig*/) {
  g_stop.store(true);
}

// SIGINT and SIGTERM end the run at its next chunk (it then stops its processes and cleans up).
void CatchStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnStop;
  sa.sa_flags = SA_RESTART;  // blocking calls go on; the flag is looked at between chunks
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::string SelfExe() {
  std::error_code ec;
  return std::filesystem::read_symlink("/proc/self/exe", ec).string();
}

struct RunArgs {
  std::string scenario;
  std::string out;
  double duration = 0;
  long long seed = -1;
  std::string mode, timing;
  int threads = 0;
  bool fsw_processes = false;
  bool processes = false;
  bool overwrite = false;  // fast run: an existing non-empty run directory is cleaned, not refused
  std::string telemetry_format = "csv";  // fast run: csv | hdf5
  double checkpoint_every = 0;
  std::string resume;
  // fast spacecraft
  std::string name, server = "127.0.0.1:7400", run, host_id, interfaces;
  double progress_lines = 0;  // > 0: machine-readable progress every this many simulated seconds
  bool view_feed = false;     // fast spacecraft --view-feed
  double connect_timeout_s = 30, peer_timeout_s = 10;
  // fast run --view
  bool view = false, view_keep = false;
  int view_port = 0;
  std::string view_address = "127.0.0.1";
  double view_pace = 1;
};

std::string Fixed(double v, int digits, const char* unit) {
  return v < 0 ? std::string("-") : fmt::format("{:.{}f}{}", v, digits, unit);
}

core::Result<scenario::FormationSpec> Load(const std::string& file) {
  return scenario::LoadScenario(file);
}

run::RunOptions Options(const RunArgs& a, const scenario::FormationSpec& spec) {
  run::RunOptions o;
  o.out_dir = a.out.empty() ? std::filesystem::path("runs") / spec.name : std::filesystem::path(a.out);
  if (a.duration > 0) o.duration_s = a.duration;
  if (a.seed >= 0) o.seed = static_cast<std::uint64_t>(a.seed);
  if (!a.mode.empty())
    o.mode =
        a.mode == "realtime" ? scenario::TimingSpec::Mode::kRealtime : scenario::TimingSpec::Mode::kLockstep;
  if (!a.timing.empty())
    o.timing =
        a.timing == "local" ? scenario::TimingSpec::Timing::kLocal : scenario::TimingSpec::Timing::kGlobal;
  o.threads = a.threads;
  o.fsw_processes = a.fsw_processes;
  o.fsw_process_host = SelfExe();
  o.interfaces_dir = a.interfaces;
  o.stop = &g_stop;
  o.checkpoint_every_s = a.checkpoint_every;
  o.telemetry_format = a.telemetry_format;
  return o;
}

// RUN_DIR/report.html (the viewer page with the run document inlined, or a plain page when the
// viewer was not built).
int WriteReport(const std::filesystem::path& dir) {
  const auto t0 = std::chrono::steady_clock::now();
  auto w = view::WriteReport(dir);
  if (!w.ok()) {
    std::fprintf(stderr, "fast: report.html: %s\n", w.message().c_str());
    return 1;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("report: %s (%.2f s)%s\n", (dir / "report.html").string().c_str(), s,
              view::ViewerBuilt() ? "" : " without plots: the viewer page was not built");
  return 0;
}

// The end-of-run table.
void PrintSummary(const run::RunSummary& r, const std::filesystem::path& dir, const std::string& how) {
  std::string out = fmt::format(
      "scenario {} seed {}: {} ({} timing{}), {} s simulated in {:.3f} s wall ({:.1f}x real time)\n",
      r.scenario, r.seed, r.mode, r.timing, how, r.duration_s, r.wall_s, r.realtime_factor);
  out += fmt::format("{:<14} {:>9} {:>11} {:>14} {:>12} {:>14} {:>8}\n", "spacecraft", "ticks", "interrupts",
                     "propellant kg", "FSW missed", "max radius m", "wall");
  for (const auto& s : r.spacecraft) {
    if (s.lost) {
      out += fmt::format("{:<14} {:>9} (its process was lost: see events.jsonl)\n", s.name, "LOST");
      continue;
    }
    out +=
        fmt::format("{:<14} {:>9} {:>11} {:>14.4f} {:>12} {:>14.3f} {:>8}\n", s.name, s.ticks, s.interrupts,
                    s.propellant_used_kg, s.fsw ? std::to_string(s.fsw_missed_interrupts) : "-",
                    s.max_radius_m, s.reached_wall ? "REACHED" : "no");
  }
  // Real time: each spacecraft's pacing and, distributed, the head node's pulses as it received them.
  bool realtime = false, pps = false;
  for (const auto& s : r.spacecraft) {
    realtime = realtime || s.realtime.present;
    pps = pps || s.realtime.pps;
  }
  if (realtime) {
    out += fmt::format("{:<14} {:>9} {:>9} {:>28}", "real time", "wakes", "overruns",
                       "wake lateness p50/p99/max us");
    if (pps)
      out += fmt::format(" {:>9} {:>5} {:>27} {:>22}", "PPS rx", "lost", "latency p50/p99/max us",
                         "integ err p99/max us");
    out += "\n";
    for (const auto& s : r.spacecraft) {
      const run::RealtimeFigures& f = s.realtime;
      if (!f.present) continue;
      out += fmt::format(
          "{:<14} {:>9} {:>9} {:>28}", s.name, f.wakes, s.overruns,
          fmt::format("{:.0f} / {:.0f} / {:.0f}", f.lateness_p50_us, f.lateness_p99_us, f.lateness_max_us));
      if (f.pps)
        out += fmt::format(
            " {:>9} {:>5} {:>27} {:>22}", f.pps_received, f.pps_lost,
            fmt::format("{:.0f} / {:.0f} / {:.0f}", f.pps_latency_p50_us, f.pps_latency_p99_us,
                        f.pps_latency_max_us),
            fmt::format("{:.0f} / {:.0f}", f.pps_integrator_error_p99_us, f.pps_integrator_error_max_us));
      out += "\n";
    }
  }
  if (r.formation)
    out += fmt::format(
        "formation error after {} s: rms {:.2f} cm, max {:.2f} cm, final {:.2f} cm ({} samples)\n",
        r.settling_s, r.formation_rms_error_m * 100, r.formation_max_error_m * 100,
        r.formation_final_error_m * 100, r.formation_samples);
  out += fmt::format("isc: {} sent, {} delivered, {} dropped\n", r.isc_sent, r.isc_delivered, r.isc_dropped);
  out += fmt::format(
      "clock sync: offset estimates within {} of truth ({} checked), synchronised starts within {} ({} "
      "events); integrator time within {:.1f} us of true time\n",
      Fixed(r.max_offset_estimate_error_s * 1e6, 1, " us"), r.offset_estimates,
      Fixed(r.event_skew_s * 1e3, 3, " ms"), r.synchronised_events, r.max_integrator_time_error_s * 1e6);
  out += fmt::format("telemetry_sha256 {}\nrun directory: {}\n", r.telemetry_sha256, dir.string());
  std::printf("%s", out.c_str());
}

int RunMain(const RunArgs& a) {
  if (a.scenario.empty() && a.resume.empty()) {
    std::fprintf(stderr, "fast run: a scenario file or --resume CHECKPOINT is needed\n");
    return 2;
  }
  if (a.duration > scenario::kMaxTimeSeconds) {
    std::fprintf(stderr,
                 "fast run: --duration %g: at most %g s (simulated time counts nanoseconds in 64 bits)\n",
                 a.duration, scenario::kMaxTimeSeconds);
    return 2;
  }
  core::Result<scenario::FormationSpec> spec = core::Error{""};
  if (!a.scenario.empty()) {
    spec = Load(a.scenario);
    if (!spec.ok()) {
      std::fprintf(stderr, "%s\n", spec.error().message.c_str());
      return 2;
    }
  }
  if (!a.resume.empty() && a.view) {
    std::fprintf(stderr, "fast run: --resume and --view cannot go together\n");
    return 2;
  }
  // A split run's checkpoint (a directory of one file per spacecraft process) resumes with --processes.
  if (!a.resume.empty() && a.processes) {
    auto s = run::OpenSplitCheckpoint(a.resume, spec.ok() ? &*spec : nullptr);
    if (!s.ok()) {
      std::fprintf(stderr, "fast run: %s\n",
                   s.error().message.substr(run::kRefusedCheckpoint.size()).c_str());
      return 2;
    }
    if (a.duration > 0 || a.seed >= 0 || !a.mode.empty() || !a.timing.empty()) {
      std::fprintf(
          stderr,
          "fast run: a resumed run is the checkpoint's: duration, seed, mode and timing cannot change\n");
      return 2;
    }
    spec = std::move(*s);
  }
  run::RunOptions o = Options(a, spec.ok() ? *spec : scenario::FormationSpec{});
  if (a.telemetry_format == "hdf5" && a.processes) {
    std::fprintf(stderr, "fast run: --telemetry-format hdf5 is for runs in one process (not --processes)\n");
    return 2;
  }
  // The run directory, checked (created, writable, empty or cleaned) before anything runs.
  {
    run::RunDirPolicy policy;
    policy.overwrite = a.overwrite;
    if (!a.resume.empty()) {
      // Resuming: by default in the checkpoint's own run directory (RUN_DIR/checkpoints/tNNNms[.ckpt]),
      // whose checkpoints stay.
      const std::filesystem::path own = std::filesystem::absolute(a.resume).parent_path().parent_path();
      if (a.out.empty()) o.out_dir = own;
      std::error_code ec;
      policy.keep_checkpoints = std::filesystem::equivalent(own, o.out_dir, ec);
    }
    // A resumed embedded run's directory is prepared once its checkpoint is accepted (Resume).
    if (!a.resume.empty() && !a.processes) {
      o.prepare_out = policy;
    } else if (auto d = run::PrepareRunDir(o.out_dir, policy); !d.ok()) {
      std::fprintf(stderr, "fast run: %s\n", d.message().c_str());
      return 2;
    }
  }
  // Flight-software processes (and, with --processes, spacecraft processes) die with this one.
  ::setenv(run::kSupervisorEnv, std::to_string(::getpid()).c_str(), 1);
  CatchStopSignals();
  // A progress line on a terminal only.
  const bool tty = ::isatty(STDOUT_FILENO) == 1;
  if (tty) {
    o.progress_period_s = 5;
    o.progress = [](const run::Progress& p) {
      std::printf("\r%s",
                  fmt::format("  t = {:8.1f} / {:.0f} s   {:7.1f}x real time   formation error {}   ",
                              p.sim_s, p.duration_s, p.wall_s > 0 ? p.sim_s / p.wall_s : 0.0,
                              p.formation_error_m < 0 ? std::string("-")
                                                      : fmt::format("{:.2f} cm", p.formation_error_m * 100))
                      .c_str());
      std::fflush(stdout);
    };
  }
  // --view: the page served live; its pause / resume / stop go through HYDRA's run control.
  std::unique_ptr<view::LiveView> live;
  if (a.view) {
    const scenario::FormationSpec resolved = run::Resolve(*spec, o);
    // Real time and split runs go at their own pace and cannot wait: the view follows them, and
    // its pause is refused (its stop ends the run, as Ctrl-C does for a split run).
    const bool follows = a.processes || resolved.timing.mode != scenario::TimingSpec::Mode::kLockstep;
    view::LiveOptions lo;
    lo.address = a.view_address;
    lo.port = static_cast<std::uint16_t>(a.view_port);
    lo.pace = follows ? 0 : a.view_pace;
    if (follows)
      lo.no_pause = a.processes ? "a run of spacecraft processes cannot pause; stop ends it"
                                : "a real-time run cannot pause (the wall clock goes on); stop ends it";
    lo.stop = &g_stop;
    auto v = view::LiveView::Start(resolved, lo);
    if (!v.ok()) {
      std::fprintf(stderr, "fast run: --view: %s\n", v.error().message.c_str());
      return 1;
    }
    live = std::move(*v);
    if (!view::ViewerBuilt()) std::fprintf(stderr, "fast run: --view: %s\n", view::kViewerNotBuilt);
    std::printf("viewer: %s\n", live->url().c_str());
    std::fflush(stdout);
    o.observe = [lv = live.get()](const run::LiveState& s) {
      return lv->Observe(s.sim_s, s.telemetry, *s.isc);
    };
  }
  const auto t0 = std::chrono::steady_clock::now();
  core::Result<run::RunSummary> r = core::Error{""};
  if (a.processes) {
    // Flight software orphaned by a killed spacecraft process comes to us, to be stopped at the end.
    ::prctl(PR_SET_CHILD_SUBREAPER, 1);
    run::ProcessesOptions po;
    po.executable = SelfExe();
    if (!a.resume.empty()) {
      po.resume = std::filesystem::absolute(a.resume);
    } else {
      po.scenario_file = std::filesystem::absolute(a.scenario).string();
    }
    r = run::RunProcesses(*spec, o, po);
  } else if (!a.resume.empty()) {
    r = run::Resume(a.resume, o, spec.ok() ? &*spec : nullptr);
  } else {
    r = run::Run(*spec, o);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::printf("\n");
  if (!r.ok()) {
    if (live) live->Finish({}, "null");
    const std::string& m = r.error().message;
    if (m.rfind(run::kRefusedCheckpoint, 0) == 0) {
      std::fprintf(stderr, "fast run: %s\n", m.substr(run::kRefusedCheckpoint.size()).c_str());
      return 2;
    }
    std::fprintf(stderr, "fast run: %s\n", m.c_str());
    if (m == "interrupted") return 130;
    return r.error().key == "--out" ? 2 : 1;  // a run directory refused: a usage error
  }
  PrintSummary(
      *r, o.out_dir,
      a.processes ? fmt::format(", {} spacecraft processes, {:.3f} s wall in all", r->spacecraft.size(), wall)
                  : std::string());
  // The report reads the CSV telemetry; an HDF5 run has none.
  const int report = a.telemetry_format == "hdf5" ? 0 : WriteReport(o.out_dir);
  if (live) {
    live->Finish(o.out_dir, run::SummaryJson(*r));
    const auto st = live->stats();
    const double span = st.last_frame_wall_s - st.first_frame_wall_s;
    std::printf("viewer: %lld frames sent (%.1f per second of wall time), %lld document frames\n",
                static_cast<long long>(st.frames_sent),
                span > 0 ? static_cast<double>(st.frames_sent - 1) / span : 0.0,
                static_cast<long long>(st.doc_frames));
    if (a.view_keep) {
      std::printf("viewer: the run is over; serving %s until Ctrl-C\n", live->url().c_str());
      std::fflush(stdout);
      while (!g_stop.load()) ::usleep(100'000);
    }
  }
  // Ctrl-C (SIGINT, SIGTERM): a whole run directory up to where it stopped, and the shell's 130.
  if (r->ended == "interrupted") {
    std::fprintf(stderr, "%s",
                 fmt::format("fast run: interrupted at {} s simulated; {} holds the run up to then\n",
                             r->duration_s, o.out_dir.string())
                     .c_str());
    return 130;
  }
  return report;
}

int SpacecraftMain(const RunArgs& a) {
  // Started by `fast run --processes`: die with it. Our flight software dies with us.
  if (!run::FollowSupervisor(SIGTERM)) return 1;
  ::setenv(run::kSupervisorEnv, std::to_string(::getpid()).c_str(), 1);
  // Resuming: the process's own checkpoint of a split run's checkpoint directory.
  std::optional<run::ResumePoint> from;
  core::Result<scenario::FormationSpec> spec =
      core::Error{"fast spacecraft: a scenario file or --resume is needed"};
  if (!a.resume.empty()) {
    auto r = run::OpenCheckpoint(a.resume);
    if (!r.ok()) {
      std::fprintf(stderr, "fast spacecraft %s: %s\n", a.name.c_str(),
                   r.error().message.substr(run::kRefusedCheckpoint.size()).c_str());
      return 2;
    }
    if (r->process != a.name) {
      std::fprintf(stderr, "fast spacecraft %s: %s is not this spacecraft's checkpoint\n", a.name.c_str(),
                   a.resume.c_str());
      return 2;
    }
    spec = r->spec;
    from = std::move(*r);
  } else if (!a.scenario.empty()) {
    spec = Load(a.scenario);
  }
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.error().message.c_str());
    return 2;
  }
  run::RunOptions o = Options(a, *spec);
  // Shared with the run's other processes: created and checked writable, never refused or cleaned.
  run::RunDirPolicy shared;
  shared.shared = true;
  if (auto d = run::PrepareRunDir(o.out_dir, shared); !d.ok()) {
    std::fprintf(stderr, "fast spacecraft %s: %s\n", a.name.c_str(), d.message().c_str());
    return 2;
  }
  CatchStopSignals();
  run::SpacecraftProcessOptions p;
  p.name = a.name;
  p.server = a.server;
  p.run = a.run;
  p.host_id = a.host_id;
  p.connect_timeout_ns = static_cast<std::int64_t>(a.connect_timeout_s * 1e9);
  p.peer_timeout_ns = static_cast<std::int64_t>(a.peer_timeout_s * 1e9);
  p.view_feed = a.view_feed;
  if (a.progress_lines > 0) {
    p.progress_lines = true;
    o.progress_period_s = a.progress_lines;
  }
  // Test hook: FAST_TEST_ABORT_SPACECRAFT=NAME:TICK kills the process of NAME at that tick.
  if (const char* hook = std::getenv("FAST_TEST_ABORT_SPACECRAFT")) {
    const std::string h = hook;
    const auto colon = h.rfind(':');
    if (colon != std::string::npos && h.substr(0, colon) == a.name)
      p.abort_at_tick = std::strtoll(h.c_str() + colon + 1, nullptr, 10);
  }
  auto r = run::RunSpacecraft(*spec, o, p, from ? &from->checkpoint : nullptr);
  if (!r.ok()) {
    std::fprintf(stderr, "fast spacecraft %s: %s\n", a.name.c_str(), r.error().message.c_str());
    return r.error().message == "interrupted" ? 130 : 1;
  }
  const auto& s = r->spacecraft.at(0);
  std::printf(
      "spacecraft '%s' of %s seed %llu: %lld ticks, %g s simulated in %.3f s wall (%.1fx real time), "
      "%lld windows; telemetry sha256 %s; part %s\n",
      s.name.c_str(), r->scenario.c_str(), static_cast<unsigned long long>(r->seed),
      static_cast<long long>(s.ticks), r->duration_s, r->wall_s, r->realtime_factor,
      static_cast<long long>(r->windows), r->telemetry_sha256.c_str(),
      (o.out_dir / "parts" / (s.name + ".json")).string().c_str());
  return 0;
}

int MergeMain(const std::string& dir) {
  auto r = run::MergeRun(dir);
  if (!r.ok()) {
    std::fprintf(stderr, "fast merge: %s\n", r.error().message.c_str());
    return 1;
  }
  PrintSummary(*r, dir, ", merged");
  return WriteReport(dir);
}

// One word for bash (single quotes).
std::string Quote(const std::string& w) {
  if (!w.empty() &&
      w.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-./:=,@") ==
          std::string::npos)
    return w;
  std::string q = "'";
  for (char c : w) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct LaunchArgs {
  RunArgs run;
  std::vector<std::string> hosts;  // spacecraft i on hosts[i % n]; "local" or none: this host
};

// `fast launch`: a bash script that runs the scenario over several hosts by ssh (fast server here,
// one fast spacecraft per spacecraft on its host), gathers the parts and merges them.
int LaunchMain(const LaunchArgs& l) {
  const RunArgs& a = l.run;
  auto spec = Load(a.scenario);
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.error().message.c_str());
    return 2;
  }
  std::error_code ec;
  const std::string cwd = std::filesystem::current_path(ec).string();
  const std::string scen = std::filesystem::absolute(a.scenario).string();
  const std::string out = std::filesystem::absolute(a.out.empty() ? std::filesystem::path("runs") / spec->name
                                                                  : std::filesystem::path(a.out))
                              .string();
  const std::string run = a.run.empty() ? spec->name : a.run;
  std::string common = fmt::format("--server {} --out {} --run {}", Quote(a.server), Quote(out), Quote(run));
  if (a.duration > 0) common += fmt::format(" --duration {}", a.duration);
  if (a.seed >= 0) common += fmt::format(" --seed {}", a.seed);
  if (!a.timing.empty()) common += " --timing " + a.timing;
  if (a.fsw_processes) common += " --fsw-processes";
  // Real time: the server here is the head node, sending the PPS once every process listens.
  const bool realtime =
      a.mode == "realtime" || (a.mode.empty() && spec->timing.mode == scenario::TimingSpec::Mode::kRealtime);
  std::string head;
  if (realtime) {
    common += " --mode realtime";
    head = fmt::format(" --pps-run {} --pps-consumers {} --pps-run-period-ms {}", Quote(run),
                       spec->spacecraft.size(), std::llround(spec->timing.pps_period_s * 1000));
  }
  std::string s = fmt::format(
      "#!/usr/bin/env bash\n"
      "# Written by fast launch: scenario '{}' ({} spacecraft), one `fast spacecraft` per spacecraft\n"
      "# joined by the HYDRA server at {}, started here (this host must be reachable there).\n"
      "# Every host needs this build and the scenario and vehicle files at the same paths; set FAST to\n"
      "# the fast executable if it is elsewhere on them.\n"
      "# The server's run token (declarations and run control need it) goes to each process through\n"
      "# an owner-only file here and through ssh's standard input there, never on a command line.\n"
      "set -uo pipefail\nFAST=${{FAST:-{}}}\ncd {}\n"
      "token=$(mktemp) || exit 1\n"
      "\"$FAST\" server --listen {} --pps-period-ms 0 --token-file \"$token\"{} & server=$!\n"
      "trap 'kill $server 2>/dev/null; rm -f \"$token\"' EXIT\n"
      "for i in $(seq 100); do [ -s \"$token\" ] && break; sleep 0.1; done\n"
      "[ -s \"$token\" ] || {{ echo 'fast launch: the server wrote no run token' >&2; exit 1; }}\n"
      "export FAST_HYDRA_TOKEN_FILE=\"$token\"\npids=()\n",
      spec->name, spec->spacecraft.size(), a.server, Quote(SelfExe()), Quote(cwd), Quote(a.server), head);
  std::vector<std::string> remote;
  for (std::size_t i = 0; i < spec->spacecraft.size(); ++i) {
    const std::string host = l.hosts.empty() ? "local" : l.hosts[i % l.hosts.size()];
    const std::string cmd = fmt::format("\"$FAST\" spacecraft {} --name {} {}", Quote(scen),
                                        Quote(spec->spacecraft[i].name), common);
    if (host == "local") {
      s += cmd + " & pids+=($!)\n";
    } else {
      s += fmt::format(
          "ssh {} \"read -r FAST_HYDRA_TOKEN && export FAST_HYDRA_TOKEN && cd {} && $FAST spacecraft {} "
          "--name {} "
          "{}\" < \"$token\" & pids+=($!)\n",
          Quote(host), Quote(cwd), Quote(scen), Quote(spec->spacecraft[i].name), common);
      if (std::find(remote.begin(), remote.end(), host) == remote.end()) remote.push_back(host);
    }
  }
  s += "status=0\nfor p in \"${pids[@]}\"; do wait \"$p\" || status=1; done\n";
  s += fmt::format("mkdir -p {}\n", Quote(out));
  for (const auto& h : remote) s += fmt::format("rsync -a {}:{}/ {}/\n", Quote(h), Quote(out), Quote(out));
  s += fmt::format("\"$FAST\" merge {} || status=1\nexit $status\n", Quote(out));
  std::printf("%s", s.c_str());
  return 0;
}

void AddScenarioOptions(CLI::App* cmd, RunArgs& a, bool scenario_required = true) {
  auto* scen = cmd->add_option("scenario", a.scenario, "Scenario file (YAML)")->check(CLI::ExistingFile);
  if (scenario_required) scen->required();
  cmd->add_option("--out", a.out, "Run directory (default runs/<scenario name>)");
  cmd->add_option("--duration", a.duration, "Simulated seconds (default: the scenario's)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", a.seed, "Run seed (default: the scenario's)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--timing", a.timing, "global | local (default: the scenario's)")
      ->check(CLI::IsMember({"global", "local"}));
  cmd->add_flag("--fsw-processes", a.fsw_processes,
                "Run every flight-software program as its own process (fast fsw), not as a thread");
  cmd->add_option("--interfaces", a.interfaces, "Directory of reflective-memory interface files");
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Run a scenario and write its run directory");
  AddScenarioOptions(cmd, *a, false);
  cmd->add_option("--checkpoint-every", a->checkpoint_every,
                  "Write a checkpoint into RUN_DIR/checkpoints/ every this many simulated seconds (lockstep)")
      ->check(CLI::PositiveNumber);
  cmd->add_option(
         "--resume", a->resume,
         "Continue the run of a checkpoint (RUN_DIR/checkpoints/tNNNms.ckpt; with --processes a split "
         "run's directory RUN_DIR/checkpoints/tNNNms) to its end; --out default: that run directory")
      ->check(CLI::ExistingPath);
  cmd->add_option("--telemetry-format", a->telemetry_format,
                  "csv: telemetry/<spacecraft>.csv; hdf5: telemetry/telemetry.h5, a dataset per spacecraft "
                  "(no report.html)")
      ->check(CLI::IsMember({"csv", "hdf5"}))
      ->capture_default_str();
  cmd->add_flag("--overwrite", a->overwrite,
                "Replace an existing run directory: a FAST run directory that is not empty is cleaned first "
                "(without it, such a directory is refused)");
  cmd->add_option("--mode", a->mode, "lockstep | realtime (default: the scenario's)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  cmd->add_option(
         "--threads", a->threads,
         "Worker threads (default: lockstep one per 8 spacecraft up to one per core; real time one per core)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--processes", a->processes,
                "One process per spacecraft (fast spacecraft) joined by a HYDRA server on loopback, as on "
                "several hosts (lockstep only)");
  cmd->add_flag("--view", a->view,
                "Serve the viewer live while the run goes (prints 'viewer: URL'); pause, resume and stop "
                "from the page");
  cmd->add_option("--view-port", a->view_port, "--view: TCP port (0: chosen)")->check(CLI::Range(0, 65535));
  cmd->add_option("--view-address", a->view_address, "--view: address to listen on (default loopback only)");
  cmd->add_option("--view-pace", a->view_pace,
                  "--view: simulated seconds per wall second (1: real time, 0: as fast as it runs)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--view-keep", a->view_keep, "--view: keep serving after the run ends, until Ctrl-C");
  cmd->callback([a] { std::exit(RunMain(*a)); });

  auto s = std::make_shared<RunArgs>();
  CLI::App* sc = app.add_subcommand(
      "spacecraft",
      "Run one spacecraft of a scenario, joined to the others' processes through a HYDRA server");
  AddScenarioOptions(sc, *s, false);
  sc->add_option("--name", s->name, "The spacecraft to run")->required();
  sc->add_option(
        "--checkpoint-every", s->checkpoint_every,
        "Write this spacecraft's checkpoint into RUN_DIR/checkpoints/tNNNms/NAME.ckpt every this many "
        "simulated seconds")
      ->check(CLI::PositiveNumber);
  sc->add_option("--resume", s->resume, "Continue from this spacecraft's file of a split run's checkpoint")
      ->check(CLI::ExistingFile);
  sc->add_option("--server", s->server, "HYDRA server host:port")->capture_default_str();
  sc->add_option("--mode", s->mode,
                 "lockstep | realtime (real time: paced by this host's clock from the head node's PPS epoch)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  sc->add_option("--run", s->run,
                 "Run name shared by the processes of one run (HYDRA names; default: the scenario's name)");
  sc->add_option("--host-id", s->host_id,
                 "Host identity told to HYDRA (default: boot id and network namespace)");
  sc->add_option("--connect-timeout", s->connect_timeout_s, "Seconds to wait for every process to join")
      ->capture_default_str();
  sc->add_option("--peer-timeout", s->peer_timeout_s, "Seconds a silent peer process is waited for")
      ->capture_default_str();
  sc->add_option("--progress-lines", s->progress_lines,
                 "Print 'progress' lines every this many simulated seconds (for fast run --processes)");
  sc->add_flag(
      "--view-feed", s->view_feed,
      "Publish the telemetry rows and ISC records for a live view (for fast run --processes --view)");
  sc->callback([s] { std::exit(SpacecraftMain(*s)); });

  auto l = std::make_shared<LaunchArgs>();
  CLI::App* launch = app.add_subcommand(
      "launch", "Print a bash script that runs a scenario over several hosts (ssh) and merges the parts");
  AddScenarioOptions(launch, l->run);
  launch->add_option("--server", l->run.server, "HYDRA server address the hosts reach (this host)")
      ->required();
  launch->add_option("--hosts", l->hosts, "Host of each spacecraft in order, cycled (local: this host)")
      ->delimiter(',');
  launch->add_option("--run", l->run.run, "Run name (default: the scenario's name)");
  launch
      ->add_option("--mode", l->run.mode,
                   "lockstep | realtime (default: the scenario's; realtime: the server sends the PPS)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  launch->callback([l] { std::exit(LaunchMain(*l)); });

  auto dir = std::make_shared<std::string>();
  CLI::App* merge = app.add_subcommand(
      "merge", "Merge the spacecraft processes' parts in a run directory into summary.json and events.jsonl");
  merge->add_option("dir", *dir, "Run directory holding parts/ and telemetry/ of every process")
      ->required()
      ->check(CLI::ExistingDirectory);
  merge->callback([dir] { std::exit(MergeMain(*dir)); });
}

}  // namespace fast::apps
