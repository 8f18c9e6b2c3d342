// The device step loop allocates nothing: sampling sensors, actuator commands, PrepareStep with
// faults taking effect and ending, and the RK4 advance with the devices' continuous states,
// counted with a global operator new.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "fast/integrate/integrator.h"
#include "free_body.h"

namespace fast::devices {
namespace {

TEST(Allocation, DeviceTickLoopAllocatesNothing) {
  using dynamics::Transform;
  Transform T;
  T.p = Vec3(0.2, -0.1, 0.3);
  const dynamics::Model m =
      testing::FreeBody(20, Vec3(2, 3, 4), {{"imu", T}, {"rw", Transform::Identity()}, {"jet", T}},
                        dynamics::Environment::Uniform(Vec3(0, 0, -1)));
  integrate::MultibodySystem sys(m);
  DeviceSet set;
  DeviceConfig c;
  c.node = "imu";
  c.rate.divider = 10;
  ImuParams ip;
  ip.config = c;
  ip.config.name = "imu";
  ip.gyro.noise = {0.1, 5, 50, 1};
  ip.accelerometer.noise = {1e-4, 1e-4, 30, 1e-5};
  auto imu = set.Add(*Imu::Create(m, ip));
  GyroParams gp;
  gp.config = c;
  gp.config.name = "g";
  gp.config.device_id = 1;
  gp.noise = ip.gyro.noise;
  auto gyro = set.Add(*Gyro::Create(m, gp));
  ReactionWheelParams wp;
  wp.config = c;
  wp.config.name = "rw";
  wp.config.node = "rw";
  wp.inertia_kg_m2 = 0.01;
  wp.max_torque_N_m = 0.1;
  wp.max_speed_rad_s = 600;
  wp.viscous_friction_N_m_s = 1e-5;
  wp.initial_speed_rad_s = 100;
  auto wheel = set.Add(*ReactionWheel::Create(m, wp));
  wheel->Attach(sys);
  ThrusterParams tp;
  tp.config = c;
  tp.config.name = "jet";
  tp.config.node = "jet";
  tp.thrust_N = 1;
  tp.isp_s = 60;
  tp.propellant_kg = 0.1;
  tp.opening_delay_s = 0.002;
  auto jet = set.Add(*Thruster::Create(m, tp));
  jet->Attach(sys);
  Fault f;
  f.kind = FaultKind::kNoiseIncrease;
  f.factor = 2;
  f.start = core::SimTime::Milliseconds(30);
  f.end = core::SimTime::Milliseconds(60);
  ASSERT_TRUE(gyro->ScheduleFault(f).ok());
  f.kind = FaultKind::kDropout;
  ASSERT_TRUE(imu->ScheduleFault(f).ok());
  f.kind = FaultKind::kWheelFriction;
  ASSERT_TRUE(wheel->ScheduleFault(f).ok());
  f.kind = FaultKind::kThrustDegraded;
  f.factor = 0.5;
  ASSERT_TRUE(jet->ScheduleFault(f).ok());
  StarTrackerParams sp;
  sp.config = c;
  sp.config.name = "st";
  sp.config.device_id = 2;
  sp.cross_boresight_noise_arcsec = 5;
  sp.outages = {{core::SimTime::Milliseconds(40), core::SimTime::Milliseconds(50)}};
  set.Add(*StarTracker::Create(m, sp));
  // A second spacecraft seen by a relative sensor and optical metrology.
  const dynamics::Model m2 = testing::FreeBody(5, Vec3(1, 1, 1), {{"retro", T}});
  integrate::MultibodySystem other(m2);
  dynamics::State s2 = dynamics::State::Zero(m2);
  s2.q.segment<3>(4) = Vec3(0, 0, 20);
  other.SetState(s2);
  InProcessSource source;
  source.Add(2, &other);
  RelativeSensorParams rp;
  rp.config = c;
  rp.config.name = "rs";
  rp.config.device_id = 3;
  rp.target_spacecraft = 2;
  rp.target_node = "retro";
  rp.range_noise_m = 0.01;
  auto rs = set.Add(*RelativeSensor::Create(m, rp, &source));
  OpticalMetrologyParams op;
  op.config = c;
  op.config.name = "om";
  op.config.device_id = 4;
  op.config.rate.divider = 1;
  op.target_spacecraft = 2;
  op.target_node = "retro";
  op.noise_nm = 5;
  set.Add(*OpticalMetrology::Create(m, op, &source));
  auto integ = std::move(integrate::MakeIntegrator({})).value();
  ASSERT_TRUE(other.Advance(*integ, core::kTick).ok());
  ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());  // the integrator's buffers are sized on first use

  const std::vector<DeviceState> start = set.state();  // copies: the fault log's copy has no capacity
  int given = 0;
  const auto run = [&] {
    for (std::int64_t tick = 1; tick < 100; ++tick) {
      given += set.Sample(sys, tick);
      if (tick % 20 == 0) {
        wheel->SetTorqueCommand(tick % 40 == 0 ? 0.05 : -0.05);
        jet->CommandPulse(tick, 0.0105);
      }
      set.PrepareStep(sys, tick);
      ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
      ASSERT_TRUE(other.Advance(*integ, core::kTick).ok());
    }
  };
  long before = core::testing::AllocationCount();
  run();
  EXPECT_EQ(core::testing::AllocationCount() - before, 0);
  // Set back to the start (the fault pending again), the ticks still allocate nothing: set_state
  // keeps the capacity the fault log reserved.
  ASSERT_TRUE(set.set_state(start).ok());
  EXPECT_EQ(gyro->fault_log().size(), 0u);
  before = core::testing::AllocationCount();
  run();
  EXPECT_EQ(core::testing::AllocationCount() - before, 0);
  EXPECT_GT(given, 0);
  EXPECT_EQ(gyro->fault_log().size(), 2u);  // started and ended inside the loop
  EXPECT_GT(jet->sample().propellant_kg, 0.0);
  EXPECT_LT(jet->Propellant(sys), 0.1);
  EXPECT_EQ(source.queries(), 2 * (99 + 9));  // metrology on ticks 1..99, relative sensor on 10..90
  EXPECT_GT(rs->sample().range_m, 19.0);
}

}  // namespace
}  // namespace fast::devices
