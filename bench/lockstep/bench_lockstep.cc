// Lockstep speed (issue 4): real-time factor of 1, 3, 10 and 100 rigid spacecraft (IMU, star tracker,
// 12 thrusters each, 1 kHz ticks, RK4), on the machine's worker threads with the lookahead window,
// against the same run on one thread and with a barrier on every tick (window = 1 tick). Medians of
// --repeats runs.
//   bench_lockstep [--json PATH] [--repeats N] [--scale X]   (X scales the simulated durations)
#include <algorithm>
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

#include "common/rigid_formation.h"

namespace {

using fast::core::SimTime;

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

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string json;
  int repeats = 3;
  double scale = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--scale" && i + 1 < argc) {
      scale = std::stod(argv[++i]);
    } else {
      std::cerr << "usage: bench_lockstep [--json PATH] [--repeats N] [--scale X]\n";
      return 2;
    }
  }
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
  if (!json.empty()) {
    std::ofstream f(json);
    f << "[\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      f << fmt::format(
          "  {{\"spacecraft\": {}, \"realtime_factor\": {:.3f}, \"threads\": {}, "
          "\"realtime_factor_one_thread\": {:.3f}, "
          "\"realtime_factor_tick_barrier\": {:.3f}, \"us_per_spacecraft_tick_one_thread\": {:.3f}}}{}\n",
          r.n, r.rtf, threads, r.rtf_one_thread, r.rtf_tick_barrier, r.us_per_sc_tick,
          i + 1 < rows.size() ? "," : "");
    }
    f << "]\n";
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return 0;
}
