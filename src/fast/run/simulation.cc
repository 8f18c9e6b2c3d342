#include "fast/run/simulation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <system_error>

#include "fast/devices/actuators.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/isc_links.h"

namespace fast::run {

using core::SimTime;
using math::Vec3;
namespace fs = std::filesystem;

namespace {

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

// Formation error of sample r: the RMS over the spacecraft other than the leader that have sample
// r (all of them, unless some were lost) of |(p_i - p_L) - (ref_i - ref_L)|; < 0 if the leader
// lacks it or no other spacecraft has it.
double FormationError(const scenario::FormationSpec& spec, const std::vector<const Track*>& tracks,
                      std::size_t r) {
  const auto& plan = spec.formation;
  const auto L = static_cast<std::size_t>(plan.leader);
  if (!tracks[L] || r >= tracks[L]->p.size()) return -1;
  const auto ref = plan.Reference(static_cast<double>(tracks[L]->true_ns[r]) * 1e-9);
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (i == L || !tracks[i] || r >= tracks[i]->p.size()) continue;
    const Vec3 e = (tracks[i]->p[r] - tracks[L]->p[r]) - (ref[i] - ref[L]);
    sum += e.squaredNorm();
    ++n;
  }
  if (n == 0) return tracks.size() == 1 ? 0.0 : -1.0;
  return std::sqrt(sum / n);
}

// The scenario's links, recording every message presented to them (isc/<sender>.csv).
class RecordingLinks final : public spacecraft::LinkModel {
 public:
  RecordingLinks(std::unique_ptr<spacecraft::LinkModel> links, std::vector<IscRecord>* out, std::mutex* mu)
      : links_(std::move(links)), out_(out), mu_(mu) {}
  bool Route(spacecraft::Message& m) override {
    const bool ok = links_->Route(m);
    std::lock_guard lock(*mu_);
    out_->push_back({m.sent_true.ns, m.from, m.to, ok, ok ? m.deliver_true.ns : -1});
    return ok;
  }
  SimTime MinDelay(std::uint32_t from, std::uint32_t to) const override { return links_->MinDelay(from, to); }

 private:
  std::unique_ptr<spacecraft::LinkModel> links_;
  std::vector<IscRecord>* out_;
  std::mutex* mu_;
};

// Samples every track has (the lost ones aside).
std::size_t CommonSamples(const std::vector<const Track*>& tracks, const std::vector<char>& lost) {
  std::size_t n = SIZE_MAX;
  for (std::size_t i = 0; i < tracks.size(); ++i)
    if (!lost[i]) n = std::min(n, tracks[i] ? tracks[i]->p.size() : 0);
  return n == SIZE_MAX ? 0 : n;
}

}  // namespace

std::vector<sclk::Sclk> ScenarioClocks(const scenario::FormationSpec& spec) {
  std::vector<sclk::Sclk> clocks;
  for (const auto& s : spec.spacecraft) {
    const auto o = scenario::SpacecraftOptionsFor(spec, s);
    auto c = sclk::Sclk::Create(o.clock, devices::StreamKey{o.seed, o.id, 0});
    // The scenario loader made each of these clocks once already and refused the scenario if one
    // failed: a failure here is a broken invariant, never a reason to use another clock.
    FAST_CHECK(c.ok(), "a clock of a loaded scenario no longer builds");
    clocks.push_back(*c);
  }
  return clocks;
}

