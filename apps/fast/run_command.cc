#include "run_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "fast/run/run.h"

namespace fast::apps {
namespace {

struct RunArgs {
  std::string scenario;
  std::string out;
  double duration = 0;
  long long seed = -1;
  std::string mode, timing;
  int threads = 0;
  bool fsw_processes = false;
};

std::string Fixed(double v, int digits, const char* unit) {
  return v < 0 ? std::string("-") : fmt::format("{:.{}f}{}", v, digits, unit);
}

int RunMain(const RunArgs& a) {
  auto spec = scenario::LoadScenario(a.scenario);
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.error().message.c_str());
    return 2;
  }
  run::RunOptions o;
  o.out_dir = a.out.empty() ? std::filesystem::path("runs") / spec->name : std::filesystem::path(a.out);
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
  std::error_code ec;
  o.fsw_process_host = std::filesystem::read_symlink("/proc/self/exe", ec).string();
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
  auto r = run::Run(*spec, o);
  if (tty) std::printf("\n");
  if (!r.ok()) {
    std::fprintf(stderr, "fast run: %s\n", r.error().message.c_str());
    return 1;
  }
  std::string out = fmt::format(
      "scenario {} seed {}: {} ({} timing), {} s simulated in {:.3f} s wall ({:.1f}x real time)\n",
      r->scenario, r->seed, r->mode, r->timing, r->duration_s, r->wall_s, r->realtime_factor);
  out += fmt::format("{:<14} {:>9} {:>11} {:>14} {:>12} {:>14} {:>8}\n", "spacecraft", "ticks", "interrupts",
                     "propellant kg", "FSW missed", "max radius m", "wall");
  for (const auto& s : r->spacecraft)
    out +=
        fmt::format("{:<14} {:>9} {:>11} {:>14.4f} {:>12} {:>14.3f} {:>8}\n", s.name, s.ticks, s.interrupts,
                    s.propellant_used_kg, s.fsw ? std::to_string(s.fsw_missed_interrupts) : "-",
                    s.max_radius_m, s.reached_wall ? "REACHED" : "no");
  if (r->formation)
    out += fmt::format(
        "formation error after {} s: rms {:.2f} cm, max {:.2f} cm, final {:.2f} cm ({} samples)\n",
        r->settling_s, r->formation_rms_error_m * 100, r->formation_max_error_m * 100,
        r->formation_final_error_m * 100, r->formation_samples);
  out +=
      fmt::format("isc: {} sent, {} delivered, {} dropped\n", r->isc_sent, r->isc_delivered, r->isc_dropped);
  out += fmt::format(
      "clock sync: offset estimates within {} of truth ({} checked), synchronised starts within {} ({} "
      "events); integrator time within {:.1f} us of true time\n",
      Fixed(r->max_offset_estimate_error_s * 1e6, 1, " us"), r->offset_estimates,
      Fixed(r->event_skew_s * 1e3, 3, " ms"), r->synchronised_events, r->max_integrator_time_error_s * 1e6);
  out += fmt::format("telemetry_sha256 {}\nrun directory: {}\n", r->telemetry_sha256, o.out_dir.string());
  std::printf("%s", out.c_str());
  return 0;
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Run a scenario and write its run directory");
  cmd->add_option("scenario", a->scenario, "Scenario file (YAML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Run directory (default runs/<scenario name>)");
  cmd->add_option("--duration", a->duration, "Simulated seconds (default: the scenario's)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", a->seed, "Run seed (default: the scenario's)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--mode", a->mode, "lockstep | realtime (default: the scenario's)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  cmd->add_option("--timing", a->timing, "global | local (default: the scenario's)")
      ->check(CLI::IsMember({"global", "local"}));
  cmd->add_option("--threads", a->threads, "Lockstep worker threads (default: one per core)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--fsw-processes", a->fsw_processes,
                "Run every flight-software program as its own process (fast fsw), not as a thread");
  cmd->callback([a] { std::exit(RunMain(*a)); });
}

}  // namespace fast::apps
