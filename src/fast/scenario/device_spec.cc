#include "fast/scenario/device_spec.h"

#include <algorithm>
#include <map>
#include <mutex>

#include "fast/scenario/device_internal.h"
#include "fast/scenario/internal.h"

namespace fast::scenario {

using detail::Num;

namespace {

// ---- Field tables: one list of (key, member) per stock kind drives reading, writing and
// comparing, so the three cannot disagree.

// Reads keys that are present into the members; leaves the others as they are.
struct FieldReader {
  const View& v;
  void operator()(std::string_view key, double& x) const { v.Read(key, x); }
  void operator()(std::string_view key, bool& x) const { v.Read(key, x); }
  void operator()(std::string_view key, Vec3& x) const { v.Read(key, x); }
  void operator()(std::string_view key, Mat3& x) const {
    View m = v.Get(key);
    if (auto r = m.Matrix(3, 3)) x = *r;
  }
  void operator()(std::string_view key, std::string& x) const { v.Read(key, x); }
  void operator()(std::string_view key, std::vector<devices::OutageWindow>& x) const {
    View s = v.Get(key);
    if (!s.present()) return;
    std::vector<devices::OutageWindow> out;
    for (const View& w : s.Items()) {
      if (!w.CheckMap()) continue;
      devices::OutageWindow o;
      w.Require("from_s");
      w.Require("to_s");
      const bool ok = w.ReadDuration("from_s", o.start) & w.ReadDuration("to_s", o.end);
      if (ok && !(o.start < o.end)) w.Error("expected from_s < to_s");
      out.push_back(o);
    }
    x = out;
  }
  template <typename F>
  void Sub(std::string_view key, F&& f) const {
    View c = v.Get(key);
    if (c.present() && !c.CheckMap()) return;
    FieldReader r{c};
    f(r);
  }
  void Require(std::string_view key) const { v.Require(key); }
};

// Emits every member as a key of the open mapping.
struct FieldWriter {
  YAML::Emitter& out;
  void operator()(std::string_view key, double x) const {
    out << YAML::Key << std::string(key) << YAML::Value << Num(x);
  }
  void operator()(std::string_view key, bool x) const {
    out << YAML::Key << std::string(key) << YAML::Value << x;
  }
  void operator()(std::string_view key, const Vec3& x) const {
    out << YAML::Key << std::string(key) << YAML::Value << YAML::Flow << YAML::BeginSeq << Num(x[0])
        << Num(x[1]) << Num(x[2]) << YAML::EndSeq;
  }
  void operator()(std::string_view key, const Mat3& x) const {
    out << YAML::Key << std::string(key) << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 3; ++i)
      out << YAML::Flow << YAML::BeginSeq << Num(x(i, 0)) << Num(x(i, 1)) << Num(x(i, 2)) << YAML::EndSeq;
    out << YAML::EndSeq;
  }
  void operator()(std::string_view key, const std::string& x) const {
    out << YAML::Key << std::string(key) << YAML::Value << YAML::DoubleQuoted << x;
  }
  void operator()(std::string_view key, const std::vector<devices::OutageWindow>& x) const {
    out << YAML::Key << std::string(key) << YAML::Value << YAML::BeginSeq;
    for (const auto& w : x) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "from_s" << YAML::Value << Num(w.start.seconds())
          << YAML::Key << "to_s" << YAML::Value << Num(w.end.seconds()) << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  template <typename F>
  void Sub(std::string_view key, F&& f) const {
    out << YAML::Key << std::string(key) << YAML::Value << YAML::BeginMap;
    f(*this);
    out << YAML::EndMap;
  }
  void Require(std::string_view) const {}
};

// Outage windows are written in seconds: back to the same nanosecond for windows within days.

template <typename V>
void GyroFields(V& v, auto& p) {
  v("bias_deg_per_h", p.bias_deg_per_h);
  v.Sub("noise", [&](auto& n) {
    n("arw_deg_per_rth", p.noise.arw_deg_per_rth);
    n("bias_instability_deg_per_h", p.noise.bias_instability_deg_per_h);
    n("bias_correlation_time_s", p.noise.bias_correlation_time_s);
    n("rrw_deg_per_h_rth", p.noise.rrw_deg_per_h_rth);
  });
  v("scale_factor_ppm", p.scale_factor_ppm);
  v("misalignment_rad", p.misalignment_rad);
  v("resolution_rad_s", p.resolution_rad_s);
  v("range_rad_s", p.range_rad_s);
}

template <typename V>
void AccelerometerFields(V& v, auto& p) {
  v("bias_m_s2", p.bias_m_s2);
  v.Sub("noise", [&](auto& n) {
    n("vrw_m_s2_per_rhz", p.noise.vrw_m_s2_per_rhz);
    n("bias_instability_m_s2", p.noise.bias_instability_m_s2);
    n("bias_correlation_time_s", p.noise.bias_correlation_time_s);
    n("arw_m_s3_per_rhz", p.noise.arw_m_s3_per_rhz);
  });
  v("scale_factor_ppm", p.scale_factor_ppm);
  v("misalignment_rad", p.misalignment_rad);
  v("resolution_m_s2", p.resolution_m_s2);
  v("range_m_s2", p.range_m_s2);
}

template <typename V>
void ImuFields(V& v, auto& p) {
  v.Sub("gyro", [&](auto& g) { GyroFields(g, p.gyro); });
  v.Sub("accelerometer", [&](auto& a) { AccelerometerFields(a, p.accelerometer); });
}

template <typename V>
void StarTrackerFields(V& v, auto& p) {
  v("cross_boresight_noise_arcsec", p.cross_boresight_noise_arcsec);
  v("about_boresight_noise_arcsec", p.about_boresight_noise_arcsec);
  v("bias_arcsec", p.bias_arcsec);
  v("outages", p.outages);
}

template <typename V>
void RelativeSensorFields(V& v, auto& p) {
  v("target_node", p.target_node);
  v("fixed_target", p.fixed_target);
  v("target_point_m", p.target_point_m);
  v("range_noise_m", p.range_noise_m);
  v("bearing_noise_rad", p.bearing_noise_rad);
  v("fov_half_angle_deg", p.fov_half_angle_deg);
  v("max_range_m", p.max_range_m);
}

template <typename V>
void OpticalMetrologyFields(V& v, auto& p) {
  v("target_node", p.target_node);
  v("noise_nm", p.noise_nm);
  v("bias_nm", p.bias_nm);
}

template <typename V>
void ReactionWheelFields(V& v, auto& p) {
  v("spin_axis", p.spin_axis);
  v.Require("inertia_kg_m2");
  v("inertia_kg_m2", p.inertia_kg_m2);
  v.Require("max_torque_N_m");
  v("max_torque_N_m", p.max_torque_N_m);
  v.Require("max_speed_rad_s");
  v("max_speed_rad_s", p.max_speed_rad_s);
  v("viscous_friction_N_m_s", p.viscous_friction_N_m_s);
  v("coulomb_friction_N_m", p.coulomb_friction_N_m);
  v("coulomb_smoothing_rad_s", p.coulomb_smoothing_rad_s);
  v("initial_speed_rad_s", p.initial_speed_rad_s);
}

template <typename V>
void ThrusterFields(V& v, auto& p) {
  v.Require("thrust_N");
  v("thrust_N", p.thrust_N);
  v.Require("isp_s");
  v("isp_s", p.isp_s);
  v("direction", p.direction);
  v("thrust_scale_error", p.thrust_scale_error);
  v("misalignment_rad", p.misalignment_rad);
  v("opening_delay_s", p.opening_delay_s);
  v("closing_delay_s", p.closing_delay_s);
  v("minimum_impulse_bit_N_s", p.minimum_impulse_bit_N_s);
  v("propellant_kg", p.propellant_kg);
}

// Visits the fields of whichever stock alternative `params` holds.
template <typename V, typename Params>
void VisitParams(V& v, Params& params) {
  std::visit(
      [&](auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, devices::GyroParams>) {
          GyroFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::AccelerometerParams>) {
          AccelerometerFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::ImuParams>) {
          ImuFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::StarTrackerParams>) {
          StarTrackerFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::RelativeSensorParams>) {
          RelativeSensorFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::OpticalMetrologyParams>) {
          OpticalMetrologyFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::ReactionWheelParams>) {
          ReactionWheelFields(v, p);
        } else if constexpr (std::is_same_v<T, devices::ThrusterParams>) {
          ThrusterFields(v, p);
        }
      },
      params);
}

const std::vector<std::string> kStockKinds = {"gyro",           "accelerometer",   "imu",
                                              "star_tracker",   "relative_sensor", "optical_metrology",
                                              "reaction_wheel", "thruster"};

DeviceParams StockDefault(int i) {
  switch (i) {
    case 0:
      return devices::GyroParams{};
    case 1:
      return devices::AccelerometerParams{};
    case 2:
      return devices::ImuParams{};
    case 3:
      return devices::StarTrackerParams{};
    case 4:
      return devices::RelativeSensorParams{};
    case 5:
      return devices::OpticalMetrologyParams{};
    case 6:
      return devices::ReactionWheelParams{};
    default:
      return devices::ThrusterParams{};
  }
}

struct Registry {
  std::mutex mu;
  std::map<std::string, DeviceFactory> custom;
};
Registry& TheRegistry() {
  static Registry r;
  return r;
}

std::optional<DeviceFactory> FindCustom(const std::string& kind) {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mu);
  auto it = r.custom.find(kind);
  if (it == r.custom.end()) return std::nullopt;
  return it->second;
}

