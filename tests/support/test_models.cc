#include "test_models.h"

#include "fast/math/rotation.h"

namespace fast::dynamics::testing {
namespace {

double Uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Vec3 RandomVec(std::mt19937& rng, double s) {
  return Vec3(Uniform(rng, -s, s), Uniform(rng, -s, s), Uniform(rng, -s, s));
}

// Uniform in [-s, s]; from the seeded stream (Eigen's Random uses the global std::rand).
Eigen::MatrixXd RandomMat(std::mt19937& rng, int rows, int cols, double s) {
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i) m(i, j) = Uniform(rng, -s, s);
  }
  return m;
}

}  // namespace

Transform RandomPose(std::mt19937& rng, double offset) {
  Transform T;
  T.R = math::RotFromVector(RandomVec(rng, 2.0));
  T.p = RandomVec(rng, offset);
  return T;
}

void RandomMass(std::mt19937& rng, BodySpec& b) {
  b.mass = Uniform(rng, 0.5, 3.0);
  b.com = RandomVec(rng, 0.3);
  const double a = Uniform(rng, 0.2, 1.0), c = Uniform(rng, 0.2, 1.0);
  const double lo = std::abs(a - c) + 0.05, hi = a + c - 0.05;
  const double bb = Uniform(rng, lo, hi);
  const Mat3 R = math::RotFromVector(RandomVec(rng, 2.0));
  b.inertia = R * Vec3(a, bb, c).asDiagonal() * R.transpose();
}

ModelBuilder RandomTree(std::uint32_t seed, const RandomTreeOptions& o) {
  std::mt19937 rng(seed);
  ModelBuilder mb;
  std::vector<int> flex_modes(o.bodies, 0);
  for (int i = 0; i < o.bodies; ++i) {
    BodySpec b;
    b.name = "b" + std::to_string(i);
    RandomMass(rng, b);
    int type = std::uniform_int_distribution<int>(0, 7)(rng);
    if (o.all_joint_types && i >= 1 && i <= 8) type = i - 1;
    if (i == 0 && o.free_root) type = static_cast<int>(JointType::kFree);
    b.joint.type = kJointTypeNames[type];
    b.joint.prescribed = i == o.prescribed_body;
    b.joint.T_PF = RandomPose(rng);
    b.joint.T_BM = RandomPose(rng, 0.3);
    if (i % 3 == 1) b.joint.T_BM = Transform::Identity();  // the fast paths for M = B
    if (i > 0) {
      const int parent = std::uniform_int_distribution<int>(0, i - 1)(rng);
      b.parent = "b" + std::to_string(parent);
      if (flex_modes[parent] > 0) {
        // Hang it on a flexible node of the parent: translation shapes in every mode, rotation in mode 0
        // only (exact node kinematics; see multibody.cc).
        const int nm = flex_modes[parent];
        NodeSpec n;
        n.name = b.name + ".hinge";
        n.body = b.parent;
        n.T_BN = RandomPose(rng);
        n.translation_shapes = RandomMat(rng, 3, nm, 0.2);
        n.rotation_shapes = Eigen::MatrixXd::Zero(3, nm);
        n.rotation_shapes.col(0) = RandomVec(rng, 0.3);
        mb.AddNode(n);
        b.joint.parent_node = n.name;
      }
    }
    if (o.flexible && i % 4 == 2) {
      const int nm = 1 + i % 3;
      FlexSpec f;
      f.modal_mass = Eigen::MatrixXd::Identity(nm, nm) * 0.5;
      f.stiffness = Eigen::MatrixXd::Zero(nm, nm);
      for (int k = 0; k < nm; ++k) f.stiffness(k, k) = Uniform(rng, 5.0, 50.0);
      f.damping = Eigen::MatrixXd::Zero(nm, nm);
      f.participation = RandomMat(rng, 6, nm, 0.1);
      b.flex = f;
      flex_modes[i] = nm;
      NodeSpec tip;
      tip.name = b.name + ".tip";
      tip.body = b.name;
      tip.T_BN = RandomPose(rng);
      tip.translation_shapes = RandomMat(rng, 3, nm, 0.2);
      tip.rotation_shapes = RandomMat(rng, 3, nm, 0.2);
      mb.AddNode(tip);
    }
    NodeSpec n;
    n.name = b.name + ".node";
    n.body = b.name;
    n.T_BN = RandomPose(rng);
    mb.AddNode(n);
    mb.AddBody(b);
  }
  return mb;
}

State RandomState(const Model& m, std::mt19937& rng, double speed) {
  State s = State::Zero(m);
  for (const Body& b : m.bodies()) {
    for (int k = 0; k < b.nq_joint; ++k) s.q[b.q_index + k] = Uniform(rng, -1.0, 1.0);
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) s.q.segment<4>(b.q_index).normalize();
    for (int k = 0; k < b.n_modes; ++k) s.q[b.q_modes + k] = Uniform(rng, -0.05, 0.05);
  }
  for (int k = 0; k < m.nu(); ++k) s.u[k] = Uniform(rng, -speed, speed);
  return s;
}

Loads RandomLoads(const Model& m, std::mt19937& rng) {
  Loads l(m);
  for (int k = 0; k < m.nu(); ++k) l.tau[k] = Uniform(rng, -1.0, 1.0);
  for (size_t k = 0; k < m.nodes().size(); ++k) {
    const Frame f = static_cast<Frame>(k % 3);
    l.AddNodeWrench(static_cast<int>(k), f, RandomVec(rng, 2.0), RandomVec(rng, 1.0));
  }
  return l;
}

ModelBuilder Chain(JointType root, int links) {
  ModelBuilder mb;
  BodySpec base;
  base.name = "base";
  base.mass = 10.0;
  base.inertia = Vec3(1.0, 1.2, 1.5).asDiagonal();
  base.joint.type = JointTypeName(root);
  mb.AddBody(base);
  std::string parent = "base";
  for (int i = 0; i < links; ++i) {
    BodySpec b;
    b.name = "link" + std::to_string(i);
    b.parent = parent;
    b.mass = 1.0;
    b.com = Vec3(0.5, 0, 0);
    b.inertia = Vec3(0.001, 1.0 / 12, 1.0 / 12).asDiagonal();
    b.joint.type = "pin";
    b.joint.T_PF.p = Vec3(i == 0 ? 0.5 : 1.0, 0, 0);
    b.joint.T_PF.R = math::RotX(0.3 * (i % 2 ? 1 : -1));  // alternate axes so the chain is spatial
    mb.AddBody(b);
    parent = b.name;
  }
  return mb;
}

}  // namespace fast::dynamics::testing
