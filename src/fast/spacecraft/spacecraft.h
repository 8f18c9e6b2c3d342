// One spacecraft simulation and its executive (paper Sections III-IV, DESIGN.md section 2).
// A Spacecraft holds its multibody system and integrator, its devices, its SCLK, its PPS discipline,
// its mailboxes and its telemetry. The Formation (formation.h) drives many of them in lockstep or
// real time; Spacecraft::Tick is the whole of one tick and is the same in every mode.
//
// Three times are kept apart: true time (the formation's timeline: when a tick happens), SCLK time
// (what the spacecraft's clock register reads) and integrator time (the time of the dynamics state,
// the spacecraft's notion of true time). With global timing a tick n happens at true time n ms and
// the integrator integrates exactly 1 ms per tick; with local timing tick n happens when the
// spacecraft's own SCLK ticks (Sclk::TickTime) and the integrator integrates SCLK time, scaled by the
// PPS discipline when PPS is on. Wall-clock time is recorded beside both in real time.
//
// The order of events in tick n (fixed; equal-time events across spacecraft never interact within a
// tick, so this order alone makes runs deterministic):
//   1. clock: the register takes its tick-n value; PPS pulses at true times <= this tick's are
//      latched in order (the discipline's anchor moves);
//   2. messages: inbox messages with delivery time <= this tick's true time are delivered, in order
//      of (delivery time, sender, sequence number), to kDeliver callbacks;
//   3. sensors: every device due at tick n samples the state (at the integrator time of tick n), in
//      the order devices were added; then kSensorsWritten callbacks (write sensor data);
//   4. interrupt: if the RTI is due (n % rti_divider == 0), kInterrupt callbacks (flight software);
//   5. commands: kCommands callbacks (read commands), then every actuator fixes what it applies over
//      the tick (DeviceSet::PrepareStep);
//   6. telemetry: a row if n % telemetry_divider == 0 (the state and samples of tick n, the commands
//      applied over it);
//   7. advance: the dynamics to the integrator time of tick n + 1; then kAfterAdvance callbacks.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/devices/device.h"
#include "fast/integrate/integrator.h"
#include "fast/integrate/multibody_system.h"
#include "fast/sclk/host_clock.h"
#include "fast/sclk/sclk.h"

