// The benchmark formation: n rigid spacecraft, each with an IMU (100 Hz), a star tracker
// (10 Hz) and 12 thrusters (one continuous propellant state each), and a flight-software stand-in
// at a 10 Hz RTI that fires a thruster pair on the IMU's rate. Shared by bench_lockstep and
// bench_realtime.
#pragma once

#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <string>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/star_tracker.h"
#include "fast/spacecraft/formation.h"

namespace fast::bench {

inline const dynamics::Model& RigidBus() {
  static const dynamics::Model m = [] {
    dynamics::ModelBuilder mb;
    dynamics::BodySpec b;
    b.name = "bus";
    b.mass = 500;
    b.inertia = dynamics::Vec3(300, 320, 250).asDiagonal();
    b.joint.type = "free";
    mb.AddBody(b);
    for (const auto& [name, p] :
         {std::pair{"imu", dynamics::Vec3(0.2, 0.1, 0.0)}, std::pair{"st", dynamics::Vec3(0.0, 0.0, 0.8)}}) {
      dynamics::NodeSpec s;
      s.name = name;
      s.body = "bus";
      s.T_BN.p = p;
      mb.AddNode(s);
    }
    for (int k = 0; k < 12; ++k) {
      dynamics::NodeSpec s;
      s.name = fmt::format("thr{}", k);
      s.body = "bus";
      const int axis = k / 4, corner = k % 4;
      dynamics::Vec3 p = dynamics::Vec3::Zero();
      p[axis] = (corner & 1) ? 1.0 : -1.0;
      p[(axis + 1) % 3] = (corner & 2) ? 0.8 : -0.8;
      s.T_BN.p = p;
      mb.AddNode(s);
    }
    auto r = mb.Compile();
    FAST_CHECK(r.ok(), "benchmark model");
    return std::move(r).value();
  }();
  return m;
}

inline core::Status AddRigidSpacecraft(spacecraft::Formation& f, std::uint32_t id, spacecraft::Timing timing,
                                       std::uint64_t seed) {
  spacecraft::SpacecraftOptions o;
  o.name = fmt::format("sc{}", id);
  o.id = id;
  o.seed = seed;
  o.timing = timing;
  o.clock.drift_ppm = (static_cast<double>(id % 5) - 2.0) * 20.0;
  o.rti_divider = 100;
  o.telemetry_divider = 100;
  o.integrator.method = "rk4";
  auto sc = spacecraft::Spacecraft::Create(RigidBus(), o);
  if (!sc.ok()) return sc.error();
  auto& s = **sc;
  dynamics::State st = dynamics::State::Zero(RigidBus());
  st.q.segment<3>(4) = dynamics::Vec3(20.0 * id, 0, 0);
  st.u.head<3>() = dynamics::Vec3(0.001, -0.002, 0.0015);
  s.system().SetState(st);
  devices::ImuParams ip;
  ip.config = {"imu", "imu", 1, id, seed, {10, 0}};
  ip.gyro.noise.arw_deg_per_rth = 0.005;
  ip.gyro.noise.bias_instability_deg_per_h = 0.05;
  ip.accelerometer.noise.vrw_m_s2_per_rhz = 5e-5;
  auto imu = devices::Imu::Create(RigidBus(), ip);
  if (!imu.ok()) return imu.error();
  auto imu_dev = s.AddDevice(*imu);
  devices::StarTrackerParams sp;
  sp.config = {"st", "st", 2, id, seed, {100, 0}};
  sp.cross_boresight_noise_arcsec = 3;
  sp.about_boresight_noise_arcsec = 20;
  auto st_dev = devices::StarTracker::Create(RigidBus(), sp);
  if (!st_dev.ok()) return st_dev.error();
  s.AddDevice(*st_dev);
  std::vector<std::shared_ptr<devices::Thruster>> thr;
  for (int k = 0; k < 12; ++k) {
    devices::ThrusterParams tp;
    tp.config = {fmt::format("thr{}", k),
                 fmt::format("thr{}", k),
                 static_cast<std::uint32_t>(10 + k),
                 id,
                 seed,
                 {100, 0}};
    tp.thrust_N = 1.0;
    tp.isp_s = 220;
    dynamics::Vec3 d = dynamics::Vec3::Zero();
    d[(k / 4 + 2) % 3] = (k % 2) ? 1.0 : -1.0;
    tp.direction = d;
    tp.propellant_kg = 10;
    tp.opening_delay_s = 0.004;
    tp.closing_delay_s = 0.003;
    tp.minimum_impulse_bit_N_s = 0.005;
    auto t = devices::Thruster::Create(RigidBus(), tp);
    if (!t.ok()) return t.error();
    thr.push_back(s.AddDevice(*t));
  }
  s.On(spacecraft::Phase::kInterrupt, [imu_dev, thr](spacecraft::TickContext& c) {
    const double wz = imu_dev->sample().rate_rad_s[2];
    if (std::abs(wz) > 2e-4) thr[wz > 0 ? 0 : 1]->CommandPulse(c.tick, std::min(0.05, std::abs(wz) * 50));
  });
  return f.Add(std::move(*sc));
}

}  // namespace fast::bench
