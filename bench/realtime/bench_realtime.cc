// Real-time tick quality: 1 kHz ticks paced by the wall clock for --seconds (60) with 3
// and with 5 spacecraft (global timing), and 5 with local timing (each on its own drifting SCLK).
// Reports the wake lateness p50/p99/p99.9/max over every tick and the overruns (ticks whose work ended
// after the next tick was due), and whether mlockall and SCHED_FIFO were granted.
//   bench_realtime [--json PATH] [--seconds S] [--spin-us U]   (U >= 1000: never sleep, spin only)
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

#include "common/rigid_formation.h"

int main(int argc, char** argv) {
  using fast::core::SimTime;
  std::string json;
  double seconds = 60;
  long spin_us = 200;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--spin-us" && i + 1 < argc) {
      spin_us = std::stol(argv[++i]);
    } else {
      std::cerr << "usage: bench_realtime [--json PATH] [--seconds S] [--spin-us U]\n";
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