bool IsRelative(const std::string& kind) {
  return kind == "relative_sensor" || kind == "optical_metrology";
}

// Accepts any target (validation at load: targets are resolved by the scenario loader).
class AnyTarget final : public devices::RelativeStateSource {
 public:
  core::Result<int> ResolveNode(std::uint32_t, const std::string&) const override { return 0; }
  bool Query(std::uint32_t, int, core::SimTime, devices::RemoteNodeState*) override { return false; }
};

// Reports a device layer's refusal at the node of the entry its key names (the nearest present
// one), with the device's message.
void ReportDeviceError(const View& entry, const core::Error& error) {
  entry.Find(detail::EntryKey(entry, error.key)).Error(error.message);
}

}  // namespace

// ---- Registry ----

const std::vector<std::string>& StockDeviceKinds() {
  return kStockKinds;
}

core::Status RegisterDeviceKind(const std::string& name, DeviceFactory factory) {
  if (name.empty()) return core::Error{"device kind: the name must not be empty"};
  if (!factory) return core::Error{fmt::format("device kind '{}': no factory", name)};
  if (std::find(kStockKinds.begin(), kStockKinds.end(), name) != kStockKinds.end()) {
    return core::Error{fmt::format("device kind '{}' is a stock kind", name)};
  }
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mu);
  if (!r.custom.emplace(name, std::move(factory)).second) {
    return core::Error{fmt::format("device kind '{}' is already registered", name)};
  }
  return {};
}