core::Result<std::unique_ptr<Simulation>> Simulation::Build(const scenario::FormationSpec& spec,
                                                            SimulationOptions o) {
  if (!(std::abs(spec.duration_s) <= scenario::kMaxTimeSeconds))
    return core::Error{
        fmt::format("duration {} s: at most {:g} s (simulated time counts nanoseconds in 64 bits)",
                    spec.duration_s, scenario::kMaxTimeSeconds)};
  const SimTime duration = SimTime::FromSeconds(spec.duration_s);
  if (duration.ns <= 0 || duration.ns % core::kTick.ns != 0)
    return core::Error{fmt::format("duration {} s must be a positive whole number of ms", spec.duration_s)};
  for (const auto& s : spec.spacecraft)
    if (s.clock.host.on && spec.timing.mode == scenario::TimingSpec::Mode::kLockstep)
      return core::Error{
          fmt::format("spacecraft '{}': a clock with source: host runs only in real time (--mode "
                      "realtime); lockstep's time is virtual",
                      s.name),
          fmt::format("spacecraft[{}].clock.source", s.id), spec.file};
  std::unique_ptr<Simulation> sim(new Simulation());
  sim->spec_ = spec;
  const int n = static_cast<int>(spec.spacecraft.size());
  if (o.local.empty())
    for (int i = 0; i < n; ++i) sim->local_.push_back(i);
  else
    sim->local_ = o.local;
  std::vector<char> is_local(static_cast<std::size_t>(n), 0);
  for (int i : sim->local_) {
    if (i < 0 || i >= n) return core::Error{fmt::format("no spacecraft {} in the scenario", i)};
    is_local[static_cast<std::size_t>(i)] = 1;
  }
  if (static_cast<int>(sim->local_.size()) < n && !o.link)
    return core::Error{"a split formation needs a peer link"};

  spacecraft::FormationOptions fo;
  fo.threads = std::max(1, o.threads);
  fo.fifo = o.realtime_fifo;
  fo.peer_timeout_ns = o.peer_timeout_ns;
  fo.wall_origin = o.realtime_origin;
  sim->f_ = std::make_unique<spacecraft::Formation>(fo);
  spacecraft::Formation& f = *sim->f_;
  for (int i = 0; i < n; ++i) {
    const auto& s = spec.spacecraft[static_cast<std::size_t>(i)];
    if (is_local[static_cast<std::size_t>(i)]) {
      auto sc = scenario::MakeSpacecraft(spec, s);
      if (!sc.ok()) return sc.error();
      (*sc)->set_external_pps(o.external_pps);
      if (const sclk::HostTimeline* h = (*sc)->host_timeline()) {
        const auto& hp = h->host().params();
        std::fprintf(stderr, "spacecraft '%s': SCLK on the host's CLOCK_%s%s, %+g ppm dialled in; %s\n",
                     s.name.c_str(),
                     hp.timebase == sclk::HostTimebase::kMonotonic  ? "MONOTONIC"
                     : hp.timebase == sclk::HostTimebase::kRealtime ? "REALTIME"
                                                                    : "MONOTONIC_RAW",
                     hp.ntp_compensation ? " with NTP's frequency error removed" : "", hp.drift_ppm,
                     h->host().ntp().Describe().c_str());
      }
      auto added = f.Add(std::move(*sc));
      if (!added.ok()) return added.error();
    } else {
      auto added = f.AddRemote(s.id, s.name, *s.model);
      if (!added.ok()) return added.error();
    }
  }
  // ISC links (light time from each spacecraft's first node as published at exchanges).
  if (!spec.isc.empty()) {
    std::vector<std::string> nodes;
    for (const auto& s : spec.spacecraft) nodes.push_back(s.model->node(0).name);
    auto pos = spacecraft::BoardPositions::Create(f.board(), nodes);
    if (!pos.ok()) return pos.error();
    auto l = spacecraft::IscLinks::FromScenario(spec, pos->get());
    if (!l.ok()) return core::Error{fmt::format("{}: {}", spec.file, l.error().message)};
    sim->positions_ = std::move(*pos);
    f.SetLinks(std::make_unique<RecordingLinks>(std::move(*l), &sim->isc_, &sim->isc_mu_));
    sim->has_links_ = true;
  }
  // Devices after every spacecraft is in the formation, so relative sensors resolve their targets.
  sim->created_.resize(static_cast<std::size_t>(n));
  sim->propellant0_.resize(static_cast<std::size_t>(n));
  for (int i : sim->local_) {
    const auto& s = spec.spacecraft[static_cast<std::size_t>(i)];
    auto& sc = f.at(i);
    auto devs =
        scenario::CreateDevices(s.devices, sc.system(), spec.seed, s.id, sc.devices(), f.board().For(s.id));
    if (!devs.ok()) return core::Error{fmt::format("spacecraft '{}': {}", s.name, devs.error().message)};
    auto& created = sim->created_[static_cast<std::size_t>(i)];
    created = std::move(*devs);
    auto faults = scenario::ScheduleFaults(spec, i, created);
    if (!faults.ok()) return faults.error();
    for (const auto& d : created)
      if (auto* t = dynamic_cast<devices::Thruster*>(d.get()))
        sim->propellant0_[static_cast<std::size_t>(i)].push_back(t->Propellant(sc.system()));
  }
  // Every spacecraft's couplings (a relative sensor on another spacecraft), remote ones too: each
  // process then computes the same window and clusters.
  for (const auto& s : spec.spacecraft)
    for (const auto& d : s.devices)
      if (const int target = spec.FindSpacecraft(d.target_spacecraft); d.enabled && target >= 0)
        f.AddCoupling(s.id, static_cast<std::uint32_t>(target), core::kTick * d.config.rate.divider);

  // Flight software (its bridges add telemetry columns: before the spacecraft start).
  FswHostOptions ho = o.fsw;
  ho.lockstep = spec.timing.mode == scenario::TimingSpec::Mode::kLockstep;
  std::vector<spacecraft::Spacecraft*> scs(static_cast<std::size_t>(n), nullptr);
  for (int i : sim->local_) scs[static_cast<std::size_t>(i)] = &f.at(i);
  auto host = FswHost::Start(spec, scs, ho);
  if (!host.ok()) return host.error();
  sim->host_ = std::move(*host);

  // Formation samples (root body origins at the start of every formation_rate tick).
  sim->tracks_.resize(static_cast<std::size_t>(n));
  const int fdiv = spec.telemetry.formation_rate_divider;
  const std::size_t est = static_cast<std::size_t>(duration.ns / (core::kTick.ns * fdiv)) + 2;
  for (int i : sim->local_) {
    Track* tr = &sim->tracks_[static_cast<std::size_t>(i)];
    tr->true_ns.reserve(est);
    tr->p.reserve(est);
    f.at(i).On(spacecraft::Phase::kSensorsWritten, [tr, fdiv](spacecraft::TickContext& c) {
      if (c.tick % fdiv != 0) return;
      tr->true_ns.push_back(c.true_time.ns);
      tr->p.push_back(c.sc.system().workspace().body[0].T_WB.p);
    });
  }
  if (o.on_built) o.on_built(f);

  if (o.link) {
    f.SetPeerLink(std::move(o.link));
    Simulation* self = sim.get();
    f.OnPeerLost([self](const spacecraft::PeerReport& r) {
      std::fprintf(stderr, "%s\n", r.message.c_str());
      const auto& local = self->f_->at(self->local_.front());
      for (std::uint32_t id : r.spacecraft)
        self->lost_events_.push_back(
            {r.true_ns >= 0 ? r.true_ns : local.next_true_time().ns, self->f_->name_of(static_cast<int>(id)),
             "peer_lost",
             fmt::format("{{\"process\": {}, \"window\": {}, \"reason\": {}, \"reported_by\": {}}}",
                         telemetry::JsonString(r.process), r.window, telemetry::JsonString(r.reason),
                         telemetry::JsonString(local.name()))});
    });
  }
  auto started = f.Start();
  if (!started.ok()) return started.error();
  // Room for a minute of telemetry: a run streams its rows to disk and drops them as it goes
  // (ReleaseTelemetry); one that keeps them (checkpoints, a live view) grows it.
  const auto rows = static_cast<std::size_t>(std::min(duration.ns, SimTime::FromSeconds(60).ns) /
                                             (core::kTick.ns * spec.telemetry.rate_divider)) +
                    2;
  for (int i = 0; i < f.size(); ++i)
    if (f.is_local(i)) f.at(i).ReserveTelemetry(rows);
  return sim;
}