namespace fast::spacecraft {

using core::SimTime;

enum class Timing { kGlobal, kLocal };
const char* TimingName(Timing t);

// An inter-spacecraft message as the executive carries it. Fixed capacity: the tick loop allocates
// nothing. Link effects (delay, jitter, dropouts) are decided by a LinkModel (formation.h).
inline constexpr int kMaxMessageBytes = 512;
struct Message {
  std::uint32_t from = 0, to = 0;
  std::uint64_t seq = 0;   // per sender, from 0
  SimTime sent_true;       // true time of the sending tick
  SimTime sent_sclk;       // the sender's SCLK register then (the time tag)
  SimTime deliver_true;    // decided by the link
  std::uint16_t size = 0;  // bytes used in data
  std::array<std::uint8_t, kMaxMessageBytes> data{};
};

struct SpacecraftOptions {
  std::string name;
  std::uint32_t id = 0;    // index in the formation, < 65535
  std::uint64_t seed = 0;  // run seed (devices' streams and the clock's jitter)
  Timing timing = Timing::kGlobal;
  sclk::SclkParams clock;
  // The SCLK on the host's clock (real time, local timing only): sclk::HostTimeline.
  sclk::HostSource host_clock;
  bool pps = true;                           // local timing: discipline integrator time
  SimTime pps_period = SimTime::Seconds(1);  // true time between pulses
  // A pulse interval whose SCLK advance differs from the period by more than this fraction is a
  // clock step (re-anchor, keep the rate), not drift (sclk::PpsDiscipline).
  double pps_max_rate_error = 1e-3;
  // Pulses from the head node over the network (PulseArrived) instead of the ideal pulse at every
  // whole period of true time: distributed real time.
  bool external_pps = false;
  int rti_divider = 1;         // interrupt every rti_divider ticks, >= 1
  int telemetry_divider = 10;  // a telemetry row every telemetry_divider ticks, >= 1
  integrate::IntegratorOptions integrator;
};

// A pulse of the head node that reached the spacecraft (Spacecraft::PulseArrived) and waits to be
// latched by a tick.
struct ExternalPulse {
  std::int64_t m;
  SimTime at;
};

// All of a spacecraft's mutable state between ticks, as plain copyable data (its model, options,
// callbacks and telemetry columns are fixed; telemetry rows are outputs, kept by the run).
// Spacecraft::data() copies it out, set_data() puts it into a spacecraft built and started the same
// way. The SCLK has none of its own (sclk::Sclk is a pure function of the tick); the devices'
// continuous states (wheel momentum, tank mass) are in system.x.
struct SpacecraftData {
  // The executive.
  std::int64_t tick = 0;                 // the next tick
  SimTime next_true;                     // its true time
  std::int64_t next_pulse = 1;           // the next PPS pulse to latch
  std::uint64_t seq = 0;                 // messages sent
  std::int64_t interrupts = 0;           // RTIs run
  std::int64_t delivered = 0;            // messages delivered
  std::vector<Message> outbox;           // sent, not yet taken by the formation
  std::vector<Message> inbox;            // routed, not yet delivered: a min-heap on (deliver_true, from, seq)
  std::vector<std::int64_t> pps_errors;  // external PPS: the error at each pulse latched
  std::vector<ExternalPulse> pulses_pending;  // external PPS: arrived, not latched yet
  // The parts.
  std::vector<devices::DeviceState> devices;  // in the order they were added
  integrate::SystemData system;
  integrate::IntegratorState integrator;
  sclk::PpsState pps;
};

class Spacecraft;

// What callbacks see of the tick they run in.
struct TickContext {
  Spacecraft& sc;
  std::int64_t tick;
  SimTime true_time;
  SimTime sclk;        // the register
  SimTime integ_time;  // of the dynamics state at this point of the tick
  bool interrupt;      // the RTI is due this tick
};

enum class Phase { kDeliver, kSensorsWritten, kInterrupt, kCommands, kAfterAdvance };

// A telemetry table: int64 time columns then double columns, one row per record.
struct Telemetry {
  std::vector<std::string> time_columns;  // tick, true_ns, sclk_ns, integ_ns, wall_ns
  std::vector<std::string> columns;       // q.., u.., continuous states, device columns
  std::vector<std::int64_t> times;        // rows x time_columns
  std::vector<double> values;             // rows x columns
  std::size_t rows() const { return time_columns.empty() ? 0 : times.size() / time_columns.size(); }
};

class Spacecraft {
 public:
  // `model` must outlive the spacecraft. Add devices and callbacks, then Start, then Tick.
  static core::Result<std::unique_ptr<Spacecraft>> Create(const dynamics::Model& model,
                                                          SpacecraftOptions options);

  const std::string& name() const { return o_.name; }
  std::uint32_t id() const { return o_.id; }
  const SpacecraftOptions& options() const { return o_; }
  integrate::MultibodySystem& system() { return sys_; }
  const integrate::MultibodySystem& system() const { return sys_; }
  devices::DeviceSet& devices() { return devices_; }
  const sclk::Sclk& clock() const { return clock_; }
  // The clock's fine count at true time t (a latch): the Sclk's, or the host clock's.
  SimTime SclkFine(SimTime t) const { return host_ ? host_->Fine(t) : clock_.Fine(t); }
  // The host timeline of an SCLK on its host (null for a synthetic clock).
  const sclk::HostTimeline* host_timeline() const { return host_ ? &*host_ : nullptr; }
  // Real time: CLOCK_MONOTONIC ns of true time 0, before the first tick (an SCLK on its host is
  // anchored there; a synthetic clock ignores it).
  void SetWallOrigin(std::int64_t mono_ns) {
    if (host_) host_->Anchor(mono_ns);
  }
  const sclk::PpsDiscipline& pps() const { return pps_; }

  // Adds a device; actuators with continuous states are attached to the system (before Start).
  template <typename D>
  std::shared_ptr<D> AddDevice(std::shared_ptr<D> d) {
    if constexpr (requires { d->Attach(sys_); }) d->Attach(sys_);
    return devices_.Add(std::move(d));
  }
  // Callbacks run in registration order within their phase.
  void On(Phase phase, std::function<void(TickContext&)> f);

  // Sets up telemetry columns and the clock; the system's state must be set. Refuses a second call.
  core::Status Start();
  // True time of the next tick.
  SimTime next_true_time() const { return next_true_; }
  std::int64_t next_tick() const { return tick_; }
  // Runs the next tick (the order above). `wall_ns` is recorded in telemetry (0 in lockstep).
  core::Status Tick(std::int64_t wall_ns = 0);

