// Checkpoints of every device kind: a spacecraft's devices, system and integrator saved at tick N
// and loaded into a freshly built set continue bit for bit as the uninterrupted run, with noise on
// every sensor, faults started, pending and active across the checkpoint, a thruster valve
// mid-pulse, a valve held open as its tank runs dry, and wheels with friction under commands fed
// back from the sensors (so any difference in one sample reaches the dynamics and every later
// sample). Corrupt checkpoints fail Load with a message naming the part.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "free_body.h"

namespace fast::devices {
namespace {

using core::SimTime;
using core::StateReader;
using core::StateWriter;
using dynamics::Transform;

Transform At(const Vec3& p, const Mat3& R = Mat3::Identity()) {
  Transform T;
  T.p = p;
  T.R = R;
  return T;
}

dynamics::Model Bus() {
  return testing::FreeBody(50, Vec3(10, 12, 8),
                           {{"imu", At(Vec3(0.3, -0.1, 0.2), math::RotY(0.2) * math::RotX(0.1))},
                            {"st", At(Vec3(0, 0.4, 0.5), math::RotX(-0.3))},
                            {"w1", At(Vec3(0.1, 0.1, 0), math::RotY(0.4))},
                            {"w2", At(Vec3(-0.1, 0.2, 0), math::RotX(1.2))},
                            {"j1", At(Vec3(0.5, 0.2, -0.3))},
                            {"j2", At(Vec3(-0.4, -0.2, 0.3), math::RotX(1.5))},
                            {"look", At(Vec3(0, 0, 0.6))}});
}

dynamics::Model Target() {
  return testing::FreeBody(20, Vec3(2, 2, 2), {{"retro", At(Vec3(0.1, 0, -0.2))}});
}

Fault F(FaultKind kind, double from_s, double to_s, Vec3 value = Vec3::Zero(), double factor = 1.0) {
  Fault f;
  f.kind = kind;
  f.start = SimTime::FromSeconds(from_s);
  f.end = SimTime::FromSeconds(to_s);
  f.value = value;
  f.factor = factor;
  return f;
}

DeviceConfig Config(const char* name, const char* node, std::uint32_t id, int divider = 1, int phase = 0) {
  DeviceConfig c;
  c.name = name;
  c.node = node;
  c.device_id = id;
  c.spacecraft_id = 3;
  c.run_seed = 42;
  c.rate = {divider, phase};
  return c;
}

// One spacecraft's devices with a second spacecraft in view, built the same way every time (as a
// resumed run rebuilds them: created, attached, given their faults and initial speeds).
struct World {
  const dynamics::Model bus = Bus(), target = Target();
  integrate::MultibodySystem sys{bus}, other{target};
  InProcessSource source;
  DeviceSet set;
  std::unique_ptr<integrate::Integrator> integ, other_integ;
  std::shared_ptr<Gyro> gyro;
  std::shared_ptr<Accelerometer> accel;
  std::shared_ptr<Imu> imu;
  std::shared_ptr<StarTracker> st;
  std::shared_ptr<RelativeSensor> rel;
  std::shared_ptr<OpticalMetrology> om;
  std::shared_ptr<ReactionWheel> rw1, rw2;
  std::shared_ptr<Thruster> j1, j2;