std::vector<std::string> DeviceKindNames() {
  std::vector<std::string> names = kStockKinds;
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mu);
  for (const auto& [k, f] : r.custom) names.push_back(k);
  return names;
}

bool IsDeviceKind(const std::string& name) {
  return std::find(kStockKinds.begin(), kStockKinds.end(), name) != kStockKinds.end() ||
         FindCustom(name).has_value();
}

std::vector<devices::FaultKind> FaultKindsFor(const std::string& kind) {
  using devices::FaultKind;
  if (kind == "gyro" || kind == "accelerometer" || kind == "imu") {
    return {FaultKind::kSensorStuck, FaultKind::kBiasStep, FaultKind::kNoiseIncrease, FaultKind::kDropout};
  }
  if (kind == "star_tracker" || kind == "relative_sensor") {
    return {FaultKind::kDropout, FaultKind::kNoiseIncrease, FaultKind::kBiasStep};
  }
  if (kind == "optical_metrology") {
    return {FaultKind::kDropout, FaultKind::kNoiseIncrease, FaultKind::kBiasStep, FaultKind::kSensorStuck};
  }
  if (kind == "thruster")
    return {FaultKind::kThrusterStuckOn, FaultKind::kThrusterStuckOff, FaultKind::kThrustDegraded};
  if (kind == "reaction_wheel") return {FaultKind::kWheelFailed, FaultKind::kWheelFriction};
  std::vector<devices::FaultKind> all;
  for (int i = 0; i <= static_cast<int>(FaultKind::kWheelFriction); ++i)
    all.push_back(static_cast<FaultKind>(i));
  return all;
}

