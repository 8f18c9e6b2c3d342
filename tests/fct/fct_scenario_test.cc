// The FCT scenarios through the run layer (fast::run::Run), with the formation flight software
// (fsw/apps/fct_formation) hosted as threads: the targets for scenarios/fct.yaml and
// scenarios/fct-degraded.yaml, and the clock-offset test (clock_offset.yaml).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fast/run/run.h"

namespace {

namespace fs = std::filesystem;
using fast::run::RunSummary;

// Issue 7's targets and the bands stated for the flight software (README, "FCT formation flight
// software"). The scenario runs stop at 760 s, after both manoeuvres ([200, 400) s, [500, 700) s)
// and 60 s of hold: the 30 minutes belong to the benchmark (scripts/bench scenarios).
// The bounds below are about twice the figures measured (printed as [measured]; 760 s runs on this
// VM, 2026-12-20): fct.yaml rms 0.5 mm, max 1.5 mm, clock-offset estimates within 107 us, manoeuvre
// starts 75 us apart, 74-92 g of air per robot, at most 14.5 g from one thruster, radius 2.001 m;
// fct-degraded.yaml rms 0.7 mm, max 1.7 mm, 111 us, 100 us. A figure that should not be zero (an
// estimate error, a spread of starts) is bounded below too, so a figure never computed fails.
constexpr double kDuration = 760;         // s
constexpr double kRmsTarget = 0.05;       // m, formation error RMS after settling (the requirement)
constexpr double kWall = 6.095;           // m, the room's radius
constexpr double kPropellantMin = 0.037;  // kg per robot over the run (measured 74-92 g)
constexpr double kPropellantMax = 0.19;   // kg per robot (5.9 kg on board)
constexpr double kThrusterMax = 0.03;     // kg from any one thruster's 0.367 kg tank (measured 14.5 g)
constexpr double kRadiusMax = 2.1;        // m: the farthest slot is 2 m from the centre

fs::path Dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fct_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

RunSummary RunScenario(const std::string& file, const fs::path& out, double duration_s = 0) {
  auto spec = fast::scenario::LoadScenario(file);
  EXPECT_TRUE(spec.ok()) << (spec.ok() ? "" : spec.error().message);
  if (!spec.ok()) return {};
  fast::run::RunOptions o;
  o.out_dir = out;
  o.threads = 1;  // one worker: the fastest for three robots on 3 ms windows (README figures)
  if (duration_s > 0) o.duration_s = duration_s;
  auto r = fast::run::Run(*spec, o);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  if (!r.ok()) return {};
  return *r;
}

void Print(const char* what, const RunSummary& s) {
  std::printf("[measured] %s: %.0f s in %.1f s (%.0fx); formation rms %.4f max %.4f final %.4f m\n", what,
              s.duration_s, s.wall_s, s.realtime_factor, s.formation_rms_error_m, s.formation_max_error_m,
              s.formation_final_error_m);
  if (s.offset_estimates > 0)
    std::printf("[measured]   clock-offset estimates: worst error %.1f us over %lld rows\n",
                s.max_offset_estimate_error_s * 1e6, static_cast<long long>(s.offset_estimates));
  if (s.synchronised_events > 0)
    std::printf("[measured]   manoeuvre starts: spread %.1f us in true time (%lld manoeuvres)\n",
                s.event_skew_s * 1e6, static_cast<long long>(s.synchronised_events));
  for (const auto& sc : s.spacecraft)
    std::printf("[measured]   %s: propellant %.4f kg, max radius %.3f m, missed interrupts %lld\n",
                sc.name.c_str(), sc.propellant_used_kg, sc.max_radius_m,
                static_cast<long long>(sc.fsw_missed_interrupts));
}

// A column of a telemetry CSV by name.
struct Csv {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  int Col(const std::string& n) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == n) return static_cast<int>(i);
    return -1;
  }
};

Csv ReadCsv(const fs::path& p) {
  Csv c;
  std::ifstream f(p);
  std::string line;
  if (!std::getline(f, line)) return c;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.names.push_back(cell.substr(0, cell.find(' ')));
  }
  while (std::getline(f, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell.empty() ? 0 : std::stod(cell));
    c.rows.push_back(std::move(row));
  }
  return c;
}

void CheckThrusters(const fs::path& out);

void CheckRobots(const RunSummary& s) {
  ASSERT_EQ(s.spacecraft.size(), 3u);
  for (const auto& sc : s.spacecraft) {
    EXPECT_TRUE(sc.fsw) << sc.name;
    EXPECT_EQ(sc.fsw_missed_interrupts, 0) << sc.name;
    EXPECT_LT(sc.max_radius_m, kWall) << sc.name;
    EXPECT_LT(sc.max_radius_m, kRadiusMax) << sc.name;
    EXPECT_FALSE(sc.reached_wall) << sc.name;
    EXPECT_GT(sc.propellant_used_kg, kPropellantMin) << sc.name;
    EXPECT_LT(sc.propellant_used_kg, kPropellantMax) << sc.name;
  }
}

