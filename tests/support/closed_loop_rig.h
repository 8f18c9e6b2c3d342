// Test support (tests/support, never installed): the closed-loop rig of the flight-software tests
// in src/fast/rmem (closed_loop_test.cc, ppc_test.cc): a rigid
// body with a gyro, three wheels and two thrusters (interfaces/test_rig.yaml), driven for 1000
// ticks with rate_damping as a thread, a process or (ppc_test.cc) a PowerPC process under
// qemu-ppc; the analytic closed loop is in closed_loop_test.cc. Needs FAST_SOURCE_DIR and
// FSW_RATE_DAMPING (the native executable) defined.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/spacecraft/rmem_bridge.h"
#include "free_body.h"
#include "fsw_app.h"

namespace fast::rmem::rig {

using dynamics::Transform;
using dynamics::Vec3;
using spacecraft::FswLossPolicy;
using spacecraft::Phase;
using spacecraft::RmemBridge;
using spacecraft::RmemBridgeOptions;
using spacecraft::Spacecraft;
using spacecraft::TickContext;

constexpr double kInertia = 10, kGain = 20, kPeriod = 0.010;
inline const Vec3 kW0(0.02, -0.01, 0.015);

inline const Layout& Rig() {
  static const Layout l = [] {
    auto r = LoadInterface(FAST_SOURCE_DIR "/interfaces/test_rig.yaml");
    FAST_CHECK(r.ok(), "test_rig.yaml must load");
    return std::move(r).value();
  }();
  return l;
}

inline const dynamics::Model& Body() {
  static const dynamics::Model m = devices::testing::FreeBody(100, Vec3(kInertia, kInertia, kInertia),
                                                              {{"center", Transform::Identity()}});
  return m;
}

struct TestCraft {
  std::unique_ptr<Spacecraft> sc;
  std::vector<std::shared_ptr<devices::ReactionWheel>> wheels;
  std::vector<std::shared_ptr<devices::Thruster>> thrusters;
};

inline TestCraft MakeRig() {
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

// `adjust` may change the launch (ppc_test.cc: the PowerPC binary under qemu-ppc).
inline LoopRun RunLoop(FswMode mode, Fault fault, FswLossPolicy policy, const char* tag,
                       const std::function<void(FswLaunch&)>& adjust = {}) {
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
  if (adjust) adjust(launch);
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
inline Vec3 RateAt(const spacecraft::Telemetry& t, std::size_t row) {
  const std::size_t n = t.columns.size();
  std::size_t u0 = 0;
  while (t.columns[u0] != "u0") ++u0;
  return Vec3(t.values[row * n + u0], t.values[row * n + u0 + 1], t.values[row * n + u0 + 2]);
}

}  // namespace fast::rmem::rig
