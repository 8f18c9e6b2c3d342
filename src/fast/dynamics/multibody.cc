// Kinematics, loads, node queries and conserved quantities.
#include "fast/dynamics/multibody.h"

#include <cmath>

#include "fast/math/rotation.h"

namespace fast::dynamics {

using math::CrossMotion;
using math::Mat3;
using math::QuatToRot;
using math::Vec4;

namespace {

// Quaternion stabilisation rate for integrators that do not renormalise (CVODE): pulls |q| to 1
// along q itself, which leaves the rotation, and so the dynamics, unchanged.
constexpr double kQuatStabilisation = 1.0;

Mat3 UnitQuatToRot(const double* q) {
  Vec4 v(q[0], q[1], q[2], q[3]);
  return QuatToRot(v / v.norm());
}

// Joint transform, motion subspace (M axes) and its apparent derivative times u (M axes).
void JointKinematics(JointType t, const double* q, const double* u, Transform& T_FM,
                     Eigen::Matrix<double, 6, 6>& S, Vec6& cJ) {
  cJ.setZero();
  switch (t) {
    case JointType::kPin:
      T_FM.R = math::RotZ(q[0]);
      T_FM.p.setZero();
      S.col(0) << 0, 0, 1, 0, 0, 0;
      break;
    case JointType::kSlider:
      T_FM.R.setIdentity();
      T_FM.p = Vec3(0, 0, q[0]);
      S.col(0) << 0, 0, 0, 0, 0, 1;
      break;
    case JointType::kPlanar: {
      const double c = std::cos(q[2]), s = std::sin(q[2]);
      T_FM.R = math::RotZ(q[2]);
      T_FM.p = Vec3(q[0], q[1], 0);
      S.col(0) << 0, 0, 0, c, -s, 0;
      S.col(1) << 0, 0, 0, s, c, 0;
      S.col(2) << 0, 0, 1, 0, 0, 0;
      cJ << 0, 0, 0, u[2] * (-s * u[0] + c * u[1]), u[2] * (-c * u[0] - s * u[1]), 0;
      break;
    }
    case JointType::kGimbal: {
      const double cb = std::cos(q[1]), sb = std::sin(q[1]);
      T_FM.R = math::RotX(q[0]) * math::RotY(q[1]);
      T_FM.p.setZero();
      S.col(0) << cb, 0, sb, 0, 0, 0;
      S.col(1) << 0, 1, 0, 0, 0, 0;
      cJ << -sb * u[1] * u[0], 0, cb * u[1] * u[0], 0, 0, 0;
      break;
    }
    case JointType::kTranslation:
      T_FM.R.setIdentity();
      T_FM.p = Vec3(q[0], q[1], q[2]);
      S.leftCols<3>().setZero();
      S.block<3, 3>(3, 0).setIdentity();
      break;
    case JointType::kSpherical: {
      const double cb = std::cos(q[1]), sb = std::sin(q[1]), cc = std::cos(q[2]), sc = std::sin(q[2]);
      T_FM.R = math::RotX(q[0]) * math::RotY(q[1]) * math::RotZ(q[2]);
      T_FM.p.setZero();
      S.leftCols<3>().setZero();
      S.col(0).head<3>() << cc * cb, -sc * cb, sb;
      S.col(1).head<3>() << sc, cc, 0;
      S.col(2).head<3>() << 0, 0, 1;
      const Vec3 d1(-sc * u[2] * cb - cc * sb * u[1], -cc * u[2] * cb + sc * sb * u[1], cb * u[1]);
      const Vec3 d2(cc * u[2], -sc * u[2], 0);
      cJ.head<3>() = d1 * u[0] + d2 * u[1];
      break;
    }
    case JointType::kBall:
      T_FM.R = UnitQuatToRot(q);
      T_FM.p.setZero();
      S.leftCols<3>().setZero();
      S.topLeftCorner<3, 3>().setIdentity();
      break;
    case JointType::kFree:
      T_FM.R = UnitQuatToRot(q);
      T_FM.p = Vec3(q[4], q[5], q[6]);
      S.setIdentity();
      break;
  }
}

}  // namespace

Loads::Loads(const Model& m)
    : tau(Eigen::VectorXd::Zero(m.nu())),
      udot_prescribed(Eigen::VectorXd::Zero(m.nu())),
      wrench_N(m.nodes().size(), Vec6::Zero()),
      wrench_B(m.nodes().size(), Vec6::Zero()),
      wrench_W(m.nodes().size(), Vec6::Zero()) {}

void Loads::Clear() {
  has_node_wrenches = false;
  tau.setZero();
  udot_prescribed.setZero();
  for (auto* v : {&wrench_N, &wrench_B, &wrench_W}) {
    for (Vec6& w : *v) w.setZero();
  }
}

void Loads::AddNodeWrench(int node, Frame frame, const Vec3& force, const Vec3& torque) {
  has_node_wrenches = true;
  Vec6& w = frame == Frame::kNode ? wrench_N[node] : frame == Frame::kBody ? wrench_B[node] : wrench_W[node];
  w.head<3>() += torque;
  w.tail<3>() += force;
}

bool Loads::operator==(const Loads& o) const {
  return tau == o.tau && udot_prescribed == o.udot_prescribed && wrench_N == o.wrench_N &&
         wrench_B == o.wrench_B && wrench_W == o.wrench_W;
}

Workspace::Workspace(const Model& m)
    : body(m.num_bodies()),
      udot(Eigen::VectorXd::Zero(m.nu())),
      qdot(Eigen::VectorXd::Zero(m.nq())),
      tau(Eigen::VectorXd::Zero(m.nu())),
      node_wrench_N(m.nodes().size(), Vec6::Zero()) {
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = body[i];
    w.S.setZero();
    w.U.setZero();
    w.Dinv.setZero();
    w.llt6.compute(Mat6::Identity());  // a defined state, so the workspace copies cleanly
    if (b.parent >= 0 && m.node(b.parent_node).flexible) {
      w.J_N = Eigen::MatrixXd::Zero(6, m.body(b.parent).n_modes);
    }
    const int nm = b.n_modes;
    if (nm > 0) {
      w.P_re = Eigen::MatrixXd::Zero(6, nm);
      w.Gt = Eigen::MatrixXd::Zero(nm, 6);
      w.tmp6m = Eigen::MatrixXd::Zero(6, nm);
      w.P_ee = Eigen::MatrixXd::Zero(nm, nm);
      w.p_e = Eigen::VectorXd::Zero(nm);
      w.q_ext = Eigen::VectorXd::Zero(nm);
      w.eta_dd = Eigen::VectorXd::Zero(nm);
      w.llt.compute(Eigen::MatrixXd::Identity(nm, nm));  // sizes its storage and sets its info
    }
  }
}

