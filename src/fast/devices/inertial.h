// Inertial sensors: gyro triad, accelerometer triad and the IMU that carries both.
//
// Per axis, at sample k with period T (the device's rate), the reading is
//   y = Q(sat((I + diag(scale_factor) + M) x + b + b_gm + b_rw + n_white))
// x: the truth in node axes (angular velocity for a gyro; specific force, the node's inertial
// acceleration minus gravity at the node, for an accelerometer);
// b: constant bias; b_gm: first-order Gauss-Markov bias (bias instability), stationary standard
// deviation sigma and correlation time tau, propagated exactly: b' = e^(-T/tau) b + sigma
// sqrt(1 - e^(-2T/tau)) w, started from its stationary distribution; b_rw: random walk
// b' = b + K sqrt(T) w (rate/acceleration random walk K); n_white = N / sqrt(T) w (angle/velocity
// random walk N: the Allan deviation at averaging time t is N / sqrt(t)); M: small misalignment
// (zero diagonal); sat: clamp to +-range (0: none); Q: rounded to a multiple of resolution (0: none).
// Random w from the device's counter-based stream at sample index = tick.
#pragma once

#include <array>

#include "fast/devices/device.h"

namespace fast::devices {

// The error model of one triad in SI units of the measured quantity (u: rad/s or m/s^2).
struct TriadErrors {
  Vec3 bias = Vec3::Zero();              // u
  double white_density = 0;              // N: u sqrt(s)
  double gm_sigma = 0;                   // u
  double gm_tau_s = 100;                 // s
  double random_walk_density = 0;        // K: u / sqrt(s)
  Vec3 scale_factor_ppm = Vec3::Zero();  // per axis, 1e-6
  Mat3 misalignment_rad = Mat3::Zero();  // small-angle coupling; diagonal must be zero
  double resolution = 0;                 // u per count; 0: not quantised
  double range = 0;                      // |y| <= range; 0: unlimited
};

// A triad's discrete state is a TriadState (device_state.h); each kind's state and sample are there
// too.

// One reading; draws normals from blocks [block0, block0 + 7) of sample `tick` (the same draws
// whatever the faults, so a fault changes nothing but its own effect).
Vec3 MeasureTriad(const TriadErrors& e, TriadState& s, const RandomStream& rng, std::int64_t tick, double T,
                  std::uint32_t block0, const Vec3& truth, const FaultEffects& fx = {});

// ---- Gyro ----
struct GyroNoise {
  double arw_deg_per_rth = 0;             // angle random walk, deg/sqrt(h)
  double bias_instability_deg_per_h = 0;  // Gauss-Markov bias standard deviation, deg/h
  double bias_correlation_time_s = 100;   // Gauss-Markov correlation time, s
  double rrw_deg_per_h_rth = 0;           // rate random walk, deg/h/sqrt(h)
};
struct GyroParams {
  DeviceConfig config;
  Vec3 bias_deg_per_h = Vec3::Zero();
  GyroNoise noise;
  Vec3 scale_factor_ppm = Vec3::Zero();
  Mat3 misalignment_rad = Mat3::Zero();
  double resolution_rad_s = 0;  // 0: not quantised
  double range_rad_s = 0;       // 0: unlimited
};

// Converts user units to the triad model (rad/s).
TriadErrors GyroErrors(const GyroParams& p);

class Gyro final : public Device {
 public:
  static core::Result<std::shared_ptr<Gyro>> Create(const dynamics::Model& m, const GyroParams& p);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  core::Status ScheduleFault(const Fault& f) override;
  const GyroSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  Gyro(const GyroParams& p, int node);
  std::string_view state_code() const override { return "GYRO"; }
  DeviceKindState kind_state() const override { return s_; }
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<GyroState>(s); }
  TriadErrors errors_;
  RandomStream rng_;
  GyroState s_;
};

// ---- Accelerometer ----
struct AccelerometerNoise {
  double vrw_m_s2_per_rhz = 0;           // velocity random walk, m/s^2/sqrt(Hz) = m/s/sqrt(s)
  double bias_instability_m_s2 = 0;      // Gauss-Markov bias standard deviation, m/s^2
  double bias_correlation_time_s = 100;  // s
  double arw_m_s3_per_rhz = 0;           // acceleration (bias) random walk, m/s^3/sqrt(Hz)
};
struct AccelerometerParams {
  DeviceConfig config;
  Vec3 bias_m_s2 = Vec3::Zero();
  AccelerometerNoise noise;
  Vec3 scale_factor_ppm = Vec3::Zero();
  Mat3 misalignment_rad = Mat3::Zero();
  double resolution_m_s2 = 0;
  double range_m_s2 = 0;
};

TriadErrors AccelerometerErrors(const AccelerometerParams& p);
// Specific force at a node, node axes: inertial acceleration of its origin minus gravity there.
Vec3 SpecificForceAtNode(const integrate::MultibodySystem& sys, int node);

class Accelerometer final : public Device {
 public:
  static core::Result<std::shared_ptr<Accelerometer>> Create(const dynamics::Model& m,
                                                             const AccelerometerParams& p);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  core::Status ScheduleFault(const Fault& f) override;
  const AccelerometerSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  Accelerometer(const AccelerometerParams& p, int node);
  std::string_view state_code() const override { return "ACCL"; }
  DeviceKindState kind_state() const override { return s_; }
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<AccelerometerState>(s); }
  TriadErrors errors_;
  RandomStream rng_;
  AccelerometerState s_;
};

// ---- IMU: both triads on one node, one rate, one sample ----
// Faults: kSensorStuck, kBiasStep and kNoiseIncrease with Fault::value in rad/s act on the gyro
// triad; schedule them through ScheduleAccelerometerFault to act on the accelerometer triad (m/s^2).
// A kDropout drops the whole sample.
struct ImuParams {
  DeviceConfig config;  // the gyro's and accelerometer's own configs are ignored
  GyroParams gyro;
  AccelerometerParams accelerometer;
};

class Imu final : public Device {
 public:
  // A triad's refusal is "imu: " and the triad's error, its key under "gyro" or "accelerometer"
  // ("accelerometer.range_m_s2").
  static core::Result<std::shared_ptr<Imu>> Create(const dynamics::Model& m, const ImuParams& p);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  core::Status ScheduleFault(const Fault& f) override;
  const ImuSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;
  core::Status ScheduleAccelerometerFault(const Fault& f);
  const std::vector<FaultEvent>& accelerometer_fault_log() const { return s_.accelerometer_faults.log; }

 private:
  Imu(const ImuParams& p, int node);
  std::string_view state_code() const override { return "IMU"; }
  DeviceKindState kind_state() const override { return s_; }
  core::Status CheckKindState(const DeviceKindState& s) const override;
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<ImuState>(s); }
  TriadErrors gyro_, accel_;
  FaultSchedule accel_faults_;  // faults_ holds the gyro triad's and the dropouts
  RandomStream rng_;
  ImuState s_;
};

}  // namespace fast::devices
