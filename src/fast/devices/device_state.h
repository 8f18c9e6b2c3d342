// The mutable state of every device kind, as plain copyable structs (DESIGN.md section 3: the
// state is separate from the compiled model and is what a checkpoint writes and a clone copies).
//
// A device's parameters (noise densities, thrust, the scheduled faults) are fixed when it is
// created; everything that changes while it runs is one DeviceState:
//   faults  the progress of its fault schedule (phases and log);
//   kind    the state of its kind (one alternative of DeviceKindState): error processes (a triad's
//           Gauss-Markov and random-walk biases), commands and what is applied over the tick (a
//           wheel's torque, a valve's open and close times), the last sample.
// Random draws are addressed by (run seed, spacecraft, device, tick), not consumed, so there are no
// RNG counters to keep. Continuous states integrated with the dynamics (a wheel's momentum, a
// thruster's tank mass) are not here: they are the system's (integrate::MultibodySystem's x).
//
// Device::state() returns a copy; Device::set_state() refuses a state of another kind or one that
// does not fit the device (another number of faults), naming the device.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <variant>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/time.h"
#include "fast/devices/faults.h"
#include "fast/math/spatial.h"

namespace fast::devices {

// ---- Samples: a device's last output (written on its sample ticks, read by flight software) ----

struct GyroSample {
  std::int64_t tick = -1;              // tick of the sample (-1: none yet)
  core::SimTime time;                  // tick * kTick
  std::array<double, 3> rate_rad_s{};  // node axes
};
struct AccelerometerSample {
  std::int64_t tick = -1;
  core::SimTime time;
  std::array<double, 3> specific_force_m_s2{};  // node axes
};
struct ImuSample {
  std::int64_t tick = -1;
  core::SimTime time;
  std::array<double, 3> rate_rad_s{};
  std::array<double, 3> specific_force_m_s2{};
};
struct StarTrackerSample {
  std::int64_t tick = -1;
  core::SimTime time;
  std::array<double, 4> q_WS{1, 0, 0, 0};  // [w, x, y, z] of R_WS (sensor axes in inertial), w >= 0
};
struct RelativeSensorSample {
  std::int64_t tick = -1;
  core::SimTime time;
  double range_m = 0;
  std::array<double, 3> bearing{};     // unit vector, node axes
  std::array<double, 3> position_m{};  // range * bearing, node axes
};
struct OpticalMetrologySample {
  std::int64_t tick = -1;
  core::SimTime time;
  double path_m = 0;
};
struct ReactionWheelSample {
  std::int64_t tick = -1;
  core::SimTime time;
  double speed_rad_s = 0;     // relative to the body
  double momentum_N_m_s = 0;  // H about the spin axis
  double torque_command_N_m = 0;
};
struct ThrusterSample {
  std::int64_t tick = -1;
  core::SimTime time;
  double duty = 0;           // fraction of the current tick delivering thrust
  double propellant_kg = 0;  // tank mass
};

// ---- The state of each kind ----

// Discrete state of a gyro or accelerometer triad's error processes.
struct TriadState {
  math::Vec3 gm_bias = math::Vec3::Zero();
  math::Vec3 rw_bias = math::Vec3::Zero();
  bool started = false;  // gm_bias drawn from its stationary distribution
};

struct GyroState {
  TriadState triad;
  GyroSample sample;
};
struct AccelerometerState {
  TriadState triad;
  AccelerometerSample sample;
};
// The IMU's accelerometer triad has a fault schedule of its own (DeviceState::faults is the gyro
// triad's and the dropouts').
struct ImuState {
  TriadState gyro, accelerometer;
  FaultScheduleState accelerometer_faults;
  ImuSample sample;
};
struct StarTrackerState {
  StarTrackerSample sample;
};
struct RelativeSensorState {
  RelativeSensorSample sample;
};
struct OpticalMetrologyState {
  OpticalMetrologySample sample;
};
struct ReactionWheelState {
  double command = 0;            // torque written by flight software, N m
  double applied = 0;            // held over the current tick
  bool motor_failed = false;     // a kWheelFailed fault is active
  double friction_factor = 1.0;  // of the kWheelFriction faults active
  ReactionWheelSample sample;
};
// A valve time that is never reached.
inline constexpr std::int64_t kValveNever = std::numeric_limits<std::int64_t>::max() / 4;
struct ThrusterState {
  std::int64_t open_ns = kValveNever;   // valve commanded open, true time
  std::int64_t close_ns = kValveNever;  // valve commanded closed
  double duty = 0;                      // fraction of the current tick delivering thrust
  ThrusterSample sample;
};
// A device whose state is a fixed number of values (the flight software's telemetry block).
struct ValuesState {
  std::vector<double> values;
};
// A device whose only state is its fault schedule (the default of a user's own kind).
struct NoState {};

using DeviceKindState =
    std::variant<NoState, GyroState, AccelerometerState, ImuState, StarTrackerState, RelativeSensorState,
                 OpticalMetrologyState, ReactionWheelState, ThrusterState, ValuesState>;
// "gyro", "reaction wheel", ...: how refusals name a kind.
const char* KindName(const DeviceKindState& s);

struct DeviceState {
  FaultScheduleState faults;
  DeviceKindState kind;
};

// Checkpoints of a kind's state (after the device's tag and its fault state). Load reads into a
// state of the same kind whose sizes (fault phases, values) are the device's; `who` names the device
// in its errors.
void SaveKindState(core::StateWriter& w, const DeviceKindState& s);
void LoadKindState(core::StateReader& r, DeviceKindState& s, std::string_view who);

}  // namespace fast::devices
