// Real-time tick quality: 1 kHz ticks paced by the wall clock for --seconds (60) with 3
// and with 5 spacecraft (global timing), and 5 with local timing (each on its own drifting SCLK).
// Reports the wake lateness p50/p99/p99.9/max over every tick and the overruns (ticks whose work ended
// after the next tick was due), and whether mlockall and SCHED_FIFO were granted.
//   bench_realtime [--json PATH] [--seconds S] [--spin-us U]   (U >= 1000: never sleep, spin only)
// Then distributed real time, as a user runs it: `fast run SCENARIO --mode realtime --processes
// --fsw-processes --duration S` for fct.yaml (3 spacecraft processes), formation5.yaml (5) and
// bench/realtime/formation8.yaml (8), on shm; and fct.yaml on three "hosts" (network namespaces
// joined by a bridge: `fast server --pps-run` and one `fast spacecraft --mode realtime
// --fsw-processes` per namespace, then `fast merge`), over DDS, when run as root. Each row has its
// run's summary.json figures: the worst wake lateness p99 and the overruns over the processes, the
// real-time factor, the head node's PPS latency p50/p99 and the ISC transport latency p99.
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
#include "network_namespace.h"

namespace {

struct ProcessRow {
  std::string scenario;
  int spacecraft = 0;
  std::string transport = "shm";
  double lateness_p99_us = -1, overruns = -1, pps_p50_us = -1, pps_p99_us = -1, isc_p99_us = -1;
  double wall_s = 0, realtime_factor = 0, load = 0;
  bool ok = false;
};

double Load1() {
  double l = -1;
  std::ifstream("/proc/loadavg") >> l;
  return l;
}

// The figures of a distributed real-time run's summary.json.
void ReadSummary(const std::filesystem::path& out, int rc, ProcessRow* row) {
  std::ifstream f(out / "summary.json");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string json = ss.str();
  row->ok = rc == 0 && !json.empty();
  fast::bench::Field(json, "lateness_p99_us", &row->lateness_p99_us);
  fast::bench::Field(json, "wall_s", &row->wall_s);
  fast::bench::Field(json, "realtime_factor", &row->realtime_factor);
  // The top-level "overruns" and "pps" come after the spacecraft list.
  const auto list_end = json.find("\"formation\":");
  if (list_end != std::string::npos) {
    const std::string tail = json.substr(list_end);
    const auto top = json.rfind("\"overruns\": ", json.find("\"spacecraft\": ["));
    if (top != std::string::npos) fast::bench::Field(json.substr(top), "overruns", &row->overruns);
    const auto pps = tail.find("\"pps\": {");
    if (pps != std::string::npos) {
      const std::string p = tail.substr(pps);
      fast::bench::Field(p, "latency_p50_us", &row->pps_p50_us);
      fast::bench::Field(p, "latency_p99_us", &row->pps_p99_us);
      fast::bench::Field(p, "isc_latency_p99_us", &row->isc_p99_us);
    }
  }
}

std::filesystem::path OutDir(const std::string& tag) {
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("bench_realtime_" + std::to_string(::getpid()) + "_" + tag);
  std::filesystem::remove_all(out);
  return out;
}

// `fast run SCENARIO --mode realtime --processes --fsw-processes` on this host (shm).
ProcessRow RunProcesses(const std::string& fast, const std::string& scenario, int n, double seconds) {
  ProcessRow row;
  row.scenario = std::filesystem::path(scenario).filename().string();
  row.spacecraft = n;
  row.load = Load1();
  const std::filesystem::path out = OutDir(row.scenario);
  const int rc =
      fast::bench::Spawn({fast, "run", scenario, "--mode", "realtime", "--processes", "--fsw-processes",
                          "--duration", fmt::format("{}", seconds), "--out", out.string()});
  ReadSummary(out, rc, &row);
  std::filesystem::remove_all(out);
  return row;
}

// The same spacecraft on `names.size()` hosts (network namespaces), over DDS: the head node and the
// first spacecraft on host 0. Not run (ok false) without root.
ProcessRow RunHosts(const std::string& fast, const std::string& scenario,
                    const std::vector<std::string>& names, double seconds) {
  ProcessRow row;
  row.scenario = std::filesystem::path(scenario).filename().string();
  row.spacecraft = static_cast<int>(names.size());
  row.transport = "dds";
  row.load = Load1();
  if (::geteuid() != 0) return row;
  fast::testing::NamespaceHosts hosts(row.spacecraft);
  if (!hosts.ok()) {
    std::cerr << "network namespaces: " << hosts.why() << '\n';
    return row;
  }
  const std::filesystem::path out = OutDir(row.scenario + "_dds");
  const std::string server = hosts.address(0) + ":7400";
  std::string script = "set -u; ip netns exec " + hosts.name(0) + " \"" + fast + "\" server --listen " +
                       server + " --pps-period-ms 0 --pps-run bench --pps-consumers " +
                       std::to_string(row.spacecraft) + " > /dev/null 2>&1 & s=$!; pids=();";
  for (std::size_t k = 0; k < names.size(); ++k)
    script += " ip netns exec " + hosts.name(static_cast<int>(k)) + " \"" + fast + "\" spacecraft " +
              scenario + " --name " + names[k] + " --server " + server +
              " --run bench --mode realtime --fsw-processes" + " --duration " + fmt::format("{}", seconds) +
              " --out " + out.string() + " > " + out.string() + "." + names[k] + ".log 2>&1 & pids+=($!);";
  script += " st=0; for p in \"${pids[@]}\"; do wait $p || st=1; done; kill $s; wait $s; exit $st";
  int rc = fast::bench::Spawn({"/bin/bash", "-c", script});
  if (rc == 0) rc = fast::bench::Spawn({fast, "merge", out.string()});
  ReadSummary(out, rc, &row);
  if (!row.ok) {
    std::cerr << "the run over dds failed; its logs: " << out.string() << ".*.log\n";
    return row;
  }
  std::filesystem::remove_all(out);
  for (const auto& n : names) std::filesystem::remove(out.string() + "." + n + ".log");
  std::filesystem::remove(out.string() + ".server.log");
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
    std::cout << fmt::format("{:>16} {:>11} {:>10} {:>13} {:>9} {:>8} {:>12} {:>12} {:>12} {:>6}\n",
                             "scenario", "spacecraft", "transport", "late p99 us", "overruns", "factor",
                             "PPS p50 us", "PPS p99 us", "ISC p99 us", "load");
    auto print = [&](const ProcessRow& r) {
      std::cout << fmt::format(
          "{:>16} {:>11} {:>10} {:>13.1f} {:>9} {:>8.3f} {:>12.1f} {:>12.1f} {:>12.1f} {:>6.2f}{}\n",
          r.scenario, r.spacecraft, r.transport, r.lateness_p99_us, r.overruns, r.realtime_factor,
          r.pps_p50_us, r.pps_p99_us, r.isc_p99_us, r.load,
          r.ok ? "" : "  (the run failed or could not run)");
      prows.push_back(r);
    };
    for (auto [file, n] : {std::pair{std::string(FAST_SCENARIOS) + "/fct.yaml", 3},
                           std::pair{std::string(FAST_SCENARIOS) + "/formation5.yaml", 5},
                           std::pair{std::string(BENCH_REALTIME_DIR) + "/formation8.yaml", 8}})
      print(RunProcesses(FAST_EXECUTABLE, file, n, seconds));
    print(RunHosts(FAST_EXECUTABLE, std::string(FAST_SCENARIOS) + "/fct.yaml", {"robot1", "robot2", "robot3"},
                   seconds));
    bool three = false, eight = false;
    for (const auto& r : prows) {
      if (r.spacecraft == 3 && r.transport == "shm") three = r.ok && r.lateness_p99_us < 300;
      if (r.spacecraft == 8) eight = r.ok && r.realtime_factor >= 0.999;
    }
    std::cout << fmt::format(
        "target: 3 spacecraft processes with flight-software processes, p99 wake lateness < 300 us: {}\n",
        three ? "met" : "MISSED");
    std::cout << fmt::format(
        "target: 8 spacecraft processes with flight-software processes hold 1.0x real time, overruns "
        "counted: {}\n",
        eight ? "met" : "MISSED");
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
          "\"transport\": \"{}\", \"timing\": \"local\", \"p99_us\": {:.2f}, \"overruns\": {}, "
          "\"realtime_factor\": {:.4f}, \"pps_latency_p50_us\": {:.2f}, \"pps_latency_p99_us\": {:.2f}, "
          "\"isc_latency_p99_us\": {:.2f}, \"seconds\": {}, \"wall_s\": {:.3f}, \"load_average\": {:.2f}, "
          "\"ok\": {}}}{}\n",
          r.scenario, r.spacecraft, r.transport, r.lateness_p99_us, r.overruns, r.realtime_factor,
          r.pps_p50_us, r.pps_p99_us, r.isc_p99_us, seconds, r.wall_s, r.load, r.ok,
          i + 1 < prows.size() ? "," : "");
    }
    f << "]\n";
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return 0;
}
