// A two-axis fine sun sensor: a device of the user's own, written against the installed FAST package
// (find_package(FAST), FAST::devices) without changing FAST.
//
// The sensor looks along its node's +z (boresight). With s_N the unit vector to the Sun in node axes
// (the Sun direction is fixed in the inertial frame: deep space, no ephemeris), it reports, while the
// Sun is within the field of view (angle between s_N and +z below the half-angle), the two angles
//   alpha = atan2(s_x, s_z) + bias_x + n_x,   beta = atan2(s_y, s_z) + bias_y + n_y   (rad)
// with n white Gaussian noise of 1 sigma `noise_deg` per angle from the device's counter-based
// stream (sample index = tick, block 0), and the unit vector they describe. Outside the field of view
// it still answers, with sun_in_fov = false (a real sensor's "no Sun" flag).
// Faults: kDropout (no output), kNoiseIncrease (noise * factor), kBiasStep (value[0], value[1]: rad
// added to alpha and beta). Telemetry: the last sample's flag and angles.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fast/devices/device.h"

namespace example {

struct SunSensorParams {
  fast::devices::DeviceConfig config;
  fast::devices::Vec3 sun_direction_W = fast::devices::Vec3::UnitX();  // towards the Sun (normalised)
  double fov_half_angle_deg = 60;                                      // in (0, 90)
  double noise_deg = 0;                                                // 1 sigma per angle, >= 0
  std::array<double, 2> bias_deg{0, 0};                                // added to alpha and beta
};

struct SunSensorSample {
  std::int64_t tick = -1;
  fast::core::SimTime time;  // tick * 1 ms
  bool sun_in_fov = false;
  double alpha_rad = 0, beta_rad = 0;  // zero when the Sun is outside the field of view
  std::array<double, 3> sun_N{};       // unit vector from the measured angles, node axes
};

class SunSensor final : public fast::devices::Device {
 public:
  // Validates the parameters once; a bad one is refused naming the key and why.
  static fast::core::Result<std::shared_ptr<SunSensor>> Create(const fast::dynamics::Model& m,
                                                               const SunSensorParams& p);
  bool Sample(const fast::integrate::MultibodySystem& sys, std::int64_t tick) override;
  fast::core::Status ScheduleFault(const fast::devices::Fault& f) override;
  const SunSensorSample& sample() const { return sample_; }
  const SunSensorParams& params() const { return params_; }  // as validated
  // Telemetry columns of the last sample: sun_in_fov (0 or 1), alpha_rad, beta_rad.
  int telemetry_width() const override { return 3; }
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  SunSensor(const SunSensorParams& p, int node);
  SunSensorParams params_;
  fast::devices::Vec3 sun_W_;
  double cos_fov_, sigma_rad_;
  std::array<double, 2> bias_rad_;
  fast::devices::RandomStream rng_;
  SunSensorSample sample_;
};

}  // namespace example
