// Reaction wheels (momentum conservation with gyroscopic coupling, torque limit, speed saturation,
// friction) and thrusters (pulse impulse, minimum impulse bit, tank depletion).
#include "fast/devices/actuators.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "fast/integrate/integrator.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using dynamics::Transform;
using testing::FreeBody;

std::unique_ptr<integrate::Integrator> Rk4() {
  auto r = integrate::MakeIntegrator({});
  FAST_CHECK(r.ok(), "rk4");
  return std::move(r).value();
}

ReactionWheelParams Wheel(const char* name, const char* node, std::uint32_t id) {
  ReactionWheelParams p;
  p.config.name = name;
  p.config.node = node;
  p.config.device_id = id;
  p.config.rate.divider = 100;
  p.inertia_kg_m2 = 0.01;
  p.max_torque_N_m = 0.1;
  p.max_speed_rad_s = 600;
  return p;
}

TEST(ReactionWheel, ParameterErrorsNameTheKey) {
  const dynamics::Model m = FreeBody(10, Vec3(1, 1, 1), {{"w", Transform::Identity()}});
  ReactionWheelParams p = Wheel("rw1", "w", 1);
  p.inertia_kg_m2 = 0;
  EXPECT_EQ(ReactionWheel::Create(m, p).error().message,
            "reaction wheel 'rw1': inertia_kg_m2 must be > 0 (got 0)");
  p = Wheel("rw1", "w", 1);
  p.spin_axis = Vec3::Zero();
  EXPECT_EQ(ReactionWheel::Create(m, p).error().message,
            "reaction wheel 'rw1': spin_axis must be a finite non-zero vector");
}

// A tumbling free body (inertia diag(10, 12, 8) kg m^2) with three wheels on skewed nodes, spinning
// at 100, -50 and 200 rad/s with friction, under commanded torques that change every 100 ms. The
// total angular momentum (body about the inertial origin plus wheel spin) must stay constant to
// 1e-9 relative over 100 s (RK4, 1 ms).
TEST(ReactionWheel, ThreeWheelsConserveTotalAngularMomentum) {
  Transform T1, T2, T3;
  T1.p = Vec3(0.3, 0.1, -0.2);
  T1.R = math::RotY(0.3);
  T2.p = Vec3(-0.2, 0.4, 0.1);
  T2.R = math::RotX(-0.4) * math::RotZ(0.2);
  T3.p = Vec3(0.1, -0.3, 0.3);
  T3.R = math::RotZ(0.5);
  const dynamics::Model m = FreeBody(50, Vec3(10, 12, 8), {{"n1", T1}, {"n2", T2}, {"n3", T3}});
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u.head<3>() = Vec3(0.05, -0.02, 0.03);
  sys.SetState(s);
  DeviceSet set;
  std::shared_ptr<ReactionWheel> w[3];
  const Vec3 axes[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3(0, 0.6, 0.8)};
  const double speeds[3] = {100, -50, 200};
  for (int i = 0; i < 3; ++i) {
    ReactionWheelParams p = Wheel("rw", i == 0 ? "n1" : i == 1 ? "n2" : "n3", static_cast<std::uint32_t>(i));
    p.spin_axis = axes[i];
    p.viscous_friction_N_m_s = 1e-5;
    p.coulomb_friction_N_m = 1e-4;
    auto r = ReactionWheel::Create(m, p);
    ASSERT_TRUE(r.ok());
    w[i] = set.Add(*r);
    w[i]->Attach(sys);
    w[i]->SetSpeed(sys, speeds[i]);
  }
  auto total = [&] {
    Vec3 L = dynamics::Momentum(m, sys.state(), sys.workspace()).head<3>();
    for (auto& wi : w) L += wi->MomentumInertial(sys);
    return L;
  };
  const Vec3 L0 = total();
  const Vec3 Lbody0 = dynamics::Momentum(m, sys.state(), sys.workspace()).head<3>();
  auto integ = Rk4();
  double worst = 0;
  for (std::int64_t tick = 0; tick < 100000; ++tick) {
    set.Sample(sys, tick);
    if (tick % 100 == 0)
      for (int i = 0; i < 3; ++i)
        w[i]->SetTorqueCommand(0.05 * std::sin(0.02 * static_cast<double>(tick / 100) + i));
    set.PrepareStep(sys, tick);
    ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
    if (tick % 1000 == 999) worst = std::max(worst, (total() - L0).norm() / L0.norm());
  }
  const double final_speed = w[2]->Speed(sys);
  const double exchanged = (dynamics::Momentum(m, sys.state(), sys.workspace()).head<3>() - Lbody0).norm();
  std::printf(
      "|L0| %.6g N m s, worst relative drift %.3g, wheel 3 speed %.3f rad/s, body momentum moved %.3g\n",
      L0.norm(), worst, final_speed, exchanged);
  EXPECT_LT(worst, 1e-9);
  // The wheels did exchange momentum with the body (not a trivially still system).
  EXPECT_GT(std::abs(final_speed - 200), 1.0);
  EXPECT_GT(exchanged / L0.norm(), 0.01);
}

