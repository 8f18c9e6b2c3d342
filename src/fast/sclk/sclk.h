// Spacecraft clocks (paper Section IV, DESIGN.md section 2). A spacecraft's SCLK is an
// oscillator that ticks every 1 ms of its own time: tick n falls at true time
//   tau_n = n * tick / (1 + drift) + jitter_n,
// and at tick n the flight-software-readable register holds
//   offset + n * tick + (sum of the dialled-in steps whose true time is <= tau_n).
// Drift is held as an exact rational (parts per 10^12), so the register and the tick times are exact
// integer nanoseconds at any horizon: +100 ppm with a 5 ms offset reads 1800.185 s at tick 1800180.
// Jitter is white (each tick's timing error independent), from the clock's own counter-based random
// stream, truncated at 4 sigma and refused above tick/16 so ticks never reorder.
//
// PpsDiscipline turns SCLK readings into integrator time as in Section IV.B: it latches the SCLK at
// each pulse-per-second from the head node, estimates the clock rate from the last two pulses, and
// maps an SCLK reading to the time to integrate to (an SCLK that advances 2.0 s between pulses
// integrates 0.5 s per SCLK second).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/devices/random.h"

namespace fast::sclk {

using core::SimTime;

// An Sclk is immutable once created (its register and tick times are pure functions of the tick, its
// jitter is addressed by tick in a counter-based stream), so it has no mutable state: a spacecraft's
// clock state is its tick count (the executive's) and its PpsDiscipline's PpsState.

// A dialled-in clock jump (a fault): from true time `at` the register reads `delta` more.
struct ClockStep {
  SimTime at;
  SimTime delta;
};

struct SclkParams {
  SimTime offset;        // register value at tick 0
  double drift_ppm = 0;  // oscillator rate error, |drift| <= max_drift_ppm, > -1e6
  // The largest |drift| accepted: a guard against a unit slip (ppm for ppb), 1e4 by default; up to
  // 1e7 where a scenario means it (the paper's SCLK that advances 2.0 s per second: +1e6).
  double max_drift_ppm = 1e4;
  SimTime jitter_rms;            // rms timing error of each tick, <= tick / 64
  std::vector<ClockStep> steps;  // any order; sorted on Create
  SimTime tick = core::kTick;    // the register's update period (SCLK time)
};

// The random stream device id reserved for a spacecraft's clock.
inline constexpr std::uint32_t kClockStreamDevice = 0xFFFF;

class Sclk {
 public:
  // Validates the parameters (errors name the key and why; Error::key is the SclkParams member:
  // "tick", "drift_ppm", "jitter_rms" or "steps[i].at"). `key.device` is ignored: the clock uses
  // kClockStreamDevice.
  static core::Result<Sclk> Create(const SclkParams& p, devices::StreamKey key);
  // An ideal clock: no offset, drift, jitter or steps.
  Sclk();

  const SclkParams& params() const { return p_; }
  SimTime tick() const { return p_.tick; }
  // True time of tick n >= 0 without jitter: floor(n tick 10^12 / (10^12 + drift_ppt)).
  SimTime NominalTickTime(std::int64_t n) const;
  // The tick's jitter (zero at n = 0, so every clock starts at true time 0).
  SimTime Jitter(std::int64_t n) const;
  // True time of tick n, jitter included; strictly increasing in n.
  SimTime TickTime(std::int64_t n) const { return NominalTickTime(n) + Jitter(n); }
  // The register at tick n.
  SimTime Register(std::int64_t n) const;
  // The last tick at or before true time t >= 0 (jitter included).
  std::int64_t TickAt(SimTime t) const;
  // The register as read at true time t: Register(TickAt(t)).
  SimTime ReadAt(SimTime t) const { return Register(TickAt(t)); }
  // The clock's fine count at true time t (a hardware latch, e.g. of the PPS edge): offset plus
  // t (1 + drift) to the nanosecond plus the steps at or before t. No jitter: the oscillator phase
  // is continuous; jitter is in when ticks are delivered.
  SimTime Fine(SimTime t) const;
  // Sum of the steps at or before true time t.
  SimTime StepsAt(SimTime t) const;

 private:
  SclkParams p_;
  std::int64_t drift_ppt_ = 0;  // parts per 10^12
  devices::RandomStream rng_;
};

// Maps SCLK readings to integrator time. Without pulses (or before the second one) the integrator
// integrates SCLK time one for one from the first reading. After pulse m (true time m * period,
// latched SCLK S_m) with the previous pulse latched at S_{m-1}:
//   integrator time(S) = m * period + (S - S_m) * period / (S_m - S_{m-1}).
// A pulse interval whose SCLK advance differs from the period by more than max_rate_error (a clock
// step, not drift) re-anchors without changing the rate estimate.
// The mutable state of a PpsDiscipline, plain data (the period and threshold are parameters).
struct PpsState {
  SimTime anchor_true;              // integrator time at the anchor
  SimTime anchor_sclk;              // SCLK at the anchor
  std::int64_t num = 1, den = 1;    // true ns per SCLK ns = num / den
  SimTime last_latch;               // SCLK latched at the last pulse (or the start)
  std::int64_t last_pulse = -1;     // number of the last pulse (0: started, none yet)
  std::int64_t pulses = 0;          // pulses taken
  std::int64_t steps_detected = 0;  // pulse intervals taken for clock steps
};

class PpsDiscipline {
 public:
  PpsDiscipline() = default;
  PpsDiscipline(SimTime period, double max_rate_error = 1e-3);
  // The SCLK reading at the run's start (integrator time 0).
  void Start(SimTime sclk0);
  // Pulse m (>= 1) at true time m * period, with the SCLK latched at it.
  void OnPulse(std::int64_t m, SimTime sclk_latched);
  // The integrator time for an SCLK reading.
  SimTime IntegratorTime(SimTime sclk) const;
  // The current estimate of SCLK seconds per true second.
  double rate_estimate() const;
  // The estimate of the SCLK offset from true time at the last pulse (S_m - m * period), seconds.
  double offset_estimate_s() const;
  std::int64_t pulses() const { return s_.pulses; }
  std::int64_t steps_detected() const { return s_.steps_detected; }

  // The mutable state (a copy) and setting it: a rate that is not a positive fraction is refused
  // (nothing changes).
  const PpsState& state() const { return s_; }
  core::Status CheckState(const PpsState& s) const;
  core::Status set_state(const PpsState& s);

  // Checkpoints of state(): a tag, then its members in order. Load reads into a discipline made
  // with the same parameters; a state set_state refuses fails the reader.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  SimTime period_{core::SimTime::Seconds(1)};
  double max_rate_error_ = 1e-3;
  PpsState s_;
};

}  // namespace fast::sclk