TEST(FctScenario, FormationHoldsToAMillimetreRmsAndTheClocksAgree) {
  const fs::path out = Dir("fct");
  const RunSummary s = RunScenario(FCT_SCENARIOS "/fct.yaml", out, kDuration);
  Print("fct.yaml", s);
  ASSERT_TRUE(s.formation);
  EXPECT_EQ(s.settling_s, 120);
  EXPECT_LT(s.formation_rms_error_m, kRmsTarget);
  EXPECT_LT(s.formation_rms_error_m, 1e-3);
  EXPECT_LT(s.formation_max_error_m, 3e-3);
  EXPECT_GT(s.formation_max_error_m, s.formation_rms_error_m);
  // 10 Hz samples from settling (120 s) to the end.
  EXPECT_GE(s.formation_samples, static_cast<std::int64_t>((kDuration - 120) * 10) - 1);
  CheckRobots(s);
  CheckThrusters(out);
  // Both manoeuvres started on all three robots, at one true time (clocks apart by ms, so not at
  // exactly one).
  EXPECT_EQ(s.synchronised_events, 2);
  EXPECT_GT(s.event_skew_s, 5e-6);
  EXPECT_LT(s.event_skew_s, 150e-6);
  EXPECT_GT(s.max_offset_estimate_error_s, 10e-6);
  EXPECT_LT(s.max_offset_estimate_error_s, 220e-6);
}

TEST(FctScenario, DegradedFormationHoldsAndClocksStaySynchronised) {
  const fs::path out = Dir("degraded");
  const RunSummary s = RunScenario(FCT_SCENARIOS "/fct-degraded.yaml", out, kDuration);
  Print("fct-degraded.yaml", s);
  ASSERT_TRUE(s.formation);
  EXPECT_LT(s.formation_rms_error_m, kRmsTarget);
  EXPECT_LT(s.formation_rms_error_m, 1.5e-3);
  EXPECT_LT(s.formation_max_error_m, 3.5e-3);
  EXPECT_GT(s.formation_max_error_m, s.formation_rms_error_m);
  CheckRobots(s);
  CheckThrusters(out);
  EXPECT_GT(s.isc_dropped, 0);
  EXPECT_GT(s.offset_estimates, 0);
  EXPECT_GT(s.max_offset_estimate_error_s, 10e-6);
  EXPECT_LT(s.max_offset_estimate_error_s, 230e-6);
  EXPECT_EQ(s.synchronised_events, 2);
  EXPECT_GT(s.event_skew_s, 5e-6);
  EXPECT_LT(s.event_skew_s, 200e-6);
  // The delay bursts (+100 ms each way) reached the clock sync: the leader measured round trips of
  // over 200 ms (telemetry fsw.status.sync_rtt_ns), and the estimates above still held.
  const Csv leader = ReadCsv(out / "telemetry" / "robot1.csv");
  const int rtt = leader.Col("fsw.status.sync_rtt_ns");
  ASSERT_GE(rtt, 0);
  double worst_rtt = 0;
  for (const auto& row : leader.rows) worst_rtt = std::max(worst_rtt, row[static_cast<std::size_t>(rtt)]);
  EXPECT_GT(worst_rtt, 200e6);
}

// No thruster near empty: each robot's t01..t16 tanks at the end of the run.
void CheckThrusters(const fs::path& out) {
  for (const char* n : {"robot1", "robot2", "robot3"}) {
    const Csv t = ReadCsv(out / "telemetry" / (std::string(n) + ".csv"));
    ASSERT_FALSE(t.rows.empty()) << n;
    double worst = 0;
    for (int k = 1; k <= 16; ++k) {
      char col[32];
      std::snprintf(col, sizeof col, "t%02d.propellant_kg", k);
      const int c = t.Col(col);
      ASSERT_GE(c, 0) << col;
      worst = std::max(worst, 0.367 - t.rows.back()[static_cast<std::size_t>(c)]);
    }
    EXPECT_LT(worst, kThrusterMax) << n;
    std::printf("[measured]   %s: most used thruster %.1f g\n", n, worst * 1e3);
  }
}

