// The five-spacecraft TPF-I formation: scenarios/formation5.yaml run by fast::run::Run
// with its flight software (fsw/apps/tpf_formation, threads of the test process).
//  - With optical metrology (path along the beam + the beam tracker's bearing) the formation error
//    after the scenario's settling time (300 s) is under 1 cm RMS, and under 1 cm at every sample
//    (the published +-1 cm), every collector navigating on metrology.
//  - The same formation with coarse relative sensing only (tests/formation5/formation5_coarse.yaml:
//    metrology and beam tracker disabled, the S-band acquisition sensor left) is clearly worse:
//    over 1 cm RMS and more than 10 times the metrology run's error.
//  - The flight software's formation plan is the simulator's reference (the scored one).
//  - Its command line is strict (unknown options and malformed values return 2).
// The runs are shortened to kDuration (the hold, settling and the first 300 s of the rotation),
// so the test takes about two minutes on two cores.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "fast/run/run.h"
#include "fast/scenario/scenario.h"

extern "C" {
#include "tf_gnc.h"
#include "tpf_formation.h"
}

namespace fast {
namespace {

namespace fs = std::filesystem;

constexpr double kDuration = 900;  // s: settling to 300 s, hold to 600 s, rotation from 600 s

fs::path Dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("fast_formation5_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

scenario::FormationSpec Load(const std::string& path) {
  auto s = scenario::LoadScenario(path);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? *s : scenario::FormationSpec{};
}

run::RunSummary RunIt(const scenario::FormationSpec& spec, const fs::path& out) {
  run::RunOptions o;
  o.out_dir = out;
  o.duration_s = kDuration;
  o.threads = 2;
  auto r = run::Run(spec, o);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? *r : run::RunSummary{};
}

// The last row's value of `column` in a telemetry CSV.
double LastValue(const fs::path& csv, const std::string& column) {
  std::ifstream f(csv);
  std::string header, line, last;
  std::getline(f, header);
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  auto split = [](const std::string& s) {
    std::vector<std::string> v;
    std::stringstream ss(s);
    std::string x;
    while (std::getline(ss, x, ',')) v.push_back(x);
    return v;
  };
  const auto h = split(header), v = split(last);
  for (std::size_t i = 0; i < h.size() && i < v.size(); ++i)
    if (h[i] == column) return std::stod(v[i]);
  ADD_FAILURE() << csv << ": no column " << column;
  return -1;
}

TEST(Formation5, MetrologyHoldsTheFormationUnderOneCentimetreAndCoarseSensingDoesNot) {
  const auto fine = Load(FAST_SOURCE_DIR "/scenarios/formation5.yaml");
  const auto coarse = Load(FORMATION5_DIR "/formation5_coarse.yaml");
  ASSERT_EQ(fine.spacecraft.size(), 5u);
  ASSERT_EQ(coarse.spacecraft.size(), 5u);
  // The variant is the scenario but for its relative sensors.
  EXPECT_EQ(fine.formation, coarse.formation);
  EXPECT_EQ(fine.isc, coarse.isc);
  EXPECT_EQ(fine.timing, coarse.timing);
  EXPECT_EQ(fine.seed, coarse.seed);
  for (std::size_t i = 0; i < fine.spacecraft.size(); ++i) {
    EXPECT_EQ(fine.spacecraft[i].initial, coarse.spacecraft[i].initial) << i;
    EXPECT_EQ(fine.spacecraft[i].clock, coarse.spacecraft[i].clock) << i;
    EXPECT_EQ(fine.spacecraft[i].fsw.program, coarse.spacecraft[i].fsw.program) << i;
    for (const char* d : {"metrology", "beam_tracker"}) {
      const auto* m = coarse.spacecraft[i].FindDevice(d);
      if (m != nullptr) {
        EXPECT_FALSE(m->enabled) << coarse.spacecraft[i].name << " " << d;
      }
    }
  }

  const fs::path a = Dir("metrology"), b = Dir("coarse");
  const run::RunSummary rf = RunIt(fine, a);
  const run::RunSummary rc = RunIt(coarse, b);
  ASSERT_TRUE(rf.formation);
  ASSERT_TRUE(rc.formation);
  EXPECT_EQ(rf.settling_s, 300);
  // 10 Hz formation samples from 300 s to the end.
  EXPECT_GE(rf.formation_samples, static_cast<std::int64_t>((kDuration - 300) * 10) - 1);
  std::printf(
      "formation5 (%.0f s): metrology rms %.3f mm, max %.3f mm, final %.3f mm (%.1fx real time); "
      "coarse only rms %.1f mm, max %.1f mm (%.1fx real time)\n",
      kDuration, rf.formation_rms_error_m * 1e3, rf.formation_max_error_m * 1e3,
      rf.formation_final_error_m * 1e3, rf.realtime_factor, rc.formation_rms_error_m * 1e3,
      rc.formation_max_error_m * 1e3, rc.realtime_factor);
  // About twice the figures measured (900 s, 2026-12-20): metrology rms 0.171 mm, max 0.320 mm;
  // coarse sensing alone rms 77.2 mm, max 153.6 mm (the requirement: under 1 cm with metrology).
  EXPECT_LT(rf.formation_rms_error_m, 0.35e-3);
  EXPECT_LT(rf.formation_max_error_m, 0.65e-3);
  EXPECT_GT(rf.formation_max_error_m, rf.formation_rms_error_m);
  EXPECT_GT(rc.formation_rms_error_m, 0.01);
  EXPECT_LT(rc.formation_rms_error_m, 0.155);
  EXPECT_GT(rc.formation_rms_error_m, 10 * rf.formation_rms_error_m);
  for (const auto& s : rf.spacecraft) {
    EXPECT_TRUE(s.fsw) << s.name;
    EXPECT_EQ(s.fsw_missed_interrupts, 0) << s.name;
  }
  // Every collector ends on fine navigation (mode 2), on the coarse sensor (mode 1) without it;
  // the combiner is the leader (mode 3).
  for (int k = 1; k <= 4; ++k) {
    const std::string csv = "telemetry/collector" + std::to_string(k) + ".csv";
    EXPECT_EQ(LastValue(a / csv, "fsw.status.mode"), 2) << csv;
    EXPECT_EQ(LastValue(b / csv, "fsw.status.mode"), 1) << csv;
    EXPECT_EQ(LastValue(a / csv, "fsw.status.clock_valid"), 1) << csv;
  }
  EXPECT_EQ(LastValue(a / "telemetry/combiner.csv", "fsw.status.mode"), 3);
  fs::remove_all(a);
  fs::remove_all(b);
}

// Relative sensors ask the board for the combiner at their integrator time, so a collector whose
// clock runs fast (its ticks ahead of true time) loses no sample: with collector1 at +20 ppm and
// collector3 at -20 ppm, every one of the 21 relative samples a second (metrology, beam tracker,
// acquisition sensor) of every collector is served over the whole 2400 s, none older than one
// lockstep window (42 ms) and a tick. (Asked at the tick count, +20 ppm lost them all from about
// 2100 s on.)
TEST(Formation5, FastAndSlowCollectorClocksLoseNoRelativeSampleOverTheWholeRun) {
  auto spec = Load(FAST_SOURCE_DIR "/scenarios/formation5.yaml");
  ASSERT_EQ(spec.spacecraft.size(), 5u);
  spec.spacecraft[1].clock.drift_ppm = 20;
  spec.spacecraft[3].clock.drift_ppm = -20;
  const fs::path out = Dir("drift20");
  run::RunOptions o;
  o.out_dir = out;
  o.threads = 2;
  auto r = run::Run(spec, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->duration_s, 2400);
  for (int k = 1; k <= 4; ++k) {
    const run::SpacecraftSummary& s = r->spacecraft[static_cast<std::size_t>(k)];
    EXPECT_GE(s.relative_queries, 2400 * 21) << s.name;
    EXPECT_EQ(s.relative_lost, 0) << s.name;
    EXPECT_GT(s.relative_age_max_ms, 0) << s.name;
    EXPECT_LE(s.relative_age_max_ms, 43.0) << s.name;
  }
  EXPECT_EQ(r->spacecraft[0].relative_queries, 0);  // the combiner senses no one
  std::printf(
      "formation5 at +-20 ppm (2400 s): rms %.3f mm; collector1 %lld relative samples, %lld lost, age max "
      "%.1f ms\n",
      r->formation_rms_error_m * 1e3, static_cast<long long>(r->spacecraft[1].relative_queries),
      static_cast<long long>(r->spacecraft[1].relative_lost), r->spacecraft[1].relative_age_max_ms);
  EXPECT_LT(r->formation_rms_error_m, 1.05e-3);  // measured 0.521 mm
  fs::remove_all(out);
}

TEST(Formation5, FlightSoftwarePlanIsTheScoredReference) {
  auto spec = Load(FAST_SOURCE_DIR "/scenarios/formation5.yaml");
  // Add a reconfiguration after the rotation, so both kinds of manoeuvre are compared.
  scenario::ManoeuvreSpec r;
  r.kind = scenario::ManoeuvreSpec::Kind::kReconfigure;
  r.at_s = 2000;
  r.duration_s = 300;
  r.slots = {{0, 0, 0}, {40, 12, 1}, {-45, 8, 0}, {-50, -15, -1}, {35, -9, 0}};
  spec.formation.manoeuvres.push_back(r);
  const auto& f = spec.formation;
  tf_plan p{};
  p.count = static_cast<int>(spec.spacecraft.size());
  p.leader = f.leader;
  for (int i = 0; i < p.count; ++i)
    for (int j = 0; j < 3; ++j) p.slots[i][j] = f.slots[static_cast<std::size_t>(i)][j];
  for (const auto& m : f.manoeuvres) {
    tf_manoeuvre& x = p.man[p.nman++];
    x.kind = m.kind == scenario::ManoeuvreSpec::Kind::kRotate ? 0 : 1;
    x.at_s = m.at_s;
    x.duration_s = m.duration_s;
    x.angle_rad = m.angle_deg * TF_PI / 180;
    for (std::size_t i = 0; i < m.slots.size(); ++i)
      for (int j = 0; j < 3; ++j) x.slots[i][j] = m.slots[i][j];
  }
  double worst = 0;
  for (double t = 0; t <= 2500; t += 0.7) {
    const auto ref = f.Reference(t);
    for (int i = 0; i < p.count; ++i) {
      double rel[3], theta;
      tf_plan_relative(&p, i, t, rel, &theta);
      for (int j = 0; j < 3; ++j)
        worst = std::max(worst, std::abs(rel[j] - (ref[static_cast<std::size_t>(i)][j] -
                                                   ref[static_cast<std::size_t>(f.leader)][j])));
    }
  }
  EXPECT_LT(worst, 1e-9);
}

int Main(std::vector<std::string> args) {
  std::vector<char*> argv;
  static char name[] = "tpf_formation";
  argv.push_back(name);
  for (auto& a : args) argv.push_back(a.data());
  return tpf_formation_main(static_cast<int>(argv.size()), argv.data());
}

TEST(Formation5, CommandLineIsStrict) {
  const std::vector<std::string> base = {
      "--block", "/fast.none.x.rmem", "--interface", "tpf",      "--id", "1",        "--count",
      "2",       "--rti-hz",          "10",          "--leader", "0",    "--centre", "0,0,0",
      "--slot",  "0:0,0,0",           "--slot",      "1:60,10,0"};
  auto with = [&](std::vector<std::string> extra) {
    auto a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  EXPECT_EQ(Main(with({"--bogus", "1"})), 2);
  EXPECT_EQ(Main(with({"--pos_bw"})), 2);                              // missing value
  EXPECT_EQ(Main(with({"--pos_bw", "0.03x"})), 2);                     // malformed
  EXPECT_EQ(Main(with({"--port_m", "1,2"})), 2);                       // 3 numbers expected
  EXPECT_EQ(Main(with({"--manoeuvre", "spin:1:2:3"})), 2);             // unknown kind
  EXPECT_EQ(Main(with({"--manoeuvre", "reconfigure:1:2:0,0,0"})), 2);  // one slot per spacecraft
  EXPECT_EQ(Main({"--block", "x", "--interface", "fct_robot"}), 2);    // not this vehicle's map
  // Well formed: it gets as far as opening the block, which does not exist (1).
  EXPECT_EQ(Main(with({"--pos_bw", "0.03", "--manoeuvre", "rotate:600:1200:30", "--rate", "sync:2"})), 1);
}

}  // namespace
}  // namespace fast
