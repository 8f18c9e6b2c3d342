// Flight-software interrupt round trip: the simulator publishes the gyro block, sets the
// SCLK register and raises the RTI; the flight software (fsw/apps/rate_damping, the real program)
// wakes, reads the gyro under its sequence lock, writes the wheel commands and acknowledges; the
// simulator's wait for that acknowledgement ends the round trip. One row per way of waiting:
//   blocking         FSW process, both sides sleep on futexes
//   busy             FSW process, both sides busy-poll (rate_damping --spin, WaitMode::kSpin)
//   blocking-thread  the same program as a thread of the simulator process (the embedded default)
//   busy-thread
//   blocking-ppc     the same program from the PowerPC build (fsw-ppc) under qemu-ppc, as `fast run`
//                    starts it for `fsw: {arch: ppc}`: futexes across the emulator
//   busy-ppc         the same, both sides busy-polling
//                    (the -ppc rows are left out, with a note, when the build has no PowerPC FSW)
//
//   bench_fsw [--json PATH] [--roundtrips N]
//
// The simulator side runs on CPU 0, the flight software on CPU 1 (this is a 2-vCPU VM; waking a
// sleeping vCPU is most of the blocking figure).
#include <fmt/format.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/rmem/memory.h"
#include "fsw_app.h"

namespace rm = fast::rmem;

