#include "fast/view/document.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <system_error>
#include <variant>

#include "fast/math/rotation.h"
#include "fast/telemetry/telemetry.h"

namespace fast::view {

namespace fs = std::filesystem;
using math::Vec3;
using telemetry::JsonNumber;
using telemetry::JsonString;

namespace {

int Column(const spacecraft::Telemetry& t, const std::string& name) {
  for (std::size_t c = 0; c < t.columns.size(); ++c)
    if (t.columns[c] == name) return static_cast<int>(c);
  return -1;
}

// A number with `digits` significant digits (0 for exact zero, null for NaN).
std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return "null";
  if (v == 0) return "0";
  return fmt::format("{:.{}g}", v, digits);
}

std::string Vec(const double* v, int n, int digits) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) {
    if (i) s += ',';
    s += Num(v[i], digits);
  }
  return s + "]";
}

core::Result<std::string> ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::Error{fmt::format("{}: cannot read", path.string())};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string EventText(const std::string& kind, const YAML::Node& d) {
  auto str = [&](const char* k) { return d && d[k] ? d[k].as<std::string>("") : std::string(); };
  if (kind == "wall") return fmt::format("reached the wall (r = {} m)", str("radius_m"));
  if (kind == "fault_start") return fmt::format("fault {} on {} starts", str("fault"), str("device"));
  if (kind == "fault_end") return fmt::format("fault {} on {} ends", str("fault"), str("device"));
  if (kind == "peer_lost") return fmt::format("its process was lost ({})", str("reason"));
  if (!str("message").empty()) return str("message");
  return kind;
}

}  // namespace

Vec3 EquivalentBox(double mass, const Vec3& I) {
  Vec3 box;
  for (int i = 0; i < 3; ++i) {
    const double j = I[(i + 1) % 3], k = I[(i + 2) % 3];
    const double sq = mass > 0 ? 6.0 * (j + k - I[i]) / mass : 0.0;
    box[i] = std::max(0.01, sq > 0 ? std::sqrt(sq) : 0.0);
  }
  return box;
}

