#include "fast/sclk/host_clock.h"

#include <fmt/format.h>
#include <sys/timex.h>
#include <time.h>

#include <cmath>

namespace fast::sclk {

std::string NtpState::Describe() const {
  if (!read) return "host clock: NTP state unavailable (ntp_adjtime failed); running uncompensated";
  if (!synchronised)
    return fmt::format(
        "host clock: not NTP-synchronised (state {}, status 0x{:x}); its frequency error is unknown and the "
        "run goes on uncompensated",
        state, status);
  return fmt::format("host clock: NTP-synchronised, frequency correction {:+.3f} ppm, estimated error {} us",
                     frequency_ppm, estimated_error_us);
}

NtpState ReadNtp() {
  NtpState s;
  timex tx{};
  tx.modes = 0;  // read only
  const int rc = ntp_adjtime(&tx);
  if (rc < 0) return s;
  s.read = true;
  s.state = rc;
  s.status = static_cast<unsigned>(tx.status);
  s.synchronised = rc != TIME_ERROR && (tx.status & STA_UNSYNC) == 0;
  s.frequency_ppm = static_cast<double>(tx.freq) / 65536.0;  // scaled ppm (16-bit fraction)
  s.estimated_error_us = static_cast<double>(tx.esterror);
  s.maximum_error_us = static_cast<double>(tx.maxerror);
  return s;
}

const char* HostTimebaseName(HostTimebase b) {
  switch (b) {
    case HostTimebase::kMonotonic:
      return "monotonic";
    case HostTimebase::kRealtime:
      return "realtime";
    case HostTimebase::kMonotonicRaw:
      return "monotonic_raw";
  }
  return "?";
}

core::Result<HostClock> HostClock::Create(const HostClockParams& p, const NtpState& ntp) {
  if (!(p.drift_ppm > -1e6) || !std::isfinite(p.drift_ppm))
    return core::Error{fmt::format("drift_ppm must be finite and > -1e6 (got {})", p.drift_ppm), "drift_ppm"};
  if (p.ntp_compensation && p.timebase != HostTimebase::kMonotonicRaw)
    return core::Error{fmt::format("ntp_compensation needs timebase monotonic_raw: the kernel already slews "
                                   "CLOCK_{} by NTP's frequency correction",
                                   p.timebase == HostTimebase::kMonotonic ? "MONOTONIC" : "REALTIME"),
                       "ntp_compensation"};
  HostClock c;
  c.p_ = p;
  const double comp = p.ntp_compensation && ntp.read && ntp.synchronised ? ntp.frequency_ppm : 0.0;
  c.ntp_ = ntp;
  c.compensation_ppm_ = comp;
  c.rate_ = (1 + p.drift_ppm * 1e-6) * (1 + comp * 1e-6);
  return c;
}

void HostClock::Start() {
  h0_ = HostNs();
}

std::int64_t HostClock::HostNs() const {
  const clockid_t id = p_.timebase == HostTimebase::kRealtime       ? CLOCK_REALTIME
                       : p_.timebase == HostTimebase::kMonotonicRaw ? CLOCK_MONOTONIC_RAW
                                                                    : CLOCK_MONOTONIC;
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t HostTimeline::HostMinusMonotonic() const {
  if (host_.params().timebase == HostTimebase::kMonotonic) return 0;
  timespec a{}, b{};
  clock_gettime(CLOCK_MONOTONIC, &a);
  const std::int64_t h = host_.HostNs();
  clock_gettime(CLOCK_MONOTONIC, &b);
  const std::int64_t m1 = static_cast<std::int64_t>(a.tv_sec) * 1'000'000'000 + a.tv_nsec;
  const std::int64_t m2 = static_cast<std::int64_t>(b.tv_sec) * 1'000'000'000 + b.tv_nsec;
  return h - (m1 + (m2 - m1) / 2);
}

void HostTimeline::Anchor(std::int64_t mono_origin_ns) {
  mono_origin_ = mono_origin_ns;
  host_.StartAt(mono_origin_ns + HostMinusMonotonic());
  anchored_ = true;
}

SimTime HostTimeline::TickTime(std::int64_t n) const {
  if (n == 0) return SimTime{};
  FAST_CHECK(anchored_, "HostTimeline::TickTime before Anchor");
  const double elapsed = static_cast<double>((sclk_.tick() * n).ns) / host_.rate();
  const std::int64_t h = host_.origin_ns() + static_cast<std::int64_t>(std::llround(elapsed));
  return SimTime{h - HostMinusMonotonic() - mono_origin_} + sclk_.Jitter(n);
}

SimTime HostTimeline::Fine(SimTime t) const {
  const std::int64_t h = mono_origin_ + t.ns + HostMinusMonotonic();
  return host_.At(h) + sclk_.StepsAt(t);
}

core::SimTime HostClock::At(std::int64_t host_ns) const {
  const auto elapsed = static_cast<double>(host_ns - h0_);
  return p_.offset + core::SimTime{static_cast<std::int64_t>(std::llround(elapsed * rate_))};
}

}  // namespace fast::sclk
