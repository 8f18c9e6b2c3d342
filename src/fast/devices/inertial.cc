#include "fast/devices/inertial.h"

#include <cmath>
#include <numbers>

namespace fast::devices {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// Checks what gyro and accelerometer share; keys carry the user's names.
void CheckCommon(ParamChecker& pc, const Vec3& bias, const char* bias_key, const Vec3& sf, const Mat3& mis,
                 double resolution, const char* res_key, double range, const char* range_key) {
  for (int i = 0; i < 3; ++i) {
    pc.Finite(bias_key, bias[i]);
    pc.Finite("scale_factor_ppm", sf[i]);
    pc.Require(std::abs(mis(i, i)) == 0.0, "misalignment_rad", "must have a zero diagonal");
    for (int j = 0; j < 3; ++j) pc.Finite("misalignment_rad", mis(i, j));
  }
  pc.AtLeast(res_key, resolution, 0);
  pc.AtLeast(range_key, range, 0);
}

double Quantise(double y, double q) {
  return q > 0 ? std::round(y / q) * q : y;
}
}  // namespace

Vec3 MeasureTriad(const TriadErrors& e, TriadState& s, const RandomStream& rng, std::int64_t tick, double T,
                  std::uint32_t block0, const Vec3& truth, const FaultEffects& fx) {
  const auto sample = static_cast<std::uint64_t>(tick);
  std::array<double, 2> z[5];
  for (std::uint32_t b = 0; b < 5; ++b) z[b] = rng.Normals(sample, block0 + b);
  const double* w = &z[0][0];  // w[0..3) white, [3..6) Gauss-Markov, [6..9) random walk
  if (!s.started) {
    const auto z0 = rng.Normals(sample, block0 + 5), z1 = rng.Normals(sample, block0 + 6);
    s.gm_bias = e.gm_sigma * Vec3(z0[0], z0[1], z1[0]);
    s.started = true;
  } else {
    const double phi = std::exp(-T / e.gm_tau_s);
    const double k = e.gm_sigma * std::sqrt(1.0 - phi * phi);
    const double q = e.random_walk_density * std::sqrt(T);
    for (int i = 0; i < 3; ++i) {
      s.gm_bias[i] = phi * s.gm_bias[i] + k * w[3 + i];
      s.rw_bias[i] += q * w[6 + i];
    }
  }
  Vec3 y = truth + 1e-6 * e.scale_factor_ppm.cwiseProduct(truth) + e.misalignment_rad * truth;
  const double white = fx.noise_factor * e.white_density / std::sqrt(T);
  for (int i = 0; i < 3; ++i) {
    if (fx.stuck) {
      y[i] = fx.stuck_value[i];
      continue;
    }
    double v = y[i] + e.bias[i] + fx.bias_step[i] + s.gm_bias[i] + s.rw_bias[i] + white * w[i];
    if (e.range > 0) v = std::clamp(v, -e.range, e.range);
    y[i] = Quantise(v, e.resolution);
  }
  return y;
}

// ---- Gyro ----

TriadErrors GyroErrors(const GyroParams& p) {
  TriadErrors e;
  e.bias = p.bias_deg_per_h * (kDeg / 3600.0);
  e.white_density = p.noise.arw_deg_per_rth * kDeg / 60.0;  // deg/sqrt(h) -> rad/sqrt(s)
  e.gm_sigma = p.noise.bias_instability_deg_per_h * kDeg / 3600.0;
  e.gm_tau_s = p.noise.bias_correlation_time_s;
  e.random_walk_density = p.noise.rrw_deg_per_h_rth * kDeg / (3600.0 * 60.0);  // -> rad/s/sqrt(s)
  e.scale_factor_ppm = p.scale_factor_ppm;
  e.misalignment_rad = p.misalignment_rad;
  e.resolution = p.resolution_rad_s;
  e.range = p.range_rad_s;
  return e;
}