core::Result<std::unique_ptr<Sampler>> Sampler::Create(const scenario::FormationSpec& spec) {
  std::unique_ptr<Sampler> s(new Sampler());
  s->spec_ = spec;
  const int n = static_cast<int>(spec.spacecraft.size());
  for (int i = 0; i < n; ++i) {
    const auto& sc = spec.spacecraft[static_cast<std::size_t>(i)];
    if (!sc.model) return core::Error{fmt::format("spacecraft '{}' has no model", sc.name)};
    const dynamics::Model& m = *sc.model;
    SpacecraftInfo info;
    info.name = sc.name;
    info.leader = spec.formation.present && spec.formation.leader == i;
    for (const auto& b : m.bodies()) {
      BodyInfo bi;
      bi.name = b.name;
      bi.mass_kg = b.mass;
      bi.com_m = b.com;
      bi.box_m = EquivalentBox(b.mass, b.inertia_com.diagonal());
      info.bodies.push_back(bi);
    }
    for (const auto& d : sc.devices) {
      if (!d.enabled) continue;
      if (const auto* t = std::get_if<devices::ThrusterParams>(&d.params)) {
        const int node = m.FindNode(d.config.node);
        if (node < 0)
          return core::Error{fmt::format("spacecraft '{}': thruster '{}' on unknown node '{}'", sc.name,
                                         d.config.name, d.config.node)};
        const auto& nd = m.node(node);
        ThrusterInfo ti;
        ti.name = d.config.name;
        ti.body = nd.body;
        ti.position_m = nd.T_BN.p;
        const Vec3 dir = t->direction.norm() > 0 ? Vec3(t->direction.normalized()) : Vec3::UnitZ();
        ti.direction = nd.T_BN.R * dir;
        ti.propellant0_kg = t->propellant_kg;
        info.thrusters.push_back(ti);
      } else if (std::holds_alternative<devices::ReactionWheelParams>(d.params)) {
        info.wheels.push_back(d.config.name);
      }
    }
    s->info_.push_back(std::move(info));
    s->ws_.emplace_back(m);
    std::vector<Pose> p0;
    s->Poses(i, sc.q0.size() == m.nq() ? sc.q0 : m.ZeroQ(), &p0);
    s->last_poses_.push_back(std::move(p0));
  }
  s->cols_.resize(static_cast<std::size_t>(n));
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      for (const auto& l : spec.isc)
        if (l.Covers(spec.spacecraft[static_cast<std::size_t>(a)].name,
                     spec.spacecraft[static_cast<std::size_t>(b)].name)) {
          s->links_.push_back({a, b});
          break;
        }
    }
  s->link_dropped_.assign(s->links_.size(), 0);
  const std::int64_t rd = std::max(1, spec.telemetry.rate_divider),
                     fd = std::max(1, spec.telemetry.formation_rate_divider);
  const std::int64_t l = std::lcm(rd, fd);
  s->sample_ticks_ = l * std::max<std::int64_t>(1, (500 + l - 1) / l);

  auto add = [&](std::string plot, std::string label, std::string unit) {
    s->series_.push_back({std::move(plot), std::move(label), std::move(unit), {}, {}});
    return static_cast<int>(s->series_.size()) - 1;
  };
  s->s_formation_.assign(static_cast<std::size_t>(n), -1);
  if (spec.formation.present)
    for (int i = 0; i < n; ++i)
      if (i != spec.formation.leader)
        s->s_formation_[static_cast<std::size_t>(i)] =
            add("formation_error", spec.spacecraft[static_cast<std::size_t>(i)].name, "m");
  for (int i = 0; i < n; ++i) {
    const auto& name = spec.spacecraft[static_cast<std::size_t>(i)].name;
    s->s_truth_.push_back(add("sclk_offset", name + " truth", "s"));
    s->s_estimate_.push_back(add("sclk_offset", name + " estimate", "s"));
  }
  for (const auto& lk : s->links_) {
    const std::string pair = spec.spacecraft[static_cast<std::size_t>(lk.from)].name + "->" +
                             spec.spacecraft[static_cast<std::size_t>(lk.to)].name;
    s->s_isc_.push_back(add("isc", pair + " sent", "messages"));
    s->s_isc_.push_back(add("isc", pair + " delivered", "messages"));
    s->s_isc_.push_back(add("isc", pair + " dropped", "messages"));
  }
  for (int i = 0; i < n; ++i) {
    const auto& in = s->info_[static_cast<std::size_t>(i)];
    s->s_propellant_.push_back(in.thrusters.empty() ? -1 : add("propellant", in.name, "kg"));
    std::vector<int> w;
    for (const auto& wh : in.wheels) w.push_back(add("wheel_speed", in.name + " " + wh, "rad/s"));
    s->s_wheel_.push_back(std::move(w));
  }
  return s;
}

void Sampler::AddLinksOf(const std::vector<IscRecord>& isc) {
  const std::size_t n = spec_.spacecraft.size();
  std::vector<char> known(n * n, 0);
  for (const auto& l : links_)
    known[static_cast<std::size_t>(l.from) * n + static_cast<std::size_t>(l.to)] = 1;
  for (const auto& r : isc) {
    if (r.from >= n || r.to >= n || known[r.from * n + r.to]) continue;
    known[r.from * n + r.to] = 1;
    links_.push_back({static_cast<int>(r.from), static_cast<int>(r.to)});
    link_dropped_.push_back(0);
    const std::string pair = spec_.spacecraft[r.from].name + "->" + spec_.spacecraft[r.to].name;
    for (const char* what : {" sent", " delivered", " dropped"}) {
      series_.push_back({"isc", pair + what, "messages", {}, {}});
      s_isc_.push_back(static_cast<int>(series_.size()) - 1);
    }
  }
}

void Sampler::Poses(int i, const Eigen::VectorXd& q, std::vector<Pose>* out) {
  const dynamics::Model& m = *spec_.spacecraft[static_cast<std::size_t>(i)].model;
  dynamics::Workspace& ws = ws_[static_cast<std::size_t>(i)];
  const dynamics::State st{q, Eigen::VectorXd::Zero(m.nu())};
  dynamics::ForwardKinematics(m, st, ws);
  out->resize(static_cast<std::size_t>(m.num_bodies()));
  for (int b = 0; b < m.num_bodies(); ++b) {
    const auto& T = ws.body[static_cast<std::size_t>(b)].T_WB;
    (*out)[static_cast<std::size_t>(b)] = {T.p, math::RotToQuat(T.R)};
  }
}

