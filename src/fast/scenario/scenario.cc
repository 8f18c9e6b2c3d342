#include "fast/scenario/scenario.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <numbers>

#include "fast/scenario/device_internal.h"
#include "fast/scenario/internal.h"
#include "fast/scenario/vehicle_internal.h"
#include "fast/spacecraft/isc_links.h"

namespace fast::scenario {

using detail::Access;
using detail::Num;

// ---- Small members ----

dynamics::Environment EnvironmentSpec::ToEnvironment() const {
  switch (kind) {
    case Kind::kUniform:
      return dynamics::Environment::Uniform(g_m_s2);
    case Kind::kCentralBody:
      return dynamics::Environment::CentralBody(mu_m3_s2, j2, r_eq_m);
    default:
      return dynamics::Environment::None();
  }
}

sclk::SclkParams ClockSpec::ToSclkParams() const {
  sclk::SclkParams p;
  p.offset = core::SimTime{std::llround(offset_ms * 1e6)};
  p.drift_ppm = drift_ppm;
  p.max_drift_ppm = max_drift_ppm;
  p.jitter_rms = core::SimTime{std::llround(jitter_us * 1e3)};
  for (const auto& s : steps) {
    p.steps.push_back({core::SimTime::FromSeconds(s.at_s), core::SimTime{std::llround(s.delta_ms * 1e6)}});
  }
  return p;
}

devices::Fault FaultSpec::ToFault() const {
  devices::Fault f;
  f.kind = kind;
  f.start = core::SimTime::FromSeconds(at_s);
  if (until_s) f.end = core::SimTime::FromSeconds(*until_s);
  f.value = value;
  f.factor = factor;
  return f;
}

bool IscLinkSpec::Covers(const std::string& a, const std::string& b) const {
  return a != b && (from == "all" || from == a) && (to == "all" || to == b);
}

const DeviceSpec* SpacecraftSpec::FindDevice(const std::string& n) const {
  for (const auto& d : devices) {
    if (d.config.name == n) return &d;
  }
  return nullptr;
}

int FormationSpec::FindSpacecraft(const std::string& n) const {
  for (size_t i = 0; i < spacecraft.size(); ++i) {
    if (spacecraft[i].name == n) return static_cast<int>(i);
  }
  return -1;
}

namespace {
bool SameVector(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && (a.size() == 0 || a == b);
}
}  // namespace

bool operator==(const JointStateSpec& a, const JointStateSpec& b) {
  return a.joint == b.joint && SameVector(a.q, b.q) && SameVector(a.u, b.u);
}

bool operator==(const SpacecraftSpec& a, const SpacecraftSpec& b) {
  return a.name == b.name && a.id == b.id && a.vehicle_file == b.vehicle_file && a.initial == b.initial &&
         SameVector(a.q0, b.q0) && SameVector(a.u0, b.u0) && a.devices == b.devices && a.clock == b.clock &&
         a.fsw == b.fsw;
}

bool FormationSpec::operator==(const FormationSpec& o) const {
  return name == o.name && description == o.description && duration_s == o.duration_s && seed == o.seed &&
         environment == o.environment && timing == o.timing && integrator == o.integrator &&
         spacecraft == o.spacecraft && isc == o.isc && faults == o.faults && telemetry == o.telemetry &&
         formation == o.formation;
}

std::vector<Vec3> FormationPlanSpec::Reference(double t) const {
  double theta = 0;
  std::vector<Vec3> s = slots;
  for (const ManoeuvreSpec& m : manoeuvres) {
    if (t <= m.at_s) break;
    const double tau = std::min(1.0, (t - m.at_s) / m.duration_s);
    const double p = 0.5 * (1.0 - std::cos(std::numbers::pi * tau));
    if (m.kind == ManoeuvreSpec::Kind::kRotate) {
      theta += m.angle_deg * std::numbers::pi / 180.0 * p;
    } else {
      for (size_t i = 0; i < s.size() && i < m.slots.size(); ++i) s[i] += (m.slots[i] - s[i]) * p;
    }
  }
  const double c = std::cos(theta), sn = std::sin(theta);
  std::vector<Vec3> out(s.size());
  for (size_t i = 0; i < s.size(); ++i)
    out[i] = centre_m + Vec3(c * s[i].x() - sn * s[i].y(), sn * s[i].x() + c * s[i].y(), s[i].z());
  return out;
}

// ---- Reading ----

namespace detail {

std::string ClockKey(const std::string& sclk_key) {
  const auto steps = detail::SplitKey(sclk_key);
  if (steps.empty()) return "";
  const std::string& k = steps[0].key;
  if (k == "offset") return "offset_ms";
  if (k == "drift_ppm") return "drift_ppm";
  if (k == "max_drift_ppm") return "max_drift_ppm";
  if (k == "jitter_rms") return "jitter_us";
  if (k == "steps") {
    if (steps.size() < 2 || steps[1].index < 0) return "steps";
    const std::string item = fmt::format("steps[{}]", steps[1].index);
    if (steps.size() < 3) return item;
    if (steps[2].key == "at") return item + ".at_s";
    if (steps[2].key == "delta") return item + ".delta_ms";
    return item;
  }
  return "";
}

std::string FaultKey(const std::string& fault_key) {
  if (fault_key == "kind" || fault_key == "value" || fault_key == "factor") return fault_key;
  if (fault_key == "start") return "at_s";
  if (fault_key == "end") return "until_s";
  return "";
}

std::string IscKey(const std::string& link_key) {
  const auto steps = detail::SplitKey(link_key);
  if (steps.empty()) return "";
  const std::string& k = steps[0].key;
  if (k == "delay") return "delay_ms";
  if (k == "jitter") return "jitter_ms";
  if (k == "dropouts" || k == "delay_bursts") {
    if (steps.size() < 2 || steps[1].index < 0) return k;
    const std::string item = fmt::format("{}[{}]", k, steps[1].index);
    return steps.size() >= 3 && steps[2].key == "extra" ? item + ".extra_ms" : item;
  }
  for (const char* same : {"drop_probability", "gilbert_elliott", "max_bytes", "max_rate_hz", "data_rate_bps",
                           "frame_overhead_bytes", "queue_bytes"})
    if (k == same) return link_key;
  return "";
}

}  // namespace detail

namespace {

const std::vector<std::string> kEnvKinds = {"none", "uniform", "central_body"};
const std::vector<std::string> kModes = {"lockstep", "realtime"};
const std::vector<std::string> kTimings = {"global", "local"};
const std::vector<std::string> kArchs = {"native", "ppc"};
const std::vector<std::string> kHosts = {"thread", "process"};
const std::vector<std::string> kClockSources = {"synthetic", "host"};
const std::vector<std::string> kTimebases = {"monotonic", "realtime", "monotonic_raw"};
const std::vector<std::string> kMethods = {"euler", "rk4", "cvode"};
const std::vector<std::string> kCvodeMethods = {"adams", "bdf"};
const std::vector<std::string> kManoeuvres = {"rotate", "reconfigure"};
const std::vector<std::string> kTriads = {"gyro", "accelerometer"};

std::vector<std::string> FaultKindNames() {
  std::vector<std::string> n;
  for (int i = 0; i <= static_cast<int>(devices::FaultKind::kWheelFriction); ++i) {
    n.emplace_back(devices::FaultKindName(static_cast<devices::FaultKind>(i)));
  }
  return n;
}

std::string DidYouMean(const std::string& word, const std::vector<std::string>& names) {
  const std::string s = Suggest(word, names);
  return s.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", s);
}

// A duration in seconds that must be a whole number of ticks (1 ms).
bool ReadWholeMs(const View& v, std::string_view key, double& out) {
  View x = v.Get(key);
  auto s = x.Number();
  if (!s) return false;
  // Simulated time is a count of nanoseconds in 64 bits (core::SimTime): about 292 years.
  if (std::abs(*s) > kMaxTimeSeconds) {
    x.Error(fmt::format("expected at most {:g} s (simulated time counts nanoseconds in 64 bits), got {}",
                        kMaxTimeSeconds, x.text()));
    return false;
  }
  const double ms = *s * 1e3;
  if (std::abs(ms - std::round(ms)) > 1e-6) {
    x.Error(fmt::format("expected a whole number of 1 ms ticks, got {}", x.text()));
    return false;
  }
  out = *s;
  return true;
}

bool ReadNonNegative(const View& v, std::string_view key, double& out) {
  double x = out;
  if (!v.Read(key, x)) return false;
  if (x < 0) {
    v.ErrorAt(key, fmt::format("expected a number >= 0, got {}", v.Get(key).text()));
    return false;
  }
  out = x;
  return true;
}

bool ReadProbability(const View& v, std::string_view key, double& out) {
  double x = out;
  if (!v.Read(key, x)) return false;
  if (!(x >= 0 && x <= 1)) {
    v.ErrorAt(key, fmt::format("expected a probability in [0, 1], got {}", v.Get(key).text()));
    return false;
  }
  out = x;
  return true;
}

// `from_s` and `to_s` of a map (both required): a span [from, to) of true time, 0 <= from < to.
void ReadSpan(const View& w, double& from_s, double& to_s) {
  w.Require("from_s");
  w.Require("to_s");
  if (w.Read("from_s", from_s) & w.Read("to_s", to_s)) {
    if (from_s < 0) w.ErrorAt("from_s", fmt::format("expected a time >= 0, got {}", w.Get("from_s").text()));
    if (!(from_s < to_s)) w.Error("expected from_s < to_s");
  }
}

std::vector<WindowSpec> ReadWindows(const View& s) {
  std::vector<WindowSpec> out;
  for (const View& w : s.Items()) {
    if (!w.CheckMap()) continue;
    WindowSpec x;
    ReadSpan(w, x.from_s, x.to_s);
    out.push_back(x);
  }
  return out;
}

std::vector<DelayBurstSpec> ReadDelayBursts(const View& s) {
  std::vector<DelayBurstSpec> out;
  for (const View& w : s.Items()) {
    if (!w.CheckMap()) continue;
    DelayBurstSpec x;
    ReadSpan(w, x.from_s, x.to_s);
    w.Require("extra_ms");
    ReadNonNegative(w, "extra_ms", x.extra_ms);
    out.push_back(x);
  }
  return out;
}

struct Loader {
  Document doc;
  FormationSpec spec;
  std::string dir;  // of the scenario file
  struct VehicleEntry {
    std::shared_ptr<VehicleSpec> vehicle;
    std::shared_ptr<dynamics::Model> model;
    bool ok = false;
  };
  std::map<std::string, VehicleEntry> vehicles;
  std::vector<View> sc_views;
  std::vector<bool> sc_ok;  // vehicle loaded

