// The sun sensor as a device kind of the scenario layer (FAST::scenario): after
// RegisterSunSensorKind(), a vehicle file can name it,
//   - {name: fss, kind: sun_sensor, node: sun_sensor, rate_hz: 20, noise_deg: 0.05,
//      fov_half_angle_deg: 57, sun_direction_W: [0, 0, 1], bias_deg: [0, 0]}
// with the common keys (name, kind, node, device_id, rate_hz or rate_divider, rate_phase, enabled)
// and the keys of SunSensorParams (defaults as there). The keys are read through the strict reader,
// so a bad or unknown key is reported as FILE:LINE:COL, and SunSensor::Create's refusals are
// reported at the key they name.
#pragma once

#include "fast/core/error.h"

namespace example {

inline constexpr const char* kSunSensorKind = "sun_sensor";

// Registers kind "sun_sensor". Call once, before loading files that name it.
fast::core::Status RegisterSunSensorKind();

}  // namespace example