core::Result<std::shared_ptr<Gyro>> Gyro::Create(const dynamics::Model& m, const GyroParams& p) {
  auto node = ResolveConfig("gyro", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("gyro", p.config.name);
  pc.AtLeast("noise.arw_deg_per_rth", p.noise.arw_deg_per_rth, 0);
  pc.AtLeast("noise.bias_instability_deg_per_h", p.noise.bias_instability_deg_per_h, 0);
  pc.Above("noise.bias_correlation_time_s", p.noise.bias_correlation_time_s, 0);
  pc.AtLeast("noise.rrw_deg_per_h_rth", p.noise.rrw_deg_per_h_rth, 0);
  CheckCommon(pc, p.bias_deg_per_h, "bias_deg_per_h", p.scale_factor_ppm, p.misalignment_rad,
              p.resolution_rad_s, "resolution_rad_s", p.range_rad_s, "range_rad_s");
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<Gyro>(new Gyro(p, *node));
}

Gyro::Gyro(const GyroParams& p, int node)
    : Device(p.config, node),
      errors_(GyroErrors(p)),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

constexpr std::initializer_list<FaultKind> kSensorFaults = {FaultKind::kSensorStuck, FaultKind::kBiasStep,
                                                            FaultKind::kNoiseIncrease, FaultKind::kDropout};

core::Status Gyro::ScheduleFault(const Fault& f) {
  return AddFault("gyro", f, kSensorFaults);
}

bool Gyro::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const FaultEffects fx = EvaluateFaults(core::kTick * tick);
  const Vec3 w_N =
      dynamics::NodeAngularVelocity(sys.model(), sys.workspace(), sys.state(), node_, dynamics::Frame::kNode);
  const Vec3 y = MeasureTriad(errors_, s_.triad, rng_, tick, rate().period().seconds(), 0, w_N, fx);
  if (fx.dropout) return false;  // the error processes run on; only the output is lost
  s_.sample.tick = tick;
  s_.sample.time = core::kTick * tick;
  for (int i = 0; i < 3; ++i) s_.sample.rate_rad_s[i] = y[i];
  return true;
}

// ---- Accelerometer ----

TriadErrors AccelerometerErrors(const AccelerometerParams& p) {
  TriadErrors e;
  e.bias = p.bias_m_s2;
  e.white_density = p.noise.vrw_m_s2_per_rhz;
  e.gm_sigma = p.noise.bias_instability_m_s2;
  e.gm_tau_s = p.noise.bias_correlation_time_s;
  e.random_walk_density = p.noise.arw_m_s3_per_rhz;
  e.scale_factor_ppm = p.scale_factor_ppm;
  e.misalignment_rad = p.misalignment_rad;
  e.resolution = p.resolution_m_s2;
  e.range = p.range_m_s2;
  return e;
}

Vec3 SpecificForceAtNode(const integrate::MultibodySystem& sys, int node) {
  const auto& m = sys.model();
  const auto& ws = sys.workspace();
  const auto& s = sys.state();
  const dynamics::Transform T_WN = dynamics::NodePose(m, ws, s, node);
  const Vec3 a_W = dynamics::NodeAcceleration(m, ws, s, node, dynamics::Frame::kInertial);
  return T_WN.R.transpose() * (a_W - GravityAt(m.environment(), T_WN.p));
}

