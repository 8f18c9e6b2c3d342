// Flight software closing the attitude loop through the reflective memory: the rate
// damping program (fsw/apps/rate_damping.c) as its own process and as a thread of the simulation,
// a killed flight-software process, a hung one.
//
// The analytic closed loop. A rigid body with a spherical inertia I (so w x I w = 0) and three
// frictionless wheels on its principal axes; the gyro (noise-free) samples w_k at each RTI, every
// T = 10 ms; the FSW commands wheel torques tau = K w_k, held over [kT, (k+1)T), so the body feels
// -K w_k and I dw/dt = -K w_k. The rate never leaves the direction of w_0 and the wheels' momentum
// stays parallel to it (they start at rest relative to the body), so the gyroscopic terms
// w x (I w + h) vanish and each sample gives exactly
//   w_{k+1} = (1 - K T / I) w_k,   w_k = (1 - K T / I)^k w_0.
// With K = 20 N m s, I = 10 kg m^2: r = 0.98 per sample, w(1 s) = 0.98^100 w_0 = 0.1326 w_0 (the
// continuous law e^(-KT/I k) would give 0.1353: 2 % apart, so the test tells them apart). RK4 is
// exact for a rate linear in time within a tick; what remains is rounding, ~1e-16 relative per step,
// so the assertion allows 1e-9 relative to |w_0|.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>

#include "closed_loop_rig.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"