  explicit World(bool with_star_tracker = true, bool all_faults = true) {
    dynamics::State s = dynamics::State::Zero(bus);
    s.u.head<3>() = Vec3(0.02, -0.03, 0.01);
    sys.SetState(s);
    dynamics::State t = dynamics::State::Zero(target);
    t.q.segment<3>(4) = Vec3(0.3, -0.2, 12);
    t.u = (Eigen::VectorXd(6) << 0.01, 0.0, -0.02, 0.005, 0.01, -0.03).finished();
    other.SetState(t);
    source.Add(1, &other);
    integ = std::move(integrate::MakeIntegrator({})).value();
    other_integ = std::move(integrate::MakeIntegrator({})).value();

    GyroParams gp;
    gp.config = Config("gyro", "imu", 1);
    gp.bias_deg_per_h = Vec3(1, -2, 0.5);
    gp.noise = {0.01, 0.5, 50, 0.2};
    gp.scale_factor_ppm = Vec3(100, -50, 20);
    gp.resolution_rad_s = 1e-7;
    gyro = set.Add(*Gyro::Create(bus, gp));
    AccelerometerParams ap;
    ap.config = Config("accel", "imu", 2);
    ap.noise = {1e-4, 2e-5, 30, 1e-5};
    ap.range_m_s2 = 0.5;
    accel = set.Add(*Accelerometer::Create(bus, ap));
    ImuParams ip;
    ip.config = Config("imu", "imu", 3, 2, 1);
    ip.gyro = gp;
    ip.accelerometer = ap;
    imu = set.Add(*Imu::Create(bus, ip));
    if (with_star_tracker) {
      StarTrackerParams sp;
      sp.config = Config("st", "st", 4, 10, 3);
      sp.cross_boresight_noise_arcsec = 2;
      sp.about_boresight_noise_arcsec = 15;
      sp.outages = {{SimTime::FromSeconds(0.45), SimTime::FromSeconds(0.52)}};
      st = set.Add(*StarTracker::Create(bus, sp));
    }
    RelativeSensorParams rp;
    rp.config = Config("rel", "look", 5, 5);
    rp.target_spacecraft = 1;
    rp.target_node = "retro";
    rp.range_noise_m = 0.01;
    rp.bearing_noise_rad = 1e-4;
    rel = set.Add(*RelativeSensor::Create(bus, rp, &source));
    OpticalMetrologyParams op;
    op.config = Config("om", "look", 6);
    op.target_spacecraft = 1;
    op.target_node = "retro";
    op.noise_nm = 3;
    op.bias_nm = 10;
    om = set.Add(*OpticalMetrology::Create(bus, op, &source));
    ReactionWheelParams wp;
    wp.config = Config("rw1", "w1", 7, 20);
    wp.inertia_kg_m2 = 0.02;
    wp.max_torque_N_m = 0.05;
    wp.max_speed_rad_s = 600;
    wp.viscous_friction_N_m_s = 2e-5;
    wp.coulomb_friction_N_m = 1e-3;
    wp.initial_speed_rad_s = 150;
    rw1 = set.Add(*ReactionWheel::Create(bus, wp));
    wp.config = Config("rw2", "w2", 8, 20, 7);
    wp.initial_speed_rad_s = -80;
    rw2 = set.Add(*ReactionWheel::Create(bus, wp));
    ThrusterParams tp;
    tp.config = Config("j1", "j1", 9, 10);
    tp.thrust_N = 2;
    tp.isp_s = 220;
    tp.opening_delay_s = 0.0021;
    tp.closing_delay_s = 0.0034;
    tp.minimum_impulse_bit_N_s = 0.01;
    tp.propellant_kg = 1;
    j1 = set.Add(*Thruster::Create(bus, tp));
    tp.config = Config("j2", "j2", 10, 10, 5);
    tp.thrust_N = 1;
    tp.propellant_kg = 1.5e-4;  // runs dry about 0.6 s after tick 300 opens it
    j2 = set.Add(*Thruster::Create(bus, tp));
    for (auto* w : {&rw1, &rw2}) (*w)->Attach(sys);
    for (auto* j : {&j1, &j2}) (*j)->Attach(sys);
    rw1->SetSpeed(sys, 150);
    rw2->SetSpeed(sys, -80);

    // The checkpoint is at 0.5 s: faults that ended before it, span it, and start after it.
    const auto ok = [](const core::Status& status) { FAST_CHECK(status.ok(), "fault must schedule"); };
    ok(gyro->ScheduleFault(F(FaultKind::kBiasStep, 0.3, 0.8, Vec3(1e-4, 0, -2e-4))));
    ok(gyro->ScheduleFault(F(FaultKind::kNoiseIncrease, 0.45, 0.6, Vec3::Zero(), 3)));
    if (all_faults) ok(gyro->ScheduleFault(F(FaultKind::kSensorStuck, 0.1, 0.2, Vec3(1, 2, 3))));
    ok(accel->ScheduleFault(F(FaultKind::kDropout, 0.49, 0.51)));
    ok(accel->ScheduleFault(F(FaultKind::kSensorStuck, 0.7, 0.75, Vec3(0.1, 0.2, 0.3))));
    ok(imu->ScheduleFault(F(FaultKind::kBiasStep, 0.2, 0.9, Vec3(0, 5e-5, 0))));
    ok(imu->ScheduleAccelerometerFault(F(FaultKind::kNoiseIncrease, 0.4, 0.55, Vec3::Zero(), 5)));
    if (st) ok(st->ScheduleFault(F(FaultKind::kBiasStep, 0.1, 0.6, Vec3(1e-5, -2e-5, 0))));
    ok(rel->ScheduleFault(F(FaultKind::kNoiseIncrease, 0.3, 1.0, Vec3::Zero(), 2)));
    ok(om->ScheduleFault(F(FaultKind::kSensorStuck, 0.48, 0.503, Vec3(1.5, 0, 0))));
    ok(rw1->ScheduleFault(F(FaultKind::kWheelFriction, 0.2, 0.9, Vec3::Zero(), 4)));
    ok(rw2->ScheduleFault(F(FaultKind::kWheelFailed, 0.45, 0.55)));
    ok(j1->ScheduleFault(F(FaultKind::kThrustDegraded, 0.4, 0.6, Vec3::Zero(), 0.5)));
    ok(j2->ScheduleFault(F(FaultKind::kThrusterStuckOn, 0.49, 0.505)));
  }

