// Internals of vehicle files shared with the scenario loader (not installed).
#pragma once

#include <string>

#include "fast/math/spatial.h"
#include "fast/scenario/vehicle.h"

namespace fast::scenario::detail {

// Absolute, lexically normal form of a path.
std::string NormalPath(const std::string& path);
// `quaternion: [w, x, y, z]` or `euler_deg: [roll, pitch, yaw]` (R = Rz(yaw) Ry(pitch) Rx(roll));
// neither leaves R as it is.
bool ReadRotation(const View& v, math::Mat3& R);
// A frame mapping {position_m, quaternion | euler_deg}; absent leaves T as it is.
bool ReadFrame(const View& v, math::Transform& T);
// Reads a vehicle document into v (diagnostics into doc); true when it had no error.
bool ReadVehicle(const Document& doc, VehicleSpec& v);

}  // namespace fast::scenario::detail