Simulation::~Simulation() {
  (void)Finish();
}

core::Status Simulation::Finish() {
  if (finished_ || !f_) return {};
  finished_ = true;
  if (host_) host_->Stop();
  return f_->Finish();
}

double Simulation::LatestFormationError() const {
  if (!spec_.formation.present) return -1;
  std::vector<const Track*> tracks;
  std::vector<char> lost(tracks_.size(), 0);
  for (const auto& t : tracks_) tracks.push_back(&t);
  const std::size_t n = CommonSamples(tracks, lost);
  return n > 0 ? FormationError(spec_, tracks, n - 1) : -1;
}

core::Status Simulation::Run(const std::function<void(const Progress&)>& progress, double progress_period_s,
                             const std::function<bool()>& stop, const std::function<bool(SimTime)>& observe,
                             double observe_period_s, const std::function<core::Status(SimTime)>& checkpoint,
                             SimTime checkpoint_every) {
  spacecraft::Formation& f = *f_;
  const SimTime duration = SimTime::FromSeconds(spec_.duration_s);
  const std::int64_t t0 = spacecraft::MonotonicNs();
  auto report = [&](SimTime at) {
    if (!progress) return;
    Progress p;
    p.sim_s = at.seconds();
    p.duration_s = spec_.duration_s;
    p.wall_s = static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
    p.formation_error_m = LatestFormationError();
    progress(p);
  };
  core::Status status;
  if (spec_.timing.mode == scenario::TimingSpec::Mode::kLockstep) {
    mode_ = "lockstep";
    // In chunks of whole windows, so that window boundaries (and results) do not depend on them.
    const std::int64_t w = f.window().ns;
    double period = duration.seconds();
    if (progress) period = std::min(period, progress_period_s);
    if (stop) period = std::min(period, 1.0);
    if (observe) period = std::min(period, observe_period_s);
    const std::int64_t chunk = std::max<std::int64_t>(1, SimTime::FromSeconds(period).ns / w) * w;
    const bool checkpoints = checkpoint && checkpoint_every.ns > 0;
    // The window boundary at or after the next multiple of checkpoint_every past `t`.
    auto next_checkpoint = [&](SimTime t) {
      const std::int64_t k = t.ns / checkpoint_every.ns + 1;
      const std::int64_t due = k * checkpoint_every.ns;
      return SimTime{(due + w - 1) / w * w};
    };
    SimTime ckpt_at = checkpoints ? next_checkpoint(f.now()) : duration;
    for (SimTime at = f.now(); at < duration;) {
      if (stop && stop()) {
        status = core::Error{"interrupted"};
        break;
      }
      at = SimTime{std::min({duration.ns, at.ns + chunk, ckpt_at.ns})};
      status = f.RunLockstep(at);
      if (!status.ok()) break;
      if (checkpoints && at == ckpt_at) {
        if (at < duration) {
          status = checkpoint(at);
          if (!status.ok()) break;
        }
        ckpt_at = next_checkpoint(at);
      }
      report(at);
      if (observe && !observe(at)) {
        if (at < duration) ended_early_ = at;
        break;
      }
    }
  } else {
    mode_ = "realtime";
    spacecraft::RealtimeReport rep;
    status = f.RunRealtime(duration, &rep, [&] { return end_early_.load() || (stop && stop()); });
    if (!status.ok() && end_early_.load() && status.message() == "interrupted") {
      status = {};
      if (f.now() < duration) ended_early_ = f.now();
    }
    if (status.ok()) {
      overruns_ = rep.overruns;
      spacecraft_overruns_ = rep.spacecraft_overruns;
      spacecraft_lateness_ = rep.spacecraft_lateness;
      realtime_wall_s_ = rep.wall_s;
      remote_messages_ = rep.remote_messages;
      remote_latency_ = rep.remote_message_latency;
      overrun_episodes_ = rep.overrun_episodes;
      lateness_p99_us_ = rep.lateness.p99_us;
      report(duration);
    }
  }
  // Real time: the wall time of the run itself, from its first tick's deadline (not the wait for
  // the head node's epoch before it).
  wall_s_ =
      realtime_wall_s_ > 0 ? realtime_wall_s_ : static_cast<double>(spacecraft::MonotonicNs() - t0) * 1e-9;
  auto fin = Finish();
  if (!status.ok()) return status;
  return fin;
}