  // Ticks [from, to) of the executive's order: sample, commands (from the samples), prepare,
  // telemetry, advance. Every telemetry column, the state and the sample ticks go to `trace`.
  void Run(std::int64_t from, std::int64_t to, std::vector<double>& trace) {
    std::vector<double> row;
    for (std::int64_t k = from; k < to; ++k) {
      set.Sample(sys, k);
      rw1->SetTorqueCommand(-0.5 * gyro->sample().rate_rad_s[0] +
                            20 * accel->sample().specific_force_m_s2[1]);
      rw2->SetTorqueCommand(0.3 * imu->sample().rate_rad_s[1] + 1e-3 * rel->sample().range_m - 0.012);
      if (k % 40 == 10) j1->CommandPulse(k, 0.015 + 0.001 * static_cast<double>((k / 40) % 5));
      if (k == 300) j2->CommandOn(k);
      if (k == 950) j2->CommandOff(k);
      set.PrepareStep(sys, k);
      for (int d = 0; d < set.size(); ++d) {
        row.assign(static_cast<std::size_t>(set.at(d).telemetry_width()), 0.0);
        set.at(d).Telemetry(row.data());
        trace.insert(trace.end(), row.begin(), row.end());
        trace.push_back(static_cast<double>(set.at(d).fault_log().size()));
      }
      trace.insert(trace.end(), sys.x().begin(), sys.x().end());
      for (std::int64_t tick : {gyro->sample().tick, accel->sample().tick, imu->sample().tick,
                                rel->sample().tick, om->sample().tick, rw1->sample().tick, j2->sample().tick})
        trace.push_back(static_cast<double>(tick));
      trace.push_back(j1->duty());
      trace.push_back(std::get<GyroState>(gyro->state().kind).triad.gm_bias[2]);
      ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
      ASSERT_TRUE(other.Advance(*other_integ, core::kTick).ok());
    }
  }

  // The spacecraft's order: devices (the continuous models' inputs) before the system.
  void Save(StateWriter& w) const {
    set.Save(w);
    sys.Save(w);
    integ->Save(w);
    other.Save(w);
    other_integ->Save(w);
    source.Save(w);
  }
  void Load(StateReader& r) {
    set.Load(r);
    sys.Load(r);
    integ->Load(r);
    other.Load(r);
    other_integ->Load(r);
    source.Load(r);
  }
};

void ExpectSameBits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(double)) != 0) {
      ADD_FAILURE() << "first difference at value " << i << ": " << fmt::format("{:a} vs {:a}", a[i], b[i]);
      return;
    }
  }
}

constexpr std::int64_t kCheckpoint = 500, kEnd = 1100;

TEST(DeviceCheckpoint, AResumedSetContinuesBitForBit) {
  World a, b;
  std::vector<double> before, ta, tb;
  a.Run(0, kCheckpoint, before);
  // What crosses the checkpoint: a pulse opened at tick 490 (25 ms plus delays), j2 held open,
  // faults active in four devices.
  ASSERT_GT(a.j1->duty(), 0.0);
  ASSERT_GT(a.j2->duty(), 0.0);
  ASSERT_EQ(a.rw2->fault_log().size(), 1u);
  StateWriter w;
  a.Save(w);
  StateReader r(w.bytes());
  b.Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
  StateWriter again;  // everything saved was loaded
  b.Save(again);
  EXPECT_EQ(again.bytes(), w.bytes());
  a.Run(kCheckpoint, kEnd, ta);
  b.Run(kCheckpoint, kEnd, tb);
  ExpectSameBits(ta, tb);
  EXPECT_LT(a.j2->Propellant(a.sys), 1e-12);  // ran dry after the checkpoint
  EXPECT_EQ(a.accel->fault_log().size(), 4u);
  StateWriter wa, wb;
  a.Save(wa);
  b.Save(wb);
  EXPECT_EQ(wa.bytes(), wb.bytes());
  EXPECT_EQ(a.source.queries(), b.source.queries());
}

