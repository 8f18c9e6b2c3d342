#include "fast/dynamics/model.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>

namespace fast::dynamics {
namespace {

using core::Error;

bool AllFinite(const Eigen::MatrixXd& m) {
  return m.allFinite();
}

std::string Shape(const Eigen::MatrixXd& m) {
  return fmt::format("{}x{}", m.rows(), m.cols());
}

// Checks a matrix is rows x cols; names body and matrix in the error, whose key is `key`.
std::optional<Error> CheckShape(const std::string& body, const char* what, const Eigen::MatrixXd& m,
                                Eigen::Index rows, Eigen::Index cols, const std::string& key) {
  if (m.rows() != rows || m.cols() != cols) {
    return Error{fmt::format("body '{}': {} matrix is {}, expected {}x{}", body, what, Shape(m), rows, cols),
                 key};
  }
  if (!AllFinite(m))
    return Error{fmt::format("body '{}': {} matrix has a non-finite entry", body, what), key};
  return std::nullopt;
}

// Error::key of body i's member ("bodies[2].inertia"; "bodies[2]" for the body itself).
std::string BodyKey(int i, std::string_view member = {}) {
  return core::JoinKey(fmt::format("bodies[{}]", i), member);
}
std::string NodeKey(int i, std::string_view member = {}) {
  return core::JoinKey(fmt::format("nodes[{}]", i), member);
}

// Symmetric to a relative 1e-9 and eigenvalues >= -1e-12 * scale (> when strict).
bool SymmetricDefinite(const Eigen::MatrixXd& m, bool strict) {
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m);
  const double lo = es.eigenvalues().minCoeff();
  return strict ? lo > 1e-12 * scale : lo >= -1e-12 * scale;
}

}  // namespace

const char* JointTypeName(JointType t) {
  return kJointTypeNames[static_cast<int>(t)];
}

std::optional<JointType> JointTypeFromName(const std::string& name) {
  for (int i = 0; i < 8; ++i) {
    if (name == kJointTypeNames[i]) return static_cast<JointType>(i);
  }
  return std::nullopt;
}

int JointNq(JointType t) {
  switch (t) {
    case JointType::kPin:
    case JointType::kSlider:
      return 1;
    case JointType::kGimbal:
      return 2;
    case JointType::kPlanar:
    case JointType::kTranslation:
    case JointType::kSpherical:
      return 3;
    case JointType::kBall:
      return 4;
    case JointType::kFree:
      return 7;
  }
  return 0;
}

int JointNu(JointType t) {
  switch (t) {
    case JointType::kBall:
      return 3;
    case JointType::kFree:
      return 6;
    default:
      return JointNq(t);
  }
}

Environment Environment::Uniform(const Vec3& g_W) {
  Environment e;
  e.kind = Kind::kUniform;
  e.g_W = g_W;
  return e;
}

Environment Environment::CentralBody(double mu, double j2, double r_eq) {
  Environment e;
  e.kind = Kind::kCentralBody;
  e.mu = mu;
  e.j2 = j2;
  e.r_eq = r_eq;
  return e;
}

int Model::FindBody(const std::string& name) const {
  for (int i = 0; i < num_bodies(); ++i) {
    if (bodies_[i].name == name) return i;
  }
  return -1;
}

int Model::FindNode(const std::string& name) const {
  for (int i = 0; i < static_cast<int>(nodes_.size()); ++i) {
    if (nodes_[i].name == name) return i;
  }
  return -1;
}

Eigen::VectorXd Model::ZeroQ() const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nq_);
  for (const Body& b : bodies_) {
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) q[b.q_index] = 1.0;
  }
  return q;
}

ModelBuilder& ModelBuilder::AddBody(BodySpec spec) {
  bodies_.push_back(std::move(spec));
  return *this;
}

ModelBuilder& ModelBuilder::AddNode(NodeSpec spec) {
  nodes_.push_back(std::move(spec));
  return *this;
}

ModelBuilder& ModelBuilder::SetEnvironment(const Environment& env) {
  env_ = env;
  return *this;
}