// A wheel on a body too heavy to turn (inertia 1e12 kg m^2): torque limit, saturation and friction
// against their closed forms.
struct HeldWheel {
  dynamics::Model m = FreeBody(1e12, Vec3(1e12, 1e12, 1e12), {{"w", Transform::Identity()}});
  integrate::MultibodySystem sys{m};
  std::shared_ptr<ReactionWheel> w;
  DeviceSet set;
  explicit HeldWheel(const ReactionWheelParams& p) {
    auto r = ReactionWheel::Create(m, p);
    FAST_CHECK(r.ok(), "wheel");
    w = set.Add(*r);
    w->Attach(sys);
  }
  void Run(int ticks) {
    auto integ = Rk4();
    for (int k = 0; k < ticks; ++k) {
      set.PrepareStep(sys, k);
      FAST_CHECK(sys.Advance(*integ, core::kTick).ok(), "advance");
    }
  }
};

TEST(ReactionWheel, TorqueLimitSpeedSaturationAndFriction) {
  {
    HeldWheel h(Wheel("rw", "w", 1));
    h.w->SetTorqueCommand(1.0);  // clamped to 0.1 N m: 10 rad/s^2 on J = 0.01
    h.Run(1000);
    EXPECT_NEAR(h.w->Speed(h.sys), 10.0, 1e-9);
  }
  {
    ReactionWheelParams p = Wheel("rw", "w", 1);
    p.max_speed_rad_s = 5;
    HeldWheel h(p);
    h.w->SetTorqueCommand(0.1);
    h.Run(1000);
    // Saturated at 5 rad/s (to within one step of 10 rad/s^2); a reversed command still acts.
    EXPECT_NEAR(h.w->Speed(h.sys), 5.0, 0.011);
    h.w->SetTorqueCommand(-0.1);
    h.Run(100);
    EXPECT_NEAR(h.w->Speed(h.sys), 4.0, 0.011);
  }
  {
    ReactionWheelParams p = Wheel("rw", "w", 1);
    p.viscous_friction_N_m_s = 1e-3;  // time constant J / c = 10 s
    p.initial_speed_rad_s = 100;
    HeldWheel h(p);
    h.Run(10000);
    EXPECT_NEAR(h.w->Speed(h.sys) / (100 * std::exp(-1.0)), 1.0, 1e-9);
  }
  {
    ReactionWheelParams p = Wheel("rw", "w", 1);
    p.coulomb_friction_N_m = 1e-3;  // 0.1 rad/s^2 deceleration
    p.initial_speed_rad_s = 10;
    HeldWheel h(p);
    h.Run(5000);
    EXPECT_NEAR(h.w->Speed(h.sys), 9.5, 1e-9);
  }
}

ThrusterParams Jet(double thrust_N) {
  ThrusterParams p;
  p.config.name = "t1";
  p.config.node = "t";
  p.config.device_id = 9;
  p.thrust_N = thrust_N;
  p.isp_s = 60;
  p.direction = Vec3::UnitX();
  p.propellant_kg = 1;
  return p;
}

