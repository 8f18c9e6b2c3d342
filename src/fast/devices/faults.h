// Faults scheduled by time. A fault is active over [start, end) of simulated time; a
// sensor fault changes every sample taken at or after start, an actuator fault every tick that
// starts at or after start. Each device keeps its own schedule and a log of when each fault took
// effect and ended (preallocated when the fault is scheduled: the step loop allocates nothing).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/math/spatial.h"

namespace fast::devices {

enum class FaultKind : std::uint8_t {
  kSensorStuck,       // sensors: output stuck at `value` (units of the output, SI)
  kBiasStep,          // sensors: bias += `value` (SI)
  kNoiseIncrease,     // sensors: white-noise density * `factor` (>= 0)
  kDropout,           // sensors: no output
  kThrusterStuckOn,   // thruster: fully open whatever the commands
  kThrusterStuckOff,  // thruster: closed whatever the commands
  kThrustDegraded,    // thruster: thrust and flow * `factor` (in [0, 1])
  kWheelFailed,       // reaction wheel: no motor torque (friction still acts)
  kWheelFriction,     // reaction wheel: friction * `factor` (>= 0)
};
const char* FaultKindName(FaultKind k);

inline constexpr core::SimTime kForever{std::numeric_limits<std::int64_t>::max()};

struct Fault {
  FaultKind kind = FaultKind::kSensorStuck;
  core::SimTime start;
  core::SimTime end = kForever;
  math::Vec3 value = math::Vec3::Zero();
  double factor = 1.0;
};

// The combined effect of the faults active at one time.
struct FaultEffects {
  bool stuck = false;
  math::Vec3 stuck_value = math::Vec3::Zero();
  math::Vec3 bias_step = math::Vec3::Zero();
  double noise_factor = 1.0;
  bool dropout = false;
  bool stuck_on = false, stuck_off = false;
  double thrust_factor = 1.0;
  bool wheel_failed = false;
  double friction_factor = 1.0;
};

struct FaultEvent {
  core::SimTime time;  // the sample or tick time at which the change took effect
  FaultKind kind;
  bool started;  // false: the fault ended
};

// The mutable part of a fault schedule: where each fault is and when each took effect and ended
// (plain data, copied into checkpoints and clones). `log` keeps the capacity FaultSchedule::Add
// reserved, so evaluating never allocates.
struct FaultScheduleState {
  std::vector<std::uint8_t> phase;  // per scheduled fault: 0 pending, 1 active, 2 ended
  std::vector<FaultEvent> log;
};

// The scheduled faults (parameters, fixed before the run); their progress is a FaultScheduleState
// the owner keeps and passes in.
class FaultSchedule {
 public:
  // Before the run. `device` and `name` name the device in errors; `allowed` lists the kinds that
  // apply to it. A refusal's Error::key is the Fault member at fault: "kind", "start" (a negative
  // start), "end" (an end not after the start), "value" or "factor". Grows `s` for the new fault.
  core::Status Add(const char* device, const std::string& name, const Fault& f,
                   std::initializer_list<FaultKind> allowed, FaultScheduleState& s);
  // Effects at time t (non-decreasing between calls); logs faults that start or end in `s`. No
  // allocation.
  FaultEffects Evaluate(core::SimTime t, FaultScheduleState& s) const;
  std::size_t size() const { return faults_.size(); }
  bool empty() const { return faults_.empty(); }
  // Whether `s` fits this schedule (one phase in 0..2 per fault, at most two log entries per fault);
  // `who` names the device in the refusal ("device 'g1'").
  core::Status Check(const FaultScheduleState& s, std::string_view who) const;

 private:
  std::vector<Fault> faults_;
};

// Checkpoints of a schedule's state: the phases and the log (the faults themselves are parameters,
// scheduled again on the rebuilt device). Load reads into `s` sized for the same faults (s.phase
// has one element per fault); `who` names the device in its errors.
void SaveFaultState(core::StateWriter& w, const FaultScheduleState& s);
void LoadFaultState(core::StateReader& r, FaultScheduleState& s, std::string_view who);

}  // namespace fast::devices
