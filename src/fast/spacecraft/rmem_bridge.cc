#include "fast/spacecraft/rmem_bridge.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"

namespace fast::spacecraft {
namespace {

using rmem::Field;

// The tick of a device's last sample and the double members a sensor field may map to.
struct SampleView {
  const std::int64_t* tick = nullptr;
  std::vector<std::pair<std::string, const double*>> members;
  const char* kind = "device";
};

void Triad(SampleView& v, const char* name, const std::array<double, 3>& a) {
  for (int i = 0; i < 3; ++i) v.members.emplace_back(fmt::format("{}.{}", name, "xyz"[i]), &a[i]);
}

SampleView ViewOf(devices::Device& d) {
  SampleView v;
  if (auto* g = dynamic_cast<devices::Gyro*>(&d)) {
    v.kind = "gyro";
    v.tick = &g->sample().tick;
    Triad(v, "rate_rad_s", g->sample().rate_rad_s);
  } else if (auto* a = dynamic_cast<devices::Accelerometer*>(&d)) {
    v.kind = "accelerometer";
    v.tick = &a->sample().tick;
    Triad(v, "specific_force_m_s2", a->sample().specific_force_m_s2);
  } else if (auto* imu = dynamic_cast<devices::Imu*>(&d)) {
    v.kind = "imu";
    v.tick = &imu->sample().tick;
    Triad(v, "rate_rad_s", imu->sample().rate_rad_s);
    Triad(v, "specific_force_m_s2", imu->sample().specific_force_m_s2);
  } else if (auto* st = dynamic_cast<devices::StarTracker*>(&d)) {
    v.kind = "star_tracker";
    v.tick = &st->sample().tick;
    for (int i = 0; i < 4; ++i)
      v.members.emplace_back(fmt::format("q_WS.{}", "wxyz"[i]), &st->sample().q_WS[i]);
  } else if (auto* w = dynamic_cast<devices::ReactionWheel*>(&d)) {
    v.kind = "reaction_wheel";
    v.tick = &w->sample().tick;
    v.members = {{"speed_rad_s", &w->sample().speed_rad_s},
                 {"momentum_N_m_s", &w->sample().momentum_N_m_s},
                 {"torque_command_N_m", &w->sample().torque_command_N_m}};
  } else if (auto* t = dynamic_cast<devices::Thruster*>(&d)) {
    v.kind = "thruster";
    v.tick = &t->sample().tick;
    v.members = {{"duty", &t->sample().duty}, {"propellant_kg", &t->sample().propellant_kg}};
  } else if (auto* r = dynamic_cast<devices::RelativeSensor*>(&d)) {
    v.kind = "relative_sensor";
    v.tick = &r->sample().tick;
    v.members = {{"range_m", &r->sample().range_m}};
    Triad(v, "bearing", r->sample().bearing);
    Triad(v, "position_m", r->sample().position_m);
  } else if (auto* om = dynamic_cast<devices::OpticalMetrology*>(&d)) {
    v.kind = "optical_metrology";
    v.tick = &om->sample().tick;
    v.members = {{"path_m", &om->sample().path_m}};
  }
  return v;
}

// The flight software's telemetry blocks as a device without samples: the bridge decodes each
// block after the FSW has written it (kCommands) and the spacecraft records the values as
// "fsw.<block>.<field>" columns.
class FswTelemetry final : public devices::Device {
 public:
  explicit FswTelemetry(std::vector<std::string> names) : Device(Config(), 0), names_(std::move(names)) {
    s_.values.assign(names_.size(), 0.0);
  }
  static devices::DeviceConfig Config() {
    devices::DeviceConfig c;
    c.name = "fsw";
    return c;
  }
  bool Sample(const integrate::MultibodySystem&, std::int64_t) override { return false; }
  core::Status ScheduleFault(const devices::Fault&) override {
    return core::Error{"flight-software telemetry takes no faults"};
  }
  int telemetry_width() const override { return static_cast<int>(names_.size()); }
  void TelemetryNames(std::vector<std::string>& names) const override {
    names.insert(names.end(), names_.begin(), names_.end());
  }
  void Telemetry(double* out) const override { std::copy(s_.values.begin(), s_.values.end(), out); }
  std::vector<double>& values() { return s_.values; }

