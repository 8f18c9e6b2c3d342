#include "fast/run/run.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <system_error>
#include <thread>

#include "fast/devices/actuators.h"
#include "fast/run/fsw_hosting.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/formation.h"
#include "fast/spacecraft/isc_links.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {

using core::SimTime;
using math::Vec3;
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

// Root body origins of every spacecraft at the formation samples.
struct Track {
  std::vector<std::int64_t> true_ns;
  std::vector<Vec3> p;
};

// The true time at which `clock` reads `sclk` (fine count), by bisection over [0, hi].
SimTime TrueTimeOfSclk(const sclk::Sclk& clock, SimTime sclk, SimTime hi) {
  std::int64_t lo = 0, up = hi.ns;
  while (up - lo > 1) {
    const std::int64_t mid = lo + (up - lo) / 2;
    if (clock.Fine(SimTime{mid}) < sclk) {
      lo = mid;
    } else {
      up = mid;
    }
  }
  return SimTime{up};
}

int Column(const spacecraft::Telemetry& t, const std::string& name) {
  for (std::size_t c = 0; c < t.columns.size(); ++c)
    if (t.columns[c] == name) return static_cast<int>(c);
  return -1;
}

// Formation error of sample r (same index on every track); < 0 if a track lacks it.
double FormationError(const scenario::FormationSpec& spec, const std::vector<Track>& tracks, std::size_t r) {
  const auto& plan = spec.formation;
  const auto L = static_cast<std::size_t>(plan.leader);
  for (const auto& t : tracks)
    if (r >= t.p.size()) return -1;
  const auto ref = plan.Reference(static_cast<double>(tracks[L].true_ns[r]) * 1e-9);
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (i == L) continue;
    const Vec3 e = (tracks[i].p[r] - tracks[L].p[r]) - (ref[i] - ref[L]);
    sum += e.squaredNorm();
    ++n;
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

core::Result<RunSummary> Run(const scenario::FormationSpec& in, const RunOptions& o) {
  const scenario::FormationSpec spec = Resolve(in, o);
  const SimTime duration = SimTime::FromSeconds(spec.duration_s);
  if (duration.ns <= 0 || duration.ns % core::kTick.ns != 0)
    return core::Error{fmt::format("duration {} s must be a positive whole number of ms", spec.duration_s)};
  const bool lockstep = spec.timing.mode == scenario::TimingSpec::Mode::kLockstep;

  spacecraft::FormationOptions fo;
  fo.threads =
      o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  fo.fifo = o.realtime_fifo;
  spacecraft::Formation f(fo);
  for (const auto& s : spec.spacecraft) {
    auto sc = scenario::MakeSpacecraft(spec, s);
    if (!sc.ok()) return sc.error();
    auto added = f.Add(std::move(*sc));
    if (!added.ok()) return added.error();
  }
  // ISC links (light time from each spacecraft's first node as published at exchanges).
  spacecraft::IscLinks* links = nullptr;
  std::unique_ptr<spacecraft::BoardPositions> positions;
  if (!spec.isc.empty()) {
    std::vector<std::string> nodes;
    for (const auto& s : spec.spacecraft) nodes.push_back(s.model->node(0).name);
    auto pos = spacecraft::BoardPositions::Create(f.board(), nodes);
    if (!pos.ok()) return pos.error();
    positions = std::move(*pos);
    auto l = spacecraft::IscLinks::FromScenario(spec, positions.get());
    if (!l.ok()) return core::Error{fmt::format("{}: {}", spec.file, l.error().message)};
    links = l->get();
    f.SetLinks(std::move(*l));
  }
  // Devices after every spacecraft is in the formation, so relative sensors resolve their targets.
  std::vector<std::vector<std::shared_ptr<devices::Device>>> created(spec.spacecraft.size());
  for (std::size_t i = 0; i < spec.spacecraft.size(); ++i) {
    const auto& s = spec.spacecraft[i];
    auto& sc = f.at(static_cast<int>(i));
    auto devs = scenario::CreateDevices(s.devices, sc.system(), spec.seed, s.id, sc.devices(), &f.board());
    if (!devs.ok()) return core::Error{fmt::format("spacecraft '{}': {}", s.name, devs.error().message)};
    created[i] = std::move(*devs);
    auto faults = scenario::ScheduleFaults(spec, static_cast<int>(i), created[i]);
    if (!faults.ok()) return faults.error();
  }
  for (std::size_t i = 0; i < spec.spacecraft.size(); ++i)
    for (const auto& s : spec.spacecraft[i].devices)
      if (s.enabled && !s.target_spacecraft.empty()) f.AddCoupling(core::kTick * s.config.rate.divider);
  std::vector<std::vector<double>> propellant0(spec.spacecraft.size());
  for (std::size_t i = 0; i < created.size(); ++i)
    for (const auto& d : created[i])
      if (auto* t = dynamic_cast<devices::Thruster*>(d.get()))
        propellant0[i].push_back(t->Propellant(f.at(static_cast<int>(i)).system()));

  // Flight software (its bridges add telemetry columns: before the spacecraft start).
  FswHostOptions ho;
  ho.run_id = fmt::format("r{}", ::getpid());
  ho.lockstep = lockstep;
  ho.interfaces_dir = o.interfaces_dir;
  ho.process_host = o.fsw_process_host;
  ho.force_processes = o.fsw_processes;
  std::vector<spacecraft::Spacecraft*> scs;
  for (int i = 0; i < f.size(); ++i) scs.push_back(&f.at(i));
  auto host = FswHost::Start(spec, scs, ho);
  if (!host.ok()) return host.error();

  // Formation samples (root body origins at the start of every formation_rate tick).
  std::vector<Track> tracks(spec.spacecraft.size());
  const int fdiv = spec.telemetry.formation_rate_divider;
  const std::size_t est_samples = static_cast<std::size_t>(duration.ns / (core::kTick.ns * fdiv)) + 2;
  for (int i = 0; i < f.size(); ++i) {
    Track* tr = &tracks[static_cast<std::size_t>(i)];
    tr->true_ns.reserve(est_samples);
    tr->p.reserve(est_samples);
    f.at(i).On(spacecraft::Phase::kSensorsWritten, [tr, fdiv](spacecraft::TickContext& c) {
      if (c.tick % fdiv != 0) return;
      tr->true_ns.push_back(c.true_time.ns);
      tr->p.push_back(c.sc.system().workspace().body[0].T_WB.p);
    });
  }

  auto started = f.Start();
  if (!started.ok()) return started.error();
  RunSummary sum;
  sum.scenario = spec.name;
  sum.seed = spec.seed;
  sum.duration_s = spec.duration_s;
  sum.timing = spacecraft::TimingName(scenario::ToSpacecraftTiming(spec.timing.timing));
  const std::int64_t t0 = spacecraft::MonotonicNs();
  auto report_progress = [&](SimTime at) {
    if (!o.progress) return;
    Progress p;
    p.sim_s = at.seconds();
    p.duration_s = spec.duration_s;
    p.wall_s = static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
    if (spec.formation.present) {
      std::size_t n = tracks[0].p.size();
      for (const auto& t : tracks) n = std::min(n, t.p.size());
      if (n > 0) p.formation_error_m = FormationError(spec, tracks, n - 1);
    }
    o.progress(p);
  };
  if (lockstep) {
    sum.mode = "lockstep";
    // In chunks, so progress can be shown between them (the windows do not depend on the chunks).
    const std::int64_t chunk =
        o.progress ? std::max<std::int64_t>(core::kTick.ns, SimTime::FromSeconds(o.progress_period_s).ns)
                   : duration.ns;
    for (SimTime at{0}; at < duration;) {
      at = SimTime{std::min(duration.ns, at.ns + chunk)};
      auto s = f.RunLockstep(at);
      if (!s.ok()) return s.error();
      report_progress(at);
    }
  } else {
    sum.mode = "realtime";
    spacecraft::RealtimeReport rep;
    auto s = f.RunRealtime(duration, &rep);
    if (!s.ok()) return s.error();
    sum.overruns = rep.overruns;
    sum.lateness_p99_us = rep.lateness.p99_us;
    report_progress(duration);
  }
  sum.wall_s = static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
  sum.realtime_factor = spec.duration_s / sum.wall_s;
  sum.windows = f.exchange_stats().windows;
  sum.isc_dropped = f.exchange_stats().dropped;
  (*host)->Stop();

  // Outputs.
  std::error_code ec;
  fs::create_directories(o.out_dir / "telemetry", ec);
  if (ec)
    return core::Error{
        fmt::format("{}: cannot create: {}", (o.out_dir / "telemetry").string(), ec.message())};
  telemetry::Sha256 digest;
  telemetry::EventLog events;
  for (int i = 0; i < f.size(); ++i) {
    const auto& sc = f.at(i);
    auto w = telemetry::WriteCsv(o.out_dir / "telemetry" / (sc.name() + ".csv"), sc.telemetry(), &digest);
    if (!w.ok()) return w.error();
    SpacecraftSummary ss;
    ss.name = sc.name();
    ss.ticks = sc.next_tick();
    ss.interrupts = sc.interrupts();
    ss.messages_sent = sc.sent();
    ss.messages_delivered = sc.delivered();
    ss.fsw = (*host)->hosts(i);
    ss.fsw_missed_interrupts = (*host)->missed_interrupts(i);
    for (const auto& e : (*host)->events(i))
      events.Add({e.true_ns, sc.name(), e.kind,
                  fmt::format("{{\"message\": {}}}", telemetry::JsonString(e.message))});
    std::size_t k = 0;
    for (const auto& d : created[static_cast<std::size_t>(i)]) {
      if (auto* t = dynamic_cast<devices::Thruster*>(d.get()))
        ss.propellant_used_kg += propellant0[static_cast<std::size_t>(i)][k++] - t->Propellant(sc.system());
      for (const auto& e : d->fault_log())
        events.Add({e.time.ns, sc.name(), e.started ? "fault_start" : "fault_end",
                    fmt::format("{{\"device\": {}, \"fault\": {}}}", telemetry::JsonString(d->name()),
                                telemetry::JsonString(devices::FaultKindName(e.kind)))});
    }
    // The wall of the room.
    const auto& tr = tracks[static_cast<std::size_t>(i)];
    for (std::size_t r = 0; r < tr.p.size(); ++r) {
      const double radius = std::hypot(tr.p[r].x(), tr.p[r].y());
      ss.max_radius_m = std::max(ss.max_radius_m, radius);
      if (spec.environment.wall_radius_m > 0 && !ss.reached_wall &&
          radius >= spec.environment.wall_radius_m) {
        ss.reached_wall = true;
        events.Add({tr.true_ns[r], sc.name(), "wall",
                    fmt::format("{{\"radius_m\": {}, \"wall_radius_m\": {}}}", telemetry::JsonNumber(radius),
                                telemetry::JsonNumber(spec.environment.wall_radius_m))});
      }
    }
    sum.spacecraft.push_back(ss);
  }
  sum.telemetry_sha256 = digest.HexDigest();
  // ISC: what the links decided; without links every message is dropped at the exchange.
  for (int a = 0; a < f.size(); ++a)
    for (int b = 0; b < f.size(); ++b)
      if (a != b && links) {
        const auto st = links->stats(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b));
        sum.isc_sent += st.sent;
        sum.isc_delivered += st.delivered;
        sum.isc_dropped += st.dropped();
      }
  if (!links)
    for (const auto& x : sum.spacecraft) sum.isc_sent += x.messages_sent;

  // Formation error.
  if (spec.formation.present) {
    sum.formation = true;
    sum.settling_s = spec.formation.settling_s;
    std::size_t n = tracks[0].p.size();
    for (const auto& t : tracks) n = std::min(n, t.p.size());
    double sq = 0;
    const auto L = static_cast<std::size_t>(spec.formation.leader);
    for (std::size_t r = 0; r < n; ++r) {
      if (static_cast<double>(tracks[L].true_ns[r]) * 1e-9 < spec.formation.settling_s) continue;
      const double e = FormationError(spec, tracks, r);
      sq += e * e;
      ++sum.formation_samples;
      sum.formation_max_error_m = std::max(sum.formation_max_error_m, e);
      sum.formation_final_error_m = e;
    }
    if (sum.formation_samples > 0)
      sum.formation_rms_error_m = std::sqrt(sq / static_cast<double>(sum.formation_samples));
  }

  // Clock sync from the flight software's telemetry.
  const SimTime horizon = duration + SimTime::FromSeconds(1);
  std::map<std::int64_t, std::vector<double>> starts;  // manoeuvre number -> true start times
  for (int i = 0; i < f.size(); ++i) {
    const auto& t = f.at(i).telemetry();
    const int valid = Column(t, "fsw.status.clock_valid");
    const int count = Column(t, "fsw.status.manoeuvres");
    const int when = Column(t, "fsw.status.manoeuvre_sclk_ns");
    const std::size_t nt = t.time_columns.size(), nc = t.columns.size();
    if (valid >= 0) {
      for (int k = 0; k < f.size() && k < 32; ++k) {
        const int col = Column(t, fmt::format("fsw.status.clock_offset_{}", k));
        if (col < 0 || k == i) continue;
        for (std::size_t r = 0; r < t.rows(); ++r) {
          const auto bits = static_cast<std::uint32_t>(t.values[r * nc + static_cast<std::size_t>(valid)]);
          if (!(bits >> k & 1u)) continue;
          const SimTime at{t.times[r * nt + 1]};
          const double truth = static_cast<double>((f.at(k).clock().Fine(at) - f.at(i).clock().Fine(at)).ns);
          const double err = (t.values[r * nc + static_cast<std::size_t>(col)] - truth) * 1e-9;
          sum.max_offset_estimate_error_s = std::max(sum.max_offset_estimate_error_s, std::abs(err));
          ++sum.offset_estimates;
        }
      }
    }
    if (count >= 0 && when >= 0) {
      double last = 0;
      for (std::size_t r = 0; r < t.rows(); ++r) {
        const double m = t.values[r * nc + static_cast<std::size_t>(count)];
        if (m <= last) continue;
        last = m;
        const SimTime s{static_cast<std::int64_t>(t.values[r * nc + static_cast<std::size_t>(when)])};
        starts[static_cast<std::int64_t>(m)].push_back(TrueTimeOfSclk(f.at(i).clock(), s, horizon).seconds());
      }
    }
  }
  for (const auto& [m, v] : starts) {
    if (v.size() < 2) continue;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    sum.event_skew_s = std::max(sum.event_skew_s, *hi - *lo);
    ++sum.synchronised_events;
  }
  // Time frames: every spacecraft's rows are at the same tick indices.
  const std::size_t rows = f.size() ? f.at(0).telemetry().rows() : 0;
  for (std::size_t r = 0; r < rows; ++r) {
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i < f.size(); ++i) {
      const auto& t = f.at(i).telemetry();
      if (r >= t.rows()) continue;
      const double err = static_cast<double>(t.times[r * 5 + 3] - t.times[r * 5 + 1]) * 1e-9;
      sum.max_integrator_time_error_s = std::max(sum.max_integrator_time_error_s, std::abs(err));
      lo = std::min(lo, err);
      hi = std::max(hi, err);
    }
    if (hi >= lo) sum.integrator_time_spread_s = std::max(sum.integrator_time_spread_s, hi - lo);
  }
  for (const auto& [path, text] :
       {std::pair{o.out_dir / "scenario.resolved.yaml", scenario::WriteResolved(spec)},
        std::pair{o.out_dir / "events.jsonl", events.Jsonl()},
        std::pair{o.out_dir / "summary.json", SummaryJson(sum)}}) {
    auto w = telemetry::WriteFile(path, text);
    if (!w.ok()) return w.error();
  }
  return sum;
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
        "\"messages_delivered\": {}, \"max_radius_m\": {}, \"reached_wall\": {}}}{}\n",
        JsonString(x.name), JsonNumber(x.propellant_used_kg), x.overruns, x.fsw ? "true" : "false",
        x.fsw_missed_interrupts, x.ticks, x.interrupts, x.messages_sent, x.messages_delivered,
        JsonNumber(x.max_radius_m), x.reached_wall ? "true" : "false",
        i + 1 < s.spacecraft.size() ? "," : "");
  }
  const std::string formation =
      s.formation ? fmt::format(
                        "{{\"rms_error_m\": {}, \"max_error_m\": {}, \"final_error_m\": {}, "
                        "\"settling_s\": {}, \"samples\": {}}}",
                        JsonNumber(s.formation_rms_error_m), JsonNumber(s.formation_max_error_m),
                        JsonNumber(s.formation_final_error_m), JsonNumber(s.settling_s), s.formation_samples)
                  : std::string("null");
  return fmt::format(
      "{{\n  \"scenario\": {},\n  \"seed\": {},\n  \"mode\": {},\n  \"timing\": {},\n  \"duration_s\": {},\n"
      "  \"wall_s\": {},\n  \"realtime_factor\": {},\n  \"overruns\": {},\n  \"lateness_p99_us\": {},\n"
      "  \"spacecraft\": [\n{}  ],\n  \"formation\": {},\n"
      "  \"isc\": {{\"sent\": {}, \"delivered\": {}, \"dropped\": {}}},\n"
      "  \"clock_sync\": {{\"max_offset_estimate_error_s\": {}, \"offset_estimates\": {}, \"event_skew_s\": "
      "{}, "
      "\"synchronised_events\": {}, \"max_integrator_time_error_s\": {}, \"integrator_time_spread_s\": "
      "{}}},\n"
      "  \"windows\": {},\n  \"telemetry_sha256\": {}\n}}\n",
      JsonString(s.scenario), s.seed, JsonString(s.mode), JsonString(s.timing), JsonNumber(s.duration_s),
      JsonNumber(s.wall_s), JsonNumber(s.realtime_factor), s.overruns, JsonNumber(s.lateness_p99_us), sc,
      formation, s.isc_sent, s.isc_delivered, s.isc_dropped, opt(s.max_offset_estimate_error_s),
      s.offset_estimates, opt(s.event_skew_s), s.synchronised_events,
      JsonNumber(s.max_integrator_time_error_s), JsonNumber(s.integrator_time_spread_s), s.windows,
      JsonString(s.telemetry_sha256));
}

}  // namespace fast::run
