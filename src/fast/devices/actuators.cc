#include "fast/devices/actuators.h"

#include <algorithm>
#include <cmath>

#include "fast/math/rotation.h"

namespace fast::devices {

namespace {
void CheckUnitable(ParamChecker& pc, const char* key, const Vec3& v) {
  pc.Require(v.allFinite() && v.norm() > 1e-12, key, "must be a finite non-zero vector");
}
}  // namespace

// ---- Reaction wheel ----

core::Result<std::shared_ptr<ReactionWheel>> ReactionWheel::Create(const dynamics::Model& m,
                                                                   const ReactionWheelParams& p) {
  auto node = ResolveConfig("reaction wheel", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("reaction wheel", p.config.name);
  CheckUnitable(pc, "spin_axis", p.spin_axis);
  pc.Above("inertia_kg_m2", p.inertia_kg_m2, 0);
  pc.Above("max_torque_N_m", p.max_torque_N_m, 0);
  pc.Above("max_speed_rad_s", p.max_speed_rad_s, 0);
  pc.AtLeast("viscous_friction_N_m_s", p.viscous_friction_N_m_s, 0);
  pc.AtLeast("coulomb_friction_N_m", p.coulomb_friction_N_m, 0);
  pc.Above("coulomb_smoothing_rad_s", p.coulomb_smoothing_rad_s, 0);
  pc.Finite("initial_speed_rad_s", p.initial_speed_rad_s);
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<ReactionWheel>(new ReactionWheel(p, *node));
}

ReactionWheel::ReactionWheel(const ReactionWheelParams& p, int node)
    : Device(p.config, node), p_(p), axis_(p.spin_axis.normalized()) {}

void ReactionWheel::Attach(integrate::MultibodySystem& sys) {
  FAST_CHECK(offset_ < 0, "reaction wheel attached twice");
  offset_ = sys.AddContinuousModel(shared_from_this());
}

void ReactionWheel::SetSpeed(integrate::MultibodySystem& sys, double speed_rad_s) const {
  FAST_CHECK(offset_ >= 0, "reaction wheel used before Attach");
  const Vec3 w_N =
      dynamics::NodeAngularVelocity(sys.model(), sys.workspace(), sys.state(), node_, dynamics::Frame::kNode);
  const double H = p_.inertia_kg_m2 * (axis_.dot(w_N) + speed_rad_s);
  sys.SetModelStates(offset_, {&H, 1});
}

double ReactionWheel::Speed(const integrate::MultibodySystem& sys) const {
  FAST_CHECK(offset_ >= 0, "reaction wheel used before Attach");
  const Vec3 w_N =
      dynamics::NodeAngularVelocity(sys.model(), sys.workspace(), sys.state(), node_, dynamics::Frame::kNode);
  return sys.model_states(offset_, 1)[0] / p_.inertia_kg_m2 - axis_.dot(w_N);
}

Vec3 ReactionWheel::MomentumInertial(const integrate::MultibodySystem& sys) const {
  const dynamics::Transform T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), node_);
  return T_WN.R * (sys.model_states(offset_, 1)[0] * axis_);
}

double ReactionWheel::NetTorque(double omega) const {
  double tau = s_.motor_failed ? 0.0 : std::clamp(s_.applied, -p_.max_torque_N_m, p_.max_torque_N_m);
  if (std::abs(omega) >= p_.max_speed_rad_s && tau * omega > 0) tau = 0;
  const double friction =
      s_.friction_factor * (p_.viscous_friction_N_m_s * omega +
                            p_.coulomb_friction_N_m * std::tanh(omega / p_.coulomb_smoothing_rad_s));
  return tau - friction;
}

double ReactionWheel::RelativeSpeed(const integrate::ModelContext& ctx, double H, Vec3* w_N) const {
  *w_N = dynamics::NodeAngularVelocity(ctx.model, ctx.ws, ctx.state, node_, dynamics::Frame::kNode);
  return H / p_.inertia_kg_m2 - axis_.dot(*w_N);
}

void ReactionWheel::AddLoads(const integrate::ModelContext& ctx, dynamics::Loads& loads) const {
  const double H = ctx.x[0];
  Vec3 w_N;
  const double omega = RelativeSpeed(ctx, H, &w_N);
  const Vec3 torque = -NetTorque(omega) * axis_ - w_N.cross(H * axis_);
  loads.AddNodeWrench(node_, dynamics::Frame::kNode, Vec3::Zero(), torque);
}

void ReactionWheel::Derivatives(const integrate::ModelContext& ctx, std::span<double> xdot) const {
  Vec3 w_N;
  xdot[0] = NetTorque(RelativeSpeed(ctx, ctx.x[0], &w_N));
}

core::Status ReactionWheel::ScheduleFault(const Fault& f) {
  return AddFault("reaction wheel", f, {FaultKind::kWheelFailed, FaultKind::kWheelFriction});
}

bool ReactionWheel::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  FAST_CHECK(offset_ >= 0, "reaction wheel used before Attach");
  s_.sample.tick = tick;
  s_.sample.time = core::kTick * tick;
  s_.sample.speed_rad_s = Speed(sys);
  s_.sample.momentum_N_m_s = sys.model_states(offset_, 1)[0];
  s_.sample.torque_command_N_m = s_.command;
  return true;
}

bool ReactionWheel::PrepareStep(const integrate::MultibodySystem& sys, std::int64_t tick) {
  (void)sys;
  const FaultEffects fx = EvaluateFaults(core::kTick * tick);
  const bool changed = s_.applied != s_.command || s_.motor_failed != fx.wheel_failed ||
                       s_.friction_factor != fx.friction_factor;
  s_.applied = s_.command;
  s_.motor_failed = fx.wheel_failed;
  s_.friction_factor = fx.friction_factor;
  return changed;
}

