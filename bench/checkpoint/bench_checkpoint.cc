// Checkpoint cost: `bench_checkpoint --json bench/results/checkpoint.json [--repeats N]`.
//
// Rows {"scenario", "spacecraft", "bytes", "journal_bytes", "write_ms", "read_ms", "load1"}: a
// checkpoint of scenarios/fct.yaml (3 robots with their flight software as threads) and of a
// 100-spacecraft deep-space formation (TPF-I collectors, no flight software), both taken 60 s into
// the run, as `fast run --checkpoint-every 60` takes it. write_ms: the median over N writes of the
// whole checkpoint at that moment (the state saved, the flight-software blocks' images, the 60 s of
// journal since the start, the file written, synced and renamed); read_ms: the median of reading
// and checking the file and loading its state back into the running simulation. bytes: the file;
// journal_bytes: the chunk appended before it.
//
// Rows {"scenario", "mode", "realtime_factor", "runs", "ratio"}: fct.yaml for its whole 30 minutes
// by `fast run`, without and with `--checkpoint-every 60`, interleaved, N runs each (medians); ratio:
// with over without (target: at least 0.98).
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common/runs.h"
#include "fast/run/checkpoint.h"
#include "fast/run/simulation.h"
#include "fast/scenario/scenario.h"

namespace {

namespace fs = std::filesystem;
using namespace fast;
using bench::Median;
using bench::Now;
using bench::Spawn;

double Load1() {
  double l = 0;
  std::ifstream("/proc/loadavg") >> l;
  return l;
}

// A deep-space formation of n TPF-I collectors 30 m apart, each with its vehicle's devices.
std::string Formation(int n) {
  std::string s =
      "name: formation100\nduration_s: 120\nseed: 9\nenvironment: {kind: none}\nintegrator: {method: rk4}\n"
      "timing: {mode: lockstep, timing: local, rti_rate_hz: 10, pps: {enabled: true, period_s: 1}}\n"
      "telemetry: {rate_hz: 10, formation_rate_hz: 1}\nspacecraft:\n";
  for (int i = 0; i < n; ++i)
    s += fmt::format(
        "  - {{name: c{}, vehicle: ../vehicles/tpf_collector.yaml, initial: {{position_m: [{}, {}, 0], "
        "angular_rate_rad_s: [0.0001, -0.0002, 0.0001]}}, clock: {{offset_ms: {}, drift_ppm: {}}}}}\n",
        i, 30.0 * (i % 10), 30.0 * (i / 10), 0.1 * (i % 7), (i % 5) - 2);
  return s;
}

struct Row {
  std::string scenario;
  int spacecraft = 0;
  std::uintmax_t bytes = 0, journal_bytes = 0;
  double write_ms = 0, durable_ms = 0, state_ms = 0, state_durable_ms = 0, read_ms = 0;
};

// Runs `spec` to 60 s and measures its checkpoint there.
core::Result<Row> Measure(const scenario::FormationSpec& in, const std::string& label, int repeats,
                          const fs::path& dir) {
  scenario::FormationSpec spec = in;
  spec.duration_s = 61;
  run::SimulationOptions so;
  so.fsw.run_id = fmt::format("bck{}", ::getpid());
  auto sim = run::Simulation::Build(spec, std::move(so));
  if (!sim.ok()) return sim.error();
  run::Simulation* s = sim->get();
  Row row;
  row.scenario = label;
  row.spacecraft = static_cast<int>(spec.spacecraft.size());
  fs::create_directories(dir);
  run::Checkpoint ck;
  ck.scenario_text = scenario::WriteResolved(spec);
  ck.header.build_id = run::BuildId();
  ck.local = s->local();
  core::Status measured;
  auto at60 = [&](core::SimTime at) -> core::Status {
    std::vector<double> writes, durable, states, states_durable, reads;
    const fs::path file = dir / run::CheckpointName(at);
    for (int k = 0; k < repeats; ++k) {
      // As a run takes it: the state and the 60 s of outputs since the start, serialised (what the
      // run waits for), then written and synced by the writer's thread (on disk).
      auto journal = run::Journal::Open(dir / "journal.bin", 0);
      if (!journal.ok()) return journal.error();
      run::CheckpointWriter writer(dir, std::move(*journal));
      run::OutputCursor cursor;
      const double t0 = Now();
      ck.header.time = at;
      ck.fsw_images = s->SaveFswImages();
      core::StateWriter w;
      s->Save(w);
      ck.state = std::move(w.bytes());
      auto wr = writer.Write(s->JournalChunk(cursor), ck);
      if (!wr.ok()) return wr;
      writes.push_back((Now() - t0) * 1e3);
      auto fin = writer.Finish();
      if (!fin.ok()) return fin;
      durable.push_back((Now() - t0) * 1e3);
      row.journal_bytes = writer.journal_bytes();
      // The state alone (no outputs since the last checkpoint).
      auto j2 = run::Journal::Open(dir / "journal.bin", 0);
      if (!j2.ok()) return j2.error();
      run::CheckpointWriter w2(dir, std::move(*j2));
      const double ts = Now();
      core::StateWriter w3;
      s->Save(w3);
      ck.state = std::move(w3.bytes());
      ck.fsw_images = s->SaveFswImages();
      auto ws = w2.Write({}, ck);
      if (!ws.ok()) return ws;
      states.push_back((Now() - ts) * 1e3);
      auto fs2 = w2.Finish();
      if (!fs2.ok()) return fs2;
      states_durable.push_back((Now() - ts) * 1e3);
      const double t1 = Now();
      auto c = run::ReadCheckpoint(file);
      if (!c.ok()) return c.error();
      core::StateReader r(c->state);
      auto l = s->Load(r);
      if (!l.ok()) return l;
      reads.push_back((Now() - t1) * 1e3);
    }
    row.bytes = fs::file_size(file);
    row.write_ms = Median(writes);
    row.durable_ms = Median(durable);
    row.state_ms = Median(states);
    row.state_durable_ms = Median(states_durable);
    row.read_ms = Median(reads);
    return {};
  };
  auto ran = s->Run({}, 10, {}, {}, 0.05, at60, core::SimTime::Seconds(60));
  if (!ran.ok()) return ran.error();
  return row;
}

double RealtimeFactor(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  std::stringstream ss;
  ss << in.rdbuf();
  double f = -1;
  return bench::Field(ss.str(), "realtime_factor", &f) ? f : -1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  int repeats = 9, runs = 3;
  bool speed = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json_path = argv[++i];
    } else if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--runs" && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--no-speed") {
      speed = false;
    } else {
      std::cerr << "usage: bench_checkpoint [--json PATH] [--repeats N] [--runs N] [--no-speed]\n";
      return 2;
    }
  }
  const fs::path tmp = fs::temp_directory_path() / fmt::format("fast_bench_checkpoint_{}", ::getpid());
  const fs::path scenarios = fs::path(FAST_SOURCE_DIR) / "scenarios";
  std::string out = "[\n";
  int status = 0;
  auto fct = scenario::LoadScenario((scenarios / "fct.yaml").string());
  auto f100 = scenario::ParseScenario(Formation(100), (scenarios / "formation100.yaml").string());
  for (auto* spec : {&fct, &f100}) {
    if (!spec->ok()) {
      std::fprintf(stderr, "bench_checkpoint: %s\n", spec->error().message.c_str());
      return 1;
    }
  }
  const std::pair<const scenario::FormationSpec*, std::string> cases[] = {{&*fct, "fct.yaml"},
                                                                          {&*f100, "formation100"}};
  for (const auto& [spec, label] : cases) {
    const double load = Load1();
    auto row = Measure(*spec, label, repeats, tmp / label);
    if (!row.ok()) {
      std::fprintf(stderr, "bench_checkpoint: %s: %s\n", label.c_str(), row.error().message.c_str());
      status = 1;
      continue;
    }
    std::printf(
        "%-14s %3d spacecraft: %ju bytes + %ju of journal (60 s): write %.2f ms, on disk after %.2f ms; the "
        "state "
        "alone %.2f ms, on disk after %.2f ms; read+load %.2f ms (load %.2f)\n",
        label.c_str(), row->spacecraft, row->bytes, row->journal_bytes, row->write_ms, row->durable_ms,
        row->state_ms, row->state_durable_ms, row->read_ms, load);
    out += fmt::format(
        "  {{\"scenario\": \"{}\", \"spacecraft\": {}, \"bytes\": {}, \"journal_bytes\": {}, \"write_ms\": "
        "{:.3f}, "
        "\"durable_ms\": {:.3f}, \"state_write_ms\": {:.3f}, \"state_durable_ms\": {:.3f}, \"read_ms\": "
        "{:.3f}, "
        "\"load1\": {:.2f}}},\n",
        label, row->spacecraft, row->bytes, row->journal_bytes, row->write_ms, row->durable_ms, row->state_ms,
        row->state_durable_ms, row->read_ms, load);
  }
  if (speed) {
    std::vector<double> plain, with;
    for (int r = 0; r < runs; ++r) {
      for (int k = 0; k < 2; ++k) {
        const fs::path dir = tmp / fmt::format("fct-{}-{}", k, r);
        std::vector<std::string> cmd = {FAST_EXECUTABLE, "run", (scenarios / "fct.yaml").string(), "--out",
                                        dir.string()};
        if (k == 1) cmd.insert(cmd.end(), {"--checkpoint-every", "60"});
        const int rc = Spawn(cmd);
        const double f = RealtimeFactor(dir);
        if (rc != 0 || f <= 0) {
          std::fprintf(stderr, "bench_checkpoint: fast run failed (exit status %d)\n", rc);
          status = 1;
          continue;
        }
        (k ? with : plain).push_back(f);
        std::printf("fct.yaml %s run %d: %.1fx real time (load %.2f)\n", k ? "checkpoint-every-60" : "plain",
                    r, f, Load1());
        fs::remove_all(dir);
      }
    }
    const double a = Median(plain), b = Median(with);
    std::printf("fct.yaml: %.1fx without, %.1fx with --checkpoint-every 60: ratio %.3f\n", a, b,
                a > 0 ? b / a : 0);
    out += fmt::format(
        "  {{\"scenario\": \"fct.yaml\", \"mode\": \"embedded-lockstep\", \"realtime_factor\": {:.2f}, "
        "\"runs\": {}}},\n"
        "  {{\"scenario\": \"fct.yaml\", \"mode\": \"checkpoint-every-60\", \"realtime_factor\": {:.2f}, "
        "\"runs\": {}, "
        "\"ratio\": {:.4f}, \"load1\": {:.2f}}},\n",
        a, plain.size(), b, with.size(), a > 0 ? b / a : 0, Load1());
  }
  if (out.size() > 2) out.erase(out.size() - 2, 1);  // the last comma
  out += "]\n";
  fs::remove_all(tmp);
  if (!json_path.empty()) {
    std::ofstream(json_path) << out;
    std::printf("wrote %s\n", json_path.c_str());
  }
  return status;
}