  void ReadEnvironment(const View& e) {
    if (!e.present() || !e.CheckMap()) return;
    EnvironmentSpec& env = spec.environment;
    if (auto k = e.Get("kind").Enum(kEnvKinds)) env.kind = static_cast<EnvironmentSpec::Kind>(*k);
    if (env.kind == EnvironmentSpec::Kind::kUniform) e.Read("g_m_s2", env.g_m_s2);
    ReadNonNegative(e, "wall_radius_m", env.wall_radius_m);
    if (env.kind == EnvironmentSpec::Kind::kCentralBody) {
      if (e.Read("mu_m3_s2", env.mu_m3_s2) && !(env.mu_m3_s2 > 0)) {
        e.ErrorAt("mu_m3_s2", fmt::format("expected a positive number, got {}", e.Get("mu_m3_s2").text()));
      }
      e.Read("j2", env.j2);
      if (e.Read("r_eq_m", env.r_eq_m) && !(env.r_eq_m > 0)) {
        e.ErrorAt("r_eq_m", fmt::format("expected a positive number, got {}", e.Get("r_eq_m").text()));
      }
    }
  }

  void ReadTiming(const View& t) {
    if (!t.present() || !t.CheckMap()) return;
    TimingSpec& ts = spec.timing;
    if (auto m = t.Get("mode").Enum(kModes)) ts.mode = static_cast<TimingSpec::Mode>(*m);
    if (auto m = t.Get("timing").Enum(kTimings)) ts.timing = static_cast<TimingSpec::Timing>(*m);
    View tick = t.Get("tick_ms");
    if (auto v = tick.Number(); v && *v != 1.0) {
      tick.Error(fmt::format("expected 1 (the tick is fixed at 1 ms), got {}", tick.text()));
    }
    devices::Rate r{ts.rti_divider, 0};
    if (t.ReadRate("rti_rate", r, false)) ts.rti_divider = r.divider;
    View pps = t.Get("pps");
    if (pps.present() && pps.CheckMap()) {
      pps.Read("enabled", ts.pps);
      if (ReadWholeMs(pps, "period_s", ts.pps_period_s) && !(ts.pps_period_s > 0)) {
        pps.ErrorAt("period_s",
                    fmt::format("expected a positive period, got {}", pps.Get("period_s").text()));
      }
      if (pps.Read("max_rate_error", ts.pps_max_rate_error) && !(ts.pps_max_rate_error > 0)) {
        pps.ErrorAt("max_rate_error",
                    fmt::format("expected a fraction > 0, got {}", pps.Get("max_rate_error").text()));
      }
    }
  }

