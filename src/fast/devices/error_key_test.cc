// A device's refusal carries the key path it names as data (Error::key), next to the unchanged
// message: a caller maps the key onto its own input instead of reading the text.
#include <gtest/gtest.h>

#include <cmath>

#include "fast/devices/inertial.h"

namespace fast::devices {
namespace {

// A rigid body with one node, "imu".
dynamics::Model Bus() {
  dynamics::BodySpec b;
  b.name = "bus";
  dynamics::NodeSpec n;
  n.name = "imu";
  n.body = "bus";
  auto m = dynamics::ModelBuilder().AddBody(b).AddNode(n).Compile();
  FAST_CHECK(m.ok(), "the test model compiles");
  return std::move(m).value();
}

DeviceConfig Config(const char* name, int divider = 1) {
  DeviceConfig c;
  c.name = name;
  c.node = "imu";
  c.device_id = 1;
  c.rate.divider = divider;
  return c;
}

Fault At250ms(FaultKind kind) {
  Fault f;
  f.kind = kind;
  f.start = core::SimTime::Milliseconds(250);
  return f;
}

// The params' key path; the config's members under "config".
TEST(ErrorKey, DeviceParamsKeyPath) {
  const dynamics::Model m = Bus();
  GyroParams p;
  p.config = Config("g1");
  p.noise.arw_deg_per_rth = -1;
  auto r = Gyro::Create(m, p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "noise.arw_deg_per_rth");
  EXPECT_EQ(r.error().message, "gyro 'g1': noise.arw_deg_per_rth must be >= 0 (got -1)");
  p = GyroParams{};
  p.config = Config("g1");
  p.config.node = "nowhere";
  EXPECT_EQ(Gyro::Create(m, p).error().key, "config.node");
  p.config = Config("g1", 10);
  p.config.rate.phase = 10;
  r = Gyro::Create(m, p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "config.rate.phase");
  EXPECT_EQ(r.error().message, "gyro 'g1': rate.phase must be in [0, divider = 10) (got 10)");
}

// An IMU's triad errors: the triad's key under "gyro" or "accelerometer".
TEST(ErrorKey, ImuTriadKeysAreUnderTheTriad) {
  const dynamics::Model m = Bus();
  ImuParams ip;
  ip.config = Config("i1");
  ip.gyro.noise.bias_instability_deg_per_h = -1;
  auto r = Imu::Create(m, ip);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "gyro.noise.bias_instability_deg_per_h");
  EXPECT_EQ(r.error().message, "imu: gyro 'i1': noise.bias_instability_deg_per_h must be >= 0 (got -1)");
  ip.gyro = {};
  ip.accelerometer.range_m_s2 = -1;
  r = Imu::Create(m, ip);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "accelerometer.range_m_s2");
  EXPECT_EQ(r.error().message, "imu: accelerometer 'i1': range_m_s2 must be >= 0 (got -1)");
  ip.accelerometer = {};
  ip.config.rate.divider = 0;
  EXPECT_EQ(Imu::Create(m, ip).error().key, "config.rate.divider");
}

// A fault's refusal: the Fault member refused.
TEST(ErrorKey, FaultRefusalKeyIsTheFaultMember) {
  const dynamics::Model m = Bus();
  GyroParams gp;
  gp.config = Config("g");
  auto g = *Gyro::Create(m, gp);
  core::Status st = g->ScheduleFault(At250ms(FaultKind::kWheelFailed));
  EXPECT_EQ(st.error().key, "kind");
  EXPECT_EQ(st.message(), "gyro 'g': fault wheel_failed does not apply to it");
  Fault bad = At250ms(FaultKind::kNoiseIncrease);
  bad.factor = -1;
  st = g->ScheduleFault(bad);
  EXPECT_EQ(st.error().key, "factor");
  EXPECT_EQ(st.message(), "gyro 'g': fault noise_increase factor must be >= 0 (got -1)");
  bad = At250ms(FaultKind::kBiasStep);
  bad.value = Vec3(0, std::nan(""), 0);
  st = g->ScheduleFault(bad);
  EXPECT_EQ(st.error().key, "value");
  EXPECT_EQ(st.message(), "gyro 'g': fault bias_step value must be finite");
  bad = At250ms(FaultKind::kDropout);
  bad.end = bad.start;
  EXPECT_EQ(g->ScheduleFault(bad).error().key, "end");
  bad.start = core::SimTime{-1};
  EXPECT_EQ(g->ScheduleFault(bad).error().key, "start");

  ImuParams ip;
  ip.config = Config("i");
  auto imu = *Imu::Create(m, ip);
  bad = At250ms(FaultKind::kNoiseIncrease);
  bad.factor = -2;
  st = imu->ScheduleAccelerometerFault(bad);
  EXPECT_EQ(st.error().key, "factor");
  EXPECT_EQ(st.message(), "imu 'i': fault noise_increase factor must be >= 0 (got -2)");
}

}  // namespace
}  // namespace fast::devices
