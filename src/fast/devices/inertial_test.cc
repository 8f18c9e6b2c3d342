// Gyro, accelerometer and IMU: parameter errors, Allan-deviation recovery of the noise model,
// specific force with lever-arm terms, deterministic error terms, rates and reproducibility.
#include "fast/devices/inertial.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "fast/devices/allan.h"
#include "fast/integrate/integrator.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using dynamics::Transform;
using testing::FreeBody;

constexpr double kDeg = std::numbers::pi / 180.0;

dynamics::Model Bus(dynamics::Environment env = dynamics::Environment::None()) {
  Transform T;
  T.p = Vec3(0.5, 0, 0);
  T.R = math::RotX(std::numbers::pi / 2);  // node x = body x, node y = body z, node z = -body y
  return FreeBody(10.0, Vec3(1, 2, 3), {{"imu", T}, {"com", Transform::Identity()}}, env);
}

GyroParams BaseGyro(const char* name, std::uint32_t id, int divider = 1) {
  GyroParams p;
  p.config.name = name;
  p.config.node = "imu";
  p.config.device_id = id;
  p.config.run_seed = 1;
  p.config.rate.divider = divider;
  return p;
}

std::unique_ptr<integrate::Integrator> Rk4() {
  auto r = integrate::MakeIntegrator({});
  FAST_CHECK(r.ok(), "rk4");
  return std::move(r).value();
}

TEST(DeviceParams, ErrorsNameTheKeyAndWhy) {
  const dynamics::Model m = Bus();
  GyroParams p = BaseGyro("g1", 1);
  p.noise.arw_deg_per_rth = -1;
  auto r = Gyro::Create(m, p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "gyro 'g1': noise.arw_deg_per_rth must be >= 0 (got -1)");
  p = BaseGyro("g1", 1);
  p.config.node = "nowhere";
  EXPECT_EQ(Gyro::Create(m, p).error().message, "gyro 'g1': node 'nowhere' is not a node of the model");
  p = BaseGyro("g1", 1, 10);
  p.config.rate.phase = 10;
  EXPECT_EQ(Gyro::Create(m, p).error().message,
            "gyro 'g1': rate.phase must be in [0, divider = 10) (got 10)");
  p = BaseGyro("g1", 1);
  p.misalignment_rad(1, 1) = 0.1;
  EXPECT_EQ(Gyro::Create(m, p).error().message, "gyro 'g1': misalignment_rad must have a zero diagonal");
  AccelerometerParams a;
  a.config = BaseGyro("a1", 2).config;
  a.noise.bias_correlation_time_s = 0;
  EXPECT_EQ(Accelerometer::Create(m, a).error().message,
            "accelerometer 'a1': noise.bias_correlation_time_s must be > 0 (got 0)");
  ImuParams ip;
  ip.config = BaseGyro("i1", 3).config;
  ip.gyro.range_rad_s = -2;
  EXPECT_EQ(Imu::Create(m, ip).error().message, "imu: gyro 'i1': range_rad_s must be >= 0 (got -2)");
  EXPECT_TRUE(Imu::Create(m, ImuParams{BaseGyro("i1", 3).config, {}, {}}).ok());
}

TEST(Allan, WhiteNoiseFollowsInverseRootTau) {
  const RandomStream s({3, 0, 0});
  std::vector<double> y(200000);
  for (size_t k = 0; k < y.size(); k += 2) {
    const auto z = s.Normals(k, 0);
    y[k] = z[0];
    y[k + 1] = z[1];
  }
  // Unit white noise at T = 0.01 s: ADEV(mT) = 1 / sqrt(m); 20 % bound at m = 1000 (199 terms).
  for (int m : {1, 10, 100, 1000}) {
    const double adev = OverlappingAllanDeviation(y, 0.01, m);
    EXPECT_NEAR(adev * std::sqrt(m), 1.0, m < 1000 ? 0.05 : 0.2) << m;
  }
  EXPECT_NEAR(GaussMarkovAllanVariance(1.0, 1.0, 1e-3), 2e-3 / 3, 1e-6);  // random walk 2 tau / (3 tc)
  EXPECT_NEAR(GaussMarkovAllanVariance(1.0, 1.0, 1e4), 2e-4, 1e-7);       // white limit 2 tc / tau
}

