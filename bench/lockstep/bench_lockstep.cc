// Lockstep speed: real-time factor of 1, 3, 10 and 100 rigid spacecraft (IMU, star tracker,
// 12 thrusters each, 1 kHz ticks, RK4), on the machine's worker threads with the lookahead window,
// against the same run on one thread and with a barrier on every tick (window = 1 tick). Then 10
// of them with and without a 1 kHz optical-metrology pair (spacecraft 0 and 1 measuring each other
// every tick: one cluster with 1 ms sub-windows, formation.h), each with per-pair windows and with
// FormationOptions::global_window (everyone exchanging every tick), in the same run. Medians of
// --repeats runs.
//   bench_lockstep [--json PATH] [--repeats N] [--scale X]   (X scales the simulated durations)
// Across processes: the same formation split over P processes (spacecraft i in process i % P), one
// HYDRA server in this process, the processes started as `bench_lockstep --xproc-child ...` on this
// host (shm links), against the formation in one process on one thread and on every thread:
//   bench_lockstep --processes P [--spacecraft N] [--window-ms W] [--seconds S] [--repeats R] [--json PATH]
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include "common/rigid_formation.h"
#include "common/runs.h"
#include "fast/devices/relative.h"
#include "fast/hydra/server.h"
#include "fast/spacecraft/hydra_peers.h"

extern char** environ;

namespace {

using fast::core::SimTime;

struct SplitArgs {
  int processes = 3, spacecraft = 3, process = 0;
  std::int64_t window_ms = 20;
  double seconds = 20;
  std::string server;
};

// One spacecraft process: runs its share and prints "result <wall s> <windows>".
int XprocChild(const SplitArgs& a) {
  fast::spacecraft::HydraPeerOptions ho;
  ho.server = a.server;
  ho.run = "bench";
  ho.process = a.process;
  ho.processes = a.processes;
  auto link = fast::spacecraft::ConnectHydraPeers(ho);
  if (!link.ok()) {
    std::cerr << link.error().message << '\n';
    return 3;
  }
  fast::spacecraft::FormationOptions fo;
  fo.max_window = SimTime::Milliseconds(a.window_ms);
  fast::spacecraft::Formation f(fo);
  for (int i = 0; i < a.spacecraft; ++i) {
    const auto id = static_cast<std::uint32_t>(i);
    if (i % a.processes == a.process) {
      FAST_CHECK(fast::bench::AddRigidSpacecraft(f, id, fast::spacecraft::Timing::kGlobal, 1).ok(),
                 "bench spacecraft");
    } else {
      FAST_CHECK(f.AddRemote(id, fmt::format("sc{}", id), fast::bench::RigidBus()).ok(), "remote");
    }
  }
  f.SetPeerLink(std::move(link).value());
  if (auto s = f.Start(); !s.ok()) {
    std::cerr << s.message() << '\n';
    return 3;
  }
  const std::int64_t t0 = fast::spacecraft::MonotonicNs();
  if (auto s = f.RunLockstep(SimTime::FromSeconds(a.seconds)); !s.ok()) {
    std::cerr << s.message() << '\n';
    return 4;
  }
  const double wall = static_cast<double>(fast::spacecraft::MonotonicNs() - t0) * 1e-9;
  (void)f.Finish();
  std::cout << fmt::format("result {:.9f} {}\n", wall, f.exchange_stats().windows);
  return 0;
}

// The split run: the slowest process's wall time from its first window to its last, and windows.
std::pair<double, std::int64_t> RunSplit(const SplitArgs& a) {
  fast::hydra::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  auto server = fast::hydra::Server::Start(so);
  FAST_CHECK(server.ok(), "HYDRA server");
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  char dir[] = "/tmp/fast_bench_lockstep_XXXXXX";
  FAST_CHECK(mkdtemp(dir) != nullptr, "mkdtemp");
  std::vector<pid_t> pids;
  std::vector<std::string> outs;
  for (int p = 0; p < a.processes; ++p) {
    outs.push_back(fmt::format("{}/out{}", dir, p));
    std::vector<std::string> args = {self,           "--xproc-child",
                                     "--server",     (*server)->address(),
                                     "--process",    std::to_string(p),
                                     "--processes",  std::to_string(a.processes),
                                     "--spacecraft", std::to_string(a.spacecraft),
                                     "--window-ms",  std::to_string(a.window_ms),
                                     "--seconds",    fmt::format("{}", a.seconds)};
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, outs.back().c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    pid_t pid = -1;
    FAST_CHECK(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0, "posix_spawn");
    posix_spawn_file_actions_destroy(&fa);
    pids.push_back(pid);
  }
  double wall = 0;
  std::int64_t windows = 0;
  for (int p = 0; p < a.processes; ++p) {
    int status = 0;
    waitpid(pids[static_cast<std::size_t>(p)], &status, 0);
    FAST_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "a spacecraft process failed");
    std::ifstream f(outs[static_cast<std::size_t>(p)]);
    std::string word;
    double w = 0;
    std::int64_t n = 0;
    FAST_CHECK(f >> word >> w >> n && word == "result", "a spacecraft process printed no result");
    wall = std::max(wall, w);
    windows = n;
  }
  std::filesystem::remove_all(dir);
  return {wall, windows};
}

