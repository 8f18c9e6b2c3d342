#include "fast/sclk/sclk.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

namespace fast::sclk {
namespace {

constexpr std::int64_t kPpt = 1000000000000;  // 10^12
__extension__ typedef __int128 i128;          // exact products of ns and ppt

// floor(a * b / c) for c > 0, exact.
std::int64_t MulDivFloor(std::int64_t a, std::int64_t b, std::int64_t c) {
  const i128 p = static_cast<i128>(a) * b;
  i128 q = p / c;
  if ((p % c != 0) && (p < 0)) --q;
  return static_cast<std::int64_t>(q);
}

// "clock: <what> <why>", with the key path of the rejected SclkParams member as data.
core::Error Bad(const std::string& what, const std::string& why, std::string key) {
  return core::Error{fmt::format("clock: {} {}", what, why), std::move(key)};
}

}  // namespace

Sclk::Sclk() = default;

core::Result<Sclk> Sclk::Create(const SclkParams& p, devices::StreamKey key) {
  if (p.tick.ns <= 0) return Bad("tick", fmt::format("must be > 0 ns (got {})", p.tick.ns), "tick");
  if (!(p.max_drift_ppm > 0 && p.max_drift_ppm <= 1e7))
    return Bad("max_drift_ppm", fmt::format("must be in (0, 1e7] (got {})", p.max_drift_ppm),
               "max_drift_ppm");
  if (!std::isfinite(p.drift_ppm) || std::abs(p.drift_ppm) > p.max_drift_ppm)
    return Bad("drift_ppm", fmt::format("must be within +-{} (got {})", p.max_drift_ppm, p.drift_ppm),
               "drift_ppm");
  if (p.drift_ppm <= -1e6)
    return Bad(
        "drift_ppm",
        fmt::format("must be > -1e6: a clock that stands still or runs backwards (got {})", p.drift_ppm),
        "drift_ppm");
  if (p.jitter_rms.ns < 0 || p.jitter_rms.ns * 64 > p.tick.ns)
    return Bad(
        "jitter",
        fmt::format("rms must be in [0, tick/64] = [0, {} ns] (got {} ns)", p.tick.ns / 64, p.jitter_rms.ns),
        "jitter_rms");
  for (size_t i = 0; i < p.steps.size(); ++i) {
    const ClockStep& s = p.steps[i];
    if (s.at.ns < 0)
      return Bad("steps.at", fmt::format("must be >= 0 (got {} ns)", s.at.ns),
                 fmt::format("steps[{}].at", i));
  }
  Sclk c;
  c.p_ = p;
  std::stable_sort(c.p_.steps.begin(), c.p_.steps.end(),
                   [](const ClockStep& a, const ClockStep& b) { return a.at < b.at; });
  c.drift_ppt_ = static_cast<std::int64_t>(std::llround(p.drift_ppm * 1e6));
  key.device = kClockStreamDevice;
  c.rng_ = devices::RandomStream(key);
  return c;
}

SimTime Sclk::NominalTickTime(std::int64_t n) const {
  return SimTime{MulDivFloor(n * p_.tick.ns, kPpt, kPpt + drift_ppt_)};
}

SimTime Sclk::Jitter(std::int64_t n) const {
  if (n <= 0 || p_.jitter_rms.ns == 0) return {};
  const double sigma = static_cast<double>(p_.jitter_rms.ns);
  const double z = std::clamp(rng_.Normals(static_cast<std::uint64_t>(n), 0)[0], -4.0, 4.0);
  return SimTime{std::llround(sigma * z)};
}

SimTime Sclk::StepsAt(SimTime t) const {
  SimTime sum;
  for (const auto& s : p_.steps) {
    if (s.at > t) break;
    sum += s.delta;
  }
  return sum;
}

SimTime Sclk::Register(std::int64_t n) const {
  return p_.offset + p_.tick * n + StepsAt(TickTime(n));
}

std::int64_t Sclk::TickAt(SimTime t) const {
  std::int64_t n = std::max<std::int64_t>(0, MulDivFloor(t.ns, kPpt + drift_ppt_, p_.tick.ns * kPpt));
  while (TickTime(n + 1) <= t) ++n;
  while (n > 0 && TickTime(n) > t) --n;
  return n;
}

SimTime Sclk::Fine(SimTime t) const {
  return p_.offset + t + SimTime{MulDivFloor(t.ns, drift_ppt_, kPpt)} + StepsAt(t);
}

PpsDiscipline::PpsDiscipline(SimTime period, double max_rate_error)
    : period_(period), max_rate_error_(max_rate_error) {}

void PpsDiscipline::Start(SimTime sclk0) {
  s_.anchor_true = {};
  s_.anchor_sclk = sclk0;
  s_.last_latch = sclk0;
  s_.last_pulse = 0;
  s_.num = s_.den = 1;
}

void PpsDiscipline::OnPulse(std::int64_t m, SimTime sclk_latched) {
  FAST_CHECK(m > s_.last_pulse, "PPS pulses must be numbered upwards");
  const std::int64_t expected = period_.ns * (m - s_.last_pulse);
  const std::int64_t advance = (sclk_latched - s_.last_latch).ns;
  const double rel = std::abs(static_cast<double>(advance - expected)) / static_cast<double>(expected);
  if (rel > max_rate_error_ || advance <= 0) {
    ++s_.steps_detected;  // a clock step: keep the rate, re-anchor
  } else {
    s_.num = expected;
    s_.den = advance;
  }
  s_.anchor_true = period_ * m;
  s_.anchor_sclk = sclk_latched;
  s_.last_latch = sclk_latched;
  s_.last_pulse = m;
  ++s_.pulses;
}

SimTime PpsDiscipline::IntegratorTime(SimTime sclk) const {
  return s_.anchor_true + SimTime{MulDivFloor((sclk - s_.anchor_sclk).ns, s_.num, s_.den)};
}

double PpsDiscipline::rate_estimate() const {
  return static_cast<double>(s_.den) / static_cast<double>(s_.num);
}

double PpsDiscipline::offset_estimate_s() const {
  return (s_.anchor_sclk - s_.anchor_true).seconds();
}

core::Status PpsDiscipline::CheckState(const PpsState& s) const {
  if (s.num > 0 && s.den > 0) return {};
  return core::Error{fmt::format("pps discipline: rate {} / {} is not a positive fraction", s.num, s.den)};
}

core::Status PpsDiscipline::set_state(const PpsState& s) {
  if (auto st = CheckState(s); !st.ok()) return st;
  s_ = s;
  return {};
}

void PpsDiscipline::Save(core::StateWriter& w) const {
  w.Tag("PPSD", "");
  w.Put(s_.anchor_true);
  w.Put(s_.anchor_sclk);
  w.Put(s_.num);
  w.Put(s_.den);
  w.Put(s_.last_latch);
  w.Put(s_.last_pulse);
  w.Put(s_.pulses);
  w.Put(s_.steps_detected);
}

void PpsDiscipline::Load(core::StateReader& r) {
  if (!r.Expect("PPSD", "")) return;
  PpsState s;
  r.Get(s.anchor_true);
  r.Get(s.anchor_sclk);
  r.Get(s.num);
  r.Get(s.den);
  r.Get(s.last_latch);
  r.Get(s.last_pulse);
  r.Get(s.pulses);
  r.Get(s.steps_detected);
  if (!r.ok()) return;
  if (auto st = set_state(s); !st.ok()) r.Fail(st.message());
}

}  // namespace fast::sclk
