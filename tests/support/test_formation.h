// The test formations of the spacecraft layer, shared by spacecraft_test and spacecraft_xproc_test
// (test-only: uses GoogleTest's EXPECT macros).
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "fast/devices/actuators.h"
#include "fast/devices/inertial.h"
#include "fast/devices/relative.h"
#include "fast/devices/star_tracker.h"
#include "fast/spacecraft/formation.h"
#include "free_body.h"

namespace fast::spacecraft::testing {

using dynamics::Transform;
using dynamics::Vec3;

inline const dynamics::Model& Bus() {
  static const dynamics::Model m =
      devices::testing::FreeBody(100, Vec3(10, 12, 14),
                                 {{"center", Transform::Identity()},
                                  {"imu", Transform{dynamics::Mat3::Identity(), Vec3(0.3, 0.1, 0)}},
                                  {"px", Transform{dynamics::Mat3::Identity(), Vec3(0.5, 0, 0)}},
                                  {"py", Transform{dynamics::Mat3::Identity(), Vec3(0, 0.5, 0)}}});
  return m;
}

inline SpacecraftOptions Options(std::uint32_t id, Timing timing, double drift_ppm = 0) {
  SpacecraftOptions o;
  o.name = "sc" + std::to_string(id);
  o.id = id;
  o.seed = 7;
  o.timing = timing;
  o.clock.drift_ppm = drift_ppm;
  o.integrator.method = "rk4";
  return o;
}

inline std::unique_ptr<Spacecraft> Make(const SpacecraftOptions& o, Vec3 p = Vec3::Zero()) {
  auto sc = Spacecraft::Create(Bus(), o);
  EXPECT_TRUE(sc.ok()) << sc.error().message;
  dynamics::State s = dynamics::State::Zero(Bus());
  s.q.segment<3>(4) = p;
  (*sc)->system().SetState(s);
  return std::move(*sc);
}

// ---- a coupled formation: sensors, thrusters, relative sensing, messages ----

struct Wired {
  std::unique_ptr<Formation> f;
  std::vector<std::vector<std::uint64_t>> received;           // per spacecraft: (from, seq, sclk tag) hashes
  std::vector<std::shared_ptr<devices::RelativeSensor>> rel;  // per spacecraft (null if remote)
  std::vector<std::vector<double>> reads;  // per spacecraft of a Pair: its 1 kHz sensor's range, every tick
  core::Status start;
};

// A 1 kHz optical-metrology pair: spacecraft 0 and 1 sense each other every tick (a relative sensor
// each, divider 1) and their link is 1 ms each way (20 ms elsewhere), so they form one cluster with
// 1 ms sub-windows (formation.h) while the rest keep the 20 ms window.
struct Pair {
  bool global_window = false;  // FormationOptions::global_window
};

// 1 ms between spacecraft 0 and 1, `delay` between all others.
class PairLinks final : public LinkModel {
 public:
  explicit PairLinks(SimTime delay) : delay_(delay) {}
  bool Route(Message& m) override {
    m.deliver_true = m.sent_true + MinDelay(m.from, m.to);
    return true;
  }
  SimTime MinDelay(std::uint32_t from, std::uint32_t to) const override {
    return from + to == 1 ? SimTime::Milliseconds(1) : delay_;
  }