// The system's Load recomputes its accelerations with the continuous models' inputs (here two open
// valves), so the devices are loaded first: then the workspace the sensors read is the saved
// system's to the bit; loaded the other way round it has the fresh, closed valves' accelerations.
TEST(DeviceCheckpoint, TheSystemIsLoadedAfterTheDevices) {
  World a, right, wrong;
  std::vector<double> before;
  a.Run(0, kCheckpoint, before);
  ASSERT_GT(a.j1->duty(), 0.0);
  StateWriter wd, ws;
  a.set.Save(wd);
  a.sys.Save(ws);
  StateReader rd(wd.bytes()), rs(ws.bytes());
  right.set.Load(rd);
  right.sys.Load(rs);
  ASSERT_TRUE(rd.ok() && rs.ok());
  StateReader rs2(ws.bytes()), rd2(wd.bytes());
  wrong.sys.Load(rs2);
  wrong.set.Load(rd2);
  ASSERT_TRUE(rd2.ok() && rs2.ok());
  const Eigen::VectorXd& udot = a.sys.workspace().udot;
  EXPECT_EQ(0, std::memcmp(udot.data(), right.sys.workspace().udot.data(), sizeof(double) * udot.size()));
  EXPECT_NE(0, std::memcmp(udot.data(), wrong.sys.workspace().udot.data(), sizeof(double) * udot.size()));
}

TEST(DeviceCheckpoint, CorruptCheckpointsFailWithTheirMessage) {
  World a;
  std::vector<double> before;
  a.Run(0, 100, before);
  StateWriter w;
  a.set.Save(w);
  {
    // Cut inside the last value: j2's sample (tick, time, duty, propellant: 32 bytes).
    World b;
    StateReader r(std::span<const std::uint8_t>(w.bytes().data(), w.size() - 3));
    b.set.Load(r);
    EXPECT_EQ(r.error(), fmt::format("truncated: 32 bytes needed at byte {}, 29 left", w.size() - 32));
  }
  {
    // A set without the star tracker: one device fewer.
    World b(false);
    StateReader r(w.bytes());
    b.set.Load(r);
    EXPECT_EQ(r.error(), "devices: 10 in the checkpoint where the spacecraft has 9");
  }
  {
    // A set whose first device is another kind and name: the part's tag differs (after the set's
    // tag, 12 bytes, and its count, 8).
    DeviceSet other;
    const dynamics::Model bus = Bus();
    AccelerometerParams ap;
    ap.config = Config("accel", "imu", 2);
    other.Add(*Accelerometer::Create(bus, ap));
    StateWriter w1;
    DeviceSet one;
    GyroParams gp;
    gp.config = Config("gyro", "imu", 1);
    one.Add(*Gyro::Create(bus, gp));
    one.Save(w1);
    StateReader r(w1.bytes());
    other.Load(r);
    EXPECT_EQ(r.error(), "at byte 20: found part 'GYRO' gyro, expected 'ACCL' accel");
  }
  {
    // The gyro given one fault fewer.
    World b(true, false);
    StateReader r(w.bytes());
    b.set.Load(r);
    EXPECT_EQ(r.error(), "device 'gyro': fault phases: 3 elements where the model has 2");
  }
  {
    // A thruster not attached to a system.
    const dynamics::Model bus = Bus();
    ThrusterParams tp;
    tp.config = Config("j1", "j1", 9);
    tp.thrust_N = 1;
    tp.isp_s = 200;
    auto j = *Thruster::Create(bus, tp);
    StateWriter wj;
    j->Save(wj);
    StateReader r(wj.bytes());
    j->Load(r);
    EXPECT_EQ(r.error(), "device 'j1': loaded before Attach");
  }
}

}  // namespace
}  // namespace fast::devices

// ---- The same state as plain data: Device::state() / set_state() ----

