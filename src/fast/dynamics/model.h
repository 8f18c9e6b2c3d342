// The compiled, immutable multibody model (DESIGN.md section 3) and the builder that validates it.
//
// A model is an open tree of bodies rooted at the inertial frame (ground). Each body hangs from its
// parent by one joint. The joint's inboard frame F is a node on the parent (or a fixed frame in
// ground); its outboard frame M is fixed in the child body. Bodies are stored in topological order
// (parent index < child index), so sweeps are plain loops.
//
// Generalised coordinates: each body owns a contiguous segment of q and u: first its joint's
// coordinates, then (flexible bodies) its modal coordinates eta and rates eta_dot.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/math/spatial.h"

namespace fast::dynamics {

using math::Mat3;
using math::Mat6;
using math::Transform;
using math::Vec3;
using math::Vec6;

// Joint types and their coordinates (q) and speeds (u), all in the joint frames F (inboard) and M:
//   pin          q = angle about F.z                       u = qdot
//   slider       q = displacement along F.z                u = qdot
//   planar       q = [x, y, angle]: translate in F.xy, rotate about F.z      u = qdot
//   gimbal       q = [a, b], R_FM = Rx(a) Ry(b)            u = qdot
//   translation  q = p_FM in F                             u = qdot
//   spherical    q = [a, b, c], R_FM = Rx(a) Ry(b) Rz(c)   u = qdot (singular at b = +-90 deg)
//   ball         q = quaternion [w,x,y,z] of R_FM          u = w_FM expressed in M
//   free         q = [quaternion R_FM, p_FM in F]          u = [w_FM in M, v of M's origin in M]
enum class JointType { kPin, kSlider, kPlanar, kGimbal, kTranslation, kSpherical, kBall, kFree };

inline constexpr const char* kJointTypeNames[] = {"pin",         "slider",    "planar", "gimbal",
                                                  "translation", "spherical", "ball",   "free"};
const char* JointTypeName(JointType t);
std::optional<JointType> JointTypeFromName(const std::string& name);
int JointNq(JointType t);
int JointNu(JointType t);

// Gravity and central-body fields; they act as forces at each body's centre of mass.
struct Environment {
  enum class Kind { kNone, kUniform, kCentralBody };
  Kind kind = Kind::kNone;
  Vec3 g_W = Vec3(0, 0, -9.80665);  // kUniform: gravitational acceleration in the inertial frame, m/s^2
  double mu = 3.986004418e14;       // kCentralBody: gravitational parameter, m^3/s^2 (Earth)
  double j2 = 0.0;                  // kCentralBody: J2 (Earth 1.08262668e-3), pole along inertial z
  double r_eq = 6378137.0;          // kCentralBody: equatorial radius, m