 private:
  SimTime delay_;
};

// The formation split over processes: this process runs `local` (ascending ids), the rest are
// remote placeholders; `link` joins the processes.
struct Split {
  std::vector<int> local;
  std::unique_ptr<WindowPeerLink> link;
  std::int64_t peer_timeout_ns = 10'000'000'000;
};

// Three (or n) spacecraft 10 m apart along x, each with an IMU, a star tracker, a relative sensor
// on the next one, two thrusters and a flight-software stand-in that keeps the range at 10 m and
// sends it on over a 20 ms link.
inline Wired Build(int n, int threads, Timing timing, Split* split = nullptr, const Pair* pair = nullptr) {
  Wired w;
  FormationOptions fo;
  fo.threads = threads;
  if (split) fo.peer_timeout_ns = split->peer_timeout_ns;
  if (pair) fo.global_window = pair->global_window;
  w.f = std::make_unique<Formation>(fo);
  w.received.resize(static_cast<std::size_t>(n));
  w.rel.resize(static_cast<std::size_t>(n));
  w.reads.resize(static_cast<std::size_t>(n));
  if (pair)
    w.f->SetLinks(std::make_unique<PairLinks>(SimTime::Milliseconds(20)));
  else
    w.f->SetLinks(std::make_unique<FixedDelayLinks>(SimTime::Milliseconds(20)));
  const auto local = [&](int i) {
    return !split || std::find(split->local.begin(), split->local.end(), i) != split->local.end();
  };
  for (int i = 0; i < n; ++i) {
    auto o = Options(static_cast<std::uint32_t>(i), timing, (i - 1) * 50.0);
    o.rti_divider = 10;
    o.telemetry_divider = 10;
    if (local(i))
      EXPECT_TRUE(w.f->Add(Make(o, Vec3(10.0 * i, 0.2 * i, 0))).ok());
    else
      EXPECT_TRUE(w.f->AddRemote(o.id, o.name, Bus()).ok());
  }
  for (int i = 0; i < n; ++i) {
    if (!local(i)) continue;
    Spacecraft& sc = w.f->at(i);
    const auto id = static_cast<std::uint32_t>(i);
    devices::ImuParams ip;
    ip.config = {"imu", "imu", 1, id, 7, {10, 0}};
    ip.gyro.noise.arw_deg_per_rth = 0.01;
    ip.accelerometer.noise.vrw_m_s2_per_rhz = 1e-4;
    auto imu = sc.AddDevice(*devices::Imu::Create(Bus(), ip));
    devices::StarTrackerParams sp;
    sp.config = {"st", "center", 2, id, 7, {100, 0}};
    sp.cross_boresight_noise_arcsec = 5;
    sp.about_boresight_noise_arcsec = 30;
    sc.AddDevice(*devices::StarTracker::Create(Bus(), sp));
    devices::RelativeSensorParams rp;
    rp.config = {"rel", "px", 3, id, 7, {100, 0}};
    rp.target_spacecraft = static_cast<std::uint32_t>((i + 1) % n);
    rp.target_node = "center";
    rp.range_noise_m = 0.01;
    auto rel = sc.AddDevice(*devices::RelativeSensor::Create(Bus(), rp, w.f->board().For(id)));
    w.rel[static_cast<std::size_t>(i)] = rel;
    w.f->AddCoupling(id, rp.target_spacecraft, SimTime::Milliseconds(100));
    if (pair && i < 2) {
      devices::RelativeSensorParams mp = rp;
      mp.config = {"met", "py", 4, id, 7, {1, 0}};
      mp.target_spacecraft = 1 - id;
      mp.range_noise_m = 1e-6;
      auto met = sc.AddDevice(*devices::RelativeSensor::Create(Bus(), mp, w.f->board().For(id)));
      w.f->AddCoupling(id, mp.target_spacecraft, SimTime::Milliseconds(1));
      auto& reads = w.reads[static_cast<std::size_t>(i)];
      sc.On(Phase::kSensorsWritten, [met, &reads](TickContext& c) {
        reads.push_back(met->sample().tick == c.tick ? met->sample().range_m : -1.0);
      });
    }
    std::vector<std::shared_ptr<devices::Thruster>> thr;
    for (int k = 0; k < 2; ++k) {
      devices::ThrusterParams tp;
      tp.config = {fmt::format("thr{}", k), "center", static_cast<std::uint32_t>(10 + k), id, 7, {1, 0}};
      tp.thrust_N = 2;
      tp.isp_s = 60;
      tp.direction = k == 0 ? Vec3(Vec3::UnitX()) : Vec3(-Vec3::UnitX());
      tp.propellant_kg = 3;
      tp.opening_delay_s = 0.002;
      tp.minimum_impulse_bit_N_s = 0.002;
      thr.push_back(sc.AddDevice(*devices::Thruster::Create(Bus(), tp)));
    }
    // Flight software stand-in: keep 10 m from the next spacecraft along x; tell it our range.
    sc.On(Phase::kInterrupt, [rel, thr, imu](TickContext& c) {
      const auto& s = rel->sample();
      if (s.tick < 0) return;
      const double err = s.range_m - 10.0 + 0.05 * imu->sample().rate_rad_s[2];
      const double width = std::min(0.009, std::abs(err) * 0.05);
      if (width > 0.001) thr[err > 0 ? 0 : 1]->CommandPulse(c.tick, width);
      double payload[2] = {s.range_m, static_cast<double>(c.tick)};
      c.sc.Send((c.sc.id() + 1) % 3, payload, sizeof payload);
    });
    auto& rec = w.received[static_cast<std::size_t>(i)];
    sc.On(Phase::kDeliver, [&rec](TickContext& c) {
      const Message& m = c.sc.delivering();
      double payload[2];
      std::memcpy(payload, m.data.data(), sizeof payload);
      std::uint64_t bits;
      std::memcpy(&bits, &payload[0], 8);
      rec.push_back(bits ^ (static_cast<std::uint64_t>(m.sent_sclk.ns) * 31) ^ (m.seq << 48) ^
                    static_cast<std::uint64_t>(c.tick));
    });
  }
  if (split) w.f->SetPeerLink(std::move(split->link));
  w.start = w.f->Start();
  EXPECT_TRUE(w.start.ok()) << w.start.message();
  return w;
}

// The same doubles bit for bit (memcmp, which an empty vector's null data() must not reach).
inline bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

inline void ExpectSame(const Wired& a, const Wired& b) {
  ASSERT_EQ(a.f->size(), b.f->size());
  for (int i = 0; i < a.f->size(); ++i) {
    const Telemetry& x = a.f->at(i).telemetry();
    const Telemetry& y = b.f->at(i).telemetry();
    ASSERT_EQ(x.rows(), y.rows());
    ASSERT_EQ(x.values.size(), y.values.size());
    EXPECT_TRUE(SameBits(x.values, y.values)) << i;
    for (std::size_t r = 0; r < x.rows(); ++r)
      for (int c = 0; c < 4; ++c) ASSERT_EQ(x.times[r * 5 + c], y.times[r * 5 + c]);  // wall_ns aside
    EXPECT_EQ(a.received[static_cast<std::size_t>(i)], b.received[static_cast<std::size_t>(i)]) << i;
    const auto& ra = a.reads[static_cast<std::size_t>(i)];
    const auto& rb = b.reads[static_cast<std::size_t>(i)];
    ASSERT_EQ(ra.size(), rb.size()) << i;
    EXPECT_TRUE(SameBits(ra, rb)) << i;
  }
}

}  // namespace fast::spacecraft::testing
