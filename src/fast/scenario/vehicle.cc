#include "fast/scenario/vehicle.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>

#include "fast/scenario/device_internal.h"
#include "fast/scenario/internal.h"
#include "fast/scenario/vehicle_internal.h"

namespace fast::scenario {

using dynamics::BodySpec;
using dynamics::FlexSpec;
using dynamics::NodeSpec;
using math::Transform;

const JointInfo* VehicleSpec::FindJoint(const std::string& n) const {
  for (const auto& j : joints) {
    if (j.name == n) return &j;
  }
  return nullptr;
}

const DeviceSpec* VehicleSpec::FindDevice(const std::string& n) const {
  for (const auto& d : devices) {
    if (d.config.name == n) return &d;
  }
  return nullptr;
}

namespace detail {

std::string NormalPath(const std::string& path) {
  std::error_code ec;
  auto abs = std::filesystem::absolute(path, ec);
  if (ec) return path;
  return abs.lexically_normal().string();
}

bool ReadRotation(const View& v, Mat3& R) {
  const int which = v.OneOf({"quaternion", "euler_deg"}, false);
  if (which == 0) {
    auto q = v.Get("quaternion").Quaternion();
    if (!q) return false;
    R = math::QuatToRot(*q);
  } else if (which == 1) {
    auto e = v.Get("euler_deg").Vector3();
    if (!e) return false;
    const Vec3 a = *e * (std::numbers::pi / 180.0);
    R = math::RotZ(a[2]) * math::RotY(a[1]) * math::RotX(a[0]);
  }
  return true;
}

bool ReadFrame(const View& v, Transform& T) {
  if (!v.present()) return true;
  if (!v.CheckMap()) return false;
  const bool a = v.Read("position_m", T.p) || !v.Has("position_m");
  const bool b = ReadRotation(v, T.R);
  return a && b;
}

}  // namespace detail

namespace {

using detail::ReadFrame;

struct BodyEntry {
  View view;
  BodySpec spec;
  std::string joint_name;
  View joint_view;
  int n_modes = 0;
};

struct NodeEntry {
  View view;
  NodeSpec spec;
};

const std::vector<std::string>& JointNames() {
  static const std::vector<std::string> names(std::begin(dynamics::kJointTypeNames),
                                              std::end(dynamics::kJointTypeNames));
  return names;
}

// Inertia of a part about its centre of mass, body axes: given, a solid box, or a solid cylinder.
bool ReadPartInertia(const View& p, double mass, Mat3& I) {
  const int which = p.OneOf({"inertia_kg_m2", "box_m", "cylinder"}, false);
  I.setZero();
  if (which == 0) {
    auto m = p.Get("inertia_kg_m2").Matrix3();
    if (!m) return false;
    I = *m;
  } else if (which == 1) {
    auto d = p.Get("box_m").Vector3();
    if (!d) return false;
    const Vec3 s = d->cwiseProduct(*d);
    I.diagonal() = mass / 12.0 * Vec3(s[1] + s[2], s[0] + s[2], s[0] + s[1]);
  } else if (which == 2) {
    View c = p.Get("cylinder");
    if (!c.CheckMap()) return false;
    double r = 0, len = 0;
    int axis = 2;
    c.Require("radius_m");
    c.Require("length_m");
    bool ok = c.Read("radius_m", r) & c.Read("length_m", len);
    static const std::vector<std::string> kAxes = {"x", "y", "z"};
    if (c.Has("axis")) {
      auto a = c.Get("axis").Enum(kAxes);
      if (a) {
        axis = *a;
      } else {
        ok = false;
      }
    }
    if (!ok) return false;
    const double axial = 0.5 * mass * r * r, transverse = mass * (3 * r * r + len * len) / 12.0;
    I.diagonal().setConstant(transverse);
    I(axis, axis) = axial;
  }
  return true;
}

// Mass properties: mass_kg, com_m, inertia_kg_m2 (about the centre of mass), or a list of parts
// whose sum they are.
bool ReadMassProperties(const View& b, BodySpec& s) {
  const int which = b.OneOf({"mass_kg", "parts"}, true);
  if (which == 0) {
    bool ok = b.Read("mass_kg", s.mass);
    b.Read("com_m", s.com);
    if (b.Has("inertia_kg_m2")) {
      ok &= b.Read("inertia_kg_m2", s.inertia);
    } else {
      b.Require("inertia_kg_m2");
      ok = false;
    }
    return ok;
  }
  if (which != 1) {
    b.Get("com_m");  // allowed keys, whatever is missing
    b.Get("inertia_kg_m2");
    return false;
  }
  for (const char* k : {"com_m", "inertia_kg_m2"}) {
    if (b.Has(k)) b.ErrorAt(k, "not with parts: the parts give the mass properties");
  }
  const auto parts = b.Get("parts").Items();
  if (parts.empty()) {
    if (b.Get("parts").is_sequence()) b.ErrorAt("parts", "expected at least one part");
    return false;
  }
  struct P {
    double m;
    Vec3 c;
    Mat3 I;
  };
  std::vector<P> ps;
  bool ok = true;
  for (const View& p : parts) {
    if (!p.CheckMap()) {
      ok = false;
      continue;
    }
    P x{0, Vec3::Zero(), Mat3::Zero()};
    std::string name;
    p.Read("name", name);
    p.Require("mass_kg");
    bool good = p.Read("mass_kg", x.m);
    if (good && !(x.m > 0)) {
      p.ErrorAt("mass_kg", fmt::format("expected a positive mass, got {}", detail::Num(x.m)));
      good = false;
    }
    p.Read("com_m", x.c);
    good &= ReadPartInertia(p, x.m, x.I);
    ok &= good;
    ps.push_back(x);
  }
  if (!ok) return false;
  double m = 0;
  Vec3 mc = Vec3::Zero();
  for (const P& x : ps) {
    m += x.m;
    mc += x.m * x.c;
  }
  const Vec3 c = mc / m;
  Mat3 I = Mat3::Zero();
  for (const P& x : ps) {
    const Vec3 r = x.c - c;
    I += x.I + x.m * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  s.mass = m;
  s.com = c;
  s.inertia = I;
  return true;
}

// Flexible data: a list of mass-normalised modes, or the matrices.
bool ReadFlex(const View& f, FlexSpec& out, int& n_modes) {
  if (!f.CheckMap()) return false;
  const int which = f.OneOf({"modes", "stiffness"}, true);
  if (which == 0) {
    const auto modes = f.Get("modes").Items();
    const int nm = static_cast<int>(modes.size());
    if (nm == 0) {
      f.ErrorAt("modes", "expected at least one mode");
      return false;
    }
    out.stiffness = Eigen::MatrixXd::Zero(nm, nm);
    out.damping = Eigen::MatrixXd::Zero(nm, nm);
    out.participation = Eigen::MatrixXd::Zero(6, nm);
    bool ok = true;
    for (int i = 0; i < nm; ++i) {
      const View& m = modes[static_cast<size_t>(i)];
      if (!m.CheckMap()) {
        ok = false;
        continue;
      }
      double hz = 0, zeta = 0;
      std::string label;
      m.Read("name", label);
      m.Require("frequency_hz");
      m.Require("participation");
      bool good = m.Read("frequency_hz", hz);
      if (good && !(hz > 0)) {
        m.ErrorAt("frequency_hz", fmt::format("expected a positive frequency, got {}", detail::Num(hz)));
        good = false;
      }
      m.Read("damping_ratio", zeta);
      if (zeta < 0) {
        m.ErrorAt("damping_ratio", fmt::format("expected a damping ratio >= 0, got {}", detail::Num(zeta)));
        good = false;
      }
      auto l = m.Get("participation").Vector(6);
      if (!l) good = false;
      if (good) {
        const double w = 2 * std::numbers::pi * hz;
        out.stiffness(i, i) = w * w;
        out.damping(i, i) = 2 * zeta * w;
        out.participation.col(i) = *l;
      }
      ok &= good;
    }
    n_modes = nm;
    return ok;
  }
  if (which != 1) return false;
  for (const char* k : {"modes"}) {
    if (f.Has(k)) f.ErrorAt(k, "not with stiffness: give modes, or the matrices");
  }
  auto K = f.Get("stiffness").Matrix(-1, -1, true);
  if (!K) return false;
  const int nm = static_cast<int>(K->rows());
  n_modes = nm;
  out.stiffness = *K;
  out.damping = Eigen::MatrixXd::Zero(nm, nm);
  bool ok = true;
  if (f.Has("damping")) {
    auto D = f.Get("damping").Matrix(nm, nm, true);
    if (D) {
      out.damping = *D;
    } else {
      ok = false;
    }
  }
  if (f.Has("modal_mass")) {
    auto M = f.Get("modal_mass").Matrix(nm, nm, true);
    if (M) {
      out.modal_mass = *M;
    } else {
      ok = false;
    }
  }
  f.Require("participation");
  auto L = f.Get("participation").Matrix(6, nm);
  if (L) {
    out.participation = *L;
  } else {
    ok = false;
  }
  return ok;
}

// Mode shapes: one 3-vector per mode (body axes), as a 3 x nm matrix.
bool ReadShapes(const View& n, const char* key, int nm, Eigen::MatrixXd& out) {
  View v = n.Get(key);
  if (!v.present()) return true;
  auto m = v.Matrix(nm, 3);
  if (!m) return false;
  out = m->transpose();
  return true;
}

}  // namespace

namespace detail {

View ModelErrorAt(const View& root, const std::string& key) {
  const View list = root.Has("bodies") ? root.Get("bodies") : root;
  const auto steps = SplitKey(key);
  if (steps.size() < 2 || steps[1].index < 0 || (steps[0].key != "bodies" && steps[0].key != "nodes"))
    return list;
  const std::string item = fmt::format("{}[{}]", steps[0].key, steps[1].index);
  const std::string member = steps.size() > 2 ? steps[2].key : std::string();
  const std::string sub = steps.size() > 3 ? steps[3].key : std::string();
  // NodeSpec's members are the node entry's keys.
  if (steps[0].key == "nodes") return root.Find(core::JoinKey(item, member));
  const View v = root.Find(item);
  if (v.path() != item) return list;
  // Mass properties are given directly or as parts summed into them.
  auto mass_key = [&](const char* k) { return v.Has(k) ? v.Get(k) : v.Has("parts") ? v.Get("parts") : v; };
  if (member == "mass") return mass_key("mass_kg");
  if (member == "com") return mass_key("com_m");
  if (member == "inertia") return mass_key("inertia_kg_m2");
  if (member == "name" || member == "parent") return v.Find(member);
  if (member == "joint") {
    const View j = v.Find("joint");
    if (sub == "type" || sub == "parent_node") return j.Find(sub);
    if (sub == "T_PF") return j.Find("parent_frame");
    if (sub == "T_BM") return j.Find("body_frame");
    return j;
  }
  if (member == "flex") return v.Find(core::JoinKey("flex", sub));
  return v;
}

bool ReadVehicle(const Document& doc, VehicleSpec& v) {
  const View root = doc.root();
  v.file = doc.file();
  root.Require("vehicle");
  root.Read("vehicle", v.name);
  root.Read("description", v.description);
  root.Require("bodies");

  // Bodies.
  std::vector<BodyEntry> bodies;
  for (const View& b : root.Get("bodies").Items()) {
    BodyEntry e;
    e.view = b;
    if (!b.CheckMap()) continue;
    b.Require("name");
    b.Read("name", e.spec.name);
    e.spec.parent = "ground";
    b.Read("parent", e.spec.parent);
    ReadMassProperties(b, e.spec);
    e.joint_name = e.spec.name;
    View j = b.Get("joint");
    e.joint_view = j;
    if (j.present() && j.CheckMap()) {
      j.Read("name", e.joint_name);
      j.Require("type");
      if (auto t = j.Get("type").Enum(JointNames()))
        e.spec.joint.type = JointNames()[static_cast<size_t>(*t)];
      if (j.OneOf({"parent_node", "parent_frame"}, false) == 0) {
        j.Read("parent_node", e.spec.joint.parent_node);
      } else {
        ReadFrame(j.Get("parent_frame"), e.spec.joint.T_PF);
      }
      ReadFrame(j.Get("body_frame"), e.spec.joint.T_BM);
      j.Read("prescribed", e.spec.joint.prescribed);
    }
    View f = b.Get("flex");
    if (f.present()) {
      FlexSpec fs;
      if (ReadFlex(f, fs, e.n_modes)) e.spec.flex = fs;
    }
    bodies.push_back(std::move(e));
  }
  if (root.Get("bodies").is_sequence() && bodies.empty())
    root.ErrorAt("bodies", "expected at least one body");

  // Names and references.
  std::vector<std::string> body_names, joint_names;
  for (const auto& e : bodies) {
    if (e.spec.name.empty()) continue;
    if (std::find(body_names.begin(), body_names.end(), e.spec.name) != body_names.end()) {
      e.view.ErrorAt("name", fmt::format("body '{}' is defined twice", e.spec.name));
    }
    if (e.spec.name == "ground")
      e.view.ErrorAt("name", "the name 'ground' is reserved for the inertial frame");
    body_names.push_back(e.spec.name);
    if (std::find(joint_names.begin(), joint_names.end(), e.joint_name) != joint_names.end()) {
      (e.joint_view.Has("name") ? e.joint_view : e.view)
          .ErrorAt("name", fmt::format("joint '{}' is defined twice", e.joint_name));
    }
    joint_names.push_back(e.joint_name);
  }
  for (const auto& e : bodies) {
    const std::string& p = e.spec.parent;
    if (p.empty() || p == "ground" || std::find(body_names.begin(), body_names.end(), p) != body_names.end())
      continue;
    const std::string s = Suggest(p, body_names);
    e.view.ErrorAt("parent", fmt::format("unknown body '{}'{}", p,
                                         s.empty() ? " (expected ground or a body of the file)"
                                                   : fmt::format(" (did you mean '{}'?)", s)));
  }

  // Nodes.
  std::vector<NodeEntry> nodes;
  std::vector<std::string> node_names;
  for (const View& n : root.Get("nodes").Items()) {
    NodeEntry e;
    e.view = n;
    if (!n.CheckMap()) continue;
    n.Require("name");
    n.Require("body");
    n.Read("name", e.spec.name);
    n.Read("body", e.spec.body);
    e.spec.T_BN = Transform::Identity();
    n.Read("position_m", e.spec.T_BN.p);
    ReadRotation(n, e.spec.T_BN.R);
    const BodyEntry* body = nullptr;
    for (const auto& b : bodies) {
      if (b.spec.name == e.spec.body) body = &b;
    }
    if (!e.spec.body.empty() && !body) {
      const std::string s = Suggest(e.spec.body, body_names);
      n.ErrorAt("body", fmt::format("unknown body '{}'{}", e.spec.body,
                                    s.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", s)));
    }
    const int nm = body ? body->n_modes : -1;
    if (nm == 0) {
      for (const char* k : {"translation_shapes", "rotation_shapes"}) {
        if (n.Has(k)) n.ErrorAt(k, fmt::format("body '{}' is rigid: it has no modes", e.spec.body));
      }
    } else if (nm > 0) {
      ReadShapes(n, "translation_shapes", nm, e.spec.translation_shapes);
      ReadShapes(n, "rotation_shapes", nm, e.spec.rotation_shapes);
    } else {
      n.Get("translation_shapes");
      n.Get("rotation_shapes");
    }
    if (!e.spec.name.empty()) {
      if (std::find(node_names.begin(), node_names.end(), e.spec.name) != node_names.end()) {
        n.ErrorAt("name", fmt::format("node '{}' is defined twice", e.spec.name));
      }
      node_names.push_back(e.spec.name);
    }
    nodes.push_back(std::move(e));
  }
  for (const auto& e : bodies) {
    const std::string& pn = e.spec.joint.parent_node;
    if (pn.empty()) continue;
    const NodeEntry* n = nullptr;
    for (const auto& x : nodes) {
      if (x.spec.name == pn) n = &x;
    }
    if (!n) {
      const std::string s = Suggest(pn, node_names);
      e.joint_view.ErrorAt("parent_node",
                           fmt::format("unknown node '{}'{}", pn,
                                       s.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", s)));
    } else if (n->spec.body != e.spec.parent) {
      e.joint_view.ErrorAt("parent_node", fmt::format("node '{}' is on body '{}', not on the parent '{}'", pn,
                                                      n->spec.body, e.spec.parent));
    }
  }

  // Compile (only a file without errors so far: the builder stops at its first refusal).
  bool compiled = false;
  if (doc.ok()) {
    for (const auto& e : bodies) v.builder.AddBody(e.spec);
    for (const auto& e : nodes) v.builder.AddNode(e.spec);
    auto m = v.builder.Compile();
    if (m.ok()) {
      v.model = std::move(*m);
      compiled = true;
    } else {
      ModelErrorAt(root, m.error().key).Error(m.error().message);
    }
  }
  for (const auto& e : bodies) {
    JointInfo j;
    j.name = e.joint_name;
    j.body = e.spec.name;
    if (auto t = dynamics::JointTypeFromName(e.spec.joint.type)) j.type = *t;
    v.joints.push_back(j);
  }

  // Devices.
  const auto entries = root.Get("devices").Items();
  std::vector<std::string> dev_names;
  std::vector<std::uint32_t> ids;
  for (size_t i = 0; i < entries.size(); ++i) {
    DeviceSpec d;
    const int errors_before = doc.error_count();
    if (!ReadDeviceEntry(entries[i], static_cast<int>(i), d, false)) continue;
    const View& e = entries[i];
    bool good = true;
    if (std::find(dev_names.begin(), dev_names.end(), d.config.name) != dev_names.end()) {
      e.ErrorAt("name", fmt::format("device '{}' is defined twice", d.config.name));
      good = false;
    }
    dev_names.push_back(d.config.name);
    if (std::find(ids.begin(), ids.end(), d.config.device_id) != ids.end()) {
      e.ErrorAt(e.Has("device_id") ? "device_id" : "name",
                fmt::format("device_id {} is already used by another device (ids key the random streams)",
                            d.config.device_id));
      good = false;
    }
    ids.push_back(d.config.device_id);
    if (!d.config.node.empty() &&
        std::find(node_names.begin(), node_names.end(), d.config.node) == node_names.end()) {
      const std::string s = Suggest(d.config.node, node_names);
      e.ErrorAt("node", fmt::format("unknown node '{}'{}", d.config.node,
                                    s.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", s)));
      good = false;
    }
    // The device's own checks, unless the entry already has an error (one message per mistake).
    if (good && compiled && doc.error_count() == errors_before) ValidateDevice(e, d, v.model);
    v.devices.push_back(std::move(d));
  }
  return doc.ok();
}

}  // namespace detail

namespace {
core::Result<VehicleSpec> FromDocument(core::Result<Document> doc) {
  if (!doc.ok()) return doc.error();
  VehicleSpec v;
  detail::ReadVehicle(*doc, v);
  if (auto s = doc->Finish(); !s.ok()) return s.error();
  return v;
}
}  // namespace

core::Result<VehicleSpec> LoadVehicle(const std::string& path) {
  auto r = FromDocument(Document::Load(path));
  if (r.ok()) r->file = detail::NormalPath(path);
  return r;
}

core::Result<VehicleSpec> ParseVehicle(const std::string& text, const std::string& name) {
  return FromDocument(Document::Parse(text, name));
}

core::Result<dynamics::Model> CompileModel(const VehicleSpec& vehicle, const dynamics::Environment& env) {
  dynamics::ModelBuilder b = vehicle.builder;
  b.SetEnvironment(env);
  return b.Compile();
}

core::Result<std::vector<std::shared_ptr<devices::Device>>> CreateDevices(
    const VehicleSpec& vehicle, integrate::MultibodySystem& system, std::uint64_t run_seed,
    std::uint32_t spacecraft_id, devices::DeviceSet& set, devices::RelativeStateSource* relative_source) {
  return CreateDevices(vehicle.devices, system, run_seed, spacecraft_id, set, relative_source);
}

}  // namespace fast::scenario