 protected:
  std::string_view state_code() const override { return "FSWT"; }
  devices::DeviceKindState kind_state() const override { return s_; }
  core::Status CheckKindState(const devices::DeviceKindState& s) const override {
    const std::size_t n = std::get<devices::ValuesState>(s).values.size();
    if (n == s_.values.size()) return {};
    return core::Error{fmt::format("{}: {} values where it has {}", who(), n, s_.values.size())};
  }
  void TakeKindState(const devices::DeviceKindState& s) override { s_ = std::get<devices::ValuesState>(s); }

 private:
  std::vector<std::string> names_;
  devices::ValuesState s_;  // the last decoded value of each field
};

devices::Device* FindDevice(Spacecraft& sc, const std::string& name) {
  for (int i = 0; i < sc.devices().size(); ++i)
    if (sc.devices().at(i).name() == name) return &sc.devices().at(i);
  return nullptr;
}

}  // namespace

struct RmemBridge::SensorPlan {
  enum class Src { kCount, kTick, kSclk, kTime, kValue };
  struct F {
    const Field* field;
    Src src;
    const double* value;
  };
  const rmem::Block* block;
  const std::int64_t* tick;  // of the block's device's last sample
  std::uint32_t count = 0;
  std::vector<F> fields;
};

struct RmemBridge::CommandPlan {
  struct Wheel {
    devices::ReactionWheel* wheel;
    const Field* torque;
  };
  struct Valve {
    devices::Thruster* thruster;
    const Field *mode = nullptr, *seq = nullptr, *width = nullptr;
    std::uint32_t last_seq = 0;
  };
  const rmem::Block* block;
  std::vector<Wheel> wheels;
  std::vector<Valve> valves;
};

void RmemBridge::Save(core::StateWriter& w) const {
  w.Tag("BRDG", sc_.name());
  w.Put(pending_irq_);
  w.Put(last_irq_);
  w.Put<std::uint8_t>(lost_ ? 1 : 0);
  w.Put(rt_misses_in_row_);
  for (std::int64_t v : {missed_, losses_, published_, isc_to_fsw_, isc_from_fsw_, isc_dropped_}) w.Put(v);
  w.Put<std::uint64_t>(reports_.size());
  for (const auto& s : reports_) w.PutString(s);
  w.Put<std::uint64_t>(sensors_.size());
  for (const auto& p : sensors_) w.Put(p->count);
  w.Put<std::uint64_t>(commands_.size());
  for (const auto& c : commands_) {
    w.Put<std::uint64_t>(c->valves.size());
    for (const auto& v : c->valves) w.Put(v.last_seq);
  }
}

void RmemBridge::Load(core::StateReader& r) {
  if (!r.Expect("BRDG", sc_.name())) return;
  r.Get(pending_irq_);
  r.Get(last_irq_);
  first_ = true;  // the flight software was started again: its first RTI gets the start-up timeout
  lost_ = r.Get<std::uint8_t>() != 0;
  r.Get(rt_misses_in_row_);
  for (std::int64_t* v : {&missed_, &losses_, &published_, &isc_to_fsw_, &isc_from_fsw_, &isc_dropped_})
    r.Get(*v);
  const auto nr = r.Get<std::uint64_t>();
  if (!r.ok() || nr > r.remaining()) {
    r.Fail(fmt::format("bridge of '{}': {} reports", sc_.name(), nr));
    return;
  }
  reports_.clear();
  for (std::uint64_t i = 0; i < nr && r.ok(); ++i) reports_.push_back(r.GetString());
  if (r.Get<std::uint64_t>() != sensors_.size()) {
    r.Fail(
        fmt::format("bridge of '{}': another number of sensor blocks than {}", sc_.name(), sensors_.size()));
    return;
  }
  for (auto& p : sensors_) r.Get(p->count);
  if (r.Get<std::uint64_t>() != commands_.size()) {
    r.Fail(fmt::format("bridge of '{}': another number of command blocks than {}", sc_.name(),
                       commands_.size()));
    return;
  }
  for (auto& c : commands_) {
    if (r.Get<std::uint64_t>() != c->valves.size()) {
      r.Fail(fmt::format("bridge of '{}': block '{}' has another number of thrusters", sc_.name(),
                         c->block->name));
      return;
    }
    for (auto& v : c->valves) r.Get(v.last_seq);
  }
}

RmemBridge::RmemBridge(Spacecraft& sc, rmem::ReflectiveMemory& mem, RmemBridgeOptions o)
    : sc_(sc), mem_(mem), o_(std::move(o)) {}

RmemBridge::~RmemBridge() = default;

core::Result<std::unique_ptr<RmemBridge>> RmemBridge::Attach(Spacecraft& sc, rmem::ReflectiveMemory& mem,
                                                             RmemBridgeOptions options) {
  std::unique_ptr<RmemBridge> b(new RmemBridge(sc, mem, std::move(options)));
  const rmem::Layout& l = mem.layout();
  const std::string who = fmt::format("rmem bridge '{}' on spacecraft '{}'", l.name, sc.name());
  std::size_t largest = 0;
  for (const rmem::Block& blk : l.blocks) {
    largest = std::max<std::size_t>(largest, blk.size);
    if (blk.kind == rmem::BlockKind::kTelemetry) {
      for (const Field& f : blk.fields) {
        b->fsw_columns_.push_back(blk.name + "." + f.name);
        b->fsw_fields_.push_back({&blk, &f});
      }
      continue;
    }
    // Every device the block names must exist (else an optional block is skipped).
    std::string missing;
    if (!blk.device.empty() && FindDevice(sc, blk.device) == nullptr) missing = blk.device;
    for (const Field& f : blk.fields)
      if (missing.empty() && FindDevice(sc, f.device) == nullptr) missing = f.device;
    if (!missing.empty()) {
      if (blk.optional) {
        b->skipped_.push_back(fmt::format("block '{}' (no device '{}')", blk.name, missing));
        continue;
      }
      return core::Error{
          fmt::format("{}: block '{}': the spacecraft has no device '{}'", who, blk.name, missing)};
    }
    if (blk.kind == rmem::BlockKind::kSensor) {
      auto plan = std::make_unique<SensorPlan>();
      plan->block = &blk;
      devices::Device* main = FindDevice(sc, blk.device.empty() ? blk.fields.front().device : blk.device);
      const SampleView mv = ViewOf(*main);
      if (mv.tick == nullptr)
        return core::Error{fmt::format("{}: block '{}': device '{}' has no sample the bridge knows", who,
                                       blk.name, main->name())};
      plan->tick = mv.tick;
      for (const Field& f : blk.fields) {
        SensorPlan::F pf{&f, SensorPlan::Src::kValue, nullptr};
        if (f.map == "count") {
          pf.src = SensorPlan::Src::kCount;
        } else if (f.map == "tick") {
          pf.src = SensorPlan::Src::kTick;
        } else if (f.map == "sclk_ns") {
          pf.src = SensorPlan::Src::kSclk;
        } else if (f.map == "time_ns") {
          pf.src = SensorPlan::Src::kTime;
        } else {
          const SampleView v = ViewOf(*FindDevice(sc, f.device));
          std::string known = "count, tick, sclk_ns, time_ns";
          for (const auto& [name, ptr] : v.members) {
            known += ", " + name;
            if (name == f.map) pf.value = ptr;
          }
          if (pf.value == nullptr)
            return core::Error{
                fmt::format("{}: block '{}' field '{}': {} '{}' has no '{}' (expected one of {})", who,
                            blk.name, f.name, v.kind, f.device, f.map, known)};
          if (rmem::IsInteger(f.type) && f.lsb == 0)
            return core::Error{
                fmt::format("{}: block '{}' field '{}': an integer field of a real quantity needs lsb", who,
                            blk.name, f.name)};
        }
        plan->fields.push_back(pf);
      }
      b->sensors_.push_back(std::move(plan));
      continue;
    }
    auto plan = std::make_unique<CommandPlan>();
    plan->block = &blk;
    for (const Field& f : blk.fields) {
      devices::Device* d = FindDevice(sc, f.device);
      if (auto* w = dynamic_cast<devices::ReactionWheel*>(d)) {
        if (f.map != "torque_N_m")
          return core::Error{
              fmt::format("{}: block '{}' field '{}': reaction wheel '{}' takes torque_N_m, not '{}'", who,
                          blk.name, f.name, f.device, f.map)};
        plan->wheels.push_back({w, &f});
        if (std::find(b->wheels_.begin(), b->wheels_.end(), w) == b->wheels_.end()) b->wheels_.push_back(w);
      } else if (auto* t = dynamic_cast<devices::Thruster*>(d)) {
        auto it = std::find_if(plan->valves.begin(), plan->valves.end(),
                               [&](const CommandPlan::Valve& v) { return v.thruster == t; });
        if (it == plan->valves.end()) it = plan->valves.insert(plan->valves.end(), CommandPlan::Valve{t});
        if (f.map == "mode") {
          it->mode = &f;
        } else if (f.map == "seq") {
          it->seq = &f;
        } else if (f.map == "pulse_width_s") {
          it->width = &f;
        } else {
          return core::Error{fmt::format(
              "{}: block '{}' field '{}': thruster '{}' takes mode, seq or pulse_width_s, not '{}'", who,
              blk.name, f.name, f.device, f.map)};
        }
        if (std::find(b->thrusters_.begin(), b->thrusters_.end(), t) == b->thrusters_.end())
          b->thrusters_.push_back(t);
      } else {
        return core::Error{fmt::format("{}: block '{}' field '{}': device '{}' takes no commands", who,
                                       blk.name, f.name, f.device)};
      }
    }
    for (const auto& v : plan->valves)
      if (v.mode == nullptr || v.seq == nullptr)
        return core::Error{fmt::format("{}: block '{}': thruster '{}' needs a mode and a seq field", who,
                                       blk.name, v.thruster->name())};
    b->commands_.push_back(std::move(plan));
  }
  if (!b->fsw_fields_.empty()) {
    if (FindDevice(sc, "fsw") != nullptr)
      return core::Error{
          fmt::format("{}: a device is already named 'fsw' (the flight software's telemetry)", who)};
    auto t = std::make_shared<FswTelemetry>(b->fsw_columns_);
    b->fsw_values_ = &t->values();
    sc.AddDevice(std::move(t));
  }
  b->image_.assign(largest, 0);
  b->mail_.assign(std::max<std::size_t>(l.mailboxes.slot_bytes, 1), 0);
  RmemBridge* self = b.get();
  sc.On(Phase::kDeliver, [self](TickContext& c) { self->OnDeliver(c); });
  sc.On(Phase::kSensorsWritten, [self](TickContext& c) { self->OnSensors(c); });
  sc.On(Phase::kInterrupt, [self](TickContext& c) { self->OnInterrupt(c); });
  sc.On(Phase::kCommands, [self](TickContext& c) { self->OnCommands(c); });
  mem.SetRunState(rmem::RunState::kRunning);
  return b;
}

void RmemBridge::Stop() {
  mem_.Stop();
}

void RmemBridge::Report(std::string s) {
  if (o_.report) {
    o_.report(s);
  } else {
    std::fprintf(stderr, "%s\n", s.c_str());
  }
  reports_.push_back(std::move(s));
}

void RmemBridge::OnDeliver(TickContext& ctx) {
  const Message& m = ctx.sc.delivering();
  // The receive time stamp: this spacecraft's clock at the arrival (sub-tick, from the oscillator).
  const std::int64_t rx = ctx.sc.SclkFine(m.deliver_true).ns;
  if (mem_.PushToFsw({.from = m.from,
                      .to = m.to,
                      .sclk_ns = m.sent_sclk.ns,
                      .rx_sclk_ns = rx,
                      .size = m.size,
                      .data = m.data.data()})) {
    ++isc_to_fsw_;
  } else {
    ++isc_dropped_;
  }
}

void RmemBridge::OnSensors(TickContext& ctx) {
  mem_.SetSclk(ctx.sclk.ns, ctx.tick);
  for (auto& p : sensors_) {
    if (*p->tick != ctx.tick) continue;  // no new sample (not due, or a dropout)
    ++p->count;
    std::uint8_t* img = image_.data();
    std::fill(img, img + p->block->size, std::uint8_t{0});
    for (const auto& f : p->fields) {
      switch (f.src) {
        case SensorPlan::Src::kCount:
          rmem::EncodeFieldInt(img, *f.field, p->count);
          break;
        case SensorPlan::Src::kTick:
          rmem::EncodeFieldInt(img, *f.field, *p->tick);
          break;
        case SensorPlan::Src::kSclk:
          rmem::EncodeFieldInt(img, *f.field, ctx.sclk.ns);
          break;
        case SensorPlan::Src::kTime:
          rmem::EncodeFieldInt(img, *f.field, (core::kTick * *p->tick).ns);
          break;
        case SensorPlan::Src::kValue:
          rmem::EncodeField(img, *f.field, *f.value);
          break;
      }
    }
    mem_.Write(*p->block, img);
    ++published_;
  }
}

void RmemBridge::OnInterrupt(TickContext& ctx) {
  if (!o_.lockstep && last_irq_ != 0 && !lost_) {
    // Real time: the previous RTI should have been handled by now.
    if (static_cast<std::int32_t>(mem_.acknowledged() - last_irq_) < 0) {
      ++missed_;
      if (++rt_misses_in_row_ >= o_.realtime_misses_to_lose)
        Lose(ctx, fmt::format("{} interrupts in a row not acknowledged before the next", rt_misses_in_row_));
    } else {
      rt_misses_in_row_ = 0;
    }
  }
  pending_irq_ = mem_.RaiseInterrupt();
  last_irq_ = pending_irq_;
}

bool RmemBridge::WaitForAck(std::uint32_t irq, std::int64_t timeout_ns, std::string* why) {
  constexpr std::int64_t kSlice = 10'000'000;  // look at the FSW's liveness every 10 ms
  std::int64_t left = timeout_ns;
  for (;;) {
    const std::int64_t step = o_.fsw_status ? std::min(left, kSlice) : left;
    if (mem_.WaitAck(irq, step, o_.wait)) return true;
    left -= step;
    if (o_.fsw_status) {
      std::string s = o_.fsw_status();
      if (!s.empty()) {
        *why = fmt::format("the program ended: {}", s);
        return mem_.WaitAck(irq, 0, rmem::WaitMode::kSpin);  // it may have acknowledged before dying
      }
    }
    if (left <= 0) {
      *why = fmt::format("no acknowledgement within {} ms", timeout_ns / 1'000'000);
      return false;
    }
  }
}

void RmemBridge::OnCommands(TickContext& ctx) {
  const std::uint32_t irq = pending_irq_;
  pending_irq_ = 0;
  if (!o_.lockstep) {
    if (lost_ && static_cast<std::int32_t>(mem_.acknowledged() - last_irq_ + 1) >= 0 && last_irq_ != 0) {
      lost_ = false;
      rt_misses_in_row_ = 0;
      Report(fmt::format("spacecraft '{}' tick {}: flight software '{}' acknowledges interrupts again",
                         sc_.name(), ctx.tick, o_.fsw_name));
    }
    if (!lost_) {
      ApplyCommands(ctx);
      DrainOutgoing();
    }
    return;
  }
  if (irq == 0) return;  // no RTI this tick: nothing new from the FSW in lockstep
  if (lost_) {
    // No more waiting for a lost FSW; it is back once it has caught up with this RTI.
    if (mem_.WaitAck(irq, 0, rmem::WaitMode::kSpin)) {
      lost_ = false;
      Report(fmt::format("spacecraft '{}' tick {}: flight software '{}' acknowledges again from interrupt {}",
                         sc_.name(), ctx.tick, o_.fsw_name, irq));
      ApplyCommands(ctx);
      DrainOutgoing();
    } else {
      ++missed_;
    }
    return;
  }
  std::string why;
  const bool ok = WaitForAck(irq, first_ ? o_.first_ack_timeout_ns : o_.ack_timeout_ns, &why);
  first_ = false;
  if (!ok) {
    ++missed_;
    Lose(ctx, fmt::format("interrupt {} not acknowledged: {}", irq, why));
    return;
  }
  ApplyCommands(ctx);
  DrainOutgoing();
}

void RmemBridge::Lose(TickContext& ctx, const std::string& why) {
  lost_ = true;
  ++losses_;
  std::string status = o_.fsw_status ? o_.fsw_status() : "";
  const bool safe = o_.on_loss == FswLossPolicy::kSafeActuators;
  Report(fmt::format(
      "spacecraft '{}' tick {}: flight software '{}' lost ({}{}); {}", sc_.name(), ctx.tick, o_.fsw_name, why,
      status.empty() || why.find(status) != std::string::npos ? "" : "; " + status,
      safe ? "actuators safed (wheel torques zero, thrusters off)" : "holding the last commands"));
  if (safe) Safe(ctx);
}

void RmemBridge::Safe(TickContext& ctx) {
  for (auto* w : wheels_) w->SetTorqueCommand(0);
  for (auto* t : thrusters_) t->CommandOff(ctx.tick);
}

void RmemBridge::ReadFswTelemetry() {
  const rmem::Block* last = nullptr;
  std::uint8_t* img = image_.data();
  for (std::size_t i = 0; i < fsw_fields_.size(); ++i) {
    const auto& [blk, f] = fsw_fields_[i];
    if (blk != last) mem_.Read(*blk, img);
    last = blk;
    (*fsw_values_)[i] = rmem::IsInteger(f->type) && f->lsb == 0
                            ? static_cast<double>(rmem::DecodeFieldInt(img, *f))
                            : rmem::DecodeField(img, *f);
  }
}

void RmemBridge::ApplyCommands(TickContext& ctx) {
  if (fsw_values_ != nullptr) ReadFswTelemetry();
  for (auto& p : commands_) {
    std::uint8_t* img = image_.data();
    mem_.Read(*p->block, img);
    for (const auto& w : p->wheels) w.wheel->SetTorqueCommand(rmem::DecodeField(img, *w.torque));
    for (auto& v : p->valves) {
      const auto seq = static_cast<std::uint32_t>(rmem::DecodeFieldInt(img, *v.seq));
      if (seq == v.last_seq) continue;
      v.last_seq = seq;
      switch (rmem::DecodeFieldInt(img, *v.mode)) {
        case 1:
          v.thruster->CommandOn(ctx.tick);
          break;
        case 2:
          if (v.width != nullptr) v.thruster->CommandPulse(ctx.tick, rmem::DecodeField(img, *v.width));
          break;
        default:
          v.thruster->CommandOff(ctx.tick);
          break;
      }
    }
  }
}

void RmemBridge::DrainOutgoing() {
  rmem::MailboxMessage m;
  while (mem_.PopFromFsw(&m, mail_.data())) {
    if (sc_.Send(m.to, m.data, m.size)) ++isc_from_fsw_;
  }
}

}  // namespace fast::spacecraft
