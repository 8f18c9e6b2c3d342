// Device entries of vehicle files: typed specs of the stock device kinds, a registry for custom
// kinds, and the creation of Device objects once a spacecraft's model exists.
//
// A device entry is a mapping with the common keys
//   name (required), kind (required), node (required), device_id (default: position in the
//   vehicle's device list + 1), rate_hz or rate_divider (default divider 1: every 1 ms tick),
//   rate_phase (ticks, default 0), enabled (default true)
// and the keys of its kind (the parameter structs of src/fast/devices, key for key; see the README).
// Stock kinds: gyro, accelerometer, imu, star_tracker, relative_sensor, optical_metrology,
// reaction_wheel, thruster. Any other kind must have been registered with RegisterDeviceKind
// before the file is loaded.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "fast/core/error.h"
#include "fast/devices/actuators.h"
#include "fast/devices/device.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "fast/scenario/reader.h"

namespace fast::scenario {

// What a custom kind's maker receives when a spacecraft's devices are created.
struct DeviceMakeArgs {
  const dynamics::Model& model;
  devices::DeviceConfig config;                             // spacecraft_id and run_seed filled in
  integrate::MultibodySystem* system = nullptr;             // nullptr: validation only (at load)
  devices::RelativeStateSource* relative_source = nullptr;  // may be nullptr
};
// Creates a custom device (and, when args.system is set, attaches its continuous states).
using DeviceMaker = std::function<core::Result<std::shared_ptr<devices::Device>>(const DeviceMakeArgs&)>;
// A custom kind's factory. It reads the kind's own keys from the device entry through the strict
// reader (so its errors carry file:line:col, and every key of the entry that neither the factory
// nor the common keys ask for is an unknown-key error) and returns the maker, or an Error that is
// reported at the entry. With scenario overrides the entry is the vehicle's, overlaid.
using DeviceFactory = std::function<core::Result<DeviceMaker>(const View& entry)>;

struct CustomDeviceParams {
  DeviceMaker make;
};

using DeviceParams =
    std::variant<devices::GyroParams, devices::AccelerometerParams, devices::ImuParams,
                 devices::StarTrackerParams, devices::RelativeSensorParams, devices::OpticalMetrologyParams,
                 devices::ReactionWheelParams, devices::ThrusterParams, CustomDeviceParams>;

struct DeviceSpec {
  std::string kind;              // registry name
  devices::DeviceConfig config;  // name, node, device_id, rate; spacecraft_id and run_seed set at creation
  bool enabled = true;           // false: not created
  // relative_sensor, optical_metrology: the target's name; a scenario resolves it into the params'
  // target_spacecraft id (a vehicle file alone leaves it empty).
  std::string target_spacecraft;
  DeviceParams params;  // the params' own `config` is not used (this spec's is)
  View source;          // the entry as read (for overrides and messages)
};
// Same kind, config, enabled flag, target and parameters (custom kinds: kind and config only).
bool operator==(const DeviceSpec& a, const DeviceSpec& b);

// The stock kinds, in the order above.
const std::vector<std::string>& StockDeviceKinds();
// Registers a device kind. Refused if the name is empty, a stock kind, or already registered.
// Thread-safe; call before loading the files that name it.
core::Status RegisterDeviceKind(const std::string& name, DeviceFactory factory);
// Stock and registered kinds.
std::vector<std::string> DeviceKindNames();
bool IsDeviceKind(const std::string& name);
// Fault kinds a device kind accepts (custom kinds: every kind; its ScheduleFault decides).
std::vector<devices::FaultKind> FaultKindsFor(const std::string& kind);

// Creates one device (kept const except for its state and commands). Actuators are attached to
// `system` when given. Relative sensors and optical metrology need `relative_source`.
core::Result<std::shared_ptr<devices::Device>> CreateDevice(
    const DeviceSpec& spec, const dynamics::Model& model, integrate::MultibodySystem* system,
    std::uint64_t run_seed, std::uint32_t spacecraft_id, devices::RelativeStateSource* relative_source);

// Creates every enabled device of the list, attaches actuators to `system` and adds them to `set`
// in list order; returns them in that order (disabled devices are skipped).
core::Result<std::vector<std::shared_ptr<devices::Device>>> CreateDevices(
    const std::vector<DeviceSpec>& specs, integrate::MultibodySystem& system, std::uint64_t run_seed,
    std::uint32_t spacecraft_id, devices::DeviceSet& set,
    devices::RelativeStateSource* relative_source = nullptr);

}  // namespace fast::scenario
