// Relative sensor and optical metrology between two spacecraft served in process.
#include "fast/devices/relative.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fast/integrate/integrator.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using dynamics::Transform;

// A chaser at the origin looking along inertial z, and a target 3, 4, 10 m away (its node 0.5 m
// further up) drifting along z at 0.2 m/s.
struct Pair {
  dynamics::Model chaser_m = testing::FreeBody(10, Vec3(1, 1, 1), {{"rs", Transform::Identity()}});
  dynamics::Model target_m = Target();
  integrate::MultibodySystem chaser{chaser_m}, target{target_m};
  InProcessSource source;
  static dynamics::Model Target() {
    Transform T;
    T.p = Vec3(0, 0, 0.5);
    return testing::FreeBody(10, Vec3(1, 1, 1), {{"retro", T}});
  }
  Pair() {
    dynamics::State s = dynamics::State::Zero(target_m);
    s.q.segment<3>(4) = Vec3(3, 4, 10);
    s.u[5] = 0.2;
    target.SetState(s);
    source.Add(2, &target);
  }
  Vec3 Truth(double t) const { return Vec3(3, 4, 10.5 + 0.2 * t); }
};

RelativeSensorParams Rs(int divider) {
  RelativeSensorParams p;
  p.config.name = "rs";
  p.config.node = "rs";
  p.config.device_id = 3;
  p.config.rate.divider = divider;
  p.target_spacecraft = 2;
  p.target_node = "retro";
  p.fov_half_angle_deg = 45;
  return p;
}

OpticalMetrologyParams Om() {
  OpticalMetrologyParams p;
  p.config.name = "om";
  p.config.node = "rs";
  p.config.device_id = 4;
  p.target_spacecraft = 2;
  p.target_node = "retro";
  return p;
}

TEST(RelativeSensors, ExactWithoutNoiseAndQueriedOnlyWhenSampling) {
  Pair p;
  DeviceSet set;
  auto rs = set.Add(*RelativeSensor::Create(p.chaser_m, Rs(100), &p.source));
  auto om = set.Add(*OpticalMetrology::Create(p.chaser_m, Om(), &p.source));
  auto integ = std::move(integrate::MakeIntegrator({})).value();
  int rs_n = 0, om_n = 0;
  double worst_range = 0, worst_path = 0;
  for (std::int64_t tick = 0; tick < 1000; ++tick) {
    set.Sample(p.chaser, tick);
    const Vec3 truth = p.Truth(0.001 * static_cast<double>(tick));
    if (rs->sample().tick == tick) {
      ++rs_n;
      worst_range = std::max(worst_range, std::abs(rs->sample().range_m - truth.norm()));
      const auto& b = rs->sample().bearing;
      EXPECT_LT((Vec3(b[0], b[1], b[2]) - truth.normalized()).norm(), 1e-12);
    }
    if (om->sample().tick == tick) {
      ++om_n;
      worst_path = std::max(worst_path, std::abs(om->sample().path_m - truth.z()));
    }
    ASSERT_TRUE(p.chaser.Advance(*integ, core::kTick).ok());
    ASSERT_TRUE(p.target.Advance(*integ, core::kTick).ok());
  }
  std::printf("worst range error %.3g m, worst path error %.3g m\n", worst_range, worst_path);
  EXPECT_EQ(rs_n, 10);
  EXPECT_EQ(om_n, 1000);  // 1 kHz
  EXPECT_LT(worst_range, 1e-12);
  EXPECT_LT(worst_path, 1e-12);
  EXPECT_EQ(p.source.queries(), 1010);  // one exchange per sample, none between

  // Outside a 20 degree field of view (the target is 25.6 degrees off the boresight): no output.
  RelativeSensorParams narrow = Rs(1);
  narrow.fov_half_angle_deg = 20;
  auto blind = *RelativeSensor::Create(p.chaser_m, narrow, &p.source);
  p.target.set_time(p.chaser.time());
  EXPECT_FALSE(blind->Sample(p.chaser, 1000));
  narrow.fov_half_angle_deg = 26;
  auto seeing = *RelativeSensor::Create(p.chaser_m, narrow, &p.source);
  EXPECT_TRUE(seeing->Sample(p.chaser, 1000));
}