void Simulation::IscSince(std::size_t from, std::vector<IscRecord>* out) const {
  std::lock_guard lock(isc_mu_);
  if (from < isc_.size())
    out->insert(out->end(), isc_.begin() + static_cast<std::ptrdiff_t>(from), isc_.end());
}

void Simulation::Save(core::StateWriter& w) const {
  w.Tag("SIMU", spec_.name);
  w.PutVector(local_);
  f_->Save(w);
  w.Put<std::uint8_t>(host_ ? 1 : 0);
  if (host_) host_->Save(w);
  w.Put<std::uint64_t>(lost_events_.size());
  for (const auto& e : lost_events_) {
    w.Put(e.true_ns);
    w.PutString(e.spacecraft);
    w.PutString(e.kind);
    w.PutString(e.detail_json);
  }
  // How many outputs the journal must have given (checked at Load).
  const OutputCursor c = Cursor();
  w.PutVector(c.telemetry_rows);
  w.PutVector(c.track_samples);
  w.Put<std::uint64_t>(c.isc_records);
}

core::Status Simulation::Load(core::StateReader& r) {
  r.Expect("SIMU", spec_.name);
  std::vector<int> local;
  r.GetVector(local);
  if (r.ok() && local != local_) r.Fail("the checkpoint was written by a process that ran other spacecraft");
  if (r.ok()) f_->Load(r);
  const bool host = r.Get<std::uint8_t>() != 0;
  if (r.ok() && host != (host_ != nullptr)) r.Fail("flight software hosted differently when saved");
  if (r.ok() && host_) host_->Load(r);
  const auto n = r.Get<std::uint64_t>();
  if (r.ok() && n > r.remaining()) r.Fail(fmt::format("{} peer_lost events", n));
  lost_events_.clear();
  for (std::uint64_t i = 0; i < n && r.ok(); ++i) {
    telemetry::Event e;
    r.Get(e.true_ns);
    e.spacecraft = r.GetString();
    e.kind = r.GetString();
    e.detail_json = r.GetString();
    lost_events_.push_back(std::move(e));
  }
  OutputCursor saved;
  r.GetVector(saved.telemetry_rows);
  r.GetVector(saved.track_samples);
  r.Get(saved.isc_records);
  if (!r.ok())
    return core::Error{
        fmt::format("the checkpoint's state: {}", r.error().empty() ? "malformed" : r.error())};
  if (r.remaining() != 0)
    return core::Error{fmt::format("the checkpoint's state: {} bytes left over", r.remaining())};
  const OutputCursor now = Cursor();
  if (now.telemetry_rows != saved.telemetry_rows || now.track_samples != saved.track_samples ||
      now.isc_records != saved.isc_records)
    return core::Error{"the checkpoint's journal does not hold the outputs the checkpoint counts"};
  return {};
}

std::vector<std::vector<std::uint8_t>> Simulation::SaveFswImages() const {
  return host_ ? host_->SaveImages() : std::vector<std::vector<std::uint8_t>>{};
}

OutputCursor Simulation::Cursor() const {
  OutputCursor c;
  const int n = f_->size();
  c.telemetry_rows.assign(static_cast<std::size_t>(n), 0);
  c.track_samples.assign(static_cast<std::size_t>(n), 0);
  auto& fm = const_cast<spacecraft::Formation&>(*f_);  // at() is not const
  for (int i : local_) {
    c.telemetry_rows[static_cast<std::size_t>(i)] = fm.at(i).telemetry().rows();
    c.track_samples[static_cast<std::size_t>(i)] = tracks_[static_cast<std::size_t>(i)].p.size();
  }
  c.isc_records = isc_.size();
  return c;
}