// ---- Reading and writing entries ----

namespace detail {

std::string EntryKey(const View& entry, const std::string& key) {
  const auto steps = detail::SplitKey(key);
  if (steps.empty() || steps[0].key != "config") return key;
  if (steps.size() < 2) return "";
  const std::string& member = steps[1].key;
  if (member == "name" || member == "node" || member == "device_id") return member;
  if (member == "rate") {
    if (steps.size() > 2 && steps[2].key == "phase") return "rate_phase";
    return entry.Has("rate_hz") ? "rate_hz" : "rate_divider";
  }
  return "";
}

bool ReadDeviceEntry(const View& e, int index, DeviceSpec& d, bool override_layer) {
  if (!e.CheckMap()) return false;
  if (!override_layer) {
    e.Require("name");
    e.Require("kind");
    e.Require("node");
    d.config.device_id = static_cast<std::uint32_t>(index + 1);
  }
  e.Read("name", d.config.name);
  e.Read("node", d.config.node);
  e.Read("device_id", d.config.device_id, 0, 65535);
  e.ReadRate("rate", d.config.rate);
  e.Read("enabled", d.enabled);
  View k = e.Get("kind");
  if (!override_layer && k.present()) {
    auto kind = k.String();
    if (!kind) {
      e.AllowAnyKeys();
      return false;
    }
    if (!IsDeviceKind(*kind)) {
      const auto names = DeviceKindNames();
      std::string list;
      for (size_t i = 0; i < names.size(); ++i) list += (i ? ", " : "") + names[i];
      const std::string s = Suggest(*kind, names);
      k.Error(fmt::format("unknown device kind '{}'{} (known kinds: {})", *kind,
                          s.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", s), list));
      e.AllowAnyKeys();
      return false;
    }
    d.kind = *kind;
    const auto it = std::find(kStockKinds.begin(), kStockKinds.end(), d.kind);
    d.params = it != kStockKinds.end() ? StockDefault(static_cast<int>(it - kStockKinds.begin()))
                                       : DeviceParams(CustomDeviceParams{});
  }
  if (d.kind.empty()) {
    e.AllowAnyKeys();
    return false;
  }
  if (IsRelative(d.kind)) e.Read("target_spacecraft", d.target_spacecraft);
  if (std::holds_alternative<CustomDeviceParams>(d.params)) {
    auto factory = FindCustom(d.kind);
    FAST_CHECK(factory.has_value(), "custom kind vanished from the registry");
    core::Result<DeviceMaker> maker = core::Error{""};
    try {
      maker = (*factory)(e);
    } catch (const std::exception& ex) {
      maker = core::Error{fmt::format("device kind '{}': factory threw: {}", d.kind, ex.what())};
    }
    if (!maker.ok()) {
      if (!maker.error().message.empty()) e.Error(maker.error().message);
      return false;
    }
    std::get<CustomDeviceParams>(d.params).make = *maker;
  } else {
    FieldReader r{e};
    VisitParams(r, d.params);
  }
  d.source = e;
  return true;
}

void WriteDeviceFields(YAML::Emitter& out, const DeviceSpec& d) {
  if (std::holds_alternative<CustomDeviceParams>(d.params)) {
    // Opaque: re-emit the entry's own keys as read (common keys are written by the caller).
    static const std::vector<std::string> kCommon = {"name",    "kind",         "node",       "device_id",
                                                     "rate_hz", "rate_divider", "rate_phase", "enabled"};
    const YAML::Node m = Merged(d.source);
    if (m.IsMap()) {
      for (auto it = m.begin(); it != m.end(); ++it) {
        const std::string k = it->first.Scalar();
        if (std::find(kCommon.begin(), kCommon.end(), k) != kCommon.end()) continue;
        out << YAML::Key << k << YAML::Value << it->second;
      }
    }
    return;
  }
  if (IsRelative(d.kind) && !d.target_spacecraft.empty()) {
    out << YAML::Key << "target_spacecraft" << YAML::Value << YAML::DoubleQuoted << d.target_spacecraft;
  }
  FieldWriter w{out};
  VisitParams(w, d.params);
}

std::string ParamsText(const DeviceSpec& d) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  WriteDeviceFields(out, d);
  out << YAML::EndMap;
  return out.c_str();
}

void ValidateDevice(const View& entry, const DeviceSpec& spec, const dynamics::Model& model) {
  if (!spec.enabled) return;
  AnyTarget any;
  auto dev = CreateDevice(spec, model, nullptr, 0, 0, &any);
  if (!dev.ok()) ReportDeviceError(entry, dev.error());
}

}  // namespace detail

bool operator==(const DeviceSpec& a, const DeviceSpec& b) {
  if (a.kind != b.kind || a.enabled != b.enabled || a.target_spacecraft != b.target_spacecraft) return false;
  const auto& x = a.config;
  const auto& y = b.config;
  if (x.name != y.name || x.node != y.node || x.device_id != y.device_id ||
      x.rate.divider != y.rate.divider || x.rate.phase != y.rate.phase) {
    return false;
  }
  if (a.params.index() != b.params.index()) return false;
  if (std::holds_alternative<CustomDeviceParams>(a.params)) return true;
  return detail::ParamsText(a) == detail::ParamsText(b);
}

// ---- Creation ----

core::Result<std::shared_ptr<devices::Device>> CreateDevice(
    const DeviceSpec& spec, const dynamics::Model& model, integrate::MultibodySystem* system,
    std::uint64_t run_seed, std::uint32_t spacecraft_id, devices::RelativeStateSource* relative_source) {
  devices::DeviceConfig config = spec.config;
  config.run_seed = run_seed;
  config.spacecraft_id = spacecraft_id;
  using R = core::Result<std::shared_ptr<devices::Device>>;
  auto up = [](auto r) -> R {
    if (!r.ok()) return r.error();
    return std::shared_ptr<devices::Device>(*r);
  };
  return std::visit(
      [&](const auto& p0) -> R {
        using T = std::decay_t<decltype(p0)>;
        if constexpr (std::is_same_v<T, CustomDeviceParams>) {
          if (!p0.make)
            return core::Error{fmt::format("device '{}': kind '{}' has no maker", config.name, spec.kind)};
          return p0.make(DeviceMakeArgs{model, config, system, relative_source});
        } else {
          T p = p0;
          p.config = config;
          if constexpr (std::is_same_v<T, devices::GyroParams>) {
            return up(devices::Gyro::Create(model, p));
          } else if constexpr (std::is_same_v<T, devices::AccelerometerParams>) {
            return up(devices::Accelerometer::Create(model, p));
          } else if constexpr (std::is_same_v<T, devices::ImuParams>) {
            return up(devices::Imu::Create(model, p));
          } else if constexpr (std::is_same_v<T, devices::StarTrackerParams>) {
            return up(devices::StarTracker::Create(model, p));
          } else if constexpr (std::is_same_v<T, devices::RelativeSensorParams>) {
            return up(devices::RelativeSensor::Create(model, p, relative_source));
          } else if constexpr (std::is_same_v<T, devices::OpticalMetrologyParams>) {
            return up(devices::OpticalMetrology::Create(model, p, relative_source));
          } else if constexpr (std::is_same_v<T, devices::ReactionWheelParams>) {
            auto r = devices::ReactionWheel::Create(model, p);
            if (r.ok() && system) (*r)->Attach(*system);
            return up(std::move(r));
          } else {
            auto r = devices::Thruster::Create(model, p);
            if (r.ok() && system) (*r)->Attach(*system);
            return up(std::move(r));
          }
        }
      },
      spec.params);
}

core::Result<std::vector<std::shared_ptr<devices::Device>>> CreateDevices(
    const std::vector<DeviceSpec>& specs, integrate::MultibodySystem& system, std::uint64_t run_seed,
    std::uint32_t spacecraft_id, devices::DeviceSet& set, devices::RelativeStateSource* relative_source) {
  std::vector<std::shared_ptr<devices::Device>> made;
  for (const DeviceSpec& s : specs) {
    if (!s.enabled) continue;
    auto d = CreateDevice(s, system.model(), &system, run_seed, spacecraft_id, relative_source);
    if (!d.ok()) return d.error();
    made.push_back(*d);
  }
  for (auto& d : made) set.Add(d);
  return made;
}

}  // namespace fast::scenario
