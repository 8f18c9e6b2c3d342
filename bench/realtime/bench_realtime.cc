// Real-time tick quality: 1 kHz ticks paced by the wall clock for --seconds (60) with 3
// and with 5 spacecraft (global timing), and 5 with local timing (each on its own drifting SCLK).
// Reports the wake lateness p50/p99/p99.9/max over every tick and the overruns (ticks whose work ended
// after the next tick was due), and whether mlockall and SCHED_FIFO were granted.
//   bench_realtime [--json PATH] [--seconds S] [--spin-us U]   (U >= 1000: never sleep, spin only)
// Then distributed real time, as a user runs it: `fast run SCENARIO --mode realtime --processes
// --fsw-processes --duration S` for fct.yaml (3 spacecraft processes) and formation5.yaml (5), on
// shm, with each run's summary.json figures: the worst wake lateness p99 and the overruns over the
// processes, the head node's PPS latency p50/p99 and the ISC transport latency p99.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include "common/rigid_formation.h"
#include "common/runs.h"

namespace {

struct ProcessRow {
  std::string scenario;
  int spacecraft = 0;
  double lateness_p99_us = -1, overruns = -1, pps_p50_us = -1, pps_p99_us = -1, isc_p99_us = -1;
  double wall_s = 0, load = 0;
  bool ok = false;
};

double Load1() {
  double l = -1;
  std::ifstream("/proc/loadavg") >> l;
  return l;
}

// `fast run SCENARIO --mode realtime --processes --fsw-processes` and the figures of its summary.
ProcessRow RunProcesses(const std::string& fast, const std::string& scenario, int n, double seconds) {
  ProcessRow row;
  row.scenario = std::filesystem::path(scenario).filename().string();
  row.spacecraft = n;
  row.load = Load1();
  const std::filesystem::path out = std::filesystem::temp_directory_path() /
                                    ("bench_realtime_" + std::to_string(::getpid()) + "_" + row.scenario);
  std::filesystem::remove_all(out);
  const int rc =
      fast::bench::Spawn({fast, "run", scenario, "--mode", "realtime", "--processes", "--fsw-processes",
                          "--duration", fmt::format("{}", seconds), "--out", out.string()});
  std::ifstream f(out / "summary.json");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string json = ss.str();
  row.ok = rc == 0 && !json.empty();
  fast::bench::Field(json, "lateness_p99_us", &row.lateness_p99_us);
  fast::bench::Field(json, "wall_s", &row.wall_s);
  // The top-level "overruns" and "pps" come after the spacecraft list.
  const auto list_end = json.find("\"formation\":");
  if (list_end != std::string::npos) {
    const std::string tail = json.substr(list_end);
    const auto top = json.rfind("\"overruns\": ", json.find("\"spacecraft\": ["));
    if (top != std::string::npos) fast::bench::Field(json.substr(top), "overruns", &row.overruns);
    const auto pps = tail.find("\"pps\": {");
    if (pps != std::string::npos) {
      const std::string p = tail.substr(pps);
      fast::bench::Field(p, "latency_p50_us", &row.pps_p50_us);
      fast::bench::Field(p, "latency_p99_us", &row.pps_p99_us);
      fast::bench::Field(p, "isc_latency_p99_us", &row.isc_p99_us);
    }
  }
  std::filesystem::remove_all(out);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  using fast::core::SimTime;
  std::string json;
  double seconds = 60;
  long spin_us = 200;
  bool processes = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--spin-us" && i + 1 < argc) {
      spin_us = std::stol(argv[++i]);
    } else if (a == "--no-processes") {
      processes = false;
    } else {
      std::cerr << "usage: bench_realtime [--json PATH] [--seconds S] [--spin-us U] [--no-processes]\n";
      return 2;
    }
  }
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  struct Row {
    int n;
    fast::spacecraft::Timing timing;
    fast::spacecraft::RealtimeReport rep;
  };
  std::vector<Row> rows;
  std::cout << fmt::format(
      "real time, 1 kHz, {} s per row, {} worker threads, spin {} us before each deadline\n", seconds,
      threads, spin_us);
  std::cout << fmt::format("{:>11} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}\n", "spacecraft", "timing",
                           "p50 us", "p99 us", "p99.9 us", "max us", "overruns", "ticks");
  for (auto [n, timing] :
       {std::pair{3, fast::spacecraft::Timing::kGlobal}, std::pair{5, fast::spacecraft::Timing::kGlobal},
        std::pair{5, fast::spacecraft::Timing::kLocal}}) {
    fast::spacecraft::FormationOptions fo;
    fo.threads = threads;
    fo.spin_ns = spin_us * 1000;
    fast::spacecraft::Formation f(fo);
    for (int i = 0; i < n; ++i)
      FAST_CHECK(fast::bench::AddRigidSpacecraft(f, static_cast<std::uint32_t>(i), timing, 1).ok(), "sc");
    FAST_CHECK(f.Start().ok(), "start");
    Row row{n, timing, {}};
    FAST_CHECK(f.RunRealtime(SimTime::FromSeconds(seconds), &row.rep).ok(), "run");
    const auto& l = row.rep.lateness;
    std::cout << fmt::format("{:>11} {:>7} {:>9.1f} {:>9.1f} {:>9.1f} {:>9.1f} {:>9} {:>10}\n", n,
                             fast::spacecraft::TimingName(timing), l.p50_us, l.p99_us, l.p999_us, l.max_us,
                             row.rep.overruns, row.rep.ticks);
    rows.push_back(std::move(row));
  }
  const auto& setup = rows.front().rep.setup;
  std::cout << fmt::format("mlockall: {}, SCHED_FIFO: {}\n", setup.memory_locked ? "yes" : "no",
                           setup.fifo ? "yes" : "no");
  for (const auto& m : setup.messages) std::cout << m << '\n';
  bool met = true;
  for (const auto& r : rows) met = met && r.rep.lateness.p99_us < 200;
  std::cout << fmt::format("target: p99 < 200 us on every row: {}\n", met ? "met" : "MISSED");
  std::vector<ProcessRow> prows;
  if (processes) {
    std::cout << fmt::format(
        "\ndistributed real time: fast run --mode realtime --processes --fsw-processes, {} s, shm\n",
        seconds);
    std::cout << fmt::format("{:>16} {:>11} {:>13} {:>9} {:>12} {:>12} {:>12} {:>6}\n", "scenario",
                             "spacecraft", "late p99 us", "overruns", "PPS p50 us", "PPS p99 us",
                             "ISC p99 us", "load");
    for (auto [file, n] : {std::pair{"fct.yaml", 3}, std::pair{"formation5.yaml", 5}}) {
      ProcessRow r = RunProcesses(FAST_EXECUTABLE, std::string(FAST_SCENARIOS) + "/" + file, n, seconds);
      std::cout << fmt::format("{:>16} {:>11} {:>13.1f} {:>9} {:>12.1f} {:>12.1f} {:>12.1f} {:>6.2f}{}\n",
                               r.scenario, r.spacecraft, r.lateness_p99_us, r.overruns, r.pps_p50_us,
                               r.pps_p99_us, r.isc_p99_us, r.load, r.ok ? "" : "  (the run failed)");
      prows.push_back(r);
    }
    bool three = false;
    for (const auto& r : prows)
      if (r.spacecraft == 3) three = r.ok && r.lateness_p99_us < 300;
    std::cout << fmt::format(
        "target: 3 spacecraft processes with flight-software processes, p99 wake lateness < 300 us: {}\n",
        three ? "met" : "MISSED");
  }
  if (!json.empty()) {
    std::ofstream f(json);
    f << "[\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      const auto& l = r.rep.lateness;
      f << fmt::format(
          "  {{\"spacecraft\": {}, \"timing\": \"{}\", \"p50_us\": {:.2f}, \"p99_us\": {:.2f}, \"p999_us\": "
          "{:.2f}, "
          "\"max_us\": {:.2f}, \"overruns\": {}, \"ticks\": {}, \"seconds\": {}, \"mlockall\": {}, "
          "\"sched_fifo\": {}}}{}\n",
          r.n, fast::spacecraft::TimingName(r.timing), l.p50_us, l.p99_us, l.p999_us, l.max_us,
          r.rep.overruns, r.rep.ticks, seconds, r.rep.setup.memory_locked, r.rep.setup.fifo,
          i + 1 < rows.size() || !prows.empty() ? "," : "");
    }
    for (std::size_t i = 0; i < prows.size(); ++i) {
      const auto& r = prows[i];
      f << fmt::format(
          "  {{\"scenario\": \"{}\", \"spacecraft\": {}, \"processes\": true, \"fsw_processes\": true, "
          "\"transport\": \"shm\", \"timing\": \"local\", \"p99_us\": {:.2f}, \"overruns\": {}, "
          "\"pps_latency_p50_us\": {:.2f}, \"pps_latency_p99_us\": {:.2f}, \"isc_latency_p99_us\": {:.2f}, "
          "\"seconds\": {}, \"wall_s\": {:.3f}, \"load_average\": {:.2f}, \"ok\": {}}}{}\n",
          r.scenario, r.spacecraft, r.lateness_p99_us, r.overruns, r.pps_p50_us, r.pps_p99_us, r.isc_p99_us,
          seconds, r.wall_s, r.load, r.ok, i + 1 < prows.size() ? "," : "");
    }
    f << "]\n";
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return 0;
}
