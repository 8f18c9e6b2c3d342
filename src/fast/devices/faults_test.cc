// Sensor faults change the output exactly from their scheduled time and are logged then.
#include "fast/devices/faults.h"

#include <gtest/gtest.h>

#include <numbers>

#include "fast/devices/inertial.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using dynamics::Transform;

struct Spinning {
  dynamics::Model m = testing::FreeBody(10, Vec3(1, 2, 3), {{"imu", Transform::Identity()}});
  integrate::MultibodySystem sys{m};
  Spinning() {
    dynamics::State s = dynamics::State::Zero(m);
    s.u.head<3>() = Vec3(0.1, 0.2, 0.3);
    sys.SetState(s);
  }
};

GyroParams NoisyGyro(int divider = 1) {
  GyroParams p;
  p.config.name = "g";
  p.config.node = "imu";
  p.config.device_id = 5;
  p.config.run_seed = 99;
  p.config.rate.divider = divider;
  p.noise.arw_deg_per_rth = 1.0;
  return p;
}

// Samples 0.6 s of a 1 kHz gyro; out[k] is the sample at tick k, or tick -1 if none was given.
std::vector<GyroSample> Record(Spinning& s, Gyro& g) {
  std::vector<GyroSample> out(600);
  for (std::int64_t k = 0; k < 600; ++k)
    if (g.Sample(s.sys, k)) out[k] = g.sample();
  return out;
}

Fault At250ms(FaultKind kind) {
  Fault f;
  f.kind = kind;
  f.start = core::SimTime::Milliseconds(250);
  return f;
}

TEST(SensorFaults, EachChangesTheOutputExactlyFromItsTime) {
  Spinning s;
  const Vec3 truth(0.1, 0.2, 0.3);
  auto base = *Gyro::Create(s.m, NoisyGyro());
  const std::vector<GyroSample> nominal = Record(s, *base);
  const auto before_equal = [&](const std::vector<GyroSample>& y) {
    for (int k = 0; k < 250; ++k)
      if (y[k].rate_rad_s != nominal[k].rate_rad_s || y[k].tick != k) return false;
    return true;
  };

  {
    Fault f = At250ms(FaultKind::kSensorStuck);
    f.value = Vec3(0.5, -0.5, 1.5);
    auto g = *Gyro::Create(s.m, NoisyGyro());
    ASSERT_TRUE(g->ScheduleFault(f).ok());
    const auto y = Record(s, *g);
    EXPECT_TRUE(before_equal(y));
    for (int k = 250; k < 600; ++k) EXPECT_EQ(y[k].rate_rad_s, (std::array<double, 3>{0.5, -0.5, 1.5})) << k;
    ASSERT_EQ(g->fault_log().size(), 1u);
    EXPECT_EQ(g->fault_log()[0].time, core::SimTime::Milliseconds(250));
    EXPECT_TRUE(g->fault_log()[0].started);
  }
  {
    Fault f = At250ms(FaultKind::kBiasStep);
    f.value = Vec3(1e-3, 0, -2e-3);
    auto g = *Gyro::Create(s.m, NoisyGyro());
    ASSERT_TRUE(g->ScheduleFault(f).ok());
    const auto y = Record(s, *g);
    EXPECT_TRUE(before_equal(y));
    for (int k = 250; k < 600; ++k)
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(y[k].rate_rad_s[i] - nominal[k].rate_rad_s[i], f.value[i], 1e-15);
  }
  {
    Fault f = At250ms(FaultKind::kNoiseIncrease);
    f.factor = 3;
    auto g = *Gyro::Create(s.m, NoisyGyro());
    ASSERT_TRUE(g->ScheduleFault(f).ok());
    const auto y = Record(s, *g);
    EXPECT_TRUE(before_equal(y));
    for (int k = 250; k < 600; ++k)
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(y[k].rate_rad_s[i] - truth[i], 3 * (nominal[k].rate_rad_s[i] - truth[i]), 1e-15);
  }
  {
    Fault f = At250ms(FaultKind::kDropout);
    f.end = core::SimTime::Milliseconds(400);
    auto g = *Gyro::Create(s.m, NoisyGyro());
    ASSERT_TRUE(g->ScheduleFault(f).ok());
    DeviceSet set;
    set.Add(g);
    int given = 0;
    std::vector<GyroSample> y(600);
    for (std::int64_t k = 0; k < 600; ++k) {
      const int n = set.Sample(s.sys, k);
      given += n;
      EXPECT_EQ(n, (k >= 250 && k < 400) ? 0 : 1) << k;
      if (n) y[k] = g->sample();
    }
    EXPECT_EQ(given, 450);
    EXPECT_TRUE(before_equal(y));
    for (int k = 400; k < 600; ++k)
      EXPECT_EQ(y[k].rate_rad_s, nominal[k].rate_rad_s) << k;  // resumes unchanged
    ASSERT_EQ(g->fault_log().size(), 2u);
    EXPECT_EQ(g->fault_log()[1].time, core::SimTime::Milliseconds(400));
    EXPECT_FALSE(g->fault_log()[1].started);
  }
}

TEST(SensorFaults, TakeEffectAtTheFirstSampleAtOrAfterTheirTime) {
  Spinning s;
  auto g = *Gyro::Create(s.m, NoisyGyro(100));  // 10 Hz: samples at 0, 100, 200, 300 ms
  Fault f = At250ms(FaultKind::kSensorStuck);
  ASSERT_TRUE(g->ScheduleFault(f).ok());
  for (std::int64_t k = 0; k <= 300; k += 100) {
    ASSERT_TRUE(g->Sample(s.sys, k));
    EXPECT_EQ(g->sample().rate_rad_s[0] == 0.0, k == 300) << k;
  }
  ASSERT_EQ(g->fault_log().size(), 1u);
  EXPECT_EQ(g->fault_log()[0].time, core::SimTime::Milliseconds(300));
}

TEST(SensorFaults, ImuTriadsAndRefusals) {
  Spinning s;
  ImuParams p;
  p.config = NoisyGyro().config;
  auto imu = *Imu::Create(s.m, p);
  Fault f = At250ms(FaultKind::kBiasStep);
  f.value = Vec3(0, 0, 0.25);
  ASSERT_TRUE(imu->ScheduleAccelerometerFault(f).ok());
  ASSERT_TRUE(imu->Sample(s.sys, 249));
  const double before = imu->sample().specific_force_m_s2[2];
  const double gyro_before = imu->sample().rate_rad_s[2];
  ASSERT_TRUE(imu->Sample(s.sys, 250));
  EXPECT_NEAR(imu->sample().specific_force_m_s2[2] - before, 0.25, 1e-15);  // noise-free, constant truth
  EXPECT_EQ(imu->sample().rate_rad_s[2], gyro_before);
  EXPECT_EQ(imu->accelerometer_fault_log().size(), 1u);

  auto g = *Gyro::Create(s.m, NoisyGyro());
  EXPECT_EQ(g->ScheduleFault(At250ms(FaultKind::kWheelFailed)).message(),
            "gyro 'g': fault wheel_failed does not apply to it");
  Fault bad = At250ms(FaultKind::kNoiseIncrease);
  bad.factor = -1;
  EXPECT_EQ(g->ScheduleFault(bad).message(), "gyro 'g': fault noise_increase factor must be >= 0 (got -1)");
  bad = At250ms(FaultKind::kDropout);
  bad.end = bad.start;
  EXPECT_EQ(g->ScheduleFault(bad).message(),
            "gyro 'g': fault dropout needs 0 <= start < end (got 250000000 ns, 250000000 ns)");
}

}  // namespace
}  // namespace fast::devices