std::vector<std::uint8_t> Simulation::JournalChunk(OutputCursor& c) const {
  const OutputCursor now = Cursor();
  if (c.telemetry_rows.empty())
    c = OutputCursor{std::vector<std::size_t>(now.telemetry_rows.size(), 0),
                     std::vector<std::size_t>(now.track_samples.size(), 0), 0};
  core::StateWriter w;
  auto& fm = const_cast<spacecraft::Formation&>(*f_);
  std::size_t size = 256 + 25 * (now.isc_records - c.isc_records);
  for (int i : local_) {
    const auto ui = static_cast<std::size_t>(i);
    const auto& t = fm.at(i).telemetry();
    size += 64 +
            (now.telemetry_rows[ui] - c.telemetry_rows[ui]) * 8 * (t.time_columns.size() + t.columns.size()) +
            (now.track_samples[ui] - c.track_samples[ui]) * 32;
  }
  w.bytes().reserve(size);  // one allocation: a minute of 100 spacecraft is tens of MB
  w.Tag("JRNL", spec_.name);
  w.PutVector(local_);
  for (int i : local_) {
    const auto ui = static_cast<std::size_t>(i);
    const auto& t = fm.at(i).telemetry();
    const std::size_t nt = t.time_columns.size(), nc = t.columns.size();
    const std::size_t r0 = c.telemetry_rows[ui], r1 = now.telemetry_rows[ui];
    w.PutSpan(std::span<const std::int64_t>(t.times.data() + r0 * nt, (r1 - r0) * nt));
    w.PutSpan(std::span<const double>(t.values.data() + r0 * nc, (r1 - r0) * nc));
    const Track& tr = tracks_[ui];
    const std::size_t k0 = c.track_samples[ui], k1 = now.track_samples[ui];
    w.PutSpan(std::span<const std::int64_t>(tr.true_ns.data() + k0, k1 - k0));
    w.Put<std::uint64_t>(k1 - k0);
    for (std::size_t k = k0; k < k1; ++k) w.PutDoubles(tr.p[k].data(), 3);
  }
  w.Put<std::uint64_t>(now.isc_records - c.isc_records);
  for (std::size_t k = c.isc_records; k < now.isc_records; ++k) {
    const IscRecord& x = isc_[k];
    w.Put(x.sent_true_ns);
    w.Put(x.from);
    w.Put(x.to);
    w.Put<std::uint8_t>(x.delivered ? 1 : 0);
    w.Put(x.deliver_true_ns);
  }
  c = now;
  return std::move(w.bytes());
}

core::Status Simulation::LoadJournalChunk(std::span<const std::uint8_t> chunk) {
  core::StateReader r(chunk);
  r.Expect("JRNL", spec_.name);
  std::vector<int> local;
  r.GetVector(local);
  if (r.ok() && local != local_) r.Fail("written by a process that ran other spacecraft");
  std::vector<std::int64_t> times;
  std::vector<double> values;
  for (int i : local_) {
    if (!r.ok()) break;
    auto& t = f_->at(i).telemetry();
    const std::size_t nt = t.time_columns.size(), nc = t.columns.size();
    r.GetVector(times);
    r.GetVector(values);
    if (r.ok() && (times.size() % nt != 0 || values.size() != times.size() / nt * nc)) {
      r.Fail(fmt::format("telemetry of '{}' with other columns ({} times, {} values)", f_->name_of(i),
                         times.size(), values.size()));
      break;
    }
    t.times.insert(t.times.end(), times.begin(), times.end());
    t.values.insert(t.values.end(), values.begin(), values.end());
    Track& tr = tracks_[static_cast<std::size_t>(i)];
    r.GetVector(times);
    const auto k = r.Get<std::uint64_t>();
    if (r.ok() && k != times.size()) r.Fail("formation samples without their times");
    tr.true_ns.insert(tr.true_ns.end(), times.begin(), times.end());
    for (std::uint64_t j = 0; j < k && r.ok(); ++j) {
      Vec3 p;
      r.GetDoubles(p.data(), 3);
      tr.p.push_back(p);
    }
  }
  const auto ni = r.Get<std::uint64_t>();
  if (r.ok() && ni > r.remaining() / 25) r.Fail(fmt::format("{} ISC records", ni));
  for (std::uint64_t k = 0; k < ni && r.ok(); ++k) {
    IscRecord x;
    r.Get(x.sent_true_ns);
    r.Get(x.from);
    r.Get(x.to);
    x.delivered = r.Get<std::uint8_t>() != 0;
    r.Get(x.deliver_true_ns);
    isc_.push_back(x);
  }
  if (!r.ok()) return core::Error{fmt::format("a journal chunk: {}", r.error())};
  if (r.remaining() != 0)
    return core::Error{fmt::format("a journal chunk: {} bytes left over", r.remaining())};
  return {};
}

void Simulation::SetPpsStats(const hydra::PpsStats& stats, const std::string& setup_message) {
  has_pps_ = true;
  pps_stats_ = stats;
  if (!setup_message.empty()) std::fprintf(stderr, "%s\n", setup_message.c_str());
}

