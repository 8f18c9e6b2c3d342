#include "run_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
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
};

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
  auto r = run::Run(*spec, o);
  if (!r.ok()) {
    std::fprintf(stderr, "fast run: %s\n", r.error().message.c_str());
    return 1;
  }
  std::printf(
      "%s", fmt::format(
                "scenario {} seed {}: {} ({} timing), {} s simulated in {:.3f} s wall ({:.1f}x real time)\n",
                r->scenario, r->seed, r->mode, r->timing, r->duration_s, r->wall_s, r->realtime_factor)
                .c_str());
  std::printf("%s", fmt::format("{:<16} {:>8} {:>11} {:>18}\n", "spacecraft", "ticks", "interrupts",
                                "propellant used kg")
                        .c_str());
  for (const auto& s : r->spacecraft)
    std::printf("%s", fmt::format("{:<16} {:>8} {:>11} {:>18.6f}\n", s.name, s.ticks, s.interrupts,
                                  s.propellant_used_kg)
                          .c_str());
  std::printf("%s",
              fmt::format("clock sync: integrator time within {:.1f} us of true time, spread {:.1f} us\n",
                          r->max_offset_estimate_error_s * 1e6, r->event_skew_s * 1e6)
                  .c_str());
  std::printf("%s",
              fmt::format("telemetry_sha256 {}\nrun directory: {}\n", r->telemetry_sha256, o.out_dir.string())
                  .c_str());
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
  cmd->callback([a] { std::exit(RunMain(*a)); });
}

}  // namespace fast::apps