  void ReadClock(const View& c, ClockSpec& clock) {
    if (!c.present() || !c.CheckMap()) return;
    c.Read("offset_ms", clock.offset_ms);
    c.Read("drift_ppm", clock.drift_ppm);
    c.Read("max_drift_ppm", clock.max_drift_ppm);
    ReadNonNegative(c, "jitter_us", clock.jitter_us);
    for (const View& s : c.Get("steps").Items()) {
      if (!s.CheckMap()) continue;
      ClockStepSpec st;
      s.Require("at_s");
      s.Require("delta_ms");
      if (s.Read("at_s", st.at_s) && st.at_s < 0) {
        s.ErrorAt("at_s", fmt::format("expected a time >= 0, got {}", s.Get("at_s").text()));
      }
      s.Read("delta_ms", st.delta_ms);
      clock.steps.push_back(st);
    }
    if (auto src = c.Get("source").Enum(kClockSources)) clock.host.on = *src == 1;
    if (auto tb = c.Get("timebase").Enum(kTimebases))
      clock.host.timebase = static_cast<sclk::HostTimebase>(*tb);
    c.Read("ntp_compensation", clock.host.ntp_compensation);
    if (!clock.host.on) {
      for (const char* k : {"timebase", "ntp_compensation"})
        if (c.Get(k).present()) c.ErrorAt(k, "applies only to a clock with source: host");
    } else if (clock.host.ntp_compensation && clock.host.timebase != sclk::HostTimebase::kMonotonicRaw) {
      c.ErrorAt(
          "ntp_compensation",
          "needs timebase: monotonic_raw (the kernel already slews CLOCK_MONOTONIC and CLOCK_REALTIME by "
          "NTP's frequency correction)");
    }
    if (!doc.ok()) return;
    auto made = sclk::Sclk::Create(clock.ToSclkParams(), devices::StreamKey{});
    if (!made.ok()) c.Find(detail::ClockKey(made.error().key)).Error(made.error().message);
  }

  void ReadFsw(const View& f, FswSpec& fsw) {
    if (!f.present() || !f.CheckMap()) return;
    f.Require("program");
    f.Read("program", fsw.program);
    if (auto a = f.Get("arch").Enum(kArchs)) fsw.arch = static_cast<FswSpec::Arch>(*a);
    f.Read("interface", fsw.interface);
    if (auto h = f.Get("host").Enum(kHosts)) fsw.host = static_cast<FswSpec::Host>(*h);
    View rates = f.Get("rates_hz");
    if (rates.present() && rates.CheckMap()) {
      for (const std::string& k : rates.Keys()) {
        View v = rates.Get(k);
        auto hz = v.Number();
        if (!hz) continue;
        const double ticks = 1000.0 / *hz, whole = std::round(ticks);
        if (!(*hz > 0) || *hz > 1000 || std::abs(ticks - whole) > 1e-9 * whole) {
          v.Error(
              fmt::format("expected a rate whose period is a whole number of 1 ms ticks (1000 / hz an "
                          "integer: 1000, 500, "
                          "250, 200, 100, 50, ... Hz), got {}",
                          v.text()));
          continue;
        }
        fsw.rate_dividers[k] = static_cast<int>(whole);
      }
    }
    View p = f.Get("parameters");
    if (p.present()) fsw.parameters = ToTree(p);
  }

  VehicleEntry* Vehicle(const View& v, const std::string& rel) {
    std::filesystem::path p(rel);
    if (p.is_relative()) p = std::filesystem::path(dir) / p;
    const std::string shown = p.lexically_normal().string();
    const std::string key = detail::NormalPath(shown);
    auto it = vehicles.find(key);
    if (it != vehicles.end()) return &it->second;
    VehicleEntry& e = vehicles[key];
    auto vdoc = Document::Load(shown);
    if (!vdoc.ok()) {
      v.Error(fmt::format("cannot read vehicle file '{}': {}", shown, vdoc.error().message));
      return &e;
    }
    auto vs = std::make_shared<VehicleSpec>();
    detail::ReadVehicle(*vdoc, *vs);
    const core::Status st = vdoc->Finish();
    if (!st.ok()) {
      for (const Diagnostic& d : vdoc->diagnostics()) doc.AddDiagnostic(d);
      v.Error(fmt::format("vehicle file '{}' has errors", shown));
      return &e;
    }
    vs->file = key;
    auto m = CompileModel(*vs, spec.environment.ToEnvironment());
    if (!m.ok()) {
      v.Error(fmt::format("vehicle '{}' in this environment: {}", shown, m.error().message));
      return &e;
    }
    e.vehicle = vs;
    e.model = std::make_shared<dynamics::Model>(std::move(*m));
    e.ok = true;
    return &e;
  }