namespace {

// Pose of a node in its body frame, deformed by the body's modal coordinates.
Transform DeformedNode(const Node& nd, const Body& b, const State& s) {
  if (!nd.flexible) return nd.T_BN;
  const auto eta = s.q.segment(b.q_modes, b.n_modes);
  Transform T;
  T.R = math::RotFromVector(nd.Psi * eta) * nd.T_BN.R;
  T.p = nd.T_BN.p + nd.Phi * eta;
  return T;
}

// Node-frame modal subspace J_N = [R_BN^T Psi; R_BN^T Phi] (linearised node rotation kinematics).
template <typename Mat>
void NodeModalSubspace(const Node& nd, const Transform& T_BN, Mat& J) {
  J.template topRows<3>().noalias() = T_BN.R.transpose() * nd.Psi;
  J.template bottomRows<3>().noalias() = T_BN.R.transpose() * nd.Phi;
}

// Bias acceleration of a flexible node frame: apparent derivative of J_N times eta_dot plus the
// velocity-product term V_N x (J_N eta_dot).
Vec6 NodeBias(const Vec6& V_N, const Vec6& vrel) {
  Vec6 c;
  c.head<3>().setZero();
  c.tail<3>() = -vrel.head<3>().cross(vrel.tail<3>());
  return c + CrossMotion(V_N, vrel);
}

}  // namespace

