#include "fast/devices/relative.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "fast/math/rotation.h"

namespace fast::devices {

// ---- In-process source ----

void InProcessSource::Add(std::uint32_t spacecraft, const integrate::MultibodySystem* sys) {
  systems_.emplace_back(spacecraft, sys);
}

const integrate::MultibodySystem* InProcessSource::Find(std::uint32_t spacecraft) const {
  for (const auto& [id, sys] : systems_)
    if (id == spacecraft) return sys;
  return nullptr;
}

core::Result<int> InProcessSource::ResolveNode(std::uint32_t spacecraft, const std::string& node) const {
  const integrate::MultibodySystem* sys = Find(spacecraft);
  if (!sys) return core::Error{fmt::format("spacecraft {} is not served", spacecraft)};
  const int k = sys->model().FindNode(node);
  if (k < 0) return core::Error{fmt::format("'{}' is not a node of spacecraft {}", node, spacecraft)};
  return k;
}

bool InProcessSource::Query(std::uint32_t spacecraft, int node, core::SimTime t, RemoteNodeState* out) {
  const integrate::MultibodySystem* sys = Find(spacecraft);
  ++queries_;
  if (!sys || sys->time() != t) return false;  // only a state of the same instant is usable
  out->T_WN = dynamics::NodePose(sys->model(), sys->workspace(), sys->state(), node);
  out->v_W =
      dynamics::NodeVelocity(sys->model(), sys->workspace(), sys->state(), node, dynamics::Frame::kInertial);
  return true;
}

void InProcessSource::Save(core::StateWriter& w) const {
  w.Tag("INPS", "");
  w.Put(queries_);
}

void InProcessSource::Load(core::StateReader& r) {
  if (!r.Expect("INPS", "")) return;
  r.Get(queries_);
}

namespace {
core::Result<int> ResolveTarget(const char* kind, const std::string& name, RelativeStateSource* source,
                                std::uint32_t spacecraft, const std::string& node) {
  ParamChecker pc(kind, name);
  if (!source) return pc.Fail("source", "must be given");
  auto r = source->ResolveNode(spacecraft, node);
  if (!r.ok()) return pc.Fail("target_node", r.error().message);
  return r;
}
}  // namespace

// ---- Relative sensor ----

core::Result<std::shared_ptr<RelativeSensor>> RelativeSensor::Create(const dynamics::Model& m,
                                                                     const RelativeSensorParams& p,
                                                                     RelativeStateSource* source) {
  auto node = ResolveConfig("relative sensor", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("relative sensor", p.config.name);
  pc.AtLeast("range_noise_m", p.range_noise_m, 0);
  pc.AtLeast("bearing_noise_rad", p.bearing_noise_rad, 0);
  pc.Above("fov_half_angle_deg", p.fov_half_angle_deg, 0);
  pc.AtMost("fov_half_angle_deg", p.fov_half_angle_deg, 180);
  pc.AtLeast("max_range_m", p.max_range_m, 0);
  if (!pc.ok()) return pc.error();
  if (p.fixed_target) return std::shared_ptr<RelativeSensor>(new RelativeSensor(p, *node, -1, source));
  auto target = ResolveTarget("relative sensor", p.config.name, source, p.target_spacecraft, p.target_node);
  if (!target.ok()) return target.error();
  return std::shared_ptr<RelativeSensor>(new RelativeSensor(p, *node, *target, source));
}

RelativeSensor::RelativeSensor(const RelativeSensorParams& p, int node, int target_node,
                               RelativeStateSource* source)
    : Device(p.config, node),
      p_(p),
      target_node_(target_node),
      cos_fov_(std::cos(p.fov_half_angle_deg * std::numbers::pi / 180.0)),
      source_(source),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

core::Status RelativeSensor::ScheduleFault(const Fault& f) {
  return AddFault("relative sensor", f,
                  {FaultKind::kDropout, FaultKind::kNoiseIncrease, FaultKind::kBiasStep});
}

bool RelativeSensor::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const core::SimTime t = core::kTick * tick;
  const FaultEffects fx = EvaluateFaults(t);
  if (fx.dropout) return false;
  RemoteNodeState target;
  if (p_.fixed_target) {
    target.T_WN.p = p_.target_point_m;
  } else if (!source_->Query(p_.target_spacecraft, target_node_, sys.time(), &target)) {
    // The target's state is asked for at this spacecraft's integrator time (its notion of true time,
    // the frame the target's published states are in), not at its tick count: under local timing a
    // fast clock's ticks run ahead of true time and would leave the published window.
    return false;
  }
  const dynamics::Transform T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), node_);
  const Vec3 r = T_WN.R.transpose() * (target.T_WN.p - T_WN.p);
  const double range = r.norm();
  if (range == 0) return false;
  const Vec3 u = r / range;
  if (u.z() < cos_fov_ || (p_.max_range_m > 0 && range > p_.max_range_m)) return false;
  const auto z0 = rng_.Normals(static_cast<std::uint64_t>(tick), 0);
  const auto z1 = rng_.Normals(static_cast<std::uint64_t>(tick), 1);
  // Two axes normal to the bearing.
  const Vec3 helper = std::abs(u.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = u.cross(helper).normalized(), e2 = u.cross(e1);
  const double sb = fx.noise_factor * p_.bearing_noise_rad;
  const Vec3 b = math::RotFromVector(sb * (z0[1] * e1 + z1[0] * e2)) * u;
  const double rm = range + fx.bias_step[0] + fx.noise_factor * p_.range_noise_m * z0[0];
  s_.sample.tick = tick;
  s_.sample.time = t;
  s_.sample.range_m = rm;
  for (int i = 0; i < 3; ++i) {
    s_.sample.bearing[i] = b[i];
    s_.sample.position_m[i] = rm * b[i];
  }
  return true;
}