  void ReadInitial(const View& in, SpacecraftSpec& sc) {
    InitialStateSpec& is = sc.initial;
    if (!in.present() || !in.CheckMap()) {
      in.Get("joints").AllowAnyKeys();
      return;
    }
    in.Read("position_m", is.position_m);
    const int att = in.OneOf({"attitude", "attitude_euler_deg"}, false);
    if (att == 0) {
      in.ReadQuaternion("attitude", is.attitude);
    } else if (att == 1) {
      if (auto e = in.Get("attitude_euler_deg").Vector3()) {
        const Vec3 a = *e * (std::numbers::pi / 180.0);
        is.attitude = math::RotToQuat(math::RotZ(a[2]) * math::RotY(a[1]) * math::RotX(a[0]));
      }
    }
    in.Read("velocity_m_s", is.velocity_m_s);
    in.Read("angular_rate_rad_s", is.angular_rate_rad_s);
    View joints = in.Get("joints");
    if (joints.present() && joints.CheckMap()) {
      for (const std::string& name : joints.Keys()) {
        View j = joints.Get(name);
        JointStateSpec js;
        js.joint = name;
        if (!j.CheckMap()) continue;
        if (auto q = j.Get("q").Vector(-1)) js.q = *q;
        if (auto u = j.Get("u").Vector(-1)) js.u = *u;
        is.joints.push_back(js);
      }
    }
  }

  // The initial state on the model: the root joint from position/attitude/velocity/rate, then the
  // named joints.
  void ResolveInitial(const View& in, SpacecraftSpec& sc, const VehicleSpec& veh) {
    const dynamics::Model& m = *sc.model;
    sc.q0 = m.ZeroQ();
    sc.u0 = Eigen::VectorXd::Zero(m.nu());
    const InitialStateSpec& is = sc.initial;
    const dynamics::Body& root = m.body(0);
    const Mat3 R = math::QuatToRot(is.attitude);
    const bool has_p = !is.position_m.isZero(0), has_a = !R.isIdentity(0), has_v = !is.velocity_m_s.isZero(0),
               has_w = !is.angular_rate_rad_s.isZero(0);
    const int qi = root.q_index, ui = root.u_index;
    std::string root_joint = root.name;
    for (const auto& j : veh.joints) {
      if (j.body == root.name) root_joint = j.name;
    }
    auto refuse = [&](const char* key, const std::string& why) {
      View v = in.Get(key);
      if (std::string(key) == "attitude" && !v.present()) v = in.Get("attitude_euler_deg");
      v.Error(
          fmt::format("the root joint '{}' is {} {}", root_joint, dynamics::JointTypeName(root.joint), why));
    };
    switch (root.joint) {
      case dynamics::JointType::kFree:
        sc.q0.segment<4>(qi) = is.attitude;
        sc.q0.segment<3>(qi + 4) = is.position_m;
        sc.u0.segment<3>(ui) = is.angular_rate_rad_s;
        sc.u0.segment<3>(ui + 3) = R.transpose() * is.velocity_m_s;
        break;
      case dynamics::JointType::kPlanar: {
        if (std::abs(is.position_m.z()) > 0) refuse("position_m", "(x, y in the floor plane): z must be 0");
        if (std::abs(R(2, 2) - 1.0) > 1e-12) refuse("attitude", "(rotation about z only)");
        if (std::abs(is.velocity_m_s.z()) > 0) refuse("velocity_m_s", "(in the floor plane): z must be 0");
        if (is.angular_rate_rad_s.head<2>().norm() > 0) {
          refuse("angular_rate_rad_s", "(rotation about z only): x and y must be 0");
        }
        sc.q0[qi] = is.position_m.x();
        sc.q0[qi + 1] = is.position_m.y();
        sc.q0[qi + 2] = std::atan2(R(1, 0), R(0, 0));
        sc.u0[ui] = is.velocity_m_s.x();
        sc.u0[ui + 1] = is.velocity_m_s.y();
        sc.u0[ui + 2] = is.angular_rate_rad_s.z();
        break;
      }
      case dynamics::JointType::kTranslation:
        if (has_a) refuse("attitude", "(translation only)");
        if (has_w) refuse("angular_rate_rad_s", "(translation only)");
        sc.q0.segment<3>(qi) = is.position_m;
        sc.u0.segment<3>(ui) = is.velocity_m_s;
        break;
      case dynamics::JointType::kBall:
        if (has_p) refuse("position_m", "(rotation only)");
        if (has_v) refuse("velocity_m_s", "(rotation only)");
        sc.q0.segment<4>(qi) = is.attitude;
        sc.u0.segment<3>(ui) = is.angular_rate_rad_s;
        break;
      default:
        if (has_p) refuse("position_m", "(set its coordinates under joints)");
        if (has_a) refuse("attitude", "(set its coordinates under joints)");
        if (has_v) refuse("velocity_m_s", "(set its coordinates under joints)");
        if (has_w) refuse("angular_rate_rad_s", "(set its coordinates under joints)");
        break;
    }
    View joints = in.Get("joints");
    std::vector<std::string> names;
    for (const auto& j : veh.joints) names.push_back(j.name);
    for (const JointStateSpec& js : is.joints) {
      View jv = joints.Get(js.joint);
      const JointInfo* info = veh.FindJoint(js.joint);
      if (!info) {
        jv.Error(fmt::format("unknown joint '{}' of vehicle '{}'{}", js.joint, veh.name,
                             DidYouMean(js.joint, names)));
        continue;
      }
      const dynamics::Body& b = m.body(m.FindBody(info->body));
      auto check = [&](const char* key, const Eigen::VectorXd& x, int n) {
        if (!jv.Has(key)) return false;
        if (x.size() != n) {
          jv.ErrorAt(key, fmt::format("expected {} values for a {} joint, got {}", n,
                                      dynamics::JointTypeName(b.joint), x.size()));
          return false;
        }
        return true;
      };
      if (check("q", js.q, b.nq_joint)) {
        Eigen::VectorXd q = js.q;
        if (b.joint == dynamics::JointType::kBall || b.joint == dynamics::JointType::kFree) {
          const double n = q.head<4>().norm();
          if (std::abs(n - 1) > 1e-3) {
            jv.ErrorAt("q", fmt::format("expected a unit quaternion first, got norm {}", Num(n)));
          } else if (std::abs(n - 1) > 1e-15) {
            q.head<4>() /= n;
          }
        }
        sc.q0.segment(b.q_index, b.nq_joint) = q;
      }
      if (check("u", js.u, b.nu_joint)) sc.u0.segment(b.u_index, b.nu_joint) = js.u;
    }
  }