// A 10 kg free body with a thruster at its centre of mass along body x.
struct Pushed {
  dynamics::Model m = FreeBody(10, Vec3(1, 1, 1), {{"t", Transform::Identity()}});
  integrate::MultibodySystem sys{m};
  std::shared_ptr<Thruster> t;
  DeviceSet set;
  std::unique_ptr<integrate::Integrator> integ = Rk4();
  std::int64_t tick = 0;
  explicit Pushed(const ThrusterParams& p) {
    auto r = Thruster::Create(m, p);
    FAST_CHECK(r.ok(), "thruster");
    t = set.Add(*r);
    t->Attach(sys);
  }
  void Run(int ticks) {
    for (int k = 0; k < ticks; ++k, ++tick) {
      set.PrepareStep(sys, tick);
      FAST_CHECK(sys.Advance(*integ, core::kTick).ok(), "advance");
    }
  }
  // Linear momentum along inertial x (the body does not rotate), N s.
  double Impulse() const { return dynamics::Momentum(m, sys.state(), sys.workspace())[3]; }
};

TEST(Thruster, PulseDeliversThrustTimesOnTime) {
  {
    ThrusterParams p = Jet(2.0);
    p.opening_delay_s = 0.003;
    p.closing_delay_s = 0.003;
    Pushed b(p);
    ASSERT_TRUE(b.t->CommandPulse(0, 0.050));
    b.Run(200);
    EXPECT_NEAR(b.Impulse(), 2.0 * 0.050, 1e-13);
  }
  {
    // Unequal delays and a width off the tick grid: on from 7 ms to 50.5 + 2 ms, 45.5 ms.
    ThrusterParams p = Jet(2.0);
    p.opening_delay_s = 0.007;
    p.closing_delay_s = 0.002;
    p.thrust_scale_error = 0.1;
    Pushed b(p);
    b.Run(10);
    ASSERT_TRUE(b.t->CommandPulse(10, 0.0505));
    b.Run(200);
    EXPECT_NEAR(b.Impulse(), 2.2 * 0.0455, 1e-13);
  }
  {
    // Misalignment turns the force: 0.01 rad about z.
    ThrusterParams p = Jet(1.0);
    p.misalignment_rad = Vec3(0, 0, 0.01);
    Pushed b(p);
    ASSERT_TRUE(b.t->CommandPulse(0, 0.1));
    b.Run(200);
    const Vec3 P = dynamics::Momentum(b.m, b.sys.state(), b.sys.workspace()).tail<3>();
    EXPECT_NEAR((P - 0.1 * Vec3(std::cos(0.01), std::sin(0.01), 0)).norm(), 0, 1e-13);
  }
}

TEST(Thruster, NoImpulseBelowTheMinimumImpulseBit) {
  ThrusterParams p = Jet(2.0);
  p.minimum_impulse_bit_N_s = 0.02;
  Pushed b(p);
  EXPECT_FALSE(b.t->CommandPulse(0, 0.009));  // 0.018 N s
  b.Run(100);
  EXPECT_EQ(b.Impulse(), 0.0);
  EXPECT_EQ(b.t->Propellant(b.sys), 1.0);
  EXPECT_TRUE(b.t->CommandPulse(100, 0.010));  // 0.02 N s
  b.Run(100);
  EXPECT_NEAR(b.Impulse(), 0.02, 1e-14);
}

// 10 g of propellant at 1 N and Isp 50 s: mdot = 1 / (50 g0), empty after m0 Isp g0 / F = 4.903325 s.
TEST(Thruster, TankEmptiesAtTheAnalyticTimeThenGivesNoForce) {
  ThrusterParams p = Jet(1.0);
  p.isp_s = 50;
  p.propellant_kg = 0.01;
  Pushed b(p);
  b.t->CommandOn(0);
  b.Run(2000);
  const double mdot = 1.0 / (50 * kStandardGravity);
  EXPECT_NEAR(b.t->Propellant(b.sys), 0.01 - 2.0 * mdot, 1e-15);
  std::int64_t last_firing = -1;
  for (int k = 0; k < 4000; ++k) {
    b.Run(1);
    if (b.t->duty() > 0) last_firing = b.tick - 1;
  }
  const double t_empty = 0.01 * 50 * kStandardGravity / 1.0;
  std::printf("last firing tick %lld (analytic empty time %.6f s), impulse %.12f N s\n",
              static_cast<long long>(last_firing), t_empty, b.Impulse());
  EXPECT_EQ(last_firing, 4903);  // the tick containing 4.903325 s, at duty 0.325
  EXPECT_NEAR(b.Impulse(), 0.01 * 50 * kStandardGravity, 1e-12);
  EXPECT_NEAR(b.t->Propellant(b.sys), 0.0, 1e-17);
  const double impulse = b.Impulse();
  b.Run(1000);
  EXPECT_EQ(b.Impulse(), impulse);  // no force once empty
  EXPECT_EQ(b.t->duty(), 0.0);
}

}  // namespace
}  // namespace fast::devices

