// Star tracker: exact attitude without noise, noise statistics per axis, 1 Hz rate and outages.
#include "fast/devices/star_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "fast/integrate/integrator.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using dynamics::Transform;
constexpr double kArcsec = std::numbers::pi / (180.0 * 3600.0);

struct Rotated {
  dynamics::Model m;
  integrate::MultibodySystem sys;
  static dynamics::Model Make() {
    Transform T;
    T.p = Vec3(0.1, 0.2, 0.3);
    T.R = math::RotY(0.7) * math::RotX(-0.3);
    return testing::FreeBody(10, Vec3(1, 2, 3), {{"st", T}});
  }
  Rotated() : m(Make()), sys(m) {
    dynamics::State s = dynamics::State::Zero(m);
    const math::Vec4 q = math::RotToQuat(math::RotZ(1.1) * math::RotX(0.4));
    s.q.head<4>() = q;
    sys.SetState(s);
  }
  Mat3 R_WN() const { return dynamics::NodePose(m, sys.workspace(), sys.state(), 0).R; }
};

StarTrackerParams Base(int divider = 1000) {
  StarTrackerParams p;
  p.config.name = "st";
  p.config.node = "st";
  p.config.device_id = 7;
  p.config.run_seed = 5;
  p.config.rate.divider = divider;
  return p;
}

Mat3 Measured(const StarTracker& s) {
  const auto& q = s.sample().q_WS;
  return math::QuatToRot(math::Vec4(q[0], q[1], q[2], q[3]));
}

TEST(StarTracker, NoiseFreeReportsTheNodeAttitude) {
  Rotated r;
  auto st = *StarTracker::Create(r.m, Base());
  ASSERT_TRUE(st->Sample(r.sys, 0));
  EXPECT_LT((Measured(*st) - r.R_WN()).norm(), 1e-14);
  EXPECT_GE(st->sample().q_WS[0], 0.0);
  // A 10 arcsec bias about the boresight shows as that rotation, in node axes.
  StarTrackerParams p = Base();
  p.bias_arcsec = Vec3(0, 0, 10);
  auto biased = *StarTracker::Create(r.m, p);
  ASSERT_TRUE(biased->Sample(r.sys, 0));
  const Vec3 e = math::RotToVector(r.R_WN().transpose() * Measured(*biased));
  EXPECT_NEAR((e - Vec3(0, 0, 10 * kArcsec)).norm(), 0, 1e-12);
}

// 20000 samples: the per-axis error (node axes) has standard deviation 5 arcsec across the boresight
// and 40 arcsec about it; the sample standard deviation has relative standard error
// 1/sqrt(2n) = 0.5 %, bound 5 %.
TEST(StarTracker, CrossAndAboutBoresightNoiseAreSeparate) {
  Rotated r;
  StarTrackerParams p = Base(1);
  p.cross_boresight_noise_arcsec = 5;
  p.about_boresight_noise_arcsec = 40;
  auto st = *StarTracker::Create(r.m, p);
  constexpr int kN = 20000;
  Vec3 s1 = Vec3::Zero(), s2 = Vec3::Zero();
  for (int k = 0; k < kN; ++k) {
    ASSERT_TRUE(st->Sample(r.sys, k));
    const Vec3 e = math::RotToVector(r.R_WN().transpose() * Measured(*st)) / kArcsec;
    s1 += e;
    s2 += e.cwiseProduct(e);
  }
  const Vec3 mean = s1 / kN;
  const Vec3 sd = (s2 / kN - mean.cwiseProduct(mean)).cwiseSqrt();
  std::printf("error sd [%.3f %.3f %.3f] arcsec, mean [%.3f %.3f %.3f]\n", sd[0], sd[1], sd[2], mean[0],
              mean[1], mean[2]);
  EXPECT_NEAR(sd[0] / 5, 1.0, 0.05);
  EXPECT_NEAR(sd[1] / 5, 1.0, 0.05);
  EXPECT_NEAR(sd[2] / 40, 1.0, 0.05);
  EXPECT_NEAR(mean[0], 0.0, 5 * 5 / std::sqrt(kN));
  EXPECT_NEAR(mean[2], 0.0, 5 * 40 / std::sqrt(kN));
}

TEST(StarTracker, OneHertzGivesOneSamplePerSecondExceptInOutages) {
  Rotated r;
  StarTrackerParams p = Base(1000);
  p.cross_boresight_noise_arcsec = 5;
  p.outages = {{core::SimTime::FromSeconds(2.5), core::SimTime::FromSeconds(3.5)}};
  DeviceSet set;
  auto st = set.Add(*StarTracker::Create(r.m, p));
  auto integ = std::move(integrate::MakeIntegrator({})).value();
  std::vector<std::int64_t> ticks;
  for (std::int64_t tick = 0; tick < 6000; ++tick) {
    if (set.Sample(r.sys, tick)) ticks.push_back(tick);
    ASSERT_TRUE(r.sys.Advance(*integ, core::kTick).ok());
  }
  EXPECT_EQ(ticks, (std::vector<std::int64_t>{0, 1000, 2000, 4000, 5000}));  // 3 s lies in the outage
  p.outages = {{core::SimTime::FromSeconds(2), core::SimTime::FromSeconds(1)}};
  EXPECT_EQ(StarTracker::Create(r.m, p).error().message,
            "star tracker 'st': outages[0] needs start < end (got 2000000000 ns, 1000000000 ns)");
}

}  // namespace
}  // namespace fast::devices