namespace {

// Adds the rows of `t` (spacecraft i of n) to `y`: the clock-offset estimates its flight software
// reports (bit q of fsw.status.clock_valid: fsw.status.clock_offset_q against the clocks' truth),
// the manoeuvre starts (fsw.status.manoeuvre_sclk_ns when fsw.status.manoeuvres counts up) and
// integrator time - true time per row.
void TallyRows(const spacecraft::Telemetry& t, int i, int n, const std::vector<sclk::Sclk>& clocks,
               SimTime horizon, RowTally& y) {
  const int valid = Column(t, "fsw.status.clock_valid");
  const int count = Column(t, "fsw.status.manoeuvres");
  const int when = Column(t, "fsw.status.manoeuvre_sclk_ns");
  const std::size_t nt = t.time_columns.size(), nc = t.columns.size();
  if (valid >= 0) {
    for (int q = 0; q < n && q < 32; ++q) {
      const int col = Column(t, fmt::format("fsw.status.clock_offset_{}", q));
      if (col < 0 || q == i) continue;
      for (std::size_t r = 0; r < t.rows(); ++r) {
        const auto bits = static_cast<std::uint32_t>(t.values[r * nc + static_cast<std::size_t>(valid)]);
        if (!(bits >> q & 1u)) continue;
        const SimTime at{t.times[r * nt + 1]};
        const double truth = static_cast<double>(
            (clocks[static_cast<std::size_t>(q)].Fine(at) - clocks[static_cast<std::size_t>(i)].Fine(at)).ns);
        const double err = (t.values[r * nc + static_cast<std::size_t>(col)] - truth) * 1e-9;
        y.max_offset_estimate_error_s = std::max(y.max_offset_estimate_error_s, std::abs(err));
        ++y.offset_estimates;
      }
    }
  }
  if (count >= 0 && when >= 0) {
    for (std::size_t r = 0; r < t.rows(); ++r) {
      const double m = t.values[r * nc + static_cast<std::size_t>(count)];
      if (m <= y.last_manoeuvre) continue;
      y.last_manoeuvre = m;
      const SimTime s{static_cast<std::int64_t>(t.values[r * nc + static_cast<std::size_t>(when)])};
      y.manoeuvre_starts.emplace_back(
          static_cast<std::int64_t>(m),
          TrueTimeOfSclk(clocks[static_cast<std::size_t>(i)], s, horizon).seconds());
    }
  }
  y.integrator_error_ns.reserve(y.integrator_error_ns.size() + t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r)
    y.integrator_error_ns.push_back(t.times[r * nt + 3] - t.times[r * nt + 1]);
}

}  // namespace

void Simulation::ReleaseTelemetry() {
  const auto clocks = ScenarioClocks(spec_);
  const SimTime horizon = SimTime::FromSeconds(spec_.duration_s) + SimTime::FromSeconds(1);
  tallies_.resize(static_cast<std::size_t>(f_->size()));
  for (int i : local_) {
    auto& t = f_->at(i).telemetry();
    TallyRows(t, i, f_->size(), clocks, horizon, tallies_[static_cast<std::size_t>(i)]);
    t.times.clear();
    t.values.clear();
  }
}

