// The device framework (DESIGN.md section 4, paper Section III.B). A device sits on a node of the
// multibody model, validates its parameters once in a static Create (an Error names the key and
// why), and is const afterwards except for its state and its commands. All of a device's mutable
// state is one DeviceState (device_state.h), plain data: state() copies it out, set_state() puts
// it back, and Save/Load write and read it.
//
// Scheduling: a device samples on the ticks (1 ms, core::kTick) where tick % divider == phase.
// One tick of the executive (spacecraft/spacecraft.h) is, in this order:
//   1. DeviceSet::Sample(sys, tick): every due device, in the order they were added, reads the
//      state at the start of the tick and writes its output sample;
//   2. flight software reads samples and writes commands;
//   3. DeviceSet::PrepareStep(sys, tick): actuators turn commands into what they apply over the
//      tick (continuous states integrate with the dynamics through integrate::ContinuousModel);
//   4. sys.Advance(integrator, kTick).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/devices/device_state.h"
#include "fast/devices/faults.h"
#include "fast/devices/random.h"
#include "fast/integrate/multibody_system.h"

namespace fast::devices {

using dynamics::Mat3;
using dynamics::Vec3;

// Sample on ticks where tick % divider == phase; divider >= 1, 0 <= phase < divider.
struct Rate {
  int divider = 1;
  int phase = 0;
  bool Due(std::int64_t tick) const { return tick % divider == phase; }
  // The sample period, exact.
  core::SimTime period() const { return core::kTick * divider; }
};

// Where a device sits and who it is (for its random stream and its messages).
struct DeviceConfig {
  std::string name;             // unique within its spacecraft
  std::string node;             // node of the multibody model it sits on
  std::uint32_t device_id = 0;  // < 65536; keys the random stream
  std::uint32_t spacecraft_id = 0;
  std::uint64_t run_seed = 0;
  Rate rate;
};

// Builds validation errors of the form "gyro 'g1': noise.arw_deg_per_rth must be >= 0 (got -1)",
// whose Error::key is the key named ("noise.arw_deg_per_rth"), under `key_prefix` when one is given
// (a checker of the params' `config` member has "config": key "config.rate.divider").
class ParamChecker {
 public:
  ParamChecker(const char* kind, const std::string& name, std::string key_prefix = {})
      : kind_(kind), name_(name), key_prefix_(std::move(key_prefix)) {}
  bool ok() const { return ok_; }
  const core::Error& error() const { return error_; }
  // Each records the first failure only.
  void AtLeast(const char* key, double v, double lo);
  void Above(const char* key, double v, double lo);
  void AtMost(const char* key, double v, double hi);
  void Finite(const char* key, double v);
  void Require(bool cond, const std::string& key, const std::string& why);
  core::Error Fail(const std::string& key, const std::string& why) const;

 private:
  const char* kind_;
  std::string name_;
  std::string key_prefix_;
  core::Error error_;
  bool ok_ = true;
};

// Validates the common configuration against the model; returns the node index or an Error whose
// key is that of the params' `config` member ("config.node", "config.rate.divider": every Create
// passes its params' config).
core::Result<int> ResolveConfig(const char* kind, const DeviceConfig& c, const dynamics::Model& m);

// Gravitational acceleration of the model's environment at an inertial point, m/s^2 (the field the
// dynamics applies at centres of mass, evaluated at p_W).
Vec3 GravityAt(const dynamics::Environment& env, const Vec3& p_W);

// What every device shares.
class Device {
 public:
  virtual ~Device() = default;
  const std::string& name() const { return config_.name; }
  const DeviceConfig& config() const { return config_; }
  int node() const { return node_; }
  const Rate& rate() const { return config_.rate; }
  // Called only on ticks where rate().Due(tick); reads sys at the start of the tick (kinematics and
  // accelerations valid). Returns false if it gave no output (a dropout). Must not allocate or throw.
  virtual bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) = 0;
  // Schedules a fault (before the run); refused, naming the device and why, if it does not apply.
  virtual core::Status ScheduleFault(const Fault& f) = 0;
  // Telemetry of the last sample: the number of columns, their names (with units, e.g.
  // "rate_x_rad_s") and their values. Devices without telemetry keep the defaults.
  virtual int telemetry_width() const { return 0; }
  virtual void TelemetryNames(std::vector<std::string>& names) const { (void)names; }
  virtual void Telemetry(double* out) const { (void)out; }
  // When each scheduled fault took effect and ended.
  const std::vector<FaultEvent>& fault_log() const { return fault_state_.log; }
  // Actuators: fix what is applied over tick [tick, tick + 1). Returns true if that changed, so the
  // system's derivative must be refreshed. Must not allocate or throw.
  virtual bool PrepareStep(const integrate::MultibodySystem& sys, std::int64_t tick) {
    (void)sys;
    (void)tick;
    return false;
  }

