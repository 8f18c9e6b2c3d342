// Actuators with continuous states integrated with the dynamics: reaction wheel and
// thruster. Each is a Device (sampled for telemetry at its rate) and an integrate::ContinuousModel;
// Attach(sys) registers its states before the first Advance. Commands written between ticks take
// effect in DeviceSet::PrepareStep of the next tick.
#pragma once

#include <limits>

#include "fast/devices/device.h"

namespace fast::devices {

// ---- Reaction wheel ----
// The body carries the wheel's mass and transverse inertia; the wheel carries its spin-axis inertia
// J. The state is the wheel's absolute spin-axis angular momentum H = J (a . w_N + Omega) (Omega the
// speed relative to the body), so that, exactly,
//   dH/dt = tau_m - tau_f(Omega),
//   torque on the body = -(tau_m - tau_f) a - w_N x (H a)   (reaction plus gyroscopic coupling),
// and the momentum of body plus wheels is conserved when no external torque acts.
// tau_m: the command clamped to +-max_torque, and zero where it would drive |Omega| beyond
// max_speed; tau_f = c Omega + tau_c tanh(Omega / omega_s) (viscous plus smoothed Coulomb).
struct ReactionWheelParams {
  DeviceConfig config;
  Vec3 spin_axis = Vec3::UnitZ();         // node axes (normalised)
  double inertia_kg_m2 = 0;               // spin-axis inertia J, > 0
  double max_torque_N_m = 0;              // > 0
  double max_speed_rad_s = 0;             // > 0
  double viscous_friction_N_m_s = 0;      // c >= 0, N m per rad/s
  double coulomb_friction_N_m = 0;        // tau_c >= 0
  double coulomb_smoothing_rad_s = 0.01;  // omega_s > 0
  double initial_speed_rad_s = 0;         // relative to a body at rest
};

class ReactionWheel final : public Device,
                            public integrate::ContinuousModel,
                            public std::enable_shared_from_this<ReactionWheel> {
 public:
  static core::Result<std::shared_ptr<ReactionWheel>> Create(const dynamics::Model& m,
                                                             const ReactionWheelParams& p);
  // Registers the wheel's state with sys (once, before the first Advance).
  void Attach(integrate::MultibodySystem& sys);
  // Sets the relative speed at the current body rate (after sys.SetState).
  void SetSpeed(integrate::MultibodySystem& sys, double speed_rad_s) const;
  void SetTorqueCommand(double torque_N_m) { s_.command = torque_N_m; }
  // Relative speed and spin momentum (inertial axes) at sys's current state.
  double Speed(const integrate::MultibodySystem& sys) const;
  Vec3 MomentumInertial(const integrate::MultibodySystem& sys) const;
  const ReactionWheelSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

  // Device
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  core::Status ScheduleFault(const Fault& f) override;
  bool PrepareStep(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  // ContinuousModel
  std::string name() const override { return config_.name; }
  int num_states() const override { return 1; }
  void InitialState(std::span<double> x) const override { x[0] = p_.inertia_kg_m2 * p_.initial_speed_rad_s; }
  void AddLoads(const integrate::ModelContext& ctx, dynamics::Loads& loads) const override;
  void Derivatives(const integrate::ModelContext& ctx, std::span<double> xdot) const override;

 private:
  ReactionWheel(const ReactionWheelParams& p, int node);
  std::string_view state_code() const override { return "RWHL"; }
  DeviceKindState kind_state() const override { return s_; }
  core::Status CheckKindState(const DeviceKindState& s) const override;
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<ReactionWheelState>(s); }
  // Motor minus friction torque on the wheel at relative speed omega.
  double NetTorque(double omega) const;
  double RelativeSpeed(const integrate::ModelContext& ctx, double H, Vec3* w_N) const;
  ReactionWheelParams p_;
  Vec3 axis_;
  int offset_ = -1;
  ReactionWheelState s_;  // the momentum is the system's
};

// ---- Thruster ----
// An on/off valve: a command at tick k opens at t_k (a pulse of width w also closes at t_k + w);
// thrust flows from open + opening_delay to close + closing_delay. Pulses whose nominal impulse
// F w is below the minimum impulse bit are refused. Over each 1 ms tick the force is the thrust
// times the fraction of the tick the valve delivers (computed in integer nanoseconds), so each
// pulse's impulse is exact and its timing resolved to the tick. Propellant mass is a continuous
// state, dm/dt = -F_actual / (Isp g0) while firing; a tick that would overdraw the tank is cut to
// the remaining propellant, after which (below 1e-12 of the initial load, the rounding of the
// integrated mass) the thruster gives no force. The body's mass properties do
// not change with the propellant (the dynamics model's masses are fixed).
struct ThrusterParams {
  DeviceConfig config;
  double thrust_N = 0;                   // nominal, > 0
  double isp_s = 0;                      // specific impulse, > 0
  Vec3 direction = Vec3::UnitZ();        // of the force on the body, node axes (normalised)
  double thrust_scale_error = 0;         // actual = nominal (1 + error), > -1
  Vec3 misalignment_rad = Vec3::Zero();  // small rotation (vector) of the direction
  double opening_delay_s = 0;            // >= 0
  double closing_delay_s = 0;            // >= 0
  double minimum_impulse_bit_N_s = 0;    // >= 0
  double propellant_kg = 0;              // initial tank mass, >= 0
};

inline constexpr double kStandardGravity = 9.80665;  // m/s^2, for Isp

class Thruster final : public Device,
                       public integrate::ContinuousModel,
                       public std::enable_shared_from_this<Thruster> {
 public:
  static core::Result<std::shared_ptr<Thruster>> Create(const dynamics::Model& m, const ThrusterParams& p);
  void Attach(integrate::MultibodySystem& sys);
  // Commands for the next PrepareStep's tick. A refused pulse (below the minimum impulse bit)
  // returns false and changes nothing.
  bool CommandPulse(std::int64_t tick, double width_s);
  void CommandOn(std::int64_t tick);
  void CommandOff(std::int64_t tick);
  double Propellant(const integrate::MultibodySystem& sys) const;
  // Actual force on the body while fully open, node axes, N.
  const Vec3& force_N() const { return force_N_; }
  double duty() const { return s_.duty; }
  const ThrusterSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  core::Status ScheduleFault(const Fault& f) override;
  bool PrepareStep(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  std::string name() const override { return config_.name; }
  int num_states() const override { return 1; }
  void InitialState(std::span<double> x) const override { x[0] = p_.propellant_kg; }
  bool HasLoads() const override { return s_.duty > 0; }
  void AddLoads(const integrate::ModelContext& ctx, dynamics::Loads& loads) const override;
  void Derivatives(const integrate::ModelContext& ctx, std::span<double> xdot) const override;

 private:
  Thruster(const ThrusterParams& p, int node);
  std::string_view state_code() const override { return "THRU"; }
  DeviceKindState kind_state() const override { return s_; }
  core::Status CheckKindState(const DeviceKindState& s) const override;
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<ThrusterState>(s); }
  static constexpr std::int64_t kNever = kValveNever;
  ThrusterParams p_;
  Vec3 force_N_;
  double mdot_kg_s_;  // at full thrust
  std::int64_t open_delay_ns_, close_delay_ns_;
  int offset_ = -1;
  ThrusterState s_;  // the tank mass is the system's
};

}  // namespace fast::devices