// 20000 samples: range sd 1 cm, bearing 100 urad per axis (rms angle sqrt(2) of that), metrology
// 5 nm; sample sd relative standard error 0.5 %, bound 5 %.
// A fixed target (a room beacon): the vector from a turned, displaced node to an inertial point,
// in node axes, with no source at all.
TEST(RelativeSensors, FixedTargetIsAnInertialPointInNodeAxes) {
  Pair p;
  RelativeSensorParams prm = Rs(1);
  prm.fixed_target = true;
  prm.target_point_m = Vec3(1, -2, 3);
  prm.fov_half_angle_deg = 180;
  auto rs = RelativeSensor::Create(p.chaser_m, prm, nullptr);
  ASSERT_TRUE(rs.ok()) << rs.error().message;
  dynamics::State s = dynamics::State::Zero(p.chaser_m);
  const double a = 0.7;  // yaw about z
  s.q.head<4>() = math::Vec4(std::cos(a / 2), 0, 0, std::sin(a / 2));
  s.q.segment<3>(4) = Vec3(0.5, 0.25, -1);
  p.chaser.SetState(s);
  ASSERT_TRUE((*rs)->Sample(p.chaser, 0));
  const Vec3 d = Vec3(1, -2, 3) - Vec3(0.5, 0.25, -1);
  const Vec3 want(std::cos(a) * d.x() + std::sin(a) * d.y(), -std::sin(a) * d.x() + std::cos(a) * d.y(),
                  d.z());
  const auto& r = (*rs)->sample().position_m;
  EXPECT_NEAR(r[0], want.x(), 1e-12);
  EXPECT_NEAR(r[1], want.y(), 1e-12);
  EXPECT_NEAR(r[2], want.z(), 1e-12);
  EXPECT_NEAR((*rs)->sample().range_m, d.norm(), 1e-12);
}

TEST(RelativeSensors, NoiseHasTheConfiguredSpread) {
  Pair p;
  RelativeSensorParams rp = Rs(1);
  rp.range_noise_m = 0.01;
  rp.bearing_noise_rad = 1e-4;
  OpticalMetrologyParams op = Om();
  op.noise_nm = 5;
  op.bias_nm = 2;
  auto rs = *RelativeSensor::Create(p.chaser_m, rp, &p.source);
  auto om = *OpticalMetrology::Create(p.chaser_m, op, &p.source);
  constexpr int kN = 20000;
  const Vec3 truth = p.Truth(0);
  double r2 = 0, a2 = 0, d1 = 0, d2 = 0;
  for (std::int64_t k = 0; k < kN; ++k) {
    p.chaser.set_time(core::kTick * k);
    p.target.set_time(core::kTick * k);
    ASSERT_TRUE(rs->Sample(p.chaser, k));
    ASSERT_TRUE(om->Sample(p.chaser, k));
    r2 += std::pow(rs->sample().range_m - truth.norm(), 2);
    const auto& b = rs->sample().bearing;
    a2 += std::pow(std::acos(std::min(1.0, Vec3(b[0], b[1], b[2]).dot(truth.normalized()))), 2);
    const double e = (om->sample().path_m - truth.z()) * 1e9;
    d1 += e;
    d2 += e * e;
  }
  const double range_sd = std::sqrt(r2 / kN), angle_rms = std::sqrt(a2 / kN);
  const double path_mean = d1 / kN, path_sd = std::sqrt(d2 / kN - path_mean * path_mean);
  std::printf("range sd %.5f m, bearing rms %.4g rad, path mean %.3f nm sd %.3f nm\n", range_sd, angle_rms,
              path_mean, path_sd);
  EXPECT_NEAR(range_sd / 0.01, 1.0, 0.05);
  EXPECT_NEAR(angle_rms / (std::sqrt(2.0) * 1e-4), 1.0, 0.05);
  EXPECT_NEAR(path_sd / 5, 1.0, 0.05);
  EXPECT_NEAR(path_mean, 2.0, 5 * 5 / std::sqrt(kN));
}

TEST(RelativeSensors, ErrorsNameTheTarget) {
  Pair p;
  RelativeSensorParams rp = Rs(1);
  rp.target_node = "nowhere";
  EXPECT_EQ(RelativeSensor::Create(p.chaser_m, rp, &p.source).error().message,
            "relative sensor 'rs': target_node 'nowhere' is not a node of spacecraft 2");
  rp = Rs(1);
  rp.fov_half_angle_deg = 0;
  EXPECT_EQ(RelativeSensor::Create(p.chaser_m, rp, &p.source).error().message,
            "relative sensor 'rs': fov_half_angle_deg must be > 0 (got 0)");
  OpticalMetrologyParams op = Om();
  op.target_spacecraft = 9;
  EXPECT_EQ(OpticalMetrology::Create(p.chaser_m, op, &p.source).error().message,
            "optical metrology 'om': target_node spacecraft 9 is not served");
}

}  // namespace
}  // namespace fast::devices
