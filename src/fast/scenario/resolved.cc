// WriteResolved: the scenario with every default filled in, readable by the loader.
#include <array>

#include "fast/scenario/device_internal.h"
#include "fast/scenario/internal.h"
#include "fast/scenario/scenario.h"

namespace fast::scenario {

using detail::Num;

namespace {

const char* kEnvKindNames[] = {"none", "uniform", "central_body"};

class Writer {
 public:
  YAML::Emitter out;

  void Key(const char* k) { out << YAML::Key << k << YAML::Value; }
  void Str(const char* k, const std::string& v) {
    Key(k);
    out << YAML::DoubleQuoted << v;
  }
  void Plain(const char* k, const std::string& v) {
    Key(k);
    out << v;
  }
  void Number(const char* k, double v) { Plain(k, Num(v)); }
  void Int(const char* k, std::int64_t v) { Plain(k, std::to_string(v)); }
  void Bool(const char* k, bool v) { Plain(k, v ? "true" : "false"); }
  void Vec(const Eigen::VectorXd& v) {
    out << YAML::Flow << YAML::BeginSeq;
    for (Eigen::Index i = 0; i < v.size(); ++i) out << Num(v[i]);
    out << YAML::EndSeq;
  }
  void Vec(const char* k, const Eigen::VectorXd& v) {
    Key(k);
    Vec(v);
  }
  // A rate as hz when 1000 / hz is exact in text, else as a divider.
  void Rate(const std::string& prefix, int divider) {
    if (1000 % divider == 0) {
      out << YAML::Key << (prefix + "_hz") << YAML::Value << std::to_string(1000 / divider);
    } else {
      out << YAML::Key << (prefix + "_divider") << YAML::Value << std::to_string(divider);
    }
  }
  void Windows(const char* k, const std::vector<WindowSpec>& w) {
    Key(k);
    out << YAML::BeginSeq;
    for (const auto& x : w) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "from_s" << YAML::Value << Num(x.from_s)
          << YAML::Key << "to_s" << YAML::Value << Num(x.to_s) << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }

  void DelayBursts(const char* k, const std::vector<DelayBurstSpec>& w) {
    Key(k);
    out << YAML::BeginSeq;
    for (const auto& x : w) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "from_s" << YAML::Value << Num(x.from_s)
          << YAML::Key << "to_s" << YAML::Value << Num(x.to_s) << YAML::Key << "extra_ms" << YAML::Value
          << Num(x.extra_ms) << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }

  void Environment(const EnvironmentSpec& e) {
    Key("environment");
    out << YAML::BeginMap;
    Plain("kind", kEnvKindNames[static_cast<int>(e.kind)]);
    if (e.kind == EnvironmentSpec::Kind::kUniform) Vec("g_m_s2", e.g_m_s2);
    Number("wall_radius_m", e.wall_radius_m);
    if (e.kind == EnvironmentSpec::Kind::kCentralBody) {
      Number("mu_m3_s2", e.mu_m3_s2);
      Number("j2", e.j2);
      Number("r_eq_m", e.r_eq_m);
    }
    out << YAML::EndMap;
  }

  void Timing(const TimingSpec& t) {
    Key("timing");
    out << YAML::BeginMap;
    Plain("mode", t.mode == TimingSpec::Mode::kLockstep ? "lockstep" : "realtime");
    Plain("timing", t.timing == TimingSpec::Timing::kGlobal ? "global" : "local");
    Int("tick_ms", t.tick_ms);
    Rate("rti_rate", t.rti_divider);
    Key("pps");
    out << YAML::BeginMap;
    Bool("enabled", t.pps);
    Number("period_s", t.pps_period_s);
    Number("max_rate_error", t.pps_max_rate_error);
    out << YAML::EndMap;
    out << YAML::EndMap;
  }