double RunOnce(int n, int threads, SimTime window, SimTime duration) {
  fast::spacecraft::FormationOptions fo;
  fo.threads = threads;
  fo.max_window = window;
  fast::spacecraft::Formation f(fo);
  for (int i = 0; i < n; ++i) {
    auto s = fast::bench::AddRigidSpacecraft(f, static_cast<std::uint32_t>(i),
                                             fast::spacecraft::Timing::kGlobal, 1);
    FAST_CHECK(s.ok(), "bench spacecraft");
  }
  FAST_CHECK(f.Start().ok(), "start");
  const std::int64_t t0 = fast::spacecraft::MonotonicNs();
  FAST_CHECK(f.RunLockstep(duration).ok(), "run");
  const double wall = static_cast<double>(fast::spacecraft::MonotonicNs() - t0) * 1e-9;
  return duration.seconds() / wall;
}

// 10 rigid spacecraft, optionally with the 1 kHz metrology pair; the real-time factor, the window
// and the exchange step.
struct PairRun {
  double rtf = 0;
  SimTime window, step;
};
PairRun RunPair(int n, int threads, bool pair, bool global, SimTime duration) {
  fast::spacecraft::FormationOptions fo;
  fo.threads = threads;
  fo.global_window = global;
  fast::spacecraft::Formation f(fo);
  for (int i = 0; i < n; ++i)
    FAST_CHECK(fast::bench::AddRigidSpacecraft(f, static_cast<std::uint32_t>(i),
                                               fast::spacecraft::Timing::kGlobal, 1)
                   .ok(),
               "bench spacecraft");
  if (pair) {
    for (std::uint32_t id = 0; id < 2; ++id) {
      fast::devices::OpticalMetrologyParams mp;
      mp.config = {"metrology", "st", 30, id, 1, {1, 0}};
      mp.target_spacecraft = 1 - id;
      mp.target_node = "st";
      mp.noise_nm = 5;
      auto m = fast::devices::OpticalMetrology::Create(fast::bench::RigidBus(), mp, f.board().For(id));
      FAST_CHECK(m.ok(), "bench metrology");
      f.at(static_cast<int>(id)).AddDevice(*m);
      f.AddCoupling(id, 1 - id, SimTime::Milliseconds(1));
    }
  }
  FAST_CHECK(f.Start().ok(), "start");
  const std::int64_t t0 = fast::spacecraft::MonotonicNs();
  FAST_CHECK(f.RunLockstep(duration).ok(), "run");
  const double wall = static_cast<double>(fast::spacecraft::MonotonicNs() - t0) * 1e-9;
  return {duration.seconds() / wall, f.window(), f.step()};
}

double LoadAverage() {
  double l = -1;
  std::ifstream("/proc/loadavg") >> l;
  return l;
}

using fast::bench::Median;

}  // namespace