core::Status Sampler::Bind(int i, const spacecraft::Telemetry& t) {
  Columns& c = cols_[static_cast<std::size_t>(i)];
  const auto& sc = spec_.spacecraft[static_cast<std::size_t>(i)];
  const SpacecraftInfo& in = info_[static_cast<std::size_t>(i)];
  c = Columns{};
  for (int k = 0; k < sc.model->nq(); ++k) {
    const int col = Column(t, fmt::format("q{}", k));
    if (col < 0) return core::Error{fmt::format("telemetry of '{}' has no column q{}", sc.name, k)};
    c.q.push_back(col);
  }
  for (const auto& th : in.thrusters) {
    c.duty.push_back(Column(t, th.name + ".duty"));
    c.propellant.push_back(Column(t, th.name + ".propellant_kg"));
  }
  for (const auto& w : in.wheels) c.wheel_speed.push_back(Column(t, w + ".speed_rad_s"));
  c.clock_valid = Column(t, "fsw.status.clock_valid");
  for (std::size_t k = 0; k < spec_.spacecraft.size(); ++k)
    c.clock_offset.push_back(Column(t, fmt::format("fsw.status.clock_offset_{}", k)));
  c.bound = true;
  return {};
}

std::vector<std::size_t> Sampler::SampleRows(const spacecraft::Telemetry& t) const {
  std::vector<std::size_t> rows;
  const std::size_t nt = t.time_columns.size();
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (t.times[r * nt] % sample_ticks_ == 0) rows.push_back(r);
  return rows;
}