  void ReadDevices(const View& dv, SpacecraftSpec& sc, const VehicleEntry& ve) {
    sc.devices = ve.vehicle->devices;
    if (!dv.present() || !dv.CheckMap()) return;
    std::vector<std::string> names;
    for (const auto& d : sc.devices) names.push_back(d.config.name);
    for (const std::string& name : dv.Keys()) {
      View ov = dv.Get(name);
      auto it = std::find_if(sc.devices.begin(), sc.devices.end(),
                             [&](const DeviceSpec& d) { return d.config.name == name; });
      if (it == sc.devices.end()) {
        ov.Error(fmt::format("unknown device '{}' of vehicle '{}'{}", name, ve.vehicle->name,
                             DidYouMean(name, names)));
        ov.AllowAnyKeys();
        continue;
      }
      if (!ov.CheckMap()) continue;
      ov.AllowAnyKeys();  // checked through the overlay below
      bool fixed_ok = true;
      for (const char* k : {"name", "kind"}) {
        if (ov.Has(k)) {
          ov.ErrorAt(k, fmt::format("a device's {} is fixed by its vehicle file", k));
          fixed_ok = false;
        }
      }
      if (!fixed_ok) continue;
      const int index = static_cast<int>(it - sc.devices.begin());
      View merged = Access::Overlay(it->source, ov, doc);
      DeviceSpec d = *it;
      const int errors_before = doc.error_count();
      if (!detail::ReadDeviceEntry(merged, index, d, true)) continue;
      const auto nodes = ve.model->nodes();
      if (ve.model->FindNode(d.config.node) < 0) {
        std::vector<std::string> nn;
        for (const auto& n : nodes) nn.push_back(n.name);
        merged.ErrorAt("node",
                       fmt::format("unknown node '{}'{}", d.config.node, DidYouMean(d.config.node, nn)));
        continue;
      }
      for (const auto& o : sc.devices) {
        if (&o != &*it && o.config.device_id == d.config.device_id) {
          merged.ErrorAt("device_id", fmt::format("device_id {} is already used by device '{}'",
                                                  d.config.device_id, o.config.name));
        }
      }
      if (doc.error_count() == errors_before) detail::ValidateDevice(merged, d, *ve.model);
      *it = d;
    }
  }

  void ReadSpacecraft(const View& s, size_t index) {
    SpacecraftSpec sc;
    sc.id = static_cast<std::uint32_t>(index);
    bool ok = false;
    if (s.CheckMap()) {
      s.Require("name");
      s.Read("name", sc.name);
      s.Require("vehicle");
      std::string rel;
      VehicleEntry* ve = nullptr;
      if (s.Read("vehicle", rel)) ve = Vehicle(s.Get("vehicle"), rel);
      ReadInitial(s.Get("initial"), sc);
      if (ve && ve->ok) {
        sc.vehicle = ve->vehicle;
        sc.model = ve->model;
        sc.vehicle_file = ve->vehicle->file;
        ResolveInitial(s.Get("initial"), sc, *ve->vehicle);
        ReadDevices(s.Get("devices"), sc, *ve);
        ok = true;
      } else {
        s.Get("devices").AllowAnyKeys();
        for (const std::string& k :
             s.Get("devices").is_map() ? s.Get("devices").Keys() : std::vector<std::string>{}) {
          s.Get("devices").Get(k).AllowAnyKeys();
        }
        View j = s.Get("initial").Get("joints");
        if (j.is_map()) {
          for (const std::string& k : j.Keys()) j.Get(k).AllowAnyKeys();
        }
      }
      ReadClock(s.Get("clock"), sc.clock);
      ReadFsw(s.Get("fsw"), sc.fsw);
    }
    sc_views.push_back(s);
    sc_ok.push_back(ok);
    spec.spacecraft.push_back(std::move(sc));
  }

  std::vector<std::string> SpacecraftNames() const {
    std::vector<std::string> n;
    for (const auto& s : spec.spacecraft) n.push_back(s.name);
    return n;
  }

  // A spacecraft name (or "all" when allowed); reports an unknown one.
  int ResolveSpacecraft(const View& v, const std::string& name, bool allow_all) {
    if (allow_all && name == "all") return -2;
    const int i = spec.FindSpacecraft(name);
    if (i < 0) {
      auto names = SpacecraftNames();
      if (allow_all) names.push_back("all");
      v.Error(fmt::format("unknown spacecraft '{}'{}", name, DidYouMean(name, names)));
    }
    return i;
  }