int SplitMain(const SplitArgs& a, int repeats, const std::string& json) {
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const SimTime window = SimTime::Milliseconds(a.window_ms), dur = SimTime::FromSeconds(a.seconds);
  std::vector<double> split, one, all, wps;
  for (int r = 0; r < repeats; ++r) {
    const auto [wall, windows] = RunSplit(a);
    split.push_back(a.seconds / wall);
    wps.push_back(static_cast<double>(windows) / wall);
    one.push_back(RunOnce(a.spacecraft, 1, window, dur));
    all.push_back(RunOnce(a.spacecraft, threads, window, dur));
  }
  const double rtf = Median(split), rtf1 = Median(one), rtfn = Median(all), w = Median(wps);
  std::cout << fmt::format(
      "lockstep across processes: {} spacecraft, {} ms window, {} s, 1 kHz, RK4; medians of {} runs\n",
      a.spacecraft, a.window_ms, a.seconds, repeats);
  std::cout << fmt::format("{:>10} {:>11} {:>10} {:>12} {:>16} {:>18}\n", "processes", "spacecraft", "RTF",
                           "windows/s", "RTF 1 process", "RTF 1 process/1 thr");
  std::cout << fmt::format("{:>10} {:>11} {:>10.1f} {:>12.0f} {:>16.1f} {:>18.1f}\n", a.processes,
                           a.spacecraft, rtf, w, rtfn, rtf1);
  if (!json.empty()) {
    std::ofstream f(json);
    f << fmt::format(
        "[\n  {{\"spacecraft\": {}, \"realtime_factor\": {:.3f}, \"processes\": {}, \"window_ms\": {}, "
        "\"windows_per_s\": {:.1f}, \"realtime_factor_one_process\": {:.3f}, \"threads_one_process\": {}, "
        "\"realtime_factor_one_process_one_thread\": {:.3f}}}\n]\n",
        a.spacecraft, rtf, a.processes, a.window_ms, w, rtfn, threads, rtf1);
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  std::string json;
  int repeats = 3;
  double scale = 1.0;
  SplitArgs split;
  bool child = false, processes = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool more = i + 1 < argc;
    if (a == "--json" && more) {
      json = argv[++i];
    } else if (a == "--repeats" && more) {
      repeats = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--scale" && more) {
      scale = std::stod(argv[++i]);
    } else if (a == "--processes" && more) {
      processes = true;
      split.processes = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--spacecraft" && more) {
      split.spacecraft = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--window-ms" && more) {
      split.window_ms = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--seconds" && more) {
      split.seconds = std::stod(argv[++i]);
    } else if (a == "--xproc-child") {
      child = true;
    } else if (a == "--server" && more) {
      split.server = argv[++i];
    } else if (a == "--process" && more) {
      split.process = std::stoi(argv[++i]);
    } else {
      std::cerr << "usage: bench_lockstep [--json PATH] [--repeats N] [--scale X]\n"
                   "       bench_lockstep --processes P [--spacecraft N] [--window-ms W] [--seconds S] "
                   "[--repeats R] [--json PATH]\n";
      return 2;
    }
  }
  if (child) return XprocChild(split);
  if (processes) return SplitMain(split, repeats, json);
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  struct Row {
    int n;
    double rtf, rtf_one_thread, rtf_tick_barrier, us_per_sc_tick;
  };
  std::vector<Row> rows;
  std::cout << fmt::format("lockstep, {} worker threads, 1 kHz, RK4; medians of {} runs\n", threads, repeats);
  std::cout << fmt::format("{:>11} {:>10} {:>14} {:>10} {:>16} {:>10} {:>12}\n", "spacecraft", "RTF",
                           "RTF 1 thread", "speedup", "RTF tick barrier", "ratio", "us/sc-tick");
  for (int n : {1, 3, 10, 100}) {
    const double secs = scale * (n == 100 ? 5.0 : n == 10 ? 10.0 : 20.0);
    const SimTime dur = SimTime::FromSeconds(secs);
    std::vector<double> a, b, c;
    for (int r = 0; r < repeats; ++r) {
      a.push_back(RunOnce(n, threads, SimTime::Milliseconds(100), dur));
      b.push_back(RunOnce(n, 1, SimTime::Milliseconds(100), dur));
      c.push_back(RunOnce(n, threads, SimTime::Milliseconds(1), dur));
    }
    Row row{n, Median(a), Median(b), Median(c), 0};
    row.us_per_sc_tick = 1e3 / (row.rtf_one_thread * n);
    rows.push_back(row);
    std::cout << fmt::format("{:>11} {:>10.1f} {:>14.1f} {:>9.2f}x {:>16.1f} {:>9.2f}x {:>12.2f}\n", n,
                             row.rtf, row.rtf_one_thread, row.rtf / row.rtf_one_thread, row.rtf_tick_barrier,
                             row.rtf / row.rtf_tick_barrier, row.us_per_sc_tick);
  }
  const Row& big = rows.back();
  std::cout << fmt::format("target: 100 spacecraft >= 10x real time: {} ({:.1f}x)\n",
                           big.rtf >= 10 ? "met" : "MISSED", big.rtf);
  // The metrology pair: per-pair windows against the global window, interleaved in each repeat.
  struct PairRow {
    bool pair, per_pair;
    double rtf;
    SimTime window, step;
    double load;
  };
  std::vector<PairRow> pair_rows;
  const int pair_n = 10;
  const SimTime pair_dur = SimTime::FromSeconds(scale * 10.0);
  std::cout << fmt::format("\n{} spacecraft, 1 kHz optical-metrology pair (0, 1); medians of {} runs\n",
                           pair_n, repeats);
  std::cout << fmt::format("{:>8} {:>9} {:>10} {:>8} {:>10} {:>16} {:>6}\n", "pair_hz", "per_pair",
                           "window_ms", "step_ms", "RTF", "ns/sc-tick", "load");
  for (bool pair : {false, true}) {
    std::vector<double> per, glob;
    PairRun a, b;
    for (int r = 0; r < repeats; ++r) {
      a = RunPair(pair_n, threads, pair, false, pair_dur);
      b = RunPair(pair_n, threads, pair, true, pair_dur);
      per.push_back(a.rtf);
      glob.push_back(b.rtf);
    }
    const double load = LoadAverage();
    pair_rows.push_back({pair, true, Median(per), a.window, a.step, load});
    pair_rows.push_back({pair, false, Median(glob), b.window, b.step, load});
  }
  for (const PairRow& r : pair_rows)
    std::cout << fmt::format("{:>8} {:>9} {:>10} {:>8} {:>10.1f} {:>16.0f} {:>6.2f}\n", r.pair ? 1000 : 0,
                             r.per_pair ? "yes" : "no", r.window.ns / 1'000'000, r.step.ns / 1'000'000, r.rtf,
                             1e6 / (r.rtf * pair_n), r.load);
  std::cout << fmt::format("per-pair / global window with the pair: {:.2f}x\n",
                           pair_rows[2].rtf / pair_rows[3].rtf);
  if (!json.empty()) {
    std::ofstream f(json);
    f << "[\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      f << fmt::format(
          "  {{\"spacecraft\": {}, \"realtime_factor\": {:.3f}, \"threads\": {}, "
          "\"realtime_factor_one_thread\": {:.3f}, "
          "\"realtime_factor_tick_barrier\": {:.3f}, \"us_per_spacecraft_tick_one_thread\": {:.3f}}}{}\n",
          r.n, r.rtf, threads, r.rtf_one_thread, r.rtf_tick_barrier, r.us_per_sc_tick, ",");
    }
    for (std::size_t i = 0; i < pair_rows.size(); ++i) {
      const PairRow& r = pair_rows[i];
      // The ratio of this row's schedule to the other one of its pair setting, same run.
      const PairRow& other = pair_rows[i ^ 1];
      f << fmt::format(
          "  {{\"name\": \"{}\", \"spacecraft\": {}, \"pair_hz\": {}, \"per_pair\": {}, \"window_ms\": {}, "
          "\"step_ms\": {}, \"threads\": {}, \"realtime_factor\": {:.3f}, \"ns_per_spacecraft_tick\": "
          "{:.1f}, "
          "\"ratio_to_other_schedule\": {:.3f}, \"median_of\": {}, \"seconds\": {}, \"load_average\": "
          "{:.2f}}}{}\n",
          r.pair ? "metrology_pair" : "no_pair", pair_n, r.pair ? 1000 : 0, r.per_pair ? "true" : "false",
          r.window.ns / 1'000'000, r.step.ns / 1'000'000, threads, r.rtf, 1e9 / (r.rtf * pair_n * 1000),
          r.rtf / other.rtf, repeats, pair_dur.seconds(), r.load, i + 1 < pair_rows.size() ? "," : "");
    }
    f << "]\n";
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return 0;
}