// A gyro at rest, 100 Hz for 20000 s (2e6 samples per axis), ARW 0.5 deg/sqrt(h), Gauss-Markov
// bias 50 deg/h with 10 s correlation. The overlapping Allan variance over tau = 0.01 .. 1000 s is
// fitted (least squares on relative residuals) by N^2 / tau + sigma^2 g(tau); both N and sigma
// must come back within 10 % on each axis.
TEST(Gyro, AllanDeviationRecoversArwAndBiasInstability) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  GyroParams p = BaseGyro("g", 4, 10);
  p.noise.arw_deg_per_rth = 0.5;
  p.noise.bias_instability_deg_per_h = 50;
  p.noise.bias_correlation_time_s = 10;
  auto g = Gyro::Create(m, p);
  ASSERT_TRUE(g.ok());
  constexpr int kN = 2000000;
  constexpr double T = 0.01;
  std::vector<double> y[3];
  for (auto& v : y) v.resize(kN);
  for (int k = 0; k < kN; ++k) {
    (*g)->Sample(sys, std::int64_t{k} * 10);
    for (int i = 0; i < 3; ++i) y[i][k] = (*g)->sample().rate_rad_s[i];
  }
  const double N = 0.5 * kDeg / 60, sigma = 50 * kDeg / 3600, tc = 10;
  for (int i = 0; i < 3; ++i) {
    // Normal equations of min sum ((A/tau + B g - avar) / avar)^2.
    double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0;
    for (int mm = 1; mm * T <= 1000.0; mm *= 2) {
      const double tau = mm * T;
      const double adev = OverlappingAllanDeviation(y[i], T, mm);
      const double avar = adev * adev;
      const double a = 1 / tau / avar, b = GaussMarkovAllanVariance(1.0, tc, tau) / avar;
      s11 += a * a, s12 += a * b, s22 += b * b, r1 += a, r2 += b;
      if (i == 0 && (mm == 1 || mm == 128 || mm == 2048 || mm == 65536))
        std::printf("tau %8.2f s  adev %.4g rad/s  model %.4g\n", tau, adev,
                    std::sqrt(N * N / tau + GaussMarkovAllanVariance(sigma, tc, tau)));
    }
    const double det = s11 * s22 - s12 * s12;
    const double A = (r1 * s22 - r2 * s12) / det, B = (s11 * r2 - s12 * r1) / det;
    const double n_fit = std::sqrt(A), sigma_fit = std::sqrt(B);
    std::printf("axis %d: ARW %.4f deg/rt-h (set 0.5), bias instability %.3f deg/h (set 50)\n", i,
                n_fit * 60 / kDeg, sigma_fit * 3600 / kDeg);
    EXPECT_NEAR(n_fit / N, 1.0, 0.10);
    EXPECT_NEAR(sigma_fit / sigma, 1.0, 0.10);
  }
}

// Rate random walk: across 400 independent gyros the bias after t seconds has variance K^2 t.
TEST(Gyro, RateRandomWalkVarianceGrowsLinearly) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  constexpr int kGyros = 400, kSamples = 1001;  // 100 Hz: t = 10 s after the first sample
  double sum2 = 0;
  for (int d = 0; d < kGyros; ++d) {
    GyroParams p = BaseGyro("g", static_cast<std::uint32_t>(d), 10);
    p.noise.rrw_deg_per_h_rth = 10;
    auto g = Gyro::Create(m, p);
    ASSERT_TRUE(g.ok());
    for (int k = 0; k < kSamples; ++k) (*g)->Sample(sys, std::int64_t{k} * 10);
    const Vec3 rw = std::get<GyroState>((*g)->state().kind).triad.rw_bias;
    for (int i = 0; i < 3; ++i) sum2 += std::pow(rw[i], 2);
  }
  const double K = 10 * kDeg / (3600 * 60);
  const double var = sum2 / (3 * kGyros), expected = K * K * 10.0;
  std::printf("rrw bias variance %.4g, expected %.4g\n", var, expected);
  // 1200 samples of a chi-square(1) variable: standard error sqrt(2/1200) = 4.1 %; bound 5 of them.
  EXPECT_NEAR(var / expected, 1.0, 5 * std::sqrt(2.0 / 1200));
}

