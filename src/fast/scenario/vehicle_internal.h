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
// The node of a vehicle file a ModelBuilder::Compile refusal belongs to, from its Error::key
// ("bodies[i]" and "nodes[i]" are the file's entries, added in file order): the BodySpec member's
// key (mass -> mass_kg, or parts; joint.parent_node -> joint.parent_node, ...), else the nearest
// present node on the way (the entry, the list).
View ModelErrorAt(const View& root, const std::string& key);
// Reads a vehicle document into v (diagnostics into doc); true when it had no error.
bool ReadVehicle(const Document& doc, VehicleSpec& v);

}  // namespace fast::scenario::detail
