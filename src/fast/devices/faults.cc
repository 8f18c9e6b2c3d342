#include "fast/devices/faults.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <span>

namespace fast::devices {

const char* FaultKindName(FaultKind k) {
  switch (k) {
    case FaultKind::kSensorStuck:
      return "sensor_stuck";
    case FaultKind::kBiasStep:
      return "bias_step";
    case FaultKind::kNoiseIncrease:
      return "noise_increase";
    case FaultKind::kDropout:
      return "dropout";
    case FaultKind::kThrusterStuckOn:
      return "thruster_stuck_on";
    case FaultKind::kThrusterStuckOff:
      return "thruster_stuck_off";
    case FaultKind::kThrustDegraded:
      return "thrust_degraded";
    case FaultKind::kWheelFailed:
      return "wheel_failed";
    case FaultKind::kWheelFriction:
      return "wheel_friction";
  }
  return "?";
}

core::Status FaultSchedule::Add(const char* device, const std::string& name, const Fault& f,
                                std::initializer_list<FaultKind> allowed, FaultScheduleState& s) {
  // `key`: the Fault member refused.
  const auto fail = [&](const char* key, const std::string& why) {
    return core::Error{fmt::format("{} '{}': fault {} {}", device, name, FaultKindName(f.kind), why), key};
  };
  if (std::find(allowed.begin(), allowed.end(), f.kind) == allowed.end())
    return fail("kind", "does not apply to it");
  if (f.start.ns < 0 || f.end <= f.start)
    return fail(f.start.ns < 0 ? "start" : "end",
                fmt::format("needs 0 <= start < end (got {} ns, {} ns)", f.start.ns, f.end.ns));
  if (!f.value.allFinite()) return fail("value", "value must be finite");
  if (f.kind == FaultKind::kThrustDegraded && !(f.factor >= 0 && f.factor <= 1))
    return fail("factor", fmt::format("factor must be in [0, 1] (got {})", f.factor));
  if ((f.kind == FaultKind::kNoiseIncrease || f.kind == FaultKind::kWheelFriction) &&
      !(f.factor >= 0 && std::isfinite(f.factor)))
    return fail("factor", fmt::format("factor must be >= 0 (got {})", f.factor));
  faults_.push_back(f);
  s.phase.push_back(0);
  s.log.reserve(2 * faults_.size());
  return {};
}

FaultEffects FaultSchedule::Evaluate(core::SimTime t, FaultScheduleState& s) const {
  FaultEffects e;
  for (size_t i = 0; i < faults_.size(); ++i) {
    const Fault& f = faults_[i];
    if (s.phase[i] == 0 && t >= f.start) {
      s.phase[i] = 1;
      s.log.push_back({t, f.kind, true});
    }
    if (s.phase[i] == 1 && t >= f.end) {
      s.phase[i] = 2;
      s.log.push_back({t, f.kind, false});
    }
    if (s.phase[i] != 1) continue;
    switch (f.kind) {
      case FaultKind::kSensorStuck:
        e.stuck = true;
        e.stuck_value = f.value;
        break;
      case FaultKind::kBiasStep:
        e.bias_step += f.value;
        break;
      case FaultKind::kNoiseIncrease:
        e.noise_factor *= f.factor;
        break;
      case FaultKind::kDropout:
        e.dropout = true;
        break;
      case FaultKind::kThrusterStuckOn:
        e.stuck_on = true;
        break;
      case FaultKind::kThrusterStuckOff:
        e.stuck_off = true;
        break;
      case FaultKind::kThrustDegraded:
        e.thrust_factor *= f.factor;
        break;
      case FaultKind::kWheelFailed:
        e.wheel_failed = true;
        break;
      case FaultKind::kWheelFriction:
        e.friction_factor *= f.factor;
        break;
    }
  }
  return e;
}

namespace {
// What is wrong with a schedule state's phases, or its log length given `faults` faults (each
// fault starts and ends at most once); empty if nothing.
std::string PhaseError(std::span<const std::uint8_t> phase, std::string_view who) {
  for (std::uint8_t p : phase)
    if (p > 2) return fmt::format("{}: fault phase {} (expected 0, 1 or 2)", who, p);
  return {};
}
std::string LogLengthError(std::uint64_t n, std::size_t faults, std::string_view who) {
  if (n <= 2 * faults) return {};
  return fmt::format("{}: {} fault log entries where its {} faults give at most {}", who, n, faults,
                     2 * faults);
}
}  // namespace

core::Status FaultSchedule::Check(const FaultScheduleState& s, std::string_view who) const {
  if (s.phase.size() != faults_.size())
    return core::Error{fmt::format("{}: {} fault phases where the device schedules {}", who, s.phase.size(),
                                   faults_.size())};
  std::string why = PhaseError(s.phase, who);
  if (why.empty()) why = LogLengthError(s.log.size(), faults_.size(), who);
  if (!why.empty()) return core::Error{why};
  return {};
}

void SaveFaultState(core::StateWriter& w, const FaultScheduleState& s) {
  w.Tag("FLTS", "");
  w.PutVector(s.phase);
  w.Put<std::uint64_t>(s.log.size());
  for (const FaultEvent& e : s.log) {
    w.Put(e.time.ns);
    w.Put(static_cast<std::uint8_t>(e.kind));
    w.Put<std::uint8_t>(e.started ? 1 : 0);
  }
}

void LoadFaultState(core::StateReader& r, FaultScheduleState& s, std::string_view who) {
  if (!r.Expect("FLTS", "")) return;
  r.GetSpan(std::span<std::uint8_t>(s.phase), fmt::format("{}: fault phases", who));
  if (std::string why = PhaseError(s.phase, who); !why.empty()) return r.Fail(why);
  const auto n = r.Get<std::uint64_t>();
  if (std::string why = LogLengthError(n, s.phase.size(), who); !why.empty()) return r.Fail(why);
  s.log.clear();
  for (std::uint64_t i = 0; i < n && r.ok(); ++i) {
    FaultEvent e;
    e.time.ns = r.Get<std::int64_t>();
    const auto kind = r.Get<std::uint8_t>();
    const auto started = r.Get<std::uint8_t>();
    if (kind > static_cast<std::uint8_t>(FaultKind::kWheelFriction) || started > 1)
      return r.Fail(fmt::format("{}: fault log entry {} is not a fault event", who, i));
    e.kind = static_cast<FaultKind>(kind);
    e.started = started != 0;
    s.log.push_back(e);
  }
}

}  // namespace fast::devices