core::Result<Frame> Sampler::Sample(const std::vector<const spacecraft::Telemetry*>& telemetry,
                                    std::size_t row, const std::vector<IscRecord>& isc, bool series) {
  const std::size_t n = spec_.spacecraft.size();
  if (telemetry.size() != n)
    return core::Error{fmt::format("{} telemetry tables for {} spacecraft", telemetry.size(), n)};
  auto has = [&](std::size_t i) { return telemetry[i] && row < telemetry[i]->rows(); };
  // The frame's time: the leader's row (else the first spacecraft that has it).
  std::size_t ref = spec_.formation.present ? static_cast<std::size_t>(spec_.formation.leader) : 0;
  if (ref >= n || !has(ref)) {
    ref = n;
    for (std::size_t i = 0; i < n && ref == n; ++i)
      if (has(i)) ref = i;
  }
  if (ref == n) return core::Error{fmt::format("no spacecraft has telemetry row {}", row)};
  auto times = [&](std::size_t i) {
    return telemetry[i]->times.data() + row * telemetry[i]->time_columns.size();
  };
  auto values = [&](std::size_t i, std::size_t r) {
    return telemetry[i]->values.data() + r * telemetry[i]->columns.size();
  };
  Frame f;
  const std::int64_t t_ns = times(ref)[1];
  f.t_s = static_cast<double>(t_ns) * 1e-9;
  f.poses.resize(n);
  f.thrust.resize(n);
  std::vector<char> have(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const SpacecraftInfo& in = info_[i];
    f.thrust[i].assign(in.thrusters.size(), 0.0);
    if (!has(i)) {
      f.poses[i] = last_poses_[i];
      continue;
    }
    Columns& c = cols_[i];
    if (!c.bound) {
      auto b = Bind(static_cast<int>(i), *telemetry[i]);
      if (!b.ok()) return b.error();
    }
    have[i] = 1;
    const double* v = values(i, row);
    Eigen::VectorXd q(static_cast<Eigen::Index>(c.q.size()));
    for (std::size_t k = 0; k < c.q.size(); ++k) q[static_cast<Eigen::Index>(k)] = v[c.q[k]];
    Poses(static_cast<int>(i), q, &f.poses[i]);
    last_poses_[i] = f.poses[i];
    // Thruster duty: the mean over the rows since the previous frame (this one included).
    const std::size_t from = c.sampled && c.last_row < row ? c.last_row + 1 : row;
    for (std::size_t k = 0; k < in.thrusters.size(); ++k) {
      if (c.duty[k] < 0) continue;
      double sum = 0;
      for (std::size_t r = from; r <= row; ++r) sum += values(i, r)[c.duty[k]];
      f.thrust[i][k] = sum / static_cast<double>(row - from + 1);
    }
    c.last_row = row;
    c.sampled = true;
  }
  // ISC: every record sent up to this time (records come in send order; a cursor walks them).
  if (link_index_.empty()) {
    link_index_.assign(n * n, -1);
    for (std::size_t k = 0; k < links_.size(); ++k)
      link_index_[static_cast<std::size_t>(links_[k].from) * n + static_cast<std::size_t>(links_[k].to)] =
          static_cast<int>(k);
    link_sent_.assign(links_.size(), 0);
    link_delivered_.assign(links_.size(), 0);
  }
  while (isc_cursor_ < isc.size() && isc[isc_cursor_].sent_true_ns <= t_ns) {
    const IscRecord& rec = isc[isc_cursor_++];
    if (rec.from >= n || rec.to >= n) continue;
    const int k = link_index_[rec.from * n + rec.to];
    if (k < 0) continue;
    ++link_sent_[static_cast<std::size_t>(k)];
    if (rec.delivered) ++link_delivered_[static_cast<std::size_t>(k)];
  }
  const auto& sent = link_sent_;
  const auto& delivered = link_delivered_;
  f.links_dropping.assign(links_.size(), 0);
  for (std::size_t k = 0; k < links_.size(); ++k) {
    const std::int64_t dropped = sent[k] - delivered[k];
    bool dropping = dropped > link_dropped_[k];
    const auto& a = spec_.spacecraft[static_cast<std::size_t>(links_[k].from)].name;
    const auto& b = spec_.spacecraft[static_cast<std::size_t>(links_[k].to)].name;
    for (const auto& l : spec_.isc)
      if (l.Covers(a, b))
        for (const auto& w : l.dropouts)
          if (f.t_s >= w.from_s && f.t_s < w.to_s) dropping = true;
    f.links_dropping[k] = dropping ? 1 : 0;
    link_dropped_[k] = dropped;
    if (series) {
      const double counts[3] = {static_cast<double>(sent[k]), static_cast<double>(delivered[k]),
                                static_cast<double>(dropped)};
      for (int j = 0; j < 3; ++j) {
        auto& s = series_[static_cast<std::size_t>(s_isc_[k * 3 + static_cast<std::size_t>(j)])];
        s.t_s.push_back(f.t_s);
        s.y.push_back(counts[j]);
      }
    }
  }
  if (!series) return f;
  auto point = [&](int idx, double y) {
    if (idx < 0) return;
    auto& s = series_[static_cast<std::size_t>(idx)];
    s.t_s.push_back(f.t_s);
    s.y.push_back(y);
  };
  // Formation error: |(p_i - p_L) - (ref_i - ref_L)| of the root bodies' origins.
  if (spec_.formation.present) {
    const auto L = static_cast<std::size_t>(spec_.formation.leader);
    if (L < n && have[L]) {
      const auto refs = spec_.formation.Reference(static_cast<double>(times(L)[1]) * 1e-9);
      for (std::size_t i = 0; i < n; ++i) {
        if (i == L || !have[i]) continue;
        const Vec3 e = (f.poses[i][0].p - f.poses[L][0].p) - (refs[i] - refs[L]);
        point(s_formation_[i], e.norm());
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!have[i]) continue;
    const std::int64_t* tm = times(i);
    const double truth_i = static_cast<double>(tm[2] - tm[1]) * 1e-9;
    point(s_truth_[i], truth_i);
    // What its flight software says of the others: SCLK_q - own SCLK, so SCLK_q - true time is
    // that plus its own offset. The first spacecraft that reports q gives q's estimate.
    const Columns& c = cols_[i];
    const double* v = values(i, row);
    if (c.clock_valid >= 0) {
      const auto bits = static_cast<std::uint32_t>(v[c.clock_valid]);
      for (std::size_t q = 0; q < n && q < 32; ++q) {
        if (q == i || c.clock_offset[q] < 0 || !(bits >> q & 1u)) continue;
        auto& s = series_[static_cast<std::size_t>(s_estimate_[q])];
        if (!s.t_s.empty() && s.t_s.back() == f.t_s) continue;
        point(s_estimate_[q], v[c.clock_offset[q]] * 1e-9 + truth_i);
      }
    }
    double used = 0;
    for (std::size_t k = 0; k < info_[i].thrusters.size(); ++k)
      if (c.propellant[k] >= 0) used += info_[i].thrusters[k].propellant0_kg - v[c.propellant[k]];
    point(s_propellant_[i], used);
    for (std::size_t k = 0; k < c.wheel_speed.size(); ++k)
      if (c.wheel_speed[k] >= 0) point(s_wheel_[i][k], v[c.wheel_speed[k]]);
  }
  return f;
}

// ---- JSON ----

std::string SpacecraftJson(const std::vector<SpacecraftInfo>& scs) {
  std::string out = "[";
  for (std::size_t i = 0; i < scs.size(); ++i) {
    const auto& s = scs[i];
    if (i) out += ",";
    out += fmt::format("\n  {{\"name\": {}, \"leader\": {}, \"bodies\": [", JsonString(s.name),
                       s.leader ? "true" : "false");
    for (std::size_t b = 0; b < s.bodies.size(); ++b)
      out += fmt::format("{}{{\"name\": {}, \"box_m\": {}, \"com_m\": {}, \"mass_kg\": {}}}", b ? ", " : "",
                         JsonString(s.bodies[b].name), Vec(s.bodies[b].box_m.data(), 3, 6),
                         Vec(s.bodies[b].com_m.data(), 3, 6), JsonNumber(s.bodies[b].mass_kg));
    out += "], \"thrusters\": [";
    for (std::size_t k = 0; k < s.thrusters.size(); ++k) {
      const auto& t = s.thrusters[k];
      out += fmt::format("{}{{\"name\": {}, \"body\": {}, \"position_m\": {}, \"direction\": {}}}",
                         k ? ", " : "", JsonString(t.name), t.body, Vec(t.position_m.data(), 3, 6),
                         Vec(t.direction.data(), 3, 6));
    }
    out += "], \"wheels\": [";
    for (std::size_t k = 0; k < s.wheels.size(); ++k) out += (k ? ", " : "") + JsonString(s.wheels[k]);
    out += "]}";
  }
  return out + "]";
}

std::string LinksJson(const Sampler& s, const std::vector<IscRecord>* isc) {
  std::string out = "[";
  for (std::size_t k = 0; k < s.links().size(); ++k) {
    const auto& l = s.links()[k];
    out += fmt::format("{}{{\"from\": {}, \"to\": {}", k ? ", " : "",
                       JsonString(s.spec().spacecraft[static_cast<std::size_t>(l.from)].name),
                       JsonString(s.spec().spacecraft[static_cast<std::size_t>(l.to)].name));
    if (isc) {
      std::int64_t sent = 0, delivered = 0;
      for (const auto& r : *isc)
        if (static_cast<int>(r.from) == l.from && static_cast<int>(r.to) == l.to) {
          ++sent;
          delivered += r.delivered ? 1 : 0;
        }
      out += fmt::format(", \"sent\": {}, \"delivered\": {}, \"dropped\": {}", sent, delivered,
                         sent - delivered);
    }
    out += "}";
  }
  return out + "]";
}

std::string BoolArray(const std::vector<char>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) out += (k ? "," : "") + std::string(v[k] ? "true" : "false");
  return out + "]";
}

