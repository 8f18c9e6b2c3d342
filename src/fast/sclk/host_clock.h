// A spacecraft clock read from its host's clock (paper Section IV: "each simulated spacecraft has its
// own clock - in the FAST this is the local CPU clock for each simulation computer"), with the
// dialled-in offset and drift applied on top, and the host's NTP state read (never set).
//
// The register reads
//   offset + (H - H0) (1 + drift) (1 + compensation)
// where H is the host clock (CLOCK_MONOTONIC, CLOCK_REALTIME or the unslewed CLOCK_MONOTONIC_RAW),
// H0 its value at Start, and compensation the host's frequency error as NTP measured it (the
// kernel's frequency correction, ppm) when ntp_compensation is asked for: the raw oscillator runs
// that much slow, so the SCLK removes it as the paper does with its NTP estimate. (CLOCK_MONOTONIC
// and CLOCK_REALTIME are already slewed by the kernel, so compensation applies to the raw clock
// only.) Nothing here changes the machine's clock: ntp_adjtime is called with no modes.
#pragma once

#include <cstdint>
#include <string>

#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/sclk/sclk.h"

namespace fast::sclk {

struct NtpState {
  bool read = false;          // ntp_adjtime answered
  bool synchronised = false;  // the kernel's clock is NTP-synchronised (not TIME_ERROR / STA_UNSYNC)
  double frequency_ppm = 0;   // the kernel's frequency correction
  double estimated_error_us = 0, maximum_error_us = 0;
  int state = 0;                 // ntp_adjtime's return (TIME_OK, TIME_ERROR, ...)
  unsigned status = 0;           // STA_* bits
  std::string Describe() const;  // one line, for the run's log
};
// The host's NTP state, read with ntp_adjtime(modes = 0).
NtpState ReadNtp();

enum class HostTimebase { kMonotonic, kRealtime, kMonotonicRaw };
const char* HostTimebaseName(HostTimebase b);

struct HostClockParams {
  HostTimebase timebase = HostTimebase::kMonotonic;
  core::SimTime offset;           // the register at Start
  double drift_ppm = 0;           // dialled-in rate error on top of the host's
  bool ntp_compensation = false;  // remove NTP's measured frequency error (raw timebase only)
};

class HostClock {
 public:
  // Refuses ntp_compensation on a timebase the kernel already slews, and a drift of -100 % or less.
  static core::Result<HostClock> Create(const HostClockParams& p, const NtpState& ntp);
  // Fixes H0 (now).
  void Start();
  // The host clock now, ns.
  std::int64_t HostNs() const;
  // The register for a host reading (Start first).
  core::SimTime At(std::int64_t host_ns) const;
  core::SimTime Read() const { return At(HostNs()); }
  // (1 + drift)(1 + compensation): SCLK seconds per host second.
  double rate() const { return rate_; }
  std::int64_t origin_ns() const { return h0_; }
  // Fixes H0 at a given host reading instead of now.
  void StartAt(std::int64_t host_ns) { h0_ = host_ns; }
  const HostClockParams& params() const { return p_; }
  // The host's NTP state given to Create, and the frequency error removed (ppm; 0 when not asked
  // for or when the host is not NTP-synchronised).
  const NtpState& ntp() const { return ntp_; }
  double compensation_ppm() const { return compensation_ppm_; }

 private:
  HostClockParams p_;
  NtpState ntp_;
  double compensation_ppm_ = 0;
  double rate_ = 1;
  std::int64_t h0_ = 0;
};

// What a scenario says of a clock on its host (`clock: {source: host, timebase, ntp_compensation}`).
struct HostSource {
  bool on = false;  // false: the synthetic oscillator of sclk.h
  HostTimebase timebase = HostTimebase::kMonotonic;
  bool ntp_compensation = false;
  bool operator==(const HostSource&) const = default;
};

// The ticks of a spacecraft whose SCLK is its host's clock, in a real-time run under local timing.
// The register at tick n is the Sclk's (offset + n tick + the dialled-in steps); tick n falls when
// the host clock, at the dialled-in rate on top of its own, reaches it:
//   H_n = H0 + n tick / rate   (then the Sclk's dialled-in jitter of tick n is added),
// and true time is CLOCK_MONOTONIC less the run's wall origin, the timeline every real-time pacer
// keeps. H0 is the host reading at true time 0. On CLOCK_MONOTONIC (the default) the mapping is
// exact and ticks fall at n tick / rate of true time, as the synthetic clock's do; on
// CLOCK_REALTIME the kernel's NTP slewing and any step of the host clock show up in the tick times
// and latches (a step moves every later tick, which the PPS discipline then sees as a clock step);
// on CLOCK_MONOTONIC_RAW the unslewed oscillator is used, with NTP's frequency correction removed
// when ntp_compensation is on. The offset between the host's timebase and CLOCK_MONOTONIC is read
// at each call (bracketed by two CLOCK_MONOTONIC reads), so its error is the read's, well under
// a microsecond here.
class HostTimeline {
 public:
  // `sclk` (copied) gives the register, steps and jitter; its drift and offset are also `host`'s.
  HostTimeline(HostClock host, Sclk sclk) : host_(std::move(host)), sclk_(std::move(sclk)) {}
  // Fixes true time 0 at CLOCK_MONOTONIC `mono_origin_ns`: H0 is the host reading then.
  void Anchor(std::int64_t mono_origin_ns);
  bool anchored() const { return anchored_; }
  // True time of tick n (0 for n = 0; anchored first for n > 0).
  SimTime TickTime(std::int64_t n) const;
  // The clock's fine count at true time t (a latch): offset + (H(t) - H0) rate + steps at t.
  SimTime Fine(SimTime t) const;
  const HostClock& host() const { return host_; }
  // The host timebase less CLOCK_MONOTONIC, now.
  std::int64_t HostMinusMonotonic() const;

 private:
  HostClock host_;
  Sclk sclk_;
  std::int64_t mono_origin_ = 0;
  bool anchored_ = false;
};

}  // namespace fast::sclk