namespace fast::devices {
namespace {

// The system of `from` into `to` (its own checkpoint path: the devices' states are what is tested).
void CopySystems(const World& from, World& to) {
  StateWriter w;
  from.sys.Save(w);
  from.integ->Save(w);
  from.other.Save(w);
  from.other_integ->Save(w);
  StateReader r(w.bytes());
  to.sys.Load(r);
  to.integ->Load(r);
  to.other.Load(r);
  to.other_integ->Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
}

// Every kind (gyro, accelerometer, imu, star tracker, relative sensor, optical metrology, two
// wheels, two thrusters) copied one device at a time into a freshly built twin: both run on and give
// the same outputs to the bit, and the twin's checkpoint bytes are the source's.
TEST(DeviceState, ATwinGivenEachDevicesStateContinuesBitForBit) {
  World a, b;
  std::vector<double> before, ta, tb;
  a.Run(0, kCheckpoint, before);
  std::vector<std::string> kinds;
  for (int d = 0; d < a.set.size(); ++d) {
    const DeviceState s = a.set.at(d).state();
    kinds.emplace_back(KindName(s.kind));
    const core::Status st = b.set.at(d).set_state(s);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  EXPECT_EQ(kinds, (std::vector<std::string>{"gyro", "accelerometer", "imu", "star tracker",
                                             "relative sensor", "optical metrology", "reaction wheel",
                                             "reaction wheel", "thruster", "thruster"}));
  CopySystems(a, b);
  StateWriter wa, wb;
  a.set.Save(wa);
  b.set.Save(wb);
  EXPECT_EQ(wa.bytes(), wb.bytes());
  a.Run(kCheckpoint, kEnd, ta);
  b.Run(kCheckpoint, kEnd, tb);
  ExpectSameBits(ta, tb);
  EXPECT_EQ(a.accel->fault_log().size(), 4u);
  EXPECT_EQ(b.imu->accelerometer_fault_log().size(), a.imu->accelerometer_fault_log().size());
}

// The test above fails when a device's state is not copied: the twin given every state but one
// differs in its outputs or, where the device's outputs after the copy do not depend on its state
// (a relative sensor whose fault was active: the twin starts it at the copy), in its fault log.
TEST(DeviceState, ATwinMissingOneDevicesStateDiverges) {
  for (int skip = 0; skip < 10; ++skip) {
    World a, b;
    std::vector<double> before, ta, tb;
    a.Run(0, kCheckpoint, before);
    for (int d = 0; d < a.set.size(); ++d) {
      if (d != skip) {
        ASSERT_TRUE(b.set.at(d).set_state(a.set.at(d).state()).ok());
      }
    }
    CopySystems(a, b);
    a.Run(kCheckpoint, kEnd, ta);
    b.Run(kCheckpoint, kEnd, tb);
    ASSERT_EQ(ta.size(), tb.size());
    StateWriter wa, wb;
    a.set.Save(wa);
    b.set.Save(wb);
    EXPECT_TRUE(std::memcmp(ta.data(), tb.data(), sizeof(double) * ta.size()) != 0 ||
                wa.bytes() != wb.bytes())
        << "device " << skip;
  }
}

TEST(DeviceState, TheStateIsACopy) {
  World a;
  std::vector<double> before;
  a.Run(0, kCheckpoint, before);
  DeviceState s = a.gyro->state();
  const StateWriter saved = [&] {
    StateWriter w;
    a.gyro->Save(w);
    return w;
  }();
  std::get<GyroState>(s.kind).triad.gm_bias[0] += 1;
  std::get<GyroState>(s.kind).sample.tick = 12345;
  s.faults.log.clear();
  StateWriter now;
  a.gyro->Save(now);
  EXPECT_EQ(now.bytes(), saved.bytes());
  EXPECT_NE(a.gyro->sample().tick, 12345);
}

TEST(DeviceState, AStateThatDoesNotFitIsRefusedAndChangesNothing) {
  World a, fewer(true, false);
  std::vector<double> before;
  a.Run(0, kCheckpoint, before);
  StateWriter w0;
  a.set.Save(w0);
  EXPECT_EQ(a.gyro->set_state(a.st->state()).message(),
            "device 'gyro': refused a state of kind 'star tracker' (its kind is 'gyro')");
  EXPECT_EQ(a.rw1->set_state(a.j1->state()).message(),
            "device 'rw1': refused a state of kind 'thruster' (its kind is 'reaction wheel')");
  EXPECT_EQ(fewer.gyro->set_state(a.gyro->state()).message(),
            "device 'gyro': 3 fault phases where the device schedules 2");
  DeviceState bad = a.gyro->state();
  bad.faults.phase[0] = 7;
  EXPECT_EQ(a.gyro->set_state(bad).message(), "device 'gyro': fault phase 7 (expected 0, 1 or 2)");
  DeviceState imu = a.imu->state();
  std::get<ImuState>(imu.kind).accelerometer_faults.phase.push_back(0);
  EXPECT_EQ(a.imu->set_state(imu).message(), "device 'imu': 2 fault phases where the device schedules 1");
  std::vector<DeviceState> all = a.set.state();
  all.pop_back();
  EXPECT_EQ(fewer.set.set_state(all).message(), "devices: 9 states where the spacecraft has 10 devices");
  all = a.set.state();
  std::swap(all[0], all[1]);
  EXPECT_EQ(fewer.set.set_state(all).message(),
            "device 'gyro': refused a state of kind 'accelerometer' (its kind is 'gyro')");
  StateWriter w1;
  a.set.Save(w1);
  EXPECT_EQ(w1.bytes(), w0.bytes());
}

}  // namespace
}  // namespace fast::devices