namespace {
std::string PoseP(const Pose& p) {
  return Vec(p.p.data(), 3, 7);
}
std::string PoseQ(const Pose& p) {
  return Vec(p.q.data(), 4, 7);
}
std::string Thrust(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) out += (k ? "," : "") + Num(std::round(v[k] * 1000) / 1000, 3);
  return out + "]";
}
}  // namespace

std::string FrameSpacecraftJson(const Frame& f) {
  std::string out = "[";
  for (std::size_t i = 0; i < f.poses.size(); ++i) {
    out += i ? ", {\"bodies\": [" : "{\"bodies\": [";
    for (std::size_t b = 0; b < f.poses[i].size(); ++b)
      out += fmt::format("{}{{\"position_m\": {}, \"attitude\": {}}}", b ? ", " : "", PoseP(f.poses[i][b]),
                         PoseQ(f.poses[i][b]));
    out += "], \"thrust\": " + Thrust(f.thrust[i]) + "}";
  }
  return out + "]";
}

std::string EventJson(const EventItem& e) {
  return fmt::format("{{\"t_s\": {}, \"kind\": {}, \"spacecraft\": {}, \"text\": {}, \"detail\": {}}}",
                     JsonNumber(e.t_s), JsonString(e.kind), JsonString(e.spacecraft), JsonString(e.text),
                     e.detail_json);
}

std::string EnvironmentJson(const scenario::FormationSpec& spec) {
  const bool room = spec.environment.wall_radius_m > 0 ||
                    spec.environment.kind == scenario::EnvironmentSpec::Kind::kUniform;
  return fmt::format(
      "{{\"kind\": \"{}\", \"wall_radius_m\": {}}}", room ? "room" : "space",
      spec.environment.wall_radius_m > 0 ? JsonNumber(spec.environment.wall_radius_m) : "null");
}