  // Queues a message to another spacecraft (from a callback); the formation routes it.
  bool Send(std::uint32_t to, const void* data, std::size_t size);
  // Messages sent since the last TakeOutbox (the formation takes them at exchanges).
  std::vector<Message>& outbox() { return outbox_; }
  // Adds a routed message to the inbox (delivery time already decided).
  void Receive(const Message& m);
  // The message being delivered (kDeliver callbacks only).
  const Message& delivering() const { return *delivering_; }

  const Telemetry& telemetry() const { return telemetry_; }
  Telemetry& telemetry() { return telemetry_; }
  // Makes room for this many telemetry rows (after Start), so a long run does not regrow them.
  void ReserveTelemetry(std::size_t rows);
  // Counts.
  std::int64_t interrupts() const { return interrupts_; }
  std::int64_t delivered() const { return delivered_; }
  std::int64_t sent() const { return static_cast<std::int64_t>(seq_); }

  // External PPS (options().external_pps): pulse m >= 1 of the head node reached this spacecraft at
  // true time `arrival` (its host's clock less the run's origin). Any thread; the next tick latches
  // the SCLK's fine count at `arrival` and the discipline moves its anchor (pulses arriving out of
  // order or twice are ignored).
  void PulseArrived(std::int64_t m, SimTime arrival);
  // Turns external pulses on (before Start): for a spacecraft built from a scenario that a
  // distributed real-time run then feeds.
  void set_external_pps(bool on) {
    FAST_CHECK(!started_, "Spacecraft::set_external_pps after Start");
    o_.external_pps = on;
  }
  // Integrator-time error against the head node at each external pulse latched: the integrator time
  // the discipline gave the SCLK at the pulse's arrival (before the pulse moved the anchor) minus the
  // pulse's true time m * period, ns, in order.
  const std::vector<std::int64_t>& pps_errors() const { return pps_errors_; }

  // The spacecraft's mutable state between ticks (after Start), a copy. May allocate; Tick does not.
  SpacecraftData data() const;
  // Sets it into a spacecraft built and started from the same model and options; the next Tick then
  // continues as the source's would have. Refused, changing nothing, for data of a spacecraft built
  // otherwise (another number or kind of devices, other state sizes, another integrator) or whose
  // tick is not at its true time, naming the spacecraft and what differs.
  core::Status set_data(const SpacecraftData& d);
  // Whether set_data would take `d` (what it refuses and why).
  core::Status CheckData(const SpacecraftData& d) const;
  // Checkpoints of data(): a tag, the executive's counters and queues, then the devices, the system,
  // the integrator and the PPS discipline, each in its own byte form. The external-PPS members
  // (pps_errors, pulses_pending) are not written: checkpoints are taken in lockstep, where there are
  // none. Load reads into a spacecraft built and started as the saved one was.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  Spacecraft(const dynamics::Model& model, SpacecraftOptions o);
  void Run(Phase p, TickContext& ctx);
  SimTime TrueTimeOf(std::int64_t n) const;
  SimTime IntegratorTarget(std::int64_t n) const;
  void Record(const TickContext& ctx, std::int64_t wall_ns);
  void LatchArrived(SimTime now);
  // Refuses a tick whose true time is not `next_true`.
  core::Status CheckTick(std::int64_t tick, SimTime next_true) const;
  // Takes the executive's counters and queues of `d` (not the external-PPS members).
  void SetExecutive(const SpacecraftData& d);

  SpacecraftOptions o_;
  integrate::MultibodySystem sys_;
  std::unique_ptr<integrate::Integrator> integrator_;
  devices::DeviceSet devices_;
  sclk::Sclk clock_;
  std::optional<sclk::HostTimeline> host_;
  sclk::PpsDiscipline pps_;
  std::array<std::vector<std::function<void(TickContext&)>>, 5> callbacks_;
  bool started_ = false;
  std::int64_t tick_ = 0;
  SimTime next_true_;
  std::int64_t next_pulse_ = 1;
  std::vector<Message> outbox_;
  std::vector<Message> inbox_;  // a min-heap on (deliver_true, from, seq)
  const Message* delivering_ = nullptr;
  std::uint64_t seq_ = 0;
  Telemetry telemetry_;
  std::vector<double> row_;
  std::int64_t interrupts_ = 0;
  std::int64_t delivered_ = 0;
  // External pulses: (m, arrival) handed over by another thread.
  using Arrival = ExternalPulse;
  mutable std::mutex pulse_mu_;
  std::vector<Arrival> arrived_, latching_;
  std::atomic<bool> has_arrived_{false};
  std::vector<std::int64_t> pps_errors_;
};

}  // namespace fast::spacecraft