namespace fast::devices {
namespace {

Fault FaultAt(FaultKind kind, int ms, double factor = 1.0) {
  Fault f;
  f.kind = kind;
  f.start = core::SimTime::Milliseconds(ms);
  f.factor = factor;
  return f;
}

TEST(ActuatorFaults, ThrusterStuckOnStuckOffAndDegraded) {
  {
    Pushed b(Jet(2.0));
    ASSERT_TRUE(b.t->ScheduleFault(FaultAt(FaultKind::kThrusterStuckOn, 100)).ok());
    b.Run(100);
    EXPECT_EQ(b.Impulse(), 0.0);  // nothing before its time
    b.Run(200);
    EXPECT_NEAR(b.Impulse(), 2.0 * 0.2, 1e-13);  // fully open from 100 ms with no command
    ASSERT_EQ(b.t->fault_log().size(), 1u);
    EXPECT_EQ(b.t->fault_log()[0].time, core::SimTime::Milliseconds(100));
  }
  {
    Pushed b(Jet(2.0));
    ASSERT_TRUE(b.t->ScheduleFault(FaultAt(FaultKind::kThrusterStuckOff, 50)).ok());
    ASSERT_TRUE(b.t->CommandPulse(0, 0.1));
    b.Run(300);
    EXPECT_NEAR(b.Impulse(), 2.0 * 0.05, 1e-13);  // a 100 ms pulse cut at 50 ms
  }
  {
    Pushed b(Jet(2.0));
    ASSERT_TRUE(b.t->ScheduleFault(FaultAt(FaultKind::kThrustDegraded, 50, 0.5)).ok());
    ASSERT_TRUE(b.t->CommandPulse(0, 0.1));
    b.Run(300);
    EXPECT_NEAR(b.Impulse(), 2.0 * 0.05 + 1.0 * 0.05, 1e-13);
    const double mdot = 2.0 / (60 * kStandardGravity);
    EXPECT_NEAR(b.t->Propellant(b.sys), 1.0 - mdot * 0.05 - 0.5 * mdot * 0.05, 1e-15);  // flow degrades too
  }
  Pushed b(Jet(2.0));
  EXPECT_EQ(b.t->ScheduleFault(FaultAt(FaultKind::kThrustDegraded, 0, 1.5)).message(),
            "thruster 't1': fault thrust_degraded factor must be in [0, 1] (got 1.5)");
}

TEST(ActuatorFaults, WheelFailedAndFrictionIncreased) {
  {
    HeldWheel h(Wheel("rw", "w", 1));
    ASSERT_TRUE(h.w->ScheduleFault(FaultAt(FaultKind::kWheelFailed, 500)).ok());
    h.w->SetTorqueCommand(0.1);  // 10 rad/s^2 until the failure at 0.5 s
    h.Run(1000);
    EXPECT_NEAR(h.w->Speed(h.sys), 5.0, 1e-9);
    ASSERT_EQ(h.w->fault_log().size(), 1u);
    EXPECT_EQ(h.w->fault_log()[0].time, core::SimTime::Milliseconds(500));
  }
  {
    ReactionWheelParams p = Wheel("rw", "w", 1);
    p.viscous_friction_N_m_s = 1e-3;
    p.initial_speed_rad_s = 100;
    HeldWheel h(p);
    ASSERT_TRUE(h.w->ScheduleFault(FaultAt(FaultKind::kWheelFriction, 1000, 10)).ok());
    h.Run(2000);
    // e^(-0.1 * 1) for the first second, then ten times the friction: e^(-1 * 1).
    EXPECT_NEAR(h.w->Speed(h.sys) / (100 * std::exp(-0.1) * std::exp(-1.0)), 1.0, 1e-9);
  }
}

}  // namespace
}  // namespace fast::devices