  // Relative sensors' targets: a spacecraft name and a node of its model.
  void ResolveTargets() {
    for (size_t i = 0; i < spec.spacecraft.size(); ++i) {
      if (!sc_ok[i]) continue;
      SpacecraftSpec& sc = spec.spacecraft[i];
      for (DeviceSpec& d : sc.devices) {
        const bool rel = std::holds_alternative<devices::RelativeSensorParams>(d.params);
        const bool opt = std::holds_alternative<devices::OpticalMetrologyParams>(d.params);
        if (!d.enabled || !(rel || opt)) continue;
        if (rel && std::get<devices::RelativeSensorParams>(d.params).fixed_target) continue;
        const View& src = d.source;
        if (d.target_spacecraft.empty()) {
          View at = sc_views[i].Get("devices").Has(d.config.name)
                        ? sc_views[i].Get("devices").Get(d.config.name)
                        : sc_views[i];
          at.Error(
              fmt::format("device '{}' ({}) needs a target: set devices.{}.target_spacecraft and "
                          "target_node for this spacecraft (or enabled: false)",
                          d.config.name, d.kind, d.config.name));
          continue;
        }
        const int t = ResolveSpacecraft(src.Get("target_spacecraft"), d.target_spacecraft, false);
        if (t < 0) continue;
        if (t == static_cast<int>(i)) {
          src.Get("target_spacecraft").Error("expected another spacecraft (a sensor cannot target its own)");
          continue;
        }
        std::string& node = rel ? std::get<devices::RelativeSensorParams>(d.params).target_node
                                : std::get<devices::OpticalMetrologyParams>(d.params).target_node;
        const auto id = spec.spacecraft[static_cast<size_t>(t)].id;
        if (rel) std::get<devices::RelativeSensorParams>(d.params).target_spacecraft = id;
        if (opt) std::get<devices::OpticalMetrologyParams>(d.params).target_spacecraft = id;
        if (!sc_ok[static_cast<size_t>(t)]) continue;
        const dynamics::Model& tm = *spec.spacecraft[static_cast<size_t>(t)].model;
        if (tm.FindNode(node) < 0) {
          std::vector<std::string> nn;
          for (const auto& n : tm.nodes()) nn.push_back(n.name);
          View at = src.Has("target_node") ? src.Get("target_node") : src.Get("target_spacecraft");
          at.Error(fmt::format("unknown node '{}' of spacecraft '{}'{}", node, d.target_spacecraft,
                               DidYouMean(node, nn)));
        }
      }
    }
  }

  void ReadIsc(const View& list) {
    for (const View& l : list.Items()) {
      IscLinkSpec link;
      if (!l.CheckMap()) continue;
      l.Require("from");
      l.Require("to");
      bool ok = l.Read("from", link.from) & l.Read("to", link.to);
      if (ok) {
        ok &= ResolveSpacecraft(l.Get("from"), link.from, true) != -1;
        ok &= ResolveSpacecraft(l.Get("to"), link.to, true) != -1;
      }
      if (ok && link.from == link.to && link.from != "all") {
        l.Get("to").Error(fmt::format(
            "expected a spacecraft other than from: '{}' (a link to itself carries nothing)", link.from));
        ok = false;
      }
      ReadNonNegative(l, "delay_ms", link.delay_ms);
      ReadNonNegative(l, "jitter_ms", link.jitter_ms);
      l.Read("light_time", link.light_time);
      link.dropouts = ReadWindows(l.Get("dropouts"));
      link.delay_bursts = ReadDelayBursts(l.Get("delay_bursts"));
      ReadProbability(l, "drop_probability", link.drop_probability);
      View ge = l.Get("gilbert_elliott");
      if (ge.present() && ge.CheckMap()) {
        ReadProbability(ge, "p_good_bad", link.gilbert_elliott.p_good_bad);
        ReadProbability(ge, "p_bad_good", link.gilbert_elliott.p_bad_good);
        ReadProbability(ge, "loss_good", link.gilbert_elliott.loss_good);
        ReadProbability(ge, "loss_bad", link.gilbert_elliott.loss_bad);
      }
      l.Read("max_bytes", link.max_bytes, 1, 65536);
      ReadNonNegative(l, "max_rate_hz", link.max_rate_hz);
      if (double r = 0; ReadNonNegative(l, "data_rate_bps", r)) {
        if (r == std::floor(r) && r <= 1e12)
          link.data_rate_bps = r;
        else
          l.ErrorAt("data_rate_bps",
                    fmt::format("expected a whole number of bits per second in [0, 1e12], got {}",
                                l.Get("data_rate_bps").text()));
      }
      l.Read("frame_overhead_bytes", link.frame_overhead_bytes, 0, 65536);
      l.Read("queue_bytes", link.queue_bytes, 0, std::numeric_limits<int>::max());
      if (doc.ok()) {
        // What the link model refuses of the values together (a queue without a rate, ...).
        const auto st = spacecraft::IscLinks::ToLinkParams(link).Check();
        if (!st.ok()) l.Find(detail::IscKey(st.error().key)).Error(st.message());
      }
      if (ok) {
        // Each ordered pair is given by one link at most.
        for (const auto& a : spec.spacecraft) {
          for (const auto& b : spec.spacecraft) {
            if (!link.Covers(a.name, b.name)) continue;
            for (size_t k = 0; k < spec.isc.size(); ++k) {
              if (spec.isc[k].Covers(a.name, b.name)) {
                l.Error(
                    fmt::format("the link from '{}' to '{}' is already given by isc[{}]", a.name, b.name, k));
                ok = false;
                break;
              }
            }
            if (!ok) break;
          }
          if (!ok) break;
        }
      }
      spec.isc.push_back(link);
    }
  }