std::string AssembleDocument(const DocumentParts& p) {
  const Sampler& s = *p.sampler;
  std::vector<const Frame*> frames;  // from either source
  if (p.shared_frames) {
    for (const auto& f : *p.shared_frames) frames.push_back(f.get());
  } else {
    for (const auto& f : *p.frames) frames.push_back(&f);
  }
  const std::vector<Series>& series = p.series ? *p.series : s.series();
  const std::size_t n = s.spacecraft().size();
  std::string out;
  out.reserve(frames.size() * n * 600 + 4096);
  out += fmt::format("{{\"format\": \"{}\", \"live\": {},\n\"summary\": {},\n\"scenario\": {},\n", kFormat,
                     p.live ? "true" : "false", p.summary_json, JsonString(s.spec().name));
  out += fmt::format("\"environment\": {},\n\"duration_s\": {}, \"sample_period_s\": {},\n",
                     EnvironmentJson(s.spec()), JsonNumber(s.spec().duration_s),
                     JsonNumber(static_cast<double>(s.sample_ticks()) * 1e-3));
  out += "\"spacecraft\": " + SpacecraftJson(s.spacecraft()) + ",\n";
  out += "\"links\": " + LinksJson(s, p.isc) + ",\n";
  out += "\"frames\": {\"t_s\": [";
  for (std::size_t k = 0; k < frames.size(); ++k) out += (k ? "," : "") + JsonNumber(frames[k]->t_s);
  out += "],\n\"spacecraft\": [";
  for (std::size_t i = 0; i < n; ++i) {
    out += i ? ",\n{\"bodies\": [" : "\n{\"bodies\": [";
    const std::size_t nb = s.spacecraft()[i].bodies.size();
    for (std::size_t b = 0; b < nb; ++b) {
      out += b ? ",\n {\"position_m\": [" : "\n {\"position_m\": [";
      for (std::size_t k = 0; k < frames.size(); ++k) out += (k ? "," : "") + PoseP(frames[k]->poses[i][b]);
      out += "],\n  \"attitude\": [";
      for (std::size_t k = 0; k < frames.size(); ++k) out += (k ? "," : "") + PoseQ(frames[k]->poses[i][b]);
      out += "]}";
    }
    out += "],\n \"thrust\": [";
    for (std::size_t k = 0; k < frames.size(); ++k) out += (k ? "," : "") + Thrust(frames[k]->thrust[i]);
    out += "]}";
  }
  out += "],\n\"links_dropping\": [";
  for (std::size_t k = 0; k < frames.size(); ++k)
    out += (k ? "," : "") + BoolArray(frames[k]->links_dropping);
  out += "]},\n\"series\": [";
  bool first = true;
  for (const auto& se : series) {
    if (se.t_s.empty()) continue;  // nothing reported (e.g. no clock-offset estimate)
    out += first ? "\n" : ",\n";
    first = false;
    out += fmt::format("{{\"plot\": {}, \"label\": {}, \"unit\": {}, \"t_s\": [", JsonString(se.plot),
                       JsonString(se.label), JsonString(se.unit));
    for (std::size_t k = 0; k < se.t_s.size(); ++k) out += (k ? "," : "") + JsonNumber(se.t_s[k]);
    out += "], \"y\": [";
    const bool exact = se.plot == "formation_error";
    for (std::size_t k = 0; k < se.y.size(); ++k)
      out += (k ? "," : "") + (exact ? JsonNumber(se.y[k]) : Num(se.y[k], 9));
    out += "]}";
  }
  out += "],\n\"events\": [";
  for (std::size_t k = 0; p.events && k < p.events->size(); ++k)
    out += (k ? ",\n" : "\n") + EventJson((*p.events)[k]);
  out += "]}\n";
  return out;
}

// ---- reading a run directory ----

