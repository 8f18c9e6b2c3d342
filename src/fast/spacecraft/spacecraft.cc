#include "fast/spacecraft/spacecraft.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

namespace fast::spacecraft {
namespace {

// Heap order: the message delivered first on top.
bool LaterThan(const Message& a, const Message& b) {
  if (a.deliver_true != b.deliver_true) return a.deliver_true > b.deliver_true;
  if (a.from != b.from) return a.from > b.from;
  return a.seq > b.seq;
}

}  // namespace

const char* TimingName(Timing t) {
  return t == Timing::kGlobal ? "global" : "local";
}

Spacecraft::Spacecraft(const dynamics::Model& model, SpacecraftOptions o) : o_(std::move(o)), sys_(model) {}

core::Result<std::unique_ptr<Spacecraft>> Spacecraft::Create(const dynamics::Model& model,
                                                             SpacecraftOptions o) {
  const std::string who = fmt::format("spacecraft '{}'", o.name);
  if (o.id >= 65535) return core::Error{fmt::format("{}: id must be < 65535 (got {})", who, o.id)};
  if (o.rti_divider < 1)
    return core::Error{fmt::format("{}: rti_divider must be >= 1 (got {})", who, o.rti_divider)};
  if (o.telemetry_divider < 1)
    return core::Error{fmt::format("{}: telemetry_divider must be >= 1 (got {})", who, o.telemetry_divider)};
  if (o.pps_period.ns <= 0) return core::Error{fmt::format("{}: pps_period must be > 0", who)};
  if (!(o.pps_max_rate_error > 0))
    return core::Error{fmt::format("{}: pps_max_rate_error must be > 0 (got {})", who, o.pps_max_rate_error),
                       "pps_max_rate_error"};
  auto clock = sclk::Sclk::Create(o.clock, devices::StreamKey{o.seed, o.id, 0});
  if (!clock.ok()) return core::Error{fmt::format("{}: {}", who, clock.error().message)};
  auto integrator = integrate::MakeIntegrator(o.integrator);
  if (!integrator.ok()) return core::Error{fmt::format("{}: {}", who, integrator.error().message)};
  std::optional<sclk::HostClock> host;
  if (o.host_clock.on) {
    if (o.timing != Timing::kLocal)
      return core::Error{fmt::format("{}: a clock on its host needs local timing (under global timing every "
                                     "spacecraft ticks on the one time signal)",
                                     who),
                         "clock.source"};
    sclk::HostClockParams hp;
    hp.timebase = o.host_clock.timebase;
    hp.offset = o.clock.offset;
    hp.drift_ppm = o.clock.drift_ppm;
    hp.ntp_compensation = o.host_clock.ntp_compensation;
    auto h = sclk::HostClock::Create(hp, sclk::ReadNtp());
    if (!h.ok()) {
      core::Error e = h.error();
      e.message = fmt::format("{}: clock.{}", who, e.message);
      e.key = "clock." + e.key;
      return e;
    }
    host = std::move(*h);
  }
  std::unique_ptr<Spacecraft> sc(new Spacecraft(model, std::move(o)));
  sc->clock_ = std::move(*clock);
  if (host) sc->host_.emplace(std::move(*host), sc->clock_);
  sc->integrator_ = std::move(*integrator);
  sc->pps_ = sclk::PpsDiscipline(sc->o_.pps_period, sc->o_.pps_max_rate_error);
  return sc;
}

void Spacecraft::On(Phase phase, std::function<void(TickContext&)> f) {
  callbacks_[static_cast<int>(phase)].push_back(std::move(f));
}

void Spacecraft::ReserveTelemetry(std::size_t rows) {
  telemetry_.times.reserve(rows * telemetry_.time_columns.size());
  telemetry_.values.reserve(rows * telemetry_.columns.size());
}

core::Status Spacecraft::Start() {
  if (started_) return core::Error{fmt::format("spacecraft '{}': Start called twice", o_.name)};
  started_ = true;
  pps_.Start(clock_.Register(0));
  tick_ = 0;
  next_true_ = TrueTimeOf(0);
  sys_.set_time(IntegratorTarget(0));
  outbox_.reserve(256);
  inbox_.reserve(1024);
  arrived_.reserve(64);
  latching_.reserve(64);
  pps_errors_.reserve(4096);

  Telemetry& t = telemetry_;
  t.time_columns = {"tick", "true_ns", "sclk_ns", "integ_ns", "wall_ns"};
  const auto& m = sys_.model();
  for (int i = 0; i < m.nq(); ++i) t.columns.push_back(fmt::format("q{}", i));
  for (int i = 0; i < m.nu(); ++i) t.columns.push_back(fmt::format("u{}", i));
  for (int i = m.nq() + m.nu(); i < sys_.size(); ++i) t.columns.push_back(fmt::format("x{}", i));
  std::vector<std::string> names;
  for (int d = 0; d < devices_.size(); ++d) {
    names.clear();
    devices_.at(d).TelemetryNames(names);
    FAST_CHECK(static_cast<int>(names.size()) == devices_.at(d).telemetry_width(),
               "a device's telemetry names disagree with its width");
    for (const auto& n : names) t.columns.push_back(devices_.at(d).name() + "." + n);
  }
  row_.assign(t.columns.size(), 0.0);
  return {};
}

SimTime Spacecraft::TrueTimeOf(std::int64_t n) const {
  if (o_.timing == Timing::kGlobal) return core::kTick * n;
  return host_ ? host_->TickTime(n) : clock_.TickTime(n);
}

SimTime Spacecraft::IntegratorTarget(std::int64_t n) const {
  return o_.timing == Timing::kGlobal ? core::kTick * n : pps_.IntegratorTime(clock_.Register(n));
}

void Spacecraft::Run(Phase p, TickContext& ctx) {
  for (auto& f : callbacks_[static_cast<int>(p)]) f(ctx);
}

core::Status Spacecraft::Tick(std::int64_t wall_ns) {
  FAST_CHECK(started_, "Spacecraft::Tick before Start");
  const std::int64_t n = tick_;
  const SimTime now = next_true_;
  // 1. clock and PPS
  if (o_.timing == Timing::kLocal && o_.pps && o_.external_pps) {
    if (has_arrived_.load(std::memory_order_acquire)) LatchArrived(now);
  } else if (o_.timing == Timing::kLocal && o_.pps) {
    while (o_.pps_period * next_pulse_ <= now) {
      pps_.OnPulse(next_pulse_, SclkFine(o_.pps_period * next_pulse_));
      ++next_pulse_;
    }
  }
  const bool interrupt = n % o_.rti_divider == 0;
  TickContext ctx{*this, n, now, clock_.Register(n), sys_.time(), interrupt};
  // 2. messages
  while (!inbox_.empty() && inbox_.front().deliver_true <= now) {
    std::pop_heap(inbox_.begin(), inbox_.end(), LaterThan);
    delivering_ = &inbox_.back();
    Run(Phase::kDeliver, ctx);
    delivering_ = nullptr;
    inbox_.pop_back();
    ++delivered_;
  }
  // 3. sensors
  devices_.Sample(sys_, n);
  Run(Phase::kSensorsWritten, ctx);
  // 4. interrupt
  if (interrupt) {
    ++interrupts_;
    Run(Phase::kInterrupt, ctx);
  }
  // 5. commands
  Run(Phase::kCommands, ctx);
  devices_.PrepareStep(sys_, n);
  // 6. telemetry
  if (n % o_.telemetry_divider == 0) Record(ctx, wall_ns);
  // 7. advance
  const SimTime dt = IntegratorTarget(n + 1) - sys_.time();
  if (dt.ns > 0) {
    auto s = sys_.Advance(*integrator_, dt);
    if (!s.ok()) return core::Error{fmt::format("spacecraft '{}' tick {}: {}", o_.name, n, s.message())};
  }
  ++tick_;
  next_true_ = TrueTimeOf(tick_);
  ctx.integ_time = sys_.time();
  Run(Phase::kAfterAdvance, ctx);
  return {};
}

void Spacecraft::Record(const TickContext& ctx, std::int64_t wall_ns) {
  Telemetry& t = telemetry_;
  for (std::int64_t v : {ctx.tick, ctx.true_time.ns, ctx.sclk.ns, sys_.time().ns, wall_ns})
    t.times.push_back(v);
  const auto& x = sys_.x();
  std::size_t k = 0;
  for (int i = 0; i < sys_.size(); ++i) row_[k++] = x[i];
  for (int d = 0; d < devices_.size(); ++d) {
    devices_.at(d).Telemetry(row_.data() + k);
    k += static_cast<std::size_t>(devices_.at(d).telemetry_width());
  }
  t.values.insert(t.values.end(), row_.begin(), row_.end());
}

bool Spacecraft::Send(std::uint32_t to, const void* data, std::size_t size) {
  if (size > kMaxMessageBytes) return false;
  Message& m = outbox_.emplace_back();
  m.from = o_.id;
  m.to = to;
  m.seq = seq_++;
  m.sent_true = next_true_;
  m.sent_sclk = clock_.Register(tick_);
  m.size = static_cast<std::uint16_t>(size);
  std::memcpy(m.data.data(), data, size);
  return true;
}

SpacecraftData Spacecraft::data() const {
  FAST_CHECK(started_, "Spacecraft::data before Start");
  SpacecraftData d;
  d.tick = tick_;
  d.next_true = next_true_;
  d.next_pulse = next_pulse_;
  d.seq = seq_;
  d.interrupts = interrupts_;
  d.delivered = delivered_;
  d.outbox = outbox_;
  d.inbox = inbox_;
  d.pps_errors = pps_errors_;
  {
    std::lock_guard lock(pulse_mu_);
    d.pulses_pending = arrived_;
  }
  d.devices = devices_.state();
  d.system = sys_.data();
  d.integrator = integrator_->state();
  d.pps = pps_.state();
  return d;
}

core::Status Spacecraft::CheckTick(std::int64_t tick, SimTime next_true) const {
  if (next_true == TrueTimeOf(tick)) return {};
  return core::Error{
      fmt::format("spacecraft '{}': tick {} is not at true time {} ns", o_.name, tick, next_true.ns)};
}

void Spacecraft::SetExecutive(const SpacecraftData& d) {
  tick_ = d.tick;
  next_true_ = d.next_true;
  next_pulse_ = d.next_pulse;
  seq_ = d.seq;
  interrupts_ = d.interrupts;
  delivered_ = d.delivered;
  outbox_ = d.outbox;  // copy-assigned: the queues keep the capacity Start reserved
  inbox_ = d.inbox;
}

core::Status Spacecraft::CheckData(const SpacecraftData& d) const {
  const auto refuse = [&](const core::Status& st) {
    return core::Error{fmt::format("spacecraft '{}': {}", o_.name, st.message())};
  };
  if (!started_) return core::Error{fmt::format("spacecraft '{}': set_data before Start", o_.name)};
  if (auto st = CheckTick(d.tick, d.next_true); !st.ok()) return st;
  if (auto st = devices_.CheckState(d.devices); !st.ok()) return refuse(st);
  if (auto st = sys_.CheckData(d.system); !st.ok()) return refuse(st);
  if (auto st = integrator_->CheckState(d.integrator); !st.ok()) return refuse(st);
  if (auto st = pps_.CheckState(d.pps); !st.ok()) return refuse(st);
  return {};
}

core::Status Spacecraft::set_data(const SpacecraftData& d) {
  if (auto st = CheckData(d); !st.ok()) return st;
  // Devices first: the system's derivative at set_data depends on the actuators' inputs.
  for (const core::Status& st : {devices_.set_state(d.devices), sys_.set_data(d.system),
                                 integrator_->set_state(d.integrator), pps_.set_state(d.pps)})
    FAST_CHECK(st.ok(), "a checked spacecraft state was refused");
  SetExecutive(d);
  pps_errors_ = d.pps_errors;
  std::lock_guard lock(pulse_mu_);
  arrived_ = d.pulses_pending;
  has_arrived_.store(!arrived_.empty(), std::memory_order_release);
  return {};
}

void Spacecraft::Save(core::StateWriter& w) const {
  FAST_CHECK(started_, "Spacecraft::Save before Start");
  const SpacecraftData d = data();
  w.Tag("SCFT", o_.name);
  w.Put(d.tick);
  w.Put(d.next_true);
  w.Put(d.next_pulse);
  w.Put(d.seq);
  w.Put(d.interrupts);
  w.Put(d.delivered);
  w.PutVector(d.outbox);
  w.PutVector(d.inbox);  // heap order kept: the same pops follow
  // Each part writes its own state struct (the same as d's members).
  devices_.Save(w);  // first: the system's derivative at Load depends on the actuators' inputs
  sys_.Save(w);
  integrator_->Save(w);
  pps_.Save(w);
}

void Spacecraft::Load(core::StateReader& r) {
  FAST_CHECK(started_, "Spacecraft::Load before Start");
  if (!r.Expect("SCFT", o_.name)) return;
  SpacecraftData d;
  r.Get(d.tick);
  r.Get(d.next_true);
  r.Get(d.next_pulse);
  r.Get(d.seq);
  r.Get(d.interrupts);
  r.Get(d.delivered);
  r.GetVector(d.outbox);
  r.GetVector(d.inbox);
  // Each part reads into its own state struct and sets it (refusing, unchanged, what does not fit).
  devices_.Load(r);
  sys_.Load(r);
  integrator_->Load(r);
  pps_.Load(r);
  if (!r.ok()) return;
  if (auto st = CheckTick(d.tick, d.next_true); !st.ok()) return r.Fail(st.message());
  SetExecutive(d);
}

void Spacecraft::PulseArrived(std::int64_t m, SimTime arrival) {
  std::lock_guard lock(pulse_mu_);
  arrived_.push_back({m, arrival});
  has_arrived_.store(true, std::memory_order_release);
}

void Spacecraft::LatchArrived(SimTime now) {
  {
    std::lock_guard lock(pulse_mu_);
    latching_.swap(arrived_);
    arrived_.clear();
    has_arrived_.store(false, std::memory_order_relaxed);
  }
  std::size_t kept = 0;
  for (const Arrival& a : latching_) {
    if (a.at > now) {  // arrived after this tick's instant: the next tick latches it
      latching_[kept++] = a;
      continue;
    }
    if (a.m < next_pulse_) continue;
    const SimTime latched = SclkFine(a.at);
    pps_errors_.push_back((pps_.IntegratorTime(latched) - o_.pps_period * a.m).ns);
    pps_.OnPulse(a.m, latched);
    next_pulse_ = a.m + 1;
  }
  if (kept > 0) {
    std::lock_guard lock(pulse_mu_);
    arrived_.insert(arrived_.begin(), latching_.begin(),
                    latching_.begin() + static_cast<std::ptrdiff_t>(kept));
    has_arrived_.store(true, std::memory_order_release);
  }
  latching_.clear();
}

void Spacecraft::Receive(const Message& m) {
  inbox_.push_back(m);
  std::push_heap(inbox_.begin(), inbox_.end(), LaterThan);
}

}  // namespace fast::spacecraft
