#include "fast/devices/device.h"

#include <fmt/format.h>

#include <cmath>

namespace fast::devices {

void ParamChecker::AtLeast(const char* key, double v, double lo) {
  Require(v >= lo, key, fmt::format("must be >= {} (got {})", lo, v));
}
void ParamChecker::Above(const char* key, double v, double lo) {
  Require(v > lo, key, fmt::format("must be > {} (got {})", lo, v));
}
void ParamChecker::AtMost(const char* key, double v, double hi) {
  Require(v <= hi, key, fmt::format("must be <= {} (got {})", hi, v));
}
void ParamChecker::Finite(const char* key, double v) {
  Require(std::isfinite(v), key, fmt::format("must be finite (got {})", v));
}
void ParamChecker::Require(bool cond, const std::string& key, const std::string& why) {
  if (cond || !ok_) return;
  ok_ = false;
  error_ = Fail(key, why);
}
core::Error ParamChecker::Fail(const std::string& key, const std::string& why) const {
  return core::Error{fmt::format("{} '{}': {} {}", kind_, name_, key, why), core::JoinKey(key_prefix_, key)};
}

core::Result<int> ResolveConfig(const char* kind, const DeviceConfig& c, const dynamics::Model& m) {
  ParamChecker pc(kind, c.name, "config");
  pc.Require(!c.name.empty(), "name", "must not be empty");
  pc.Require(c.device_id < 65536, "device_id", fmt::format("must be < 65536 (got {})", c.device_id));
  pc.Require(c.spacecraft_id < 65536, "spacecraft_id",
             fmt::format("must be < 65536 (got {})", c.spacecraft_id));
  pc.Require(c.rate.divider >= 1, "rate.divider", fmt::format("must be >= 1 (got {})", c.rate.divider));
  pc.Require(c.rate.phase >= 0 && c.rate.phase < c.rate.divider, "rate.phase",
             fmt::format("must be in [0, divider = {}) (got {})", c.rate.divider, c.rate.phase));
  if (!pc.ok()) return pc.error();
  const int node = m.FindNode(c.node);
  if (node < 0) return pc.Fail("node", fmt::format("'{}' is not a node of the model", c.node));
  return node;
}

Vec3 GravityAt(const dynamics::Environment& env, const Vec3& r) {
  switch (env.kind) {
    case dynamics::Environment::Kind::kNone:
      return Vec3::Zero();
    case dynamics::Environment::Kind::kUniform:
      return env.g_W;
    case dynamics::Environment::Kind::kCentralBody: {
      const double rn = r.norm(), r2 = rn * rn;
      Vec3 g = -env.mu / (r2 * rn) * r;
      if (env.j2 != 0.0) {
        const double z2 = r.z() * r.z() / r2;
        const double k = -1.5 * env.j2 * env.mu * env.r_eq * env.r_eq / (r2 * r2 * rn);
        g += k * Vec3(r.x() * (1 - 5 * z2), r.y() * (1 - 5 * z2), r.z() * (3 - 5 * z2));
      }
      return g;
    }
  }
  return Vec3::Zero();
}

void RefreshDerivative(integrate::MultibodySystem& sys) {
  sys.NotifyInputsChanged();
}

std::string Device::who() const {
  return fmt::format("device '{}'", config_.name);
}

core::Status Device::CheckState(const DeviceState& s) const {
  const DeviceKindState mine = kind_state();
  if (s.kind.index() != mine.index())
    return core::Error{fmt::format("{}: refused a state of kind '{}' (its kind is '{}')", who(),
                                   KindName(s.kind), KindName(mine))};
  if (auto st = faults_.Check(s.faults, who()); !st.ok()) return st;
  return CheckKindState(s.kind);
}

core::Status Device::set_state(const DeviceState& s) {
  if (auto st = CheckState(s); !st.ok()) return st;
  fault_state_ = s.faults;  // copy-assigned: the log keeps its reserved capacity
  TakeKindState(s.kind);
  return {};
}

void Device::Save(core::StateWriter& w) const {
  w.Tag(state_code(), config_.name);
  const DeviceState s = state();
  SaveFaultState(w, s.faults);
  SaveKindState(w, s.kind);
}

void Device::Load(core::StateReader& r) {
  if (!r.Expect(state_code(), config_.name)) return;
  DeviceState s = state();  // the sizes the model fixes (fault phases, values)
  LoadFaultState(r, s.faults, who());
  if (!r.ok()) return;
  LoadKindState(r, s.kind, who());
  if (!r.ok()) return;
  if (auto st = set_state(s); !st.ok()) r.Fail(st.message());
}

std::vector<DeviceState> DeviceSet::state() const {
  std::vector<DeviceState> s;
  s.reserve(devices_.size());
  for (const auto& d : devices_) s.push_back(d->state());
  return s;
}

core::Status DeviceSet::CheckState(const std::vector<DeviceState>& s) const {
  if (s.size() != devices_.size())
    return core::Error{
        fmt::format("devices: {} states where the spacecraft has {} devices", s.size(), devices_.size())};
  for (std::size_t i = 0; i < s.size(); ++i)
    if (auto st = devices_[i]->CheckState(s[i]); !st.ok()) return st;
  return {};
}

core::Status DeviceSet::set_state(const std::vector<DeviceState>& s) {
  if (auto st = CheckState(s); !st.ok()) return st;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const core::Status st = devices_[i]->set_state(s[i]);
    FAST_CHECK(st.ok(), "a checked device state was refused");
  }
  return {};
}

void DeviceSet::Save(core::StateWriter& w) const {
  w.Tag("DEVS", "");
  w.Put<std::uint64_t>(devices_.size());
  for (const auto& d : devices_) d->Save(w);
}

void DeviceSet::Load(core::StateReader& r) {
  if (!r.Expect("DEVS", "")) return;
  const auto n = r.Get<std::uint64_t>();
  if (r.ok() && n != devices_.size())
    return r.Fail(
        fmt::format("devices: {} in the checkpoint where the spacecraft has {}", n, devices_.size()));
  for (const auto& d : devices_) {
    if (!r.ok()) return;
    d->Load(r);
  }
}

int DeviceSet::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  int n = 0;
  for (const auto& d : devices_) {
    if (!d->rate().Due(tick)) continue;
    n += d->Sample(sys, tick) ? 1 : 0;
  }
  return n;
}

void DeviceSet::PrepareStep(integrate::MultibodySystem& sys, std::int64_t tick) {
  bool changed = false;
  for (const auto& d : devices_) changed |= d->PrepareStep(sys, tick);
  if (changed) RefreshDerivative(sys);
}

}  // namespace fast::devices
