// Telemetry columns of the stock devices: the last sample's fields, SI units in the names.
#include <string>
#include <vector>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"

namespace fast::devices {
namespace {

void Triad(std::vector<std::string>& names, const char* what, const char* unit) {
  for (const char* axis : {"x", "y", "z"}) names.push_back(std::string(what) + "_" + axis + "_" + unit);
}
template <std::size_t N>
double* Put(double* out, const std::array<double, N>& a) {
  for (std::size_t i = 0; i < N; ++i) *out++ = a[i];
  return out;
}

}  // namespace

int Gyro::telemetry_width() const {
  return 3;
}
void Gyro::TelemetryNames(std::vector<std::string>& names) const {
  Triad(names, "rate", "rad_s");
}
void Gyro::Telemetry(double* out) const {
  Put(out, s_.sample.rate_rad_s);
}

int Accelerometer::telemetry_width() const {
  return 3;
}
void Accelerometer::TelemetryNames(std::vector<std::string>& names) const {
  Triad(names, "sf", "m_s2");
}
void Accelerometer::Telemetry(double* out) const {
  Put(out, s_.sample.specific_force_m_s2);
}

int Imu::telemetry_width() const {
  return 6;
}
void Imu::TelemetryNames(std::vector<std::string>& names) const {
  Triad(names, "rate", "rad_s");
  Triad(names, "sf", "m_s2");
}
void Imu::Telemetry(double* out) const {
  Put(Put(out, s_.sample.rate_rad_s), s_.sample.specific_force_m_s2);
}

int StarTracker::telemetry_width() const {
  return 4;
}
void StarTracker::TelemetryNames(std::vector<std::string>& names) const {
  for (const char* c : {"q_w", "q_x", "q_y", "q_z"}) names.emplace_back(c);
}
void StarTracker::Telemetry(double* out) const {
  Put(out, s_.sample.q_WS);
}

int RelativeSensor::telemetry_width() const {
  return 4;
}
void RelativeSensor::TelemetryNames(std::vector<std::string>& names) const {
  names.emplace_back("range_m");
  Triad(names, "bearing", "1");
}
void RelativeSensor::Telemetry(double* out) const {
  *out++ = s_.sample.range_m;
  Put(out, s_.sample.bearing);
}

int OpticalMetrology::telemetry_width() const {
  return 1;
}
void OpticalMetrology::TelemetryNames(std::vector<std::string>& names) const {
  names.emplace_back("path_m");
}
void OpticalMetrology::Telemetry(double* out) const {
  *out = s_.sample.path_m;
}

int ReactionWheel::telemetry_width() const {
  return 2;
}
void ReactionWheel::TelemetryNames(std::vector<std::string>& names) const {
  names.emplace_back("speed_rad_s");
  names.emplace_back("torque_command_N_m");
}
void ReactionWheel::Telemetry(double* out) const {
  out[0] = s_.sample.speed_rad_s;
  out[1] = s_.sample.torque_command_N_m;
}

int Thruster::telemetry_width() const {
  return 2;
}
void Thruster::TelemetryNames(std::vector<std::string>& names) const {
  names.emplace_back("duty");
  names.emplace_back("propellant_kg");
}
void Thruster::Telemetry(double* out) const {
  out[0] = s_.sample.duty;
  out[1] = s_.sample.propellant_kg;
}

}  // namespace fast::devices