TEST(FctClockOffset, LeaderEstimateWithin100usOfTheTruthAtEverySyncAfterTheFirst) {
  const fs::path out = Dir("clock");
  const RunSummary s = RunScenario(FCT_TESTDATA "/clock_offset.yaml", out);
  Print("clock_offset.yaml", s);
  // The run layer's figure: every valid estimate (both robots' status blocks) against the clocks.
  ASSERT_GT(s.offset_estimates, 0);
  // Measured 46.2 us.
  EXPECT_GT(s.max_offset_estimate_error_s, 5e-6);
  EXPECT_LT(s.max_offset_estimate_error_s, 100e-6);
  // Our own reading of the leader's telemetry: robot2's clock is 10 ms ahead (no drift, no jitter),
  // so the truth is 10 ms exactly. Round-trip bursts at 0, 5 and 10 s and every 20 s; the estimate
  // is valid once its standard error is small: after the 10 s burst, before the first 20 s sync.
  const Csv t = ReadCsv(out / "telemetry" / "robot1.csv");
  const int tn = t.Col("true_ns"), off = t.Col("fsw.status.clock_offset_1"),
            valid = t.Col("fsw.status.clock_valid");
  ASSERT_GE(tn, 0);
  ASSERT_GE(off, 0);
  ASSERT_GE(valid, 0);
  double worst = 0, first_valid = -1;
  int checked = 0;
  for (const auto& r : t.rows) {
    if (!(static_cast<unsigned>(r[static_cast<std::size_t>(valid)]) & 2u)) {
      EXPECT_LT(r[static_cast<std::size_t>(tn)] * 1e-9, 12.5) << "valid before the 20 s sync";
      continue;
    }
    if (first_valid < 0) first_valid = r[static_cast<std::size_t>(tn)] * 1e-9;
    worst = std::max(worst, std::abs(r[static_cast<std::size_t>(off)] - 10e6));
    ++checked;
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GE(first_valid, 5.0);
  EXPECT_LT(worst, 100e3) << "ns";  // measured 46.1 us
  EXPECT_GT(worst, 5e3) << "ns";
  std::printf(
      "[measured] leader's estimate of robot2's 10 ms offset: valid from %.2f s, worst error %.1f us over %d "
      "rows\n",
      first_valid, worst * 1e-3, checked);
}

TEST(FctDesaturation, WheelMomentumIsDumpedWithThePlatformLevelAndTheRobotOnItsSlot) {
  const fs::path out = Dir("desat");
  const RunSummary s = RunScenario(FCT_TESTDATA "/desat.yaml", out);
  Print("desat.yaml", s);
  const Csv t = ReadCsv(out / "telemetry" / "robot1.csv");
  const int wx = t.Col("rw_x.speed_rad_s"), wz = t.Col("rw_z.speed_rad_s"), x = t.Col("q0"), y = t.Col("q1");
  const int roll = t.Col("q4"), pitch = t.Col("q5"), yaw = t.Col("q6");
  ASSERT_TRUE(wx >= 0 && wz >= 0 && x >= 0 && y >= 0 && roll >= 0 && pitch >= 0 && yaw >= 0);
  ASSERT_FALSE(t.rows.empty());
  double tilt = 0, off = 0;
  for (const auto& r : t.rows) {
    auto v = [&](int c) { return r[static_cast<std::size_t>(c)]; };
    tilt = std::max({tilt, std::abs(v(roll)), std::abs(v(pitch)), std::abs(v(yaw))});
    off = std::max(off, std::hypot(v(x) - 1, v(y)));
  }
  const auto& last = t.rows.back();
  EXPECT_LT(std::abs(last[static_cast<std::size_t>(wx)]), 110);
  EXPECT_LT(std::abs(last[static_cast<std::size_t>(wz)]), 110);
  EXPECT_LT(tilt, 2e-3) << "rad";
  EXPECT_LT(off, 1.5e-3) << "m";  // measured 0.69 mm
  ASSERT_EQ(s.spacecraft.size(), 1u);
  EXPECT_LT(s.spacecraft[0].propellant_used_kg, 0.1);
  std::printf(
      "[measured] desaturation: wheels %.1f and %.1f rad/s at 200 s (from -380 and 400), attitude within "
      "%.2f mrad, "
      "position within %.2f mm, %.1f g of air\n",
      last[static_cast<std::size_t>(wx)], last[static_cast<std::size_t>(wz)], tilt * 1e3, off * 1e3,
      s.spacecraft[0].propellant_used_kg * 1e3);
}

TEST(FctSafeMode, ARobotPastFiveMetresStopsThereInSafeMode) {
  const fs::path out = Dir("wall");
  const RunSummary s = RunScenario(FCT_TESTDATA "/wall.yaml", out);
  ASSERT_EQ(s.spacecraft.size(), 1u);
  const Csv t = ReadCsv(out / "telemetry" / "robot1.csv");
  const int mode = t.Col("fsw.status.mode"), x = t.Col("q0"), y = t.Col("q1"), tn = t.Col("true_ns");
  ASSERT_TRUE(mode >= 0 && x >= 0 && y >= 0 && tn >= 0);
  ASSERT_FALSE(t.rows.empty());
  double safe_at = -1;
  for (const auto& r : t.rows) {
    const bool safe = r[static_cast<std::size_t>(mode)] == 3;
    if (safe && safe_at < 0) safe_at = r[static_cast<std::size_t>(tn)] * 1e-9;
    if (safe_at >= 0) {
      EXPECT_TRUE(safe) << "safe mode is kept";
    }
  }
  const auto& last = t.rows.back();
  const double r_end = std::hypot(last[static_cast<std::size_t>(x)], last[static_cast<std::size_t>(y)]);
  EXPECT_GT(safe_at, 0);
  EXPECT_LT(s.spacecraft[0].max_radius_m, 5.05);
  EXPECT_GT(s.spacecraft[0].max_radius_m, 5.0);
  EXPECT_FALSE(s.spacecraft[0].reached_wall);
  std::printf("[measured] safe mode from %.1f s; farthest %.4f m, at the end %.4f m from the centre\n",
              safe_at, s.spacecraft[0].max_radius_m, r_end);
}

}  // namespace