core::Result<spacecraft::Telemetry> ReadTelemetryCsv(const fs::path& path) {
  auto text = ReadText(path);
  if (!text.ok()) return text.error();
  const std::string& s = *text;
  spacecraft::Telemetry t;
  std::size_t pos = 0, line = 0;
  std::size_t nt = 0, nv = 0;
  while (pos < s.size()) {
    std::size_t end = s.find('\n', pos);
    if (end == std::string::npos) end = s.size();
    ++line;
    const std::string_view l(s.data() + pos, end - pos);
    pos = end + 1;
    if (l.empty()) continue;
    if (line == 1) {
      std::size_t a = 0;
      bool times = true;
      while (a <= l.size()) {
        std::size_t b = l.find(',', a);
        if (b == std::string_view::npos) b = l.size();
        std::string name(l.substr(a, b - a));
        if (times)
          t.time_columns.push_back(name);
        else
          t.columns.push_back(name);
        if (name == telemetry::kWallColumn) times = false;
        a = b + 1;
      }
      if (times || t.time_columns.size() < 2 || t.time_columns[0] != "tick" || t.time_columns[1] != "true_ns")
        return core::Error{
            fmt::format("{}:1: not a telemetry header (tick,true_ns,...,wall_ns,...)", path.string())};
      nt = t.time_columns.size();
      nv = t.columns.size();
      continue;
    }
    std::size_t cell = 0;
    const char* p = l.data();
    const char* e = l.data() + l.size();
    while (p <= e) {
      const char* c = std::find(p, e, ',');
      if (cell < nt) {
        std::int64_t v = 0;
        auto r = std::from_chars(p, c, v);
        if (r.ec != std::errc() || r.ptr != c)
          return core::Error{fmt::format("{}:{}: cell {} is not an integer", path.string(), line, cell + 1)};
        t.times.push_back(v);
      } else if (cell < nt + nv) {
        double v = 0;
        auto r = std::from_chars(p, c, v);
        if (r.ec != std::errc() || r.ptr != c) {
          const std::string_view w(p, static_cast<std::size_t>(c - p));
          if (w == "nan" || w == "-nan")
            v = std::nan("");
          else if (w == "inf")
            v = HUGE_VAL;
          else if (w == "-inf")
            v = -HUGE_VAL;
          else
            return core::Error{fmt::format("{}:{}: cell {} is not a number", path.string(), line, cell + 1)};
        }
        t.values.push_back(v);
      }
      ++cell;
      p = c + 1;
    }
    if (cell != nt + nv)
      return core::Error{
          fmt::format("{}:{}: {} cells, the header has {}", path.string(), line, cell, nt + nv)};
  }
  if (nt == 0) return core::Error{fmt::format("{}: empty (no header)", path.string())};
  return t;
}

core::Result<std::vector<IscRecord>> ReadIscCsv(const fs::path& path) {
  auto text = ReadText(path);
  if (!text.ok()) return text.error();
  std::vector<IscRecord> out;
  std::istringstream in(*text);
  std::string l;
  int line = 0;
  while (std::getline(in, l)) {
    ++line;
    if (line == 1) {
      if (l != run::kIscCsvHeader)
        return core::Error{fmt::format("{}:1: not an ISC record header", path.string())};
      continue;
    }
    if (l.empty()) continue;
    IscRecord r;
    long long sent = 0, deliver = 0;
    unsigned from = 0, to = 0;
    int delivered = 0;
    char extra = 0;
    if (std::sscanf(l.c_str(), "%lld,%u,%u,%d,%lld%c", &sent, &from, &to, &delivered, &deliver, &extra) != 5)
      return core::Error{fmt::format("{}:{}: expected 5 numbers", path.string(), line)};
    r.sent_true_ns = sent;
    r.from = from;
    r.to = to;
    r.delivered = delivered != 0;
    r.deliver_true_ns = deliver;
    out.push_back(r);
  }
  return out;
}

core::Result<std::vector<EventItem>> ReadEvents(const fs::path& path) {
  auto text = ReadText(path);
  if (!text.ok()) return text.error();
  std::vector<EventItem> out;
  std::istringstream in(*text);
  std::string l;
  int line = 0;
  while (std::getline(in, l)) {
    ++line;
    if (l.empty()) continue;
    try {
      const YAML::Node n = YAML::Load(l);
      EventItem e;
      e.t_s = n["t_s"].as<double>();
      e.kind = n["kind"].as<std::string>();
      e.spacecraft = n["spacecraft"] ? n["spacecraft"].as<std::string>("") : "";
      // The detail object as written: the text after "detail": up to the line's closing brace.
      const auto at = l.find("\"detail\": ");
      if (at != std::string::npos && l.size() >= at + 11)
        e.detail_json = l.substr(at + 10, l.size() - at - 11);
      e.text = EventText(e.kind, n["detail"]);
      out.push_back(std::move(e));
    } catch (const std::exception& ex) {
      return core::Error{fmt::format("{}:{}: not an event ({})", path.string(), line, ex.what())};
    }
  }
  return out;
}