void ForwardKinematics(const Model& m, const State& s, Workspace& ws) {
  Transform T_FM;
  Eigen::Matrix<double, 6, 6> S_M;
  Vec6 cJ;
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    const double* uj = s.u.data() + b.u_index;
    const int nu = b.nu_joint;
    if (b.T_MB_identity) {
      JointKinematics(b.joint, s.q.data() + b.q_index, uj, w.T_NB, w.S, cJ);
    } else {
      JointKinematics(b.joint, s.q.data() + b.q_index, uj, T_FM, S_M, cJ);
      w.T_NB = T_FM * b.T_MB;
      if (b.s_const) {
        w.S.leftCols(nu) = b.S_B.leftCols(nu);  // and cJ is zero
      } else {
        for (int j = 0; j < nu; ++j) w.S.col(j) = b.T_MB.MotionToChild(S_M.col(j));
        cJ = b.T_MB.MotionToChild(cJ);
      }
    }
    Vec6 vJ;
    if (b.s_axis >= 0) {
      vJ.setZero();
      vJ[b.s_axis] = uj[0];
    } else {
      vJ = w.S.col(0) * uj[0];
      for (int j = 1; j < nu; ++j) vJ += w.S.col(j) * uj[j];
    }
    if (b.parent < 0) {
      w.T_PN = b.T_WF;
      w.T_PB = b.T_WF * w.T_NB;
      w.T_WB = w.T_PB;
      w.V = vJ;
      w.c = cJ;
      continue;
    }
    const BodyScratch& pw = ws.body[b.parent];
    const Node& nd = m.node(b.parent_node);
    if (nd.flexible) {
      const Body& pb = m.body(b.parent);
      w.T_PN = DeformedNode(nd, pb, s);
      NodeModalSubspace(nd, w.T_PN, w.J_N);
      const Vec6 vrel = w.J_N * s.u.segment(pb.u_modes, pb.n_modes);
      const Vec6 V_N = w.T_PN.MotionToChild(pw.V) + vrel;
      w.T_PB = w.T_PN * w.T_NB;
      w.V = w.T_NB.MotionToChild(V_N) + vJ;
      w.c = w.T_NB.MotionToChild(NodeBias(V_N, vrel)) + cJ + CrossMotion(w.V, vJ);
    } else {
      w.T_PN = nd.T_BN;
      w.T_PB = w.T_PN * w.T_NB;
      w.V = w.T_PB.MotionToChild(pw.V) + vJ;
      w.c = cJ + CrossMotion(w.V, vJ);
    }
    w.T_WB = pw.T_WB * w.T_PB;
  }
  ws.has_accelerations = false;
}

void ApplyLoads(const Model& m, const State& s, const Loads& loads, Workspace& ws) {
  const Environment& env = m.environment();
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    if (b.n_modes) w.q_ext.setZero();
    switch (env.kind) {
      case Environment::Kind::kNone:
        w.f_ext.setZero();
        break;
      case Environment::Kind::kUniform: {
        // Gravity as a uniform field: the generalised force is the mass matrix times [0; g].
        Vec6 ag;
        ag.head<3>().setZero();
        ag.tail<3>().noalias() = w.T_WB.R.transpose() * env.g_W;
        w.f_ext.noalias() = b.I_B * ag;
        if (b.n_modes) w.q_ext.noalias() += b.L.transpose() * ag;
        break;
      }
      case Environment::Kind::kCentralBody: {
        const Vec3 r = w.T_WB.Apply(b.com);
        const double rn = r.norm(), r2 = rn * rn;
        Vec3 g = -env.mu / (r2 * rn) * r;
        if (env.j2 != 0.0) {
          const double z2 = r.z() * r.z() / r2;
          const double k = -1.5 * env.j2 * env.mu * env.r_eq * env.r_eq / (r2 * r2 * rn);
          g += k * Vec3(r.x() * (1 - 5 * z2), r.y() * (1 - 5 * z2), r.z() * (3 - 5 * z2));
        }
        const Vec3 gB = w.T_WB.R.transpose() * g;
        const Vec3 rhat_B = w.T_WB.R.transpose() * (r / rn);
        // Force at the centre of mass plus the gravity-gradient torque 3 mu / r^3 (rhat x I rhat).
        w.f_ext.tail<3>() = b.mass * gB;
        w.f_ext.head<3>() =
            b.com.cross(w.f_ext.tail<3>()) + 3.0 * env.mu / (r2 * rn) * rhat_B.cross(b.inertia_com * rhat_B);
        if (b.n_modes) w.q_ext.noalias() += b.L.bottomRows<3>().transpose() * gB;
        break;
      }
    }
  }
  if (!loads.has_node_wrenches) {
    for (Vec6& w : ws.node_wrench_N) w.setZero();
    return;
  }
  for (size_t k = 0; k < m.nodes().size(); ++k) {
    const Vec6& wn = loads.wrench_N[k];
    const Vec6& wb = loads.wrench_B[k];
    const Vec6& ww = loads.wrench_W[k];
    if (wn.isZero(0) && wb.isZero(0) && ww.isZero(0)) {
      ws.node_wrench_N[k].setZero();
      continue;
    }
    const Node& nd = m.node(static_cast<int>(k));
    const Body& b = m.body(nd.body);
    BodyScratch& w = ws.body[nd.body];
    const Transform T_BN = DeformedNode(nd, b, s);
    Vec6 total = wn;
    if (!wb.isZero(0)) {
      total.head<3>() += T_BN.R.transpose() * wb.head<3>();
      total.tail<3>() += T_BN.R.transpose() * wb.tail<3>();
    }
    if (!ww.isZero(0)) {
      const Mat3 R_NW = (w.T_WB.R * T_BN.R).transpose();
      total.head<3>() += R_NW * ww.head<3>();
      total.tail<3>() += R_NW * ww.tail<3>();
    }
    ws.node_wrench_N[k] = total;
    w.f_ext += T_BN.ForceToParent(total);
    if (nd.flexible) {
      ModalSubspace J(6, b.n_modes);
      J.topRows<3>().noalias() = T_BN.R.transpose() * nd.Psi;
      J.bottomRows<3>().noalias() = T_BN.R.transpose() * nd.Phi;
      w.q_ext.noalias() += J.transpose() * total;
    }
  }
}