ProcessPart Simulation::Collect() const {
  const spacecraft::Formation& f = *f_;
  ProcessPart pp;
  pp.mode = mode_;
  pp.wall_s = wall_s_;
  pp.overruns = overruns_;
  pp.lateness_p99_us = lateness_p99_us_;
  pp.windows = f.exchange_stats().windows;
  pp.window_ms = static_cast<double>(f.window().ns) * 1e-6;
  pp.step_ms = static_cast<double>(f.step().ns) * 1e-6;
  pp.schedule = f.Schedule();
  pp.isc_routed = f.exchange_stats().routed;
  pp.isc_dropped = f.exchange_stats().dropped;
  pp.events = lost_events_;
  const auto clocks = ScenarioClocks(spec_);
  const SimTime horizon = SimTime::FromSeconds(spec_.duration_s) + SimTime::FromSeconds(1);
  const int n = f.size();
  auto& fm = const_cast<spacecraft::Formation&>(f);  // at() is not const
  for (int i : local_) {
    const auto& sc = fm.at(i);
    SpacecraftPart part;
    part.index = i;
    SpacecraftSummary& ss = part.summary;
    ss.name = sc.name();
    ss.ticks = sc.next_tick();
    ss.interrupts = sc.interrupts();
    ss.messages_sent = sc.sent();
    ss.messages_delivered = sc.delivered();
    ss.fsw = host_->hosts(i);
    ss.fsw_missed_interrupts = host_->missed_interrupts(i);
    const auto ui = static_cast<std::size_t>(i);
    if (ui < spacecraft_overruns_.size()) ss.overruns = spacecraft_overruns_[ui];
    const spacecraft::RelativeBoard::Use use = fm.board().use(static_cast<std::uint32_t>(i));
    ss.relative_queries = use.queries;
    ss.relative_lost = use.unavailable;
    ss.relative_age_mean_ms = use.age_mean_ns() * 1e-6;
    ss.relative_age_max_ms = static_cast<double>(use.age_max_ns) * 1e-6;
    if (mode_ == "realtime") {
      RealtimeFigures& rt = ss.realtime;
      rt.present = true;
      if (ui < spacecraft_lateness_.size()) {
        const auto& l = spacecraft_lateness_[ui];
        rt.wakes = l.count;
        rt.lateness_p50_us = l.p50_us;
        rt.lateness_p99_us = l.p99_us;
        rt.lateness_max_us = l.max_us;
      }
      if (const sclk::HostTimeline* h = sc.host_timeline()) {
        rt.host_clock = true;
        rt.host_timebase = sclk::HostTimebaseName(h->host().params().timebase);
        const sclk::NtpState& ntp = h->host().ntp();
        rt.ntp_read = ntp.read;
        rt.ntp_synchronised = ntp.synchronised;
        rt.ntp_frequency_ppm = ntp.frequency_ppm;
        rt.ntp_estimated_error_us = ntp.estimated_error_us;
        rt.ntp_compensation_ppm = h->host().compensation_ppm();
      }
      if (has_pps_) {
        rt.pps = true;
        rt.pps_received = pps_stats_.received;
        rt.pps_lost = pps_stats_.lost;
        rt.pps_latency_p50_us = pps_stats_.latency_p50_us;
        rt.pps_latency_p99_us = pps_stats_.latency_p99_us;
        rt.pps_latency_max_us = pps_stats_.latency_max_us;
        rt.pps_jitter_p99_us = pps_stats_.jitter_p99_us;
        std::vector<std::int64_t> err;
        for (std::int64_t e : sc.pps_errors()) err.push_back(std::abs(e));
        const auto l = spacecraft::Summarise(std::move(err));
        rt.pps_integrator_error_p99_us = l.p99_us;
        rt.pps_integrator_error_max_us = l.max_us;
        rt.isc_received = remote_messages_;
        if (remote_messages_ > 0) {
          rt.isc_latency_p50_us = remote_latency_.p50_us;
          rt.isc_latency_p99_us = remote_latency_.p99_us;
          rt.isc_latency_max_us = remote_latency_.max_us;
        }
      }
    }
    if (ui < overrun_episodes_.size())
      for (const auto& o : overrun_episodes_[ui])
        part.events.push_back({o.from.ns, sc.name(), "overrun",
                               fmt::format("{{\"ticks\": {}, \"until_s\": {}, \"worst_late_us\": {}}}",
                                           o.ticks, telemetry::JsonNumber(o.to.seconds()),
                                           telemetry::JsonNumber(static_cast<double>(o.worst_ns) * 1e-3))});
    for (const auto& e : host_->events(i))
      part.events.push_back({e.true_ns, sc.name(), e.kind,
                             fmt::format("{{\"message\": {}}}", telemetry::JsonString(e.message))});
    std::size_t k = 0;
    for (const auto& d : created_[static_cast<std::size_t>(i)]) {
      if (auto* t = dynamic_cast<devices::Thruster*>(d.get()))
        ss.propellant_used_kg += propellant0_[static_cast<std::size_t>(i)][k++] - t->Propellant(sc.system());
      for (const auto& e : d->fault_log())
        part.events.push_back(
            {e.time.ns, sc.name(), e.started ? "fault_start" : "fault_end",
             fmt::format("{{\"device\": {}, \"fault\": {}}}", telemetry::JsonString(d->name()),
                         telemetry::JsonString(devices::FaultKindName(e.kind)))});
    }
    // The wall of the room.
    part.track = tracks_[static_cast<std::size_t>(i)];
    const auto& tr = part.track;
    for (std::size_t r = 0; r < tr.p.size(); ++r) {
      const double radius = std::hypot(tr.p[r].x(), tr.p[r].y());
      ss.max_radius_m = std::max(ss.max_radius_m, radius);
      if (spec_.environment.wall_radius_m > 0 && !ss.reached_wall &&
          radius >= spec_.environment.wall_radius_m) {
        ss.reached_wall = true;
        part.events.push_back(
            {tr.true_ns[r], sc.name(), "wall",
             fmt::format("{{\"radius_m\": {}, \"wall_radius_m\": {}}}", telemetry::JsonNumber(radius),
                         telemetry::JsonNumber(spec_.environment.wall_radius_m))});
      }
    }
    // Clock sync and its own time frame from its telemetry: the rows released so far, then those held.
    RowTally y =
        static_cast<std::size_t>(i) < tallies_.size() ? tallies_[static_cast<std::size_t>(i)] : RowTally{};
    TallyRows(sc.telemetry(), i, n, clocks, horizon, y);
    part.max_offset_estimate_error_s = y.max_offset_estimate_error_s;
    part.offset_estimates = y.offset_estimates;
    part.manoeuvre_starts = std::move(y.manoeuvre_starts);
    part.integrator_error_ns = std::move(y.integrator_error_ns);
    pp.spacecraft.push_back(std::move(part));
  }
  return pp;
}

core::Status Simulation::WriteTelemetry(const fs::path& dir, telemetry::Sha256* digest) const {
  std::error_code ec;
  fs::create_directories(dir / "telemetry", ec);
  if (ec)
    return core::Error{fmt::format("{}: cannot create: {}", (dir / "telemetry").string(), ec.message())};
  auto& fm = const_cast<spacecraft::Formation&>(*f_);
  for (int i : local_) {
    const auto& sc = fm.at(i);
    auto w = telemetry::WriteCsv(dir / "telemetry" / (sc.name() + ".csv"), sc.telemetry(), digest);
    if (!w.ok()) return w;
  }
  return {};
}

core::Status Simulation::WriteIsc(const fs::path& dir) const {
  if (!has_links_) return {};
  std::error_code ec;
  fs::create_directories(dir / "isc", ec);
  if (ec) return core::Error{fmt::format("{}: cannot create: {}", (dir / "isc").string(), ec.message())};
  for (int i : local_) {
    auto w = telemetry::WriteFile(dir / "isc" / (f_->name_of(i) + ".csv"), IscCsv(isc_, i));
    if (!w.ok()) return w;
  }
  return {};
}