core::Result<std::shared_ptr<Accelerometer>> Accelerometer::Create(const dynamics::Model& m,
                                                                   const AccelerometerParams& p) {
  auto node = ResolveConfig("accelerometer", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("accelerometer", p.config.name);
  pc.AtLeast("noise.vrw_m_s2_per_rhz", p.noise.vrw_m_s2_per_rhz, 0);
  pc.AtLeast("noise.bias_instability_m_s2", p.noise.bias_instability_m_s2, 0);
  pc.Above("noise.bias_correlation_time_s", p.noise.bias_correlation_time_s, 0);
  pc.AtLeast("noise.arw_m_s3_per_rhz", p.noise.arw_m_s3_per_rhz, 0);
  CheckCommon(pc, p.bias_m_s2, "bias_m_s2", p.scale_factor_ppm, p.misalignment_rad, p.resolution_m_s2,
              "resolution_m_s2", p.range_m_s2, "range_m_s2");
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<Accelerometer>(new Accelerometer(p, *node));
}

Accelerometer::Accelerometer(const AccelerometerParams& p, int node)
    : Device(p.config, node),
      errors_(AccelerometerErrors(p)),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

core::Status Accelerometer::ScheduleFault(const Fault& f) {
  return AddFault("accelerometer", f, kSensorFaults);
}

bool Accelerometer::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const FaultEffects fx = EvaluateFaults(core::kTick * tick);
  const Vec3 y = MeasureTriad(errors_, s_.triad, rng_, tick, rate().period().seconds(), 0,
                              SpecificForceAtNode(sys, node_), fx);
  if (fx.dropout) return false;
  s_.sample.tick = tick;
  s_.sample.time = core::kTick * tick;
  for (int i = 0; i < 3; ++i) s_.sample.specific_force_m_s2[i] = y[i];
  return true;
}

// ---- IMU ----

core::Result<std::shared_ptr<Imu>> Imu::Create(const dynamics::Model& m, const ImuParams& p) {
  auto node = ResolveConfig("imu", p.config, m);
  if (!node.ok()) return node.error();
  // Validate each triad under the IMU's name and node; their own configs are ignored.
  GyroParams g = p.gyro;
  g.config = p.config;
  AccelerometerParams a = p.accelerometer;
  a.config = p.config;
  if (auto r = Gyro::Create(m, g); !r.ok())
    return core::Error{"imu: " + r.error().message, core::JoinKey("gyro", r.error().key)};
  if (auto r = Accelerometer::Create(m, a); !r.ok())
    return core::Error{"imu: " + r.error().message, core::JoinKey("accelerometer", r.error().key)};
  return std::shared_ptr<Imu>(new Imu(p, *node));
}

Imu::Imu(const ImuParams& p, int node)
    : Device(p.config, node),
      gyro_(GyroErrors(p.gyro)),
      accel_(AccelerometerErrors(p.accelerometer)),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

core::Status Imu::ScheduleFault(const Fault& f) {
  return AddFault("imu", f, kSensorFaults);
}
core::Status Imu::ScheduleAccelerometerFault(const Fault& f) {
  return accel_faults_.Add("imu", name(), f,
                           {FaultKind::kSensorStuck, FaultKind::kBiasStep, FaultKind::kNoiseIncrease},
                           s_.accelerometer_faults);
}

bool Imu::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const FaultEffects gfx = EvaluateFaults(core::kTick * tick);
  const FaultEffects afx = accel_faults_.Evaluate(core::kTick * tick, s_.accelerometer_faults);
  const double T = rate().period().seconds();
  const Vec3 w_N =
      dynamics::NodeAngularVelocity(sys.model(), sys.workspace(), sys.state(), node_, dynamics::Frame::kNode);
  const Vec3 g = MeasureTriad(gyro_, s_.gyro, rng_, tick, T, 0, w_N, gfx);
  const Vec3 a =
      MeasureTriad(accel_, s_.accelerometer, rng_, tick, T, 8, SpecificForceAtNode(sys, node_), afx);
  if (gfx.dropout) return false;
  s_.sample.tick = tick;
  s_.sample.time = core::kTick * tick;
  for (int i = 0; i < 3; ++i) {
    s_.sample.rate_rad_s[i] = g[i];
    s_.sample.specific_force_m_s2[i] = a[i];
  }
  return true;
}

core::Status Imu::CheckKindState(const DeviceKindState& s) const {
  return accel_faults_.Check(std::get<ImuState>(s).accelerometer_faults, who());
}

}  // namespace fast::devices
