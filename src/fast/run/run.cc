#include "fast/run/run.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <system_error>
#include <thread>

#include "fast/devices/actuators.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/formation.h"
#include "fast/spacecraft/isc_links.h"
#include "fast/telemetry/telemetry.h"

namespace fast::run {
namespace {

using core::SimTime;
namespace fs = std::filesystem;

}  // namespace

scenario::FormationSpec Resolve(const scenario::FormationSpec& spec, const RunOptions& o) {
  scenario::FormationSpec r = spec;
  if (o.duration_s) r.duration_s = *o.duration_s;
  if (o.seed) r.seed = *o.seed;
  if (o.mode) r.timing.mode = *o.mode;
  if (o.timing) r.timing.timing = *o.timing;
  return r;
}

core::Result<RunSummary> Run(const scenario::FormationSpec& in, const RunOptions& o) {
  const scenario::FormationSpec spec = Resolve(in, o);
  const SimTime duration = SimTime::FromSeconds(spec.duration_s);
  if (duration.ns <= 0 || duration.ns % core::kTick.ns != 0)
    return core::Error{fmt::format("duration {} s must be a positive whole number of ms", spec.duration_s)};
  for (const auto& s : spec.spacecraft)
    if (!s.fsw.program.empty())
      return core::Error{fmt::format("spacecraft '{}': flight software '{}' cannot be hosted yet (issue 6)",
                                     s.name, s.fsw.program)};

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

  auto started = f.Start();
  if (!started.ok()) return started.error();
  RunSummary sum;
  sum.scenario = spec.name;
  sum.seed = spec.seed;
  sum.duration_s = spec.duration_s;
  sum.timing = spacecraft::TimingName(scenario::ToSpacecraftTiming(spec.timing.timing));
  const std::int64_t t0 = spacecraft::MonotonicNs();
  if (spec.timing.mode == scenario::TimingSpec::Mode::kLockstep) {
    sum.mode = "lockstep";
    auto s = f.RunLockstep(duration);
    if (!s.ok()) return s.error();
  } else {
    sum.mode = "realtime";
    spacecraft::RealtimeReport rep;
    auto s = f.RunRealtime(duration, &rep);
    if (!s.ok()) return s.error();
    sum.overruns = rep.overruns;
    sum.lateness_p99_us = rep.lateness.p99_us;
  }
  sum.wall_s = static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
  sum.realtime_factor = spec.duration_s / sum.wall_s;
  sum.windows = f.exchange_stats().windows;
  sum.isc_dropped = f.exchange_stats().dropped;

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
    std::size_t k = 0;
    for (const auto& d : created[static_cast<std::size_t>(i)]) {
      if (auto* t = dynamic_cast<devices::Thruster*>(d.get()))
        ss.propellant_used_kg += propellant0[static_cast<std::size_t>(i)][k++] - t->Propellant(sc.system());
      for (const auto& e : d->fault_log())
        events.Add({e.time.ns, sc.name(), e.started ? "fault_start" : "fault_end",
                    fmt::format("{{\"device\": {}, \"fault\": {}}}", telemetry::JsonString(d->name()),
                                telemetry::JsonString(devices::FaultKindName(e.kind)))});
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
  // Time frames: every spacecraft's rows are at the same tick indices.
  const std::size_t rows = f.size() ? f.at(0).telemetry().rows() : 0;
  for (std::size_t r = 0; r < rows; ++r) {
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i < f.size(); ++i) {
      const auto& t = f.at(i).telemetry();
      if (r >= t.rows()) continue;
      const double err = static_cast<double>(t.times[r * 5 + 3] - t.times[r * 5 + 1]) * 1e-9;
      sum.max_offset_estimate_error_s = std::max(sum.max_offset_estimate_error_s, std::abs(err));
      lo = std::min(lo, err);
      hi = std::max(hi, err);
    }
    if (hi >= lo) sum.event_skew_s = std::max(sum.event_skew_s, hi - lo);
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
  std::string sc;
  for (std::size_t i = 0; i < s.spacecraft.size(); ++i) {
    const auto& x = s.spacecraft[i];
    sc += fmt::format(
        "    {{\"name\": {}, \"propellant_used_kg\": {}, \"ticks\": {}, \"interrupts\": {}, "
        "\"messages_sent\": {}, "
        "\"messages_delivered\": {}}}{}\n",
        JsonString(x.name), JsonNumber(x.propellant_used_kg), x.ticks, x.interrupts, x.messages_sent,
        x.messages_delivered, i + 1 < s.spacecraft.size() ? "," : "");
  }
  return fmt::format(
      "{{\n  \"scenario\": {},\n  \"seed\": {},\n  \"mode\": {},\n  \"timing\": {},\n  \"duration_s\": {},\n"
      "  \"wall_s\": {},\n  \"realtime_factor\": {},\n  \"overruns\": {},\n  \"lateness_p99_us\": {},\n"
      "  \"spacecraft\": [\n{}  ],\n  \"isc\": {{\"sent\": {}, \"delivered\": {}, \"dropped\": {}}},\n"
      "  \"clock_sync\": {{\"max_offset_estimate_error_s\": {}, \"event_skew_s\": {}}},\n  \"windows\": {},\n"
      "  \"telemetry_sha256\": {}\n}}\n",
      JsonString(s.scenario), s.seed, JsonString(s.mode), JsonString(s.timing), JsonNumber(s.duration_s),
      JsonNumber(s.wall_s), JsonNumber(s.realtime_factor), s.overruns, JsonNumber(s.lateness_p99_us), sc,
      s.isc_sent, s.isc_delivered, s.isc_dropped, JsonNumber(s.max_offset_estimate_error_s),
      JsonNumber(s.event_skew_s), s.windows, JsonString(s.telemetry_sha256));
}

}  // namespace fast::run
