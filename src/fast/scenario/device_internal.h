// Internals of device entries shared by the vehicle and scenario loaders (not installed).
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "fast/scenario/device_spec.h"

namespace fast::scenario::detail {

// Reads a device entry into d. A vehicle file's entry (override_layer false) needs name, kind and
// node, and starts from the kind's defaults with device_id = index + 1; a scenario's overlaid
// entry starts from d as the vehicle gave it. Returns false if the entry could not be read.
bool ReadDeviceEntry(const View& entry, int index, DeviceSpec& d, bool override_layer);
// Emits the kind's keys (and a relative sensor's target) into an open mapping.
void WriteDeviceFields(YAML::Emitter& out, const DeviceSpec& d);
// The kind's keys as YAML text (for comparisons).
std::string ParamsText(const DeviceSpec& d);
// The key, in a device entry, of the params key path a device's Create refused (Error::key): the
// stock kinds' field tables use the params' member names as keys, and the entry holds the config's
// members at its top level (config.node -> node; the rate as rate_hz or rate_divider, and
// rate_phase). "" (the entry itself) for a member no key sets.
std::string EntryKey(const View& entry, const std::string& key);
// Creates the device once against `model` (no system, any relative target) and reports a refusal
// at the key of `entry` it names.
void ValidateDevice(const View& entry, const DeviceSpec& spec, const dynamics::Model& model);

}  // namespace fast::scenario::detail