  // The device's mutable state, a copy (device_state.h). Continuous states (a wheel's momentum, a
  // tank) are the system's.
  DeviceState state() const { return {fault_state_, kind_state()}; }
  // Whether `s` fits this device: a state of its kind, with one phase per scheduled fault (and for
  // the kinds with sizes, its sizes); refusals name the device.
  core::Status CheckState(const DeviceState& s) const;
  // Sets the state (CheckState first; a refused state changes nothing). Keeps the capacity the
  // fault log reserved, so later ticks still allocate nothing.
  core::Status set_state(const DeviceState& s);

  // Checkpoints (core/archive.h) of state(): a tag of the kind's code and the device's name, the
  // fault schedule's state, then the kind's state (SaveKindState). Load reads that into a device
  // created, attached and given its faults as the saved one was; it never throws, a mismatch fails
  // the reader naming the device, and a failed Load changes nothing.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 protected:
  Device(DeviceConfig config, int node) : config_(std::move(config)), node_(node) {}
  // The four-character code of the device's kind in its checkpoint tag.
  virtual std::string_view state_code() const { return "DEVC"; }
  // The derived device's own state. The defaults: NoState, for a device whose only state is its
  // fault schedule; every device with more overrides all three. CheckKindState sees a state of the
  // alternative kind_state() returns (CheckState checked that).
  virtual DeviceKindState kind_state() const { return NoState{}; }
  virtual core::Status CheckKindState(const DeviceKindState& s) const {
    (void)s;
    return {};
  }
  virtual void TakeKindState(const DeviceKindState& s) { (void)s; }
  // Schedules a fault on the device's schedule (for ScheduleFault); `kind` names it in refusals.
  core::Status AddFault(const char* kind, const Fault& f, std::initializer_list<FaultKind> allowed) {
    return faults_.Add(kind, config_.name, f, allowed, fault_state_);
  }
  // The effects of the faults at time t (logs those that start or end). No allocation.
  FaultEffects EvaluateFaults(core::SimTime t) { return faults_.Evaluate(t, fault_state_); }
  // "device 'name'": how errors name it.
  std::string who() const;
  DeviceConfig config_;
  int node_;
  FaultSchedule faults_;
  FaultScheduleState fault_state_;
};

// Refreshes the system's cached derivative after a model's inputs changed outside sys.SetInputs.
void RefreshDerivative(integrate::MultibodySystem& sys);

// The devices of one spacecraft, sampled in the order they were added (fixed, documented).
class DeviceSet {
 public:
  // Adds a device (before the run); returns it for commands and outputs.
  template <typename D>
  std::shared_ptr<D> Add(std::shared_ptr<D> d) {
    devices_.push_back(d);
    return d;
  }
  // Samples every device due at this tick, in insertion order. Returns how many gave output.
  int Sample(const integrate::MultibodySystem& sys, std::int64_t tick);
  // Lets every actuator fix its loads for this tick; refreshes sys's derivative if any changed.
  void PrepareStep(integrate::MultibodySystem& sys, std::int64_t tick);
  int size() const { return static_cast<int>(devices_.size()); }
  Device& at(int i) { return *devices_[i]; }
  // Every device's state, in order (a copy).
  std::vector<DeviceState> state() const;
  // Whether set_state would take `s`: as many states as devices, each one its device takes
  // (Device::CheckState).
  core::Status CheckState(const std::vector<DeviceState>& s) const;
  // Sets every device's state; refuses, changing nothing, what CheckState refuses.
  core::Status set_state(const std::vector<DeviceState>& s);
  // Every device's state in order (Device::Save); Load refuses another number of devices, and each
  // device its own tag, so a set built differently fails where it first differs.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  std::vector<std::shared_ptr<Device>> devices_;
};

}  // namespace fast::devices
