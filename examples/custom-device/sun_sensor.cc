#include "sun_sensor.h"

#include <cmath>
#include <numbers>

#include "fast/dynamics/multibody.h"

namespace example {

namespace fd = fast::devices;
constexpr double kDeg = std::numbers::pi / 180.0;

fast::core::Result<std::shared_ptr<SunSensor>> SunSensor::Create(const fast::dynamics::Model& m,
                                                                 const SunSensorParams& p) {
  // Name, node, ids and rate are checked by the framework; the rest is ours.
  auto node = fd::ResolveConfig("sun sensor", p.config, m);
  if (!node.ok()) return node.error();
  fd::ParamChecker pc("sun sensor", p.config.name);
  pc.Require(p.sun_direction_W.allFinite() && p.sun_direction_W.norm() > 1e-12, "sun_direction_W",
             "must be a finite non-zero vector");
  pc.Above("fov_half_angle_deg", p.fov_half_angle_deg, 0);
  pc.Require(p.fov_half_angle_deg < 90, "fov_half_angle_deg", "must be < 90 (the angles are tangents)");
  pc.AtLeast("noise_deg", p.noise_deg, 0);
  pc.Finite("bias_deg[0]", p.bias_deg[0]);
  pc.Finite("bias_deg[1]", p.bias_deg[1]);
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<SunSensor>(new SunSensor(p, *node));
}

SunSensor::SunSensor(const SunSensorParams& p, int node)
    : Device(p.config, node),
      params_(p),
      sun_W_(p.sun_direction_W.normalized()),
      cos_fov_(std::cos(p.fov_half_angle_deg * kDeg)),
      sigma_rad_(p.noise_deg * kDeg),
      bias_rad_{p.bias_deg[0] * kDeg, p.bias_deg[1] * kDeg},
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

fast::core::Status SunSensor::ScheduleFault(const fd::Fault& f) {
  return AddFault("sun sensor", f,
                  {fd::FaultKind::kDropout, fd::FaultKind::kNoiseIncrease, fd::FaultKind::kBiasStep});
}

bool SunSensor::Sample(const fast::integrate::MultibodySystem& sys, std::int64_t tick) {
  const fast::core::SimTime t = fast::core::kTick * tick;
  const fd::FaultEffects fx = EvaluateFaults(t);  // also logs faults starting or ending here
  if (fx.dropout) return false;
  // Draw whatever the faults and the field of view, so a fault changes nothing but its own effect.
  const auto n = rng_.Normals(static_cast<std::uint64_t>(tick), 0);
  const fast::dynamics::Transform T_WN =
      fast::dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), node_);
  const fd::Vec3 s_N = T_WN.R.transpose() * sun_W_;
  sample_.tick = tick;
  sample_.time = t;
  sample_.sun_in_fov = s_N.z() > cos_fov_;
  if (!sample_.sun_in_fov) {
    sample_.alpha_rad = sample_.beta_rad = 0;
    sample_.sun_N = {0, 0, 0};
    return true;
  }
  const double sigma = sigma_rad_ * fx.noise_factor;
  sample_.alpha_rad = std::atan2(s_N.x(), s_N.z()) + bias_rad_[0] + fx.bias_step[0] + sigma * n[0];
  sample_.beta_rad = std::atan2(s_N.y(), s_N.z()) + bias_rad_[1] + fx.bias_step[1] + sigma * n[1];
  const fd::Vec3 m = fd::Vec3(std::tan(sample_.alpha_rad), std::tan(sample_.beta_rad), 1).normalized();
  sample_.sun_N = {m.x(), m.y(), m.z()};
  return true;
}

void SunSensor::TelemetryNames(std::vector<std::string>& names) const {
  names.insert(names.end(), {"sun_in_fov", "alpha_rad", "beta_rad"});
}

void SunSensor::Telemetry(double* out) const {
  out[0] = sample_.sun_in_fov ? 1.0 : 0.0;
  out[1] = sample_.alpha_rad;
  out[2] = sample_.beta_rad;
}

}  // namespace example