core::Result<Model> ModelBuilder::Compile() const {
  if (bodies_.empty()) return Error{"model has no bodies", "bodies"};
  const int n = static_cast<int>(bodies_.size());
  std::map<std::string, int> index;
  for (int i = 0; i < n; ++i) {
    const BodySpec& b = bodies_[i];
    if (b.name.empty()) return Error{fmt::format("body #{} has no name", i), BodyKey(i, "name")};
    if (b.name == "ground")
      return Error{"body name 'ground' is reserved for the inertial frame", BodyKey(i, "name")};
    if (!index.emplace(b.name, i).second)
      return Error{fmt::format("body '{}' is defined twice", b.name), BodyKey(i, "name")};
  }

  // Per-body checks: mass properties, joint type, flexible data.
  for (int i = 0; i < n; ++i) {
    const BodySpec& b = bodies_[i];
    if (!(b.mass > 0) || !std::isfinite(b.mass)) {
      return Error{fmt::format("body '{}': mass must be positive and finite (got {})", b.name, b.mass),
                   BodyKey(i, "mass")};
    }
    if (!b.com.allFinite())
      return Error{fmt::format("body '{}': centre of mass is not finite", b.name), BodyKey(i, "com")};
    if (auto e = CheckShape(b.name, "inertia", b.inertia, 3, 3, BodyKey(i, "inertia"))) return *e;
    if (!SymmetricDefinite(b.inertia, true)) {
      return Error{fmt::format("body '{}': inertia is not symmetric positive definite", b.name),
                   BodyKey(i, "inertia")};
    }
    const Eigen::Vector3d pm = Eigen::SelfAdjointEigenSolver<Mat3>(b.inertia).eigenvalues();
    const double tol = 1e-12 * pm.maxCoeff();
    if (pm[0] + pm[1] < pm[2] - tol) {
      return Error{
          fmt::format(
              "body '{}': inertia breaks the triangle inequality (principal moments {:g}, {:g}, {:g})",
              b.name, pm[0], pm[1], pm[2]),
          BodyKey(i, "inertia")};
    }
    if (!JointTypeFromName(b.joint.type)) {
      return Error{fmt::format("joint of body '{}': unknown joint type '{}' (expected pin, slider, planar, "
                               "gimbal, translation, "
                               "spherical, ball or free)",
                               b.name, b.joint.type),
                   BodyKey(i, "joint.type")};
    }
    if (!b.joint.T_PF.R.allFinite() || !b.joint.T_PF.p.allFinite() || !b.joint.T_BM.R.allFinite() ||
        !b.joint.T_BM.p.allFinite() ||
        (b.joint.T_PF.R.transpose() * b.joint.T_PF.R - Mat3::Identity()).norm() > 1e-9 ||
        (b.joint.T_BM.R.transpose() * b.joint.T_BM.R - Mat3::Identity()).norm() > 1e-9) {
      return Error{fmt::format("joint of body '{}': joint frame rotation is not orthonormal", b.name),
                   BodyKey(i, "joint")};
    }
    if (b.flex) {
      const FlexSpec& f = *b.flex;
      const Eigen::Index nm = f.stiffness.rows();
      if (nm == 0)
        return Error{fmt::format("body '{}': flexible body has no modes", b.name), BodyKey(i, "flex")};
      if (nm > 64)
        return Error{fmt::format("body '{}': {} modes, at most 64 per body", b.name, nm), BodyKey(i, "flex")};
      if (auto e = CheckShape(b.name, "stiffness", f.stiffness, nm, nm, BodyKey(i, "flex.stiffness")))
        return *e;
      if (auto e = CheckShape(b.name, "damping", f.damping, nm, nm, BodyKey(i, "flex.damping"))) return *e;
      if (auto e =
              CheckShape(b.name, "participation", f.participation, 6, nm, BodyKey(i, "flex.participation")))
        return *e;
      if (f.modal_mass.size() != 0) {
        if (auto e = CheckShape(b.name, "modal mass", f.modal_mass, nm, nm, BodyKey(i, "flex.modal_mass")))
          return *e;
        if (!SymmetricDefinite(f.modal_mass, true)) {
          return Error{fmt::format("body '{}': modal mass matrix is not symmetric positive definite", b.name),
                       BodyKey(i, "flex.modal_mass")};
        }
      }
      if (!SymmetricDefinite(f.stiffness, false)) {
        return Error{
            fmt::format("body '{}': stiffness matrix is not symmetric positive semidefinite", b.name),
            BodyKey(i, "flex.stiffness")};
      }
      if (!SymmetricDefinite(f.damping, false)) {
        return Error{fmt::format("body '{}': damping matrix is not symmetric positive semidefinite", b.name),
                     BodyKey(i, "flex.damping")};
      }
    }
  }

  // Tree structure: exactly one root, known parents, no cycles.
  int root = -1;
  for (int i = 0; i < n; ++i) {
    const BodySpec& b = bodies_[i];
    if (b.parent.empty() || b.parent == "ground") {
      if (root >= 0) {
        return Error{fmt::format("bodies '{}' and '{}' both attach to ground: a model has exactly one root",
                                 bodies_[root].name, b.name),
                     BodyKey(i)};
      }
      root = i;
    } else if (!index.count(b.parent)) {
      return Error{fmt::format("body '{}': parent '{}' is not a body of the model", b.name, b.parent),
                   BodyKey(i, "parent")};
    }
  }
  for (int i = 0; i < n; ++i) {
    // Walk up at most n steps; more means a cycle.
    std::vector<std::string> path{bodies_[i].name};
    int cur = i;
    for (int steps = 0;; ++steps) {
      const std::string& p = bodies_[cur].parent;
      if (p.empty() || p == "ground") break;
      cur = index.at(p);
      path.push_back(bodies_[cur].name);
      if (cur == i || steps > n) {
        std::string s;
        for (const auto& nm : path) s += (s.empty() ? "" : " -> ") + nm;
        return Error{fmt::format("bodies form a cycle: {}", s), BodyKey(i, "parent")};
      }
    }
  }
  if (root < 0) return Error{"no body attaches to ground: the model has no root", "bodies"};

  // Topological order: breadth first from the root, children in declaration order.
  std::vector<int> order{root};
  for (size_t k = 0; k < order.size(); ++k) {
    for (int i = 0; i < n; ++i) {
      if (!bodies_[i].parent.empty() && bodies_[i].parent != "ground" &&
          index.at(bodies_[i].parent) == order[k]) {
        order.push_back(i);
      }
    }
  }
  std::vector<int> new_index(n);
  for (int k = 0; k < n; ++k) new_index[order[k]] = k;

  Model m;
  m.env_ = env_;
  m.bodies_.resize(n);
  int qi = 0, ui = 0;
  for (int k = 0; k < n; ++k) {
    const BodySpec& s = bodies_[order[k]];
    Body& b = m.bodies_[k];
    b.name = s.name;
    b.parent = (s.parent.empty() || s.parent == "ground") ? -1 : new_index[index.at(s.parent)];
    b.joint = *JointTypeFromName(s.joint.type);
    b.prescribed = s.joint.prescribed;
    b.nq_joint = JointNq(b.joint);
    b.nu_joint = JointNu(b.joint);
    b.T_MB = s.joint.T_BM.Inverse();
    b.T_MB_identity = s.joint.T_BM.R.isIdentity(0) && s.joint.T_BM.p.isZero(0);
    if (b.T_MB_identity && b.joint == JointType::kPin) b.s_axis = 2;
    if (b.T_MB_identity && b.joint == JointType::kSlider) b.s_axis = 5;
    b.s_identity = b.T_MB_identity && b.joint == JointType::kFree;
    b.s_const = b.joint == JointType::kPin || b.joint == JointType::kSlider ||
                b.joint == JointType::kTranslation || b.joint == JointType::kBall ||
                b.joint == JointType::kFree;
    if (b.s_const) {
      // The joint's subspace in M axes is constant for these types; carry it to body axes once.
      Mat6 S_M = Mat6::Zero();
      switch (b.joint) {
        case JointType::kPin:
          S_M(2, 0) = 1;
          break;
        case JointType::kSlider:
          S_M(5, 0) = 1;
          break;
        case JointType::kTranslation:
          S_M.block<3, 3>(3, 0).setIdentity();
          break;
        case JointType::kBall:
          S_M.topLeftCorner<3, 3>().setIdentity();
          break;
        default:
          S_M.setIdentity();
          break;
      }
      for (int j = 0; j < b.nu_joint; ++j) b.S_B.col(j) = b.T_MB.MotionToChild(S_M.col(j));
    }
    b.mass = s.mass;
    b.com = s.com;
    b.inertia_com = 0.5 * (s.inertia + s.inertia.transpose());
    b.I_B = math::SpatialInertia(b.mass, b.com, b.inertia_com);
    b.q_index = qi;
    b.u_index = ui;
    qi += b.nq_joint;
    ui += b.nu_joint;
    if (s.flex) {
      const FlexSpec& f = *s.flex;
      b.n_modes = static_cast<int>(f.stiffness.rows());
      b.L = f.participation;
      b.Mee = f.modal_mass.size() ? Eigen::MatrixXd(f.modal_mass)
                                  : Eigen::MatrixXd(Eigen::MatrixXd::Identity(b.n_modes, b.n_modes));
      b.K = f.stiffness;
      b.D = f.damping;
      // The whole body's mass matrix [I_B L; L^T Mee] must be positive definite.
      Eigen::MatrixXd full(6 + b.n_modes, 6 + b.n_modes);
      full << b.I_B, b.L, b.L.transpose(), b.Mee;
      if (!SymmetricDefinite(full, true)) {
        return Error{
            fmt::format("body '{}': participation matrix is too large for the mass: [inertia, participation; "
                        "participation^T, modal mass] is not positive definite",
                        b.name),
            BodyKey(order[k], "flex.participation")};
      }
      b.q_modes = qi;
      b.u_modes = ui;
      qi += b.n_modes;
      ui += b.n_modes;
      m.max_modes_ = std::max(m.max_modes_, b.n_modes);
    }
    if (b.parent >= 0) m.bodies_[b.parent].children.push_back(k);
  }
  m.nq_ = qi;
  m.nu_ = ui;
  for (Body& b : m.bodies_) {
    // A rigid free body with nothing outboard: its articulated inertia is its own, constant.
    const Eigen::LLT<Mat6> llt(b.I_B);
    b.rigid_free_leaf =
        b.s_identity && b.children.empty() && b.n_modes == 0 && !b.prescribed && llt.info() == Eigen::Success;
    if (b.rigid_free_leaf) b.I_B_inv = llt.solve(Mat6::Identity());
  }

  // Nodes: user nodes first, then one inboard node per joint given by a pose.
  for (int i = 0; i < static_cast<int>(nodes_.size()); ++i) {
    const NodeSpec& s = nodes_[i];
    if (s.name.empty()) return Error{"a node has no name", NodeKey(i, "name")};
    if (m.FindNode(s.name) >= 0)
      return Error{fmt::format("node '{}' is defined twice", s.name), NodeKey(i, "name")};
    const int bi = m.FindBody(s.body);
    if (bi < 0)
      return Error{fmt::format("node '{}': body '{}' is not a body of the model", s.name, s.body),
                   NodeKey(i, "body")};
    Node nd;
    nd.name = s.name;
    nd.body = bi;
    nd.T_BN = s.T_BN;
    const Body& b = m.bodies_[bi];
    const bool has_shapes = s.translation_shapes.size() || s.rotation_shapes.size();
    if (has_shapes && b.n_modes == 0) {
      return Error{fmt::format("node '{}': mode shapes given but body '{}' is rigid", s.name, s.body),
                   NodeKey(i, s.translation_shapes.size() ? "translation_shapes" : "rotation_shapes")};
    }
    if (b.n_modes > 0) {
      nd.Phi = s.translation_shapes.size() ? s.translation_shapes : Eigen::MatrixXd::Zero(3, b.n_modes);
      nd.Psi = s.rotation_shapes.size() ? s.rotation_shapes : Eigen::MatrixXd::Zero(3, b.n_modes);
      if (nd.Phi.rows() != 3 || nd.Phi.cols() != b.n_modes || nd.Psi.rows() != 3 ||
          nd.Psi.cols() != b.n_modes) {
        return Error{fmt::format("node '{}': mode shapes are {} and {}, expected 3x{} each", s.name,
                                 Shape(nd.Phi), Shape(nd.Psi), b.n_modes),
                     NodeKey(i)};
      }
      nd.flexible = !nd.Phi.isZero(0) || !nd.Psi.isZero(0);
    }
    m.nodes_.push_back(std::move(nd));
  }
  for (int k = 0; k < n; ++k) {
    const BodySpec& s = bodies_[order[k]];
    Body& b = m.bodies_[k];
    if (b.parent < 0) {
      if (!s.joint.parent_node.empty()) {
        return Error{
            fmt::format("joint of body '{}': a root joint takes a pose in ground, not a node", b.name),
            BodyKey(order[k], "joint.parent_node")};
      }
      b.T_WF = s.joint.T_PF;
      continue;
    }
    if (!s.joint.parent_node.empty()) {
      const int ni = m.FindNode(s.joint.parent_node);
      if (ni < 0 || m.nodes_[ni].body != b.parent) {
        return Error{fmt::format("joint of body '{}': node '{}' is not a node of parent '{}'", b.name,
                                 s.joint.parent_node, m.bodies_[b.parent].name),
                     BodyKey(order[k], "joint.parent_node")};
      }
      b.parent_node = ni;
    } else {
      Node nd;
      nd.name = b.name + ".inboard";
      nd.body = b.parent;
      nd.T_BN = s.joint.T_PF;
      const int pm = m.bodies_[b.parent].n_modes;
      if (pm > 0) {
        nd.Phi = Eigen::MatrixXd::Zero(3, pm);
        nd.Psi = Eigen::MatrixXd::Zero(3, pm);
      }
      b.parent_node = static_cast<int>(m.nodes_.size());
      m.nodes_.push_back(std::move(nd));
    }
  }
  return m;
}

}  // namespace fast::dynamics