// Bias, scale factor, misalignment, saturation and quantisation, noise-free, on a spinning body.
TEST(Gyro, DeterministicErrorTermsGiveTheExpectedReading) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u[2] = 2.0;  // 2 rad/s about body z: node axes (0, 2, 0)
  sys.SetState(s);
  GyroParams p = BaseGyro("g", 1);
  p.bias_deg_per_h = Vec3(36, 0, 0);
  p.scale_factor_ppm = Vec3(0, 500, 0);
  p.misalignment_rad(0, 1) = 0.01;
  p.misalignment_rad(2, 1) = -0.002;
  p.resolution_rad_s = 1e-4;
  auto g = Gyro::Create(m, p);
  ASSERT_TRUE(g.ok());
  (*g)->Sample(sys, 0);
  const auto& r = (*g)->sample().rate_rad_s;
  EXPECT_DOUBLE_EQ(r[0], std::round((36 * kDeg / 3600 + 0.02) / 1e-4) * 1e-4);  // 0.0202
  EXPECT_DOUBLE_EQ(r[1], std::round(2.001 / 1e-4) * 1e-4);
  EXPECT_DOUBLE_EQ(r[2], -0.004);
  p.range_rad_s = 1.5;
  auto sat = Gyro::Create(m, p);
  (*sat)->Sample(sys, 0);
  EXPECT_DOUBLE_EQ((*sat)->sample().rate_rad_s[1], 1.5);
}

// An accelerometer 0.5 m off the centre of mass of a body spinning at 2 rad/s reads the
// centripetal -w^2 r = -2 m/s^2 along node x for 2 s of integration (RK4, 1 ms); one at the centre
// of mass reads zero; a constant 3 N force at the centre of mass adds F/m along it.
TEST(Accelerometer, ReadsCentripetalTermOffTheCentreOfMass) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u[2] = 2.0;
  sys.SetState(s);
  AccelerometerParams p;
  p.config = BaseGyro("a", 1, 100).config;
  auto off = Accelerometer::Create(m, p);
  p.config.node = "com";
  p.config.device_id = 2;
  auto at_com = Accelerometer::Create(m, p);
  ASSERT_TRUE(off.ok() && at_com.ok());
  auto integ = Rk4();
  double worst = 0;
  for (int tick = 0; tick <= 2000; ++tick) {
    if (tick % 100 == 0) {
      (*off)->Sample(sys, tick);
      (*at_com)->Sample(sys, tick);
      const auto& f = (*off)->sample().specific_force_m_s2;
      worst = std::max(worst, (Vec3(f[0], f[1], f[2]) - Vec3(-2.0, 0, 0)).norm());
      const auto& c = (*at_com)->sample().specific_force_m_s2;
      EXPECT_LT(Vec3(c[0], c[1], c[2]).norm(), 1e-12);
    }
    ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
  }
  std::printf("worst centripetal error %.3g m/s^2\n", worst);
  EXPECT_LT(worst, 1e-9);
  dynamics::Loads loads(m);
  loads.AddNodeWrench(m.FindNode("com"), dynamics::Frame::kNode, Vec3(3, 0, 0), Vec3::Zero());
  sys.SetInputs(loads);
  (*at_com)->Sample(sys, 2100);
  const auto& c = (*at_com)->sample().specific_force_m_s2;
  EXPECT_NEAR((Vec3(c[0], c[1], c[2]) - Vec3(0.3, 0, 0)).norm(), 0, 1e-12);  // node (= body) axes
}

