// Flight software closing the attitude loop through the reflective memory (issue 6): the rate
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

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/test_support.h"
#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/spacecraft/rmem_bridge.h"
#include "fsw_app.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"

namespace fast::rmem {
namespace {

using core::SimTime;
using dynamics::Transform;
using dynamics::Vec3;
using spacecraft::FswLossPolicy;
using spacecraft::Phase;
using spacecraft::RmemBridge;
using spacecraft::RmemBridgeOptions;
using spacecraft::Spacecraft;
using spacecraft::TickContext;

constexpr double kInertia = 10, kGain = 20, kPeriod = 0.010;
const Vec3 kW0(0.02, -0.01, 0.015);

const Layout& Rig() {
  static const Layout l = [] {
    auto r = LoadInterface(FAST_SOURCE_DIR "/interfaces/test_rig.yaml");
    FAST_CHECK(r.ok(), "test_rig.yaml must load");
    return std::move(r).value();
  }();
  return l;
}

const dynamics::Model& Body() {
  static const dynamics::Model m = devices::testing::FreeBody(100, Vec3(kInertia, kInertia, kInertia),
                                                              {{"center", Transform::Identity()}});
  return m;
}

struct TestCraft {
  std::unique_ptr<Spacecraft> sc;
  std::vector<std::shared_ptr<devices::ReactionWheel>> wheels;
  std::vector<std::shared_ptr<devices::Thruster>> thrusters;
};

TestCraft MakeRig() {
  spacecraft::SpacecraftOptions o;
  o.name = "rig";
  o.seed = 11;
  o.rti_divider = 10;
  o.telemetry_divider = 10;
  o.integrator.method = "rk4";
  auto sc = Spacecraft::Create(Body(), o);
  FAST_CHECK(sc.ok(), "spacecraft");
  TestCraft r{std::move(*sc), {}, {}};
  devices::GyroParams g;
  g.config = {
      .name = "gyro", .node = "center", .device_id = 1, .spacecraft_id = 0, .run_seed = 11, .rate = {10, 0}};
  r.sc->AddDevice(devices::Gyro::Create(Body(), g).value());
  const char* names[3] = {"rw_x", "rw_y", "rw_z"};
  for (int i = 0; i < 3; ++i) {
    devices::ReactionWheelParams w;
    w.config = {.name = names[i], .node = "center", .device_id = 2u + i, .run_seed = 11, .rate = {10, 0}};
    w.spin_axis = Vec3::Unit(i);
    w.inertia_kg_m2 = 0.01;
    w.max_torque_N_m = 10;
    w.max_speed_rad_s = 1e4;
    r.wheels.push_back(r.sc->AddDevice(devices::ReactionWheel::Create(Body(), w).value()));
  }
  for (int i = 0; i < 2; ++i) {
    devices::ThrusterParams t;
    t.config = {.name = fmt::format("t{}", i + 1),
                .node = "center",
                .device_id = 5u + i,
                .run_seed = 11,
                .rate = {10, 0}};
    t.thrust_N = 1;
    t.isp_s = 200;
    t.propellant_kg = 1;
    r.thrusters.push_back(r.sc->AddDevice(devices::Thruster::Create(Body(), t).value()));
  }
  dynamics::State s = dynamics::State::Zero(Body());
  s.u.head<3>() = kW0;
  r.sc->system().SetState(s);
  return r;
}

struct LoopRun {
  spacecraft::Telemetry telemetry;
  std::int64_t missed = 0, losses = 0;
  std::vector<std::string> reports;
  double wall_s = 0;
  std::vector<double> last_torque;
};

enum class Fault { kNone, kKill, kHang };

LoopRun RunLoop(FswMode mode, Fault fault, FswLossPolicy policy, const char* tag) {
  TestCraft rig = MakeRig();
  const std::string name = fmt::format("/fast.loop{}.{}.rmem", getpid(), tag);
  auto mem = ReflectiveMemory::Create(Rig(), name);
  FAST_CHECK(mem.ok(), "block");
  FswLaunch launch;
  launch.name = "rate_damping";
  launch.mode = mode;
  launch.entry = &rate_damping_main;
  launch.program = FSW_RATE_DAMPING;
  launch.args = {"--block", name, "--interface", "test_rig", "--gain", fmt::format("{}", kGain)};
  if (fault == Fault::kHang) launch.args.insert(launch.args.end(), {"--hang-after", "30"});
  auto fsw = FswInstance::Start(launch);
  FAST_CHECK(fsw.ok(), "fsw start");
  RmemBridgeOptions bo;
  bo.fsw_name = "rate_damping";
  bo.on_loss = policy;
  bo.ack_timeout_ns = fault == Fault::kHang ? 50'000'000 : 5'000'000'000;
  FswInstance* f = fsw->get();
  bo.fsw_status = [f] { return f->Status(); };
  bo.report = [](const std::string&) {};
  auto bridge = RmemBridge::Attach(*rig.sc, **mem, bo);
  EXPECT_TRUE(bridge.ok()) << bridge.error().message;
  if (!bridge.ok()) return {};
  if (fault == Fault::kKill) {
    rig.sc->On(Phase::kAfterAdvance, [f](TickContext& c) {
      if (c.tick == 300) {
        f->Signal(SIGKILL);
        f->Wait(2'000'000'000);  // dead before the next RTI: the run is then deterministic
      }
    });
  }
  EXPECT_TRUE(rig.sc->Start().ok());
  const auto t0 = std::chrono::steady_clock::now();
  while (rig.sc->next_tick() <= 1000) EXPECT_TRUE(rig.sc->Tick().ok());
  LoopRun r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  (*bridge)->Stop();
  EXPECT_TRUE(f->Wait(5'000'000'000)) << "the FSW leaves when the run stops";
  const std::uint32_t fsw_pid = (*mem)->fsw_pid();
  if (mode == FswMode::kProcess) {
    EXPECT_EQ(fsw_pid, static_cast<std::uint32_t>(f->pid())) << "a process of its own";
  } else {
    EXPECT_EQ(fsw_pid, static_cast<std::uint32_t>(getpid())) << "a thread of ours";
  }
  r.telemetry = rig.sc->telemetry();
  r.missed = (*bridge)->fsw_missed_interrupts();
  r.losses = (*bridge)->fsw_losses();
  r.reports = (*bridge)->reports();
  for (auto& w : rig.wheels) r.last_torque.push_back(w->sample().torque_command_N_m);
  return r;
}

// Body rate (u0..u2) at telemetry row k (tick 10 k).
Vec3 RateAt(const spacecraft::Telemetry& t, std::size_t row) {
  const std::size_t n = t.columns.size();
  std::size_t u0 = 0;
  while (t.columns[u0] != "u0") ++u0;
  return Vec3(t.values[row * n + u0], t.values[row * n + u0 + 1], t.values[row * n + u0 + 2]);
}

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