  void Device(const DeviceSpec& d) {
    out << YAML::Key << d.config.name << YAML::Value << YAML::BeginMap;
    Str("node", d.config.node);
    Int("device_id", d.config.device_id);
    out << YAML::Key << "rate_divider" << YAML::Value << std::to_string(d.config.rate.divider);
    Int("rate_phase", d.config.rate.phase);
    Bool("enabled", d.enabled);
    detail::WriteDeviceFields(out, d);
    out << YAML::EndMap;
  }

  void Spacecraft(const SpacecraftSpec& s) {
    out << YAML::BeginMap;
    Str("name", s.name);
    Str("vehicle", s.vehicle_file);
    Key("initial");
    out << YAML::BeginMap;
    Vec("position_m", s.initial.position_m);
    Vec("attitude", s.initial.attitude);
    Vec("velocity_m_s", s.initial.velocity_m_s);
    Vec("angular_rate_rad_s", s.initial.angular_rate_rad_s);
    Key("joints");
    out << YAML::BeginMap;
    for (const auto& j : s.initial.joints) {
      out << YAML::Key << j.joint << YAML::Value << YAML::BeginMap;
      if (j.q.size()) Vec("q", j.q);
      if (j.u.size()) Vec("u", j.u);
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
    out << YAML::EndMap;
    Key("devices");
    out << YAML::BeginMap;
    for (const auto& d : s.devices) Device(d);
    out << YAML::EndMap;
    Key("clock");
    out << YAML::BeginMap;
    Number("offset_ms", s.clock.offset_ms);
    Number("drift_ppm", s.clock.drift_ppm);
    Number("jitter_us", s.clock.jitter_us);
    Number("max_drift_ppm", s.clock.max_drift_ppm);
    if (s.clock.host.on) {
      Plain("source", "host");
      Plain("timebase", sclk::HostTimebaseName(s.clock.host.timebase));
      Bool("ntp_compensation", s.clock.host.ntp_compensation);
    }
    Key("steps");
    out << YAML::BeginSeq;
    for (const auto& st : s.clock.steps) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "at_s" << YAML::Value << Num(st.at_s) << YAML::Key
          << "delta_ms" << YAML::Value << Num(st.delta_ms) << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::EndMap;
    if (!s.fsw.program.empty()) {
      Key("fsw");
      out << YAML::BeginMap;
      Str("program", s.fsw.program);
      Plain("arch", s.fsw.arch == FswSpec::Arch::kNative ? "native" : "ppc");
      if (!s.fsw.interface.empty()) Str("interface", s.fsw.interface);
      Plain("host", s.fsw.host == FswSpec::Host::kThread ? "thread" : "process");
      Key("rates_hz");
      out << YAML::BeginMap;
      for (const auto& [task, div] : s.fsw.rate_dividers) {
        out << YAML::Key << task << YAML::Value << Num(1000.0 / div);
      }
      out << YAML::EndMap;
      if (s.fsw.parameters.kind != Tree::Kind::kNull) {
        Key("parameters");
        detail::EmitTree(out, s.fsw.parameters);
      }
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }

  void Link(const IscLinkSpec& l) {
    out << YAML::BeginMap;
    Str("from", l.from);
    Str("to", l.to);
    Number("delay_ms", l.delay_ms);
    Number("jitter_ms", l.jitter_ms);
    Bool("light_time", l.light_time);
    Windows("dropouts", l.dropouts);
    DelayBursts("delay_bursts", l.delay_bursts);
    Number("drop_probability", l.drop_probability);
    Key("gilbert_elliott");
    out << YAML::BeginMap;
    Number("p_good_bad", l.gilbert_elliott.p_good_bad);
    Number("p_bad_good", l.gilbert_elliott.p_bad_good);
    Number("loss_good", l.gilbert_elliott.loss_good);
    Number("loss_bad", l.gilbert_elliott.loss_bad);
    out << YAML::EndMap;
    Int("max_bytes", l.max_bytes);
    Number("max_rate_hz", l.max_rate_hz);
    Number("data_rate_bps", l.data_rate_bps);
    Int("frame_overhead_bytes", l.frame_overhead_bytes);
    Int("queue_bytes", l.queue_bytes);
    out << YAML::EndMap;
  }

  void Slots(const FormationSpec& spec, const std::vector<Vec3>& slots) {
    Key("slots");
    out << YAML::BeginMap;
    for (size_t i = 0; i < slots.size(); ++i) {
      Key(spec.spacecraft[i].name.c_str());
      out << YAML::Flow << YAML::BeginSeq << Num(slots[i].x()) << Num(slots[i].y()) << Num(slots[i].z())
          << YAML::EndSeq;
    }
    out << YAML::EndMap;
  }

  void Formation(const FormationSpec& spec) {
    const FormationPlanSpec& f = spec.formation;
    Key("formation");
    out << YAML::BeginMap;
    Str("leader", spec.spacecraft[static_cast<size_t>(f.leader)].name);
    Vec("centre_m", f.centre_m);
    Number("settling_s", f.settling_s);
    Slots(spec, f.slots);
    Key("manoeuvres");
    out << YAML::BeginSeq;
    for (const ManoeuvreSpec& m : f.manoeuvres) {
      out << YAML::BeginMap;
      Plain("kind", m.kind == ManoeuvreSpec::Kind::kRotate ? "rotate" : "reconfigure");
      Number("at_s", m.at_s);
      Number("duration_s", m.duration_s);
      if (m.kind == ManoeuvreSpec::Kind::kRotate) {
        Number("angle_deg", m.angle_deg);
      } else {
        Slots(spec, m.slots);
      }
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::EndMap;
  }

  void Fault(const FaultSpec& f) {
    out << YAML::BeginMap;
    Number("at_s", f.at_s);
    if (f.until_s) Number("until_s", *f.until_s);
    Str("spacecraft", f.spacecraft);
    Str("device", f.device);
    Plain("kind", devices::FaultKindName(f.kind));
    Vec("value", f.value);
    Number("factor", f.factor);
    if (f.accelerometer) Plain("triad", "accelerometer");
    out << YAML::EndMap;
  }
};

}  // namespace

std::string WriteResolved(const FormationSpec& spec) {
  Writer w;
  YAML::Emitter& out = w.out;
  out << YAML::Comment("Resolved scenario: every default filled in (fast scenario layer, WriteResolved)");
  out << YAML::BeginMap;
  w.Str("name", spec.name);
  w.Str("description", spec.description);
  w.Number("duration_s", spec.duration_s);
  w.Plain("seed", std::to_string(spec.seed));
  w.Environment(spec.environment);
  w.Timing(spec.timing);
  w.Key("integrator");
  out << YAML::BeginMap;
  w.Plain("method", std::array{"euler", "rk4", "cvode"}[static_cast<int>(spec.integrator.method)]);
  w.Number("max_step_s", spec.integrator.max_step_s);
  w.Plain("cvode_method", spec.integrator.bdf ? "bdf" : "adams");
  w.Number("rtol", spec.integrator.rtol);
  w.Number("atol", spec.integrator.atol);
  out << YAML::EndMap;
  w.Key("spacecraft");
  out << YAML::BeginSeq;
  for (const auto& s : spec.spacecraft) w.Spacecraft(s);
  out << YAML::EndSeq;
  w.Key("isc");
  out << YAML::BeginSeq;
  for (const auto& l : spec.isc) w.Link(l);
  out << YAML::EndSeq;
  w.Key("faults");
  out << YAML::BeginSeq;
  for (const auto& f : spec.faults) w.Fault(f);
  out << YAML::EndSeq;
  w.Key("telemetry");
  out << YAML::BeginMap;
  w.Rate("rate", spec.telemetry.rate_divider);
  w.Rate("formation_rate", spec.telemetry.formation_rate_divider);
  out << YAML::EndMap;
  if (spec.formation.present) w.Formation(spec);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace fast::scenario