  void ReadFaults(const View& list) {
    const auto kinds = FaultKindNames();
    for (const View& f : list.Items()) {
      FaultSpec fs;
      if (!f.CheckMap()) continue;
      for (const char* k : {"at_s", "spacecraft", "device", "kind"}) f.Require(k);
      bool ok = f.Read("at_s", fs.at_s);
      if (ok && fs.at_s < 0) {
        f.ErrorAt("at_s", fmt::format("expected a time >= 0, got {}", f.Get("at_s").text()));
        ok = false;
      }
      if (f.Has("until_s")) {
        double u = 0;
        if (f.Read("until_s", u)) {
          fs.until_s = u;
          if (ok && !(u > fs.at_s)) {
            f.ErrorAt("until_s",
                      fmt::format("expected a time after at_s = {}, got {}", Num(fs.at_s), Num(u)));
            ok = false;
          }
        } else {
          ok = false;
        }
      }
      if (auto k = f.Get("kind").Enum(kinds)) {
        fs.kind = static_cast<devices::FaultKind>(*k);
      } else {
        ok = false;
      }
      View val = f.Get("value");
      if (val.is_scalar()) {
        if (auto x = val.Number()) fs.value = Vec3(*x, 0, 0);
      } else if (val.present()) {
        if (auto x = val.Vector3()) fs.value = *x;
      }
      f.Read("factor", fs.factor);
      View triad = f.Get("triad");
      ok &= f.Read("spacecraft", fs.spacecraft) & f.Read("device", fs.device);
      if (!ok) {
        triad.AllowAnyKeys();
        spec.faults.push_back(fs);
        continue;
      }
      fs.spacecraft_index = ResolveSpacecraft(f.Get("spacecraft"), fs.spacecraft, false);
      if (fs.spacecraft_index < 0 || !sc_ok[static_cast<size_t>(fs.spacecraft_index)]) {
        spec.faults.push_back(fs);
        continue;
      }
      const SpacecraftSpec& sc = spec.spacecraft[static_cast<size_t>(fs.spacecraft_index)];
      std::vector<std::string> names;
      for (size_t i = 0; i < sc.devices.size(); ++i) {
        names.push_back(sc.devices[i].config.name);
        if (sc.devices[i].config.name == fs.device) fs.device_index = static_cast<int>(i);
      }
      if (fs.device_index < 0) {
        f.ErrorAt("device", fmt::format("unknown device '{}' of spacecraft '{}'{}", fs.device, fs.spacecraft,
                                        DidYouMean(fs.device, names)));
        spec.faults.push_back(fs);
        continue;
      }
      const DeviceSpec& d = sc.devices[static_cast<size_t>(fs.device_index)];
      if (triad.present()) {
        if (d.kind != "imu") {
          triad.Error(fmt::format("only an imu has triads; device '{}' is a {}", d.config.name, d.kind));
        } else if (auto t = triad.Enum(kTriads)) {
          fs.accelerometer = *t == 1;
        }
      }
      if (!d.enabled) {
        f.ErrorAt("device",
                  fmt::format("device '{}' of spacecraft '{}' is disabled", fs.device, fs.spacecraft));
      }
      const auto allowed = FaultKindsFor(d.kind);
      if (std::find(allowed.begin(), allowed.end(), fs.kind) == allowed.end()) {
        std::string applicable;
        for (size_t i = 0; i < allowed.size(); ++i) {
          applicable += (i ? ", " : "") + std::string(devices::FaultKindName(allowed[i]));
        }
        f.ErrorAt("kind", fmt::format("fault {} does not apply to a {} (expected one of: {})",
                                      devices::FaultKindName(fs.kind), d.kind, applicable));
      } else if (d.enabled && doc.ok()) {
        // The device's own checks (window, factor range).
        class AnyTarget final : public devices::RelativeStateSource {
         public:
          core::Result<int> ResolveNode(std::uint32_t, const std::string&) const override { return 0; }
          bool Query(std::uint32_t, int, core::SimTime, devices::RemoteNodeState*) override { return false; }
        } any;
        auto dev = CreateDevice(d, *sc.model, nullptr, 0, 0, &any);
        if (dev.ok()) {
          core::Status st =
              fs.accelerometer
                  ? std::static_pointer_cast<devices::Imu>(*dev)->ScheduleAccelerometerFault(fs.ToFault())
                  : (*dev)->ScheduleFault(fs.ToFault());
          if (!st.ok()) f.Find(detail::FaultKey(st.error().key)).Error(st.message());
        }
      }
      spec.faults.push_back(fs);
    }
  }

  // slots: {NAME: [x, y, z]} with every spacecraft once.
  bool ReadSlots(const View& v, std::vector<Vec3>& out) {
    if (!v.present() || !v.CheckMap()) return false;
    v.AllowAnyKeys();
    out.assign(spec.spacecraft.size(), Vec3::Zero());
    std::vector<bool> seen(spec.spacecraft.size(), false);
    bool ok = true;
    for (const std::string& k : v.Keys()) {
      const int i = ResolveSpacecraft(v.Get(k), k, false);
      if (i < 0) {
        ok = false;
        continue;
      }
      if (auto p = v.Get(k).Vector3()) {
        out[static_cast<size_t>(i)] = *p;
        seen[static_cast<size_t>(i)] = true;
      } else {
        ok = false;
      }
    }
    for (size_t i = 0; i < seen.size() && ok; ++i) {
      if (!seen[i]) {
        v.Error(fmt::format("expected a slot for every spacecraft: '{}' has none", spec.spacecraft[i].name));
        ok = false;
      }
    }
    return ok;
  }

  void ReadFormation(const View& f) {
    if (!f.present() || !f.CheckMap()) return;
    FormationPlanSpec& plan = spec.formation;
    plan.present = true;
    f.Require("leader");
    f.Require("slots");
    std::string leader;
    if (f.Read("leader", leader)) {
      const int i = ResolveSpacecraft(f.Get("leader"), leader, false);
      if (i >= 0) plan.leader = i;
    }
    f.Read("centre_m", plan.centre_m);
    ReadNonNegative(f, "settling_s", plan.settling_s);
    ReadSlots(f.Get("slots"), plan.slots);
    double end = 0;  // of the previous manoeuvre
    for (const View& m : f.Get("manoeuvres").Items()) {
      ManoeuvreSpec ms;
      if (!m.CheckMap()) continue;
      for (const char* k : {"kind", "at_s", "duration_s"}) m.Require(k);
      const auto kind = m.Get("kind").Enum(kManoeuvres);
      if (kind) ms.kind = static_cast<ManoeuvreSpec::Kind>(*kind);
      const bool at_ok = m.Read("at_s", ms.at_s);
      if (at_ok && ms.at_s < end) {
        m.ErrorAt("at_s",
                  fmt::format("expected a start at or after the previous manoeuvre's end ({} s), got {}",
                              Num(end), m.Get("at_s").text()));
      }
      if (m.Read("duration_s", ms.duration_s) && !(ms.duration_s > 0)) {
        m.ErrorAt("duration_s",
                  fmt::format("expected a positive duration, got {}", m.Get("duration_s").text()));
      }
      if (!kind) {
      } else if (ms.kind == ManoeuvreSpec::Kind::kRotate) {
        m.Require("angle_deg");
        m.Read("angle_deg", ms.angle_deg);
      } else {
        m.Require("slots");
        ReadSlots(m.Get("slots"), ms.slots);
      }
      end = ms.at_s + std::max(ms.duration_s, 0.0);
      plan.manoeuvres.push_back(ms);
    }
  }