namespace fast::rmem {
namespace {

using core::SimTime;
using namespace rig;  // the rig (closed_loop_rig.h)

TEST(ClosedLoop, AFlightSoftwareProcessDampsTheRateAsTheSampledLoopPredicts) {
  const LoopRun p = RunLoop(FswMode::kProcess, Fault::kNone, FswLossPolicy::kSafeActuators, "proc");
  ASSERT_EQ(p.telemetry.rows(), 101u);
  const double r = 1 - kGain * kPeriod / kInertia;
  double worst = 0;
  for (std::size_t k = 0; k <= 100; ++k) {
    const Vec3 want = std::pow(r, static_cast<double>(k)) * kW0;
    worst = std::max(worst, (RateAt(p.telemetry, k) - want).norm() / kW0.norm());
  }
  EXPECT_LT(worst, 1e-9);
  const Vec3 end = RateAt(p.telemetry, 100);
  EXPECT_NEAR(end.norm() / kW0.norm(), 0.13262, 1e-5);  // 0.98^100; e^-2 = 0.1353 would fail
  EXPECT_EQ(p.missed, 0);
  std::printf("process FSW: 101 RTIs in %.3f s, worst relative rate error %.2e, |w(1 s)|/|w0| = %.6f\n",
              p.wall_s, worst, end.norm() / kW0.norm());

  // The same code as a thread of the simulation: bit-identical telemetry.
  const LoopRun t = RunLoop(FswMode::kThread, Fault::kNone, FswLossPolicy::kSafeActuators, "thread");
  EXPECT_EQ(t.telemetry.columns, p.telemetry.columns);
  EXPECT_EQ(t.telemetry.times, p.telemetry.times);
  ASSERT_EQ(t.telemetry.values.size(), p.telemetry.values.size());
  EXPECT_EQ(std::memcmp(t.telemetry.values.data(), p.telemetry.values.data(), p.telemetry.values.size() * 8),
            0);
  std::printf("embedded FSW: 101 RTIs in %.3f s, telemetry bit-identical\n", t.wall_s);
}

TEST(ClosedLoop, AKilledFlightSoftwareProcessIsDetectedAndTheActuatorsSafed) {
  const LoopRun p = RunLoop(FswMode::kProcess, Fault::kKill, FswLossPolicy::kSafeActuators, "kill");
  ASSERT_EQ(p.telemetry.rows(), 101u);
  EXPECT_EQ(p.losses, 1);
  // Killed after tick 300: RTIs at ticks 310..1000 (70) find it gone.
  EXPECT_EQ(p.missed, 70);
  ASSERT_EQ(p.reports.size(), 1u);
  EXPECT_EQ(
      p.reports[0],
      "spacecraft 'rig' tick 310: flight software 'rate_damping' lost (interrupt 32 not acknowledged: the "
      "program ended: killed by signal 9); actuators safed (wheel torques zero, thrusters off)");
  // Damped until tick 310, then no torque: the rate holds.
  const double r = 1 - kGain * kPeriod / kInertia;
  const Vec3 at310 = std::pow(r, 31.0) * kW0;
  EXPECT_LT((RateAt(p.telemetry, 31) - at310).norm() / kW0.norm(), 1e-9);
  EXPECT_LT((RateAt(p.telemetry, 100) - at310).norm() / kW0.norm(), 1e-9);
  for (double tau : p.last_torque) EXPECT_EQ(tau, 0.0);
  EXPECT_LT(p.wall_s, 3.0) << "seen when it died, not after the 5 s acknowledgement timeout";
}

TEST(ClosedLoop, AHungFlightSoftwareIsDetectedAndTheLastCommandsHeld) {
  const LoopRun p = RunLoop(FswMode::kThread, Fault::kHang, FswLossPolicy::kHoldLastCommands, "hang");
  ASSERT_EQ(p.telemetry.rows(), 101u);
  EXPECT_EQ(p.losses, 1);
  // 30 RTIs handled (ticks 0..290); from tick 300 none of the 71 is acknowledged.
  EXPECT_EQ(p.missed, 71);
  ASSERT_EQ(p.reports.size(), 1u);
  EXPECT_EQ(
      p.reports[0],
      "spacecraft 'rig' tick 300: flight software 'rate_damping' lost (interrupt 31 not acknowledged: no "
      "acknowledgement within 50 ms); holding the last commands");
  // The last commands (from the sample at tick 290) stay applied.
  const double r = 1 - kGain * kPeriod / kInertia;
  const Vec3 w29 = std::pow(r, 29.0) * kW0;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p.last_torque[i], kGain * w29[i], 1e-12);
}

// A flight-software program written in the test: echoes every ISC message to its sender.
int EchoMain(int argc, char** argv) {
  if (argc < 2) return 2;
  fsw_hal h;
  char err[256];
  if (fsw_open(&h, argv[1], TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, err, sizeof err) != FSW_OK)
    return 1;
  std::uint32_t irq = 0;
  while (fsw_wait_interrupt(&h, 5'000'000'000, &irq) != FSW_STOP) {
    std::uint32_t from = 0, size = 0;
    std::int64_t tag = 0;
    std::uint8_t buf[TEST_RIG_RMEM_MBOX_SLOT_BYTES];
    while (fsw_isc_receive(&h, &from, &tag, buf, sizeof buf, &size) == FSW_OK) {
      if (tag == 1234) fsw_isc_send(&h, from, buf, size);  // the sender's time tag came through
    }
    fsw_ack(&h);
  }
  fsw_close(&h);
  return 0;
}

TEST(ClosedLoop, IscMessagesPassThroughTheMailboxesBothWays) {
  TestCraft rig = MakeRig();
  const std::string name = fmt::format("/fast.loop{}.echo.rmem", getpid());
  auto mem = ReflectiveMemory::Create(Rig(), name);
  ASSERT_TRUE(mem.ok()) << mem.error().message;
  FswLaunch launch;
  launch.name = "echo";
  launch.entry = &EchoMain;
  launch.args = {name};
  auto fsw = FswInstance::Start(launch);
  ASSERT_TRUE(fsw.ok());
  auto bridge = RmemBridge::Attach(*rig.sc, **mem);
  ASSERT_TRUE(bridge.ok()) << bridge.error().message;
  ASSERT_TRUE(rig.sc->Start().ok());
  spacecraft::Message m;
  m.from = 7;
  m.to = 0;
  m.sent_sclk = SimTime::Nanoseconds(1234);
  m.deliver_true = SimTime::Milliseconds(5);
  m.size = 5;
  std::memcpy(m.data.data(), "hello", 5);
  rig.sc->Receive(m);
  while (rig.sc->next_tick() <= 20) ASSERT_TRUE(rig.sc->Tick().ok());
  (*bridge)->Stop();
  ASSERT_TRUE((*fsw)->Wait(5'000'000'000));
  EXPECT_EQ((*bridge)->isc_to_fsw(), 1);
  EXPECT_EQ((*bridge)->isc_from_fsw(), 1);
  ASSERT_EQ(rig.sc->outbox().size(), 1u);
  const spacecraft::Message& echo = rig.sc->outbox()[0];
  EXPECT_EQ(echo.to, 7u);
  EXPECT_EQ(echo.from, 0u);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(echo.data.data()), echo.size), "hello");
  EXPECT_EQ(echo.sent_true, SimTime::Milliseconds(10))
      << "delivered at tick 5, answered at the RTI of tick 10";
  EXPECT_EQ((*bridge)->fsw_missed_interrupts(), 0);
}

}  // namespace
}  // namespace fast::rmem