RunSummary Summarize(const scenario::FormationSpec& spec, const std::vector<ProcessPart>& processes,
                     telemetry::EventLog* events) {
  const std::size_t n = spec.spacecraft.size();
  std::vector<const SpacecraftPart*> parts(n, nullptr);
  for (const auto& pp : processes)
    for (const auto& p : pp.spacecraft)
      if (p.index >= 0 && static_cast<std::size_t>(p.index) < n && !p.lost &&
          !parts[static_cast<std::size_t>(p.index)])
        parts[static_cast<std::size_t>(p.index)] = &p;
  std::vector<char> lost(n, 0);
  for (std::size_t i = 0; i < n; ++i) lost[i] = parts[i] == nullptr;

  RunSummary sum;
  sum.scenario = spec.name;
  sum.seed = spec.seed;
  sum.duration_s = spec.duration_s;
  sum.timing = spacecraft::TimingName(scenario::ToSpacecraftTiming(spec.timing.timing));
  sum.mode = processes.empty() ? "lockstep" : processes.front().mode;
  for (const auto& pp : processes) {
    sum.wall_s = std::max(sum.wall_s, pp.wall_s);
    sum.overruns += pp.overruns;
    sum.lateness_p99_us = std::max(sum.lateness_p99_us, pp.lateness_p99_us);
    sum.windows = std::max(sum.windows, pp.windows);
    if (sum.schedule.empty()) {  // every process computes the same
      sum.window_ms = pp.window_ms;
      sum.step_ms = pp.step_ms;
      sum.schedule = pp.schedule;
    }
    sum.isc_delivered += pp.isc_routed;
    sum.isc_dropped += pp.isc_dropped;
  }
  sum.realtime_factor = sum.wall_s > 0 ? spec.duration_s / sum.wall_s : 0;

  // Spacecraft, their events; one peer_lost per lost spacecraft (the first report of it).
  std::vector<char> lost_reported(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    SpacecraftSummary ss;
    if (parts[i]) {
      ss = parts[i]->summary;
      if (events)
        for (const auto& e : parts[i]->events) events->Add(e);
    } else {
      ss.name = spec.spacecraft[i].name;
      ss.lost = true;
      ss.fsw = !spec.spacecraft[i].fsw.program.empty();
    }
    sum.isc_sent += ss.messages_sent;
    sum.spacecraft.push_back(ss);
  }
  for (const auto& pp : processes)
    for (const auto& e : pp.events) {
      std::size_t k = 0;
      while (k < n && spec.spacecraft[k].name != e.spacecraft) ++k;
      if (k < n && lost_reported[k]) continue;
      if (k < n) {
        lost_reported[k] = 1;
        sum.spacecraft[k].lost = true;  // its process was lost during the run, even if it wrote a part
      }
      if (events) events->Add(e);
    }

  // Formation error.
  if (spec.formation.present) {
    sum.formation = true;
    sum.settling_s = spec.formation.settling_s;
    std::vector<const Track*> tracks(n, nullptr);
    for (std::size_t i = 0; i < n; ++i)
      if (parts[i]) tracks[i] = &parts[i]->track;
    const std::size_t samples = CommonSamples(tracks, lost);
    const auto L = static_cast<std::size_t>(spec.formation.leader);
    double sq = 0;
    for (std::size_t r = 0; tracks[L] && r < samples; ++r) {
      if (static_cast<double>(tracks[L]->true_ns[r]) * 1e-9 < spec.formation.settling_s) continue;
      const double e = FormationError(spec, tracks, r);
      if (e < 0) continue;
      sq += e * e;
      ++sum.formation_samples;
      sum.formation_max_error_m = std::max(sum.formation_max_error_m, e);
      sum.formation_final_error_m = e;
    }
    if (sum.formation_samples > 0)
      sum.formation_rms_error_m = std::sqrt(sq / static_cast<double>(sum.formation_samples));
  }

  // Clock sync.
  std::map<std::int64_t, std::vector<double>> starts;  // manoeuvre number -> true start times
  for (const auto* p : parts) {
    if (!p) continue;
    sum.max_offset_estimate_error_s =
        std::max(sum.max_offset_estimate_error_s, p->max_offset_estimate_error_s);
    sum.offset_estimates += p->offset_estimates;
    for (const auto& [m, t] : p->manoeuvre_starts) starts[m].push_back(t);
  }
  for (const auto& [m, v] : starts) {
    if (v.size() < 2) continue;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    sum.event_skew_s = std::max(sum.event_skew_s, *hi - *lo);
    ++sum.synchronised_events;
  }
  // Time frames: every spacecraft's rows are at the same tick indices.
  std::size_t rows = 0;  // the first spacecraft's
  for (const auto* p : parts)
    if (p) {
      rows = p->integrator_error_ns.size();
      break;
    }
  for (std::size_t r = 0; r < rows; ++r) {
    double lo = 1e300, hi = -1e300;
    for (const auto* p : parts) {
      if (!p || r >= p->integrator_error_ns.size()) continue;
      const double err = static_cast<double>(p->integrator_error_ns[r]) * 1e-9;
      sum.max_integrator_time_error_s = std::max(sum.max_integrator_time_error_s, std::abs(err));
      lo = std::min(lo, err);
      hi = std::max(hi, err);
    }
    if (hi >= lo) sum.integrator_time_spread_s = std::max(sum.integrator_time_spread_s, hi - lo);
  }
  return sum;
}

}  // namespace fast::run