  void ReadIntegrator(const View& v) {
    if (!v.present() || !v.CheckMap()) return;
    IntegratorSpec& in = spec.integrator;
    if (auto m = v.Get("method").Enum(kMethods)) in.method = static_cast<IntegratorSpec::Method>(*m);
    ReadNonNegative(v, "max_step_s", in.max_step_s);
    if (auto m = v.Get("cvode_method").Enum(kCvodeMethods)) in.bdf = *m == 1;
    for (auto [key, x] : {std::pair{"rtol", &in.rtol}, std::pair{"atol", &in.atol}}) {
      if (v.Read(key, *x) && !(*x > 0))
        v.ErrorAt(key, fmt::format("expected a positive tolerance, got {}", v.Get(key).text()));
    }
  }

  void ReadTelemetry(const View& t) {
    if (!t.present() || !t.CheckMap()) return;
    devices::Rate r{spec.telemetry.rate_divider, 0};
    if (t.ReadRate("rate", r, false)) spec.telemetry.rate_divider = r.divider;
    devices::Rate f{spec.telemetry.formation_rate_divider, 0};
    if (t.ReadRate("formation_rate", f, false)) spec.telemetry.formation_rate_divider = f.divider;
  }

  void Read() {
    const View root = doc.root();
    spec.file = detail::NormalPath(doc.file());
    root.Require("name");
    root.Read("name", spec.name);
    // The name is the default run directory (runs/<name>) and the run's HYDRA name: a plain name.
    if (root.Get("name").is_scalar()) {
      const std::string& n = spec.name;
      if (n.empty()) {
        root.ErrorAt("name", "expected a non-empty name");
      } else if (n.find_first_of("/\\") != std::string::npos || n == "." || n == "..") {
        root.ErrorAt(
            "name",
            fmt::format("expected a plain name usable as a directory name (runs/<name>), got '{}'", n));
      }
    }
    root.Read("description", spec.description);
    root.Require("duration_s");
    if (ReadWholeMs(root, "duration_s", spec.duration_s) && !(spec.duration_s > 0)) {
      root.ErrorAt("duration_s",
                   fmt::format("expected a positive duration, got {}", root.Get("duration_s").text()));
    }
    root.Read("seed", spec.seed);
    ReadEnvironment(root.Get("environment"));
    ReadTiming(root.Get("timing"));
    ReadIntegrator(root.Get("integrator"));
    root.Require("spacecraft");
    const auto list = root.Get("spacecraft").Items();
    if (root.Get("spacecraft").is_sequence() && list.empty()) {
      root.ErrorAt("spacecraft", "expected at least one spacecraft");
    }
    if (list.size() > 65535) root.ErrorAt("spacecraft", "expected at most 65535 spacecraft");
    for (size_t i = 0; i < list.size(); ++i) ReadSpacecraft(list[i], i);
    std::vector<std::string> seen;
    for (size_t i = 0; i < spec.spacecraft.size(); ++i) {
      const std::string& n = spec.spacecraft[i].name;
      if (n.empty()) {
        if (sc_views[i].Get("name").is_scalar()) sc_views[i].ErrorAt("name", "expected a non-empty name");
        continue;
      }
      if (n.find_first_of("/\\") != std::string::npos || n == "." || n == "..") {
        sc_views[i].ErrorAt(
            "name", fmt::format("expected a name usable as a file name (telemetry/<name>.csv), got '{}'", n));
      }
      if (n == "all") sc_views[i].ErrorAt("name", "the name 'all' is reserved (links to every spacecraft)");
      if (std::find(seen.begin(), seen.end(), n) != seen.end()) {
        sc_views[i].ErrorAt("name", fmt::format("spacecraft '{}' is defined twice", n));
      }
      seen.push_back(n);
    }
    ResolveTargets();
    ReadIsc(root.Get("isc"));
    ReadFaults(root.Get("faults"));
    ReadTelemetry(root.Get("telemetry"));
    ReadFormation(root.Get("formation"));
  }
};

core::Result<FormationSpec> FromDocument(core::Result<Document> doc) {
  if (!doc.ok()) return doc.error();
  Loader l{*doc, {}, {}, {}, {}, {}};
  l.dir = std::filesystem::path(doc->file()).parent_path().string();
  l.Read();
  if (auto s = doc->Finish(); !s.ok()) return s.error();
  return std::move(l.spec);
}

}  // namespace

core::Result<FormationSpec> LoadScenario(const std::string& path) {
  return FromDocument(Document::Load(path));
}

core::Result<FormationSpec> ParseScenario(const std::string& text, const std::string& name) {
  return FromDocument(Document::Parse(text, name));
}

core::Status ScheduleFaults(const FormationSpec& spec, int spacecraft_index,
                            const std::vector<std::shared_ptr<devices::Device>>& created) {
  const SpacecraftSpec& sc = spec.spacecraft.at(static_cast<size_t>(spacecraft_index));
  for (const FaultSpec& f : spec.faults) {
    if (f.spacecraft_index != spacecraft_index) continue;
    int k = 0;  // index among the enabled devices
    for (int i = 0; i < f.device_index; ++i) k += sc.devices[static_cast<size_t>(i)].enabled ? 1 : 0;
    if (k >= static_cast<int>(created.size()) || !created[static_cast<size_t>(k)] ||
        created[static_cast<size_t>(k)]->name() != f.device) {
      return core::Error{
          fmt::format("fault on '{}' of '{}': devices do not match the spec", f.device, sc.name)};
    }
    devices::Device& d = *created[static_cast<size_t>(k)];
    core::Status st = f.accelerometer ? dynamic_cast<devices::Imu&>(d).ScheduleAccelerometerFault(f.ToFault())
                                      : d.ScheduleFault(f.ToFault());
    if (!st.ok()) return st;
  }
  return {};
}

}  // namespace fast::scenario
