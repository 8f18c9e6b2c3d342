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

 private:
  HostClockParams p_;
  double rate_ = 1;
  std::int64_t h0_ = 0;
};

}  // namespace fast::sclk