// With a 3 N m torque about body z (Izz = 3 kg m^2: 1 rad/s^2) on the body spinning at 2 rad/s,
// the off-centre accelerometer reads the tangential term wdot x r = 0.5 m/s^2 along body y (node
// -z) besides the centripetal -2 m/s^2 along x.
TEST(Accelerometer, ReadsTangentialTermUnderAngularAcceleration) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u[2] = 2.0;
  sys.SetState(s);
  dynamics::Loads loads(m);
  loads.AddNodeWrench(m.FindNode("com"), dynamics::Frame::kBody, Vec3::Zero(), Vec3(0, 0, 3));
  sys.SetInputs(loads);
  AccelerometerParams p;
  p.config = BaseGyro("a", 1).config;
  auto acc = Accelerometer::Create(m, p);
  ASSERT_TRUE(acc.ok());
  (*acc)->Sample(sys, 0);
  const auto& f = (*acc)->sample().specific_force_m_s2;
  EXPECT_NEAR((Vec3(f[0], f[1], f[2]) - Vec3(-2.0, 0, -0.5)).norm(), 0, 1e-12);
}

// Specific force excludes gravity: in free fall it reads only the rotational terms; a node fixed in
// the inertial frame reads 1 g up (checked with the body held by a prescribed zero acceleration).
TEST(Accelerometer, SpecificForceSubtractsGravity) {
  const dynamics::Model m = Bus(dynamics::Environment::Uniform(Vec3(0, 0, -9.80665)));
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u[2] = 2.0;
  sys.SetState(s);
  AccelerometerParams p;
  p.config = BaseGyro("a", 1).config;
  auto acc = Accelerometer::Create(m, p);
  ASSERT_TRUE(acc.ok());
  (*acc)->Sample(sys, 0);
  const auto& f = (*acc)->sample().specific_force_m_s2;
  EXPECT_NEAR((Vec3(f[0], f[1], f[2]) - Vec3(-2.0, 0, 0)).norm(), 0, 1e-12);
  // A 98.0665 N upward force at the centre of mass cancels gravity: the reading is 1 g up (body z,
  // node -y) plus the centripetal term.
  dynamics::Loads loads(m);
  loads.AddNodeWrench(m.FindNode("com"), dynamics::Frame::kInertial, Vec3(0, 0, 98.0665), Vec3::Zero());
  sys.SetInputs(loads);
  (*acc)->Sample(sys, 1);
  EXPECT_NEAR((Vec3(f[0], f[1], f[2]) - Vec3(-2.0, 0, 0) - Vec3(0, 9.80665, 0)).norm(), 0, 1e-12);
}

TEST(Imu, TenHertzGivesExactlyTenSamplesPerSecond) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  DeviceSet set;
  ImuParams ip;
  ip.config = BaseGyro("imu", 1, 100).config;
  ip.config.rate.phase = 37;
  auto imu = set.Add(*Imu::Create(m, ip));
  auto slow = set.Add(*Gyro::Create(m, BaseGyro("g", 2, 1000)));
  auto integ = Rk4();
  int imu_samples = 0, gyro_samples = 0, total = 0;
  std::int64_t last_imu = -1;
  for (std::int64_t tick = 0; tick < 3000; ++tick) {
    total += set.Sample(sys, tick);
    if (imu->sample().tick != last_imu) {
      EXPECT_EQ(imu->sample().tick % 100, 37);
      EXPECT_EQ(imu->sample().time, core::SimTime::Milliseconds(tick));
      last_imu = imu->sample().tick;
      ++imu_samples;
    }
    if (slow->sample().tick == tick) ++gyro_samples;
    set.PrepareStep(sys, tick);
    ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
  }
  EXPECT_EQ(imu_samples, 30);
  EXPECT_EQ(gyro_samples, 3);
  EXPECT_EQ(total, 33);
}

struct RunOut {
  std::vector<ImuSample> imu;
  std::vector<GyroSample> gyro;
};