// ---- Optical metrology ----

core::Result<std::shared_ptr<OpticalMetrology>> OpticalMetrology::Create(const dynamics::Model& m,
                                                                         const OpticalMetrologyParams& p,
                                                                         RelativeStateSource* source) {
  auto node = ResolveConfig("optical metrology", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("optical metrology", p.config.name);
  pc.AtLeast("noise_nm", p.noise_nm, 0);
  pc.Finite("bias_nm", p.bias_nm);
  if (!pc.ok()) return pc.error();
  auto target = ResolveTarget("optical metrology", p.config.name, source, p.target_spacecraft, p.target_node);
  if (!target.ok()) return target.error();
  return std::shared_ptr<OpticalMetrology>(new OpticalMetrology(p, *node, *target, source));
}

OpticalMetrology::OpticalMetrology(const OpticalMetrologyParams& p, int node, int target_node,
                                   RelativeStateSource* source)
    : Device(p.config, node),
      p_(p),
      target_node_(target_node),
      source_(source),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

core::Status OpticalMetrology::ScheduleFault(const Fault& f) {
  return AddFault(
      "optical metrology", f,
      {FaultKind::kDropout, FaultKind::kNoiseIncrease, FaultKind::kBiasStep, FaultKind::kSensorStuck});
}

bool OpticalMetrology::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const core::SimTime t = core::kTick * tick;
  const FaultEffects fx = EvaluateFaults(t);
  if (fx.dropout) return false;
  RemoteNodeState target;
  if (!source_->Query(p_.target_spacecraft, target_node_, sys.time(), &target)) return false;  // as above
  const dynamics::Transform T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), node_);
  const double d = (target.T_WN.p - T_WN.p).dot(T_WN.R.col(2));
  const double w = rng_.Normals(static_cast<std::uint64_t>(tick), 0)[0];
  s_.sample.tick = tick;
  s_.sample.time = t;
  s_.sample.path_m = fx.stuck ? fx.stuck_value[0]
                              : d + 1e-9 * (p_.bias_nm + fx.noise_factor * p_.noise_nm * w) + fx.bias_step[0];
  return true;
}

}  // namespace fast::devices
