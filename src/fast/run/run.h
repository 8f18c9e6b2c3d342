// Runs a scenario (issue 7): builds one spacecraft simulation per spacecraft of a FormationSpec
// (its vehicle model, initial state, devices with the scenario's overrides and faults, clock and
// timing), drives them as a spacecraft::Formation in lockstep or real time, and writes the run
// directory: telemetry/<spacecraft>.csv, events.jsonl, scenario.resolved.yaml and summary.json.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/scenario/scenario.h"

namespace fast::run {

struct RunOptions {
  std::filesystem::path out_dir;  // created if missing
  std::optional<double> duration_s;
  std::optional<std::uint64_t> seed;
  std::optional<scenario::TimingSpec::Mode> mode;
  std::optional<scenario::TimingSpec::Timing> timing;
  int threads = 0;  // lockstep worker threads; 0: one per core
  bool realtime_fifo = true;
};

struct SpacecraftSummary {
  std::string name;
  double propellant_used_kg = 0;
  std::int64_t ticks = 0;
  std::int64_t interrupts = 0;
  std::int64_t messages_sent = 0, messages_delivered = 0;
};

struct RunSummary {
  std::string scenario;
  std::uint64_t seed = 0;
  std::string mode, timing;
  double duration_s = 0;
  double wall_s = 0;
  double realtime_factor = 0;
  std::vector<SpacecraftSummary> spacecraft;
  std::int64_t overruns = 0;  // real time: every worker's
  double lateness_p99_us = 0;
  std::int64_t isc_sent = 0, isc_delivered = 0, isc_dropped = 0;
  // The largest |integrator time - true time| over every telemetry row of every spacecraft (each
  // spacecraft's estimate of true time, which PPS disciplines), and the largest spread of that
  // error across spacecraft at one telemetry instant (how far apart their time frames are).
  double max_offset_estimate_error_s = 0;
  double event_skew_s = 0;
  std::int64_t windows = 0;  // lockstep exchanges
  std::string telemetry_sha256;
};

// The scenario with the options' overrides applied (what scenario.resolved.yaml holds).
scenario::FormationSpec Resolve(const scenario::FormationSpec& spec, const RunOptions& o);
core::Result<RunSummary> Run(const scenario::FormationSpec& spec, const RunOptions& o);
std::string SummaryJson(const RunSummary& s);

}  // namespace fast::run