namespace {
// The actuators' states are those of a wheel or valve on a system: refused before Attach.
core::Status RequireAttached(int offset, const std::string& who) {
  if (offset < 0) return core::Error{who + ": loaded before Attach"};
  return {};
}
}  // namespace

core::Status ReactionWheel::CheckKindState(const DeviceKindState& s) const {
  (void)s;
  return RequireAttached(offset_, who());
}

// ---- Thruster ----

core::Result<std::shared_ptr<Thruster>> Thruster::Create(const dynamics::Model& m, const ThrusterParams& p) {
  auto node = ResolveConfig("thruster", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("thruster", p.config.name);
  pc.Above("thrust_N", p.thrust_N, 0);
  pc.Above("isp_s", p.isp_s, 0);
  CheckUnitable(pc, "direction", p.direction);
  pc.Above("thrust_scale_error", p.thrust_scale_error, -1);
  pc.Require(p.misalignment_rad.allFinite(), "misalignment_rad", "must be finite");
  pc.AtLeast("opening_delay_s", p.opening_delay_s, 0);
  pc.AtLeast("closing_delay_s", p.closing_delay_s, 0);
  pc.AtLeast("minimum_impulse_bit_N_s", p.minimum_impulse_bit_N_s, 0);
  pc.AtLeast("propellant_kg", p.propellant_kg, 0);
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<Thruster>(new Thruster(p, *node));
}

Thruster::Thruster(const ThrusterParams& p, int node) : Device(p.config, node), p_(p) {
  const double F = p.thrust_N * (1 + p.thrust_scale_error);
  force_N_ = F * (math::RotFromVector(p.misalignment_rad) * p.direction.normalized());
  mdot_kg_s_ = F / (p.isp_s * kStandardGravity);
  open_delay_ns_ = core::SimTime::FromSeconds(p.opening_delay_s).ns;
  close_delay_ns_ = core::SimTime::FromSeconds(p.closing_delay_s).ns;
}

void Thruster::Attach(integrate::MultibodySystem& sys) {
  FAST_CHECK(offset_ < 0, "thruster attached twice");
  offset_ = sys.AddContinuousModel(shared_from_this());
}

bool Thruster::CommandPulse(std::int64_t tick, double width_s) {
  if (!(width_s > 0) || p_.thrust_N * width_s < p_.minimum_impulse_bit_N_s) return false;
  const std::int64_t now = (core::kTick * tick).ns;
  if (!(s_.open_ns <= now && now < s_.close_ns)) s_.open_ns = now;  // closed: opens now
  s_.close_ns = now + core::SimTime::FromSeconds(width_s).ns;
  return true;
}

void Thruster::CommandOn(std::int64_t tick) {
  const std::int64_t now = (core::kTick * tick).ns;
  if (!(s_.open_ns <= now && now < s_.close_ns)) s_.open_ns = now;
  s_.close_ns = kNever;
}

void Thruster::CommandOff(std::int64_t tick) {
  const std::int64_t now = (core::kTick * tick).ns;
  if (s_.open_ns <= now && now < s_.close_ns) s_.close_ns = now;
}

double Thruster::Propellant(const integrate::MultibodySystem& sys) const {
  FAST_CHECK(offset_ >= 0, "thruster used before Attach");
  return sys.model_states(offset_, 1)[0];
}

bool Thruster::PrepareStep(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const std::int64_t t0 = (core::kTick * tick).ns, t1 = t0 + core::kTick.ns;
  const std::int64_t a = std::max(t0, s_.open_ns + open_delay_ns_);
  const std::int64_t b = std::min(t1, s_.close_ns >= kNever ? kNever : s_.close_ns + close_delay_ns_);
  double duty = b > a ? static_cast<double>(b - a) / static_cast<double>(core::kTick.ns) : 0.0;
  const FaultEffects fx = EvaluateFaults(core::kTick * tick);
  if (fx.stuck_on) duty = 1.0;
  if (fx.stuck_off) duty = 0.0;
  duty *= fx.thrust_factor;  // a degraded thruster: thrust and flow scale together
  const double m = Propellant(sys), dt = core::kTick.seconds();
  if (m <= 1e-12 * p_.propellant_kg)  // empty, up to the rounding of the integrated mass
    duty = 0;
  else if (duty * mdot_kg_s_ * dt > m)
    duty = m / (mdot_kg_s_ * dt);  // the tank runs dry within this tick
  const bool changed = duty != s_.duty;
  s_.duty = duty;
  return changed;
}

void Thruster::AddLoads(const integrate::ModelContext& ctx, dynamics::Loads& loads) const {
  (void)ctx;
  if (s_.duty > 0) loads.AddNodeWrench(node_, dynamics::Frame::kNode, s_.duty * force_N_, Vec3::Zero());
}

void Thruster::Derivatives(const integrate::ModelContext& ctx, std::span<double> xdot) const {
  (void)ctx;
  xdot[0] = -s_.duty * mdot_kg_s_;
}

core::Status Thruster::ScheduleFault(const Fault& f) {
  return AddFault("thruster", f,
                  {FaultKind::kThrusterStuckOn, FaultKind::kThrusterStuckOff, FaultKind::kThrustDegraded});
}

bool Thruster::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  s_.sample.tick = tick;
  s_.sample.time = core::kTick * tick;
  s_.sample.duty = s_.duty;
  s_.sample.propellant_kg = Propellant(sys);
  return true;
}

core::Status Thruster::CheckKindState(const DeviceKindState& s) const {
  (void)s;
  return RequireAttached(offset_, who());
}

}  // namespace fast::devices
