// Vehicle model files (vehicles/*.yaml): one per vehicle type, shared by spacecraft. A file gives
// the bodies (mass properties, joint, flexible modes), the nodes, and the vehicle's devices; it is
// compiled into a dynamics::Model through ModelBuilder, whose refusals are reported at the line of
// the offending body, joint or node. The schema is in the README ("Scenarios").
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/dynamics/model.h"
#include "fast/integrate/multibody_system.h"
#include "fast/scenario/device_spec.h"

namespace fast::scenario {

struct JointInfo {
  std::string name;  // the joint's name (default: its body's name)
  std::string body;  // the body it carries (its outboard side)
  dynamics::JointType type = dynamics::JointType::kFree;
};

struct VehicleSpec {
  std::string name;                 // `vehicle:` key
  std::string description;          // optional text
  std::string file;                 // the file it was read from (absolute, normalised)
  dynamics::ModelBuilder builder;   // bodies and nodes as read (no environment)
  dynamics::Model model;            // compiled with Environment::None (for checks and device creation)
  std::vector<JointInfo> joints;    // one per body, in file order
  std::vector<DeviceSpec> devices;  // in file order

  const JointInfo* FindJoint(const std::string& name) const;
  const DeviceSpec* FindDevice(const std::string& name) const;
};

// Reads and compiles a vehicle file; every error of the file in one Error, one per line
// ("FILE:LINE:COL: key 'bodies[1].inertia_kg_m2': body 'bus': inertia breaks ..."), with
// Error::details as LoadScenario's.
core::Result<VehicleSpec> LoadVehicle(const std::string& path);
// The same from text; `name` stands for the file in messages.
core::Result<VehicleSpec> ParseVehicle(const std::string& text, const std::string& name);

// The vehicle's model in an environment (the scenario's gravity).
core::Result<dynamics::Model> CompileModel(const VehicleSpec& vehicle, const dynamics::Environment& env);

// Creates the vehicle's enabled devices on `system` (whose model is the vehicle's, in any
// environment) and adds them to `set`; see CreateDevices in device_spec.h.
core::Result<std::vector<std::shared_ptr<devices::Device>>> CreateDevices(
    const VehicleSpec& vehicle, integrate::MultibodySystem& system, std::uint64_t run_seed,
    std::uint32_t spacecraft_id, devices::DeviceSet& set,
    devices::RelativeStateSource* relative_source = nullptr);

}  // namespace fast::scenario