// A tumbling body with a noisy IMU (id 1) and gyro (id 2), sampled in the given order.
RunOut RunScenario(std::uint64_t seed, bool imu_first) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  dynamics::State s = dynamics::State::Zero(m);
  s.u.head<3>() = Vec3(0.3, -0.2, 1.0);
  sys.SetState(s);
  ImuParams ip;
  ip.config = BaseGyro("imu", 1, 10).config;
  ip.config.run_seed = seed;
  ip.gyro.noise = {0.1, 5, 50, 1};
  ip.accelerometer.noise = {1e-4, 1e-4, 30, 1e-5};
  GyroParams gp = BaseGyro("g", 2, 10);
  gp.config.run_seed = seed;
  gp.noise = ip.gyro.noise;
  auto imu = *Imu::Create(m, ip);
  auto gyro = *Gyro::Create(m, gp);
  DeviceSet set;
  if (imu_first) {
    set.Add(imu);
    set.Add(gyro);
  } else {
    set.Add(gyro);
    set.Add(imu);
  }
  auto integ = Rk4();
  RunOut out;
  for (std::int64_t tick = 0; tick < 1000; ++tick) {
    if (set.Sample(sys, tick) > 0) {
      out.imu.push_back(imu->sample());
      out.gyro.push_back(gyro->sample());
    }
    FAST_CHECK(sys.Advance(*integ, core::kTick).ok(), "advance");
  }
  return out;
}

template <typename T>
bool BitEqual(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(Imu, OneSeedIsBitIdenticalWhateverTheOrderAndTwoSeedsDiffer) {
  const RunOut a = RunScenario(11, true), b = RunScenario(11, true), c = RunScenario(11, false),
               d = RunScenario(12, true);
  ASSERT_EQ(a.imu.size(), 100u);
  EXPECT_TRUE(BitEqual(a.imu, b.imu));
  EXPECT_TRUE(BitEqual(a.gyro, b.gyro));
  EXPECT_TRUE(BitEqual(a.imu, c.imu));
  EXPECT_TRUE(BitEqual(a.gyro, c.gyro));
  int differ = 0;
  for (size_t k = 0; k < a.imu.size(); ++k)
    for (int i = 0; i < 3; ++i) {
      differ += a.imu[k].rate_rad_s[i] != d.imu[k].rate_rad_s[i];
      differ += a.imu[k].specific_force_m_s2[i] != d.imu[k].specific_force_m_s2[i];
    }
  EXPECT_EQ(differ, 600);  // every component of every sample
  // The IMU's gyro triad and the separate gyro share seed and noise but not the stream.
  EXPECT_NE(a.imu[5].rate_rad_s[0], a.gyro[5].rate_rad_s[0]);
}

}  // namespace
}  // namespace fast::devices

namespace fast::devices {
namespace {

// The state is a plain copyable struct: setting it back replays the samples bit for bit (the random
// draws are addressed by tick, not consumed).
TEST(Gyro, RestoredStateReplaysSamplesBitForBit) {
  const dynamics::Model m = Bus();
  integrate::MultibodySystem sys(m);
  GyroParams p = BaseGyro("g", 8, 10);
  p.noise = {0.3, 20, 5, 3};
  auto g = *Gyro::Create(m, p);
  for (std::int64_t k = 0; k < 500; ++k) g->Sample(sys, k * 10);
  const DeviceState checkpoint = g->state();
  std::vector<GyroSample> first, second;
  for (std::int64_t k = 500; k < 1000; ++k) {
    g->Sample(sys, k * 10);
    first.push_back(g->sample());
  }
  ASSERT_TRUE(g->set_state(checkpoint).ok());
  for (std::int64_t k = 500; k < 1000; ++k) {
    g->Sample(sys, k * 10);
    second.push_back(g->sample());
  }
  EXPECT_TRUE(BitEqual(first, second));
  EXPECT_NE(first.front().rate_rad_s, first.back().rate_rad_s);
}

}  // namespace
}  // namespace fast::devices