void CoordinateRates(const Model& m, const State& s, Workspace& ws) {
  for (const Body& b : m.bodies()) {
    const double* q = s.q.data() + b.q_index;
    const double* u = s.u.data() + b.u_index;
    double* qd = ws.qdot.data() + b.q_index;
    switch (b.joint) {
      case JointType::kBall:
      case JointType::kFree: {
        const Vec4 qq(q[0], q[1], q[2], q[3]);
        const Vec4 d = math::QuatDerivativeBody(qq, Vec3(u[0], u[1], u[2])) -
                       kQuatStabilisation * (qq.squaredNorm() - 1.0) * qq;
        for (int k = 0; k < 4; ++k) qd[k] = d[k];
        if (b.joint == JointType::kFree) {
          const Vec3 pd = UnitQuatToRot(q) * Vec3(u[3], u[4], u[5]);
          qd[4] = pd[0];
          qd[5] = pd[1];
          qd[6] = pd[2];
        }
        break;
      }
      default:
        for (int k = 0; k < b.nq_joint; ++k) qd[k] = u[k];
    }
    if (b.n_modes) ws.qdot.segment(b.q_modes, b.n_modes) = s.u.segment(b.u_modes, b.n_modes);
  }
}

void NormalizeQuaternions(const Model& m, Eigen::Ref<Eigen::VectorXd> q) {
  for (const Body& b : m.bodies()) {
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) q.segment<4>(b.q_index).normalize();
  }
}

// ---- Node queries ----

namespace {

struct NodeFrames {
  Transform T_BN;  // deformed node in body
  Transform T_WN;
  Vec6 V_N;   // node velocity, node axes
  Vec6 vrel;  // modal part of it
};

NodeFrames NodeKin(const Model& m, const Workspace& ws, const State& s, int node) {
  const Node& nd = m.node(node);
  const Body& b = m.body(nd.body);
  const BodyScratch& w = ws.body[nd.body];
  NodeFrames f;
  f.T_BN = DeformedNode(nd, b, s);
  f.T_WN = w.T_WB * f.T_BN;
  f.V_N = f.T_BN.MotionToChild(w.V);
  f.vrel.setZero();
  if (nd.flexible) {
    ModalSubspace J(6, b.n_modes);
    NodeModalSubspace(nd, f.T_BN, J);
    f.vrel = J * s.u.segment(b.u_modes, b.n_modes);
    f.V_N += f.vrel;
  }
  return f;
}

Vec3 Express(const NodeFrames& f, const Vec3& x_N, Frame frame) {
  switch (frame) {
    case Frame::kNode:
      return x_N;
    case Frame::kBody:
      return f.T_BN.R * x_N;
    case Frame::kInertial:
      return f.T_WN.R * x_N;
  }
  return x_N;
}

Vec6 NodeSpatialAcceleration(const Model& m, const Workspace& ws, int node, const NodeFrames& f) {
  FAST_CHECK(ws.has_accelerations, "node acceleration queried before ForwardDynamics");
  const Node& nd = m.node(node);
  const Body& b = m.body(nd.body);
  Vec6 a = f.T_BN.MotionToChild(ws.body[nd.body].a);
  if (nd.flexible) {
    ModalSubspace J(6, b.n_modes);
    NodeModalSubspace(nd, f.T_BN, J);
    a += J * ws.udot.segment(b.u_modes, b.n_modes) + NodeBias(f.V_N, f.vrel);
  }
  return a;
}

}  // namespace