core::Result<RunData> ReadRun(const fs::path& dir) {
  RunData run;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return core::Error{fmt::format("{}: not a run directory", dir.string())};
  const fs::path resolved = dir / "scenario.resolved.yaml";
  if (!fs::exists(resolved, ec))
    return core::Error{
        fmt::format("{}: no scenario.resolved.yaml (not a run directory of fast run)", dir.string())};
  auto spec = scenario::LoadScenario(resolved.string());
  if (!spec.ok()) return spec.error();
  run.spec = std::move(*spec);
  if (fs::exists(dir / "summary.json", ec)) {
    auto s = ReadText(dir / "summary.json");
    if (!s.ok()) return s.error();
    try {
      (void)YAML::Load(*s);
    } catch (const std::exception& e) {
      return core::Error{fmt::format("{}: not JSON ({})", (dir / "summary.json").string(), e.what())};
    }
    std::string j = *s;
    while (!j.empty() && std::isspace(static_cast<unsigned char>(j.back()))) j.pop_back();
    if (j.empty() || j.front() != '{')
      return core::Error{fmt::format("{}: not a JSON object", (dir / "summary.json").string())};
    run.summary_json = j;
  }
  for (const auto& sc : run.spec.spacecraft) {
    const fs::path p = dir / "telemetry" / (sc.name + ".csv");
    if (!fs::exists(p, ec)) {
      run.telemetry.emplace_back();
      continue;
    }
    auto t = ReadTelemetryCsv(p);
    if (!t.ok()) return t.error();
    run.telemetry.push_back(std::move(*t));
  }
  if (fs::is_directory(dir / "isc", ec)) {
    for (const auto& sc : run.spec.spacecraft) {
      const fs::path p = dir / "isc" / (sc.name + ".csv");
      if (!fs::exists(p, ec)) continue;
      auto r = ReadIscCsv(p);
      if (!r.ok()) return r.error();
      run.isc.insert(run.isc.end(), r->begin(), r->end());
    }
    std::stable_sort(run.isc.begin(), run.isc.end(),
                     [](const IscRecord& a, const IscRecord& b) { return a.sent_true_ns < b.sent_true_ns; });
  }
  if (fs::exists(dir / "events.jsonl", ec)) {
    auto e = ReadEvents(dir / "events.jsonl");
    if (!e.ok()) return e.error();
    run.events = std::move(*e);
  }
  return run;
}

core::Result<std::string> BuildDocument(const RunData& run, DocumentStats* stats) {
  auto sampler = Sampler::Create(run.spec);
  if (!sampler.ok()) return sampler.error();
  Sampler& s = **sampler;
  s.AddLinksOf(run.isc);
  const std::size_t n = run.spec.spacecraft.size();
  std::vector<const spacecraft::Telemetry*> tel(n, nullptr);
  std::size_t ref = n;
  const std::size_t leader =
      run.spec.formation.present ? static_cast<std::size_t>(run.spec.formation.leader) : 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (run.telemetry[i].rows() > 0) tel[i] = &run.telemetry[i];
    if (tel[i] && (ref == n || i == leader)) ref = i;
  }
  std::vector<Frame> frames;
  if (ref < n) {
    // Rows of the spacecraft with the most rows (a lost one stops early).
    std::size_t most = ref;
    for (std::size_t i = 0; i < n; ++i)
      if (tel[i] && tel[i]->rows() > tel[most]->rows()) most = i;
    for (std::size_t r : s.SampleRows(*tel[most])) {
      auto f = s.Sample(tel, r, run.isc);
      if (!f.ok()) return f.error();
      frames.push_back(std::move(*f));
    }
  }
  DocumentParts p;
  p.summary_json = run.summary_json;
  p.sampler = &s;
  p.frames = &frames;
  p.events = &run.events;
  p.isc = &run.isc;
  std::string doc = AssembleDocument(p);
  if (stats) {
    stats->frames = frames.size();
    stats->series = 0;
    for (const auto& se : s.series()) stats->series += se.t_s.empty() ? 0 : 1;
    stats->bytes = doc.size();
  }
  return doc;
}

core::Result<std::string> BuildDocument(const fs::path& run_dir, DocumentStats* stats) {
  auto run = ReadRun(run_dir);
  if (!run.ok()) return run.error();
  return BuildDocument(*run, stats);
}

}  // namespace fast::view