namespace {

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void Pin(pid_t pid, int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  sched_setaffinity(pid, sizeof set, &set);
}

struct Row {
  std::string wait;
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  int roundtrips = 0, timeouts = 0;
  std::string error;
};

double Pct(std::vector<std::int64_t>& v, double q) {
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return static_cast<double>(v[k]) / 1000.0;
}

bool PpcAvailable() {
  return FAST_FSW_PPC_BUILT && ::access(FAST_FSW_PPC_PROGRAM, X_OK) == 0 &&
         std::string(FAST_QEMU_PPC).size() && ::access(FAST_QEMU_PPC, X_OK) == 0;
}

Row Measure(const rm::Layout& layout, const std::string& label, rm::FswMode mode, bool spin, int roundtrips,
            bool ppc = false) {
  Row row;
  row.wait = label;
  const std::string name = fmt::format("/fast.bench{}.{}.rmem", getpid(), label);
  auto mem = rm::ReflectiveMemory::Create(layout, name);
  if (!mem.ok()) {
    row.error = mem.error().message;
    return row;
  }
  rm::ReflectiveMemory& m = **mem;
  m.SetRunState(rm::RunState::kRunning);
  rm::FswLaunch launch;
  launch.name = "rate_damping";
  launch.mode = mode;
  launch.entry = &rate_damping_main;
  launch.program = FSW_RATE_DAMPING;
  launch.args = {"--block", name, "--interface", "test_rig", "--gain", "20"};
  if (spin) launch.args.push_back("--spin");
  if (ppc) {  // QEMU -cpu 750 fsw-ppc rate_damping ARGS... (src/fast/run/fsw_hosting.h, FswPpcCommand)
    launch.args.insert(launch.args.begin(), {"-cpu", "750", FAST_FSW_PPC_PROGRAM, "rate_damping"});
    launch.program = FAST_QEMU_PPC;
  }
  Pin(0, 1);  // a thread inherits this: the FSW thread runs on CPU 1, the simulator then moves to 0
  auto fsw = rm::FswInstance::Start(launch);
  Pin(0, 0);
  if (!fsw.ok()) {
    row.error = fsw.error().message;
    return row;
  }
  if (mode == rm::FswMode::kProcess) Pin((*fsw)->pid(), 1);
  const rm::Block& gyro = *layout.Find("gyro");
  std::vector<std::uint8_t> img(gyro.size, 0);
  const rm::WaitMode wait = spin ? rm::WaitMode::kSpin : rm::WaitMode::kBlocking;
  std::vector<std::int64_t> ns;
  ns.reserve(static_cast<std::size_t>(roundtrips));
  const int warmup = 200;
  for (int i = 0; i < roundtrips + warmup; ++i) {
    rm::EncodeField(img.data(), *gyro.Find("rate_x"), 1e-3 * i);
    const std::int64_t t0 = NowNs();
    m.Write(gyro, img.data());
    m.SetSclk(1'000'000LL * i, i);
    const std::uint32_t irq = m.RaiseInterrupt();
    const bool ok = m.WaitAck(irq, i == 0 ? 10'000'000'000 : 1'000'000'000, wait);
    const std::int64_t t1 = NowNs();
    if (!ok) ++row.timeouts;
    if (i >= warmup) ns.push_back(t1 - t0);
  }
  m.Stop();
  (*fsw)->Wait(5'000'000'000);
  row.roundtrips = roundtrips;
  row.max_us = static_cast<double>(*std::max_element(ns.begin(), ns.end())) / 1000.0;
  row.p50_us = Pct(ns, 0.50);
  row.p99_us = Pct(ns, 0.99);
  row.p999_us = Pct(ns, 0.999);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json;
  int roundtrips = 20000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else if (a == "--roundtrips" && i + 1 < argc) {
      roundtrips = std::stoi(argv[++i]);
    } else {
      std::cerr << "usage: bench_fsw [--json PATH] [--roundtrips N]\n";
      return 2;
    }
  }
  auto layout = rm::LoadInterface(FAST_SOURCE_DIR "/interfaces/test_rig.yaml");
  if (!layout.ok()) {
    std::cerr << layout.error().message << '\n';
    return 1;
  }
  std::vector<Row> rows;
  rows.push_back(Measure(*layout, "blocking", rm::FswMode::kProcess, false, roundtrips));
  rows.push_back(Measure(*layout, "busy", rm::FswMode::kProcess, true, roundtrips));
  rows.push_back(Measure(*layout, "blocking-thread", rm::FswMode::kThread, false, roundtrips));
  rows.push_back(Measure(*layout, "busy-thread", rm::FswMode::kThread, true, roundtrips));
  if (PpcAvailable()) {
    rows.push_back(Measure(*layout, "blocking-ppc", rm::FswMode::kProcess, false, roundtrips, true));
    rows.push_back(Measure(*layout, "busy-ppc", rm::FswMode::kProcess, true, roundtrips, true));
  } else {
    std::printf(
        "blocking-ppc, busy-ppc: skipped (no PowerPC flight software in this build, or no qemu-ppc)\n");
  }
  std::string out = "[\n";
  int status = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    if (!r.error.empty()) {
      std::cerr << r.wait << ": " << r.error << '\n';
      status = 1;
    }
    std::printf(
        "%-16s round trip p50 %8.3f us  p99 %8.3f us  p99.9 %8.3f us  max %9.3f us  (%d, %d timeouts)\n",
        r.wait.c_str(), r.p50_us, r.p99_us, r.p999_us, r.max_us, r.roundtrips, r.timeouts);
    out += fmt::format(
        "  {{\"wait\": \"{}\", \"fsw\": \"{}\", \"p50_us\": {:.3f}, \"p99_us\": {:.3f}, \"p999_us\": {:.3f}, "
        "\"max_us\": {:.3f}, \"roundtrips\": {}, \"timeouts\": {}}}{}\n",
        r.wait,
        r.wait.ends_with("-thread") ? "thread"
        : r.wait.ends_with("-ppc")  ? "ppc-process"
                                    : "process",
        r.p50_us, r.p99_us, r.p999_us, r.max_us, r.roundtrips, r.timeouts, i + 1 < rows.size() ? "," : "");
  }
  out += "]\n";
  if (!json.empty()) {
    std::ofstream f(json);
    f << out;
    if (!f) {
      std::cerr << "cannot write " << json << '\n';
      return 1;
    }
  }
  return status;
}
