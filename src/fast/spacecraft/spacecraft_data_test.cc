// A spacecraft's mutable state as plain data (SpacecraftData): copied mid-run into a second
// spacecraft built the same way, both run on with identical telemetry; the copy is independent of
// the source; the checkpoint bytes of the copy are the source's; data of a spacecraft built
// otherwise is refused naming what differs, and changes nothing.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <vector>

#include "test_formation.h"

namespace fast::spacecraft {
namespace {

using dynamics::Vec3;
using testing::Bus;
using testing::Make;
using testing::Options;

// A spacecraft on a drifting clock with PPS, an IMU, a star tracker with a fault, two thrusters
// driven from the IMU by a flight-software stand-in, and messages queued to another spacecraft.
// `thrusters` 1 leaves one out (a spacecraft built otherwise).
std::unique_ptr<Spacecraft> Build(const char* integrator, int thrusters = 2) {
  auto o = Options(0, Timing::kLocal, 80);
  o.integrator.method = integrator;
  o.rti_divider = 10;
  o.telemetry_divider = 10;
  auto sc = Make(o, Vec3(1, 2, 3));
  devices::ImuParams ip;
  ip.config = {"imu", "imu", 1, 0, 7, {10, 0}};
  ip.gyro.noise = {0.01, 0.5, 50, 0.2};
  ip.accelerometer.noise.vrw_m_s2_per_rhz = 1e-4;
  auto imu = sc->AddDevice(*devices::Imu::Create(Bus(), ip));
  devices::StarTrackerParams sp;
  sp.config = {"st", "center", 2, 0, 7, {100, 0}};
  sp.cross_boresight_noise_arcsec = 5;
  auto st = sc->AddDevice(*devices::StarTracker::Create(Bus(), sp));
  devices::Fault bias;
  bias.kind = devices::FaultKind::kBiasStep;
  bias.start = SimTime::FromSeconds(1.5);
  bias.end = SimTime::FromSeconds(4);
  bias.value = Vec3(1e-5, 0, 0);
  EXPECT_TRUE(st->ScheduleFault(bias).ok());
  std::vector<std::shared_ptr<devices::Thruster>> thr;
  for (int k = 0; k < thrusters; ++k) {
    devices::ThrusterParams tp;
    tp.config = {fmt::format("thr{}", k), "px", static_cast<std::uint32_t>(10 + k), 0, 7, {1, 0}};
    tp.thrust_N = 2;
    tp.isp_s = 60;
    tp.direction = k == 0 ? Vec3(Vec3::UnitY()) : Vec3(-Vec3::UnitY());
    tp.propellant_kg = 3;
    tp.opening_delay_s = 0.002;
    thr.push_back(sc->AddDevice(*devices::Thruster::Create(Bus(), tp)));
  }
  sc->On(Phase::kInterrupt, [imu, thr](TickContext& c) {
    const double w = imu->sample().rate_rad_s[2];
    if (std::abs(w) > 1e-4 || c.tick % 300 == 0) thr[w > 0 ? 0 : thr.size() - 1]->CommandPulse(c.tick, 0.007);
    const double payload[2] = {w, static_cast<double>(c.tick)};
    if (c.tick % 50 == 0) c.sc.Send(1, payload, sizeof payload);
  });
  EXPECT_TRUE(sc->Start().ok());
  return sc;
}

void RunTo(Spacecraft& sc, std::int64_t to_tick) {
  while (sc.next_tick() < to_tick) ASSERT_TRUE(sc.Tick().ok());
}

std::vector<std::uint8_t> Bytes(const Spacecraft& sc) {
  core::StateWriter w;
  sc.Save(w);
  return w.bytes();
}

// Rows [from, rows) of a's telemetry equal rows [0, ...) of b's: values and times to the bit.
void ExpectSameTail(const Telemetry& a, std::size_t from, const Telemetry& b) {
  ASSERT_EQ(a.rows() - from, b.rows());
  const std::size_t nc = a.columns.size(), nt = a.time_columns.size();
  ASSERT_GT(b.rows(), 0u);
  EXPECT_EQ(0, std::memcmp(a.values.data() + from * nc, b.values.data(), b.values.size() * sizeof(double)));
  EXPECT_EQ(0,
            std::memcmp(a.times.data() + from * nt, b.times.data(), b.times.size() * sizeof(std::int64_t)));
}

class SpacecraftDataTest : public ::testing::TestWithParam<const char*> {};

TEST_P(SpacecraftDataTest, ACopyIntoATwinRunsOnWithTheSameTelemetry) {
  auto a = Build(GetParam()), b = Build(GetParam());
  RunTo(*a, 2507);  // mid-fault, thrusters pulsing, messages queued
  const std::size_t rows = a->telemetry().rows();
  const SpacecraftData d = a->data();
  EXPECT_EQ(d.devices.size(), 4u);
  EXPECT_GT(d.outbox.size(), 0u);
  EXPECT_EQ(d.pps.pulses, 2);
  const core::Status st = b->set_data(d);
  ASSERT_TRUE(st.ok()) << st.message();
  // The checkpoint of the copy is the source's, byte for byte.
  EXPECT_EQ(Bytes(*a), Bytes(*b));
  b->telemetry().values.clear();
  b->telemetry().times.clear();
  RunTo(*a, 6000);
  RunTo(*b, 6000);
  ExpectSameTail(a->telemetry(), rows, b->telemetry());
  EXPECT_EQ(a->outbox().size(), b->outbox().size());
  EXPECT_EQ(Bytes(*a), Bytes(*b));
}

INSTANTIATE_TEST_SUITE_P(Integrators, SpacecraftDataTest, ::testing::Values("rk4", "cvode"));

// Without the devices' states the twin differs: the test above can fail.
TEST(SpacecraftData, ATwinWithoutTheDeviceStatesDiverges) {
  auto a = Build("rk4"), b = Build("rk4");
  RunTo(*a, 2507);
  const std::size_t rows = a->telemetry().rows();
  SpacecraftData d = a->data();
  d.devices = b->data().devices;
  ASSERT_TRUE(b->set_data(d).ok());
  b->telemetry().values.clear();
  b->telemetry().times.clear();
  RunTo(*a, 4000);
  RunTo(*b, 4000);
  const Telemetry &x = a->telemetry(), &y = b->telemetry();
  ASSERT_EQ(x.rows() - rows, y.rows());
  EXPECT_NE(0, std::memcmp(x.values.data() + rows * x.columns.size(), y.values.data(),
                           y.values.size() * sizeof(double)));
}

TEST(SpacecraftData, TheCopyIsIndependentOfTheSource) {
  auto a = Build("rk4");
  RunTo(*a, 1234);
  const std::vector<std::uint8_t> before = Bytes(*a);
  SpacecraftData d = a->data();
  d.tick += 1;
  d.system.x[0] += 1;
  d.outbox.clear();
  std::get<devices::ImuState>(d.devices[0].kind).gyro.gm_bias[1] = 42;
  d.devices[1].faults.phase[0] = 2;
  d.integrator.stats.steps = -1;
  d.pps.num = 3;
  EXPECT_EQ(Bytes(*a), before);
  EXPECT_EQ(a->next_tick(), 1234);
}

TEST(SpacecraftData, DataOfASpacecraftBuiltOtherwiseIsRefusedAndChangesNothing) {
  auto a = Build("rk4"), fewer = Build("rk4", 1), cvode = Build("cvode");
  RunTo(*a, 1500);
  const std::vector<std::uint8_t> f0 = Bytes(*fewer), c0 = Bytes(*cvode);
  const SpacecraftData d = a->data();
  EXPECT_EQ(fewer->set_data(d).message(),
            "spacecraft 'sc0': devices: 4 states where the spacecraft has 3 devices");
  EXPECT_EQ(cvode->set_data(d).message(), "spacecraft 'sc0': integrator 'cvode': refused a state of 'rk4'");
  SpacecraftData swapped = d;
  std::swap(swapped.devices[0], swapped.devices[1]);
  EXPECT_EQ(cvode->set_data(swapped).message(),
            "spacecraft 'sc0': device 'imu': refused a state of kind 'star tracker' (its kind is 'imu')");
  SpacecraftData off = d;
  off.tick += 1;
  EXPECT_EQ(cvode->set_data(off).message(),
            fmt::format("spacecraft 'sc0': tick 1501 is not at true time {} ns", d.next_true.ns));
  SpacecraftData small = d;
  small.system.x.conservativeResize(small.system.x.size() - 1);
  EXPECT_EQ(cvode->set_data(small).message(),
            fmt::format("spacecraft 'sc0': system: x: {} elements where the model has {}",
                        small.system.x.size(), d.system.x.size()));
  SpacecraftData rate = d;
  rate.pps.num = 1;
  rate.pps.den = 0;
  rate.integrator.method = "cvode";
  EXPECT_EQ(cvode->set_data(rate).message(),
            "spacecraft 'sc0': pps discipline: rate 1 / 0 is not a positive fraction");
  EXPECT_EQ(Bytes(*fewer), f0);
  EXPECT_EQ(Bytes(*cvode), c0);
}

}  // namespace
}  // namespace fast::spacecraft