Transform NodePose(const Model& m, const Workspace& ws, const State& s, int node) {
  const Node& nd = m.node(node);
  return ws.body[nd.body].T_WB * DeformedNode(nd, m.body(nd.body), s);
}

Vec3 NodeAngularVelocity(const Model& m, const Workspace& ws, const State& s, int node, Frame frame) {
  const Node& nd = m.node(node);
  if (!nd.flexible) {
    // A rigid node turns with its body: w_N = R_BN^T w_B (what NodeKin gives, without the rest).
    const BodyScratch& w = ws.body[nd.body];
    const Vec3 w_B = w.V.head<3>();
    switch (frame) {
      case Frame::kNode:
        return nd.T_BN.R.transpose() * w_B;
      case Frame::kBody:
        return w_B;
      case Frame::kInertial:
        return w.T_WB.R * w_B;
    }
  }
  const NodeFrames f = NodeKin(m, ws, s, node);
  return Express(f, f.V_N.head<3>(), frame);
}

Vec3 NodeVelocity(const Model& m, const Workspace& ws, const State& s, int node, Frame frame) {
  const NodeFrames f = NodeKin(m, ws, s, node);
  return Express(f, f.V_N.tail<3>(), frame);
}

Vec3 NodeAngularAcceleration(const Model& m, const Workspace& ws, const State& s, int node, Frame frame) {
  const NodeFrames f = NodeKin(m, ws, s, node);
  return Express(f, NodeSpatialAcceleration(m, ws, node, f).head<3>(), frame);
}

Vec3 NodeAcceleration(const Model& m, const Workspace& ws, const State& s, int node, Frame frame) {
  const NodeFrames f = NodeKin(m, ws, s, node);
  const Vec6 a = NodeSpatialAcceleration(m, ws, node, f);
  // Classical acceleration of the origin from the spatial one: a_lin + w x v.
  const Vec3 acc = a.tail<3>() + f.V_N.head<3>().cross(f.V_N.tail<3>());
  return Express(f, acc, frame);
}

// ---- Conserved quantities ----

double KineticEnergy(const Model& m, const State& s, const Workspace& ws) {
  double T = 0;
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    const Vec6& V = ws.body[i].V;
    T += 0.5 * V.dot(b.I_B * V);
    if (b.n_modes) {
      const auto ed = s.u.segment(b.u_modes, b.n_modes);
      T += V.dot(b.L * ed) + 0.5 * ed.dot(b.Mee * ed);
    }
  }
  return T;
}

double PotentialEnergy(const Model& m, const State& s, const Workspace& ws) {
  const Environment& env = m.environment();
  double U = 0;
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    const Transform& T = ws.body[i].T_WB;
    if (b.n_modes) {
      const auto eta = s.q.segment(b.q_modes, b.n_modes);
      U += 0.5 * eta.dot(b.K * eta);
      if (env.kind == Environment::Kind::kUniform) {
        U -= env.g_W.dot(T.R * (b.L.bottomRows<3>() * eta));
      }
    }
    if (env.kind == Environment::Kind::kUniform) {
      U -= b.mass * env.g_W.dot(T.Apply(b.com));
    } else if (env.kind == Environment::Kind::kCentralBody) {
      const Vec3 r = T.Apply(b.com);
      const double rn = r.norm();
      U -= env.mu * b.mass / rn;
      if (env.j2 != 0.0) {
        const double z2 = r.z() * r.z() / (rn * rn);
        U += env.mu * b.mass * env.j2 * env.r_eq * env.r_eq / (rn * rn * rn) * 0.5 * (3 * z2 - 1);
      }
      // MacCullagh's term, the potential of the gravity-gradient torque.
      const Vec3 rh = T.R.transpose() * (r / rn);
      U -= env.mu / (2 * rn * rn * rn) * (b.inertia_com.trace() - 3 * rh.dot(b.inertia_com * rh));
    }
  }
  return U;
}

Vec6 Momentum(const Model& m, const State& s, const Workspace& ws) {
  Vec6 h = Vec6::Zero();
  for (int i = 0; i < m.num_bodies(); ++i) {
    const Body& b = m.body(i);
    Vec6 hb = b.I_B * ws.body[i].V;
    if (b.n_modes) hb += b.L * s.u.segment(b.u_modes, b.n_modes);
    h += ws.body[i].T_WB.ForceToParent(hb);
  }
  return h;
}

}  // namespace fast::dynamics