  static Environment None() { return {}; }
  static Environment Uniform(const Vec3& g_W);
  static Environment CentralBody(double mu, double j2 = 0.0, double r_eq = 6378137.0);
};

// ---- Builder input ----

struct JointSpec {
  std::string type = "free";
  std::string parent_node;  // a node on the parent; if empty, T_PF below is used
  Transform T_PF;           // F in the parent body frame (or in the inertial frame for ground)
  Transform T_BM;           // M in the child body frame
  bool prescribed = false;  // motion given by the caller's accelerations, not computed
};

struct FlexSpec {
  Eigen::MatrixXd modal_mass;     // nm x nm, symmetric positive definite (identity if empty)
  Eigen::MatrixXd stiffness;      // nm x nm, symmetric positive semidefinite, N/m-like per mode
  Eigen::MatrixXd damping;        // nm x nm, symmetric positive semidefinite
  Eigen::MatrixXd participation;  // 6 x nm rigid-elastic coupling [angular; linear] about the body origin
};

struct BodySpec {
  std::string name;
  std::string parent;               // "" or "ground": the inertial frame
  double mass = 1.0;                // kg
  Vec3 com = Vec3::Zero();          // centre of mass in the body frame, m
  Mat3 inertia = Mat3::Identity();  // about the centre of mass, body axes, kg m^2
  JointSpec joint;
  std::optional<FlexSpec> flex;
};

struct NodeSpec {
  std::string name;
  std::string body;
  Transform T_BN;                      // node frame in the body frame (undeformed)
  Eigen::MatrixXd translation_shapes;  // 3 x nm (flexible bodies): deflection per mode, body axes
  Eigen::MatrixXd rotation_shapes;     // 3 x nm: small rotation per mode, body axes
};

// ---- Compiled model ----

struct Body {
  std::string name;
  int parent = -1;       // -1: ground
  int parent_node = -1;  // node on the parent that is the joint's F frame (-1 for ground)
  Transform T_WF;        // ground parent only: F in the inertial frame
  Transform T_MB;        // the body frame in M
  bool T_MB_identity = true;
  int s_axis = -1;          // a 1-speed joint whose motion subspace is a unit basis vector: its index
  bool s_identity = false;  // a free joint with M = B: the motion subspace is the identity
  bool s_const = false;     // pin, slider, translation, ball, free: S in body axes is constant
  Mat6 S_B = Mat6::Zero();  // that constant subspace (first nu_joint columns)
  JointType joint = JointType::kFree;
  bool prescribed = false;
  int nq_joint = 0, nu_joint = 0;
  int q_index = 0, u_index = 0;  // start of this body's segments in q and u
  int n_modes = 0;
  int q_modes = 0, u_modes = 0;  // start of eta in q and of eta_dot in u
  double mass = 0;
  Vec3 com = Vec3::Zero();
  Mat3 inertia_com = Mat3::Zero();
  Mat6 I_B = Mat6::Zero();       // spatial inertia about the body origin
  bool rigid_free_leaf = false;  // s_identity, rigid, no children: ABA inverts I_B, precomputed
  Mat6 I_B_inv = Mat6::Zero();   // its inverse then
  Eigen::MatrixXd L, Mee, K, D;  // flexible: 6 x nm participation, nm x nm mass/stiffness/damping
  std::vector<int> children;
};

struct Node {
  std::string name;
  int body = -1;
  Transform T_BN;
  bool flexible = false;  // has non-zero mode shapes
  Eigen::MatrixXd Phi;    // 3 x nm translation shapes (body axes)
  Eigen::MatrixXd Psi;    // 3 x nm rotation shapes (body axes)
};

class Model {
 public:
  int nq() const { return nq_; }
  int nu() const { return nu_; }
  int num_bodies() const { return static_cast<int>(bodies_.size()); }
  int max_modes() const { return max_modes_; }
  const std::vector<Body>& bodies() const { return bodies_; }
  const std::vector<Node>& nodes() const { return nodes_; }
  const Body& body(int i) const { return bodies_[i]; }
  const Node& node(int i) const { return nodes_[i]; }
  const Environment& environment() const { return env_; }
  // Index by name, or -1.
  int FindBody(const std::string& name) const;
  int FindNode(const std::string& name) const;
  // Coordinates at the joint zero: identity quaternions, zero angles and offsets, zero modes.
  Eigen::VectorXd ZeroQ() const;

 private:
  friend class ModelBuilder;
  std::vector<Body> bodies_;
  std::vector<Node> nodes_;
  Environment env_;
  int nq_ = 0, nu_ = 0, max_modes_ = 0;
};

// Collects bodies and nodes in any order, then validates and compiles them.
class ModelBuilder {
 public:
  ModelBuilder& AddBody(BodySpec spec);
  ModelBuilder& AddNode(NodeSpec spec);
  ModelBuilder& SetEnvironment(const Environment& env);
  // Refuses a bad model with an error naming the body, joint or node. Its Error::key is the
  // rejected spec, by the order it was added: "bodies[i]" or "nodes[i]", then the member when one
  // is at fault ("bodies[2].inertia", "bodies[0].joint.parent_node", "bodies[1].flex.stiffness",
  // "nodes[3].translation_shapes"); a cycle names its first body's parent ("bodies[i].parent"),
  // two roots the second root ("bodies[i]"); a model without bodies or without a root is "bodies".
  core::Result<Model> Compile() const;

 private:
  std::vector<BodySpec> bodies_;
  std::vector<NodeSpec> nodes_;
  Environment env_;
};

}  // namespace fast::dynamics
